"""Analytic reconstruction of a normalized motion on a morphology (docs/method.md §3.4, 4.5, 4.6).

No inverse kinematics: every joint is the intersection of two spheres and a stored plane.
Order of the rebuild (all vectorized over frames):

1. root: pelvis = ``root_position * leg_length`` (+ ground), frames ``P``, ``B``, ``H``;
2. spine control points, then the links (shoulders, hips), then each leg's extremity
   ``E = R + leg_direction * s3 * sum(l)``;
3. on another morphology, the constraints (:func:`constrain`): footprints of every support
   phase, the bust and pelvis lowered where a footprint is out of reach
   (``hBust = min(h1, h2, h5)``, ``hRoot = min(h3, h4, h6)``), extremities pinned;
4. wrist/ankle: spheres ``(R, (l1 + l2) s1)`` and ``(E, (l3 + l4) s2)`` in the wrist
   plane; elbow/knee: spheres ``(R, l1)``, ``(W, l2)`` in the mid plane; phalanx joint:
   spheres ``(W, l3)``, ``(E, l4)`` in the phalanx plane;
5. unmapped joints from their placement: rigid in the frame of a mapped joint, plus the
   motion's per-frame ``placement_delta`` (times the target's leg length) where the target
   places the joint the same way -- exact on the source.
"""

from __future__ import annotations

import numpy as np

from mkmquad.core.contact import phases_from_mask
from mkmquad.core.vocabulary import FEET, FORE, LEG_ROLES
from mkmquad.core.kinematics import rest_positions
from mkmquad.core.rotations import matrix_from_quat
from mkmquad.errors import ValidationError
from mkmquad.core.vocabulary import UP
from mkmquad.core.geometry import apply, chain_apex, norm, place, spine_spline, unit
from mkmquad.normalized.target_bones import fit_bones
from mkmquad.normalized.model import SPINE_ORDER, SPINE_SEGMENTS, Morphology, NormalizedMotion, role_key
from mkmquad.normalized.morphology import (anchor_frame, base_point, make_spline_eval, spine_knots)
from mkmquad.normalized.reach import girdle_drop, highest_top, interval_means

#: seconds over which a pinned extremity's offset fades out before and after its phase
PIN_BLEND_S = 0.1
#: seconds of the window that smooths the bust/pelvis lowering (a running max, then a
#: running mean of the same width, so the smoothed lowering is never less than needed)
LOWER_SMOOTH_S = 0.1


def _frames(nm: NormalizedMotion):
    P = matrix_from_quat(nm.root_orientation)
    B = P @ matrix_from_quat(nm.bust_orientation)
    H = P @ matrix_from_quat(nm.head_orientation)
    return P, B, H


def mapped_positions(nm: NormalizedMotion, morph: Morphology, P=None) -> dict:
    """Pelvis, spine control points, links (shoulders, hips) and extremities, unconstrained.

    Returns
    -------
    dict
        Role key -> world positions ``(F, 3)`` for the morphology's spine roles, the four
        leg roots and the four extremities.
    """
    if P is None:
        P = matrix_from_quat(nm.root_orientation)
    n = nm.n_frames
    src = nm.morphology
    pos = {"spine/pelvis": nm.root_position * morph.leg_length + nm.ground_height * UP}
    # On another animal a segment that is one bone of its skeleton keeps that bone's length.
    bone = _one_bone(morph) if morph is not src else (lambda a, b: False)
    for k, (c, p) in enumerate(SPINE_SEGMENTS):
        if c not in morph.roles["spine"]:
            continue
        parent = pos[role_key("spine", p)]
        if np.isfinite(src.spine_lengths[k]) and np.isfinite(morph.spine_lengths[k]):
            scale = 1.0 if bone(morph.roles["spine"][p], morph.roles["spine"][c]) else nm.spine_scale[:, k, None]
            v = apply(P, nm.spine_direction[:, k] * scale) * morph.spine_lengths[k]
            if morph is not src:
                v = _within_reach(v, morph, morph.roles["spine"][p], morph.roles["spine"][c])
        else:
            # The target has a tail tip the motion does not: keep it where the target holds it.
            v = apply(P, np.broadcast_to(morph.spine_rest[k], (n, 3)))
        pos[role_key("spine", c)] = parent + v
    for i, foot in enumerate(FEET):
        top = pos[role_key("spine", "bust" if foot in FORE else "pelvis")]
        top_name = morph.roles["spine"]["bust" if foot in FORE else "pelvis"]
        scale = 1.0 if bone(top_name, morph.roles["legs"][foot]["root"]) else nm.link_scale[:, i, None]
        link = apply(P, nm.link_direction[:, i] * scale) * morph.link_lengths[i]
        if morph is not src:
            link = _within_reach(link, morph, top_name, morph.roles["legs"][foot]["root"])
        R = top + link
        pos[role_key(foot, "root")] = R
        pos[role_key(foot, "extremity")] = R + apply(P, nm.leg_direction[:, i] * nm.s3[:, i, None]) * morph.leg_totals[i]
    return pos


def _one_bone(morph: Morphology):
    """``(parent name, child name) -> bool``: the child hangs directly from the parent."""
    skel = morph.skeleton
    if skel.is_flat:
        return lambda a, b: False

    def test(a, b):
        return a in skel and b in skel and int(skel.parents[skel.index(b)]) == skel.index(a)
    return test


def _within_reach(v, morph: Morphology, a: str, b: str):
    """Vectors ``v`` (F, 3) from joint ``a`` to its descendant ``b``, their lengths clipped
    to what the target's bones between them can span (so those bones keep their lengths)."""
    skel = morph.skeleton
    if skel.is_flat or a not in skel or b not in skel:
        return v
    ia, j = skel.index(a), skel.index(b)
    bones = []
    while j >= 0 and j != ia:
        bones.append(float(np.linalg.norm(skel.offsets[j])))
        j = int(skel.parents[j])
    if j != ia or not bones:
        return v
    hi = sum(bones)
    lo = max(0.0, 2.0 * max(bones) - hi)
    d = np.linalg.norm(v, axis=-1)
    want = np.clip(d, lo, hi)
    return v * np.where(d > 0, want / np.where(d > 0, d, 1.0), 1.0)[:, None]


def spine_points(nm: NormalizedMotion, morph: Morphology):
    """Spine control points ``(K, F, 3)`` in ``SPINE_ORDER`` and their spline knots ``(K,)``."""
    pos = mapped_positions(nm, morph)
    order = [r for r in SPINE_ORDER if r in morph.roles["spine"]]
    lengths = {c: morph.spine_lengths[k] for k, (c, _) in enumerate(SPINE_SEGMENTS)}
    return np.stack([pos[role_key("spine", r)] for r in order]), spine_knots(lengths, order)


def spine_curve(nm: NormalizedMotion, n_points: int = 16, morphology: Morphology | None = None) -> np.ndarray:
    """Points along the spine + tail spline, head to tail, of the decoded posture.

    Parameters
    ----------
    nm : NormalizedMotion
    n_points : int
        Samples, evenly spaced in the spline parameter (chord length of the
        morphology's spine segments).
    morphology : Morphology, optional
        Default: the source morphology.

    Returns
    -------
    ndarray, shape (F, n_points, 3)
        Metres, world.
    """
    morph = nm.morphology if morphology is None else morphology
    pts, knots = spine_points(nm, morph)
    spline = spine_spline(pts, knots)
    u = np.linspace(knots[0], knots[-1], n_points)
    return np.moveaxis(spline(u), 0, 1)


def fit_triangle(a, b, limb, amin, amax, bmin, bmax):
    """Sub-chain lengths ``a`` (root->wrist), ``b`` (wrist->extremity) that can span ``limb``.

    Keeps the stored ``a``, ``b`` when the triangle closes; when the extremity is too far,
    both stretch in proportion (each at most fully extended); when it is too close the
    longer one shortens.  Each stays within what its two segments can span, so the
    elbow/knee and phalanx joints then keep the exact segment lengths.

    Returns
    -------
    a, b : ndarray
    reached : ndarray of bool
        False where even fully extended the leg cannot reach ``limb``.
    """
    # np.minimum/np.maximum rather than np.clip: the same values without np.clip's wrapper,
    # which costs more than the arithmetic in the runtime's per-frame call
    a = np.minimum(np.maximum(a, amin), amax)
    b = np.minimum(np.maximum(b, bmin), bmax)
    long = limb > a + b
    with np.errstate(invalid="ignore", divide="ignore"):
        lam = limb / (a + b)
    a2 = np.minimum(a * lam, amax)
    b2 = limb - a2
    over = b2 > bmax
    b2 = np.minimum(b2, bmax)
    a2 = np.where(over, np.minimum(limb - bmax, amax), a2)
    a = np.where(long, a2, a)
    b = np.where(long, b2, b)
    short = np.abs(a - b) > limb
    a_long = a > b
    a = np.where(short & a_long, np.minimum(np.maximum(b + limb, amin), amax), a)
    b = np.where(short & ~a_long, np.minimum(np.maximum(a + limb, bmin), bmax), b)
    reached = limb <= a + b + 1e-12 * np.maximum(limb, 1.0)
    return a, b, reached


def decode(nm: NormalizedMotion, morphology: Morphology | None = None, *, constraints: bool | None = None,
           return_report: bool = False):
    """Rebuild joint positions of a normalized motion.

    Parameters
    ----------
    nm : NormalizedMotion
    morphology : Morphology, optional
        Target animal.  Default: the source morphology, reproducing the captured joints
        (exactly for the mapped joints of a rigid skeleton).
    constraints : bool, optional
        Honour the support phases (pin extremities on their footprints, lower bust and
        pelvis where out of reach).  Default: on when ``morphology`` is given.
    return_report : bool
        Also return a dict with what the constraints did.

    Returns
    -------
    positions : ndarray, shape (F, J', 3)
        Metres, Y up, in the order of ``skeleton``.
    skeleton : Skeleton
        ``morphology.skeleton``.
    report : dict
        Only with ``return_report``.
    """
    out = _decode(nm, morphology, constraints)
    if return_report:
        return out["positions"], out["skeleton"], out["report"]
    return out["positions"], out["skeleton"]


def _decode(nm, morphology, constraints):
    retarget = morphology is not None
    morph = nm.morphology if morphology is None else morphology
    if constraints is None:
        constraints = retarget
    P, B, H = _frames(nm)
    pos = mapped_positions(nm, morph, P)
    report = {"constraints": bool(constraints), "retarget": retarget}
    if constraints:
        report.update(constrain(nm, morph, pos))
    normals = {}
    unreachable = {}
    n = nm.n_frames
    for kind in ("mid", "distal", "phalanx"):
        normals[kind] = np.full((n, 4, 3), np.nan)
    src_phalanx = nm.morphology.has_phalanx
    for i, foot in enumerate(FEET):
        froot = B if foot in FORE else P
        seg = morph.segment_lengths[i]
        R = pos[role_key(foot, "root")]
        E = pos[role_key(foot, "extremity")]
        nw = apply(froot, nm.plane_wrist[:, i])
        nmid = apply(froot, nm.plane_mid[:, i])
        has_ph = bool(morph.has_phalanx[i])
        nph = apply(froot, nm.plane_phalanx[:, i]) if src_phalanx[i] else nw
        a = morph.upper_lengths[i] * nm.s1[:, i]
        b = morph.lower_lengths[i] * nm.s2[:, i]
        limb = norm(E - R)
        if retarget:
            l3, l4 = (seg[2], seg[3]) if has_ph else (seg[2], 0.0)
            a, b, reached = fit_triangle(a, b, limb, abs(seg[0] - seg[1]), seg[0] + seg[1], abs(l3 - l4), l3 + l4)
            unreachable[foot] = int(np.count_nonzero(~reached))
            if not reached.all():
                # Out of reach even fully extended: the extremity stops at the leg's length.
                u, _ = unit(E - R, fallback=np.array([0.0, -1.0, 0.0]))
                E = np.where(reached[:, None], E, R + u * (a + b)[:, None])
                pos[role_key(foot, "extremity")] = E
        W = place(R, E - R, nw, a, b)
        pos[role_key(foot, "distal")] = W
        pos[role_key(foot, "mid")] = place(R, W - R, nmid, seg[0], seg[1])
        if has_ph:
            pos[role_key(foot, "phalanx")] = place(W, E - W, nph, seg[2], seg[3])
        normals["mid"][:, i] = nmid
        normals["distal"][:, i] = nw
        normals["phalanx"][:, i] = nph if has_ph else np.nan
    if retarget:
        report["unreachable_frames"] = unreachable
    skel = morph.skeleton
    positions = np.full((n, skel.n_joints, 3), np.nan)
    for key in pos:
        name = morph.joint_name(key)
        if name is not None:
            positions[:, skel.index(name)] = pos[key]
    pl = morph.placement
    if len(pl):
        deltas = placement_deltas(nm, morph)
        for k, base, frame in placement_bases(morph, pos, P, B, H, normals):
            local = pl.offset[k]
            if pl.joints[k] in deltas:
                local = local + deltas[pl.joints[k]] * morph.leg_length
                positions[:, skel.index(pl.joints[k])] = base + apply(frame, local)
            else:
                positions[:, skel.index(pl.joints[k])] = base + frame @ local
        # On the source the tracked joints are exact: only the others get their bone lengths.
        _keep_bone_lengths(positions, skel, morph, retarget, skip=() if retarget else set(deltas))
    if retarget and not skel.is_flat:
        report["bone_length_error"] = fit_target_bones(positions, skel, morph, pos)
    return {"positions": positions, "skeleton": skel, "report": report, "normals": normals, "pos": pos,
            "frames": (P, B, H)}


def fit_target_bones(positions, skel, morph, pos) -> float:
    """Every bone of the target at its rest length, the mapped joints unmoved (in place).

    A tail tip that ends its chain follows its bones (nothing pins it).  Returns the
    largest remaining bone length error (metres); see :mod:`target_bones`.
    """
    fixed = np.zeros(skel.n_joints, dtype=bool)
    for key in pos:
        name = morph.joint_name(key)
        if name is not None:
            fixed[skel.index(name)] = True
    tip = morph.roles["spine"].get("tail_tip")
    if tip is not None:
        fixed[skel.index(tip)] = False
    return fit_bones(positions, skel, fixed, scale=morph.leg_length)


def placement_bases(morph: Morphology, pos: dict, P, B, H, normals: dict):
    """``(k, base (F, 3), anchor frame (F, 3, 3))`` of each placement joint ``k`` of ``morph``.

    A placed joint is ``base + frame @ (offset + delta x leg_length)``; ``pos`` holds the
    mapped joints (role key -> (F, 3)), ``normals`` the world reference planes.
    """
    pl = morph.placement
    spline_eval = None
    if "spline" in pl.kind:
        spline_eval = make_spline_eval(pos, morph.spine_lengths, morph.roles["spine"])
    frames = {}
    for k, (ka, kd, kind, f) in enumerate(zip(pl.anchor, pl.target, pl.kind, pl.fraction)):
        if ka not in frames:
            frames[ka] = anchor_frame(ka, pos, P, B, H, normals)
        yield k, base_point(kind, ka, kd, f, pos, spline_eval), frames[ka]


def placement_deltas(nm: NormalizedMotion, morph: Morphology) -> dict:
    """``{joint name: (F, 3)}``: the motion's per-frame ``placement_delta`` of each joint
    that ``morph`` places the same way (same name, anchor, kind and far end) as the source.

    Joints the target places otherwise (or lacks), and motions without the track, get
    none: they keep their rigid placement.
    """
    if nm.placement_delta is None:
        return {}
    src, dst = nm.morphology.placement, morph.placement
    where = {name: k for k, name in enumerate(src.joints)}
    out = {}
    for name, ka, kd, kind in zip(dst.joints, dst.anchor, dst.target, dst.kind):
        k = where.get(name)
        if k is not None and (src.anchor[k], src.target[k], src.kind[k]) == (ka, kd, kind):
            out[name] = nm.placement_delta[:, k]
    return out


def _keep_bone_lengths(positions, skel, morph, retarget: bool = False, skip=()) -> None:
    """Put joints placed along a chain back at their bone lengths, in place.

    Only the joints whose placement has ``keep_lengths`` (chosen at encoding because it
    brought them closer to the captured joints, see ``morphology.bone_length_joints``): a
    joint placed by ``lerp``/``spline`` whose only child is mapped is moved to the
    intersection of the spheres around its parent and its child (radii: its rest bone
    lengths) and the plane through them and its placed position.  Bones then keep their
    lengths (BVH End Sites below come out exact).  On another morphology a child that is a
    leaf (a tail tip) out of the chain's reach is pulled to it: the target's bones win over
    the source's tail direction.
    """
    keep = {n for n, k in zip(morph.placement.joints, morph.placement.keep_lengths) if k and n not in skip}
    if not keep:
        return
    lengths = np.linalg.norm(skel.offsets, axis=-1)
    for j, name in enumerate(skel.names):
        if name not in keep:
            continue
        c, p = skel.children(j)[0], int(skel.parents[j])
        a, b = lengths[j], lengths[c]
        P, C = positions[:, p], positions[:, c]
        if retarget and not skel.children(c):
            u, d = unit(C - P, fallback=np.array([0.0, 0.0, -1.0]))
            C = P + u * np.clip(d, abs(a - b), a + b)[:, None]
            positions[:, c] = C
        positions[:, j] = chain_apex(P, C, positions[:, j], a, b)


# --------------------------------------------------------------------------- constraints

def _phase_index(contact_col, phases, n):
    """Per frame: index of the phase containing it (-1 outside), previous and next phase."""
    starts, ends = phases[:, 0], phases[:, 1]
    marker = np.zeros(n + 1, dtype=np.int64)
    np.add.at(marker, starts, 1)
    started = np.cumsum(marker[:-1])  # phases begun at or before t
    inside = contact_col.astype(bool)
    pid = np.where(inside, started - 1, -1)
    t = np.arange(n)
    prev = np.searchsorted(ends, t, side="right") - 1   # last phase with end <= t
    nxt = np.searchsorted(starts, t, side="right")      # first phase with start > t
    return pid, prev, nxt


#: lowering passes: each lowers bust and pelvis where a footprint is out of reach, then
#: turns the bust about the pelvis to keep the back's length
LOWER_PASSES = 4
FRONT = ("spine/bust", "spine/neck", "spine/head", "LF/root", "RF/root", "LF/extremity", "RF/extremity")
BACK = ("spine/pelvis", "spine/tail_tip", "LH/root", "RH/root", "LH/extremity", "RH/extremity")


def _translate(pos, keys, d):
    for k in keys:
        if k in pos:
            pos[k] = pos[k] + d


def adapt_heights(nm: NormalizedMotion, morph: Morphology, pos: dict, src_pos: dict) -> dict:
    """Shoulders and hips at the source's heights scaled by the fore and hind leg ratios.

    The root trajectory scales with the mean leg length; with other leg proportions the
    front must stand on the fore legs and the back on the hind legs.  The back part
    (pelvis, tail, hips) moves vertically so the hips' mean height is
    ``g + (h_hips_src - g) * hind_ratio``; the bust turns about the pelvis in its vertical
    plane, keeping the pelvis -> bust length, until the shoulders' mean height is
    ``g + (h_shoulders_src - g) * fore_ratio``, and the front part follows it.  A
    uniformly scaled animal is left unchanged.

    Returns
    -------
    dict
        Largest vertical change of the bust and of the pelvis (metres).
    """
    src = nm.morphology
    g = nm.ground_height

    def mean_y(p, keys):
        return np.mean([p[k][:, 1] for k in keys], axis=0)

    k_fore = morph.leg_totals[:2].mean() / src.leg_totals[:2].mean()
    k_hind = morph.leg_totals[2:].mean() / src.leg_totals[2:].mean()
    hips, shoulders = ("LH/root", "RH/root"), ("LF/root", "RF/root")
    dp = g + (mean_y(src_pos, hips) - g) * k_hind - mean_y(pos, hips)
    length = norm(pos["spine/bust"] - pos["spine/pelvis"])  # the back's length, before the hips move
    _translate(pos, BACK, dp[:, None] * UP)
    old_bust = pos["spine/bust"].copy()
    want_bust_y = old_bust[:, 1] + g + (mean_y(src_pos, shoulders) - g) * k_fore - mean_y(pos, shoulders)
    v = old_bust - pos["spine/pelvis"]
    dy = np.clip(want_bust_y - pos["spine/pelvis"][:, 1], -length, length)
    hu, _ = unit(v * np.array([1.0, 0.0, 1.0]), fallback=np.array([0.0, 0.0, 1.0]))
    new_bust = pos["spine/pelvis"] + hu * np.sqrt(np.maximum(length ** 2 - dy ** 2, 0.0))[:, None] + dy[:, None] * UP
    d = new_bust - old_bust
    _translate(pos, FRONT, d)
    return {"bust": float(np.abs(d[:, 1]).max()), "pelvis": float(np.abs(dp).max())}


def constrain(nm: NormalizedMotion, morph: Morphology, pos: dict) -> dict:
    """Morphological heights, footprint pinning and bust/pelvis lowering, in place on ``pos``.

    First :func:`adapt_heights` stands the front on the fore legs and the back on the
    hind legs (the shoulders' and hips' heights scaled by their legs).  Then, for every support phase of every foot, a footprint is placed:
    horizontally at the mean of the retargeted extremity over the phase, vertically at the
    ground plus the source's mean clearance of that extremity scaled by the leg-length
    ratio (flat ground).  The shoulder/hip must reach it with the leg at most as extended
    as the source ever had it (``max s3``): the highest bust (from the fore feet, h1, h2)
    and pelvis (hind feet, h3, h4) allowed are ``F_y + sqrt(reach^2 - d_xz^2)`` minus the
    top-to-root offset, and ``hBust = min(h1, h2, h5)``, ``hRoot = min(h3, h4, h6)`` with
    h5, h6 the adapted heights.  The lowering is smoothed (``LOWER_SMOOTH_S``) and moves
    the front (bust, neck, head, shoulders) and back (pelvis, tail, hips) parts down; then
    each extremity is set to its footprint during the phase, its offset fading linearly
    over ``PIN_BLEND_S`` before and after.

    Returns
    -------
    dict
        ``adapted`` and ``lowering`` (max metres, bust and pelvis), ``footprints`` per foot
        ``(K, 3)``.
    """
    n = nm.n_frames
    sup = nm.supports
    contact = sup.contact if sup is not None else np.zeros((n, 4), bool)
    sliding = np.zeros_like(contact)
    if sup is not None:
        # a sliding support keeps its captured path along the floor (only its height is pinned,
        # below): one footprint would need the leg to span more body travel than it does
        # (docs/supports.md, "Sliding supports")
        from mkmquad.analysis.slides import still_contact
        still = still_contact(sup)
        contact, sliding = still, contact & ~still
    out = {"adapted": {"bust": 0.0, "pelvis": 0.0}, "lowering": {"bust": 0.0, "pelvis": 0.0}, "footprints": {}}
    if n == 0:
        return out
    src_pos = mapped_positions(nm, nm.morphology)
    out["adapted"] = adapt_heights(nm, morph, pos, src_pos)
    if not contact.any():
        return out
    info, fp_frames = _place_footprints(nm, morph, pos, src_pos, contact, out["footprints"])
    out["lowering"] = _lower_girdles(nm, morph, pos, info, fp_frames)
    for i, foot in enumerate(FEET):
        if info[i] is not None:
            _pin_extremity(nm, pos, role_key(foot, "extremity"), out["footprints"][foot], info[i])
    if sliding.any():
        # the heights of every support (the still ones already stand at theirs), so that the
        # fades around a sliding support stop at its neighbours
        heights: dict = {}
        s_info, _ = _place_footprints(nm, morph, pos, src_pos, contact | sliding, heights)
        for i, foot in enumerate(FEET):
            if sliding[:, i].any():
                _pin_extremity(nm, pos, role_key(foot, "extremity"), heights[foot], s_info[i], axes=(1,))
    return out


def _place_footprints(nm, morph, pos, src_pos, contact, footprints: dict):
    """A footprint per support phase of every foot (into ``footprints``): horizontally the
    mean of the retargeted extremity over the phase, vertically the ground plus the
    source's mean clearance times the leg-length ratio, never below the ground.

    Returns
    -------
    info : list
        Per foot ``(phases, phase index, previous, next)`` per frame, or None.
    fp_frames : ndarray (F, 4, 3)
        The footprint of each supporting frame (NaN elsewhere).
    """
    n, sup, g = nm.n_frames, nm.supports, nm.ground_height
    k_leg = morph.leg_totals / nm.morphology.leg_totals
    fp_frames = np.full((n, 4, 3), np.nan)
    info = []
    for i, foot in enumerate(FEET):
        phases = phases_from_mask(contact[:, i])
        if not len(phases):
            info.append(None)
            footprints[foot] = np.zeros((0, 3))
            continue
        E = pos[role_key(foot, "extremity")]
        Es = src_pos[role_key(foot, "extremity")]
        fp = interval_means(E, phases[:, 0], phases[:, 1])
        fp[:, 1] = g + interval_means(Es[:, 1] - g, phases[:, 0], phases[:, 1]) * k_leg[i]
        # A supporting foot stands on the ground, never in it (capture markers and joint
        # centres can sit under the floor estimate).
        fp[:, 1] = np.maximum(fp[:, 1], g)
        footprints[foot] = fp
        pid, prev, nxt = _phase_index(contact[:, i], phases, n)
        inside = pid >= 0
        fp_frames[inside, i] = fp[pid[inside]]
        info.append((phases, pid, prev, nxt))
    return info, fp_frames


def _lower_girdles(nm, morph, pos, info, fp_frames) -> dict:
    """``hBust = min(h1, h2, h5)``, ``hRoot = min(h3, h4, h6)`` (:mod:`mkmquad.normalized.reach`)
    with the leg at most as extended as the source ever had it (``max s3``), smoothed over
    ``LOWER_SMOOTH_S``; the bust then turns about the pelvis to keep the back's length (which
    moves the shoulders a little: checked again, ``LOWER_PASSES`` times at most).  In place on
    ``pos``; returns the largest lowering of the bust and the pelvis."""
    from scipy.ndimage import maximum_filter1d, uniform_filter1d

    n = nm.n_frames
    reach = np.minimum(np.nanmax(nm.s3, axis=0), 1.0) * morph.leg_totals
    w = max(1, int(round(LOWER_SMOOTH_S * nm.fps)))
    back = norm(pos["spine/bust"] - pos["spine/pelvis"])
    total = {"bust": np.zeros(n), "pelvis": np.zeros(n)}
    for _ in range(LOWER_PASSES):
        limits = np.full((n, 4), np.inf)
        for i, foot in enumerate(FEET):
            if info[i] is not None:
                top = pos[role_key("spine", "bust" if foot in FORE else "pelvis")][:, 1]
                limits[:, i] = highest_top(pos[role_key(foot, "root")], fp_frames[:, i], info[i][1] >= 0,
                                           reach[i], top)[0]
        for part, cols, keys in (("bust", [0, 1], FRONT), ("pelvis", [2, 3], BACK)):
            drop = girdle_drop(pos[role_key("spine", part)][:, 1], limits[:, cols])
            if np.any(drop > 0):
                drop = uniform_filter1d(maximum_filter1d(drop, size=2 * w + 1, mode="nearest"), size=2 * w + 1,
                                        mode="nearest")
                _translate(pos, keys, -drop[:, None] * UP)
                total[part] += drop
        # Lowered by different amounts, the back would change length: the bust turns about
        # the pelvis instead (keeping its lowered height), so the back's bones still span
        # it; that moves the shoulders a little, so the reach is checked again.
        v = pos["spine/bust"] - pos["spine/pelvis"]
        if np.max(np.abs(norm(v) - back)) <= 1e-12 * morph.leg_length:
            break
        dy = np.clip(v[:, 1], -back, back)
        hu, _ = unit(v * np.array([1.0, 0.0, 1.0]), fallback=np.array([0.0, 0.0, 1.0]))
        _translate(pos, FRONT, hu * np.sqrt(np.maximum(back ** 2 - dy ** 2, 0.0))[:, None] + dy[:, None] * UP - v)
    return {part: float(total[part].max()) for part in total}


def _pin_extremity(nm, pos, key, fp, info, axes=(0, 1, 2)) -> None:
    """The extremity ``key`` set to its footprint ``fp (K, 3)`` during each phase, its offset
    fading linearly over ``PIN_BLEND_S`` before and after (in place on ``pos``); only the
    coordinates ``axes`` (``(1,)``: the height alone, for a sliding support)."""
    phases, pid, prev, nxt = info
    n = nm.n_frames
    blend = max(1, int(round(PIN_BLEND_S * nm.fps)))
    t = np.arange(n)
    E = pos[key]
    inside = pid >= 0
    has_prev = (prev >= 0) & ~inside
    has_next = (nxt < len(phases)) & ~inside
    pe = np.where(has_prev, phases[np.clip(prev, 0, None), 1], 0)
    ns = np.where(has_next, phases[np.clip(nxt, 0, len(phases) - 1), 0], n)
    gap = ns - pe
    wp = np.where(has_next, np.minimum(blend, gap), blend)
    wn = np.where(has_prev, np.minimum(blend, gap), blend)
    rp = np.where(has_prev, np.clip(1.0 - (t - pe + 1) / (wp + 1.0), 0.0, 1.0), 0.0)
    rn = np.where(has_next, np.clip(1.0 - (ns - t) / (wn + 1.0), 0.0, 1.0), 0.0)
    dprev = fp[np.clip(prev, 0, len(phases) - 1)] - E[np.clip(pe - 1, 0, n - 1)]
    dnext = fp[np.clip(nxt, 0, len(phases) - 1)] - E[np.clip(ns, 0, n - 1)]
    sel = np.zeros(3, dtype=bool)
    sel[list(axes)] = True
    newE = E + (rp[:, None] * dprev + rn[:, None] * dnext) * sel
    newE[inside] = np.where(sel, fp[pid[inside]], E[inside])
    pos[key] = newE


# --------------------------------------------------------------------------- Motion output

def _twist_references(morph: Morphology, dec: dict, skel) -> dict:
    """``{joint index: (rest normal, world normals (F, 3))}`` for the leg joints.

    Each leg bone turns about its own axis as its reference plane does: root and mid use
    the mid plane, distal and phalanx joints the lower plane (phalanx plane, else the
    distal plane).  Both normals are made orthogonal to the bone so the frame fit is exact.
    """
    rest = rest_positions(skel)
    pos, normals = dec["pos"], dec["normals"]
    P = dec["frames"][0]
    out = {}
    for i, foot in enumerate(FEET):
        chain = [r for r in LEG_ROLES if morph.joint_name(role_key(foot, r)) is not None]
        idx = {r: skel.index(morph.joint_name(role_key(foot, r))) for r in chain}
        lower = "phalanx" if morph.has_phalanx[i] else "distal"
        side = [morph.joint_name(role_key(f, "root")) for f in ((FEET[0], FEET[1]) if foot in FORE else (FEET[2], FEET[3]))]
        lateral = rest[skel.index(side[0])] - rest[skel.index(side[1])]
        for k, r in enumerate(chain[:-1]):
            nxt = chain[k + 1]
            kind = "mid" if r in ("root", "mid") else lower
            # Rest normal of the same plane, from the rest pose.
            if kind == "mid":
                a, b, c = rest[idx["root"]], rest[idx["mid"]], rest[idx["distal"]]
                rn = np.cross(c - a, b - a)
            elif kind == "phalanx":
                a, b, c = rest[idx["distal"]], rest[idx["phalanx"]], rest[idx["extremity"]]
                rn = np.cross(c - a, b - a)
            else:
                a, b, c = rest[idx["root"]], rest[idx["distal"]], rest[idx["extremity"]]
                rn = np.cross(c - a, b - a)
            world = normals[kind][:, i]
            if np.linalg.norm(rn) < 1e-9 * max(np.linalg.norm(c - a) ** 2, 1e-300):
                # A straight rest leg has no plane: take the body's lateral axis, on the
                # side the motion's normals lean to.
                s = np.sign(np.nanmean(np.einsum("fi,fi->f", world, P[:, :, 0]))) if len(world) else 1.0
                rn = lateral * (s or 1.0)
            bone_rest = rest[idx[nxt]] - rest[idx[r]]
            bone = pos[role_key(foot, nxt)] - pos[role_key(foot, r)]
            rn = rn - np.dot(rn, bone_rest) / max(np.dot(bone_rest, bone_rest), 1e-300) * bone_rest
            wn = world - (np.einsum("fi,fi->f", world, bone) / np.maximum(np.einsum("fi,fi->f", bone, bone), 1e-300))[:, None] * bone
            if np.linalg.norm(rn) > 0 and np.all(np.isfinite(wn)):
                out[idx[r]] = (rn, wn)
    return out


def decode_motion(nm: NormalizedMotion, morphology: Morphology | None = None, *, constraints: bool | None = None,
                  rotations: bool = True):
    """Decode to a :class:`~mkmquad.core.Motion` (what ``mkmquad decode`` writes).

    With ``rotations`` the local joint rotations are computed from the positions (for BVH
    export), each leg bone's twist taken from its reference plane.  The decode report is
    in ``metadata["decode"]``.
    """
    from mkmquad.core.kinematics import local_rotations_from_positions
    from mkmquad.core.motion import Motion

    dec = _decode(nm, morphology, constraints)
    skel = dec["skeleton"]
    positions = dec["positions"]
    morph = nm.morphology if morphology is None else morphology
    if morph.skeleton_from == "roles" and nm.n_frames:
        # A hierarchy built from the roles has no rest pose of its own: take the first
        # decoded frame, so joints written without channels (BVH End Sites) are exact.
        p0 = positions[0]
        offsets = np.where((skel.parents >= 0)[:, None], p0 - p0[np.maximum(skel.parents, 0)], p0)
        skel = type(skel)(skel.names, skel.parents, offsets)
    local = None
    if rotations and not skel.is_flat and nm.n_frames:
        local = local_rotations_from_positions(skel.parents, skel.offsets, positions,
                                               twist_reference=_twist_references(morph, dec, skel))
    md = {"source": nm.metadata.get("source", {}).get("file", ""), "format": "s4d", "source_units": "m",
          "source_up": "y", "decode": dec["report"]}
    if not np.all(np.isfinite(positions)):
        raise ValidationError("decode produced non-finite positions (corrupted normalized tracks?)")
    return Motion(skel, nm.fps, positions, local, None, md, ())
