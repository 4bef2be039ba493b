"""Mapping a skeleton to the quadruped roles: automatic, from a TOML map, or both merged.

:func:`map_quadruped` maps from joint names where they are meaningful (Unreal, Rigify,
3ds Max Biped, Mixamo / AI4Animation, horse rigs) and from the hierarchy and the pose where
they are not; a role map's roles override the automatic ones.  The rules: ``docs/rig.md``.
"""

from __future__ import annotations


import numpy as np

from mkmquad.core.vocabulary import (FEET, FORE, FOOT_SIDE_LIMB, HIND, LEG_ROLES, OPTIONAL_LEG_ROLES, ROLE_NAMES,
                                     SPINE_REQUIRED, SPINE_ROLES)
from mkmquad.core.geometry import unit_or_none
from mkmquad.errors import RigError
from mkmquad.rigging.legs import (_describe, _fore_hind, _greedy_roles, _left_right, _legs_by_names,
                                  _legs_by_topology, _pairs)
from mkmquad.rigging.model import QuadrupedRig, check_rig
from mkmquad.rigging.nubs import trim_flat_nubs, trim_nubs
from mkmquad.rigging.role_map import _validate_map
from mkmquad.rigging.spine import _spine_flat, _spine_hierarchy
from mkmquad.rigging.tree import _Ctx, _horizontal, _roles_on_chain


def _auto_hierarchy(ctx):
    """Automatic mapping of a skeleton with a hierarchy.  Returns (spine, legs, method)."""
    by_names, problems = _legs_by_names(ctx)
    if len(by_names) == 4:
        legs = {f: by_names[f] for f in FEET}
        sources = {"names"}
    else:
        found, partial = _legs_by_topology(ctx)
        if found is None:
            names_part = ("; by names: " + "; ".join(problems)) if problems else ""
            what = f" ({_describe(ctx, partial)})" if partial else ""
            raise RigError(f"found {len(partial)} leg chain{'s' if len(partial) != 1 else ''}{what}; "
                           f"expected 4 (LF RF LH RH) reaching the ground, each of at least 4 joints "
                           f"(shoulder/hip, elbow/knee, wrist/ankle, extremity){names_part}")
        (a, b), (c, d) = _pairs(ctx, found)
        fore, hind, src_fh = _fore_hind(ctx, (found[a], found[b]), (found[c], found[d]))
        bust_j, pelvis_j = ctx.lca(fore[0].top, fore[1].top), ctx.lca(hind[0].top, hind[1].top)
        forward = unit_or_none(_horizontal(ctx.ref[bust_j] - ctx.ref[pelvis_j]))
        if forward is None:
            forward = unit_or_none(_horizontal(np.mean([ctx.ref[lg.top] for lg in fore], axis=0)
                                        - np.mean([ctx.ref[lg.top] for lg in hind], axis=0)))
        if forward is None:
            raise RigError("found 4 leg chains but cannot tell fore from hind: expected the fore and hind "
                           "pairs apart along the spine", hint="role_map")
        lf, rf, s1 = _left_right(ctx, fore, forward)
        lh, rh, s2 = _left_right(ctx, hind, forward)
        legs = {"LF": lf, "RF": rf, "LH": lh, "RH": rh}
        sources = {src_fh, s1, s2}
    # Hind legs first: their chains hang straight from the pelvis (no scapula), so whether
    # they have a phalanx joint tells how to read an unnamed fore chain of five joints
    # (scapula + four, or four + phalanx).
    if ctx.ref is not None:
        fwd = unit_or_none(_horizontal(np.mean([ctx.ref[legs[f].chain[0]] for f in FORE], axis=0)
                                - np.mean([ctx.ref[legs[f].chain[0]] for f in HIND], axis=0)))
        trim_nubs(ctx, legs, fwd)
    for foot in HIND:
        legs[foot].roles = _roles_on_chain(ctx, legs[foot].chain, "hind")
    hind_phalanx = sum("phalanx" in legs[f].roles for f in HIND)
    bonus = -0.5 if hind_phalanx == 0 else 0.5
    for foot in FORE:
        legs[foot].roles = _roles_on_chain(ctx, legs[foot].chain, "fore", bonus)
    spine = _spine_hierarchy(ctx, legs)
    method = "names" if sources == {"names"} else ("topology" if "names" not in sources else "names+topology")
    return spine, {f: legs[f].roles for f in FEET}, method


# --------------------------------------------------------------------------- joint tracks

def _auto_flat(ctx):
    """Joint tracks (no hierarchy): names only, proximity only to pick among spine joints."""
    legs, problems, clav = {}, [], {}
    sided = {}
    for j, h in enumerate(ctx.hints):
        if h.ignore or not h.is_leg or h.side is None:
            continue
        sided[j] = h
    # Sided leg words with no limb ("LeftHoof"): the foot whose joints are nearest.
    loose = [j for j, h in sided.items() if h.limb is None]
    for foot in FEET:
        side, limb = FOOT_SIDE_LIMB[foot]
        mine = [j for j, h in sided.items() if h.side == side and h.limb == limb]
        if ctx.ref is not None and mine:
            for j in loose:
                if ctx.hints[j].side != side:
                    continue
                others = [f for f in FEET if FOOT_SIDE_LIMB[f][0] == side and f != foot]
                d_me = min(np.linalg.norm(ctx.ref[j] - ctx.ref[k]) for k in mine)
                d_other = min((np.linalg.norm(ctx.ref[j] - ctx.ref[k]) for f in others
                               for k, h in sided.items() if (h.side, h.limb) == FOOT_SIDE_LIMB[f]), default=np.inf)
                if d_me < d_other:
                    mine.append(j)
        roles = _greedy_roles(ctx, mine, limb)
        clav[foot] = roles.pop("clav", None)
        need = ("root", "mid", "distal", "extremity")
        words = ROLE_NAMES[foot]
        miss = [words[r] for r in need if r not in roles]
        if miss:
            got = ", ".join(f"{words[r]}={ctx.names[j]}" for r, j in roles.items()) or "nothing"
            problems.append(f"{foot}: found {got}, missing {', '.join(miss)}")
            continue
        legs[foot] = dict(roles, _joints=mine)
    if problems:
        raise RigError("joint tracks have no hierarchy, so legs are mapped by joint names only: "
                       + "; ".join(problems)
                       + " (expected names such as LeftArm/upperarm_l/upper_arm.L, LeftForeArm, LeftHand, "
                         "LeftHandSite ...)", hint="role_map")
    if ctx.ref is not None and len(legs) == 4:
        trim_flat_nubs(ctx, legs)
    for roles in legs.values():
        roles.pop("_joints", None)
    spine = _spine_flat(ctx, legs, clav)
    return spine, legs, "names"


# --------------------------------------------------------------------------- public entry

def map_quadruped(skeleton, positions=None, role_map=None) -> QuadrupedRig:
    """Map the quadruped roles of a skeleton: automatically, a role map's roles winning.

    Parameters
    ----------
    skeleton : mkmquad.core.Skeleton
        Names, parents (-1 root), offsets.  A hierarchy-less skeleton (joint tracks) is
        mapped by joint names only.
    positions : array-like, shape (F, J, 3), optional
        World positions (metres, Y up); geometry is read from their median pose over a few
        frames.  Default: the rest pose of the offsets.
    role_map : dict, optional
        From :func:`load_role_map`.  Roles given there win; the others are found
        automatically (an empty string for ``phalanx`` / ``tail_tip`` means none).

    Returns
    -------
    QuadrupedRig
        ``method`` says how: ``names``, ``topology``, ``names+topology``, ``map`` or
        ``map+<automatic method>``.

    Raises
    ------
    RigError
        When four legs, a head or a pelvis cannot be found ("found 3 leg chains (...);
        expected 4 ..."), or a role map names a joint the skeleton lacks or puts a leg's
        joints out of hierarchy order.

    Notes
    -----
    The rules (names, topology, geometry) are in ``docs/rig.md``.
    """
    ctx = _Ctx(skeleton, positions)
    given = _validate_map(skeleton, role_map) if role_map else None
    auto = auto_error = None
    try:
        if ctx.flat and ctx.n > 1:
            auto = _auto_flat(ctx)
        else:
            auto = _auto_hierarchy(ctx)
    except RigError as exc:
        auto_error = exc
    if given is None:
        if auto_error is not None:
            raise auto_error
        spine, legs_g, method = auto
        legs = {f: {r: ctx.names[legs_g[f][r]] for r in LEG_ROLES if r in legs_g[f]} for f in FEET}
        rig = QuadrupedRig(spine, legs, skeleton.names, method, tuple(dict.fromkeys(ctx.notes)))
    else:
        rig = _merge(ctx, given, auto, auto_error)
    check_rig(rig)
    _check_order(ctx, rig, given)
    return rig


def _complete(given) -> bool:
    if any(not given["spine"].get(r) for r in SPINE_REQUIRED):
        return False
    for foot in FEET:
        roles = given["legs"].get(foot, {})
        if any(not roles.get(r) for r in LEG_ROLES if r not in OPTIONAL_LEG_ROLES):
            return False
    return True


def _merge(ctx, given, auto, auto_error) -> QuadrupedRig:
    """Role-map roles over the automatic ones (legs matched by the joints they share)."""
    src = given["source"]
    complete = _complete(given)
    if auto is None and not complete:
        gave = [f"spine.{r}" for r in given["spine"]] + [f"legs.{f}.{r}" for f in given["legs"]
                                                         for r in given["legs"][f]]
        raise RigError(f"{src}: the role map gives {', '.join(gave) or 'no roles'}; the other roles could not "
                       f"be found automatically: {auto_error}")
    spine, legs, used_auto = {}, {}, False
    if auto is not None:
        a_spine, a_legs, a_method = auto
        # Which automatic leg each mapped foot is (a swapped left/right stays consistent).
        joint_sets = {f: set(a_legs[f].values()) for f in FEET}
        assign = {}
        for foot in FEET:
            mapped = {ctx.names.index(v) for v in given["legs"].get(foot, {}).values() if v}
            hits = [f for f in FEET if mapped & joint_sets[f] and f not in assign.values()]
            if hits:
                assign[foot] = foot if foot in hits else hits[0]
        for foot in FEET:
            if foot in assign:
                continue
            sibling = {"LF": "RF", "RF": "LF", "LH": "RH", "RH": "LH"}[foot]
            for f in (foot, sibling) + FEET:
                if f not in assign.values():
                    assign[foot] = f
                    break
    for role in SPINE_ROLES:
        if role in given["spine"]:
            if given["spine"][role]:
                spine[role] = given["spine"][role]
        elif auto is not None and role in a_spine:
            spine[role] = a_spine[role]
            used_auto = True
    for foot in FEET:
        mine = given["legs"].get(foot, {})
        out = {}
        auto_leg = {}
        if auto is not None:
            auto_leg = {r: ctx.names[a_legs[assign[foot]][r]] for r in LEG_ROLES if r in a_legs[assign[foot]]}
        for role in LEG_ROLES:
            if role in mine:
                if mine[role]:
                    out[role] = mine[role]
            elif role in auto_leg:
                if role in OPTIONAL_LEG_ROLES and complete:
                    # Only with the mapped distal joint and extremity: a phalanx between other joints is wrong.
                    if (auto_leg.get("distal") != mine.get("distal")
                            or auto_leg.get("extremity") != mine.get("extremity")):
                        continue
                out[role] = auto_leg[role]
                used_auto = True
        legs[foot] = out
    method = "map"
    if used_auto:
        method = "map+" + a_method
    notes = tuple(dict.fromkeys(ctx.notes)) if used_auto else ()
    return QuadrupedRig(spine, legs, ctx.names, method, notes)


def _check_order(ctx, rig, given):
    """A leg's roles go down the hierarchy and no joint is in two legs."""
    src = given["source"] + ": role map: " if given else ""
    owner = {}
    for foot in FEET:
        for role, name in rig.legs[foot].items():
            role = ROLE_NAMES[foot][role]
            if name in owner and owner[name][0] != foot:
                raise RigError(f"{src}{foot} {role} = {name!r}: expected each joint in one leg, "
                               f"found it also in {owner[name][0]} ({owner[name][1]})")
            if name in owner:
                raise RigError(f"{src}{foot}: expected distinct joints for each role, found {name!r} "
                               f"as {owner[name][1]} and {role}")
            owner[name] = (foot, role)
    if ctx.flat:
        return
    for foot in FEET:
        chain = [(ROLE_NAMES[foot][r], rig.legs[foot][r]) for r in LEG_ROLES if r in rig.legs[foot]]
        for (r1, n1), (r2, n2) in zip(chain, chain[1:]):
            if not ctx.is_ancestor(ctx.names.index(n1), ctx.names.index(n2)):
                raise RigError(f"{src}leg {foot}: expected {r2} {n2!r} below {r1} {n1!r} in the hierarchy, "
                               f"found it elsewhere")


__all__ = ["map_quadruped"]
