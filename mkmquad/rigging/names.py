"""Joint names -> role hints: a name is cut into words and matched whole against tables.
"""

from __future__ import annotations

import itertools
import re
from dataclasses import dataclass




# =========================================================================== joint names
#
# A name is cut into lower-case words (separators, camelCase and digit boundaries), the side
# markers, digits, End-Site markers and tool prefixes are taken out, and the remaining words
# are joined into a key that must equal a table entry.  Whole-key matching is what keeps
# "Handle" from being a hand and "UpLeg" from being the "Leg" (knee) of Mixamo.

_TOKEN_RE = re.compile(r"[A-Z]+(?=[A-Z][a-z])|[A-Z]?[a-z]+|[A-Z]+|[0-9]+")
_SIDE_WORDS = {"l": "L", "left": "L", "r": "R", "right": "R"}
# Foot codes some rigs use as a single word (front-left, hind-right, back-left ...).
_FOOT_CODES = {"lf": ("L", "fore"), "rf": ("R", "fore"), "lh": ("L", "hind"), "rh": ("R", "hind"),
               "fl": ("L", "fore"), "fr": ("R", "fore"), "hl": ("L", "hind"), "hr": ("R", "hind"),
               "bl": ("L", "hind"), "br": ("R", "hind")}
_FORE_WORDS = {"front", "fore", "frontal", "anterior"}
_HIND_WORDS = {"hind", "rear", "back", "posterior"}
_END_WORDS = {"end", "site", "nub", "endsite", "effector"}
_NOISE_WORDS = {"mixamorig", "def", "org", "mch", "bip", "biped", "jnt", "joint", "jt", "bn", "b",
                "bone", "deform", "sk", "c", "m", "grp"}
# Joints that are never part of the animal's chains (IK targets, controls, props ...).
_IGNORE_WORDS = {"ik", "ctrl", "control", "pole", "target", "ref", "locator", "null", "prop",
                 "weapon", "gun", "socket", "attach", "camera", "cam", "vb", "marker"}
# Joints inside a leg chain that carry no role (twist and helper joints).
_SKIP_WORDS = {"twist", "roll", "bend", "helper", "fix", "corrective"}

# key -> (limb the word implies or None, fore roles, hind roles); roles are generic plus
# "clav" (an extra top joint: clavicle / scapula) and "skip" (a joint without a role).
_LEG_TABLE: dict = {}


def _leg_words(keys, limb, fore, hind=None):
    for k in keys.split():
        _LEG_TABLE[k] = (limb, fore, hind if hind is not None else fore)


_leg_words("clavicle clav collar collarbone scapula scap shoulderblade", "fore", {"clav": 1.0})
_leg_words("shoulder", "fore", {"clav": 1.0, "root": 0.5})
_leg_words("arm upperarm uparm humerus", "fore", {"root": 1.0})
_leg_words("forearm lowerarm loarm radius ulna elbow", "fore", {"mid": 1.0})
_leg_words("hand wrist carpus carpal carpals", "fore", {"distal": 1.0})
_leg_words("metacarpal metacarpus metacarpals", "fore", {"distal": 0.8})
_leg_words("finger fingers fingerbase knuckle ftoe ftoes index middle ring pinky thumb handindex handmiddle "
           "handring handpinky handthumb", "fore", {"phalanx": 1.0})
_leg_words("fingertip fingertips", "fore", {"extremity": 1.0})
_leg_words("upleg upperleg uleg thigh femur thighbone", "hind", {"root": 1.0})
_leg_words("hip", "hind", {"root": 0.8, "clav": 0.3})
_leg_words("pelvis", "hind", {"clav": 1.0})          # Rigify's sided pelvis.L helper
_leg_words("leg", "hind", {"root": 0.5, "mid": 0.5}, {"mid": 1.0})
_leg_words("lowerleg loleg calf shin tibia shank crus stifle", "hind", {"mid": 1.0})
# A horse's fore "knee" is its carpus (distal); a naive rig may mean the elbow (mid).
_leg_words("knee", "hind", {"distal": 1.0, "mid": 0.6}, {"mid": 1.0})
_leg_words("foot", "hind", {"distal": 0.6, "phalanx": 0.4}, {"distal": 1.0})
_leg_words("ankle hock tarsus tarsal horselink", "hind", {"distal": 1.0})
_leg_words("heel", "hind", {"skip": 1.0})
_leg_words("metatarsal metatarsus metatarsals", "hind", {"distal": 0.8})
_leg_words("toe toes toebase ball", "hind", {"phalanx": 1.0})
_leg_words("toetip toetips", "hind", {"extremity": 1.0})
_leg_words("cannon", None, {"distal": 0.8})
_leg_words("fetlock", None, {"phalanx": 1.0})
_leg_words("pastern", None, {"phalanx": 0.7})
_leg_words("digit digits", None, {"phalanx": 1.0})
_leg_words("hoof hooves claw nail", None, {"extremity": 1.0, "phalanx": 0.3})
_leg_words("paw", None, {"distal": 0.5, "phalanx": 0.5})

_SPINE_TABLE: dict = {}


def _spine_words(keys, role):
    for k in keys.split():
        _SPINE_TABLE[k] = role


_spine_words("pelvis hips hip sacrum", "pelvis")
_spine_words("spine back lowerback upperback torso abdomen lumbar waist belly", "spine")
_spine_words("chest upperchest thorax withers ribcage ribs bust sternum shoulders", "chest")
_spine_words("neck cervical", "neck")
_spine_words("head skull cranium", "head")
_spine_words("headtop", "headend")
_spine_words("jaw ear ears eye eyes nose tongue mouth lip lips muzzle snout teeth tooth chin brow "
             "eyebrow eyelid horn horns antler antlers beak cheek", "headpart")
_spine_words("tail tailbone tails", "tail")
_KNOWN = set(_LEG_TABLE) | set(_SPINE_TABLE)


@dataclass(frozen=True)
class NameHint:
    """What a joint name says.

    Attributes
    ----------
    name : str
    side : {'L', 'R'} or None
    limb : {'fore', 'hind'} or None
        Explicit (``front``, ``hind`` ...) or implied by the word (``arm`` -> fore).
    explicit_limb : bool
    fore, hind : dict
        ``{role: weight}`` the name suggests on a fore / hind leg (generic roles plus
        ``clav`` for an extra top joint and ``skip`` for a joint without a role).
    spine : str or None
        ``pelvis spine chest neck head headend headpart tail``.
    is_end : bool
        An End Site / nub / site name (a chain's tip).
    ignore : bool
        IK, control and prop joints: never part of the animal.
    index : int or None
        The last number in the name (``Spine1`` -> 1, ``tail_03`` -> 3).
    key : str
        The matched key ('' when nothing matched).
    """

    name: str
    side: str | None = None
    limb: str | None = None
    explicit_limb: bool = False
    fore: dict = None
    hind: dict = None
    spine: str | None = None
    is_end: bool = False
    ignore: bool = False
    index: int | None = None
    key: str = ""

    def leg(self, limb: str | None) -> dict:
        """Role weights on a ``limb`` leg (None: the larger of both)."""
        if limb == "fore":
            return self.fore or {}
        if limb == "hind":
            return self.hind or {}
        out = dict(self.fore or {})
        for k, v in (self.hind or {}).items():
            out[k] = max(out.get(k, 0.0), v)
        return out

    @property
    def is_leg(self) -> bool:
        return bool(self.fore or self.hind)


def _tokens(name: str) -> list:
    base = re.split(r"[:|]", name)[-1]  # namespaces: "mixamorig:LeftArm", "Armature|Bone"
    out = []
    for part in re.split(r"[^A-Za-z0-9]+", base):
        out.extend(t.lower() for t in _TOKEN_RE.findall(part))
    return out


def _exact_key(words):
    """Table key made of all the words: joined as written, or in any order (<= 3 words)."""
    if not words:
        return ""
    joined = "".join(words)
    if joined in _KNOWN:
        return joined
    if len(words) <= 3:
        for perm in itertools.permutations(words):
            k = "".join(perm)
            if k in _KNOWN:
                return k
    return ""


def _lone_key(words):
    """The one known word among unknown ones ("Left_Hand_Base" -> hand), else ''."""
    known = [w for w in words if w in _KNOWN]
    return known[0] if len(known) == 1 else ""


def parse_joint_name(name: str) -> NameHint:
    """Read the side, limb and role a joint name suggests (case- and separator-insensitive).

    Examples (leg roles of ``LEG_ROLES``): ``LeftForeArm`` -> L, fore, mid (the elbow);
    ``Bip01 L HorseLink`` -> L, hind, distal (the ankle); ``thigh.L`` / ``thigh_l`` / ``l_thigh``
    -> L, hind, root (the hip); ``front_left_knee`` -> L, fore, distal (a horse's knee is its
    carpus); ``toe_l_end`` -> L, hind, extremity; ``Handle`` -> nothing.
    """
    toks = _tokens(name)
    sides, limbs = set(), set()
    is_end = ignore = skip = False
    index = None
    words = []
    prev = None
    for t in toks:
        last, prev = prev, t
        if t.isdigit():
            if last not in _NOISE_WORDS:  # "Bip01" is a prefix, not a joint number
                index = int(t)
        elif t in _NOISE_WORDS:
            continue
        elif t in _SIDE_WORDS:
            sides.add(_SIDE_WORDS[t])
        elif t in _FOOT_CODES:
            s, lb = _FOOT_CODES[t]
            sides.add(s)
            limbs.add(lb)
        elif t in _END_WORDS:
            is_end = True
        elif t in _IGNORE_WORDS:
            ignore = True
        elif t in _SKIP_WORDS:
            skip = True
        else:
            words.append(t)
    if not sides and words:
        # Glued side markers in all-lower-case names: "lefthand", "lhand", "rightupleg".
        w = words[0]
        for prefix, s in (("left", "L"), ("right", "R"), ("l", "L"), ("r", "R")):
            rest = w[len(prefix):]
            if w.startswith(prefix) and w not in _KNOWN | _FORE_WORDS | _HIND_WORDS and rest in _KNOWN:
                sides.add(s)
                words[0] = rest
                break
    side = sides.pop() if len(sides) == 1 else None
    key, conf = _exact_key(words), 1.0
    if not key:
        # Limb words are taken out only when the whole name is not a known word
        # ("forearm" is a word; "front_left_upper_leg" is "front" + "upperleg").  "back"
        # is a limb word only on a sided joint (else it is the spine).
        limb_words = _FORE_WORDS | (_HIND_WORDS if side else _HIND_WORDS - {"back"})
        rest = [w for w in words if w not in limb_words]
        key = _exact_key(rest)
        if not key:
            key, conf = _lone_key(rest), 0.7
        if key and len(rest) < len(words):
            limbs |= {"fore" for w in words if w in _FORE_WORDS}
            limbs |= {"hind" for w in words if w in _HIND_WORDS and w in limb_words}
    explicit = len(limbs) == 1
    limb = limbs.pop() if explicit else None
    fore = hind = None
    spine = None
    if key in _LEG_TABLE and (side is not None or key not in _SPINE_TABLE):
        implied, f, h = _LEG_TABLE[key]
        limb = limb or implied
        fore = {r: w * conf for r, w in f.items()}
        hind = {r: w * conf for r, w in h.items()}
    elif key in _SPINE_TABLE:
        spine = _SPINE_TABLE[key]
        if spine == "headend":
            spine, is_end = "head", True
    if skip and (fore or hind):
        fore, hind = {"skip": 1.0}, {"skip": 1.0}
    if is_end and (fore or hind):
        # A leg's End Site is its tip whatever the parent's word was ("LeftHandSite").
        fore, hind = {"extremity": 1.0}, {"extremity": 1.0}
    return NameHint(name=name, side=side, limb=limb, explicit_limb=explicit, fore=fore, hind=hind,
                    spine=spine, is_end=is_end, ignore=ignore, index=index, key=key)
