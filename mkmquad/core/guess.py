"""Units and up axis of a source that declares neither, from the body, with the evidence.

Both guesses are made in source units and axes, before anything else is known (no rig).
Each returns the value and a JSON-able ``evidence`` dict (``info --json`` shows it as
``units_evidence`` / ``up_evidence``); ``evidence["close"]`` says the other answer was nearly
as good, and the reader then warns on stderr.  The rules are in ``docs/conventions.md``.

Up axis (Y or Z) -- from where the feet are, not from travel: the floor holds several feet
at once at the bottom of the up axis, while its top is one limb (a head, a tail tip); along
a horizontal axis both ends are alike (a nose and a tail tip, the left and the right
feet).  Per sampled frame and candidate axis, the limbs (leaves grouped per foot: two
leaves whose common ancestor is at most three joints above both are one foot; for joint
tracks every joint) whose lowest joint lies within 5 % of the body size of the lowest
limb, minus those whose highest joint lies within 5 % of the highest limb (the same with
the second lowest / highest limb as the reference, so that one stray nub under the floor
does not set the floor alone; the mean of both), averaged over frames.  The larger wins;
when the two differ by less than half a limb, or three standard errors of the mean on few
frames (``3 / sqrt(frames)``), the floor does not decide (a biped has two feet down, one head
up; a galloping dog has few feet down and its head and two tails up).  The legs then decide:
legs hang below the body, so along up most limbs point down from the joint
``HANG_REACH`` (0.3) of the body size up their chain (the elbow or knee of a leg), while along
a horizontal axis a nose pointing one way is matched by a tail pointing the other.  A limb
*hangs* along an axis when its median direction over the sampled frames is within 60 degrees
of straight down (component below ``-HANG_COS``, 0.5) and *rises* when within 60 degrees of
straight up; hanging minus rising limbs per axis, the larger is up (``hanging`` in the
evidence, the winner as ``tiebreak``).  The guess stays *close* unless that count differs by
``HANG_DECISIVE`` (3) limbs: more than a head and a tail can make up.  Equal counts fall to the
rule joint tracks use (below).

Units (m, cm, mm; inches and feet are never guessed) -- from the body's size, checked by how
fast it moves:

* the largest extent of the skeleton (median over sampled frames) is read in each unit; a
  quadruped from a cat to an elephant measures 0.3 to 8 m (``SIZE_RANGE``), so the units
  that give such a size are candidates;
* when the body travels, its Froude number ``v^2 / (g h)`` (root speed ``v``, root height
  ``h`` above the lowest joint) changes with the unit (``v^2 / h`` scales like a length):
  locomotion spans 0.02 to 8 (``FROUDE_RANGE``; walk 0.1-0.5, gallop up to ~5), so a unit
  giving a Froude number outside it is dropped when another remains;
* of the candidates left, the one whose size is nearest (in ratio) to 1.2 m wins; close
  when another candidate is left.
"""

from __future__ import annotations

import numpy as np

from mkmquad.core.geometry import sample_frames as _sample
from mkmquad.core.vocabulary import GRAVITY

UNIT_SCALE = {"m": 1.0, "cm": 0.01, "mm": 0.001}
SIZE_RANGE = (0.3, 8.0)         #: metres: largest extent of a quadruped, small dog or cat to elephant
TYPICAL_SIZE = 1.2              #: metres: the middle of it (geometric), for ties
FROUDE_RANGE = (0.02, 8.0)      #: v^2 / (g h) of locomotion
HANG_REACH = 0.3                #: of the body size: how far up its chain a limb's direction is read
HANG_COS = 0.5                  #: cos 60 deg: a limb within 60 deg of straight down hangs
HANG_DECISIVE = 3               #: limbs: a hanging count no head and tail can make up



def body_extent(p) -> float:
    """Largest bounding-box extent (source units), median over the frames given."""
    if p.shape[0] == 0:
        return 0.0
    return float(np.median((np.nanmax(p, axis=1) - np.nanmin(p, axis=1)).max(axis=1)))


def guess_units(positions, fps=None, up_axis: int = 1):
    """``(unit, evidence)`` for source positions ``(F, J, 3)`` (see the module)."""
    p = np.asarray(positions, dtype=np.float64)
    idx = _sample(p.shape[0], 64)
    extent = body_extent(p[idx]) if len(idx) else 0.0
    sizes = {u: extent * s for u, s in UNIT_SCALE.items()}
    cands = [u for u, v in sizes.items() if SIZE_RANGE[0] <= v <= SIZE_RANGE[1]] or list(UNIT_SCALE)
    froude = None
    if fps and p.shape[0] >= 2 and extent > 0:
        root = p[:, 0]
        horiz = [a for a in range(3) if a != up_axis]
        dur = (p.shape[0] - 1) / float(fps)
        travel = float(np.linalg.norm(root[-1, horiz] - root[0, horiz]))
        v = travel / dur if dur > 0 else 0.0
        h = float(np.median(root[:, up_axis] - np.nanmin(p[:, :, up_axis], axis=1)))
        if v > 0.05 * extent and h > 0:
            froude = {u: v * v * s / (GRAVITY * h) for u, s in UNIT_SCALE.items()}
            ok = [u for u in cands if FROUDE_RANGE[0] <= froude[u] <= FROUDE_RANGE[1]]
            if ok:
                cands = ok
    best = min(cands, key=lambda u: abs(np.log(max(sizes[u], 1e-300) / TYPICAL_SIZE)))
    evidence = {"rule": "body size in each unit within 0.3-8 m, Froude number of the travel within 0.02-8, "
                        "then the size nearest 1.2 m",
                "extent": extent, "size_m": sizes, "froude": froude, "candidates": cands,
                "close": len(cands) > 1}
    return best, evidence


def _limbs(parents, depth):
    """Limb label per leaf (two leaves whose common ancestor is at most three joints above
    either are one foot) and the leaf indices."""
    J = len(parents)
    has_child = np.zeros(J, bool)
    for j in range(J):
        if parents[j] >= 0:
            has_child[parents[j]] = True
    leaves = [j for j in range(J) if not has_child[j]]
    label = {}
    reps = []
    for j in leaves:
        for r, k in enumerate(reps):
            c = _lca(j, k, parents)
            if c >= 0 and depth[j] - depth[c] <= 3 and depth[k] - depth[c] <= 3:
                label[j] = r
                break
        else:
            label[j] = len(reps)
            reps.append(j)
    return np.asarray(leaves), np.asarray([label[j] for j in leaves])


def _lca(a, b, parents):
    anc = set()
    while a >= 0:
        anc.add(a)
        a = parents[a]
    while b >= 0 and b not in anc:
        b = parents[b]
    return b


def _count_near(values, groups, near):
    """Per frame, the groups at the bottom and at the top of ``values`` (F, K).

    Each group's lowest (highest) member is its level; the groups within ``near`` of the
    lowest level, or beyond, are counted, and likewise of the second lowest (so that one
    stray joint, a nub under the floor, does not set the floor alone); the mean of both.
    """
    n = int(groups.max()) + 1
    F = values.shape[0]
    lo = np.full((F, n), np.inf)
    hi = np.full((F, n), -np.inf)
    for g in range(n):  # a loop over limbs (a handful), vectorized over frames
        sel = values[:, groups == g]
        lo[:, g] = sel.min(axis=1)
        hi[:, g] = sel.max(axis=1)
    if n < 2:
        return np.ones(F), np.ones(F)
    at_lo = at_hi = 0.0
    for k in (0, 1):  # the lowest and the second lowest level as references, averaged
        ref_lo = np.sort(lo, axis=1)[:, k:k + 1]
        ref_hi = -np.sort(-hi, axis=1)[:, k:k + 1]
        at_lo = at_lo + 0.5 * (lo < ref_lo + near).sum(axis=1)
        at_hi = at_hi + 0.5 * (hi > ref_hi - near).sum(axis=1)
    return at_lo, at_hi


def guess_up(positions, parents=None):
    """``(axis name 'y' or 'z', evidence)`` for source positions ``(F, J, 3)``.

    The floor holds several feet at once at the bottom of the up axis, while the other end
    of it (a head, a tail tip) is one limb; along a horizontal axis both ends are alike (a
    nose and a tail tip, or the left and the right feet).  Per sampled frame, the limbs
    (leaves grouped per foot; every joint for joint tracks) within 5 % of the body size of
    the lowest value, minus those within 5 % of the highest, mean over frames: the
    larger wins.  When they differ by less than half a limb the limbs hanging below the
    body decide (:func:`_hanging`), and the guess is close unless they differ by
    ``HANG_DECISIVE`` limbs.
    """
    p = np.asarray(positions, dtype=np.float64)
    idx = _sample(p.shape[0], 32)
    q = p[idx]
    if q.shape[0] == 0:
        return "y", {"rule": "no frames", "close": True}
    size = body_extent(q) or 1.0
    hier = parents is not None and not np.all(np.asarray(parents) < 0)
    if not hier:
        # Joint tracks: no limbs to group.  The per-frame minimum is steady along up and
        # travels along the forward axis; for a still pose, more joints lie near the floor
        # (:func:`_steady_up`, the rule before limbs were counted).
        counts = {}
        for axis, name in ((1, "y"), (2, "z")):
            v = q[..., axis]
            counts[name] = float(np.mean(np.sum(v - v.min(axis=1, keepdims=True) < 0.05 * size, axis=1)))
        spread = {name: float(np.std(p[..., axis].min(axis=1))) / size for axis, name in ((1, "y"), (2, "z"))}
        best = _steady_up(p[_sample(p.shape[0], 32)])
        hi = max(counts.values())
        steady = min(spread, key=spread.get)
        agree = (best == ("z" if counts["z"] > counts["y"] else "y")) or (best == steady)
        return best, {"rule": "no hierarchy: the axis along which the lowest joint stays steady while it travels "
                              "along the other, else the one with more joints within 5 % of the body size of "
                              "the lowest", "near_floor": counts, "min_spread": spread,
                      "close": hi == 0 or (abs(counts["y"] - counts["z"]) < 0.2 * hi and not agree)}
    if hier:
        parents = [int(x) for x in parents]
        depth = [0] * len(parents)
        for j in range(len(parents)):
            depth[j] = depth[parents[j]] + 1 if parents[j] >= 0 else 0
        joints, groups = _limbs(parents, depth)
        what = "limbs (leaves grouped per foot)"
    else:
        joints, groups = np.arange(p.shape[1]), np.arange(p.shape[1])
        what = "joints (no hierarchy)"
    score, ends = {}, {}
    for axis, name in ((1, "y"), (2, "z")):
        at_lo, at_hi = _count_near(q[:, joints, axis], groups, 0.05 * size)
        score[name] = float(np.mean(at_lo - at_hi))
        ends[name] = {"at_bottom": float(np.median(at_lo)), "at_top": float(np.median(at_hi))}
    best = "z" if score["z"] > score["y"] else "y"
    # A mean of per-frame limb counts (spread about one limb): half a limb, or three
    # standard errors on few frames.
    close = bool(abs(score["y"] - score["z"]) < max(0.5, 3.0 / np.sqrt(q.shape[0])))
    tiebreak = hanging = None
    if close:
        # The floor does not decide: the legs hang below the body along up.
        hanging = _hanging(q, parents, joints, groups, size)
        margin = hanging["y"] - hanging["z"]
        if margin:
            best = tiebreak = "y" if margin > 0 else "z"
            close = abs(margin) < HANG_DECISIVE
        else:
            # No limb says either (a still pose, a rig of short chains): the lowest joint
            # stays steady along up; for a still pose, more leaves near the floor.
            best = tiebreak = _steady_up(p[_sample(p.shape[0], 32)], parents)
    return best, {"tiebreak": tiebreak, "rule": f"{what} on the floor (within 5 % of the body size of the lowest, and of the second "
                          f"lowest) minus those at the top, mean over frames; the larger is up; when close, the "
                          f"limbs hanging (within 60 deg of straight down from {HANG_REACH} of the body size up "
                          f"their chain) minus those rising",
                  "floor_minus_top": score, "ends": ends, "hanging": hanging, "close": close}


def _hanging(q, parents, leaves, groups, size) -> dict:
    """Per axis name, the limbs that hang minus those that rise, in sampled positions
    ``(F, J, 3)``.

    A leaf's direction is read from the ancestor where its chain reaches ``HANG_REACH`` of the
    body size (median bone lengths over the frames); leaves of one limb (``groups``) average
    their median directions.  Limbs shorter than that reach are not counted.
    """
    parents = np.asarray(parents)
    has_parent = parents >= 0
    bone = np.zeros(len(parents))
    bone[has_parent] = np.median(np.linalg.norm(q[:, has_parent] - q[:, parents[has_parent]], axis=-1), axis=0)
    tips, bases, labels = [], [], []
    for leaf, g in zip(leaves, groups):  # a loop over leaves (a handful), vectorized over frames
        reach, k = 0.0, int(leaf)
        while parents[k] >= 0 and reach < HANG_REACH * size:
            reach += bone[k]
            k = int(parents[k])
        if reach >= HANG_REACH * size:
            tips.append(int(leaf))
            bases.append(k)
            labels.append(int(g))
    out = {}
    if not tips:
        return {"y": 0, "z": 0}
    v = q[:, tips] - q[:, bases]                                        # (F, L, 3)
    unit = v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12)
    labels = np.asarray(labels)
    for axis, name in ((1, "y"), (2, "z")):
        per_leaf = np.median(unit[..., axis], axis=0)
        per_limb = np.array([per_leaf[labels == g].mean() for g in np.unique(labels)])
        out[name] = int((per_limb < -HANG_COS).sum() - (per_limb > HANG_COS).sum())
    return out


def _steady_up(positions_source, parents=None) -> str:
    """Documented up-axis guess (Y or Z) from source positions ``(F, J, 3)``.

    1. Over time, the lowest joint along the up axis stays on the ground, while along the
       forward axis the lowest joint travels with the animal (or swings with the legs).  So
       when the per-frame minimum varies over the sampled frames by more than 5 % of the body
       size along one axis and by less than half of that along the other, the steadier axis
       is up.
    2. Otherwise (a still pose): a standing quadruped has its four feet (and end sites) near
       the lowest height, while along the forward axis only a tail tip or a nose is extreme.
       The axis with more leaf joints (every joint, for tracks without hierarchy) within 5 %
       of the body size of the minimum is up; ties go to Y.
    """
    p = np.asarray(positions_source, dtype=np.float64)
    if p.shape[0] == 0:
        return "y"
    size = body_extent(p[_sample(p.shape[0], 64)]) or 1.0
    spread = {name: float(np.std(p[..., axis].min(axis=1))) / size for axis, name in ((1, "y"), (2, "z"))}
    steady, moving = sorted(spread, key=spread.get)
    if spread[moving] > 0.05 and spread[steady] < 0.5 * spread[moving]:
        return steady
    if parents is not None and not np.all(np.asarray(parents) < 0):
        parents = np.asarray(parents)
        has_child = np.zeros(p.shape[1], dtype=bool)
        has_child[parents[parents >= 0]] = True
        leaves = np.flatnonzero(~has_child)
    else:
        leaves = np.arange(p.shape[1])
    q = p[_sample(p.shape[0], 16)][:, leaves]
    counts = {}
    for axis, name in ((1, "y"), (2, "z")):
        v = q[..., axis]
        counts[name] = int(np.sum(v - v.min(axis=1, keepdims=True) < 0.05 * size))
    return "z" if counts["z"] > counts["y"] else "y"


def summary(key: str, evidence: dict) -> str:
    """A short human reading of an evidence dict (for the warning line)."""
    if key == "up_evidence":
        if "near_floor" in evidence:
            c = evidence["near_floor"]
            return f"joints near the floor along y {c['y']:.1f}, z {c['z']:.1f}"
        v = evidence.get("floor_minus_top", {})
        text = f"limbs on the floor minus at the top: y {v.get('y', 0):.2f}, z {v.get('z', 0):.2f}"
        h = evidence.get("hanging")
        if h:
            text += f"; limbs hanging minus rising: y {h['y']}, z {h['z']}"
        return text
    sizes = evidence.get("size_m", {})
    cands = evidence.get("candidates", [])
    return "body " + " or ".join(f"{sizes[u]:.2f} m in {u}" for u in cands)
