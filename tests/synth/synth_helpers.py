"""Helpers of the synth tests: the bundled samples, read back once per session.

The test modules import it by name (``from tests.synth import synth_helpers as H``; the
repository root is on ``sys.path`` through pytest's ``pythonpath``).
"""

from __future__ import annotations

import json
import pathlib
from dataclasses import dataclass

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[2]
SAMPLES_DIR = ROOT / "sample_motions"
SAMPLE_NAMES = sorted(p.stem for p in SAMPLES_DIR.glob("*.bvh") if (SAMPLES_DIR / (p.stem + ".expected.json")).exists())
FEET = ("LF", "RF", "LH", "RH")


@dataclass
class Sample:
    """A sample read back with mkmquad's own BVH reader, with its expected JSON."""

    name: str
    exp: dict
    motion: object

    def joint(self, name):
        """World positions (F, 3), metres, Y up."""
        return self.motion.positions[:, self.motion.skeleton.index(name)]

    def leg(self, foot, role):
        """Positions (F, 3) of a leg role (``LEG_ROLES``), None when absent."""
        from mkmquad.core.vocabulary import ROLE_NAMES
        roles = self.exp["rig"]["legs"][foot]  # the JSON document's anatomical names
        name = ROLE_NAMES[foot][role]
        return self.joint(roles[name]) if name in roles else None

    def contact(self):
        """Expected support mask (F, 4) from the JSON phases."""
        from mkmquad.core.contact import SupportPhases
        return SupportPhases.from_phases(self.exp["feet"], self.exp["n_frames"], self.exp["fps"]).contact

    @property
    def noise(self):
        return float(self.exp.get("noise", 0.0))


_CACHE: dict = {}


def load_sample(name) -> Sample:
    if name not in _CACHE:
        from mkmquad.formats import load_motion
        exp = json.loads((SAMPLES_DIR / f"{name}.expected.json").read_text())
        motion = load_motion(SAMPLES_DIR / f"{name}.bvh", units=exp["units"], up=exp["up"])
        _CACHE[name] = Sample(name, exp, motion)
    return _CACHE[name]


def body_forward(s: Sample) -> np.ndarray:
    """Horizontal unit direction pelvis -> bust, (F, 3)."""
    sp = s.exp["rig"]["spine"]
    f = s.joint(sp["bust"]) - s.joint(sp["pelvis"])
    f[:, 1] = 0.0
    return f / np.linalg.norm(f, axis=1, keepdims=True)
