"""Support detection under the capture artefacts of real data (issue 11, item 1).

Truth comes from the generator (the gait clock), never from the detector; the artefacts
(mkmquad.synth.artefacts) do not change when a foot is on the ground.
"""

from __future__ import annotations

import json
import pathlib

import numpy as np
import pytest

from mkmquad.analysis import supports as S
from mkmquad.synth import artefacts as A

ROOT = pathlib.Path(__file__).resolve().parents[2]
SAMPLES = ROOT / "sample_motions"
#: one sample per family of gait and pattern (the benchmark scores all of them)
CASES = ("dog_trot", "horse_canter", "cat_half_bound", "bear_walk", "fox_pronk_nophalanx",
         "dog_pace_nophalanx", "horse_transverse_gallop")


from bench import supports_accuracy as BENCH  # noqa: E402


@pytest.fixture(scope="module", params=CASES)
def sample60(request):
    exp = json.loads((SAMPLES / f"{request.param}.expected.json").read_text())
    out = BENCH.synth_at(exp, 60.0)
    assert out is not None
    return (request.param, exp) + out


def _check(truth, contact, f1_min=0.95):
    r = BENCH.summarize(truth, contact)
    err = r["errors"]
    assert r["f1_min"] >= f1_min, r["f1"]
    assert np.median(err) <= 1.0 and np.percentile(err, 95) <= 3.0, err
    return r


@pytest.mark.parametrize("artefact", ["offsets", "roll", "soft", "tilt", "in_place", "all"])
def test_each_artefact_and_all_together_at_60_fps(sample60, artefact):
    name, exp, motion, rig, truth = sample60
    if artefact == "offsets":
        m = A.contact_offsets(motion, rig, seed=1)[0]
    elif artefact == "roll":
        m = A.paw_roll(motion, rig, truth)
    elif artefact == "soft":
        m = A.soft_tissue(motion, rig, seed=1)
    elif artefact == "tilt":
        m = A.tilt_floor(motion)
    elif artefact == "in_place":
        m = A.in_place(motion, rig)[0]
    else:
        m = A.all_together(motion, rig, truth, seed=1)[0]
    # the must-show bound is for all together; one artefact alone is held to the timing bound
    # and a floor (smooth soft tissue alone costs a short-stance foot up to a frame per event)
    _check(truth, S.detect(m, rig).contact, f1_min=0.95 if artefact in ("all", "in_place", "tilt", "offsets")
           else 0.93)


def test_contact_level_of_each_foot_is_found_and_reported(sample60):
    name, exp, motion, rig, truth = sample60
    base = S.detect(motion, rig).thresholds["contact_levels"]
    off = np.array([0.03, -0.025, 0.01, -0.03])
    m, _ = A.contact_offsets(motion, rig, offsets=off)
    th = S.detect(m, rig).thresholds
    for k, foot in enumerate(A.FEET):
        assert th["contact_levels"][foot] - base[foot] == pytest.approx(off[k], abs=2e-3)
    assert th["contact_levels_auto"]


def test_levels_can_be_imposed():
    exp = json.loads((SAMPLES / "dog_trot.expected.json").read_text())
    motion, rig, truth = BENCH.synth_at(exp, 60.0)
    sp = S.detect(motion, rig, levels=[0.0, 0.0, 0.0, 0.0])
    assert not sp.thresholds["contact_levels_auto"]
    assert sp.thresholds["contact_levels"] == {f: 0.0 for f in A.FEET}
    # a level far above the truth's: the foot is "low" all the time, the speed test decides
    raised = S.detect(motion, rig, levels=[0.5, 0.0, 0.0, 0.0])
    assert raised.thresholds["contact_levels"]["LF"] == 0.5


def test_tilt_and_offset_of_the_floor_are_measured():
    exp = json.loads((SAMPLES / "horse_canter.expected.json").read_text())
    motion, rig, truth = BENCH.synth_at(exp, 60.0)
    th = S.detect(A.tilt_floor(motion, degrees=2.0, offset=0.05), rig).thresholds
    assert th["floor_tilt_deg"] == pytest.approx(2.0, abs=0.1)
    # a flat floor has no tilt
    assert S.detect(motion, rig).thresholds["floor_tilt_deg"] == 0.0


def test_in_place_cycles_are_detected_with_their_belt_speed(sample60):
    name, exp, motion, rig, truth = sample60
    m, belt = A.in_place(motion, rig)
    th = S.detect(m, rig).thresholds
    assert th["in_place"]
    assert th["belt_speed"] == pytest.approx(exp["speed"], rel=0.05)
    # the same clip travelling is not in place
    assert not S.detect(motion, rig).thresholds["in_place"]


def test_a_rolling_paw_keeps_its_whole_stance(sample60):
    # the refinement never shortens a stance in which the foot stays on its path: with a
    # roll (joints rising and sliding 1 % L by lift-off) and no noise every stance frame stays
    name, exp, motion, rig, truth = sample60
    c = S.detect(A.paw_roll(motion, rig, truth), rig).contact
    missed = truth & ~c
    assert missed.sum() <= 0.01 * truth.sum(), np.flatnonzero(missed.any(axis=1))


def test_a_standing_animal_is_not_in_place():
    from mkmquad.synth import synthesize
    from mkmquad.rigging import map_quadruped
    res = synthesize("dog", "stand", fps=30, duration=3)
    rig = map_quadruped(res.motion.skeleton, res.motion.positions, None)
    sp = S.detect(res.motion, rig)
    assert not sp.thresholds["in_place"] and sp.contact.all()


def test_chart_heights_are_measured_as_the_detector_measures_them():
    # markers above/below the paw by a different amount per foot, on a 2 degree floor: the
    # curves the chart draws against h must put every planted foot at its own level (0), as
    # the detector does, not at the one ground's offset of each marker
    exp = json.loads((SAMPLES / "dog_trot.expected.json").read_text())
    motion, rig, truth = BENCH.synth_at(exp, 60.0)
    off = np.array([0.03, -0.025, 0.01, -0.03])
    m = A.tilt_floor(A.contact_offsets(motion, rig, offsets=off)[0], degrees=2.0, offset=0.05)
    sup = S.detect(m, rig)
    planted = np.asarray(truth, bool)
    per_foot = S.foot_signals(m, rig, sup.ground_height, floor=sup.thresholds)
    one_floor = S.foot_signals(m, rig, sup.ground_height)
    assert per_foot.reference == "contact level" and one_floor.reference == "ground"
    for k in range(4):
        assert np.median(per_foot.height[planted[:, k], k]) == pytest.approx(0.0, abs=3e-3)
    spread = [np.median(one_floor.height[planted[:, k], k]) for k in range(4)]
    assert max(spread) - min(spread) > 0.04  # what the one-floor curves showed
