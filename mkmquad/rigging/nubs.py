"""Leg chains as production rigs build them: nubs that are not toes, extra calf segments.

Two rules the automatic mapping applies to each leg chain before it places the roles
(``docs/rig.md`` section 2):

* **A nub is a toe tip only if it behaves like one.**  Rigs end their limbs with nubs or
  End Sites whose direction is whatever the last bone's rotation gives them (the Labrador
  rig's fore nubs are 23 cm long and reach 15 cm under the floor).  The chain's leaf is
  dropped, so its parent becomes the extremity, when it is

  1. longer than twice the segment above it (no animal has phalanges twice its
     metapodials: bear 1.4, human finger 1.3, horse 0.6);
  2. pointing up (its height above its parent more than half its length, on a limb that
     hangs: the leaf's parent below the chain's top) or sideways (its component along the
     body's left axis more than 0.7 of its length) in the reference pose: a toe tip points
     down or forward;
  3. moving while its parent stays (with positions): over the 30 % of frames where the
     pair moves least (the midpoint of leaf and parent: frames chosen by the parent's own
     steps would favour those where its noise is small), the leaf's median displacement
     more than 1.5 times the parent's (a toe tip in contact is the pivot of a rolling paw, it moves *less*).
     Both are read relative to the ground under the leg (:mod:`mkmquad.rigging.belt`,
     ``tree._Ctx.read_ground``), so a clip in place or with its root pinned gives the
     evidence of the clip that travels.

  Left and right legs of a pair are one rig: when either drops its leaf, both do (both
  must have one), so the two sides always map alike.  Only a leaf of the skeleton or a
  joint named as an end (``Nub``, ``End``, ``Site``) can be dropped, and the test runs again
  on the new one at most twice (an FBX exporter's leaf bone below a nub, then the nub).
* **A second calf segment is a HorseLink.**  3ds Max Biped names the extra segment of a
  HorseLink leg after the calf (``b_LeftLeg`` -> ``b_LeftLeg1``): in a hind chain, a joint
  with the same calf word as the joint above it is the hock (ankle) -- the segment below
  it is the metatarsus -- and the foot / ankle-named joint below it the phalanx joint,
  exactly as for a joint named ``HorseLink``.
"""

from __future__ import annotations

import numpy as np

from mkmquad.core.vocabulary import FEET, FORE, HIND
from mkmquad.rigging.belt import stance_candidates, stillest

#: leaf longer than this multiple of the segment above: not a phalanx
MAX_DISTAL_RATIO = 2.0
#: leaf above its parent by more than this fraction of its length: points up
UP_FRACTION = 0.5
#: leaf along the body's left axis by more than this fraction of its length: sideways
SIDE_FRACTION = 0.7
#: leaf moving more than this multiple of its parent while the parent is stillest
STILL_RATIO = 1.5
#: leaves dropped at most per chain (an exporter's leaf bone, then the nub)
MAX_DROPPED = 2
#: calf words a HorseLink's extra segment repeats
CALF_KEYS = ("leg", "calf", "shin", "lowerleg", "tibia")


def _norm(v):
    return np.linalg.norm(v, axis=-1)


def leaf_evidence(ctx, chain, left, motion=True):
    """Why the chain's last joint is not a toe tip: a list of reasons (empty: it may be).

    Parameters
    ----------
    ctx : mapper context (``ref`` pose, ``positions``, ``names``)
    chain : list of int
        Joint indices top -> leaf, zero-length joints removed.
    left : ndarray (3,)
        The body's left axis (unit, horizontal) in the reference pose.
    motion : bool
        Also the test on the motion (3.), read in the ground's frame (``ctx.ground_motion``);
        without it only the shape (1., 2.).
    """
    if len(chain) < 5:  # a chain of 4 needs its leaf: root, mid, distal, extremity
        return []
    x, y, z = chain[-1], chain[-2], chain[-3]
    if ctx.children[x] and not ctx.hints[x].is_end:
        return []  # a joint the rig goes on from (a named toe), not a nub or an End Site
    ref = ctx.ref
    pos = ctx.positions
    if pos is not None and pos.shape[0] == 0:
        pos = None
    # Lengths from the frames (the reference pose is a per-joint median, not rigid).
    src = pos if pos is not None else ref[None]
    seg = float(np.median(_norm(src[:, x] - src[:, y])))
    above = float(np.median(_norm(src[:, y] - src[:, z])))
    why = []
    if seg <= 0:
        return why
    if above > 0 and seg > MAX_DISTAL_RATIO * above:
        why.append(f"{seg / above:.1f} times as long as the segment above")
    d = ref[x] - ref[y]
    # Up is evidence only on a limb that hangs (its leaf's parent below the chain's top): a
    # raised limb (a waving arm) points its leaf up whatever the leaf is.
    if d[1] > UP_FRACTION * seg and ref[y][1] < ref[chain[0]][1]:
        why.append("points up")
    if left is not None and abs(float(d @ left)) > SIDE_FRACTION * seg:
        why.append("points sideways")
    if motion and pos is not None and pos.shape[0] >= 10:
        sy, hy = ctx.ground_motion(y)
        sx, _ = ctx.ground_motion(x)
        dy, dx = _norm(sy), _norm(sx)
        # The frames where the pair (the midpoint of parent and leaf) is stillest: frames
        # chosen by the parent's own steps would pick those where its noise happened to be
        # small, and a noisy toe tip would seem to move 1.5-2 times as much as it.
        still = stillest(hy[1:], _norm(0.5 * (sy + sx)))
        floor = 1e-9 * max(ctx.size, 1e-12)
        my, mx = float(np.median(dy[still])), float(np.median(dx[still]))
        if mx > STILL_RATIO * my + floor:
            why.append(f"moves {mx / max(my, floor):.0f} times as much as {ctx.names[y]} while that joint is still")
    return why


def trim_nubs(ctx, legs, forward):
    """Drop the leaf of each leg chain that is not a toe tip (see the module), in pairs.

    ``legs`` maps foot -> leg object with a ``chain`` list (modified in place); returns
    nothing, notes go to ``ctx.notes``.
    """
    left = None
    if forward is not None:
        lv = np.cross([0.0, 1.0, 0.0], forward)
        n = float(np.linalg.norm(lv))
        left = lv / n if n > 0 else None
    # The joints that may stand on the ground: a leaf already known not to be a toe tip
    # from its shape alone is none of them.
    ground = [[j for j in stance_candidates([legs[f].chain])[0]
               if j != legs[f].chain[-1] or not leaf_evidence(ctx, legs[f].chain, left, motion=False)]
              for f in FEET]
    ctx.read_ground(ground, [legs[f].chain[0] for f in FORE], [legs[f].chain[0] for f in HIND],
                    [legs[f].chain for f in FEET])
    for pair in (("LF", "RF"), ("LH", "RH")):
        # Again on the new leaf: an exporter's leaf bone below a nub (Blender gives the
        # zero-length End Site a length) is dropped first, then the nub itself.
        for _ in range(MAX_DROPPED):
            reasons = {f: leaf_evidence(ctx, legs[f].chain, left) for f in pair}
            if not any(reasons.values()) or any(len(legs[f].chain) < 5 for f in pair):
                break
            for f in pair:
                leaf = legs[f].chain.pop()
                why = reasons[f] or [f"its pair {[g for g in pair if g != f][0]}'s does"]
                ctx.notes.append(f"{f}: {ctx.names[leaf]} is not a toe tip ({'; '.join(why)}): "
                                 f"extremity = {ctx.names[legs[f].chain[-1]]}")


def horselink_weights(hints, weights):
    """Name weights of a hind chain with a repeated calf word read as a HorseLink.

    ``hints`` and ``weights`` run along the chain (top -> leaf); returns new weights.
    """
    out = [dict(w) for w in weights]
    extra = None
    for i in range(1, len(hints)):
        a, b = hints[i - 1], hints[i]
        if (b.key in CALF_KEYS and a.key == b.key and not b.is_end and (b.index or 0) > (a.index or 0)):
            extra = i
            break
    if extra is None:
        return out
    out[extra] = {"distal": 1.0}
    for i in range(extra + 1, len(hints)):
        w = _below_the_hock(hints[i])
        if w is not None:
            out[i] = w
    return out


def _below_the_hock(h):
    """Role weights of a joint below a HorseLink hock, by its name (None: keep its own)."""
    if h.is_end:
        return None
    if h.key in ("foot", "ankle", "hock", "tarsus", "tarsal"):
        return {"phalanx": 1.0}
    if h.key in ("toe", "toes", "toebase"):
        return {"phalanx": 0.5, "extremity": 0.5}
    return None


def horselink_by_name(hints, joints):
    """Joint tracks: ``{joint: role weights}`` when two joints of one hind leg share a calf
    word (``b_LeftLeg``, ``b_LeftLeg1``): the higher-numbered one is the hock, the foot /
    ankle-named joint the phalanx joint, the toe the tip (as :func:`horselink_weights`)."""
    calves = [j for j in joints if hints[j].key in CALF_KEYS and not hints[j].is_end]
    keys = {hints[j].key for j in calves}
    if len(calves) < 2 or len(keys) != 1:
        return None
    extra = max(calves, key=lambda j: hints[j].index or 0)
    out = {extra: {"distal": 1.0}}
    for j in joints:
        w = _below_the_hock(hints[j])
        if w is not None:
            out[j] = w
    return out


def trim_flat_nubs(ctx, legs):
    """Joint tracks: an End-named extremity that is not a toe tip (the tests of
    :func:`leaf_evidence`, its parent taken as the nearest other joint of its leg) gives
    way to that joint, in pairs.  ``legs``: foot -> {generic role: joint, "_joints": [...]}."""
    pos = ctx.positions
    low = {f: [j for j in legs[f]["_joints"] if j not in (legs[f]["root"], legs[f]["mid"])] for f in FEET}
    ctx.read_ground([low[f] for f in FEET], [legs[f]["root"] for f in FORE], [legs[f]["root"] for f in HIND],
                    [legs[f]["_joints"] for f in FEET])
    for pair in (("LF", "RF"), ("LH", "RH")):
        reasons, parent = {}, {}
        for f in pair:
            roles = legs[f]
            e = roles.get("extremity")
            if e is None or not ctx.hints[e].is_end or "distal" not in roles:
                reasons[f] = []
                continue
            others = [j for j in roles["_joints"] if j != e and not ctx.hints[j].is_end]
            if not others:
                reasons[f] = []
                continue
            src = pos if pos is not None else ctx.ref[None]
            d = [float(np.median(_norm(src[:, j] - src[:, e]))) for j in others]
            p = others[int(np.argmin(d))]
            parent[f] = p
            chain = [roles["root"], roles["mid"], roles["distal"]]
            above = roles["distal"] if p == roles.get("phalanx") or p == roles["distal"] else roles.get("phalanx", roles["distal"])
            chain = [roles["root"], roles["mid"], above, p, e] if above != p else chain + [p, e]
            reasons[f] = leaf_evidence(ctx, chain, None) if len(chain) >= 5 else []
        if not any(reasons.values()) or any(f not in parent for f in pair):
            continue
        for f in pair:
            roles, p = legs[f], parent[f]
            old = roles.pop("extremity")
            if roles.get("phalanx") == p:
                roles.pop("phalanx")
            roles["extremity"] = p
            why = reasons[f] or [f"its pair {[g for g in pair if g != f][0]}'s does"]
            ctx.notes.append(f"{f}: {ctx.names[old]} is not a toe tip ({'; '.join(why)}): extremity = {ctx.names[p]}")
