"""Morphology of a captured animal: median segment lengths, body frames, joint placement.

:func:`morphology_from_motion` is what decoding multiplies a normalized motion by; it is
also how ``mkmquad decode --onto FILE`` reads a target animal.  The per-frame analysis
(:func:`analyse`) is shared with the encoder so both see the same frames and planes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mkmquad.core.vocabulary import FEET, FORE, LEG_ROLES
from mkmquad.rigging import QuadrupedRig, check_rig
from mkmquad.core.skeleton import Skeleton
from mkmquad.errors import ValidationError
from mkmquad.core.geometry import (nearest_rotation, apply, apply_t, body_frame, chain_apex, fill_invalid, norm, plane_normal, sample_frames, segment_frame, spine_spline, unit)
from mkmquad.normalized.model import (SPINE_ORDER, SPINE_SEGMENTS, Morphology, Placement,
                                      rig_roles, role_key)

#: an FK-aligned body frame is used only when it stays this close (mean angle, degrees) to
#: the frame built from positions; otherwise the bone does not follow the body (e.g. a
#: BVH animated by translations only) and the position frame is kept.
ALIGN_MAX_DEG = 25.0
#: a (top, left, right) triangle -- pelvis and hips, bust and shoulders -- gives a frame
#: rigid with the pelvis/bust bone when the top joint stays at least this fraction of the
#: left-right distance off the left-right line on every frame.
TRIANGLE_MIN_REL = 0.1
#: joints count as rigid with the head when their distances vary by less than this
#: fraction (standard deviation / mean) over the motion
HEAD_RIGID_REL = 0.02
#: a joint not in any hierarchy is taken as lying on a mapped segment when its projection
#: falls inside it and it stays within this fraction of the segment length from it.
ON_SEGMENT_REL = 0.25


@dataclass
class Analysis:
    """Per-frame geometry of a mapped motion (what encoding stores and placement uses).

    Attributes
    ----------
    pos : dict
        Role key -> world positions (F, 3).
    P, B, H : ndarray (F, 3, 3)
        Pelvis, bust and head frames (world <- frame).
    normals : dict
        ``{"mid"|"distal"|"phalanx": (F, 4, 3)}`` world unit normals, invalid frames
        filled from neighbours (NaN for legs without a phalanx joint).
    local_normals : dict
        The same in each leg's root frame (B for fore legs, P for hind legs).
    frame_source : dict
        ``{"pelvis"|"bust"|"head": "positions" | "rotations"}``.
    """

    pos: dict
    P: np.ndarray
    B: np.ndarray
    H: np.ndarray
    normals: dict
    local_normals: dict
    frame_source: dict


def _roles_of(rig) -> dict:
    if isinstance(rig, QuadrupedRig):
        check_rig(rig)
        return rig_roles(rig)
    return rig


def _world_rotations(skel: Skeleton, local_rot, joints) -> dict:
    """World rotation (F, 3, 3) of each joint in ``joints`` by composing along its chain."""
    out = {}
    for j in joints:
        chain = skel.chain(j)
        r = local_rot[:, chain[0]]
        for k in chain[1:]:
            r = r @ local_rot[:, k]
        out[j] = r
    return out


def _align(world, frame):
    """``world @ C`` with the constant C best aligning it to ``frame`` (Kabsch), and the
    mean residual angle in degrees."""
    m = np.einsum("fji,fjk->ik", world, frame)
    c = nearest_rotation(m)
    aligned = world @ c
    tr = np.einsum("fij,fij->f", aligned, frame)
    ang = np.degrees(np.arccos(np.clip((tr - 1.0) / 2.0, -1.0, 1.0)))
    return aligned, float(np.mean(ang)) if ang.size else 0.0


def _triangle_frame(top, left, right):
    """Raw frames (F, 3, 3) of the triangle (top, left, right), None when too flat.

    ``x`` along right -> left, ``y`` from the left-right line toward ``top``.  Built
    from three joints that a rigid bone carries (the pelvis and its hips), this frame turns
    with the bone, unlike one whose forward axis points at the bust.
    """
    from mkmquad.core.rotations import frame_from_two_vectors
    lateral = left - right
    mid = 0.5 * (left + right)
    up = top - mid
    w = norm(lateral)
    h = norm(np.cross(up, lateral)) / np.maximum(w, 1e-300)
    if not np.all(h >= TRIANGLE_MIN_REL * w) or not np.all(w > 0):
        return None
    return frame_from_two_vectors(lateral, up, primary_axis=0, secondary_axis=1)


def _head_cluster_frame(motion, idx):
    """Raw head frame from the head and two unmapped joints rigid with it (ears, nose).

    Without bone rotations, the neck -> head direction misses the head nodding about the
    base of the skull.  Among the unmapped joints closest to the head than to any other
    mapped joint, the pair forming with the head the most rigid non-flat triangle (every
    distance's std / mean below ``HEAD_RIGID_REL``) carries the head's own frame.
    """
    pos = motion.positions[sample_frames(motion.n_frames)]
    head = idx["spine/head"]
    mapped = sorted(set(idx.values()))
    unmapped = [j for j in range(motion.n_joints) if j not in set(mapped)]
    if len(unmapped) < 2:
        return None
    med = np.median(norm(pos[:, unmapped][:, :, None] - pos[:, mapped][:, None]), axis=0)
    near = [j for j, row in zip(unmapped, med) if mapped[int(np.argmin(row))] == head]
    if len(near) < 2:
        return None

    def spread(a, b):
        d = norm(pos[:, a] - pos[:, b])
        m = float(np.mean(d))
        return float(np.std(d)) / m if m > 0 else np.inf

    best = None
    for k, a in enumerate(near):
        for b in near[k + 1:]:
            rig = max(spread(head, a), spread(head, b), spread(a, b))
            if rig < HEAD_RIGID_REL and (best is None or rig < best[0]):
                if _triangle_frame(pos[:, head], pos[:, a], pos[:, b]) is not None:
                    best = (rig, a, b)
    if best is None:
        return None
    full = motion.positions
    return _triangle_frame(full[:, head], full[:, best[1]], full[:, best[2]])


def body_frames(pos: dict):
    """Pelvis, bust and head frames built from positions alone (see model docstring)."""
    forward = pos["spine/bust"] - pos["spine/pelvis"]
    P = body_frame(forward, pos["LH/root"] - pos["RH/root"])
    B = body_frame(forward, pos["LF/root"] - pos["RF/root"])
    H = body_frame(pos["spine/head"] - pos["spine/neck"], B[..., 0])
    return P, B, H


def leg_normals(pos: dict, foot: str):
    """World plane normals of one leg and their validity, each ``(F, 3)`` / ``(F,)``.

    ``mid``: plane (root, mid, distal); ``distal``: plane (root, distal, extremity);
    ``phalanx``: plane (distal, phalanx, extremity) -- None without a phalanx joint.
    Orientation: ``n = unit((far - origin) x (apex - origin))`` so the apex is at
    ``+ (n x u)`` from the base, ``u`` the base direction.
    """
    R, M, W, E = (pos[role_key(foot, r)] for r in ("root", "mid", "distal", "extremity"))
    out = {"mid": plane_normal(W - R, M - R), "distal": plane_normal(E - R, W - R)}
    key = role_key(foot, "phalanx")
    out["phalanx"] = plane_normal(E - W, pos[key] - W) if key in pos else None
    return out


def analyse(motion, rig) -> Analysis:
    """Frames and filled reference planes of a motion, vectorized over frames."""
    roles = _roles_of(rig)
    skel = motion.skeleton
    keys = [role_key("spine", r) for r in SPINE_ORDER if r in roles["spine"]]
    for foot in FEET:
        keys += [role_key(foot, r) for r in LEG_ROLES if r in roles["legs"][foot]]
    idx = {}
    for k in keys:
        part, role = k.split("/")
        name = roles["spine"][role] if part == "spine" else roles["legs"][part][role]
        idx[k] = skel.index(name)
    pos = {k: motion.positions[:, j] for k, j in idx.items()}
    P, B, H = body_frames(pos)
    frame_source = {"pelvis": "positions", "bust": "positions", "head": "positions"}
    frames = {"pelvis": P, "bust": B, "head": H}
    done = set()
    if motion.local_rotations is not None and not skel.is_flat and motion.n_frames:
        # Bone rotations of the source: the frames stay rigid with the pelvis/bust/head bones.
        wanted = {"pelvis": idx["spine/pelvis"], "bust": idx["spine/bust"], "head": idx["spine/head"]}
        world = _world_rotations(skel, motion.local_rotations, set(wanted.values()))
        for part, j in wanted.items():
            aligned, err = _align(world[j], frames[part])
            if err <= ALIGN_MAX_DEG:
                frames[part] = aligned
                frame_source[part] = "rotations"
                done.add(part)
    if motion.n_frames:
        # Positions only: the pelvis/hips and bust/shoulders triangles, when not flat.
        for part, (left, right) in (("pelvis", ("LH/root", "RH/root")), ("bust", ("LF/root", "RF/root"))):
            if part in done:
                continue
            raw = _triangle_frame(pos[f"spine/{part}"], pos[left], pos[right])
            if raw is not None:
                aligned, err = _align(raw, frames[part])
                if err <= ALIGN_MAX_DEG:
                    frames[part] = aligned
                    frame_source[part] = "triangle"
    if motion.n_frames and "head" not in done:
        raw = _head_cluster_frame(motion, idx)
        if raw is not None:
            aligned, err = _align(raw, frames["head"])
            if err <= ALIGN_MAX_DEG:
                frames["head"] = aligned
                frame_source["head"] = "triangle"
    P, B, H = frames["pelvis"], frames["bust"], frames["head"]
    n = motion.n_frames
    normals = {k: np.full((n, 4, 3), np.nan) for k in ("mid", "distal", "phalanx")}
    local = {k: np.full((n, 4, 3), np.nan) for k in ("mid", "distal", "phalanx")}
    for i, foot in enumerate(FEET):
        frame = B if foot in FORE else P
        for kind, val in leg_normals(pos, foot).items():
            if val is None:
                continue
            nw, ok = val
            loc = apply_t(frame, nw)
            # A straight joint has no plane; it keeps the plane of the nearest bent frame
            # (in the root frame, so it stays attached to the body).  Exactness is not at
            # stake there (the apex is on the base line), only the retargeted bend.
            loc = fill_invalid(loc, ok, np.array([1.0, 0.0, 0.0]))
            local[kind][:, i] = loc
            normals[kind][:, i] = apply(frame, loc)
    return Analysis(pos, P, B, H, normals, local, frame_source)


# --------------------------------------------------------------------------- anchors

def lower_normal_kind(has_phalanx: bool) -> str:
    """Plane holding the distal -> extremity segments: the phalanx plane, else the distal plane."""
    return "phalanx" if has_phalanx else "distal"


def anchor_frame(key: str, pos: dict, P, B, H, normals: dict) -> np.ndarray:
    """Frame (F, 3, 3) that an unmapped joint anchored at role ``key`` moves with."""
    part, role = key.split("/")
    if part == "spine":
        return {"pelvis": P, "tail_tip": P, "bust": B, "neck": B, "head": H}[role]
    i = FEET.index(part)
    has_ph = role_key(part, "phalanx") in pos
    chain = [r for r in LEG_ROLES if role_key(part, r) in pos]
    k = chain.index(role)
    a, b = (chain[k], chain[k + 1]) if k + 1 < len(chain) else (chain[k - 1], chain[k])
    kind = "mid" if a in ("root", "mid") else lower_normal_kind(has_ph)
    direction = pos[role_key(part, b)] - pos[role_key(part, a)]
    return segment_frame(direction, normals[kind][:, i])


def spine_knots(lengths_by_role: dict, present) -> np.ndarray:
    """Spline parameters of the present control points (chord length, head = 0)."""
    order = [r for r in SPINE_ORDER if r in present]
    seg = {c: lengths_by_role[c] for c, _ in SPINE_SEGMENTS}
    knots, t = [], 0.0
    for k, r in enumerate(order):
        if k:
            prev = order[k - 1]
            # Consecutive control points share one spine segment (child hangs from the
            # point on its pelvis side): head<-neck<-bust<-pelvis->tail_tip.
            t += seg[prev] if prev in ("head", "neck", "bust") else seg[r]
        knots.append(t)
    return np.asarray(knots)


def base_point(kind, anchor, target, fraction, pos, spline_eval=None):
    """Base position (F, 3) of a placed joint (see :class:`Placement`)."""
    pa = pos[anchor]
    if kind == "joint":
        return pa
    if kind == "lerp":
        return pa + fraction * (pos[target] - pa)
    return spline_eval(anchor.split("/")[1], target.split("/")[1], fraction)


def make_spline_eval(pos: dict, spine_lengths, present):
    """``(role_a, role_b, fraction) -> (F, 3)`` on the spine spline through ``pos``."""
    lengths = {c: spine_lengths[k] for k, (c, _) in enumerate(SPINE_SEGMENTS)}
    order = [r for r in SPINE_ORDER if r in present]
    knots = spine_knots(lengths, order)
    pts = np.stack([pos[role_key("spine", r)] for r in order])
    spline = spine_spline(pts, knots)
    where = dict(zip(order, knots))

    def evaluate(ra, rb, f):
        return spline(np.array([where[ra] + f * (where[rb] - where[ra])]))[0]
    return evaluate


# --------------------------------------------------------------------------- morphology

def _median_distance(a, b) -> float:
    d = norm(a - b)
    return float(np.median(d)) if d.size else float("nan")


def _model_segments(roles):
    """(parent key, child key, kind) of every segment of the model (for placement)."""
    out = []
    for c, p in SPINE_SEGMENTS:
        if c in roles["spine"] and p in roles["spine"]:
            out.append((role_key("spine", p), role_key("spine", c), "spline"))
    for foot in FEET:
        top = "bust" if foot in FORE else "pelvis"
        out.append((role_key("spine", top), role_key(foot, "root"), "lerp"))
        chain = [r for r in LEG_ROLES if r in roles["legs"][foot]]
        out += [(role_key(foot, a), role_key(foot, b), "lerp") for a, b in zip(chain, chain[1:])]
    return out


def morphology_from_motion(motion, rig, analysis: Analysis | None = None) -> Morphology:
    """The morphology of a captured animal.

    Parameters
    ----------
    motion : Motion
        At least one frame.
    rig : QuadrupedRig
    analysis : Analysis, optional
        :func:`analyse` of the same motion (the encoder passes it to avoid recomputing).

    Returns
    -------
    Morphology
        Median segment, link and spine lengths; the skeleton to rebuild (the source
        hierarchy, or for joint tracks one built from the roles, see docs/s4d.md); how
        each unmapped joint is placed.
    """
    if motion.n_frames == 0:
        raise ValidationError("morphology: expected at least one frame, got 0")
    roles = _roles_of(rig)
    an = analysis if analysis is not None else analyse(motion, roles)
    pos = an.pos
    seg = np.full((4, 4), np.nan)
    links = np.zeros(4)
    for i, foot in enumerate(FEET):
        chain = [role_key(foot, r) for r in LEG_ROLES if r in roles["legs"][foot]]
        for k, (a, b) in enumerate(zip(chain, chain[1:])):
            seg[i, k] = _median_distance(pos[a], pos[b])
        top = role_key("spine", "bust" if foot in FORE else "pelvis")
        links[i] = _median_distance(pos[top], pos[role_key(foot, "root")])
    if np.any(~(seg[:, :3] > 0)):
        bad = FEET[int(np.flatnonzero(~(seg[:, :3] > 0).all(axis=1))[0])]
        raise ValidationError(f"leg {bad}: expected segments of positive length, got {seg[FEET.index(bad)].tolist()}")
    spine = np.full(4, np.nan)
    rest = np.full((4, 3), np.nan)
    for k, (c, p) in enumerate(SPINE_SEGMENTS):
        kc, kp = role_key("spine", c), role_key("spine", p)
        if kc in pos and kp in pos:
            spine[k] = _median_distance(pos[kc], pos[kp])
            rest[k] = np.mean(apply_t(an.P, pos[kc] - pos[kp]), axis=0)
            if not spine[k] > 0:
                # The spline needs distinct control points (a zero segment has no direction).
                same = roles["spine"][c] == roles["spine"][p]
                raise ValidationError(
                    f"spine: expected {p} -> {c} to be a segment of positive length, found "
                    + (f"both roles on joint {roles['spine'][c]!r}" if same
                       else f"joints {roles['spine'][p]!r} and {roles['spine'][c]!r} at the same place")
                    + f" (another {c} joint is needed)", hint="role_map")
    mapped, choices, placed = _choose_placements(motion, roles, an, spine)
    skel, order = _decoded_skeleton(motion, roles, an, mapped, choices)
    if not motion.skeleton.is_flat:
        skel = _measured_offsets(skel, motion.positions)
    keep, residual = bone_length_joints(motion, skel, order, mapped, choices, placed)
    src_names = motion.skeleton.names
    rows = [choices[j] for j in order if j in choices]
    placement = Placement(tuple(src_names[j] for j in order if j in choices),
                          tuple(r[0] for r in rows), tuple(r[1] for r in rows), tuple(r[2] for r in rows),
                          np.asarray([r[3] for r in rows]), np.asarray([r[4] for r in rows]).reshape(-1, 3),
                          np.asarray([residual[j] for j in order if j in choices]),
                          np.asarray([keep[j] for j in order if j in choices], dtype=bool))
    built = motion.skeleton.is_flat and motion.skeleton.n_joints > 1
    return Morphology(seg, links, spine, rest, skel, roles, placement, skeleton_from="roles" if built else "source")


def _measured_offsets(skel: Skeleton, positions) -> Skeleton:
    """The skeleton with each offset at its bone's median length over the frames.

    A BVH whose joints carry position channels (6-channel exports) has OFFSET lines that
    need not be its bone lengths (the channels replace them); the bones the animal has are
    the ones measured on its frames.  Directions stay the offsets' (the frame-0 bone where
    an offset is zero).
    """
    parents = np.asarray(skel.parents)
    kids = np.flatnonzero(parents >= 0)
    if not len(kids) or positions.shape[0] == 0:
        return skel
    bones = positions[:, kids] - positions[:, parents[kids]]
    length = np.median(norm(bones), axis=0)
    off = np.asarray(skel.offsets, dtype=np.float64).copy()
    cur = norm(off[kids])
    d = np.where((cur > 0)[:, None], off[kids], bones[0])
    dn = norm(d)
    new = np.where((dn > 0)[:, None], d / np.where(dn > 0, dn, 1.0)[:, None] * length[:, None], 0.0)
    if np.array_equal(new, off[kids]):
        return skel
    off[kids] = new
    return Skeleton(skel.names, skel.parents, off)


def _mapped_indices(motion, roles, an) -> dict:
    """Skeleton index -> role key of every mapped joint."""
    skel = motion.skeleton
    mapped = {}
    for k in an.pos:
        part, role = k.split("/")
        name = roles["spine"][role] if part == "spine" else roles["legs"][part][role]
        mapped[skel.index(name)] = k
    return mapped


def _candidates(motion, roles, an, mapped, j):
    """Placements worth trying for unmapped joint ``j``: (anchor, target, kind, fraction)."""
    skel = motion.skeleton
    positions = motion.positions
    spline_pairs = {(role_key("spine", p), role_key("spine", c)) for c, p in SPINE_SEGMENTS}
    out = []
    if not skel.is_flat:
        anc = [a for a in skel.chain(j)[:-1] if a in mapped]
        below = []
        for k in mapped:
            ch = skel.chain(k)
            if j in ch[:-1] and not any(b in mapped for b in ch[ch.index(j) + 1:-1]):
                below.append((len(ch) - ch.index(j), mapped[k]))
        below = [k for _, k in sorted(below)]
        if anc:
            ka = mapped[anc[-1]]
            out.append((ka, "", "joint", 0.0))
            for kd in below[:3]:
                kind = "spline" if (ka, kd) in spline_pairs else "lerp"
                out.append((ka, kd, kind, _fraction(positions[:, j], an.pos[ka], an.pos[kd])))
                if kind == "spline":
                    out.append((ka, kd, "lerp", out[-1][3]))
        if below:
            out.append((below[0], "", "joint", 0.0))
    else:
        # Joint tracks: no hierarchy.  Try the model segments the joint projects inside of
        # (close to the line), and the nearest mapped joints.
        p = positions[:, j]
        for ka, kd, kind in _model_segments(roles):
            f = _fraction(p, an.pos[ka], an.pos[kd])
            if 0.0 < f < 1.0:
                base = an.pos[ka] + f * (an.pos[kd] - an.pos[ka])
                length = float(np.median(norm(an.pos[kd] - an.pos[ka])))
                if float(np.median(norm(p - base))) < ON_SEGMENT_REL * max(length, 1e-12):
                    out.append((ka, kd, kind, f))
                    if kind == "spline":
                        out.append((ka, kd, "lerp", f))
    if out and not skel.is_flat:
        # With a hierarchy a joint moves with its own ancestors (or the mapped joint it
        # carries): a nearer joint of another limb (a trunk tip by a fore foot) is no anchor.
        return out
    keys = list(mapped)
    d = np.median(norm(positions[:, keys] - positions[:, j:j + 1]), axis=0)
    for k in np.argsort(d)[:3]:
        cand = (mapped[keys[int(k)]], "", "joint", 0.0)
        if cand not in out:
            out.append(cand)
    return out


def _choose_placements(motion, roles, an, spine_lengths):
    """Best placement of every unmapped joint: the candidate with the least RMS residual.

    Candidates are scored on at most 512 evenly spaced frames; the chosen one's offset is
    the mean over every frame.

    Returns
    -------
    mapped : dict
        Skeleton index -> role key.
    choices : dict
        Unmapped skeleton index -> (anchor, target, kind, fraction, offset (3,), residual m).
    """
    mapped = _mapped_indices(motion, roles, an)
    unmapped = [j for j in range(motion.skeleton.n_joints) if j not in mapped]
    choices, placed = {}, {}
    if not unmapped:
        return mapped, choices, placed
    idx = sample_frames(motion.n_frames)
    sub = _SubAnalysis(an, idx)
    sub_motion = _Positions(motion, idx)
    evals = {}
    frames = {}

    def score(a, positions, ka, kd, kind, f, cache_key):
        if cache_key not in evals:
            evals[cache_key] = make_spline_eval(a.pos, spine_lengths, roles["spine"])
        if (cache_key, ka) not in frames:
            frames[cache_key, ka] = anchor_frame(ka, a.pos, a.P, a.B, a.H, a.normals)
        base = base_point(kind, ka, kd, f, a.pos, evals[cache_key])
        local = apply_t(frames[cache_key, ka], positions - base)
        off = np.mean(local, axis=0)
        return off, float(np.sqrt(np.mean(np.sum((local - off) ** 2, axis=-1)))), base + apply(
            frames[cache_key, ka], np.broadcast_to(off, positions.shape))

    for j in unmapped:
        best = None
        for ka, kd, kind, f in _candidates(sub_motion, roles, sub, mapped, j):
            _, res, _ = score(sub, sub_motion.positions[:, j], ka, kd, kind, f, "sample")
            if best is None or res < best[4] - 1e-15:
                best = (ka, kd, kind, f, res)
        ka, kd, kind, f, _ = best
        off, res, placed[j] = score(an, motion.positions[:, j], ka, kd, kind, f, "all")
        choices[j] = (ka, kd, kind, f, off, res)
    return mapped, choices, placed


def bone_length_joints(motion, skel, order, mapped, choices, placed):
    """Which placed joints to put back at their bone lengths, and every placed joint's RMS error.

    A ``lerp``/``spline`` joint whose only child (in the decoded skeleton) is mapped can be
    moved onto the circle of its two bone lengths (:func:`mkmquad.core.geometry.chain_apex`).  That makes a
    rigid chain exact, but on a nearly straight chain whose lengths wobble (noisy capture)
    it is ill-conditioned (the apex moves like sqrt(wobble x length)), so it is kept only
    where it brings the joint closer to the captured one over the source motion.

    Returns
    -------
    keep : dict
        Source joint index -> bool.
    residual : dict
        Source joint index -> RMS distance (metres) decoded vs captured, on the source.
    """
    keep = {j: False for j in choices}
    residual = {j: choices[j][5] for j in choices}
    if not choices:
        return keep, residual
    new_of = {j: i for i, j in enumerate(order)}
    mapped_new = {new_of[j] for j in mapped}
    lengths = norm(skel.offsets)
    current = {j: motion.positions[:, j] for j in mapped}
    current.update(placed)
    for j in order:
        if j not in choices or choices[j][2] not in ("lerp", "spline"):
            continue
        i = new_of[j]
        kids, p = skel.children(i), int(skel.parents[i])
        if len(kids) != 1 or p < 0 or kids[0] not in mapped_new:
            continue
        a, b = lengths[i], lengths[kids[0]]
        if not (a > 0 and b > 0):
            continue
        refined = chain_apex(current[order[p]], current[order[kids[0]]], placed[j], a, b)
        truth = motion.positions[:, j]
        e_refined = float(np.sqrt(np.mean(np.sum((refined - truth) ** 2, axis=-1))))
        if e_refined < residual[j]:
            keep[j], residual[j] = True, e_refined
            current[j] = refined
    return keep, residual


class _Positions:
    """A motion's skeleton with a subset of its frames (what candidate scoring needs)."""

    def __init__(self, motion, idx):
        self.skeleton = motion.skeleton
        self.positions = motion.positions[idx]
        self.n_frames = len(idx)


def _SubAnalysis(an: Analysis, idx) -> Analysis:
    return Analysis({k: v[idx] for k, v in an.pos.items()}, an.P[idx], an.B[idx], an.H[idx],
                    {k: v[idx] for k, v in an.normals.items()}, {k: v[idx] for k, v in an.local_normals.items()},
                    an.frame_source)


def _fraction(p, a, b) -> float:
    """Mean over frames of the projection of ``p`` on segment a -> b, as a fraction of it."""
    d = b - a
    dd = np.einsum("fi,fi->f", d, d)
    ok = dd > 0
    if not np.any(ok):
        return 0.0
    return float(np.mean(np.einsum("fi,fi->f", p - a, d)[ok] / dd[ok]))


def _decoded_skeleton(motion, roles, an, mapped, choices):
    """The skeleton decoding rebuilds, and the order of its joints in the source."""
    skel = motion.skeleton
    if not skel.is_flat or skel.n_joints == 1:
        return skel, list(range(skel.n_joints))
    # Joint tracks: a hierarchy from the roles (pelvis at the root), unmapped joints hanging
    # from their anchor; rest offsets = frame 0 directions at the median lengths.
    key_to_j = {k: j for j, k in mapped.items()}
    parent_key = {role_key("spine", "pelvis"): None}
    for c, p in SPINE_SEGMENTS:
        if c in roles["spine"]:
            parent_key[role_key("spine", c)] = role_key("spine", p)
    for foot in FEET:
        chain = [role_key(foot, r) for r in LEG_ROLES if r in roles["legs"][foot]]
        top = role_key("spine", "bust" if foot in FORE else "pelvis")
        for a, b in zip([top] + chain, chain):
            parent_key[b] = a
    # Joints placed along a segment are inserted into it, in order of their fraction
    # (pelvis -> Tail -> Tail1 -> tail tip); the others hang from their anchor.
    parent_of = {}
    on_segment = {}
    for j, (ka, kd, kind, f, _, _) in choices.items():
        if kind in ("lerp", "spline") and parent_key.get(kd) == ka:
            on_segment.setdefault((ka, kd), []).append((f, j))
        else:
            parent_of[j] = ("key", ka)
    for (ka, kd), members in on_segment.items():
        members.sort()
        prev = ("key", ka)
        for _, j in members:
            parent_of[j] = prev
            prev = ("joint", j)
        parent_key[kd] = prev
    # Parents first: pelvis, the rest of the spine outward, the legs, unmapped joints placed
    # so that each comes after its parent.
    spine_first = [role_key("spine", r) for r in ("pelvis", "bust", "neck", "head", "tail_tip") if r in roles["spine"]]
    keys = spine_first + [k for k in an.pos if not k.startswith("spine/")]

    def parent_index(item):
        return key_to_j[item[1]] if item[0] == "key" else item[1]

    parent_j = {}
    for j in mapped:
        pk = parent_key[mapped[j]]
        parent_j[j] = -1 if pk is None else (key_to_j[pk] if isinstance(pk, str) else parent_index(pk))
    for j, item in parent_of.items():
        parent_j[j] = parent_index(item)
    order, placed = [], set()
    pending = [key_to_j[k] for k in keys] + sorted(choices)
    while pending:
        rest = []
        for j in pending:
            if parent_j[j] < 0 or parent_j[j] in placed:
                order.append(j)
                placed.add(j)
            else:
                rest.append(j)
        if len(rest) == len(pending):
            raise ValidationError("could not order the joint-track hierarchy (a placement cycle)")
        pending = rest
    new = {j: i for i, j in enumerate(order)}
    parents = np.asarray([-1 if parent_j[j] < 0 else new[parent_j[j]] for j in order])
    pos = motion.positions[:, order]
    offsets = np.zeros((len(order), 3))
    for i, p in enumerate(parents):
        if p < 0:
            offsets[i] = pos[0, i]
            continue
        v = pos[:, i] - pos[:, p]
        length = float(np.median(norm(v)))
        d, n0 = unit(v[0])
        offsets[i] = d * length if n0 > 0 else 0.0
    names = tuple(skel.names[j] for j in order)
    return Skeleton(names, parents, offsets), order
