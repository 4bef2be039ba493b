"""Finding the spine roles (pelvis, bust, neck, head, tail tip) once the legs are known.
"""

from __future__ import annotations


import numpy as np

from mkmquad.core.vocabulary import FORE, HIND
from mkmquad.core.geometry import unit_or_none
from mkmquad.errors import RigError
from mkmquad.rigging.tree import _descend, _horizontal


def _spine_hierarchy(ctx, legs):
    """pelvis, bust, neck, head, tail_tip from the legs' branch points and the names."""
    pelvis, bust = _pelvis_and_bust(ctx, legs)
    spine_path = set(ctx.path(pelvis, bust))
    leg_set = set()
    for lg in legs.values():
        leg_set |= lg.joints(ctx)
    forward = _forward(ctx, legs, pelvis, bust)
    head_root, path = _head_chain(ctx, bust, pelvis, spine_path, leg_set, forward)
    head = _head(ctx, path)
    neck = _neck(ctx, path, head, bust)
    if neck == bust:
        neck, bust = _bust_below_the_neck(ctx, bust, pelvis)
    spine = {"pelvis": ctx.names[pelvis], "bust": ctx.names[bust], "neck": ctx.names[neck],
             "head": ctx.names[head]}
    tip = _tail_tip(ctx, pelvis, spine_path | leg_set | set(ctx.subtree(head_root)), forward)
    if tip is not None:
        spine["tail_tip"] = ctx.names[tip]
    return spine


def _named_in(ctx, j, kinds):
    """How many joints below ``j`` (itself included) have a spine name of ``kinds``."""
    return sum(1 for k in ctx.subtree(j) if ctx.hints[k].spine in kinds and not ctx.ignored[k])


def _pelvis_and_bust(ctx, legs):
    """The branch points of the hind and the fore legs (a pelvis-named joint just above wins)."""
    pelvis = ctx.lca(legs["LH"].top, legs["RH"].top)
    bust = ctx.lca(legs["LF"].top, legs["RF"].top)
    if ctx.hints[pelvis].spine != "pelvis":
        # 3ds Max Biped hangs the thighs from "Bip01 Spine", a hair above "Bip01 Pelvis":
        # a pelvis-named joint just above the branch point is the pelvis.
        for a in ctx.ancestors(pelvis)[1:3]:
            if ctx.hints[a].spine == "pelvis" and np.linalg.norm(ctx.ref[a] - ctx.ref[pelvis]) <= 0.1 * ctx.size \
                    and not ctx.is_ancestor(bust, a):
                return a, bust
    return pelvis, bust


def _forward(ctx, legs, pelvis, bust):
    """Horizontal unit vector pelvis -> bust, else hind legs -> fore legs, else +Z."""
    forward = unit_or_none(_horizontal(ctx.ref[bust] - ctx.ref[pelvis]))
    if forward is None:
        forward = unit_or_none(_horizontal(np.mean([ctx.ref[legs[f].top] for f in FORE], axis=0)
                                    - np.mean([ctx.ref[legs[f].top] for f in HIND], axis=0)))
    return forward if forward is not None else np.array([0.0, 0.0, 1.0])


def _head_chain(ctx, bust, pelvis, spine_path, leg_set, forward):
    """What leaves the bust neither towards the pelvis nor down a leg: its first joint and
    the path from it to the head end (zero-length joints removed)."""
    cands = [c for c in ctx.children[bust] if c not in spine_path and c not in leg_set and not ctx.ignored[c]]
    if bust == pelvis:
        cands = [c for c in cands if float((ctx.ref[c] - ctx.ref[bust]) @ forward) >= 0
                 or _named_in(ctx, c, ("head", "neck", "headpart"))]
    if not cands:
        raise RigError(f"expected a neck and head beyond the bust {ctx.names[bust]!r} (where the fore legs hang), "
                       f"found no other chain there")
    head_root = max(cands, key=lambda c: (_named_in(ctx, c, ("head", "neck")) > 0,
                                          _named_in(ctx, c, ("headpart",)) > 0,
                                          -_named_in(ctx, c, ("tail",)), ctx.reach(c)))
    head_leaf = _descend(ctx, head_root, lambda c: (_named_in(ctx, c, ("head",)) > 0,
                                                     _named_in(ctx, c, ("neck",)) > 0, len(ctx.subtree(c))))
    path = ctx.ancestors(head_leaf)
    path = ctx.nonzero(path[: path.index(head_root) + 1][::-1])
    return head_root, path or [head_root]


def _head(ctx, path):
    """The head-named joint of the head chain, else the first joint where the head branches
    (jaw, ears ...), else the last joint that is not a tip."""
    heads = [j for j in path if ctx.hints[j].spine == "head" and not ctx.hints[j].is_end]
    if heads:
        return heads[0]
    for j in path[1:]:
        if len([c for c in ctx.children[j] if not ctx.zero[c] and not ctx.ignored[c]]) >= 2:
            return j
    inner = [j for j in path if ctx.children[j] and any(not ctx.zero[c] for c in ctx.children[j])]
    return inner[-1] if inner else path[0]


def _neck(ctx, path, head, bust):
    """The neck-named joint of the head chain, else its first joint, else the bust itself."""
    necks = [j for j in path if ctx.hints[j].spine == "neck" and not ctx.hints[j].is_end]
    if necks and necks[0] != head:
        return necks[0]
    if ctx.hints[bust].spine == "neck" or path[0] == head:
        return bust
    return path[0]


def _bust_below_the_neck(ctx, bust, pelvis):
    """``(neck, bust)`` when the fore legs hang from the base of the neck.

    3ds Max Biped hangs its clavicles from "Bip01 Neck" and the head from it directly: the
    bust is one joint down the back, so that bust -> neck is a real segment of the spine.
    """
    back = ctx.nonzero(ctx.path(bust, pelvis))[1:-1]
    if not back:
        raise RigError(f"the fore legs and the head hang from the same joint {ctx.names[bust]!r}, with no "
                       f"joint between it and the pelvis {ctx.names[pelvis]!r}: expected a neck segment "
                       f"between bust and head", hint="role_map")
    ctx.notes.append(f"bust = {ctx.names[back[0]]} (one joint below {ctx.names[bust]}, which carries both the "
                     f"fore legs and the head)")
    return bust, back[0]


def _tail_tip(ctx, pelvis, taken, forward):
    """The tip of what leaves the pelvis away from the bust, the legs and the head side
    (``taken``): a tail-named chain on the midline, else the longest unnamed chain of two
    segments or more going backwards; None when there is none."""
    tails = [c for c in ctx.children[pelvis] if c not in taken and not ctx.ignored[c]]
    named_tails = [c for c in tails if _named_in(ctx, c, ("tail",))]
    tip = None
    if named_tails:
        # A tail runs on the midline: a sided "tail" chain (Dog_LeftTail001) is a helper.
        root = max(named_tails, key=lambda c: (ctx.hints[c].side is None, ctx.reach(c)))
        tip = _descend(ctx, root, lambda c: (_named_in(ctx, c, ("tail",)), len(ctx.subtree(c))))
    else:
        best = None
        for c in tails:
            leaf = _descend(ctx, c, lambda k: len(ctx.subtree(k)))
            chain = ctx.ancestors(leaf)
            chain = ctx.nonzero(chain[: chain.index(c) + 1])
            behind = float((ctx.ref[leaf] - ctx.ref[pelvis]) @ forward) < 0
            # An unnamed tail must be a chain of at least two segments going backwards.
            if len(chain) >= 2 and behind and ctx.hints[leaf].spine is None:
                if best is None or ctx.reach(c) > best[0]:
                    best = (ctx.reach(c), leaf)
        if best:
            tip = best[1]
    if tip is None:
        return None
    while ctx.zero[tip] and ctx.parents[tip] >= 0:
        tip = ctx.parents[tip]
    return tip if tip != pelvis else None


def _spine_flat(ctx, legs, clav):
    hints = ctx.hints

    def joints_of(kinds):
        return [j for j, h in enumerate(hints) if h.spine in kinds and not h.ignore and h.side is None]

    def nearest(cands, target):
        if ctx.ref is None or target is None:
            return max(cands, key=lambda j: hints[j].index or 0)
        return min(cands, key=lambda j: float(np.linalg.norm(ctx.ref[j] - target)))

    def mid_of(feet):
        # The links start at the clavicles when the tracks have them, else at the shoulders / hips.
        if ctx.ref is None:
            return None
        return np.mean([ctx.ref[clav[f] if clav.get(f) is not None else legs[f]["root"]] for f in feet], axis=0)

    missing = []
    pelvises = joints_of(("pelvis",))
    spines = joints_of(("spine", "chest"))
    if pelvises:
        pelvis = nearest(pelvises, mid_of(HIND))
    elif spines:
        pelvis = nearest(spines, mid_of(HIND))
        ctx.notes.append("pelvis: the spine joint nearest the hips (no joint named pelvis/hips)")
    else:
        pelvis = None
        missing.append("pelvis (a joint named Hips/pelvis)")
    necks = [j for j in joints_of(("neck",)) if not hints[j].is_end]
    # The bust is where the fore legs' links start: the spine, chest or neck joint nearest
    # the clavicles (3ds Max Biped hangs them from its first neck joint).
    bust_cands = [j for j in spines + necks if j != pelvis]
    if ctx.ref is None:
        bust_cands = [j for j in spines if j != pelvis] or bust_cands
    bust = nearest(bust_cands, mid_of(FORE)) if bust_cands else None
    if bust is None:
        missing.append("bust (a spine/chest joint where the fore legs hang)")
    heads = [j for j in joints_of(("head",)) if not hints[j].is_end]
    head = min(heads, key=lambda j: hints[j].index or 0) if heads else None
    if head is None:
        missing.append("head (a joint named Head)")
    after = [j for j in necks if j != bust]
    neck = min(after, key=lambda j: hints[j].index or 0) if after else bust
    if neck == bust and bust is not None:
        # The clavicles nearest a neck joint (3ds Max Biped): that joint is the neck, the
        # bust the spine / chest joint nearest to it, so bust -> neck is a real segment.
        back = [j for j in spines if j not in (pelvis, bust)]
        if not back:
            missing.append(f"a spine/chest joint below the neck {ctx.names[bust]!r} (the fore legs hang from the "
                           f"neck, so the bust must be another joint)")
        else:
            bust = nearest(back, ctx.ref[neck] if ctx.ref is not None else None)
            ctx.notes.append(f"bust = {ctx.names[bust]} (the spine joint nearest {ctx.names[neck]}, which "
                             f"carries the fore legs)")
    if missing:
        raise RigError("joint tracks have no hierarchy, so the spine is mapped by joint names only: expected "
                       + ", ".join(missing) + ", found none", hint="role_map")
    spine = {"pelvis": ctx.names[pelvis], "bust": ctx.names[bust], "neck": ctx.names[neck],
             "head": ctx.names[head]}
    tails = joints_of(("tail",))
    if tails:
        ends = [j for j in tails if hints[j].is_end]
        if ends:
            tip = max(ends, key=lambda j: (hints[j].side is None, hints[j].index or 0))
        elif ctx.ref is not None:
            tip = max(tails, key=lambda j: float(np.linalg.norm(ctx.ref[j] - ctx.ref[pelvis])))
        else:
            tip = max(tails, key=lambda j: hints[j].index or 0)
        spine["tail_tip"] = ctx.names[tip]
    return spine
