"""Supports, gaits and pattern on the shared real Labrador captures (issue 11, "Must show").

The data (the real Labrador captures shared beside the repository, optical mocap of a Labrador, 30-120 fps) is not
in the repository; these tests skip, saying so, when it is absent.  No labels exist, so the
tests assert what the motion itself proves and what the literature bounds:

* a paw still and low is in support: during every detected phase the paw's stillest joint
  moves far slower than the same foot in swing;
* every foot lands once per stride in the strides classified as steady symmetrical gaits;
* duty factors per foot within the published range for the gait found (docs/gait.md,
  "Duty factors of dogs");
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


def test_each_foot_lands_once_per_steady_stride_and_duty_factors_are_in_range(analysed):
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
