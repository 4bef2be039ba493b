"""Supports, gaits and pattern on the shared real Labrador captures (issue 11, "Must show").

The data (the real Labrador captures shared beside the repository, optical mocap of a Labrador, 30-120 fps) is not
in the repository; these tests skip, saying so, when it is absent.  No labels exist, so the
tests assert what the motion itself proves and what the literature bounds:

* a paw still and low is in support: during every detected phase the paw's stillest joint
  moves far slower than the same foot in swing;
* every foot lands once per stride, in every stride of the locomotion clips, sliding
  supports (a paw that skids while it bears weight, ``mkmquad.analysis.slides``) included:
  between two landings of a foot the other feet complete one stride; where they complete
  two, the motion itself must show that the foot never came down in between;
* the braking fore paw of ``dog_quad_walkrun_001`` (frames ~744-832) skids: its three strides
  there have sliding supports;
* duty factors per foot within the published range for the gait found (docs/gait.md,
  "Duty factors of dogs") on the steady strides;
* one locomotion pattern for all clips of the dog.

The rig is mapped automatically, as a user's command does; a test holds that the automatic
mapping is the hand-written role map ``tests/data/rigs/labrador_real.toml`` on every clip.
"""

from __future__ import annotations

import pathlib

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
DATA = ROOT.parent / "shared" / "data" / "real" / "labrador"
if not DATA.is_dir():
    DATA = pathlib.Path("/work/shared/data/real/labrador")
ROLE_MAP = ROOT / "tests" / "data" / "rigs" / "labrador_real.toml"
CLIPS = sorted(DATA.glob("*.bvh")) if DATA.is_dir() else []
LOCOMOTION = [p for p in CLIPS if "walkrun" in p.name or "run" in p.name]

pytestmark = pytest.mark.skipif(not CLIPS, reason=f"real Labrador captures not found in {DATA} "
                                                  "(the shared real data is not part of the repository)")

#: duty factor ranges per gait for dogs (docs/gait.md, "Duty factors of dogs"): a walk keeps
#: every foot down for more than half the stride (Hildebrand 1965, 1976); the running
#: symmetrical gaits below it, the gallops lowest (Maes et al. 2008, walk to rotary gallop)
DUTY = {"walk": (0.5, 0.8), "amble": (0.3, 0.55), "trot": (0.25, 0.55), "pace": (0.25, 0.55),
        "canter": (0.2, 0.5), "transverse_gallop": (0.1, 0.5), "rotary_gallop": (0.1, 0.5)}


def _load(path):
    from mkmquad.formats import load_motion
    from mkmquad.rigging import map_quadruped
    motion = load_motion(path)
    return motion, map_quadruped(motion.skeleton, motion.positions, None)


def test_the_automatic_mapping_is_the_hand_written_role_map():
    from mkmquad.formats import load_motion
    from mkmquad.rigging import load_role_map, map_quadruped
    for p in CLIPS:
        motion = load_motion(p)
        auto = map_quadruped(motion.skeleton, motion.positions, None)
        hand = map_quadruped(motion.skeleton, motion.positions, load_role_map(ROLE_MAP))
        assert {f: dict(auto.legs[f]) for f in auto.legs} == {f: dict(hand.legs[f]) for f in hand.legs}, p.name
        assert dict(auto.spine) == dict(hand.spine), p.name


@pytest.fixture(scope="module")
def analysed():
    from mkmquad.analysis.gait import analyse
    from mkmquad.analysis.pattern import classify_pattern
    from mkmquad.analysis.supports import detect
    out = {}
    for p in CLIPS:
        motion, rig = _load(p)
        sup = detect(motion, rig)
        root = motion.positions[:, motion.skeleton.index(rig.spine["pelvis"])]
        out[p.name] = (motion, rig, sup, analyse(sup, root), classify_pattern(motion, rig, sup))
    return out


def test_stances_are_where_the_paws_are_still(analysed):
    from mkmquad.analysis.supports import distal_joints
    for name, (motion, rig, sup, _, _) in analysed.items():
        idx = distal_joints(motion, rig)
        p = motion.positions[:, idx]                                   # (F, 4, 3, 3)
        speed = np.linalg.norm(np.gradient(p, axis=0), axis=-1).min(axis=2) * motion.fps
        for k in range(4):
            c = sup.contact[:, k]
            if c.sum() < 10 or (~c).sum() < 10:
                continue
            # the stance's median speed is a small fraction of the swing's
            assert np.median(speed[c, k]) < 0.2 * np.median(speed[~c, k]), (name, k)


def _landings(contact):
    """Per foot, the frames where it lands (False -> True)."""
    c = np.asarray(contact, bool)
    return [np.flatnonzero(c[1:, k] & ~c[:-1, k]) + 1 for k in range(4)]


def _comes_down(motion, rig, sup, k, a, b) -> bool:
    """Does foot ``k`` come down to its contact level in frames ``[a, b)``: a distal joint
    below ``h`` moving vertically slower than ``v`` (the detector's thresholds) for at least
    max(min_phase, 2) frames in a row (rules 2, 3 and 6 of mkmquad.analysis.slides)?"""
    from mkmquad.analysis.supports import distal_joints, height_above_floor
    th = sup.thresholds
    p = motion.positions[:, distal_joints(motion, rig)[k]]                 # (F, 3, 3)
    hj = height_above_floor(p, th["floor_slope"], th["contact_levels"][FEET[k]])
    vy = np.abs(np.gradient(p[..., 1], 1.0 / motion.fps, axis=0))
    down = ((hj < th["height"]) & (vy < th["speed"])).any(axis=1)[a:b]
    need = max(int(th["min_phase_frames"]), 2)
    run = np.convolve(down.astype(int), np.ones(need, int), mode="valid")
    return bool(run.size and run.max() >= need)


FEET = ("LF", "RF", "LH", "RH")


def test_each_foot_lands_once_per_stride_of_the_locomotion_clips(analysed):
    # every stride of the walk, trot and run clips (not only the steady ones), landings of
    # sliding supports included; the stand segments hold no strides
    checked = 0
    for name, (motion, rig, sup, rep, _) in analysed.items():
        if name not in {p.name for p in LOCOMOTION}:
            continue
        stand = [(s.start, s.end) for s in rep.segments if s.gait in ("stand", "rest")]
        td = _landings(sup.contact)
        ends = {k: {int(s): int(e) for s, e in sup.phases(FEET[k])} for k in range(4)}

        def intervals(k):
            t = td[k]
            return [(int(a), int(b)) for a, b in zip(t[:-1], t[1:])
                    if not any(a < e and b > s for s, e in stand)]

        for k in range(4):
            for a, b in intervals(k):
                # the other feet's stride there: their landing intervals spanning the middle
                mid = 0.5 * (a + b)
                other = [y - x for j in range(4) if j != k for x, y in intervals(j) if x <= mid < y]
                if len(other) < 2:
                    continue
                ratio = (b - a) / float(np.median(other))
                checked += 1
                # one stride: a missed landing doubles the interval, a split one halves it
                assert ratio > 0.5, (name, FEET[k], a, b, ratio)
                if ratio >= 1.5:
                    # two strides of the others: the motion must show that the foot did not land
                    assert not _comes_down(motion, rig, sup, k, ends[k][a], b), (name, FEET[k], a, b, ratio)
    assert checked >= 150


def test_the_braking_fore_paw_of_walkrun_001_slides_in_its_three_strides(analysed):
    from mkmquad.analysis.slides import sliding_intervals
    motion, rig, sup, rep, _ = analysed["dog_quad_walkrun_001.bvh"]
    rf = sliding_intervals(sup)["RF"]
    # the three strides between RF's still supports [704, 710) and [861, 884)
    for lo, hi in ((744, 757), (780, 789), (816, 833)):
        hits = [(s, e, v) for s, e, v in rf if s < hi and e > lo]
        assert len(hits) == 1, (lo, hi, rf)
        s, e, v = hits[0]
        assert sup.contact[s:e, 1].all() and v > sup.thresholds["speed"]
    still = [tuple(p) for p in sup.phases("RF").tolist() if 704 <= p[0] < 884]
    assert still[0] == (704, 710) and still[-1][0] == 861 and len(still) == 5


def test_a_root_pinned_at_every_frame_makes_no_skids():
    # the stance feet then sweep backwards at the body's varying speed: a moving floor (read
    # frame by frame, analysis/ground.py); they are faster over it than the body, no braking
    # paw: every skid left is one the captured clip has too
    from mkmquad.analysis.slides import sliding_intervals
    from mkmquad.analysis.supports import detect
    from mkmquad.synth.artefacts import pinned_root
    for p in LOCOMOTION:
        motion, rig = _load(p)
        captured = sliding_intervals(detect(motion, rig))
        pinned = sliding_intervals(detect(pinned_root(motion, rig)[0], rig))
        for f in FEET:
            for s, e, _ in pinned[f]:
                assert any(a < e and b > s for a, b, _ in captured[f]), (p.name, f, s, e, captured[f])


def test_duty_factors_are_in_range_on_the_steady_strides(analysed):
    # the locomotion clips (walk, trot, run); the jumps and the idle clip hold no steady gait
    checked = 0
    for name, (motion, rig, sup, rep, _) in analysed.items():
        if name not in {p.name for p in LOCOMOTION}:
            continue
        for st in rep.strides:
            if st.run_gait not in DUTY or st.gait != st.run_gait:
                continue
            assert st.regular and all(v == 1 for v in st.touchdowns.values()), (name, st.start)
            lo, hi = DUTY[st.gait]
            # a duty factor is counted in frames: at 30 fps a gallop stride is ~12 frames, so
            # one frame more or less is 0.08 of it
            q = 1.0 / max(st.end - st.start, 1)
            lo, hi = lo - q, hi + q
            for foot, df in st.duty_factor.items():
                assert lo <= df <= hi, (name, st.start, st.gait, foot, df)
            checked += 1
    assert checked >= 4


def test_one_pattern_for_all_clips_of_the_dog(analysed):
    values = {name: pat.value for name, (_, _, _, _, pat) in analysed.items()}
    assert set(values.values()) == {"digitigrade"}, values
