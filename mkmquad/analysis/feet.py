"""Shared pieces of support detection: the feet's distal joints, leg lengths, thresholds.

Used by :mod:`mkmquad.analysis.stance` (what :func:`mkmquad.analysis.supports.detect` runs)
and :func:`mkmquad.analysis.supports.foot_signals`.  The constants and their reasons are in
``docs/supports.md``.
"""

from __future__ import annotations

import re

import numpy as np

from mkmquad.core.vocabulary import FEET, LEG_ROLES
from mkmquad.errors import RigError, ValidationError
from mkmquad.rigging import QuadrupedRig, check_rig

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
#: tolerance of a planted point: K_EPS sigma, at least EPS_FLOOR_REL leg lengths (so that
#: numerically clean data, sigma ~ 0, still has a tolerance above rounding)
K_EPS = 3.5
EPS_FLOOR_REL = 2e-4
#: rest, in frames, that the sub-frame model must find around an isolated frame at ground
#: level: a foot passing at constant speed gives 0; one frame interval is what a support
#: must last for the sampling to catch it for sure (a shorter one is seen only by chance),
#: and it asks a foot that merely slows down to lose more than half its speed on both sides.
ISOLATED_REST_MIN = 1.0
_REL_RE = re.compile(r"^\s*([-+0-9.eE]+)\s*(%?)\s*L\s*(/\s*s)?\s*$")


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
    """Skeleton indices ``(4, 3)`` of the distal (wrist/ankle), phalanx and extremity joints per foot.

    Feet without a phalanx joint repeat the extremity in the middle column, so the lowest
    point is always searched over exactly three columns (vectorized over feet).
    """
    out = np.zeros((4, 3), dtype=np.int64)
    for k, foot in enumerate(FEET):
        leg = rig.legs[foot]
        ext = _joint_index(motion, rig, leg["extremity"])
        ph = _joint_index(motion, rig, leg["phalanx"]) if "phalanx" in leg else ext
        out[k] = (_joint_index(motion, rig, leg["distal"]), ph, ext)
    return out


def distal_positions(motion, rig) -> np.ndarray:
    """Positions ``(F, 4, 3, 3)`` (metres, Y up) of :func:`distal_joints`: per frame, foot
    ``LF RF LH RH`` and joint (distal, phalanx, extremity)."""
    return np.take(motion.positions, distal_joints(motion, rig).ravel(), axis=1).reshape(motion.n_frames, 4, 3, 3)


def belt_travel(n: int, fps: float, velocity) -> np.ndarray:
    """The travel ``(n, 3)`` (metres) of a constant belt moving at ``velocity (3,)`` m/s, 0 at
    frame 0: ``velocity t`` at ``t = frame / fps``."""
    return (np.arange(n) / fps)[:, None] * np.asarray(velocity, dtype=np.float64).reshape(3)[None, :]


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


def height_above_floor(p, slope, level):
    """Height (metres) of points ``p (..., 3)`` (x, y, z; Y up) above the floor plane
    ``y = a x + b z + level`` (``slope (a, b)``; ``level`` broadcast against ``p[..., 1]``:
    a foot's contact level, or one per foot): what support detection compares with h."""
    a, b = slope
    return p[..., 1] - (a * p[..., 0] + b * p[..., 2]) - level


def _finite(value, what) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValidationError(f"{what}: expected a number, got {value!r}") from None
    if not np.isfinite(v):
        raise ValidationError(f"{what}: expected a finite number, got {value!r}")
    return v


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
                raise ValidationError(f"expected metres or a multiple of L, got {value!r}", option="height")
            if kind == "speed" and not m.group(3):
                raise ValidationError(f"expected m/s or a multiple of L/s, got {value!r}", option="speed")
            x = _finite(m.group(1), kind) * (0.01 if m.group(2) else 1.0)
            out = x * leg_length
        else:
            out = _finite(value, kind)
    else:
        out = _finite(value, kind)
    if out <= 0:
        raise ValidationError(f"{kind} threshold: expected a positive value, got {value!r}")
    return out


def refine_tolerance(leg_length: float, noise: float) -> float:
    """Distance (metres) within which a joint counts as still at its planted position."""
    return max(EPS_FLOOR_REL * leg_length, K_EPS * noise)


def _nonneg(value, what) -> float:
    v = _finite(value, what)
    if v < 0:
        raise ValidationError(f"{what}: expected a duration >= 0 s, got {value!r}")
    return v
