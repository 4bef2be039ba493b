"""Support-phase detection (docs/method.md §3.1): when is each foot on the ground.

The public entry points of support detection:

    detect(motion, rig, ...)             the detector of :mod:`mkmquad.analysis.stance`
                                         (per-foot contact levels, tilted floor, in-place
                                         cycles, paw roll; docs/supports.md) and the sliding
                                         supports of :mod:`mkmquad.analysis.slides`
    foot_signals(motion, rig, ground)    per foot and frame: the lowest distal joint, its
                                         height above one ground, its speed (what the gait
                                         and encode commands show and use)

and the rig helpers (:mod:`mkmquad.analysis.feet`) re-exported.  The earlier one-floor
detector lives in ``bench/legacy_supports.py`` for the comparison tables.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mkmquad.core.contact import SupportPhases
from mkmquad.core.vocabulary import FEET
from mkmquad.rigging import QuadrupedRig
from mkmquad.analysis.feet import (  # noqa: F401  (re-exported: the public names of support detection)
    EPS_FLOOR_REL, GROUND_BANDWIDTH_REL, GROUND_PEAK_FRACTION, HEIGHT_REL, ISOLATED_REST_MIN, K_EPS, K_H, K_V,
    MIN_DURATION_REL, NOISE_CLIP, NOISE_CLIP_GAIN, NOISE_MIN_SAMPLES, SPEED_REL, _check_inputs, _finite,
    _joint_index, _nonneg, belt_travel, distal_joints, height_above_floor, leg_lengths, parse_threshold,
    refine_tolerance)

from mkmquad.analysis.runs import clean_mask  # noqa: F401  (re-exported: the clean-up rule)


@dataclass(frozen=True)
class FootSignals:
    """What support detection looks at, per frame and foot (columns ``LF RF LH RH``).

    Attributes
    ----------
    height : ndarray, shape (F, 4)
        Height of the foot's lowest point (metres) above the ground, or, with a ``floor``,
        above the floor plane through the foot's own contact level (what the detector
        compares with ``h``).  The lowest point is the lowest of the foot's distal joints:
        wrist/ankle, phalanx joint (when the rig has one) and extremity.
    speed : ndarray, shape (F, 4)
        Speed (m/s) of that point: central differences in time (one-sided at the first and
        last frame), ``|p[t+1] - p[t-1]| * fps / 2`` of the joint that is lowest at ``t``.
    rest_speed : ndarray, shape (F, 4)
        Speed (m/s) of that point over the adjacent frame interval where it moved least:
        ``min(|p[t] - p[t-1]|, |p[t+1] - p[t]|) * fps``.  This is what the detector compares
        with ``v``: a foot that lands at ``t`` has a large backward but a zero forward
        difference, so its first (and last) planted frame counts as still, while the
        central difference would cut every phase short by a frame at each end.
    lowest_joint : ndarray of int, shape (F, 4)
        Skeleton index of the lowest joint.
    ground_height : float
        The ground (metres, Y): given, or estimated (:func:`estimate_ground`).
    ground_auto : bool
        True when the ground was estimated.
    leg_length : ndarray, shape (4,)
        Leg length per foot (metres): summed segments root -> extremity, median over frames.
    fps : float
    distal_joints : tuple
        Per foot, the skeleton indices searched for the lowest point (wrist first).
    reference : str
        What ``height`` is measured from: ``"ground"`` or ``"contact level"``.
    frame : str
        Where positions and speeds are measured: ``"world"``, or ``"belt"`` for an in-place
        clip (the detector's frame, which moves with the belt).
    """

    height: np.ndarray
    speed: np.ndarray
    rest_speed: np.ndarray
    lowest_joint: np.ndarray
    ground_height: float
    ground_auto: bool
    leg_length: np.ndarray
    fps: float
    distal_joints: tuple
    reference: str = "ground"
    frame: str = "world"

    @property
    def n_frames(self) -> int:
        return int(self.height.shape[0])

    @property
    def mean_leg_length(self) -> float:
        """The scalar length scale of the thresholds: mean of the four legs (metres)."""
        return float(np.mean(self.leg_length))


def estimate_ground(lowest_y, leg_length) -> float:
    """The ground height (metres): the lowest height at which the feet's lowest points linger.

    A planted foot keeps its lowest point at one height for the whole stance, a swinging
    one sweeps through many heights, so the density of the lowest-point heights (pooled
    over the four feet and all frames) peaks at the ground.  The density is a Gaussian
    kernel estimate with a bandwidth of ``GROUND_BANDWIDTH_REL`` leg lengths; among its
    peaks at least ``GROUND_PEAK_FRACTION`` as tall as the tallest, the lowest is taken
    (a foot held still in the air makes a peak too, but above the ground), then refined
    as the median of the heights within one bandwidth of it.

    Parameters
    ----------
    lowest_y : ndarray, shape (F, 4)
        World height of each foot's lowest point.
    leg_length : float
        Length scale (metres).

    Returns
    -------
    float
    """
    y = np.asarray(lowest_y, dtype=np.float64).ravel()
    bw = GROUND_BANDWIDTH_REL * float(leg_length)
    # Range: ignore the 0.1 % extremes so one glitch cannot blow up the grid.
    lo, hi = np.quantile(y, [0.001, 0.999]) if y.size >= 1000 else (y.min(), y.max())
    lo, hi = lo - 4 * bw, hi + 4 * bw
    step = bw / 4
    n_bins = int(np.ceil((hi - lo) / step))
    if n_bins > 20000:                       # a huge spread: coarser grid, same bandwidth
        step = (hi - lo) / 20000
        n_bins = 20000
    counts, edges = np.histogram(np.clip(y, lo, hi), bins=n_bins, range=(lo, hi))
    centers = 0.5 * (edges[:-1] + edges[1:])
    half = int(np.ceil(4 * bw / step))
    kx = np.arange(-half, half + 1) * step
    kernel = np.exp(-0.5 * (kx / bw) ** 2)
    dens = np.convolve(counts.astype(np.float64), kernel, mode="same")
    # Local maxima (plateaus count once, at their first bin).
    left = np.concatenate(([-np.inf], dens[:-1]))
    right = np.concatenate((dens[1:], [-np.inf]))
    peaks = np.flatnonzero((dens > left) & (dens >= right))
    strong = peaks[dens[peaks] >= GROUND_PEAK_FRACTION * dens.max()]
    peak = centers[strong[0]] if strong.size else centers[int(np.argmax(dens))]
    near = y[np.abs(y - peak) <= bw]
    return float(np.median(near)) if near.size else float(peak)


def foot_signals(motion, rig: QuadrupedRig, ground: float | None = None, floor=None) -> FootSignals:
    """Height and speed of each foot's lowest point, per frame.

    Parameters
    ----------
    motion : Motion
        ``positions (F, J, 3)`` in metres, Y up; at least 2 frames.
    rig : QuadrupedRig
        The four legs (wrist/ankle and extremity required, phalanx optional).
    ground : float, optional
        Ground height (metres, Y).  Default: :func:`estimate_ground`.
    floor : mapping, optional
        The ``thresholds`` of a detection (``contact_levels {foot: metres}``, ``floor_slope
        [a, b]``, ``in_place``, ``belt_velocity [x, y, z]``): heights are then measured as the
        detector measures them, above the plane ``y = a x + b z + level`` of each foot, and
        for an in-place clip positions and speeds are in the belt's frame (``p - belt t``),
        where a stance foot stands still; with ``travel`` ``(F, 3)`` (a ground read frame by
        frame: :func:`mkmquad.analysis.ground.clip_travel`), in the frame of that ground
        (``p - travel``).

    Returns
    -------
    FootSignals
    """
    _check_inputs(motion, rig)
    fps = float(motion.fps)
    idx = distal_joints(motion, rig)                      # (4, 3)
    legs = leg_lengths(motion, rig)
    p = motion.positions[:, idx]                          # (F, 4, 3, 3)
    floor = floor or {}
    if floor.get("travel") is not None:
        # a ground read frame by frame, as the detector saw it
        p = p - np.asarray(floor["travel"], dtype=np.float64)[:, None, None, :]
    elif floor.get("in_place") and floor.get("belt_velocity") is not None:
        # as the detector sees an in-place cycle: the travel rebuilt, stance feet still
        p = p - belt_travel(p.shape[0], fps, floor["belt_velocity"])[:, None, None, :]
    y = p[..., 1]
    levels = floor.get("contact_levels")
    if levels:
        lv = np.array([float(levels[f]) for f in FEET])
        y = height_above_floor(p, floor.get("floor_slope") or (0.0, 0.0), lv[None, :, None])
    arg = np.argmin(y, axis=2)                            # (F, 4) column of the lowest joint
    lowest_y = np.take_along_axis(y, arg[..., None], axis=2)[..., 0]
    # Speeds of every distal joint, then the one that is lowest at each frame: switching the
    # lowest joint (heel -> toe) must not show up as a jump of "the lowest point".
    vel = np.gradient(p, 1.0 / fps, axis=0)
    speed_all = np.linalg.norm(vel, axis=-1)             # (F, 4, 3)
    step = np.linalg.norm(np.diff(p, axis=0), axis=-1) * fps   # (F-1, 4, 3)
    back = np.concatenate([step[:1], step], axis=0)       # |p[t] - p[t-1]|, frame 0: forward
    fwd = np.concatenate([step, step[-1:]], axis=0)       # |p[t+1] - p[t]|, last: backward
    rest_all = np.minimum(back, fwd)
    take = lambda a: np.take_along_axis(a, arg[..., None], axis=2)[..., 0]  # noqa: E731
    if ground is None:
        g, auto = estimate_ground(p[..., 1].min(axis=2), float(np.mean(legs))), True
    else:
        g, auto = _finite(ground, "ground height"), False
    return FootSignals(height=lowest_y - (0.0 if levels else g), speed=take(speed_all),
                       rest_speed=take(rest_all), lowest_joint=idx[np.arange(4)[None, :], arg],
                       ground_height=g, ground_auto=auto, leg_length=legs, fps=fps,
                       distal_joints=tuple(tuple(int(j) for j in dict.fromkeys(row)) for row in idx),
                       reference="contact level" if levels else "ground",
                       frame="belt" if floor.get("in_place") and floor.get("belt_velocity") is not None else "world")


def detect(motion, rig: QuadrupedRig, *, sliding: bool = True, **options) -> SupportPhases:
    """Support phases of the four feet: :func:`mkmquad.analysis.stance.detect`
    (per-foot contact levels, tilted floor, in-place cycles, paw roll), then, unless
    ``sliding=False``, the sliding supports of :mod:`mkmquad.analysis.slides` (feet that bear
    weight while they skid) added.  The other options are ``stance.detect``'s (the one-floor
    detector it replaced: ``bench/legacy_supports.py``)."""
    from mkmquad.analysis.slides import add_sliding
    from mkmquad.analysis.stance import detect as _detect
    found = _detect(motion, rig, **options)
    return add_sliding(motion, rig, found) if sliding else found
