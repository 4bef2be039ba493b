"""The words every layer shares: feet, leg and spine roles, patterns, gait names, foot bits, axes.

Inside the code a leg's joints have generic role names, the same for fore and hind legs
(``LEG_ROLES``: ``root mid distal phalanx extremity``); the anatomical names
(shoulder/hip, elbow/knee, wrist/ankle) appear only at the edges: TOML role maps, JSON and
text output, through ``ROLE_NAMES`` and ``ROLE_OF_NAME`` (``docs/rig.md``).  Conventions (metres, Y up, feet ``LF RF LH RH``) are in
``docs/conventions.md``.
"""

from __future__ import annotations

import numpy as np

#: the four feet, in the order of every per-foot array (left/right, fore/hind)
FEET = ("LF", "RF", "LH", "RH")
FORE = ("LF", "RF")
HIND = ("LH", "RH")
SPINE_ROLES = ("pelvis", "bust", "neck", "head", "tail_tip")
SPINE_REQUIRED = ("pelvis", "bust", "neck", "head")
#: leg roles, top to bottom, the same for fore and hind legs (the only names inside the code)
LEG_ROLES = ("root", "mid", "distal", "phalanx", "extremity")
OPTIONAL_LEG_ROLES = ("phalanx",)
OPTIONAL_SPINE_ROLES = ("tail_tip",)

#: foot -> (side, limb)
FOOT_SIDE_LIMB = {"LF": ("L", "fore"), "RF": ("R", "fore"), "LH": ("L", "hind"), "RH": ("R", "hind")}

#: foot -> {leg role: anatomical name}: the words of the edges only (TOML maps, JSON, text)
ROLE_NAMES = {foot: dict(zip(LEG_ROLES, ("shoulder", "elbow", "wrist", "phalanx", "extremity") if limb == "fore"
                             else ("hip", "knee", "ankle", "phalanx", "extremity")))
              for foot, (_, limb) in FOOT_SIDE_LIMB.items()}
#: foot -> {anatomical name: leg role}, for reading TOML maps and JSON documents
ROLE_OF_NAME = {foot: {name: role for role, name in names.items()} for foot, names in ROLE_NAMES.items()}

#: locomotion patterns (docs/supports.md)
PATTERNS = ("plantigrade", "digitigrade", "unguligrade")

#: gait names of the CLI contract, in order of the report's tables (``unknown`` when nothing fits)
GAITS = ("stand", "walk", "amble", "trot", "pace", "canter", "transverse_gallop",
         "rotary_gallop", "half_bound", "bound", "pronk", "unknown")

#: bit of each foot in a 4-bit support state
FOOT_BITS = {"LF": 1, "RF": 2, "LH": 4, "RH": 8}

#: the up axis inside mkmquad (metres, Y up, right-handed)
UP = np.array([0.0, 1.0, 0.0])
UP.setflags(write=False)

#: standard gravity (m/s²): Froude numbers, minimum phase durations, synth speeds
GRAVITY = 9.81

