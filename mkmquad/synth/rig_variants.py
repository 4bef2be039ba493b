"""Production-style rigs around a synth motion: 3ds Max Biped layouts with exact truth.

Real rigs carry what the procedural skeleton has not: the clavicles hung from the neck
(3ds Max Biped), a hind leg with an extra segment named like a calf (``b_LeftLeg1``, a
HorseLink), nubs below the toes that point anywhere (sideways, up, into the floor), twist
and armour bones, a ``Bip01_Footsteps`` joint under the root, a second (sided) tail chain.
:func:`biped_variant` rebuilds a :class:`~mkmquad.synth.generate.SynthResult` with them.

The joints of the synth skeleton keep their exact positions (only names and parents
change), so the synth truth still holds: the role of every joint is known (``rig`` of the
returned variant), supports and gait are the source's.  Added joints are rigid in the frame
of the bone they hang from (a frame built from the bone and the body's left axis), so every
bone of the variant keeps its length on every frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mkmquad.core.motion import Motion
from mkmquad.core.vocabulary import FEET, LEG_ROLES
from mkmquad.core.skeleton import Skeleton
from mkmquad.errors import ValidationError

#: directions a nub may point in, in the frame of the toe (x along the toe, y the body's
#: left, z = x cross y, roughly up for a toe pointing forward)
NUB_DIRECTIONS = {"along": (1.0, 0.0, 0.0), "side": (0.0, 1.0, 0.0), "up": (0.0, 0.0, 1.0),
                  "down": (0.0, 0.0, -1.0), "back": (-1.0, 0.0, 0.0)}


@dataclass
class RigVariant:
    """A synth motion on a production-style rig.

    Attributes
    ----------
    motion : Motion
        Positions only (metres, Y up), hierarchy with rest offsets = frame 0's.
    rig : dict
        The true roles, shaped like ``QuadrupedRig.to_dict()`` (``spine``, ``legs``).
    names : dict
        Synth skeleton key -> joint name in the variant.
    added : tuple of str
        Joints the variant added (nubs, twist, armour, footsteps, second tail ...).
    """

    motion: Motion
    rig: dict
    names: dict
    added: tuple


def _labrador_names(side):
    """Synth key part -> name, in the style of the Tencent Labrador rig (b_*, Bip01_*)."""
    s = "Left" if side == "L" else "Right"
    return {"fore": {"scapula": f"b_{s}Clav", "root": f"b_{s}Arm", "mid": f"b_{s}ForeArm",
                     "distal": f"b_{s}Hand", "phalanx": f"b_{s}Finger", "extremity": f"Bip01_{side}_Finger0"},
            "hind": {"root": f"b_{s}LegUpper", "mid": f"b_{s}Leg", "distal": f"b_{s}Leg1",
                     "phalanx": f"b_{s}Ankle", "extremity": f"Bip01_{side}_Toe0"},
            "nub_fore": f"Bip01_{side}_Finger0Nub", "nub_hind": f"Bip01_{side}_Toe0Nub",
            "armor": f"Dog_{s}Armor002", "twist": f"b_{s}ForeArmTwist", "tail": f"Dog_{s}Tail"}


def _biped_names(side):
    """The same in 3ds Max Biped's own names (``Bip01 L Thigh`` ... HorseLink legs)."""
    p = f"Bip01 {side} "
    return {"fore": {"scapula": p + "Clavicle", "root": p + "UpperArm", "mid": p + "Forearm", "distal": p + "Hand",
                     "phalanx": p + "Finger0", "extremity": p + "Finger01"},
            "hind": {"root": p + "Thigh", "mid": p + "Calf", "distal": p + "HorseLink", "phalanx": p + "Foot",
                     "extremity": p + "Toe0"},
            "nub_fore": p + "Finger0Nub", "nub_hind": p + "Toe0Nub", "armor": p + "Armor",
            "twist": p + "ForeTwist", "tail": p + "Tail"}


STYLES = {"labrador": (_labrador_names, {"pelvis": "b_Hips", "spine": "b_Spine", "bust": "b_Spine3",
                                          "neck": "b__Neck", "head": "b_Head", "head_end": "Bip01_HeadNub",
                                          "tail": "b_Tail001", "tail1": "b_Tail002", "tail_end": "b_Tail002_end",
                                          "root": "Bip01", "footsteps": "Bip01_Footsteps"}),
          "biped": (_biped_names, {"pelvis": "Bip01 Pelvis", "spine": "Bip01 Spine", "bust": "Bip01 Spine1",
                                   "neck": "Bip01 Neck", "head": "Bip01 Head", "head_end": "Bip01 HeadNub",
                                   "tail": "Bip01 Tail", "tail1": "Bip01 Tail1", "tail_end": "Bip01 TailNub",
                                   "root": "Bip01", "footsteps": "Bip01 Footsteps"})}


def _unit(v):
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 0, n, 1.0)


def _bone_frame(a, b, left):
    """Rotation (F, 3, 3), columns (bone direction, left made orthogonal, their cross)."""
    x = _unit(b - a)
    y = _unit(left - np.sum(left * x, axis=-1, keepdims=True) * x)
    z = np.cross(x, y)
    return np.stack([x, y, z], axis=-1)


def biped_variant(result, *, style: str = "labrador", bust_on_neck: bool = True, nubs="down",
                  nub_length: float = 0.3, extras: bool = True, twist_in_chain: bool = False) -> RigVariant:
    """Rebuild a synth result on a 3ds Max Biped-style rig.

    Parameters
    ----------
    result : SynthResult
        From :func:`mkmquad.synth.generate.synthesize` (with phalanx joints).
    style : {'labrador', 'biped'}
        Names like the Tencent Labrador rig (``b_LeftLeg1`` ...) or Biped's own
        (``Bip01 L HorseLink`` ...).  Either way the hind leg reads hip, knee, the extra
        calf segment = hock (ankle), the foot = phalanx joint, the toe = extremity.
    bust_on_neck : bool
        Hang the clavicles from the neck joint (Biped) instead of the bust.
    nubs : str, dict or None
        Direction of a nub below every extremity (``NUB_DIRECTIONS``: ``along side up down
        back``), one for all feet or ``{foot: direction}``; None for no nubs.
    nub_length : float
        Nub length as a fraction of the leg length (the Labrador's fore nubs: 0.33).
    extras : bool
        Add a ``Bip01`` root with a ``Bip01_Footsteps`` joint, twist and armour bones on
        the fore legs, and a second, sided, tail chain longer than the tail.
    twist_in_chain : bool
        Put a twist joint inside every leg chain, halfway down the upper bone (the knee or
        elbow then hangs from it), as rigs with in-chain twist bones do.

    Returns
    -------
    RigVariant
    """
    if style not in STYLES:
        raise ValidationError(f"style: expected one of {', '.join(STYLES)}, got {style!r}")
    keys = list(result.keys)
    if not any(k.endswith(".phalanx") for k in keys):
        raise ValidationError("biped_variant: expected a synth motion with phalanx joints")
    side_names, spine_names = STYLES[style]
    m = result.motion
    pos = m.positions
    name_of = {}
    for k in keys:
        if "." in k:
            foot, part = k.split(".")
            name_of[k] = side_names(foot[0])["fore" if foot[1] == "F" else "hind"][part]
        else:
            name_of[k] = spine_names[k]
    b = _Build([name_of[k] for k in keys], [int(p) for p in m.skeleton.parents], [pos[:, j] for j in range(len(keys))])
    if bust_on_neck:
        for foot in ("LF", "RF"):
            b.par[keys.index(f"{foot}.scapula")] = keys.index("neck")
    # Body left axis: right hip -> left hip (the synth body frame's x).
    left = pos[:, keys.index("LH.root")] - pos[:, keys.index("RH.root")]
    if nubs is not None:
        _add_nubs(b, keys, pos, left, side_names, nubs, nub_length * _leg_length(keys, pos))
    if extras:
        _add_extras(b, keys, pos, left, side_names, spine_names)
    if twist_in_chain:
        for foot in FEET:
            r, mid = keys.index(f"{foot}.root"), keys.index(f"{foot}.mid")
            b.par[mid] = b.add(name_of[f"{foot}.root"] + "Twist", r, pos[:, r] + 0.5 * (pos[:, mid] - pos[:, r]))
    motion = b.motion(m)
    truth = result.truth["rig"]
    rename = {m.names[i]: name_of[k] for i, k in enumerate(keys)}
    rig = {"spine": {r: rename[n] for r, n in truth["spine"].items()},
           "legs": {f: {r: rename[n] for r, n in truth["legs"][f].items()} for f in FEET}}
    return RigVariant(motion, rig, dict(name_of), tuple(b.added))


class _Build:
    """Joints being assembled: names, parent indices, positions (F, 3) per joint."""

    def __init__(self, names, par, cols):
        self.names, self.par, self.cols, self.added = names, par, cols, []

    def add(self, name, parent, p):
        self.names.append(name)
        self.par.append(parent)
        self.cols.append(p)
        self.added.append(name)
        return len(self.names) - 1

    def motion(self, m) -> Motion:
        """Parents first (a BVH writes joints depth first), rest offsets = frame 0's."""
        children = {i: [] for i in range(len(self.names))}
        for i, p in enumerate(self.par):
            if p >= 0:
                children[p].append(i)
        order, stack = [], [i for i, p in enumerate(self.par) if p < 0][::-1]
        while stack:
            i = stack.pop()
            order.append(i)
            stack.extend(children[i][::-1])
        new = {old: k for k, old in enumerate(order)}
        positions = np.stack([self.cols[i] for i in order], axis=1)
        parents = np.asarray([-1 if self.par[i] < 0 else new[self.par[i]] for i in order], dtype=np.int64)
        p0 = positions[0]
        offsets = np.where((parents >= 0)[:, None], p0 - p0[np.maximum(parents, 0)], p0)
        skel = Skeleton(tuple(self.names[i] for i in order), parents, offsets)
        return Motion(skel, m.fps, positions, None, None, dict(m.metadata, format="synth-rig-variant"), ())


def _leg_length(keys, pos) -> float:
    """Mean over the feet of the sum of the four leg segments at frame 0 (metres)."""
    out = []
    for f in FEET:
        chain = [pos[0, keys.index(f"{f}.{r}")] for r in LEG_ROLES]
        out.append(sum(float(np.linalg.norm(a - b)) for a, b in zip(chain, chain[1:])))
    return float(np.mean(out))


def _add_nubs(b, keys, pos, left, side_names, nubs, length):
    per_foot = nubs if isinstance(nubs, dict) else {f: nubs for f in FEET}
    for foot in FEET:
        d = per_foot.get(foot)
        if d is None:
            continue
        if d not in NUB_DIRECTIONS:
            raise ValidationError(f"nubs: expected one of {', '.join(NUB_DIRECTIONS)}, got {d!r}")
        e, ph = keys.index(f"{foot}.extremity"), keys.index(f"{foot}.phalanx")
        frame = _bone_frame(pos[:, ph], pos[:, e], left)
        tip = pos[:, e] + frame @ (np.asarray(NUB_DIRECTIONS[d]) * length)
        nm = side_names(foot[0])["nub_fore" if foot[1] == "F" else "nub_hind"]
        j = b.add(nm, e, tip)
        b.add(nm + "_end", j, tip.copy())


def _add_extras(b, keys, pos, left, side_names, spine_names):
    """Armour and twist bones on the fore legs, a second sided tail, a Bip01 root with footsteps."""
    for foot in ("LF", "RF"):
        nm = side_names(foot[0])
        r, mid, w = (keys.index(f"{foot}.{p}") for p in ("root", "mid", "distal"))
        side = 1.0 if foot[0] == "L" else -1.0
        hum = _bone_frame(pos[:, r], pos[:, mid], left)
        length = np.linalg.norm(pos[0, mid] - pos[0, r])
        j = b.add(nm["armor"], r, pos[:, r] + hum @ np.array([0.3, 0.4 * side, 0.2]) * length)
        b.add(nm["armor"] + "_end", j, b.cols[j].copy())
        j = b.add(nm["twist"], mid, pos[:, mid] + 0.5 * (pos[:, w] - pos[:, mid]))
        b.add(nm["twist"] + "_end", j, b.cols[j].copy())
    # A second tail chain, sided and longer than the tail, rigid on the pelvis.
    pel, t0 = keys.index("pelvis"), keys.index("tail")
    hip = _bone_frame(pos[:, pel], pos[:, t0], left)
    nm = side_names("L")["tail"]
    prev = pel
    tail_len = np.linalg.norm(pos[0, t0] - pos[0, pel])
    for i, off in enumerate(([0.3, 1.2, 0.4], [2.0, 0.0, 0.5], [2.0, 0.0, 0.5])):
        prev = b.add(f"{nm}{i + 1:03d}", prev, b.cols[prev] + hip @ (np.asarray(off) * tail_len))
    b.add(f"{nm}{3:03d}_end", prev, b.cols[prev].copy())
    # Bip01 root at the pelvis, its footsteps on the floor under it.
    root = b.add(spine_names["root"], -1, pos[:, pel].copy())
    b.par[pel] = root
    steps = pos[:, pel] * np.array([1.0, 0.0, 1.0])
    j = b.add(spine_names["footsteps"], root, steps)
    b.add(spine_names["footsteps"] + "_end", j, steps.copy())


__all__ = ["RigVariant", "biped_variant", "NUB_DIRECTIONS", "STYLES"]
