"""Clips that are one loopable cycle, clips captured in place, and resting bodies.

* :func:`loop_travel` / :func:`is_cyclic`: a clip whose last pose equals its first (relative
  to the root's horizontal position, within the noise) is one cycle of a loop, as robotics
  and game clip libraries store them: analysed as cyclic (:func:`tile`), it has strides even
  when it holds a single one.
* :func:`tile`: the cycle repeated, the root's travel over one cycle added per copy, so that
  support detection and gait analysis see a steady motion with no cut at the clip ends.
* :func:`with_root_motion`: an in-place clip (the belt found by support detection: a
  constant velocity, or the ground's travel frame by frame) rebuilt as if captured on the
  ground: every joint moves on with the ground's travel.
* :func:`rest_frames`: frames where the body is stationary and lowered (sitting, lying).

Every number is relative to the leg length ``L`` or the noise estimate (docs/gait.md,
"Cycles, in-place clips and rest").
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

#: a cycle's last pose may differ from its first by at most max(CYCLE_TOL_REL L, CYCLE_K
#: sigma) at any joint (relative to the root's horizontal position)
CYCLE_TOL_REL = 0.01
CYCLE_K = 5.0
#: a cycle holds at least this many frames (two frames are no cycle)
CYCLE_MIN_FRAMES = 8
#: copies of the cycle analysed (the middle one is reported): enough for strides that start
#: anywhere in the cycle
TILE_COPIES = 3
#: rest: the root (pelvis) lower than REST_HEIGHT_REL of its leg's length above the ground
#: (a standing quadruped holds it at 0.8-0.95 L), and slower than REST_SPEED_REL L/s, for at
#: least REST_MIN_S seconds
REST_HEIGHT_REL = 0.55
REST_SPEED_REL = 0.2
REST_MIN_S = 1.0


def _horizontal(v):
    out = np.array(v, dtype=np.float64, copy=True)
    out[..., 1] = 0.0
    return out


def loop_travel(positions, root_index: int) -> np.ndarray:
    """Horizontal travel ``(3,)`` of the root from the first to the last frame."""
    p = np.asarray(positions, dtype=np.float64)
    return _horizontal(p[-1, root_index] - p[0, root_index])


def cycle_mismatch(positions, root_index: int) -> float:
    """Largest distance (metres) between a joint's position at the last frame and at the
    first, both relative to the root's horizontal position."""
    p = np.asarray(positions, dtype=np.float64)
    rel0 = p[0] - _horizontal(p[0, root_index])
    rel1 = p[-1] - _horizontal(p[-1, root_index])
    return float(np.max(np.linalg.norm(rel1 - rel0, axis=-1)))


def loop_turn(positions, root_index: int) -> float:
    """The heading change (radians, about the vertical) that best maps the first pose onto the
    last, both relative to the root's horizontal position (least squares over the joints)."""
    p = np.asarray(positions, dtype=np.float64)
    a = (p[0] - _horizontal(p[0, root_index]))[:, [0, 2]]
    b = (p[-1] - _horizontal(p[-1, root_index]))[:, [0, 2]]
    ok = np.all(np.isfinite(a), axis=1) & np.all(np.isfinite(b), axis=1)
    a, b = a[ok], b[ok]
    # rotation about Y maps (x, z) to (x cos + z sin, -x sin + z cos)
    return float(np.arctan2(np.sum(a[:, 1] * b[:, 0] - a[:, 0] * b[:, 1]), np.sum(a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1])))


def _turned(p, angle, about):
    """Positions ``p (..., 3)`` turned by ``angle`` about the vertical through ``about (3,)``."""
    c, s = np.cos(angle), np.sin(angle)
    q = np.array(p, dtype=np.float64, copy=True)
    x, z = q[..., 0] - about[0], q[..., 2] - about[2]
    q[..., 0], q[..., 2] = about[0] + c * x + s * z, about[2] - s * x + c * z
    return q


def loop_kind(positions, root_index: int, leg_length: float, noise: float = 0.0):
    """How the clip loops: ``(True, 0.0)`` when its last pose equals its first within
    ``max(CYCLE_TOL_REL L, CYCLE_K sigma)`` (relative to the root's horizontal position),
    ``(True, angle)`` when it does after turning by :func:`loop_turn` (a stride of a turning
    path: repeated, each copy turns by as much), else ``(False, 0.0)``; a clip under
    ``CYCLE_MIN_FRAMES`` frames never loops."""
    p = np.asarray(positions)
    if p.shape[0] < CYCLE_MIN_FRAMES:
        return False, 0.0
    tol = max(CYCLE_TOL_REL * leg_length, CYCLE_K * noise)
    if cycle_mismatch(p, root_index) <= tol:
        return True, 0.0
    angle = loop_turn(p, root_index)
    first = _turned(p[0] - _horizontal(p[0, root_index]), angle, np.zeros(3))
    turned = float(np.max(np.linalg.norm(p[-1] - _horizontal(p[-1, root_index]) - first, axis=-1)))
    return (True, angle) if turned <= tol else (False, 0.0)


def is_cyclic(positions, root_index: int, leg_length: float, noise: float = 0.0) -> bool:
    """True when the clip loops (:func:`loop_kind`: its last pose equals its first within
    ``max(CYCLE_TOL_REL L, CYCLE_K sigma)``, turned or not), with at least
    ``CYCLE_MIN_FRAMES`` frames."""
    return loop_kind(positions, root_index, leg_length, noise)[0]


def tile(motion, root_index: int, copies: int = TILE_COPIES, turn: float = 0.0):
    """The cycle ``motion`` (last frame = first frame + travel) repeated ``copies`` times.

    Frames ``0 .. P-1`` of copy ``k`` are the clip's frames ``0 .. P-1`` moved by ``k`` times
    the root's horizontal travel over the cycle; the last frame of the last copy closes it.
    With ``turn`` (radians, :func:`loop_kind`), each copy is the previous one turned by
    ``turn`` about the vertical through the root's first position and moved onto its last
    (a turning path's strides).

    Returns
    -------
    motion : Motion
        ``copies * P + 1`` frames (``P = n_frames - 1``), positions only.
    offset : int
        Frame of the tiled motion where the middle copy starts (``P * (copies // 2)``).
    """
    p = motion.positions
    per = p.shape[0] - 1
    travel = loop_travel(p, root_index)
    if turn:
        r0, r1 = _horizontal(p[0, root_index]), _horizontal(p[-1, root_index])
        q, copy = [p], p
        for _ in range(copies - 1):                     # a few copies
            copy = _turned(copy, turn, r0) - r0 + r1
            q.append(copy)
        parts = [c[:per] for c in q] + [q[-1][per:per + 1]]
    else:
        parts = [p[:per] + k * travel for k in range(copies)]
        parts.append(p[per:per + 1] + (copies - 1) * travel)
    tiled = np.concatenate(parts, axis=0)
    return (replace(motion, positions=tiled, local_rotations=None, local_translations=None),
            per * (copies // 2))


def untile_contact(contact, n_frames: int, offset: int) -> np.ndarray:
    """The middle copy's supports ``(n_frames, 4)`` from supports of the tiled motion (its
    last frame is the first frame of the next copy: the same pose)."""
    c = np.asarray(contact, dtype=bool)
    return c[offset:offset + n_frames].copy()


def with_root_motion(motion, belt) -> "object":
    """An in-place clip rebuilt as if captured on the ground: every joint moves by minus the
    ground's travel (the stance feet, which swept backwards with the ground, now stand still).

    Parameters
    ----------
    belt : array_like, shape (3,) or (F, 3)
        The feet's velocity on a constant belt (m/s), as support detection reports it
        (``thresholds["belt_velocity"]``), or the ground's travel at each frame (metres, 0
        at frame 0: :func:`mkmquad.analysis.ground.clip_travel`, for a ground that moves
        frame by frame).
    """
    b = np.asarray(belt, dtype=np.float64)
    if b.ndim == 2:
        shift = -b.reshape(motion.n_frames, 3)
    else:
        v = b.reshape(3)
        t = np.arange(motion.n_frames) / float(motion.fps)
        shift = -(t[:, None] * v[None, :])
    return replace(motion, positions=motion.positions + shift[:, None, :], local_rotations=None,
                   local_translations=None)


def rest_frames(root, ground_height: float, leg_length: float, fps: float) -> np.ndarray:
    """Frames ``(F,)`` of rest: the root stationary (horizontal speed over one second below
    ``REST_SPEED_REL L/s``) and lowered (height above the ground below ``REST_HEIGHT_REL L``),
    in runs of at least ``REST_MIN_S`` seconds.

    Parameters
    ----------
    root : ndarray, shape (F, 3)
        Pelvis trajectory (metres, Y up).
    ground_height : float
        The ground under it (metres).
    leg_length : float
        Hind leg length (metres).
    """
    r = np.asarray(root, dtype=np.float64)
    n = r.shape[0]
    if n < 2:
        return np.zeros(n, dtype=bool)
    half = max(1, int(round(0.5 * fps)))
    i0 = np.clip(np.arange(n) - half, 0, n - 1)
    i1 = np.clip(np.arange(n) + half, 0, n - 1)
    d = r[i1] - r[i0]
    speed = np.hypot(d[:, 0], d[:, 2]) * fps / np.maximum(i1 - i0, 1)
    low = (r[:, 1] - ground_height) < REST_HEIGHT_REL * leg_length
    still = speed < REST_SPEED_REL * leg_length
    m = low & still
    # runs of at least REST_MIN_S
    dm = np.diff(np.concatenate(([0], m.astype(np.int8), [0])))
    starts, ends = np.flatnonzero(dm == 1), np.flatnonzero(dm == -1)
    out = np.zeros(n, dtype=bool)
    min_len = max(1, int(round(REST_MIN_S * fps)))
    for a, b in zip(starts, ends):            # a handful of runs per clip
        if b - a >= min_len or (a == 0 and b == n):
            out[a:b] = True
    return out
