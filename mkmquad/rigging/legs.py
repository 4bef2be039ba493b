"""Finding the four legs: by names, by topology (chains reaching the ground), on joint tracks.
"""

from __future__ import annotations


import numpy as np

from mkmquad.core.vocabulary import FEET, FOOT_SIDE_LIMB, LEG_ROLES, ROLE_NAMES
from mkmquad.core.geometry import unit_or_none
from mkmquad.errors import RigError
from mkmquad.rigging.nubs import horselink_by_name
from mkmquad.rigging.tree import _Leg, _descend, _horizontal, _name_votes, _roles_on_chain


# --------------------------------------------------------------------------- legs by names

def _legs_by_names(ctx):
    """Legs from names alone: ``({foot: _Leg}, problems)``; complete only when all four are found."""
    legs, problems = {}, []
    used = set()
    for foot in FEET:
        side, limb = FOOT_SIDE_LIMB[foot]
        mine = [j for j in range(ctx.n) if not ctx.ignored[j] and ctx.hints[j].side == side
                and ctx.hints[j].limb == limb and ctx.hints[j].is_leg]
        strong = [j for j in mine if "skip" not in ctx.hints[j].leg(limb)]
        if not strong:
            problems.append(f"{foot}: no joint named as a {'left' if side == 'L' else 'right'} {limb} leg")
            continue
        top_depth = min(ctx.depth[j] for j in strong)
        tops = [j for j in strong if ctx.depth[j] == top_depth]
        strong_set = set(strong)
        top = max(tops, key=lambda t: len(strong_set & set(ctx.subtree(t))))
        leaf = _descend(ctx, top, lambda c: len(strong_set & set(ctx.subtree(c))))
        leg = _Leg(ctx, top, leaf, ctx.parents[top])
        leg.roles = _roles_on_chain(ctx, leg.chain, limb)
        if leg.roles is None:
            top3 = ", ".join(ROLE_NAMES[foot][r] for r in LEG_ROLES[:3])
            problems.append(f"{foot}: chain {' > '.join(ctx.names[j] for j in leg.full)} is too short "
                            f"(expected at least 4 joints: {top3}, extremity)")
            continue
        if used & set(leg.full):
            problems.append(f"{foot}: its chain shares joints with another leg")
            continue
        used |= set(leg.full)
        legs[foot] = leg
    return legs, problems


# --------------------------------------------------------------------------- legs by topology

def _legs_by_topology(ctx):
    """Legs from the hierarchy and the pose: the four chains that reach lowest.

    Returns ``(list of _Leg, description of what was found)``.
    """
    leaves = [j for j in range(ctx.n) if not ctx.children[j] and not ctx.ignored[j] and ctx.parents[j] >= 0]
    found = []
    for frac in (0.15, 0.3):
        low = [j for j in leaves if ctx.h(j) < frac * ctx.height]
        groups = _group_feet(ctx, low)
        legs = _legs_of_groups(ctx, groups)
        legs = [lg for lg in legs if lg.roles is not None]
        if len(legs) > 4:
            # A grazing head or a dragging tail also reaches the ground: legs hang straight.
            legs.sort(key=lambda lg: -_verticality(ctx, lg))
            legs = _legs_of_groups(ctx, [g for g in groups if any(lg.leaf in g for lg in legs[:4])])
            legs = [lg for lg in legs if lg.roles is not None]
        if len(legs) == 4:
            return legs, None
        if len(legs) > len(found):
            found = legs
    return None, found


def _group_feet(ctx, low):
    """Low leaves grouped per foot: two leaves whose common ancestor is low are the same foot."""
    groups = []
    for leaf in low:
        for g in groups:
            c = ctx.lca(leaf, g[0])
            if c >= 0 and ctx.h(c) < 0.25 * ctx.height:
                g.append(leaf)
                break
        else:
            groups.append([leaf])
    return groups


def _legs_of_groups(ctx, groups):
    legs = []
    for gi, g in enumerate(groups):
        others = {x for gj, h in enumerate(groups) if gj != gi for x in h}
        start = g[0]
        for x in g[1:]:
            start = ctx.lca(start, x)
        # Walk up to the first joint whose subtree holds another foot: the branch point.
        j, top = start, start
        while j >= 0 and not (others & set(ctx.leaves_under(j))):
            top, j = j, ctx.parents[j]
        if j < 0:
            continue
        lowest = min(ctx.h(x) for x in g)
        tips = [x for x in g if ctx.h(x) - lowest < 0.02 * ctx.size]
        leaf = max(tips, key=lambda x: (ctx.hints[x].leg(None).get("skip", 0) == 0,
                                        len(ctx.nonzero(ctx.ancestors(x)))))
        leg = _Leg(ctx, top, leaf, j)
        # A chain through a head, neck or tail name is not a leg even when it reaches the ground.
        if not any(ctx.hints[k].spine in ("head", "headpart", "neck", "tail") for k in leg.full):
            leg.roles = _roles_on_chain(ctx, leg.chain, None)
        legs.append(leg)
    return legs


def _verticality(ctx, leg):
    c = leg.chain
    length = sum(float(np.linalg.norm(ctx.ref[c[i + 1]] - ctx.ref[c[i]])) for i in range(len(c) - 1))
    return (ctx.h(c[0]) - ctx.h(c[-1])) / length if length > 0 else 0.0


def _describe(ctx, legs):
    return ", ".join(ctx.names[lg.roles["root"]] if lg.roles else ctx.names[lg.top] for lg in legs)


def _pairs(ctx, legs):
    """Split four legs into two pairs (fore / hind, not yet which): by hierarchy, then distance."""
    options = [((0, 1), (2, 3)), ((0, 2), (1, 3)), ((0, 3), (1, 2))]

    def depth_score(opt):
        return sum(ctx.depth[ctx.lca(legs[a].top, legs[b].top)] for a, b in opt)

    def dist_score(opt):
        return sum(float(np.linalg.norm(_horizontal(ctx.ref[legs[a].roles["root"]] - ctx.ref[legs[b].roles["root"]])))
                   for a, b in opt)

    scored = sorted(options, key=lambda o: (-depth_score(o), dist_score(o)))
    if len(scored) > 1 and depth_score(scored[0]) == depth_score(scored[1]):
        ctx.notes.append("leg pairs from the pose (the hierarchy does not group them)")
    return scored[0]


def _fore_hind(ctx, pa, pb):
    """Decide which pair is fore: names first, then the pose.  Returns (fore, hind, source)."""
    _, va = _name_votes(ctx, [j for lg in pa for j in lg.full])
    _, vb = _name_votes(ctx, [j for lg in pb for j in lg.full])
    if abs(va - vb) >= 1.0:
        return (pa, pb, "names") if va > vb else (pb, pa, "names")
    ba, bb = ctx.lca(pa[0].top, pa[1].top), ctx.lca(pb[0].top, pb[1].top)
    ca, cb = ctx.ref[ba], ctx.ref[bb]
    if ba == bb or np.linalg.norm(_horizontal(ca - cb)) < 0.02 * ctx.size:
        ca = np.mean([ctx.ref[lg.roles["root"]] for lg in pa], axis=0)
        cb = np.mean([ctx.ref[lg.roles["root"]] for lg in pb], axis=0)
    axis = unit_or_none(_horizontal(ca - cb))
    if axis is None:
        raise RigError("found 4 leg chains but cannot tell fore from hind: their roots are at the same place; "
                       "expected the two pairs apart along the spine", hint="role_map")
    mid = 0.5 * float((ca + cb) @ axis)
    leg_joints = set()
    for lg in pa + pb:
        leg_joints |= lg.joints(ctx)
    rest = [j for j in range(ctx.n) if j not in leg_joints and not ctx.ignored[j]]
    # Head / tail names decide when present: which end of the spine they are at.
    named = 0.0
    for j in rest:
        s = ctx.hints[j].spine
        side = float(ctx.ref[j] @ axis) - mid
        if s in ("head", "headpart", "neck"):
            named += np.sign(side)
        elif s == "tail":
            named -= np.sign(side)
    if abs(named) >= 1.0:
        return (pa, pb, "names") if named > 0 else (pb, pa, "names")
    # The pose: toes point forward, the head end is higher, and (weakly) the hierarchy usually
    # starts at the hips.  Not the travel: an in-place clip (game cycles, treadmills) has
    # none, and the same rig must map the same way whatever its motion.
    feet, total = 0.0, 0.0
    for lg in pa + pb:
        v = ctx.ref[lg.roles["extremity"]] - ctx.ref[lg.roles["distal"]]
        feet += float(_horizontal(v) @ axis)
        total += float(np.linalg.norm(v))
    score = 2.0 * (feet / total if total > 0 else 0.0)
    ends_a = [ctx.h(j) for j in rest if float(ctx.ref[j] @ axis) > float(ca @ axis)]
    ends_b = [ctx.h(j) for j in rest if float(ctx.ref[j] @ axis) < float(cb @ axis)]
    if ends_a and ends_b:
        score += (max(ends_a) - max(ends_b)) / ctx.height
    if ctx.is_ancestor(bb, ba) and ba != bb:
        score += 0.3
    elif ctx.is_ancestor(ba, bb) and ba != bb:
        score -= 0.3
    if abs(score) < 0.05:
        ctx.notes.append("fore/hind could hardly be told from the pose; check the rig or give a role map")
    ctx.notes.append("fore/hind from the pose (toes, head height)")
    return (pa, pb, "topology") if score > 0 else (pb, pa, "topology")


def _left_right(ctx, pair, forward):
    """(left leg, right leg, source) of a pair: names first, then ``left = up x forward``."""
    s0, _ = _name_votes(ctx, pair[0].full)
    s1, _ = _name_votes(ctx, pair[1].full)
    if s0 > 0 > s1:
        return pair[0], pair[1], "names"
    if s1 > 0 > s0:
        return pair[1], pair[0], "names"
    left = np.cross([0.0, 1.0, 0.0], forward)
    m0 = np.mean([ctx.ref[j] for j in pair[0].chain], axis=0)
    m1 = np.mean([ctx.ref[j] for j in pair[1].chain], axis=0)
    d = float((m0 - m1) @ left)
    if abs(d) < 1e-3 * ctx.size:
        ctx.notes.append("left/right could hardly be told from the pose; check the rig or give a role map")
    return (pair[0], pair[1], "topology") if d >= 0 else (pair[1], pair[0], "topology")


def _greedy_roles(ctx, joints, limb):
    """Roles for an unordered set of joints: strongest name evidence first, each joint once."""
    horselink = any(ctx.hints[j].key == "horselink" for j in joints)
    calf = horselink_by_name(ctx.hints, joints) if limb == "hind" and not horselink else None
    cands = []
    for j in joints:
        h = ctx.hints[j]
        d = h.leg(limb) if calf is None else calf.get(j, h.leg(limb))
        if horselink and h.key == "foot" and not h.is_end:
            d = {"phalanx": 1.0}
        elif horselink and h.key in ("toe", "toes", "toebase") and not h.is_end:
            d = {"phalanx": 0.5}
        for role, w in d.items():
            if role == "skip":
                continue
            # Ties: an End Site for the tip, the lowest-numbered joint otherwise (Finger0 before Finger01).
            tie = (1 if (role == "extremity") == h.is_end else 0, -(h.index or 0))
            cands.append((w, tie, role, j))
    cands.sort(key=lambda c: (c[0], c[1]), reverse=True)
    roles, used = {}, set()
    for w, _, role, j in cands:
        if role in roles or j in used or w < 0.3:
            continue
        roles[role] = j
        used.add(j)
    if "root" not in roles and "clav" in roles and ctx.hints[roles["clav"]].leg(limb).get("root"):
        # "shoulder.L" alone is the shoulder joint, not an extra clavicle.
        roles["root"] = roles.pop("clav")
    if "extremity" not in roles and "phalanx" in roles:
        # No End Site among the tracks: the toe joint is the lowest point we have.
        roles["extremity"] = roles.pop("phalanx")
    return roles
