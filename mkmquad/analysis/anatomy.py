"""Locomotion pattern from anatomy (docs/supports.md section 6).

How the distal segments lie while the foot supports, over the **locomotion** support frames
only (sitting and lying frames would vote for plantigrade), measured against each foot's own
floor (its contact level and the floor's tilt, from support detection):

* **plantigrade** (bear): the wrist/ankle is down too: under ``h`` above the foot's floor in
  at least half of the frames, and the metapodial (wrist -> phalanx joint) lies flat (below
  ``FLAT_DEG``);
* **digitigrade** (dog, cat): the phalanges lie flat (phalanx joint -> extremity below
  ``FLAT_DEG``: the foot stands on its digits) while the metapodial rises;
* **unguligrade** (horse): the foot stands on the tip: the phalanges steep (at least
  ``TIP_DEG``), the fetlock up.

Where no phalanx joint is mapped (wrist -> toe tip), the straight distal segment cannot show
the phalanges, and the **proportions** are the evidence: an ungulate's metapodial and
phalanges are long (wrist -> tip >= ``UNGULATE_DISTAL_REL`` of the leg: 0.38 for a horse's
fore leg), a carnivore's short (0.13-0.22 for dogs and cats), with the segment's elevation
(digits flat: a moderate angle; a hoof: near vertical) as a second vote.

Each foot votes with each piece of evidence it has; the value is the majority and the
**confidence** the share of votes that agree (1.0 when every foot and criterion agrees).
Below ``CONFIDENT`` the result carries a warning (``uncertain``) rather than pretending.
"""

from __future__ import annotations

import numpy as np

from mkmquad.analysis.feet import belt_travel, height_above_floor
from mkmquad.errors import ValidationError

PATTERNS = ("plantigrade", "digitigrade", "unguligrade")
FEET = ("LF", "RF", "LH", "RH")
#: a segment lies flat below this elevation (degrees): a plantigrade's metapodial, a
#: digitigrade's phalanges (0-30 degrees in dogs, cats, bears standing and walking)
FLAT_DEG = 35.0
#: a foot stands on its tip when the phalanges rise at least this much (a horse's pastern
#: stands at 50-60 degrees)
TIP_DEG = 45.0
#: a joint is "down" when under h in at least this fraction of the support frames
ON_GROUND_FRACTION = 0.5
#: wrist -> extremity over the leg length, at least: an ungulate's long cannon and pastern
#: (horse fore 0.38, hind 0.37), at most for a carnivore (fore: dog 0.13-0.20, cat 0.18, bear
#: 0.22; hind, hock -> toe: dog 0.26-0.28, cat 0.27, bear 0.25)
UNGULATE_DISTAL_REL = 0.32
#: wrist -> extremity elevation without a phalanx joint: below it the digits lie flat under a
#: raised metapodial (dog, cat 35-60 degrees), above it the hoof (70-85 degrees)
CHORD_UNGULATE_DEG = 65.0
#: locomotion frames: the root moves at least this fast (leg lengths per second)
MOVING_REL = 0.2
#: fewer locomotion support frames than this: all support frames are used
MIN_FRAMES = 20
#: below this confidence the pattern is reported with a warning
CONFIDENT = 0.75


def _elevation(upper, lower):
    d = upper - lower
    return np.degrees(np.arctan2(d[:, 1], np.linalg.norm(d[:, [0, 2]], axis=1)))


#: the rule, as the evidence states it
RULE = (f"over the locomotion support frames (root faster than {MOVING_REL:g} L/s; all "
        f"support frames below {MIN_FRAMES}), each foot votes: wrist down (under h above its "
        f"floor in >= {ON_GROUND_FRACTION:g}) with a flat metapodial (< {FLAT_DEG:g} deg) -> "
        f"plantigrade; phalanges flat (< {FLAT_DEG:g} deg) -> digitigrade, steep (>= "
        f"{TIP_DEG:g} deg) -> unguligrade; phalanx joint under h -> digitigrade, else "
        f"unguligrade; without a phalanx joint wrist->tip >= {UNGULATE_DISTAL_REL:g} L -> "
        f"unguligrade and its elevation >= {CHORD_UNGULATE_DEG:g} deg -> unguligrade, else "
        f"digitigrade. Majority; confidence = share of agreeing votes")


def classify_anatomy(motion, rig, supports, *, override=None):
    """Locomotion pattern from how the distal segments lie during locomotion supports.

    Parameters
    ----------
    motion : Motion
    rig : QuadrupedRig
    supports : SupportPhases
        From :func:`mkmquad.analysis.supports.detect` (its ``contact``, ``thresholds``:
        ``height``, ``contact_levels``, ``floor_slope``, ``leg_lengths``, ``belt_velocity``).
    override : str, optional
        Impose the value (``auto`` False); the evidence is still computed.

    Returns
    -------
    value : str
    confidence : float
        Share of the votes that agree with ``value`` (0..1).
    evidence : dict
        Per foot: ``support_frames``, ``wrist_under_h``, ``phalanx_under_h``,
        ``metapodial_deg``, ``phalanges_deg``, ``chord_deg``, ``distal_rel``, ``votes``;
        ``locomotion_only``, ``votes`` (pooled counts), ``rule``.
    """
    th = supports.thresholds or {}
    h = float(th.get("height") or 0.0)
    if not h > 0:
        raise ValidationError("supports: expected a positive height threshold", found=repr(th.get("height")))
    legs = th.get("leg_lengths") or {}
    L = float(np.mean(list(legs.values()))) if legs else 1.0
    sel_all, use_loco = _locomotion_supports(motion, rig, supports, th, L)
    floor = {"levels": th.get("contact_levels") or {f: float(supports.ground_height) for f in FEET},
             "slope": th.get("floor_slope") or (0.0, 0.0), "h": h}
    votes_total = {p: 0 for p in PATTERNS}
    per_foot = {}
    for k, foot in enumerate(FEET):
        per_foot[foot] = ev = _foot_evidence(motion, rig.legs[foot], foot, sel_all[:, k], floor,
                                             float(legs.get(foot, L)))
        for v in ev["votes"]:
            votes_total[v] += 1
    n_votes = sum(votes_total.values())
    if n_votes == 0:
        value, conf = "unguligrade", 0.0
    else:
        # ties: the pattern of the fewer planted joints (a conservative support constraint)
        order = {"unguligrade": 0, "digitigrade": 1, "plantigrade": 2}
        value = max(PATTERNS, key=lambda p: (votes_total[p], -order[p]))
        conf = votes_total[value] / n_votes
    if override is not None:
        value = override
    evidence = {"feet": per_foot, "votes": votes_total, "locomotion_only": use_loco,
                "support_frames": {f: per_foot[f]["support_frames"] for f in FEET}, "rule": RULE}
    return value, float(conf), evidence


def _locomotion_supports(motion, rig, supports, th, L):
    """Support frames ``(F, 4)`` while the root travels faster than ``MOVING_REL L/s`` (over
    half a second, in the belt's frame for an in-place cycle), and whether they were enough
    (``MIN_FRAMES``); otherwise every support frame."""
    contact = np.asarray(supports.contact, dtype=bool)
    n, fps = motion.n_frames, float(motion.fps)
    root = motion.positions[:, motion.skeleton.index(rig.spine["pelvis"])].copy()
    belt = th.get("belt_velocity")
    if th.get("in_place") and belt is not None:
        root = root - belt_travel(n, fps, belt)
    half = max(1, int(round(0.25 * fps)))
    i0, i1 = np.clip(np.arange(n) - half, 0, n - 1), np.clip(np.arange(n) + half, 0, n - 1)
    d = root[i1] - root[i0]
    moving = np.hypot(d[:, 0], d[:, 2]) * fps / np.maximum(i1 - i0, 1) > MOVING_REL * L
    loco = contact & moving[:, None]
    use_loco = int(loco.sum()) >= MIN_FRAMES
    return (loco if use_loco else contact), use_loco


def _foot_evidence(motion, leg, foot, sel, floor, leg_len) -> dict:
    """One foot's segment angles, proportions and votes over its frames ``sel (F,)``."""
    pos = motion.positions
    h = floor["h"]

    def height(j):
        return height_above_floor(pos[sel, j], floor["slope"], float(floor["levels"][foot]))

    ns = int(sel.sum())
    wj = motion.skeleton.index(leg["distal"])
    ej = motion.skeleton.index(leg["extremity"])
    pj = motion.skeleton.index(leg["phalanx"]) if "phalanx" in leg else None
    ev = {"support_frames": ns, "wrist_under_h": None, "phalanx_under_h": None,
          "metapodial_deg": None, "phalanges_deg": None, "chord_deg": None, "distal_rel": None,
          "votes": []}
    if ns == 0:
        return ev
    w, e = pos[sel, wj], pos[sel, ej]
    wrist_down = float(np.mean(height(wj) < h))
    ev["wrist_under_h"] = wrist_down
    ev["distal_rel"] = float(np.median(np.linalg.norm(w - e, axis=1)) / leg_len) if leg_len > 0 else None
    ev["chord_deg"] = float(np.median(_elevation(w, e)))
    if pj is None:
        if wrist_down >= ON_GROUND_FRACTION and ev["chord_deg"] < FLAT_DEG:
            ev["votes"].append("plantigrade")
        else:
            rel = ev["distal_rel"]
            if rel is not None:
                ev["votes"].append("unguligrade" if rel >= UNGULATE_DISTAL_REL else "digitigrade")
            ev["votes"].append("unguligrade" if ev["chord_deg"] >= CHORD_UNGULATE_DEG else "digitigrade")
        return ev
    pp = pos[sel, pj]
    ev["phalanx_under_h"] = float(np.mean(height(pj) < h))
    ev["metapodial_deg"] = float(np.median(_elevation(w, pp)))
    ev["phalanges_deg"] = float(np.median(_elevation(pp, e)))
    if wrist_down >= ON_GROUND_FRACTION and ev["metapodial_deg"] < FLAT_DEG:
        ev["votes"].append("plantigrade")
    elif ev["phalanges_deg"] < FLAT_DEG:
        ev["votes"].append("digitigrade")
    elif ev["phalanges_deg"] >= TIP_DEG:
        ev["votes"].append("unguligrade")
    # heights as a second vote: the phalanx joint down with the wrist up is a digit stance,
    # the phalanx joint up a hoof; and the proportions: an ungulate's distal segments are long
    if wrist_down < ON_GROUND_FRACTION:
        ev["votes"].append("digitigrade" if ev["phalanx_under_h"] >= ON_GROUND_FRACTION else "unguligrade")
        if ev["distal_rel"] is not None:
            ev["votes"].append("unguligrade" if ev["distal_rel"] >= UNGULATE_DISTAL_REL else "digitigrade")
    return ev
