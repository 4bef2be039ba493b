"""FROZEN copy of ``mkmquad.analysis.supports`` as it was before issue 11 (commit bd849e2).

Kept only for ``bench/supports_accuracy.py`` ("this detector before the change"): not part
of the package, never imported by it.  Do not edit: it is the reference the detector of
issue 11 is compared with.  Only its imports follow the package's layout, and its copy of
the speed-only peer is gone (the peer is ``bench/speed_only.py``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from mkmquad.core.contact import SupportPhases, phases_from_mask
from mkmquad.core.vocabulary import FEET, LEG_ROLES
from mkmquad.rigging import QuadrupedRig, check_rig
from mkmquad.errors import RigError, ValidationError

#: standard gravity (m/s^2): the time scale of a leg is sqrt(L / g)
GRAVITY = 9.81

# --- the proposal rule (docs/supports.md, "Proposed h and v") -----------------------------
#: h floor, in leg lengths.  Joint centres of a standing foot sit above the ground by the
#: soft tissue under them: ~2-4 % L for a digitigrade's phalanx joint, ~4-6 % L for a
#: plantigrade's wrist/ankle, while a digitigrade's wrist and an ungulate's fetlock stand
#: >= ~10-15 % L high.  8 % L separates both pairs, so the same h serves the pattern rule.
HEIGHT_REL = 0.08
#: v floor, in leg lengths per second: far below a swinging foot (several L/s even at a
#: slow walk), far above a planted one.
SPEED_REL = 0.4
#: noise margins: h >= K_H * sigma and v >= K_V * sigma * fps, sigma the estimated
#: position noise.  K_V = 5 is about the 99.96th percentile of the rest speed (min of two
#: one-sided differences, in units of sigma * fps) of a still point under isotropic
#: Gaussian noise.
K_H = 5.0
K_V = 5.0
#: minimum phase and gap, in units of the leg's time scale sqrt(L/g) (34 ms for a 0.5 m
#: leg, 59 ms for 1.5 m): shorter than any real stance or swing.
MIN_DURATION_REL = 0.15
#: ground estimate: kernel bandwidth in leg lengths, and the fraction of the tallest
#: density peak a lower peak needs to be taken as the ground.
GROUND_BANDWIDTH_REL = 0.01
GROUND_PEAK_FRACTION = 0.5
#: deviations needed before the planted-spread noise estimate replaces the first one
NOISE_MIN_SAMPLES = 48
#: the planted-spread estimate is the RMS of the deviations within NOISE_CLIP robust sigmas,
#: divided by the RMS of a unit Gaussian clipped there: sqrt(1 - 2 c phi(c) / (2 Phi(c) - 1))
NOISE_CLIP = 3.0
NOISE_CLIP_GAIN = 0.98658

# --- boundary refinement (docs/supports.md, "Refined touchdown and lift-off") -------------
#: how far past a detected end the refinement looks: seconds, and at least that many frames
REFINE_REACH_S = 0.1
REFINE_MIN_REACH = 4
#: tolerance of a planted point: K_EPS sigma, at least EPS_FLOOR_REL leg lengths (so that
#: numerically clean data, sigma ~ 0, still has a tolerance above rounding)
K_EPS = 3.5
EPS_FLOOR_REL = 2e-4
#: hinge fit: moving frames used (at most HINGE_POST_S seconds, and only while within
#: HINGE_CAP tolerances of the anchor, where a line describes the departure), and how many
#: frames before the tolerance test's answer the break may be placed
HINGE_POST_S = 0.067
HINGE_CAP = 3.0
HINGE_BACK = 2
#: the tolerance test is trusted over the fit when the tolerance is below this fraction of
#: the distance the foot moves per frame as it leaves (clean data)
TRUST_TOLERANCE = 0.05
#: a frame displaced along the departure by more than K_VETO noise sigmas has left, whatever
#: the hinge fit says (one-sided Gaussian tail: 0.6 % of planted frames go that far)
K_VETO = 2.5

# --- single-frame supports (docs/supports.md, "Supports of one frame") --------------------
#: rest, in frames, that the sub-frame model must find around an isolated frame at ground
#: level: a foot passing at constant speed gives 0; one frame interval is what a support
#: must last for the sampling to catch it for sure (a shorter one is seen only by chance),
#: and it asks a foot that merely slows down to lose more than half its speed on both sides.
ISOLATED_REST_MIN = 1.0

_REL_RE = re.compile(r"^\s*([-+0-9.eE]+)\s*(%?)\s*L\s*(/\s*s)?\s*$")


@dataclass(frozen=True)
class FootSignals:
    """What support detection looks at, per frame and foot (columns ``LF RF LH RH``).

    Attributes
    ----------
    height : ndarray, shape (F, 4)
        Height of the foot's lowest point above the ground (metres).  The lowest point is
        the lowest of the foot's distal joints: wrist/ankle, phalanx joint (when the rig
        has one) and extremity.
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

    @property
    def n_frames(self) -> int:
        return int(self.height.shape[0])

    @property
    def mean_leg_length(self) -> float:
        """The scalar length scale of the thresholds: mean of the four legs (metres)."""
        return float(np.mean(self.leg_length))


def _check_inputs(motion, rig) -> None:
    if not isinstance(rig, QuadrupedRig):
        raise RigError(f"expected a QuadrupedRig, got {type(rig).__name__}")
    check_rig(rig)
    if motion.n_frames < 2:
        raise ValidationError(
            f"support detection needs at least 2 frames (speeds are differences between frames), "
            f"got {motion.n_frames}")


def _joint_index(motion, rig, name) -> int:
    # By name, so a rig mapped on another copy of the skeleton still indexes correctly.
    if name not in motion.skeleton:
        raise RigError(f"quadruped rig: joint {name!r} is not in the motion's skeleton")
    return motion.skeleton.index(name)


def distal_joints(motion, rig) -> np.ndarray:
    """Skeleton indices ``(4, 3)`` of wrist, phalanx, extremity per foot.

    Feet without a phalanx joint repeat the extremity in the middle column, so the lowest
    point is always searched over exactly three columns (vectorized over feet).
    """
    out = np.zeros((4, 3), dtype=np.int64)
    for k, foot in enumerate(FEET):
        leg = rig.legs[foot]
        wrist = leg["distal"]
        ext = _joint_index(motion, rig, leg["extremity"])
        ph = _joint_index(motion, rig, leg["phalanx"]) if "phalanx" in leg else ext
        out[k] = (_joint_index(motion, rig, wrist), ph, ext)
    return out


def leg_lengths(motion, rig) -> np.ndarray:
    """Leg length per foot ``(4,)`` (metres): summed segments of the leg chain, median over frames.

    Computed from positions, so joint tracks without a hierarchy work too; the median
    ignores frames where noise or a glitch stretches a segment.
    """
    out = np.zeros(4)
    for k, foot in enumerate(FEET):
        chain = [_joint_index(motion, rig, rig.legs[foot][r]) for r in LEG_ROLES
                 if r in rig.legs[foot]]
        p = motion.positions[:, chain]
        out[k] = float(np.median(np.linalg.norm(np.diff(p, axis=1), axis=-1).sum(axis=1)))
    if not np.all(out > 0):
        foot = FEET[int(np.flatnonzero(~(out > 0))[0])]
        raise ValidationError(f"leg {foot}: expected a positive leg length, got {out[FEET.index(foot)]:g} m "
                              "(its joints coincide)")
    return out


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


def foot_signals(motion, rig: QuadrupedRig, ground: float | None = None) -> FootSignals:
    """Height and speed of each foot's lowest point, per frame.

    Parameters
    ----------
    motion : Motion
        ``positions (F, J, 3)`` in metres, Y up; at least 2 frames.
    rig : QuadrupedRig
        The four legs (wrist/ankle and extremity required, phalanx optional).
    ground : float, optional
        Ground height (metres, Y).  Default: :func:`estimate_ground`.

    Returns
    -------
    FootSignals
    """
    _check_inputs(motion, rig)
    fps = float(motion.fps)
    idx = distal_joints(motion, rig)                      # (4, 3)
    legs = leg_lengths(motion, rig)
    p = motion.positions[:, idx]                          # (F, 4, 3, 3)
    arg = np.argmin(p[..., 1], axis=2)                    # (F, 4) column of the lowest joint
    lowest_y = np.take_along_axis(p[..., 1], arg[..., None], axis=2)[..., 0]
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
        g, auto = estimate_ground(lowest_y, float(np.mean(legs))), True
    else:
        g, auto = _finite(ground, "ground height"), False
    return FootSignals(height=lowest_y - g, speed=take(speed_all), rest_speed=take(rest_all),
                       lowest_joint=idx[np.arange(4)[None, :], arg], ground_height=g,
                       ground_auto=auto, leg_length=legs, fps=fps,
                       distal_joints=tuple(tuple(int(j) for j in dict.fromkeys(row)) for row in idx))


def _finite(value, what) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValidationError(f"{what}: expected a number, got {value!r}") from None
    if not np.isfinite(v):
        raise ValidationError(f"{what}: expected a finite number, got {value!r}")
    return v


def estimate_noise(motion, signals: FootSignals, mask) -> float:
    """Std (metres) of the position noise, estimated on planted (or nearly planted) feet.

    Second differences ``p[t+1] - 2 p[t] + p[t-1]`` of the lowest joint cancel a still or
    slowly moving point and leave ``sqrt(6)`` times white noise; the lower quartile of
    their absolute values (all three coordinates) over the selected frames gives sigma as
    ``quartile / (0.3186 * sqrt(6))``.  Clean data gives ~0.

    Parameters
    ----------
    motion : Motion
    signals : FootSignals
    mask : ndarray of bool, shape (F, 4)
        Frames and feet to use (frames 0 and F-1 are never used).

    Returns
    -------
    float
    """
    pos = motion.positions
    f = pos.shape[0]
    if f < 3:
        return 0.0
    t = np.arange(1, f - 1)[:, None]
    j = signals.lowest_joint[1:-1]                       # (F-2, 4)
    d2 = pos[t + 1, j] - 2 * pos[t, j] + pos[t - 1, j]   # (F-2, 4, 3)
    sel = np.asarray(mask, bool)[1:-1]
    if not sel.any():
        return 0.0
    # The lower quartile, not the median: frames of a swinging foot near the ground have
    # large second differences (accelerations) and may be a good part of the selection
    # in a gallop at a low frame rate.  For Gaussian x, quantile_0.25(|x|) = 0.3186 std.
    return float(np.quantile(np.abs(d2[sel]), 0.25) / (0.3186 * np.sqrt(6.0)))


def estimate_noise_planted(motion, signals: FootSignals, contact) -> tuple:
    """Std (metres) of the position noise from the spread of planted feet, and its sample size.

    For every phase of ``contact`` of at least 4 frames (its first and last frames left
    out, they may be arriving or leaving), the joint lowest at the middle of the phase is
    taken and the deviations of its coordinates from their mean over the phase pooled
    (scaled by ``sqrt(m / (m - 1))`` for ``m`` frames).  A robust start,
    ``s0 = 1.4826 * median |deviation|``, then the root mean square of the deviations within
    ``NOISE_CLIP * s0``, corrected for the clipping of a Gaussian (``/ 0.98658`` at 3): the
    median alone wastes most of the sample (its relative error is ~2.7 times that of a
    standard deviation, ~4 % instead of ~1.5 % on a typical clip), the clipped mean square
    keeps the few frames of a foot arriving or leaving from inflating it.  Unlike second
    differences this sees noise that is correlated from frame to frame (a resampled or
    filtered recording) and slow slipping, both of which the tolerance of a planted point
    has to cover.

    Returns
    -------
    sigma : float
    n : int
        Number of deviations pooled.
    """
    pos = motion.positions
    devs = []
    for k in range(contact.shape[1]):
        for s, e in phases_from_mask(contact[:, k]):
            if e - s < 4:
                continue
            j = signals.lowest_joint[(s + e) // 2, k]
            q = pos[s + 1:e - 1, j]
            m = len(q)
            # Deviations from the phase mean have variance sigma^2 (m - 1) / m: rescaled so
            # that short phases (a gallop's few frames) do not bias sigma low.
            devs.append(((q - q.mean(axis=0)) * np.sqrt(m / (m - 1))).ravel())
    if not devs:
        return 0.0, 0
    d = np.concatenate(devs)
    s0 = 1.4826 * float(np.median(np.abs(d)))
    if s0 <= 0:
        return s0, int(d.size)
    inside = np.abs(d) <= NOISE_CLIP * s0
    return float(np.sqrt(np.mean(d[inside] ** 2)) / NOISE_CLIP_GAIN), int(d.size)


def parse_threshold(value, kind: str, leg_length: float):
    """A threshold given absolutely or relative to the leg length L.

    Parameters
    ----------
    value : float or str or None
        Height: metres (``0.03``), or ``"0.06L"`` / ``"6%L"`` (times the leg length).
        Speed: m/s (``0.2``), or ``"0.4L/s"`` / ``"40%L/s"`` (leg lengths per second).
    kind : {"height", "speed"}
    leg_length : float
        Metres.

    Returns
    -------
    float or None
        Metres or m/s; None when ``value`` is None.
    """
    if value is None:
        return None
    if isinstance(value, str):
        m = _REL_RE.match(value)
        if m:
            if kind == "height" and m.group(3):
                raise ValidationError(f"--height: expected metres or a multiple of L, got {value!r}")
            if kind == "speed" and not m.group(3):
                raise ValidationError(f"--speed: expected m/s or a multiple of L/s, got {value!r}")
            x = _finite(m.group(1), kind) * (0.01 if m.group(2) else 1.0)
            out = x * leg_length
        else:
            out = _finite(value, kind)
    else:
        out = _finite(value, kind)
    if out <= 0:
        raise ValidationError(f"{kind} threshold: expected a positive value, got {value!r}")
    return out


def propose_thresholds(signals: FootSignals, noise: float) -> dict:
    """The proposed ``h`` (m) and ``v`` (m/s) for a motion (docs/supports.md).

    ``h = max(HEIGHT_REL * L, K_H * sigma)`` and
    ``v = max(SPEED_REL * L / s, K_V * sigma * fps)``, with ``L`` the mean leg length and
    ``sigma`` the position noise (:func:`estimate_noise`).  The floors are dimensionless
    multiples of the animal's size, so clean data gives the same physical thresholds at
    any frame rate and in any source units; the noise terms grow where noise would
    otherwise make planted feet look raised or moving (differentiating noise amplifies it
    by fps, hence the fps in the speed term).

    Returns
    -------
    dict
        ``height`` (m), ``speed`` (m/s).
    """
    L = signals.mean_leg_length
    return {"height": max(HEIGHT_REL * L, K_H * noise),
            "speed": max(SPEED_REL * L, K_V * noise * signals.fps)}


def clean_mask(mask, min_phase: int, min_gap: int) -> np.ndarray:
    """Remove flicker from per-foot contact masks.

    First interior gaps shorter than ``min_gap`` frames are filled (a planted foot whose
    speed spikes for a frame stays planted), then phases shorter than ``min_phase`` frames
    are dropped (a swinging foot that grazes the thresholds for a frame is not a support).
    Phases and gaps touching the first or last frame are kept as they are: the clip may cut
    them, so their length says nothing.

    Parameters
    ----------
    mask : ndarray of bool, shape (F, 4)
    min_phase, min_gap : int
        Frames.

    Returns
    -------
    ndarray of bool, shape (F, 4)
    """
    out = np.asarray(mask, dtype=bool).copy()
    n = out.shape[0]
    for k in range(out.shape[1]):
        col = out[:, k]
        ph = phases_from_mask(col)
        if len(ph) > 1 and min_gap > 1:
            gaps = np.stack([ph[:-1, 1], ph[1:, 0]], axis=1)
            for a, b in gaps[(gaps[:, 1] - gaps[:, 0]) < min_gap]:
                col[a:b] = True
            ph = phases_from_mask(col)
        if len(ph) and min_phase > 1:
            short = (ph[:, 1] - ph[:, 0]) < min_phase
            interior = (ph[:, 0] > 0) & (ph[:, 1] < n)
            for a, b in ph[short & interior]:
                col[a:b] = False
    return out


def hinge_break(q, anchor, lo: float = 0.0, step: float = 0.05):
    """Where a still point starts to move: least-squares fit of a "hinge".

    ``q(t) = anchor`` for ``t <= tau`` and ``anchor + w (t - tau)`` after, fitted for
    every ``tau`` of a grid of ``step`` frames (vectorized over the grid); the best
    ``tau`` wins.  The departure is fitted over several frames, so the break is located
    to a fraction of a frame even when the first moving frame moved less than the noise.

    Parameters
    ----------
    q : ndarray, shape (n, 3)
        Positions, planted part first; keep the moving part short (a few frames) so that
        a straight line describes it.
    anchor : ndarray, shape (3,)
        The planted position (known from the whole phase, so even one planted frame in
        ``q`` is enough).
    lo : float
        Earliest break considered (frames from ``q[0]``).

    Returns
    -------
    tau : float
        Frames from ``q[0]`` (in ``[0, n - 2]``): frames ``t <= tau`` are planted.
    w : float
        Fitted departure speed (metres per frame).
    """
    n = q.shape[0]
    r = q - anchor                                         # (n, 3)
    t = np.arange(n, dtype=np.float64)
    taus = np.arange(max(0.0, lo), n - 2.0 + 1e-9, step)  # >= 1 planted frame, >= 2 moving
    d = np.maximum(t[None, :] - taus[:, None], 0.0)        # (G, n)
    s2 = np.maximum((d * d).sum(axis=1), 1e-12)
    w = (d @ r) / s2[:, None]                              # (G, 3)
    # SSE = |r|^2 - (d.r)^2 / |d|^2 summed over coordinates
    sse = float(np.sum(r * r)) - np.sum((d @ r) ** 2, axis=1) / s2
    best = int(np.argmin(sse))
    return float(taus[best]), float(np.linalg.norm(w[best]))


def _refine_end(q, anchor, eps, n_post):
    """Number of planted frames at the start of ``q`` (planted part first), or None.

    ``q (n, 3)``: the joint from a planted frame of the phase outwards, a few frames beyond
    the detected end.  First the tolerance test: find the first frame farther than
    ``HINGE_CAP * eps`` from ``anchor`` (clearly moving), then go back while frames stay
    beyond ``eps``: the move starts where the foot left the tolerance for good (noise pokes
    out of the tolerance now and then, a leaving foot stays out).  On clean data
    (``eps <= TRUST_TOLERANCE * w``, ``w`` the departure per frame) that is the answer.
    Under noise a hinge fit (:func:`hinge_break`) places the break more precisely than the
    tolerance test can, over the frames up to that point and the moving frames after it
    while still within ``HINGE_CAP * eps`` of the anchor (at most ``n_post``, at least 2),
    where a straight line describes the departure.  With fewer than two moving frames in
    reach (the clip or the next phase cuts the scan) a slope cannot be fitted and the
    tolerance answer stands.

    A line fitted to a foot that accelerates away places the break late; so, last, every
    frame displaced along the departure by more than ``K_VETO / K_EPS * eps`` (``K_VETO``
    noise sigmas of one frame's offset from the anchor; on clean data 0.71 of the floor)
    counts as moving whatever the fit says: scanning back from the first clearly moving
    frame, the foot is taken to have left at the earliest frame of that run.
    """
    dist = np.linalg.norm(q - anchor, axis=1)
    far = np.flatnonzero(dist[1:] > HINGE_CAP * eps)
    if not far.size:
        return None
    far = int(far[0]) + 1
    first = far
    while first > 1 and dist[first - 1] > eps:
        first -= 1
    b = first + 1
    while b < len(q) and b - first < n_post and dist[b] <= HINGE_CAP * eps:
        b += 1
    # A slope needs two moving frames, and the fit must reach the first clearly moving
    # frame: two noisy planted frames just beyond the tolerance must not pass for a foot
    # creeping away.
    b = min(len(q), max(b, first + 2, far + 1))
    if b - first < 2 or b < 3:
        return first
    # The break is searched at most HINGE_BACK frames before the first frame off the
    # anchor: the test is late by a frame or two, never by many, and a free search over a
    # long planted stretch would fit a slope to the noise.
    tau, w = hinge_break(q[:b], anchor, lo=first - 1 - HINGE_BACK)
    if eps <= TRUST_TOLERANCE * w:
        return first
    out = int(np.floor(tau + 1e-9)) + 1
    # Offsets along the departure: each frame projected on the direction of the next.
    r = q[:far + 1] - anchor
    ahead = r[1:] / np.maximum(dist[1:far + 1, None], 1e-300)
    x = np.einsum("ij,ij->i", r[:-1], ahead)                  # x[t] for t < far
    clear = x[1:far] > (K_VETO / K_EPS) * eps                   # frames 1 .. far-1
    # the run of clearly displaced frames that ends at far - 1
    run = np.flatnonzero(~clear[::-1])
    n_run = int(run[0]) if run.size else far - 1
    return min(out, far - n_run)


def _anchor(q):
    """Planted position ``(3,)`` of a joint over a phase ``q (n, 3)``.

    The median over the stiller half of the frames (by the smaller of the backward and
    forward steps): the detected phase may include a frame or two of the foot arriving or
    leaving, which would pull a plain median off the planted point in a short phase.  A
    phase of 3 frames or fewer takes its lowest frame.
    """
    if len(q) < 4:
        # Too few frames to tell still from moving by steps (in a 2-frame phase both
        # frames have the same step): the planted frame is the lowest one, the arriving or
        # leaving foot is above it.
        return q[int(np.argmin(q[:, 1]))]
    step = np.linalg.norm(np.diff(q, axis=0), axis=1)
    rest = np.minimum(np.concatenate([step[:1], step]), np.concatenate([step, step[-1:]]))
    still = rest <= np.median(rest)
    return np.median(q[still], axis=0)


def footprint(q, tol):
    """Planted position ``(3,)`` of a joint over a phase ``q (n, 3)``, and how many frames gave it.

    Start from :func:`_anchor` (robust to a frame or two of the foot arriving or leaving),
    then take the mean of the frames within ``tol`` of the estimate, twice: under noise the
    mean of all planted frames is the efficient estimate (a median of the stiller half
    has ~3 times its variance in a short phase), and the count says how uncertain it is.
    """
    a = _anchor(q)
    m = 1
    for _ in range(2):
        sel = np.linalg.norm(q - a, axis=1) <= tol
        if not sel.any():
            break
        a, m = q[sel].mean(axis=0), int(sel.sum())
    return a, m


def _contact_joint(pos, cols, frame, tol):
    """The joint that decides a phase end: among the foot's distal joints whose height at
    ``frame`` is within ``tol`` of the lowest (on the ground together), the most distal.

    The lowest joint alone is a coin toss under noise when two joints stand on the ground
    (a digitigrade's phalanx joint and toe), and the most distal one is the one in contact
    longest: the last to leave at lift-off (the toe rolls off after the knuckle), the first
    down at touchdown unless another joint is clearly lower (a heel strike)."""
    ys = pos[frame, cols, 1]
    on = np.flatnonzero(ys <= ys.min() + tol)
    return int(cols[on[-1]])


def refine_tolerance(leg_length: float, noise: float) -> float:
    """Distance (metres) within which a joint counts as still at its planted position."""
    return max(EPS_FLOOR_REL * leg_length, K_EPS * noise)


def refine_boundaries(motion, signals: FootSignals, contact, height: float, noise: float):
    """Move each phase's touchdown and lift-off to where the foot really stops / starts moving.

    The speed test is decided frame by frame, so it marks a foot that has just begun to
    leave (or has almost landed) as still.  For every phase end not cut by the clip, take
    the joint that decides it (:func:`_contact_joint`), its planted position and how many
    frames gave it (:func:`footprint`), and scan from the planted frame nearest the middle of
    the phase outwards, up to ``max(REFINE_MIN_REACH, REFINE_REACH_S * fps)`` frames past the
    detected end: see :func:`_refine_end`, with the tolerance :func:`refine_tolerance` scaled
    by ``sqrt(1 + 1/m)`` for the footprint's own uncertainty (``m`` frames).  Frames added
    to a phase must be below ``h``; a phase never grows into its neighbour.

    Parameters
    ----------
    motion : Motion
    signals : FootSignals
    contact : ndarray of bool, shape (F, 4)
        Phases after the clean-up.
    height : float
        h (metres).
    noise : float
        Estimated position noise (metres).

    Returns
    -------
    contact : ndarray of bool, shape (F, 4)
    moved : int
        How many phase ends moved.
    """
    pos = motion.positions
    n = pos.shape[0]
    L = signals.mean_leg_length
    reach = max(REFINE_MIN_REACH, int(np.ceil(REFINE_REACH_S * signals.fps)))
    eps0 = refine_tolerance(L, noise)
    n_post = max(4, int(round(HINGE_POST_S * signals.fps)))
    out = np.asarray(contact, dtype=bool).copy()
    moved = 0
    for k in range(out.shape[1]):
        ph = phases_from_mask(contact[:, k])
        low = signals.height[:, k] < height
        cols = np.asarray(signals.distal_joints[k])
        for i, (s, e) in enumerate(ph):
            if e - s < 2:
                continue
            for side in ("liftoff", "touchdown"):
                if (side == "liftoff" and e >= n) or (side == "touchdown" and s <= 0):
                    continue
                j = _contact_joint(pos, cols, e - 1 if side == "liftoff" else s, eps0)
                q = pos[s:e, j]
                anchor, m = footprint(q, eps0)
                eps = eps0 * np.sqrt(1.0 + 1.0 / m)
                # Scan from a planted frame: the middle one unless it is off the footprint
                # (a 2-frame phase whose second frame is leaving), then the nearest one.
                d = np.linalg.norm(q - anchor, axis=1)
                c = (e - s) // 2 if d[(e - s) // 2] <= eps else int(np.argmin(d))
                c += s
                if side == "liftoff":
                    stop = min(n, e + reach, ph[i + 1][0] if i + 1 < len(ph) else n)
                    cnt = _refine_end(pos[c:stop, j], anchor, eps, n_post)
                    new_e = e if cnt is None else c + cnt
                    if new_e != e and new_e > s and (new_e < e or low[e:new_e].all()):
                        out[min(e, new_e):max(e, new_e), k] = new_e > e
                        moved += 1
                else:
                    start = max(0, s - reach, ph[i - 1][1] if i else 0)
                    cnt = _refine_end(pos[start:c + 1, j][::-1], anchor, eps, n_post)
                    new_s = s if cnt is None else c + 1 - cnt
                    if new_s != s and new_s < e and (new_s > s or low[new_s:s].all()):
                        out[min(s, new_s):max(s, new_s), k] = new_s < s
                        moved += 1
    return out, moved


def isolated_supports(motion, signals: FootSignals, contact, height: float, noise: float):
    """Supports of a single frame that the speed test cannot see, from a sub-frame model.

    At a low frame rate a short stance (a gallop's fore stance at 24 fps) may hold the foot
    still at exactly one frame ``t``, with both neighbours moving: both one-sided steps are
    partly motion, so the rest speed is above ``v``.  Such a frame is recognised by what a
    planted point does between frames.  Model: the foot, the joint lowest at ``t``, moves at
    the speed of the step before (``|p[t-1] - p[t-2]|`` per frame), stops at ``p[t]`` for a
    while, and leaves at the speed of the step after (``|p[t+2] - p[t+1]|``); then the steps
    next to ``t`` are shortened by the time spent at rest, and

        a = 1 - |p[t] - p[t-1]| / |p[t-1] - p[t-2]|      (rest before t, in frames)
        b = 1 - |p[t+1] - p[t]| / |p[t+2] - p[t+1]|      (rest after t)

    A foot passing through ``p[t]`` without stopping (a swing brushing the ground, a toe
    dragged in swing) keeps its speed, so ``a`` and ``b`` are ~0 (negative at the fastest
    point of a swing).  A frame is added when

    * it is isolated: neither it nor its neighbours are in support;
    * the lowest point is at ground level, within ``refine_tolerance`` above the foot's
      planted level (the median height of its detected supports; 0 without any), below
      ``h``, and not higher than at either neighbour (the foot is down at ``t``);
    * ``a > 0``, ``b > 0`` (it slowed into ``t`` and sped up out of it) and the rest
      ``a + b >= ISOLATED_REST_MIN`` frames.

    Next to the clip ends (``t = 1``, ``t = F - 2``) the missing outer step is the one on
    the other side (the foot leaves as fast as it came); at the first and last frame only
    one side is seen, and its rest counts twice (the clip may cut a phase, as the clean-up
    assumes too).  The constant is in frames of rest and the tolerances in noise sigmas
    and leg lengths, so the rule reads the same at any frame rate, size and noise level.

    Parameters
    ----------
    motion : Motion
    signals : FootSignals
    contact : ndarray of bool, shape (F, 4)
        Supports found so far.
    height : float
        h (metres).
    noise : float
        Estimated position noise (metres).

    Returns
    -------
    ndarray of bool, shape (F, 4)
        The frames to add (all False with fewer than 4 frames).
    """
    c = np.asarray(contact, dtype=bool)
    n = c.shape[0]
    if n < 4:
        return np.zeros_like(c)
    h = signals.height
    tol = refine_tolerance(signals.mean_leg_length, noise)
    level = np.array([np.median(h[c[:, k], k]) if c[:, k].any() else 0.0 for k in range(4)])
    t = np.arange(n)
    j = signals.lowest_joint                                      # (F, 4) joint lowest at t
    pos = motion.positions

    def step(u, w):                                               # |p[w] - p[u]| of joint j
        u, w = np.clip(u, 0, n - 1), np.clip(w, 0, n - 1)
        return np.linalg.norm(pos[w[:, None], j] - pos[u[:, None], j], axis=-1)

    s_in, s_out = step(t - 1, t), step(t, t + 1)
    # The outer steps; next to the clip ends (t = 1, t = F - 2) the missing one is taken
    # from the other side (the foot is assumed to leave as fast as it came, or to have come
    # as fast as it leaves).
    s_before = np.where((t >= 2)[:, None], step(t - 2, t - 1), step(t + 1, t + 2))
    s_after = np.where((t <= n - 3)[:, None], step(t + 1, t + 2), step(t - 2, t - 1))
    with np.errstate(divide="ignore", invalid="ignore"):
        a = np.where(s_before > 0, 1.0 - s_in / s_before, 0.0)
        b = np.where(s_after > 0, 1.0 - s_out / s_after, 0.0)
    has_a, has_b = (t >= 1)[:, None], (t <= n - 2)[:, None]
    # At the first / last frame only one side is seen: it counts twice (the hidden side
    # rests as long in expectation).
    rest = np.where(has_a, a, b) + np.where(has_b, b, a)
    prev, nxt = np.maximum(t - 1, 0), np.minimum(t + 1, n - 1)
    cand = (~c & ~c[prev] & ~c[nxt]
            & (h <= level[None, :] + tol) & (h < height)
            & (h <= h[prev]) & (h <= h[nxt])
            & (~has_a | (a > 0)) & (~has_b | (b > 0)) & (rest >= ISOLATED_REST_MIN))
    return cand


def detect(motion, rig: QuadrupedRig, *, height=None, speed=None, ground=None,
           min_phase=None, min_gap=None, refine: bool = True, isolated: bool = True) -> SupportPhases:
    """Support phases of the four feet: ``height < h`` and ``rest speed < v``, cleaned up.

    Parameters
    ----------
    motion : Motion
        At least 2 frames.
    rig : QuadrupedRig
    height : float or str, optional
        ``h``: metres, or relative (``"0.06L"``, ``"6%L"``).  Default: proposed.
    speed : float or str, optional
        ``v``: m/s, or relative (``"0.4L/s"``).  Default: proposed.
    ground : float, optional
        Ground height (metres).  Default: estimated (:func:`estimate_ground`).
    min_phase, min_gap : float, optional
        Seconds.  Default: ``MIN_DURATION_REL * sqrt(L / g)`` each.
    refine : bool
        Refine each touchdown and lift-off (:func:`refine_boundaries`).
    isolated : bool
        Add the supports of a single frame that the speed test cannot see
        (:func:`isolated_supports`).

    Returns
    -------
    SupportPhases
        ``thresholds`` holds: ``height`` (m), ``speed`` (m/s), ``auto`` (both proposed),
        ``height_auto``, ``speed_auto``, ``height_rel`` (h / L), ``speed_rel`` (v / L, in
        1/s), ``leg_length`` (L, m), ``leg_lengths`` (per foot), ``noise`` (estimated
        position noise, m) and ``noise_source``, ``ground_auto``, ``min_phase_s``,
        ``min_gap_s``, ``min_phase_frames``, ``min_gap_frames``, ``refine``,
        ``refine_tolerance`` (m), ``refined_ends`` (how many phase ends moved),
        ``speed_measure`` and ``rule``.
    """
    sig = foot_signals(motion, rig, ground)
    L = sig.mean_leg_length
    h_user = parse_threshold(height, "height", L)
    v_user = parse_threshold(speed, "speed", L)
    tau = float(np.sqrt(L / GRAVITY))
    min_phase_s = MIN_DURATION_REL * tau if min_phase is None else _nonneg(min_phase, "min_phase")
    min_gap_s = MIN_DURATION_REL * tau if min_gap is None else _nonneg(min_gap, "min_gap")
    # A phase/gap is removed when it lasts less than the minimum: length / fps < min_s.
    min_phase_f = int(np.ceil(min_phase_s * sig.fps - 1e-9))
    min_gap_f = int(np.ceil(min_gap_s * sig.fps - 1e-9))

    def phases_for(noise):
        prop = propose_thresholds(sig, noise)
        h = prop["height"] if h_user is None else h_user
        v = prop["speed"] if v_user is None else v_user
        raw = (sig.height < h) & (sig.rest_speed < v)
        return h, v, clean_mask(raw, min_phase_f, min_gap_f)

    # Noise in two passes: first from second differences over every frame near the ground
    # (swing frames near the ground inflate it a little), then from the spread of the
    # planted feet in the phases that gives.
    noise = estimate_noise(motion, sig, sig.height < 0.5 * HEIGHT_REL * L)
    noise_source = "second differences near the ground"
    h, v, contact = phases_for(noise)
    planted, n_dev = estimate_noise_planted(motion, sig, contact)
    if n_dev >= NOISE_MIN_SAMPLES:
        noise, noise_source = planted, "spread of planted feet"
        h, v, contact = phases_for(noise)
    moved = 0
    if refine:
        contact, moved = refine_boundaries(motion, sig, contact, h, noise)
    n_isolated = 0
    if isolated:
        add = isolated_supports(motion, sig, contact, h, noise)
        n_isolated = int(add.sum())
        contact = contact | add
    thresholds = {
        "height": float(h), "speed": float(v),
        "auto": h_user is None and v_user is None,
        "height_auto": h_user is None, "speed_auto": v_user is None,
        "height_rel": float(h / L), "speed_rel": float(v / L),
        "leg_length": L, "leg_lengths": {f: float(x) for f, x in zip(FEET, sig.leg_length)},
        "noise": float(noise), "noise_source": noise_source, "ground_auto": sig.ground_auto,
        "min_phase_s": float(min_phase_s), "min_gap_s": float(min_gap_s),
        "min_phase_frames": min_phase_f, "min_gap_frames": min_gap_f,
        "refine": bool(refine), "refine_tolerance": float(refine_tolerance(L, noise)),
        "refined_ends": int(moved),
        "isolated": bool(isolated), "isolated_supports": n_isolated,
        "isolated_rest_min": ISOLATED_REST_MIN,
        "speed_measure": "rest speed: min of backward/forward frame differences of the lowest distal joint",
        "rule": (f"support iff height < h and rest speed < v; proposed h = max({HEIGHT_REL:g} L, "
                 f"{K_H:g} sigma), v = max({SPEED_REL:g} L/s, {K_V:g} sigma fps); gaps < min_gap filled, "
                 f"then phases < min_phase dropped; min_phase = min_gap = {MIN_DURATION_REL:g} sqrt(L/g); "
                 f"each touchdown / lift-off moved to where the contact joint leaves its footprint "
                 f"(tolerance max({EPS_FLOOR_REL:g} L, {K_EPS:g} sigma) x sqrt(1 + 1/m), hinge fit under "
                 f"noise, frames displaced > {K_VETO:g} sigma along the departure are off); an isolated "
                 f"frame at ground level is a support when the sub-frame model of a planted point "
                 f"finds >= {ISOLATED_REST_MIN:g} frame of rest around it"),
    }
    return SupportPhases(contact, sig.fps, sig.ground_height, thresholds)


def _nonneg(value, what) -> float:
    v = _finite(value, what)
    if v < 0:
        raise ValidationError(f"{what}: expected a duration >= 0 s, got {value!r}")
    return v
