"""Sliding supports (mkmquad.analysis.slides; docs/supports.md, "Sliding supports").

Truth comes from the generator and the braking-skid artefact (mkmquad.synth.artefacts
``braking_skid``: a fore paw that slides forward along the floor during its supports, never
still), never from the detector.  The other side: no sliding support on any bundled sample,
clean or perturbed as the benchmark perturbs them (``bench/supports_accuracy.py``,
``bench/artefact_accuracy.py``).
"""

from __future__ import annotations

import json
import pathlib

import numpy as np
import pytest

from mkmquad.analysis import slides as SL
from mkmquad.analysis.supports import detect
from mkmquad.core.contact import SupportPhases, phases_from_mask
from mkmquad.core.vocabulary import FEET
from mkmquad.rigging import map_quadruped
from mkmquad.synth import synthesize
from mkmquad.synth.artefacts import braking_skid

ROOT = pathlib.Path(__file__).resolve().parents[2]
SAMPLES = ROOT / "sample_motions"

from bench import artefact_accuracy as ART  # noqa: E402
from bench import supports_accuracy as BENCH  # noqa: E402

#: gaits, animals and frame rates of the skid cases (walks to gallops, 30-120 fps)
SKIDS = [("dog", "trot", 60), ("dog", "walk", 60), ("dog", "rotary_gallop", 120), ("horse", "transverse_gallop", 120),
         ("horse", "walk", 60), ("fox", "bound", 60), ("cat", "walk", 30)]


def _mask(intervals, n):
    out = np.zeros(n, dtype=bool)
    for s, e, _ in intervals:
        out[s:e] = True
    return out


@pytest.mark.parametrize("animal,gait,fps", SKIDS)
@pytest.mark.parametrize("foot", ["LF", "RF"])
def test_a_braking_skid_is_found_as_a_sliding_support(animal, gait, fps, foot):
    res = synthesize(animal, gait, fps=fps, strides=8)
    motion, truth = res.motion, np.asarray(res.contact, bool)
    rig = map_quadruped(motion.skeleton, motion.positions, None)
    skidded, skids = braking_skid(motion, rig, truth, foot, every=2)
    sup = detect(skidded, rig)
    k = FEET.index(foot)
    found = SL.sliding_intervals(sup)
    assert not any(found[f] for f in FEET if f != foot), found
    det = _mask(found[foot], motion.n_frames)
    n = motion.n_frames
    assert not (det & ~skids).any()
    det_ph = phases_from_mask(det)
    interior = [(s, e) for s, e in phases_from_mask(skids) if s > 0 and e < n]
    assert len(interior) >= 3
    for s, e in interior:
        # every skid inside the clip is one sliding support; central differences mix the
        # frame next to a touchdown (lift-off) with the paw's landing (rising): an event may
        # move by one frame, inwards, and by nothing else
        (ds, de), = [(a, b) for a, b in det_ph if a < e and b > s]
        assert 0 <= ds - s <= 1 and 0 <= e - de <= 1, (s, e, ds, de)
    # the skid speed is the slide's (fraction 0.5 of the body's horizontal speed)
    pel = motion.positions[:, motion.skeleton.index(rig.spine["pelvis"])]
    body = np.hypot(*np.gradient(pel, 1.0 / motion.fps, axis=0)[:, [0, 2]].T)
    for s, e, speed in found[foot]:
        assert speed == pytest.approx(0.5 * np.median(body[s:e]), rel=0.1)
    # the foot's other supports stay still supports, and its contact is the truth again
    still = truth[:, k] & ~skids
    assert np.array_equal(sup.contact[still, k], np.ones(still.sum(), bool))
    assert not (sup.contact[:, k] & ~truth[:, k]).any()
    # the other feet: as without the skid
    plain = detect(motion, rig)
    others = [i for i in range(4) if i != k]
    assert np.array_equal(sup.contact[:, others], plain.contact[:, others])


def test_sliding_supports_count_as_support_and_are_reported():
    res = synthesize("dog", "trot", fps=60, strides=6)
    motion, truth = res.motion, np.asarray(res.contact, bool)
    rig = map_quadruped(motion.skeleton, motion.positions, None)
    skidded, skids = braking_skid(motion, rig, truth, "RF")
    sup = detect(skidded, rig)
    without = detect(skidded, rig, sliding=False)
    added = sup.contact & ~without.contact
    assert added[:, 1].any() and not added[:, [0, 2, 3]].any()
    assert np.array_equal(SL.still_contact(sup), without.contact)
    feet = sup.feet_dict()
    assert feet["RF"]["sliding"] == SL.sliding_intervals(sup)["RF"] and feet["LF"]["sliding"] == []
    (note,) = SL.notices(sup, "trot.bvh")
    assert note.hint == "sliding" and note.startswith("trot.bvh: RF slides along the floor")
    s, e, speed = feet["RF"]["sliding"][0]
    assert f"[{s}, {e}) at {speed:.2f} m/s" in note
    # no thresholds record (a truth mask, a hand-made SupportPhases): no key, no notice
    bare = SupportPhases(truth, motion.fps)
    assert "sliding" not in bare.feet_dict()["RF"] and SL.notices(bare) == []


def test_a_dragged_toe_and_a_still_foot_are_no_sliding_supports():
    res = synthesize("dog", "trot", fps=60, strides=6)
    motion, truth = res.motion, np.asarray(res.contact, bool)
    rig = map_quadruped(motion.skeleton, motion.positions, None)
    # every stance of RF pushed forward at 1.5 the body's speed: low and level, but moving
    # forwards relative to the body (a toe dragged along the floor, not a support)
    pel = motion.positions[:, motion.skeleton.index(rig.spine["pelvis"])]
    vel = np.gradient(pel, 1.0 / motion.fps, axis=0)
    vel[:, 1] = 0.0
    from mkmquad.synth.artefacts import _motion_with, foot_joints
    pos = motion.positions.copy()
    sel = foot_joints(motion, rig)[1]
    disp = np.zeros((motion.n_frames, 3))
    for s, e in phases_from_mask(truth[:, 1]):
        disp[s:e] = np.cumsum(1.5 * vel[s:e] / motion.fps, axis=0)
        disp[e:] = disp[e - 1]
    pos[:, sel] += disp[:, None, :]
    dragged = detect(_motion_with(motion, pos), rig)
    assert SL.sliding_intervals(dragged)["RF"] == []
    assert SL.sliding_intervals(detect(motion, rig)) == {f: [] for f in FEET}


def _sample_cases():
    """(name, condition, motion, rig) of every bundled sample under the benchmark's
    perturbations: as written, noise draws, resampled, regenerated at 24 fps, and each capture
    artefact alone and all together at 60 fps (seeded draws)."""
    for p in BENCH.sample_paths(SAMPLES):
        motion, rig, truth, exp = BENCH.load_sample(p)
        yield p.stem, "as written", motion, rig
        sigma = BENCH.NOISE_REL * BENCH.leg_length(motion, rig)
        for seed in range(BENCH.SEED, BENCH.SEED + BENCH.N_SEEDS):
            yield p.stem, f"noise {seed}", BENCH.add_noise(motion, sigma, seed), rig
        for fps in BENCH.RESAMPLE_FPS:
            yield p.stem, f"{fps} fps", BENCH.resample(motion, truth, fps)[0], rig
        s = BENCH.synth_at(exp, BENCH.SYNTH_FPS)
        if s is not None:
            yield p.stem, "synth 24 fps", s[0], s[1]
        s = BENCH.synth_at({**exp, "noise": 0.0}, ART.FPS)
        if s is None:
            continue
        m0, r0, t0 = s
        for cond in ART.CONDITIONS:
            if "in place" in cond and float(exp.get("turn") or 0.0):
                continue
            for seed in (ART.SEEDS if ART._random(cond) else ART.SEEDS[:1]):
                yield p.stem, f"{cond} {seed}", ART._apply(cond, m0, r0, t0, seed), r0


def test_no_sliding_support_on_any_sample_clean_or_perturbed():
    found, n = [], 0
    for name, cond, motion, rig in _sample_cases():
        sup = detect(motion, rig)
        n += 1
        got = {f: v for f, v in SL.sliding_intervals(sup).items() if v}
        if got:
            found.append((name, cond, got))
    assert n >= 500 and not found, found


def test_sliding_supports_need_the_detection_thresholds():
    res = synthesize("dog", "trot", fps=60, strides=4)
    rig = map_quadruped(res.motion.skeleton, res.motion.positions, None)
    bare = SupportPhases(np.asarray(res.contact, bool), res.motion.fps)
    out = SL.sliding_supports(res.motion, rig, bare)
    assert out["feet"] == {f: [] for f in FEET}


def test_no_sliding_support_on_the_expected_json_of_a_sample():
    # the truth files the generator writes keep their shape (no "sliding" key)
    exp = json.loads((SAMPLES / "dog_trot.expected.json").read_text())
    assert all("sliding" not in exp["feet"][f] for f in FEET)
