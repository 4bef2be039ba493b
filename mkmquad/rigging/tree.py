"""The mapping context (rest pose, forward axis, name votes) and role assignment along a chain.
"""

from __future__ import annotations


import numpy as np

from mkmquad.core.geometry import sample_frames
from mkmquad.core.kinematics import rest_positions
from mkmquad.errors import RigError
from mkmquad.rigging.belt import forward_axis, ground_steps, stillest
from mkmquad.rigging.names import parse_joint_name
from mkmquad.rigging.nubs import horselink_weights


# =========================================================================== geometry helpers

def _reference_pose(skeleton, positions):
    """A pose to read geometry from.

    With positions: the median over (at most 16) sampled frames of each joint, after moving
    every frame's centroid to the vertical axis and its lowest joint to height 0, so a
    walking or jumping animal still gives a standing-like pose.  Without positions: the rest
    pose from the offsets (None for a hierarchy-less skeleton).
    """
    if positions is not None:
        p = np.asarray(positions, dtype=np.float64)
        if p.ndim == 2:
            p = p[None]
        if p.ndim != 3 or p.shape[1:] != (skeleton.n_joints, 3):
            raise RigError(f"positions: expected shape (n_frames, {skeleton.n_joints}, 3), got {p.shape}")
        if p.shape[0] > 0:
            idx = sample_frames(p.shape[0], 16)
            q = p[idx].copy()
            centroid = np.nanmean(q, axis=1)
            q[..., 0] -= centroid[:, None, 0]
            q[..., 2] -= centroid[:, None, 2]
            q[..., 1] -= np.nanmin(q[..., 1], axis=1, keepdims=True)
            return np.nanmedian(q, axis=0)
    if skeleton.is_flat and skeleton.n_joints > 1:
        return None
    return rest_positions(skeleton)


def _stance_motion(positions, leg, belt):
    """How much a foot moves while it supports, the ground's step ``belt`` ((F-1, 3), or
    None: a still ground) removed: the least, over the leg's joints ``leg``, of the median
    step over that joint's stillest frames (:func:`mkmquad.rigging.belt.stillest`), in
    metres per frame (0 when no joint has finite steps)."""
    best = np.inf
    for j in leg:
        d = np.diff(positions[:, j], axis=0)
        d = np.linalg.norm(d if belt is None else d - belt, axis=1)
        if np.all(np.isfinite(d)):
            best = min(best, float(np.median(d[stillest(positions[1:, j, 1], d)])))
    return best if np.isfinite(best) else 0.0


def _horizontal(v):
    v = np.array(v, dtype=np.float64)
    v[..., 1] = 0.0
    return v


# =========================================================================== the mapper

class _Ctx:
    """Everything the automatic mapping reads: hierarchy, names, reference pose."""

    def __init__(self, skel, positions):
        self.skel = skel
        self.names = skel.names
        self.n = skel.n_joints
        self.parents = [int(p) for p in skel.parents]
        self.hints = [parse_joint_name(n) for n in skel.names]
        self.ref = _reference_pose(skel, positions)
        self.positions = None
        if positions is not None and self.ref is not None:
            p = np.asarray(positions, dtype=np.float64)
            self.positions = p if p.ndim == 3 else None
        self.flat = skel.is_flat
        self.children = [[] for _ in range(self.n)]
        for j, p in enumerate(self.parents):
            if p >= 0:
                self.children[p].append(j)
        self.depth = [0] * self.n
        for j, p in enumerate(self.parents):
            self.depth[j] = self.depth[p] + 1 if p >= 0 else 0
        self.ignored = [False] * self.n
        for j, p in enumerate(self.parents):
            self.ignored[j] = self.hints[j].ignore or (p >= 0 and self.ignored[p])
        if self.ref is not None:
            ext = self.ref.max(axis=0) - self.ref.min(axis=0)
            self.size = float(ext.max()) or 1.0
            self.ground = float(self.ref[:, 1].min())
            self.height = float(self.ref[:, 1].max() - self.ground) or self.size
            eps = 1e-5 * self.size
            self.zero = [p >= 0 and float(np.linalg.norm(self.ref[j] - self.ref[p])) < eps
                         for j, p in enumerate(self.parents)]
        else:
            self.size, self.ground, self.height = 1.0, 0.0, 1.0
            self.zero = [False] * self.n
        self.belts = {}  # joint -> the ground's step under its leg (F-1, 3): :meth:`read_ground`
        self.notes = []

    # -- motion seen from the ground
    def read_ground(self, legs, fore, hind, members):
        """Read the ground's motion under each leg from the joints of the *other* legs that
        may stand on it (``legs``: per leg, joint indices), the body's forward axis from the
        ``fore`` and ``hind`` leg tops.

        Three readings (``docs/rig.md`` section 2): the ground still (the body travels over
        it, the clip as it is), a belt at a constant velocity (the median over the frames
        of :func:`mkmquad.rigging.belt.ground_steps`), or the ground frame by frame (those
        steps).  The one in which the feet are stillest while they support holds
        (:func:`_stance_motion`, summed over the legs).  A leg never reads the ground from
        its own joints, so that a joint is not still merely because it gave the ground its
        step.  ``members``: per leg, every joint whose motion is then read with that leg's
        ground (:meth:`ground_motion`).
        """
        self.belts = {}
        if self.positions is None or self.positions.shape[0] < 2 or len(legs) < 2:
            return
        fwd = forward_axis(self.positions, fore, hind)
        readings = []                                   # per leg: [still, constant, per frame]
        for f in range(len(legs)):
            steps = ground_steps(self.positions, legs[:f] + legs[f + 1:], fwd)
            readings.append([None, np.broadcast_to(np.median(steps, axis=0), steps.shape), steps])
        score = [sum(_stance_motion(self.positions, legs[f], r[k]) for f, r in enumerate(readings))
                 for k in range(3)]
        k = int(np.argmin(score))
        self.belts = {j: readings[f][k] for f, joints in enumerate(members) for j in joints}

    def ground_motion(self, j):
        """Joint ``j`` seen from the ground under its leg: ``(step (F-1, 3), height (F,))``.

        The step is the joint's own minus the ground's (:meth:`read_ground`); the height is
        the clip's minus the ground's median vertical step times the frame (an inclined belt
        climbs at a constant rate; a horizontal translation leaves heights as they are).
        """
        p = self.positions[:, j]
        step = np.diff(p, axis=0)
        belt = self.belts.get(j)
        if belt is None:
            return step, p[:, 1]
        rise = float(np.median(belt[:, 1]))
        return step - belt, p[:, 1] - rise * np.arange(p.shape[0])

    # -- hierarchy
    def subtree(self, j):
        out, stack = [], [j]
        while stack:
            k = stack.pop()
            out.append(k)
            stack.extend(self.children[k])
        return out

    def ancestors(self, j):
        out = []
        while j >= 0:
            out.append(j)
            j = self.parents[j]
        return out

    def lca(self, a, b):
        anc = set(self.ancestors(a))
        for k in self.ancestors(b):
            if k in anc:
                return k
        return -1

    def is_ancestor(self, a, b):
        """``a`` is ``b`` or an ancestor of ``b``."""
        return a in self.ancestors(b)

    def path(self, a, b):
        """Joints on the tree path from a to b (both included)."""
        c = self.lca(a, b)
        up = self.ancestors(a)
        up = up[: up.index(c) + 1]
        down = self.ancestors(b)
        down = down[: down.index(c)]
        return up + down[::-1]

    def leaves_under(self, j):
        return [k for k in self.subtree(j) if not self.children[k] and not self.ignored[k]]

    def h(self, j):
        return float(self.ref[j, 1] - self.ground)

    def nonzero(self, joints):
        """Drop joints that sit on their parent (End Sites of length 0, helper duplicates)."""
        return [j for j in joints if not self.zero[j]]

    def reach(self, j):
        """Longest distance (metres) from j down to a leaf of its subtree."""
        best = 0.0
        for leaf in self.leaves_under(j):
            c = self.ancestors(leaf)
            c = c[: c.index(j) + 1]
            length = sum(float(np.linalg.norm(self.ref[c[i]] - self.ref[c[i + 1]])) for i in range(len(c) - 1))
            best = max(best, length)
        return best


def _assign_chain(weights, phalanx_bonus=0.5):
    """Best role assignment along a chain (top -> tip) given each joint's name weights.

    Every monotone assignment root < mid < distal < [phalanx] < extremity = last joint is
    scored: a joint given a role its name suggests earns ``2 w - w_max``, joints above the
    root are dropped (clavicle / scapula: cheap, 0.1, free when so named), joints between
    root and extremity left without a role cost 1, and having a phalanx earns
    ``phalanx_bonus`` (0.5).  With no names this gives the topological rule: 4 joints -> no
    phalanx, 5 -> phalanx, more -> the top ones dropped; with a bonus of -0.5, 5 joints ->
    a scapula on top and no phalanx.

    Returns ``({role: position in chain}, score)`` or ``(None, -inf)`` when shorter than 4.
    """
    n = len(weights)
    if n < 4:
        return None, float("-inf")
    w = [dict(x) for x in weights]
    mx = [max(d.values()) if d else 0.0 for d in w]

    def s(j, role):
        return 2.0 * w[j].get(role, 0.0) - mx[j]

    best, best_score = None, float("-inf")
    last = n - 1
    for r0 in range(0, n - 3):
        top = sum(s(j, "clav") - 0.1 for j in range(r0))
        for r1 in range(r0 + 1, n - 2):
            for r2 in range(r1 + 1, n - 1):
                for r3 in [None] + list(range(r2 + 1, last)):
                    chosen = {"root": r0, "mid": r1, "distal": r2, "extremity": last}
                    if r3 is not None:
                        chosen["phalanx"] = r3
                    sc = top + phalanx_bonus * (r3 is not None)
                    taken = set(chosen.values())
                    for role, j in chosen.items():
                        sc += s(j, role)
                    for j in range(r0 + 1, last):
                        if j not in taken:
                            sc += s(j, "skip") - 1.0
                    if sc > best_score + 1e-9:
                        best, best_score = chosen, sc
    return best, best_score


def _chain_weights(ctx, chain, limb):
    hints = [ctx.hints[j] for j in chain]
    horselink = any(h.key == "horselink" for h in hints)
    out = []
    for h in hints:
        d = h.leg(limb)
        if horselink and h.key == "foot" and not h.is_end:
            d = {"phalanx": 1.0}
        elif horselink and h.key in ("toe", "toes", "toebase") and not h.is_end:
            d = {"phalanx": 0.5}
        out.append(d)
    if limb == "hind" and not horselink:
        out = horselink_weights(hints, out)
    return out


def _roles_on_chain(ctx, chain, limb, phalanx_bonus=0.5):
    """{generic role: joint index} for a chain, or None when it cannot be a leg."""
    pos, _ = _assign_chain(_chain_weights(ctx, chain, limb), phalanx_bonus)
    if pos is None:
        return None
    return {role: chain[i] for role, i in pos.items()}


def _name_votes(ctx, joints):
    """(side vote: + left, limb vote: + fore) summed over the names of some joints."""
    side = limb = 0.0
    for j in joints:
        h = ctx.hints[j]
        if h.side:
            side += 1.0 if h.side == "L" else -1.0
        if h.limb and h.is_leg:
            wgt = 3.0 if h.explicit_limb else 1.0
            limb += wgt if h.limb == "fore" else -wgt
    return side, limb


class _Leg:
    """A leg chain found in the hierarchy: from its top (first joint below the branch) to a tip."""

    def __init__(self, ctx, top, leaf, branch):
        self.top, self.leaf, self.branch = top, leaf, branch
        full = ctx.ancestors(leaf)
        full = full[: full.index(top) + 1][::-1]
        self.full = full
        self.chain = ctx.nonzero(full)
        self.roles = None  # {generic role: joint}

    def joints(self, ctx):
        return set(ctx.subtree(self.top))


def _descend(ctx, j, score):
    """Follow children from j to a leaf: highest ``score(subtree)``, then the lowest leaf."""
    while True:
        kids = [c for c in ctx.children[j] if not ctx.ignored[c]]
        if not kids:
            return j

        def key(c):
            leaves = ctx.leaves_under(c)
            low = min((ctx.h(x) for x in leaves), default=0.0)
            depth = max((len(ctx.ancestors(x)) for x in leaves), default=0)
            return (score(c), -round(low / (0.02 * ctx.size)), depth)

        j = max(kids, key=key)
