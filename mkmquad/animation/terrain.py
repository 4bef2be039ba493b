"""Adaptation of a decoded motion to uneven ground (docs/method.md §4.6).

:func:`mkmquad.normalized.decode` rebuilds a motion on a morphology over the flat ground it
was captured on; it has no hook for a ground height per footprint.  This module is
therefore a post-step on decoded positions (it calls decode's own reach rule,
:func:`~mkmquad.normalized.decode.fit_triangle`, and never edits ``normalized``):

1. **Footprints.** One per support phase and foot: horizontally the mean of the decoded
   extremity over the phase, dropped onto ``ground_height(x, z)`` plus the extremity's
   mean clearance over the flat ground during the phase (0 for a hoof tip on the
   ground).  During the phase the extremity is pinned on it.  In swing its offset from
   the decoded path blends (smoothstep) from the previous footprint's to the next one's,
   and it never goes below the terrain plus that clearance.
2. **Heights.** The report's rule, the animal as two bipeds: the bust may not be higher
   than ``hBust = min(h1, h2, h5)``, the pelvis than ``hRoot = min(h3, h4, h6)``.  ``h1 ..
   h4`` are the highest bust (fore feet) and pelvis (hind feet) from which each
   supporting foot's footprint is reachable with the leg at ``reach`` times its full
   length; ``h5``, ``h6`` are the original heights carried over the terrain: the decoded
   height plus the mean vertical footprint offset of the girdle's two feet (**[decision]**:
   "as close as possible to the original height" is read above the ground under the
   animal's feet, so it walks up a slope instead of folding its legs).  The lowering
   below ``h5``/``h6`` is smoothed like decode's (running maximum, then running mean over
   ``smooth`` seconds), so it is never less than needed.
3. **Body.** Every joint moves with the pelvis's vertical offset; then the front (bust,
   neck, head, shoulders, the spine joints between pelvis and bust) turns rigidly about
   the pelvis in its vertical plane until the bust is at its height: all bone lengths are
   kept (a vertical translation of the bust alone would stretch the back).  The turn also
   moves the shoulders horizontally a little: the bust's limit is the turn angle at which
   each supporting shoulder, moving on its circle about the pelvis, comes within reach of
   its footprint (closed form, per frame).
4. **Legs.** Rebuilt analytically on the new shoulder/hip and extremity (section 3.4): the
   sub-chain lengths ``a = |R W|``, ``b = |W E|`` of the decoded leg (its ``s1``, ``s2``)
   are fitted to the new limb length by ``fit_triangle``, then the wrist/ankle, elbow/knee
   and phalanx joint are the intersections of two spheres and the decoded leg's planes
   (turned with the front for the fore legs), by :func:`mkmquad.core.geometry.place`.
5. Unmapped joints follow their placement anchor rigidly: front or back part, or the leg
   segment they are anchored to (its frame: segment direction and plane).

Vectorized over frames and, with a leading axis on ``positions`` and ``contact``, over
animals.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.ndimage import maximum_filter1d, uniform_filter1d

from mkmquad.core.vocabulary import UP
from mkmquad.core.vocabulary import FEET, FORE, LEG_ROLES
from mkmquad.core.geometry import norm, place, plane_normal_or, segment_frame, unit
from mkmquad.errors import ValidationError
from mkmquad.normalized.decode import LOWER_SMOOTH_S, decode, fit_triangle
from mkmquad.normalized.model import Morphology, role_key
from mkmquad.normalized.reach import girdle_drop, highest_top, interval_means, support_intervals

#: passes of the pelvis lowering for fore feet out of the front's reach (secant steps on
#: what is still missing; a few suffice on a step)
PELVIS_ITERATIONS = 30
#: metres: a footprint this close to the leg's reach counts as reached
REACH_TOL = 1e-12


# --------------------------------------------------------------------------- geometry

def _rotation(axis, angle):
    """Rodrigues matrices ``(..., 3, 3)`` about unit ``axis`` by ``angle`` (radians)."""
    x, y, z = axis[..., 0], axis[..., 1], axis[..., 2]
    c, s = np.cos(angle), np.sin(angle)
    C = 1.0 - c
    return np.stack([np.stack([c + x * x * C, x * y * C - z * s, x * z * C + y * s], -1),
                     np.stack([y * x * C + z * s, c + y * y * C, y * z * C - x * s], -1),
                     np.stack([z * x * C - y * s, z * y * C + x * s, c + z * z * C], -1)], -2)


# --------------------------------------------------------------------------- phases

def _phase_tables(contact):
    """Per frame and foot: phase label, end of the previous phase, start of the next.

    Parameters
    ----------
    contact : ndarray of bool, (B, F, 4)

    Returns
    -------
    label : ndarray of int, (B, F, 4)
        1-based index of the phase holding the frame (phases started so far), 0 before
        the first; meaningful as a phase only where ``contact``.
    prev_end, next_start : ndarray of int, (B, F, 4)
        Exclusive end of the last phase before the frame (-1 if none) and first frame of
        the next phase (F if none).
    """
    B, F, _ = contact.shape
    c = contact.astype(np.int8)
    pad = np.concatenate([np.zeros((B, 1, 4), np.int8), c], axis=1)
    rise = np.diff(pad, axis=1) == 1                 # frame where a phase starts
    fall = np.diff(pad, axis=1) == -1                # frame right after a phase ends
    label = np.cumsum(rise, axis=1)
    t = np.arange(F)[None, :, None]
    prev_end = np.maximum.accumulate(np.where(fall, t, -1), axis=1)
    # The first start at or after each frame: for a swing frame (not in contact) that is
    # strictly after it, the next phase.
    nxt = np.where(rise, t, F)
    next_start = np.minimum.accumulate(nxt[:, ::-1], axis=1)[:, ::-1]
    return label, prev_end, next_start


@dataclass(frozen=True)
class TerrainResult:
    """A decoded motion adapted to the terrain.

    Attributes
    ----------
    positions : ndarray, (..., F, J, 3)
        Metres, Y up, in the skeleton's order.
    skeleton : Skeleton
    targets : ndarray, (..., F, 4, 3)
        Extremity targets: the footprint during each support phase, the blended swing
        path otherwise (``LF RF LH RH``).
    footprint_clearance : ndarray, (..., F, 4)
        Clearance of the footprint above the terrain (NaN outside support).
    bust_height, pelvis_height : ndarray, (..., F)
        Final heights (Y) of the bust and pelvis joints.
    follow : ndarray, (..., F, 2)
        Vertical offset given by the terrain (mean footprint offset of the fore / hind
        feet): ``h5 - bust``, ``h6 - pelvis`` of the decoded motion.
    lowering : ndarray, (..., F, 2)
        How far below ``h5`` / ``h6`` the bust / pelvis went (metres, >= 0).
    needed : ndarray, (..., F, 2)
        The raw lowering the reach rule asked for (before smoothing).
    unreachable : ndarray of bool, (..., F, 4)
        Support frames whose footprint is horizontally out of reach (the foot then stops
        at the leg's length).
    report : dict
    """

    positions: np.ndarray
    skeleton: object
    targets: np.ndarray
    footprint_clearance: np.ndarray
    bust_height: np.ndarray
    pelvis_height: np.ndarray
    follow: np.ndarray
    lowering: np.ndarray
    needed: np.ndarray
    unreachable: np.ndarray
    report: dict = field(default_factory=dict)


# --------------------------------------------------------------------------- joints

FRONT_SPINE = ("bust", "neck", "head")


def _classify(morph: Morphology):
    """Which joints move how: mapped roles, front/back parts, leg-anchored joints.

    Returns
    -------
    dict
        ``index`` (role key -> joint index), ``front`` / ``back`` (lists of joint indices
        moved rigidly with each part), ``legs`` ({joint index: (foot, a_role, b_role,
        plane kind, anchor role)} for unmapped joints that follow a leg segment).
    """
    skel = morph.skeleton
    index = {}
    for key in morph.role_keys():
        index[key] = skel.index(morph.joint_name(key))
    pelvis, bust = index["spine/pelvis"], index["spine/bust"]
    path = skel.chain(bust)
    between = set(path[path.index(pelvis) + 1:]) if pelvis in path else set()
    leg_roots = {index[role_key(f, "root")]: f for f in FEET}
    front, back, legs = [], [], {}
    for key, j in index.items():
        part, role = key.split("/")
        if part == "spine":
            (front if role in FRONT_SPINE else back).append(j)
        elif role == "root":
            (front if part in FORE else back).append(j)
    mapped = set(index.values())
    anchors = dict(zip(morph.placement.joints, morph.placement.anchor))
    for j, name in enumerate(skel.names):
        if j in mapped:
            continue
        ka = anchors.get(name)
        chain = skel.chain(j)
        if ka is None:
            # not placed (should not happen for a decoded skeleton): by hierarchy
            (front if (bust in chain or j in between) else back).append(j)
            continue
        part, role = ka.split("/")
        if part != "spine":
            root_j = index[role_key(part, "root")]
            if role != "root" or (root_j in chain[:-1]):
                roles = [r for r in LEG_ROLES if role_key(part, r) in index]
                k = roles.index(role)
                ra, rb = (roles[k], roles[k + 1]) if k + 1 < len(roles) else (roles[k - 1], roles[k])
                lower = "phalanx" if role_key(part, "phalanx") in index else "distal"
                legs[j] = (part, ra, rb, "mid" if ra in ("root", "mid") else lower, role)
            else:
                (front if part in FORE else back).append(j)
            continue
        in_front = j in between or (bust in chain and not any(r in chain for r in leg_roots)) or role in FRONT_SPINE
        (front if in_front else back).append(j)
    return {"index": index, "front": sorted(front), "back": sorted(back), "legs": legs}



def _check_options(ground_height, fps, reach, smooth) -> None:
    if not callable(ground_height):
        raise ValidationError("ground_height: expected a callable (x, z) -> y")
    if not (np.isfinite(fps) and fps > 0):
        raise ValidationError(f"fps: expected a positive number, got {fps!r}")
    if not (np.isfinite(reach) and 0 < reach <= 1):
        raise ValidationError(f"reach: expected a fraction of the leg length in (0, 1], got {reach!r}")
    if not (np.isfinite(smooth) and smooth >= 0):
        raise ValidationError(f"smooth: expected seconds >= 0, got {smooth!r}")


def _batches(positions, contact, n_joints):
    """``positions`` as ``(B, F, J, 3)`` and ``contact`` as ``(B, F, 4)``, with the lead shape."""
    P0 = np.asarray(positions, dtype=np.float64)
    if P0.ndim < 3 or P0.shape[-2:] != (n_joints, 3):
        raise ValidationError(f"positions: expected shape (..., n_frames, {n_joints}, 3), got {P0.shape}")
    lead, F = P0.shape[:-3], P0.shape[-3]
    P = P0.reshape((-1, F, n_joints, 3))
    c = np.asarray(contact, dtype=bool)
    if c.shape[-2:] != (F, 4):
        raise ValidationError(f"contact: expected shape (..., {F}, 4), got {c.shape}")
    return P, np.broadcast_to(c, lead + (F, 4)).reshape(P.shape[0], F, 4), lead


def _checked_ground(ground_height):
    """``ground_height`` broadcast to its input's shape, refusing non-finite heights."""
    def ground(x, z):
        y = np.asarray(ground_height(x, z), dtype=np.float64)
        if y.shape != np.shape(x):
            y = np.broadcast_to(y, np.shape(x))
        if not np.all(np.isfinite(y)):
            raise ValidationError("ground_height: returned a non-finite height")
        return y
    return ground


def _footprints(E, c, ground, flat_ground):
    """Step 1: the footprint of each support phase and the extremity targets.

    Parameters
    ----------
    E : ndarray, (B, F, 4, 3)
        Decoded extremities.
    c : ndarray of bool, (B, F, 4)
    ground : callable
        Checked ``ground(x, z) -> y``.
    flat_ground : float

    Returns
    -------
    target : ndarray, (B, F, 4, 3)
        The footprint in support, the blended swing path otherwise.
    clearance : ndarray, (B, F, 4)
        The footprint's clearance above the terrain in support, NaN in swing.
    """
    Bn, F, _ = c.shape
    _, prev_end, next_start = _phase_tables(c)
    # the mean extremity over each support phase, on every frame of it (normalized.reach)
    start, end = support_intervals(np.moveaxis(c, 1, 0))
    mean = np.moveaxis(interval_means(np.moveaxis(E, 1, 0), start, end), 0, 1)     # (B, F, 4, 3)
    clear = np.where(c, mean[..., 1] - flat_ground, 0.0)                           # (B, F, 4)
    fp_at = mean.copy()
    fp_at[..., 1] = np.where(c, ground(mean[..., 0], mean[..., 2]) + clear, mean[..., 1])
    # Offset of the target from the decoded extremity at the first and last frame of a
    # phase (pinned: the same footprint throughout it).
    delta_in = fp_at - E
    t = np.arange(F)[None, :, None]
    bidx = np.arange(Bn)[:, None, None]
    fidx = np.arange(4)[None, None, :]
    has_prev = prev_end >= 1
    has_next = next_start < F
    pe = np.clip(prev_end - 1, 0, F - 1)                      # last frame of the previous phase
    ns = np.clip(next_start, 0, F - 1)                         # first frame of the next phase
    d_prev = delta_in[bidx, pe, fidx]
    d_next = delta_in[bidx, ns, fidx]
    gap = (next_start - prev_end + 1).astype(np.float64)
    s = np.clip((t - prev_end + 1) / np.where(gap > 0, gap, 1.0), 0.0, 1.0)
    wgt = s * s * (3.0 - 2.0 * s)
    wgt = np.where(has_prev & has_next, wgt, np.where(has_next, 1.0, 0.0))
    delta_sw = (1.0 - wgt)[..., None] * d_prev + wgt[..., None] * d_next
    none = ~(has_prev | has_next) & ~c
    delta_sw = np.where(none[..., None], 0.0, delta_sw)
    target = np.where(c[..., None], fp_at, E + delta_sw)
    # Swing: never below the terrain plus the smaller clearance of the two phases around.
    c_prev = clear[bidx, pe, fidx]
    c_next = clear[bidx, ns, fidx]
    floor_c = np.where(has_prev & has_next, np.minimum(c_prev, c_next), np.where(has_prev, c_prev, c_next))
    floor_c = np.where(has_prev | has_next, floor_c, 0.0)
    floor = ground(target[..., 0], target[..., 2]) + floor_c
    target[..., 1] = np.where(c, target[..., 1], np.maximum(target[..., 1], floor))
    return target, np.where(c, clear, np.nan)


def _smooth_drop(drop, win):
    """Running maximum then running mean over ``2 win + 1`` frames (never below ``drop``)."""
    if win <= 0:
        return drop
    k = 2 * win + 1
    return uniform_filter1d(maximum_filter1d(drop, size=k, axis=1, mode="nearest"), size=k, axis=1,
                            mode="nearest")


@dataclass(frozen=True)
class _Front:
    """The front part turning about the pelvis: its joints and the fore feet's needs."""

    i_pelvis: int
    i_bust: int
    joints: list          # joint indices of the front part
    shoulders: tuple      # positions of the two shoulders in ``joints``
    target: np.ndarray    # (B, F, 4, 3) extremity targets
    contact: np.ndarray   # (B, F, 4)
    totals: np.ndarray    # (4,) reach of each leg
    h5: np.ndarray        # (B, F) the bust's original height over the terrain


def _front_limit(Q, fr: _Front):
    """The front's turn about the pelvis of ``Q`` and the highest bust it allows.

    Each shoulder moves on a circle about the pelvis (axis ``axis``, horizontal, across the
    back): in the turn's plane (hu, UP) it is at polar angle phi, its footprint at psi, and
    |S - E|² = r_s² + rho² + (a_s - a_E)² - 2 r_s rho cos(phi - psi), so the angle at which
    it comes within reach is closed-form.

    Returns
    -------
    geometry : tuple
        (pelvis, base front joints, |pelvis bust|, axis, elevation of pelvis -> bust).
    y_ok : ndarray (B, F)
        Highest bust height (<= h5) with every supporting fore foot in reach.
    short : ndarray (B, F, 2)
        Metres still missing where no turn brings a footprint within reach (else 0).
    """
    h5, c = fr.h5, fr.contact
    C = Q[:, :, fr.i_pelvis]
    base = Q[:, :, fr.joints]
    v = Q[:, :, fr.i_bust] - C
    length = norm(v)
    flat = v * np.array([1.0, 0.0, 1.0])
    hu, _ = unit(flat, fallback=np.array([0.0, 0.0, 1.0]))
    axis, _ = unit(np.cross(hu, UP), fallback=np.array([-1.0, 0.0, 0.0]))
    theta0 = np.arctan2(v[..., 1], norm(flat))
    ang5 = np.arcsin(np.clip((h5 - C[..., 1]) / np.where(length > 0, length, 1.0), -1.0, 1.0)) - theta0
    ang = ang5.copy()
    short = np.zeros(h5.shape + (2,))
    for k in range(2):
        S0 = base[:, :, fr.shoulders[k]] - C
        Ek = fr.target[:, :, k] - C
        a_s, a_e = np.einsum("bfi,bfi->bf", S0, axis), np.einsum("bfi,bfi->bf", Ek, axis)
        s1, s2 = np.einsum("bfi,bfi->bf", S0, hu), S0[..., 1]
        p1, p2 = np.einsum("bfi,bfi->bf", Ek, hu), Ek[..., 1]
        r_s, rho = np.hypot(s1, s2), np.hypot(p1, p2)
        off = r_s ** 2 + rho ** 2 + (a_s - a_e) ** 2
        with np.errstate(invalid="ignore", divide="ignore"):
            kappa = np.where((r_s > 0) & (rho > 0), (off - fr.totals[k] ** 2) / (2.0 * r_s * rho), -np.inf)
        psi, beta = np.arctan2(p2, p1), np.arccos(np.clip(kappa, -1.0, 1.0))
        phi5 = np.arctan2(s2, s1) + ang5
        inside = np.cos(phi5 - psi) >= kappa
        # turning down from phi5, the shoulder enters the reachable arc at psi + beta
        # (with kappa > 1 the arc is empty: psi, the nearest the turn gets)
        down = np.mod(phi5 - (psi + beta), 2.0 * np.pi)
        need = c[:, :, k] & ~inside
        ang = np.where(need, np.minimum(ang, ang5 - down), ang)
        closest = np.sqrt(np.maximum(off - 2.0 * r_s * rho, 0.0))
        short[..., k] = np.where(c[:, :, k] & (kappa > 1.0), closest - fr.totals[k], 0.0)
    y_ok = C[..., 1] + length * np.sin(np.clip(theta0 + ang, -0.5 * np.pi, 0.5 * np.pi))
    return (C, base, length, axis, theta0), np.minimum(y_ok, h5), short


def _lower_pelvis(P, need_hind, h6, pelvis_y0, win, fr: _Front):
    """Steps 2-3 for the pelvis: lowered for its hind feet, then further where no turn of the
    front brings a fore footprint within reach (fore feet far below the hind ones: a step
    down), by what is missing, until one does.

    Secant steps per frame: lowering the pelvis by x brings the front's nearest approach
    closer by about x times the slope of the gap to the footprint (1 when it is below).

    Returns
    -------
    Q : ndarray, (B, F, J, 3)
        Every joint moved with the pelvis's vertical offset.
    front : tuple
        What :func:`_front_limit` gives on ``Q``.
    need_p, drop_p : ndarray, (B, F)
        Raw and smoothed lowering of the pelvis below ``h6``.
    """
    extra = np.zeros_like(need_hind)
    prev = None
    for _ in range(PELVIS_ITERATIONS):
        need_p = need_hind + extra
        drop_p = _smooth_drop(need_p, win)
        dy_p = (h6 - drop_p) - pelvis_y0                       # every joint moves by it
        Q = P + dy_p[:, :, None, None] * UP
        front = _front_limit(Q, fr)
        miss = front[2].max(axis=-1)
        if not np.any(miss > REACH_TOL):
            break
        slope = np.ones_like(miss)
        if prev is not None:
            dx = extra - prev[0]
            with np.errstate(invalid="ignore", divide="ignore"):
                slope = np.where(dx > 0, (prev[1] - miss) / np.where(dx > 0, dx, 1.0), 1.0)
            slope = np.clip(slope, 0.05, 1.0)
        prev = (extra, miss)
        extra = extra + np.where(miss > REACH_TOL, miss / slope + REACH_TOL, 0.0)
    return Q, front, need_p, drop_p


def _turn(geometry, target_y):
    """The front joints turned about the pelvis so that the bust is at ``target_y``."""
    pelvis, base_front, length, axis, theta0 = geometry
    dy = np.clip(target_y - pelvis[..., 1], -length, length)
    ang = np.arcsin(dy / np.where(length > 0, length, 1.0)) - theta0
    Rm = _rotation(axis, ang)                               # (B, F, 3, 3)
    moved = pelvis[:, :, None] + np.einsum("bfij,bfkj->bfki", Rm, base_front - pelvis[:, :, None])
    return moved, Rm


def _body_on_footprints(P, target, c, cls, totals, win):
    """Steps 2-3: the pelvis lowered for its hind feet (and the fore ones out of any turn's
    reach), then the front turned about it for the bust; every other joint moves with the
    pelvis.

    Returns
    -------
    out : ndarray, (B, F, J, 3)
        The moved joints (legs still to rebuild).
    Rm : ndarray, (B, F, 3, 3)
        The front's turn.
    follow : ndarray, (B, F, 2)
        Vertical footprint offset of the fore / hind feet.
    needed, lowering : tuple of ndarray (B, F)
        Bust and pelvis: raw and smoothed lowering below ``h5`` / ``h6``.
    unreachable : tuple of ndarray of bool
        Fore (B, F, 2) and hind (B, F, 2) support frames out of reach.
    """
    ix, front = cls["index"], cls["front"]
    roots = [ix[role_key(f, "root")] for f in FEET]
    i_pelvis, i_bust = ix["spine/pelvis"], ix["spine/bust"]
    delta = target - P[:, :, [ix[role_key(f, "extremity")] for f in FEET]]
    follow = np.stack([delta[..., :2, 1].mean(axis=-1), delta[..., 2:, 1].mean(axis=-1)], axis=-1)
    pelvis_y0 = P[:, :, i_pelvis, 1]
    h6 = pelvis_y0 + follow[..., 1]
    hips = P[:, :, roots[2:]]
    # the pelvis y at which each hip reaches its footprint (normalized.reach: decode's rule)
    lim_p, unr_h = highest_top(hips, target[:, :, 2:], c[:, :, 2:], totals[2:], pelvis_y0[..., None])
    need_hind = girdle_drop(h6, lim_p)
    h5 = P[:, :, i_bust, 1] + follow[..., 0]
    fr = _Front(i_pelvis, i_bust, front, (front.index(roots[0]), front.index(roots[1])), target, c, totals, h5)
    Q, (geom, y_ok, short), need_p, drop_p = _lower_pelvis(P, need_hind, h6, pelvis_y0, win, fr)
    need_b = np.maximum(h5 - y_ok, 0.0)
    moved, Rm = _turn(geom, h5 - _smooth_drop(need_b, win))
    out = Q.copy()
    out[:, :, front] = moved
    drop_b = h5 - moved[:, :, front.index(i_bust), 1]
    return out, Rm, follow, (need_b, need_p), (drop_b, drop_p), (short > REACH_TOL, unr_h)


def _rebuild_leg(i, P, out, target, Rm, morphology, cls, lateral):
    """Step 4 for foot ``i``: its joints rebuilt on the new root and extremity target
    (written into ``out``, with the unmapped joints anchored on the leg).

    Returns
    -------
    ndarray of bool, (B, F)
        Frames whose limb length cannot be fitted (the foot stops at the leg's length).
    """
    foot, ix = FEET[i], cls["index"]
    roles = [r for r in LEG_ROLES if role_key(foot, r) in ix]
    J = {r: ix[role_key(foot, r)] for r in roles}
    R0, M0, W0, E0 = (P[:, :, J[r]] for r in ("root", "mid", "distal", "extremity"))
    fallback, _ = unit(lateral, fallback=np.array([1.0, 0.0, 0.0]))
    nw = plane_normal_or(E0 - R0, W0 - R0, fallback)
    nm = plane_normal_or(W0 - R0, M0 - R0, nw)
    has_ph = "phalanx" in J
    nph = plane_normal_or(E0 - W0, P[:, :, J["phalanx"]] - W0, nw) if has_ph else nw
    if foot in FORE:
        nw, nm, nph = (np.einsum("bfij,bfj->bfi", Rm, x) for x in (nw, nm, nph))
    R = out[:, :, J["root"]]
    Et = target[:, :, i]
    seg = morphology.segment_lengths[i]
    l3, l4 = (seg[2], seg[3]) if has_ph else (seg[2], 0.0)
    limb = norm(Et - R)
    a, b, ok = fit_triangle(norm(W0 - R0), norm(E0 - W0), limb, abs(seg[0] - seg[1]), seg[0] + seg[1],
                            abs(l3 - l4), l3 + l4)
    u, _ = unit(Et - R, fallback=np.array([0.0, -1.0, 0.0]))
    Et = np.where(ok[..., None], Et, R + u * (a + b)[..., None])
    W = place(R, Et - R, nw, a, b)
    new_leg = {"root": R, "mid": place(R, W - R, nm, seg[0], seg[1]), "distal": W, "extremity": Et}
    if has_ph:
        new_leg["phalanx"] = place(W, Et - W, nph, seg[2], seg[3])
    old = {r: P[:, :, J[r]] for r in roles}
    planes_old = {"mid": plane_normal_or(W0 - R0, M0 - R0, plane_normal_or(E0 - R0, W0 - R0, fallback)),
                  "distal": plane_normal_or(E0 - R0, W0 - R0, fallback)}
    planes_old["phalanx"] = (plane_normal_or(E0 - W0, P[:, :, J["phalanx"]] - W0, planes_old["distal"])
                             if has_ph else planes_old["distal"])
    planes_new = {"mid": nm, "distal": nw, "phalanx": nph}
    for r in roles:
        out[:, :, J[r]] = new_leg[r]
    # unmapped joints anchored on this leg: rigid in their segment's frame
    for j, (f, ra, rb, kind, anchor) in cls["legs"].items():
        if f != foot:
            continue
        F_old = segment_frame(old[rb] - old[ra], planes_old[kind])
        F_new = segment_frame(new_leg[rb] - new_leg[ra], planes_new[kind])
        local = np.einsum("bfji,bfj->bfi", F_old, P[:, :, j] - old[anchor])
        out[:, :, j] = new_leg[anchor] + np.einsum("bfij,bfj->bfi", F_new, local)
    return ~ok


def adapt_to_terrain(positions, morphology: Morphology, contact, ground_height, fps: float, *,
                     flat_ground: float = 0.0, reach: float = 1.0,
                     smooth: float = LOWER_SMOOTH_S) -> TerrainResult:
    """Put decoded positions on uneven ground.

    Parameters
    ----------
    positions : array_like, (..., F, J, 3)
        Decoded joint positions on ``morphology`` (``mkmquad.normalized.decode``), metres,
        Y up, in ``morphology.skeleton`` order; a leading axis holds several animals.
    morphology : Morphology
        The animal they are decoded on (roles, segment lengths, placement).
    contact : array_like of bool, (..., F, 4)
        Support per frame and foot (``LF RF LH RH``); broadcast against the animals.
    ground_height : callable
        ``ground_height(x, z) -> y``, vectorized (arrays in, same shape out).
    fps : float
    flat_ground : float
        Height (Y) of the flat ground the positions stand on.
    reach : float
        Fraction of each leg's full length (sum of its segments) a supporting leg may
        extend to (the report: full length, 1).
    smooth : float
        Seconds of the lowering's smoothing window (0: none, the exact minimum).

    Returns
    -------
    TerrainResult
    """
    _check_options(ground_height, fps, reach, smooth)
    skel = morphology.skeleton
    P, c, lead = _batches(positions, contact, skel.n_joints)
    Bn, F = c.shape[:2]
    cls = _classify(morphology)
    ix = cls["index"]
    i_pelvis, i_bust = ix["spine/pelvis"], ix["spine/bust"]

    # ---- 1. footprints and extremity targets
    E = P[:, :, [ix[role_key(f, "extremity")] for f in FEET]]  # (B, F, 4, 3)
    target, clearance = _footprints(E, c, _checked_ground(ground_height), flat_ground)

    # ---- 2./3. heights, the body moved
    totals = morphology.leg_totals * reach                     # (4,)
    out, Rm, follow, (need_b, need_p), (drop_b, drop_p), (unr_f, unr_h) = _body_on_footprints(
        P, target, c, cls, totals, int(round(smooth * fps)))

    # ---- 4. legs
    lateral = P[:, :, ix[role_key(FEET[2], "root")]] - P[:, :, ix[role_key(FEET[3], "root")]]  # left - right hip
    unreachable = np.zeros((Bn, F, 4), dtype=bool)
    for i in range(4):
        unreachable[:, :, i] = c[:, :, i] & _rebuild_leg(i, P, out, target, Rm, morphology, cls, lateral)
        unreachable[:, :, i] |= (unr_h[..., i - 2] if i >= 2 else unr_f[..., i])

    shape = lead + (F,)
    report = {"lowering": {"bust": float(drop_b.max()) if drop_b.size else 0.0,
                           "pelvis": float(drop_p.max()) if drop_p.size else 0.0},
              "unreachable_frames": {f: int(np.count_nonzero(unreachable[..., i])) for i, f in enumerate(FEET)},
              "reach": float(reach), "smooth": float(smooth), "flat_ground": float(flat_ground)}
    return TerrainResult(
        positions=out.reshape(shape + out.shape[-2:]), skeleton=skel,
        targets=target.reshape(shape + (4, 3)),
        footprint_clearance=clearance.reshape(shape + (4,)),
        bust_height=out[:, :, i_bust, 1].reshape(shape), pelvis_height=out[:, :, i_pelvis, 1].reshape(shape),
        follow=follow.reshape(shape + (2,)),
        lowering=np.stack([np.maximum(drop_b, 0.0), drop_p], axis=-1).reshape(shape + (2,)),
        needed=np.stack([need_b, need_p], axis=-1).reshape(shape + (2,)),
        unreachable=unreachable.reshape(shape + (4,)), report=report)


def decode_on_terrain(nm, ground_height, morphology: Morphology | None = None, **kw) -> TerrainResult:
    """Decode a normalized motion (:func:`mkmquad.normalized.decode`) and adapt it to the terrain.

    ``morphology`` defaults to the source one (decoded without constraints, i.e. the
    captured joints); on another morphology decode's own constraints (flat-ground
    footprints, lowering) run first.  ``kw`` goes to :func:`adapt_to_terrain`; the flat
    ground is the motion's ``ground_height`` and the supports its constraints.
    """
    morph = nm.morphology if morphology is None else morphology
    pos, _ = decode(nm, morphology)
    kw.setdefault("flat_ground", nm.ground_height)
    return adapt_to_terrain(pos, morph, nm.supports.contact, ground_height, nm.fps, **kw)
