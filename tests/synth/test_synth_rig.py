"""mkmquad's automatic role mapping finds, on every sample, the roles the generator built.

The truth is the generator's own table (``rig`` of each ``.expected.json``): which joint is
the pelvis, the bust, the neck, the head, the tail tip and each leg's shoulder/hip, elbow/knee,
wrist/ankle, phalanx joint (when built) and extremity.  Samples use three naming schemes
(mixamo, unreal, and meaningless ``Bone.NNN`` names that only topology and geometry can map),
with and without phalanx joints, Y or Z up, m or cm.
"""

from __future__ import annotations

import pytest

import mkmquad.rigging as rig_module
from tests.synth import synth_helpers as H



@pytest.mark.parametrize("name", H.SAMPLE_NAMES)
def test_every_sample_maps_to_its_true_roles(name):
    s = H.load_sample(name)
    rig = rig_module.map_quadruped(s.motion.skeleton, s.motion.positions)
    truth = s.exp["rig"]
    assert rig.spine == truth["spine"], (name, rig.method)
    for foot in H.FEET:
        assert rig.to_dict()["legs"][foot] == truth["legs"][foot], (name, foot, rig.method)


@pytest.mark.parametrize("name", H.SAMPLE_NAMES)
def test_units_and_up_guesses_agree_with_the_truth(name):
    # The files declare neither; mkmquad's documented guesses find them on every sample.
    from mkmquad.formats import load_motion
    s = H.load_sample(name)
    m = load_motion(H.SAMPLES_DIR / f"{name}.bvh")
    assert (m.metadata["source_units"], m.metadata["source_up"]) == (s.exp["units"], s.exp["up"])
