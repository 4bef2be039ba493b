"""The quadruped rig: which joint plays which role (spine, four legs, tail, head).

Roles and the rules that find them: ``docs/rig.md``.  Inside the code the leg roles are the
generic ones of :mod:`mkmquad.core.vocabulary`; :meth:`QuadrupedRig.to_dict` speaks the
anatomical names of the JSON output.
"""

from __future__ import annotations

from dataclasses import dataclass


from mkmquad.core.vocabulary import (FEET, FOOT_SIDE_LIMB, LEG_ROLES, OPTIONAL_LEG_ROLES, ROLE_NAMES, ROLE_OF_NAME,
                                     SPINE_REQUIRED)
from mkmquad.errors import RigError


_FOOT_OF = {v: k for k, v in FOOT_SIDE_LIMB.items()}


@dataclass(frozen=True)
class QuadrupedRig:
    """Role -> joint name mapping of a skeleton.

    Attributes
    ----------
    spine : dict
        ``{role: joint name}`` for ``SPINE_ROLES`` (``tail_tip`` may be absent).
    legs : dict
        ``{foot: {leg role: joint name}}`` for the four feet, roles of ``LEG_ROLES`` top to
        bottom; ``phalanx`` may be absent.
    names : tuple of str
        Joint names of the skeleton the rig was mapped on (for index lookups).
    method : str
        How it was found: ``"names"``, ``"topology"``, ``"map"`` (TOML) or a mix joined by
        ``+`` (``"map+names"``, ``"names+topology"`` ...).
    notes : tuple of str
        Decisions worth knowing (e.g. "fore/hind from the pose: ..."); empty when the names
        said everything.
    """

    spine: dict
    legs: dict
    names: tuple
    method: str = "names"
    notes: tuple = ()

    def index(self, name: str) -> int:
        return self.names.index(name)

    def spine_index(self, role: str) -> int | None:
        name = self.spine.get(role)
        return None if name is None else self.names.index(name)

    def leg_joint(self, foot: str, role: str) -> int | None:
        """Index of a leg joint by role (``LEG_ROLES``); None when the role is absent."""
        name = self.legs[foot].get(role)
        return None if name is None else self.names.index(name)

    def leg_chain(self, foot: str) -> list[int]:
        """Indices top to bottom: root, mid, distal, [phalanx], extremity."""
        return [self.names.index(self.legs[foot][r]) for r in LEG_ROLES if r in self.legs[foot]]

    def has_phalanx(self, foot: str) -> bool:
        return "phalanx" in self.legs[foot]

    def to_dict(self) -> dict:
        """``{"spine": {role: name}, "legs": {foot: {anatomical role: name}}, "method": ...}`` (CLI JSON).

        ``"notes"`` is added when there are any.
        """
        legs = {f: {ROLE_NAMES[f][r]: n for r, n in self.legs[f].items()} for f in FEET}
        out = {"spine": dict(self.spine), "legs": legs,
               "method": self.method}
        if self.notes:
            out["notes"] = list(self.notes)
        return out

    @classmethod
    def from_dict(cls, doc: dict, names) -> "QuadrupedRig":
        """The rig of a :meth:`to_dict` document (anatomical role names) on joints ``names``."""
        legs = {f: {ROLE_OF_NAME[f][k]: n for k, n in doc["legs"][f].items()} for f in FEET}
        legs = {f: {r: legs[f][r] for r in LEG_ROLES if r in legs[f]} for f in FEET}
        return cls(dict(doc["spine"]), legs, tuple(names), doc.get("method", "names"), tuple(doc.get("notes", ())))


def check_rig(rig: QuadrupedRig) -> None:
    """Every required role present and naming a joint of the skeleton."""
    missing = [r for r in SPINE_REQUIRED if r not in rig.spine]
    if missing:
        raise RigError(f"quadruped rig: expected spine roles {', '.join(SPINE_REQUIRED)}, "
                       f"missing {', '.join(missing)}")
    for foot in FEET:
        if foot not in rig.legs:
            raise RigError(f"quadruped rig: expected legs {' '.join(FEET)}, missing {foot}")
        need = [r for r in LEG_ROLES if r not in OPTIONAL_LEG_ROLES]
        miss = [r for r in need if r not in rig.legs[foot]]
        if miss:
            words = ROLE_NAMES[foot]
            raise RigError(f"quadruped rig: leg {foot}: expected roles {', '.join(words[r] for r in need)}, "
                           f"missing {', '.join(words[r] for r in miss)}")
    for name in list(rig.spine.values()) + [n for leg in rig.legs.values() for n in leg.values()]:
        if name not in rig.names:
            raise RigError(f"quadruped rig: expected a joint named {name!r}, the skeleton has none")
