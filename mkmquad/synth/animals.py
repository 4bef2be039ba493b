"""Morphology presets and the skeleton layout of a procedural quadruped.

In the spirit of Revéret et al. (2005)'s morphable quadruped, an animal is a handful of
lengths (the four segments of each leg, back, neck, head, tail, body width, scapula) plus a
locomotion pattern, which fixes the stance posture of the distal joints:

* plantigrade (bear): metacarpal/metatarsal and phalanges flat on the ground;
* digitigrade (dog, cat, fox): phalanges flat, metacarpal/metatarsal raised;
* unguligrade (horse): only the tip of the hoof on the ground.

Angles are degrees; the distal angles are *elevations above the ground* of each segment,
read from its lower end: the phalanges from the extremity up to the phalanx joint, the
metacarpal (metatarsal) from the phalanx joint up to the wrist (ankle).  90 is vertical,
above 90 the upper end is ahead of the lower one (a flexed carpus in swing).

The skeleton has the same topology under every naming scheme (``mixamo``, ``unreal``,
``generic``); legs may be built without the phalanx joint (wrist -> toe tip), the foot then
being one rigid segment.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from mkmquad.core.vocabulary import FEET, FORE, LEG_ROLES, PATTERNS, ROLE_NAMES
from mkmquad.errors import ValidationError

#: Stance elevations (fore metacarpal, fore phalanges, hind metatarsal, hind phalanges),
#: stance roll and swing flexion per pattern.  Plantigrade: everything flat (exactly 0) so
#: wrist, phalanx joint and extremity are all at ground height; digitigrade: phalanges flat,
#: metapodials steep (a dog's carpus is hyperextended in stance); unguligrade: the pastern
#: at ~55 deg and the cannon near vertical, so only the hoof tip touches.
PATTERN_POSTURE = {
    "plantigrade": dict(fore_metacarpal_angle=0.0, fore_phalanges_angle=0.0,
                        hind_metatarsal_angle=0.0, hind_phalanges_angle=0.0, stance_roll=0.0,
                        fore_wrist_flex=60.0, fore_toe_flex=40.0, hind_ankle_flex=50.0, hind_toe_flex=30.0),
    "digitigrade": dict(fore_metacarpal_angle=70.0, fore_phalanges_angle=0.0,
                        hind_metatarsal_angle=55.0, hind_phalanges_angle=0.0, stance_roll=20.0,
                        fore_wrist_flex=70.0, fore_toe_flex=110.0, hind_ankle_flex=30.0, hind_toe_flex=50.0),
    "unguligrade": dict(fore_metacarpal_angle=88.0, fore_phalanges_angle=55.0,
                        hind_metatarsal_angle=80.0, hind_phalanges_angle=55.0, stance_roll=20.0,
                        fore_wrist_flex=60.0, fore_toe_flex=90.0, hind_ankle_flex=10.0, hind_toe_flex=60.0),
}

LENGTHS = ("fore_scapula", "fore_humerus", "fore_radius", "fore_metacarpal", "fore_phalanges",
           "hind_femur", "hind_tibia", "hind_metatarsal", "hind_phalanges",
           "back", "neck", "head", "tail", "width")


@dataclass(frozen=True)
class AnimalMorphology:
    """A quadruped body: segment lengths (metres), pattern and posture angles (degrees).

    Attributes
    ----------
    name, pattern : str
    fore_scapula, fore_humerus, fore_radius, fore_metacarpal, fore_phalanges : float
        Fore leg: scapula (top of the scapula -> shoulder joint), shoulder -> elbow,
        elbow -> wrist, wrist -> phalanx joint, phalanx joint -> extremity.
    hind_femur, hind_tibia, hind_metatarsal, hind_phalanges : float
        Hind leg: hip -> knee, knee -> ankle (hock), ankle -> phalanx joint -> extremity.
    back : float
        Pelvis -> bust (withers), a chain of two equal bones.
    neck, head, tail : float
        Neck base -> head joint; head joint -> nose; tail base -> tip (two equal bones).
    width : float
        Distance between the left and right leg roots (and footprints).
    fore_metacarpal_angle, fore_phalanges_angle, hind_metatarsal_angle, hind_phalanges_angle : float
        Stance elevations of the distal segments above the ground (see module doc).
    stance_roll : float
        Half the rotation of the distal chain during stance (about the phalanx joint for a
        digitigrade foot, about the extremity for an unguligrade one; 0 for plantigrade).
    fore_wrist_flex, fore_toe_flex, hind_ankle_flex, hind_toe_flex : float
        Extra elevation of the metapodial / phalanges at mid-swing (the distal joints flex).
    scapula_angle : float
        Scapula elevation (its top is behind and above the shoulder joint).
    neck_angle, head_angle, tail_angle : float
        Neck elevation above forward; head elevation (negative: nose down); tail droop
        below backward (negative: raised).
    extension : float
        Standing distance shoulder->wrist (hip->ankle) over humerus+radius (femur+tibia).
    """

    name: str
    pattern: str
    fore_scapula: float
    fore_humerus: float
    fore_radius: float
    fore_metacarpal: float
    fore_phalanges: float
    hind_femur: float
    hind_tibia: float
    hind_metatarsal: float
    hind_phalanges: float
    back: float
    neck: float
    head: float
    tail: float
    width: float
    fore_metacarpal_angle: float
    fore_phalanges_angle: float
    hind_metatarsal_angle: float
    hind_phalanges_angle: float
    stance_roll: float
    fore_wrist_flex: float
    fore_toe_flex: float
    hind_ankle_flex: float
    hind_toe_flex: float
    scapula_angle: float = 60.0
    neck_angle: float = 45.0
    head_angle: float = -30.0
    tail_angle: float = 30.0
    extension: float = 0.92

    def __post_init__(self):
        check_morphology(self)

    def upper(self, fore: bool) -> tuple:
        """(proximal, middle) segment lengths: humerus, radius or femur, tibia."""
        return (self.fore_humerus, self.fore_radius) if fore else (self.hind_femur, self.hind_tibia)

    def distal(self, fore: bool) -> tuple:
        """(phalanges, metapodial) lengths, from the extremity up."""
        return (self.fore_phalanges, self.fore_metacarpal) if fore else (self.hind_phalanges, self.hind_metatarsal)

    def distal_angles(self, fore: bool) -> tuple:
        """Stance elevations (phalanges, metapodial), degrees."""
        return ((self.fore_phalanges_angle, self.fore_metacarpal_angle) if fore
                else (self.hind_phalanges_angle, self.hind_metatarsal_angle))

    def distal_flex(self, fore: bool) -> tuple:
        """Mid-swing extra elevation (phalanges, metapodial), degrees."""
        return (self.fore_toe_flex, self.fore_wrist_flex) if fore else (self.hind_toe_flex, self.hind_ankle_flex)

    def leg_length(self, fore: bool) -> float:
        """Sum of the four segments of a leg."""
        return float(sum(self.upper(fore)) + sum(self.distal(fore)))

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def check_morphology(m: AnimalMorphology) -> None:
    """Positive finite lengths, a known pattern, distal angles in [0, 180)."""
    if m.pattern not in PATTERNS:
        raise ValidationError(f"pattern: expected one of {', '.join(PATTERNS)}, got {m.pattern!r}")
    for k in LENGTHS:
        v = getattr(m, k)
        if not (isinstance(v, (int, float)) and np.isfinite(v) and v > 0):
            raise ValidationError(f"{k}: expected a positive length in metres, got {v!r}")
    for k in ("fore_metacarpal_angle", "fore_phalanges_angle", "hind_metatarsal_angle", "hind_phalanges_angle"):
        v = getattr(m, k)
        if not (np.isfinite(v) and 0.0 <= v < 180.0):
            raise ValidationError(f"{k}: expected an elevation in [0, 180) degrees, got {v!r}")
    if not (np.isfinite(m.stance_roll) and 0.0 <= m.stance_roll <= 45.0):
        raise ValidationError(f"stance_roll: expected degrees in [0, 45], got {m.stance_roll!r}")
    if not (np.isfinite(m.extension) and 0.5 <= m.extension < 1.0):
        raise ValidationError(f"extension: expected a fraction in [0.5, 1), got {m.extension!r}")
    for k in ("fore_wrist_flex", "fore_toe_flex", "hind_ankle_flex", "hind_toe_flex",
              "scapula_angle", "neck_angle", "head_angle", "tail_angle"):
        v = getattr(m, k)
        if not (np.isfinite(v) and -180.0 < v < 180.0):
            raise ValidationError(f"{k}: expected degrees in (-180, 180), got {v!r}")
    for fore, side in ((True, "fore"), (False, "hind")):
        ph, mp = m.distal_angles(fore)
        fph, fmp = m.distal_flex(fore)
        rph, rmp = stance_roll_of(m.pattern, m.stance_roll)
        # Every distal elevation must stay in [0, 180] through stance roll and swing flexion,
        # so no joint goes below the ground.
        lo = min(ph - rph, mp - rmp)
        hi = max(ph + rph + max(fph, 0.0), mp + rmp + max(fmp, 0.0))
        if lo < -1e-9 or hi > 180.0:
            raise ValidationError(f"{m.name}: {side} distal angles leave [0, 180] degrees "
                                  f"(stance {mp:g}/{ph:g}, roll {rmp:g}/{rph:g}, flex {fmp:g}/{fph:g})")


def stance_roll_of(pattern: str, roll: float) -> tuple:
    """Half stance rotation of (phalanges, metapodial), degrees.

    Digitigrade: the metapodial turns about the planted phalanx joint (phalanges stay flat);
    unguligrade: the whole distal chain turns about the hoof tip; plantigrade: nothing turns
    (the whole foot is flat and planted).
    """
    if pattern == "digitigrade":
        return 0.0, roll
    if pattern == "unguligrade":
        return roll, roll
    return 0.0, 0.0


def _animal(name, pattern, lengths, **posture):
    base = dict(PATTERN_POSTURE[pattern])
    base.update(posture)
    return AnimalMorphology(name=name, pattern=pattern, **lengths, **base)


#: Presets: rough adult proportions (metres).  horse ~1.6 m at the withers, dog ~0.6 m
#: (a shepherd), cat ~0.25 m, fox ~0.38 m, brown bear ~1 m.
ANIMALS = {
    "horse": _animal("horse", "unguligrade", dict(
        fore_scapula=0.45, fore_humerus=0.32, fore_radius=0.40, fore_metacarpal=0.27, fore_phalanges=0.17,
        hind_femur=0.40, hind_tibia=0.39, hind_metatarsal=0.30, hind_phalanges=0.17,
        back=0.90, neck=0.80, head=0.60, tail=0.60, width=0.40),
        scapula_angle=60.0, neck_angle=45.0, head_angle=-60.0, tail_angle=60.0),
    "dog": _animal("dog", "digitigrade", dict(
        fore_scapula=0.16, fore_humerus=0.17, fore_radius=0.18, fore_metacarpal=0.08, fore_phalanges=0.05,
        hind_femur=0.21, hind_tibia=0.22, hind_metatarsal=0.10, hind_phalanges=0.05,
        back=0.45, neck=0.22, head=0.22, tail=0.40, width=0.18),
        scapula_angle=55.0, neck_angle=50.0, head_angle=-20.0, tail_angle=30.0),
    "cat": _animal("cat", "digitigrade", dict(
        fore_scapula=0.07, fore_humerus=0.10, fore_radius=0.10, fore_metacarpal=0.035, fore_phalanges=0.02,
        hind_femur=0.11, hind_tibia=0.12, hind_metatarsal=0.065, hind_phalanges=0.022,
        back=0.25, neck=0.08, head=0.09, tail=0.28, width=0.08),
        fore_metacarpal_angle=75.0, scapula_angle=55.0, neck_angle=40.0, head_angle=-15.0, tail_angle=-20.0),
    "fox": _animal("fox", "digitigrade", dict(
        fore_scapula=0.09, fore_humerus=0.12, fore_radius=0.13, fore_metacarpal=0.05, fore_phalanges=0.03,
        hind_femur=0.13, hind_tibia=0.15, hind_metatarsal=0.07, hind_phalanges=0.03,
        back=0.32, neck=0.12, head=0.15, tail=0.40, width=0.12),
        scapula_angle=55.0, neck_angle=40.0, head_angle=-20.0, tail_angle=15.0),
    "bear": _animal("bear", "plantigrade", dict(
        fore_scapula=0.30, fore_humerus=0.35, fore_radius=0.30, fore_metacarpal=0.10, fore_phalanges=0.08,
        hind_femur=0.40, hind_tibia=0.32, hind_metatarsal=0.16, hind_phalanges=0.08,
        back=0.75, neck=0.30, head=0.38, tail=0.10, width=0.35),
        scapula_angle=60.0, neck_angle=10.0, head_angle=-25.0, tail_angle=40.0),
}

OVERRIDABLE = tuple(f.name for f in dataclasses.fields(AnimalMorphology) if f.name not in ("name", "pattern"))


def get_animal(name: str, overrides: dict | None = None, pattern: str | None = None,
               scale: float = 1.0) -> AnimalMorphology:
    """A preset, optionally with another pattern's posture, scaled, then overridden.

    Parameters
    ----------
    name : str
        One of ``ANIMALS``.
    overrides : dict, optional
        ``{field: value}`` for any field of :class:`AnimalMorphology` but ``name``/``pattern``
        (lengths in metres, angles in degrees); applied last.
    pattern : str, optional
        Replace the preset's pattern and its distal posture by that pattern's defaults.
    scale : float
        Multiplies every length (Revéret's "leg length" knob, for the whole body).
    """
    if name not in ANIMALS:
        raise ValidationError(f"animal: expected one of {', '.join(ANIMALS)}, got {name!r}")
    m = ANIMALS[name]
    changes = {}
    if pattern is not None:
        if pattern not in PATTERNS:
            raise ValidationError(f"pattern: expected one of {', '.join(PATTERNS)}, got {pattern!r}")
        changes["pattern"] = pattern
        changes.update(PATTERN_POSTURE[pattern])
    if not (np.isfinite(scale) and scale > 0):
        raise ValidationError(f"scale: expected a positive number, got {scale!r}")
    if scale != 1.0:
        changes.update({k: getattr(m, k) * scale for k in LENGTHS})
    for k, v in (overrides or {}).items():
        if k not in OVERRIDABLE:
            raise ValidationError(f"{k}: unknown morphology parameter; expected one of {', '.join(OVERRIDABLE)}",
                                  option="overrides")
        try:
            changes[k] = float(v)
        except (TypeError, ValueError):
            raise ValidationError(f"{k}={v}: expected a number", option="overrides") from None
    return dataclasses.replace(m, **changes) if changes else m


# --------------------------------------------------------------------------- naming schemes

#: Skeleton keys in joint order (parents first, depth first, children in index order, so a
#: BVH written from it reads back in the same order).  ``{f}`` is a foot.
def _keys(phalanx: bool) -> list:
    def leg(f, fore):
        ks = ([f"{f}.scapula"] if fore else []) + [f"{f}.root", f"{f}.mid", f"{f}.distal"]
        if phalanx:
            ks.append(f"{f}.phalanx")
        return ks + [f"{f}.extremity"]
    return (["pelvis", "spine", "bust", "neck", "head", "head_end"] + leg("LF", True) + leg("RF", True)
            + ["tail", "tail1", "tail_end"] + leg("LH", False) + leg("RH", False))


def _parent_key(key: str, keys: list) -> str | None:
    up = {"pelvis": None, "spine": "pelvis", "bust": "spine", "neck": "bust", "head": "neck",
          "head_end": "head", "tail": "pelvis", "tail1": "tail", "tail_end": "tail1"}
    if key in up:
        return up[key]
    foot, part = key.split(".")
    chain = [k for k in keys if k.startswith(foot + ".")]
    i = chain.index(key)
    if i == 0:
        return "bust" if foot in FORE else "pelvis"
    return chain[i - 1]


_MIXAMO = {"pelvis": "Hips", "spine": "Spine", "bust": "Spine1", "neck": "Neck", "head": "Head",
           "tail": "Tail", "tail1": "Tail1",
           "fore": {"scapula": "{S}Shoulder", "root": "{S}Arm", "mid": "{S}ForeArm", "distal": "{S}Hand",
                    "phalanx": "{S}Finger"},
           "hind": {"root": "{S}UpLeg", "mid": "{S}Leg", "distal": "{S}Foot", "phalanx": "{S}ToeBase"}}
_UNREAL = {"pelvis": "pelvis", "spine": "spine_01", "bust": "spine_02", "neck": "neck_01", "head": "head",
           "tail": "tail_01", "tail1": "tail_02",
           "fore": {"scapula": "clavicle_{s}", "root": "upperarm_{s}", "mid": "lowerarm_{s}", "distal": "hand_{s}",
                    "phalanx": "finger_01_{s}"},
           "hind": {"root": "thigh_{s}", "mid": "calf_{s}", "distal": "foot_{s}", "phalanx": "ball_{s}"}}

SCHEMES = ("mixamo", "unreal", "generic")


def joint_names(scheme: str, phalanx: bool = True) -> tuple:
    """(keys, names, parents): skeleton keys, joint names under ``scheme``, parent indices.

    End sites (``head_end``, ``tail_end``, each ``extremity``) are named ``<parent>_end``,
    which is how mkmquad's BVH writer and reader name an End Site.
    """
    if scheme not in SCHEMES:
        raise ValidationError(f"names: expected one of {', '.join(SCHEMES)}, got {scheme!r}")
    keys = _keys(phalanx)
    index = {k: i for i, k in enumerate(keys)}
    parents = [(-1 if _parent_key(k, keys) is None else index[_parent_key(k, keys)]) for k in keys]
    names = []
    for i, k in enumerate(keys):
        if k in ("head_end", "tail_end") or k.endswith(".extremity"):
            names.append(names[parents[i]] + "_end")
            continue
        if scheme == "generic":
            n = sum(1 for kk in keys[:i] if not (kk in ("head_end", "tail_end") or kk.endswith(".extremity")))
            names.append("Bone" if n == 0 else f"Bone.{n:03d}")
            continue
        table = _MIXAMO if scheme == "mixamo" else _UNREAL
        if "." in k:
            foot, part = k.split(".")
            tmpl = table["fore" if foot in FORE else "hind"][part]
            names.append(tmpl.format(S="Left" if foot[0] == "L" else "Right", s="l" if foot[0] == "L" else "r"))
        else:
            names.append(table[k])
    return keys, tuple(names), np.asarray(parents, dtype=np.int64)


def rig_truth(keys, names) -> dict:
    """The quadruped roles of a synth skeleton, in the shape of ``QuadrupedRig.to_dict()``."""
    by_key = dict(zip(keys, names))
    spine = {"pelvis": by_key["pelvis"], "bust": by_key["bust"], "neck": by_key["neck"],
             "head": by_key["head"], "tail_tip": by_key["tail_end"]}
    legs = {f: {ROLE_NAMES[f][r]: by_key[f"{f}.{r}"] for r in LEG_ROLES if f"{f}.{r}" in by_key} for f in FEET}
    return {"spine": spine, "legs": legs}
