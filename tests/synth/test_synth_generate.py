"""The synth job in memory: every animal x gait, with and without phalanx joints.

The truth is exact in memory (planted joints hold the very same numbers, ground joints are
at 0.0), the BVH writer and reader give the positions back for every convention, and bad
parameters fail with a clear ValidationError.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from mkmquad.core.contact import phases_from_mask
from mkmquad.core.vocabulary import FEET
from mkmquad.errors import ValidationError
from mkmquad.formats import load_motion
from mkmquad.synth import ANIMALS, GAIT_NAMES, synthesize, write_synth
from mkmquad.synth.animals import get_animal, joint_names
from mkmquad.synth.generate import TRUTH_ROLE_WORDS, expected_path

ROLE_OF_WORD = {w: r for r, w in TRUTH_ROLE_WORDS.items()}

PATTERNS = {"horse": "unguligrade", "dog": "digitigrade", "cat": "digitigrade", "fox": "digitigrade",
            "bear": "plantigrade"}


def test_presets_cover_the_three_patterns():
    assert {a: ANIMALS[a].pattern for a in PATTERNS} == PATTERNS


@pytest.mark.parametrize("phalanx", [True, False], ids=["phalanx", "no_phalanx"])
@pytest.mark.parametrize("animal", list(ANIMALS))
def test_every_gait_is_exact_in_memory(animal, phalanx):
    for gait in GAIT_NAMES:
        r = synthesize(animal, gait, fps=60, strides=2, phalanx=phalanx)
        p = r.motion.positions
        assert r.truth["pattern"] == PATTERNS[animal]
        for fi, foot in enumerate(FEET):
            c = r.contact[:, fi]
            for role in r.truth["planted"]:
                j = r.index(f"{foot}.{ROLE_OF_WORD[role]}")
                for a, b in phases_from_mask(c):
                    assert np.array_equal(p[a:b, j], np.broadcast_to(p[a, j], p[a:b, j].shape)), (gait, foot, role)
                    assert np.all(p[a:b, j, 1] == 0.0)
            ext = p[:, r.index(f"{foot}.extremity"), 1]
            assert np.array_equal(ext == 0.0, c), (gait, foot)
        assert p[:, :, 1].min() >= 0.0, gait
        assert sum(r.truth["swing_reach_pulls"].values()) == 0, gait  # swings on the documented arc
        # truth: duty factors of the gait, phases in the detect-supports shape
        for foot in FEET:
            d = r.truth["feet"][foot]
            assert d["duty_factor"] == pytest.approx(r.contact[:, FEET.index(foot)].mean())
            assert all(len(ph) == 2 for ph in d["phases"])


def test_roundtrip_through_bvh_every_convention(tmp_path):
    r = synthesize("horse", "canter", fps=30, strides=1.5, names="unreal", turn=15.0)
    for units, up, order, six in [("m", "y", "ZXY", False), ("cm", "z", "XYZ", True), ("mm", "y", "YZX", False),
                                  ("in", "z", "ZYX", False), ("ft", "y", "XZY", True)]:
        path = tmp_path / f"h_{units}_{up}.bvh"
        jpath = write_synth(r, path, units=units, up=up, order=order, six_channels=six)
        m = load_motion(path, units=units, up=up)
        assert m.names == r.motion.names
        err = np.abs(m.positions - r.motion.positions).max()
        assert err <= 2e-9, (units, up, order, err)
        doc = json.loads(open(jpath).read())
        assert (doc["units"], doc["up"], doc["order"], doc["six_channels"]) == (units, up, order, six)
        text = path.read_text()
        n6 = text.count("CHANNELS 6")
        assert n6 == (m.skeleton.n_joints - text.count("End Site") if six else 1)


def test_expected_json_shape(tmp_path):
    r = synthesize("dog", "walk", fps=30)
    jpath = write_synth(r, tmp_path / "w.bvh")
    assert jpath == str(tmp_path / "w.expected.json") == expected_path(tmp_path / "w.bvh")
    doc = json.loads(open(jpath).read())
    for key in ("gait", "pattern", "fps", "n_frames", "units", "up", "speed", "feet"):
        assert key in doc
    assert set(doc["feet"]) == set(FEET)
    assert doc["gait"] == "walk" and doc["pattern"] == "digitigrade" and doc["units"] == "m"
    assert doc["speed"] > 0 and isinstance(doc["n_frames"], int)
    assert doc["gait_parameters"]["strides"] == pytest.approx(3.0)


def test_noise_is_seeded_and_leaves_the_truth(tmp_path):
    a = synthesize("dog", "trot", noise=0.003, seed=5, strides=1)
    # the noisy Motion is what the BVH holds (End Sites keep their rest distance)
    write_synth(a, tmp_path / "n.bvh")
    back = load_motion(tmp_path / "n.bvh", units="m", up="y")
    assert np.abs(back.positions - a.motion.positions).max() <= 1e-9
    b = synthesize("dog", "trot", noise=0.003, seed=5, strides=1)
    c = synthesize("dog", "trot", noise=0.003, seed=6, strides=1)
    clean = synthesize("dog", "trot", strides=1)
    assert np.array_equal(a.motion.positions, b.motion.positions)
    assert not np.array_equal(a.motion.positions, c.motion.positions)
    assert np.array_equal(a.noiseless_positions, clean.motion.positions)
    assert a.truth["feet"] == clean.truth["feet"]
    sd = np.std(a.motion.positions - clean.motion.positions)
    assert 0.0025 < sd < 0.0035


def test_turning_changes_the_heading():
    r = synthesize("fox", "trot", turn=30.0, duration=2.0)
    k = r.motion.positions
    f = k[:, r.index("bust")] - k[:, r.index("pelvis")]
    ang = np.degrees(np.arctan2(f[:, 0], f[:, 2]))
    assert ang[0] == pytest.approx(0.0, abs=1e-9)
    assert ang[-1] == pytest.approx(30.0 * (r.motion.n_frames - 1) / r.motion.fps, abs=1e-6)
    # the footprints of a turning foot stay planted
    for fi, foot in enumerate(FEET):
        j = r.index(f"{foot}.extremity")
        for a, b in phases_from_mask(r.contact[:, fi]):
            assert np.ptp(k[a:b, j], axis=0).max() == 0.0


def test_morphology_overrides_pattern_and_scale():
    m = get_animal("dog", {"fore_humerus": "0.2"}, scale=2.0)
    assert m.fore_humerus == 0.2 and m.hind_femur == pytest.approx(0.42)
    m = get_animal("dog", pattern="plantigrade")
    assert m.pattern == "plantigrade" and m.fore_metacarpal_angle == 0.0
    r = synthesize("horse", "walk", overrides={"fore_humerus": 0.4}, strides=1)
    e = r.motion.positions
    d = np.linalg.norm(e[:, r.index("LF.mid")] - e[:, r.index("LF.root")], axis=1)
    assert np.allclose(d, 0.4)


def test_naming_schemes():
    keys, names, parents = joint_names("mixamo", True)
    assert names[keys.index("LF.extremity")] == "LeftFinger_end"
    assert names[keys.index("LH.phalanx")] == "LeftToeBase"
    keys, names, _ = joint_names("unreal", False)
    assert names[keys.index("RH.extremity")] == "foot_r_end" and names[keys.index("bust")] == "spine_02"
    keys, names, _ = joint_names("generic", True)
    assert names[0] == "Bone" and names[1] == "Bone.001"
    assert all(n.startswith("Bone") for n in names)


@pytest.mark.parametrize("kwargs, message", [
    (dict(animal="unicorn"), "animal: expected one of"),
    (dict(gait="gallop"), "gait: expected one of"),
    (dict(speed=25.0), "far below the 4.77 m this speed calls for"),
    (dict(period=3.0), "out of reach"),
    (dict(fps=-1.0), "fps"),
    (dict(strides=2, duration=1.0), "not both"),
    (dict(strides=0), "strides"),
    (dict(names="maya"), "names: expected one of"),
    (dict(overrides={"nose": 1}), "unknown morphology parameter"),
    (dict(overrides={"fore_radius": -0.1}), "fore_radius: expected a positive length"),
    (dict(overrides={"fore_metacarpal_angle": 175}), "distal angles"),
    (dict(pattern="hoofed"), "pattern: expected one of"),
    (dict(noise=-1.0), "noise"),
    (dict(gait="transverse_gallop", fps=15.0), "frames to the shortest stance or swing"),
    (dict(gait="stand", speed=1.0), "stand"),
])
def test_bad_parameters(kwargs, message):
    kw = dict(animal="dog", gait="trot")
    kw.update(kwargs)
    with pytest.raises(ValidationError, match=message):
        synthesize(kw.pop("animal"), kw.pop("gait"), **kw)


@pytest.mark.parametrize("kwargs, hint, line", [
    (dict(speed=25.0), "slower_or_period", "; lower --speed (or give --stride-period)"),
    (dict(gait="transverse_gallop", fps=15.0), "more_frames_per_stride", "; raise --fps or --stride-period"),
    (dict(strides=2, duration=1.0), "strides_or_duration", "; give --strides or --duration"),
    (dict(speed=1.0, froude=0.5), "speed_or_froude", "; give --speed or --froude"),
])
def test_errors_carry_facts_and_the_cli_phrases_the_remedy(kwargs, hint, line):
    """The library names no option; its hint key becomes the CLI's words (commands.error_line)."""
    from mkmquad.commands import error_line
    with pytest.raises(ValidationError) as err:
        synthesize("dog", kwargs.pop("gait", "trot"), **kwargs)
    assert err.value.hint == hint and "--" not in str(err.value)
    assert error_line(err.value).endswith(line)


def test_write_refuses_other_suffixes(tmp_path):
    r = synthesize("cat", "walk", strides=1)
    with pytest.raises(ValidationError, match=".bvh"):
        write_synth(r, tmp_path / "x.csv")
    with pytest.raises(ValidationError, match="precision"):
        write_synth(r, tmp_path / "x.bvh", precision=30)
    assert not list(tmp_path.iterdir())
