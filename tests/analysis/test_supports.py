"""Support detection on hand-built motions whose truth is known by construction."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from mkmquad.analysis import supports as S
from mkmquad.core.contact import phases_from_mask
from mkmquad.core.motion import Motion
from mkmquad.core.vocabulary import FEET
from mkmquad.rigging import QuadrupedRig
from mkmquad.core.skeleton import Skeleton
from mkmquad.errors import RigError, ValidationError

from bench import supports_accuracy as BENCH
from bench.speed_only import speed_only_baseline
from tests.analysis import supports_fixtures as FX




def _score(truth, contact):
    return BENCH.summarize(truth, contact)


# --- signals ------------------------------------------------------------------------------

def test_signals_shapes_lowest_joint_and_ground():
    motion, rig, truth = FX.make_motion(gait="walk", pattern="digitigrade", ground=0.25, fps=50)
    sig = S.foot_signals(motion, rig)
    f = motion.n_frames
    assert sig.height.shape == sig.speed.shape == sig.rest_speed.shape == sig.lowest_joint.shape == (f, 4)
    assert sig.ground_auto and sig.ground_height == pytest.approx(0.25, abs=1e-9)
    # The lowest point really is the lowest distal joint, and planted feet are at height 0.
    for k, foot in enumerate(FEET):
        ys = motion.positions[:, list(sig.distal_joints[k]), 1]
        assert np.allclose(sig.height[:, k], ys.min(axis=1) - 0.25)
        assert np.all(np.isin(sig.lowest_joint[:, k], sig.distal_joints[k]))
    assert np.allclose(sig.height[truth], 0.0, atol=1e-9)
    assert np.allclose(sig.leg_length, 0.5, rtol=2e-3)


def test_given_ground_is_used_as_is():
    motion, rig, _ = FX.make_motion(ground=0.1)
    sig = S.foot_signals(motion, rig, ground=0.0)
    assert not sig.ground_auto and sig.ground_height == 0.0
    assert sig.height.min() == pytest.approx(0.1, abs=1e-9)


def _point_motion(velocity, fps, n=20):
    """A minimal rig whose four feet slide at a constant velocity (m/s) on the ground."""
    names, parents, rig = FX.build_skeleton(phalanx=False)
    t = np.arange(n) / fps
    pos = np.zeros((n, len(names), 3))
    for i in range(len(names)):
        pos[:, i] = [0.1 * i, 0.5, 0.0]
    for foot in FEET:
        for r, y in (("extremity", 0.0), ("distal", 0.05), ("root", 0.45), ("mid", 0.25)):
            if r in rig.legs[foot]:
                j = names.index(rig.legs[foot][r])
                pos[:, j] = np.stack([pos[0, j, 0] + velocity * t, np.full(n, y), np.zeros(n)], -1)
    skel = Skeleton(tuple(names), parents, np.zeros((len(names), 3)))
    return Motion(skel, fps, pos), rig


@pytest.mark.parametrize("fps", [24.0, 60.0, 240.0])
def test_speed_is_in_metres_per_second_at_any_frame_rate(fps):
    motion, rig = _point_motion(0.8, fps)
    sig = S.foot_signals(motion, rig, ground=0.0)
    assert np.allclose(sig.speed, 0.8)
    assert np.allclose(sig.rest_speed, 0.8)


def test_rest_speed_keeps_the_first_and_last_planted_frames():
    # A foot that lands at frame 5 and leaves after frame 9: central differences would make
    # frames 5 and 9 look moving; the rest speed (stiller side) does not.
    motion, rig = _point_motion(0.0, 30.0)
    pos = motion.positions.copy()
    j = rig.names.index(rig.legs["LF"]["extremity"])
    x = np.concatenate([np.linspace(-0.5, 0.0, 6), np.zeros(4), np.linspace(0.1, 0.6, 10)])
    pos[:, j, 0] += x
    sig = S.foot_signals(replace(motion, positions=pos), rig, ground=0.0)
    still = sig.rest_speed[:, 0] < 0.05
    assert list(np.flatnonzero(still)) == [5, 6, 7, 8, 9]
    assert sig.speed[5, 0] > 0.5 and sig.speed[9, 0] > 0.5


def test_ground_estimate_ignores_a_foot_held_in_the_air():
    motion, rig, truth = FX.make_motion(mode="raise", ground=-0.3, duration=5.0, raise_height=0.4)
    sig = S.foot_signals(motion, rig)
    assert sig.ground_height == pytest.approx(-0.3, abs=1e-6)


def test_noise_estimates_recover_white_noise():
    from mkmquad.analysis import stance
    motion, rig, _ = FX.make_motion(gait="walk", fps=60, duration=4)
    noisy = BENCH.add_noise(motion, 0.004, seed=3)
    sig = S.foot_signals(noisy, rig)
    _, low = stance._lowest(noisy.positions[:, S.distal_joints(noisy, rig)])
    assert stance.noise_sigma(low, sig.height < 0.04 * 0.5) == pytest.approx(0.004, rel=0.25)
    sp = S.detect(noisy, rig)
    assert sp.thresholds["noise"] == pytest.approx(0.004, rel=0.15)
    _, low0 = stance._lowest(motion.positions[:, S.distal_joints(motion, rig)])
    assert stance.noise_sigma(low0, sig.height < 0.02) < 1e-9


# --- detection ----------------------------------------------------------------------------

CASES = [(g, p) for g in ("walk", "trot", "pace", "gallop", "bound")
         for p in ("plantigrade", "digitigrade", "unguligrade")]


@pytest.mark.parametrize("gait,pattern", CASES)
def test_detects_constructed_supports(gait, pattern):
    motion, rig, truth = FX.make_motion(gait=gait, pattern=pattern, fps=60, duration=3, ground=0.05,
                                        t0=0.123, period_scale=1.03, phalanx=pattern != "plantigrade")
    sp = S.detect(motion, rig)
    r = _score(truth, sp.contact)
    assert r["f1_min"] >= 0.98, r
    assert r["timing_median"] <= 1.0, r
    assert sp.thresholds["auto"] is True


def test_accuracy_under_noise_on_constructed_motions():
    # Every foot of every draw (no averaging): 0.5 % L of noise.
    for i, gait in enumerate(("walk", "trot", "pace")):
        motion, rig, truth = FX.make_motion(gait=gait, fps=60, duration=4, t0=0.3 * i)
        for seed in range(8):
            noisy = BENCH.add_noise(motion, 0.005 * 0.5, seed=seed)
            f1 = _score(truth, S.detect(noisy, rig).contact)["f1"]
            assert np.all(f1 >= 0.95), (gait, seed, f1)


@pytest.mark.parametrize("period_scale", [0.3, 0.35])
def test_single_frame_supports_at_a_low_frame_rate(period_scale):
    # A gallop whose stances last about one frame at 24 fps: both neighbours of the planted
    # frame are moving, so only the sub-frame model (isolated_supports) can see it.
    motion, rig, truth = FX.make_motion(gait="gallop", fps=24, duration=3, period_scale=period_scale,
                                        t0=0.013)
    assert _score(truth, truth)["shortest"] == 1
    sp = S.detect(motion, rig)
    r = _score(truth, sp.contact)
    assert r["f1_min"] >= 0.95 and r["timing_median"] <= 1.0, r
    assert sp.thresholds["isolated_supports"] > 0
    without = _score(truth, S.detect(motion, rig, isolated=False).contact)
    assert without["f1_min"] < 0.9 * r["f1_min"]


def _dip_swing(motion, rig, truth, foot="LF", frames=1):
    """Copy of ``motion`` whose ``foot`` touches the ground in the middle of a swing while
    moving at full swing speed: its distal joints are lowered so that the lowest one is at
    the ground at ``frames`` consecutive frames (one: a brush; several: a dragged toe), and
    halfway at the frame before and after.  Returns (motion, frames touched)."""
    k = FEET.index(foot)
    swings = [(a, b) for a, b in phases_from_mask(~truth[:, k])
              if a > 0 and b < truth.shape[0] and b - a >= frames + 4]
    a, b = swings[0]
    mid = (a + b) // 2
    touched = np.arange(mid - frames // 2, mid - frames // 2 + frames)
    cols = [rig.names.index(rig.legs[foot][r]) for r in ("distal", "phalanx", "extremity")
            if r in rig.legs[foot]]
    pos = motion.positions.copy()
    ground = S.foot_signals(motion, rig).ground_height
    drop = np.zeros(len(pos))
    drop[touched] = pos[touched][:, cols, 1].min(axis=1) - ground
    drop[touched[0] - 1] = 0.5 * (pos[touched[0] - 1, cols, 1].min() - ground)
    drop[touched[-1] + 1] = 0.5 * (pos[touched[-1] + 1, cols, 1].min() - ground)
    pos[:, cols, 1] -= drop[:, None]
    return replace(motion, positions=pos), touched


@pytest.mark.parametrize("fps", [24.0, 60.0])
@pytest.mark.parametrize("frames", [1, 3])
def test_a_swinging_foot_brushing_the_ground_is_not_a_support(fps, frames):
    # A swing that grazes the ground at speed (one frame: a brush; three: a dragged toe) is
    # at ground height but never still: neither the speed test nor the single-frame rule
    # may take it for a support, and the real supports are unchanged.
    motion, rig, truth = FX.make_motion(gait="trot", fps=fps, duration=3, t0=0.05)
    brushed, touched = _dip_swing(motion, rig, truth, frames=frames)
    sig = S.foot_signals(brushed, rig)
    assert np.allclose(sig.height[touched, 0], 0.0, atol=1e-12)
    assert np.all(sig.rest_speed[touched, 0] > 1.0 * sig.mean_leg_length)    # fast: > 1 L/s
    sp = S.detect(brushed, rig)
    assert not sp.contact[touched, 0].any()
    assert np.array_equal(sp.contact, S.detect(motion, rig).contact)
    assert _score(truth, sp.contact)["f1_min"] >= 0.98


def _touch_motion(f_in, f_out, fps=24.0, n=21, t=10, u=0.1):
    """Four still feet, except LF: it swings at ``u`` metres per frame, reaches the ground
    at frame ``t`` and leaves it, the steps into and out of ``t`` being ``f_in`` and
    ``f_out`` of the others (a planted point caught at rest part of those intervals, or a
    swing that just slows down), on a V of 2 cm per step-length above the ground."""
    motion, rig = _point_motion(0.0, fps, n=n)
    steps = np.full(n - 1, u)
    steps[t - 1], steps[t] = f_in * u, f_out * u
    x = np.concatenate([[0.0], np.cumsum(steps)])
    x -= x[t]
    y = 0.02 * np.abs(x) / u
    pos = motion.positions.copy()
    for role, dy in (("extremity", 0.0), ("distal", 0.05)):
        j = rig.names.index(rig.legs["LF"][role])
        pos[:, j, 0] = pos[0, j, 0] + x
        pos[:, j, 1] = dy + y
    return replace(motion, positions=pos), rig


@pytest.mark.parametrize("f_in,f_out,support", [
    (0.3, 0.2, True),      # at rest 0.7 + 0.8 frame around t: a planted frame
    (0.2, 0.9, False),     # 0.8 + 0.1: not a frame interval of rest
    (0.6, 0.6, False),     # a swing that slows to 60 % at the ground: 0.4 + 0.4
    (1.0, 1.0, False),     # a brush at constant speed
    (1.2, 1.2, False),     # a brush at the fastest point of the swing
])
def test_single_frame_rule_needs_a_frame_of_rest(f_in, f_out, support):
    motion, rig = _touch_motion(f_in, f_out)
    sp = S.detect(motion, rig, ground=0.0)
    assert np.flatnonzero(sp.contact[:, 0]).tolist() == ([10] if support else [])
    assert sp.contact[:, 1:].all()
    assert sp.thresholds["isolated_supports"] == int(support)


@pytest.mark.parametrize("fps", [24.0, 60.0])
def test_a_foot_sliding_on_the_ground_is_not_a_support(fps):
    motion, rig = _point_motion(0.8, fps)       # 0.8 m/s ~ 1.8 L/s, at ground level throughout
    assert not S.detect(motion, rig).contact.any()


def test_refinement_is_what_removes_the_frame_of_a_slowly_leaving_foot():
    # A cosine-like lift leaves the ground with zero speed: frame-wise tests keep the first
    # swing frame, the refinement does not.
    motion, rig, truth = FX.make_motion(gait="trot", swing="smooth", fps=60, duration=3, t0=0.05)
    coarse = _score(truth, S.detect(motion, rig, refine=False).contact)
    fine = S.detect(motion, rig)
    assert fine.thresholds["refined_ends"] > 0
    assert _score(truth, fine.contact)["f1_min"] > coarse["f1_min"]


def test_standing_animal_has_four_feet_down():
    from mkmquad.synth import synthesize
    res = synthesize("dog", "stand", fps=30, duration=3)
    from mkmquad.rigging import map_quadruped
    rig = map_quadruped(res.motion.skeleton, res.motion.positions, None)
    sp = S.detect(res.motion, rig)
    assert sp.contact.all()
    motion, rig, truth = FX.make_motion(mode="stand", duration=3, noise=0.005, seed=2)
    assert S.detect(motion, rig).contact.all()


@pytest.mark.parametrize("foot", ["LF", "RH"])
def test_a_foot_raised_for_seconds_stays_out_of_support(foot):
    motion, rig, truth = FX.make_motion(mode="raise", raised_foot=foot, duration=5.0, fps=30)
    sp = S.detect(motion, rig)
    k = FEET.index(foot)
    assert not truth[:, k].all()
    r = _score(truth, sp.contact)
    assert r["f1_min"] >= 0.98, r
    # Out of support while in the air (more than 3.5 s), the other feet down throughout.
    air = ~truth[:, k]
    assert not sp.contact[air, k].any()
    assert sp.contact[:, [i for i in range(4) if i != k]].all()


def test_same_decisions_for_a_scaled_animal_and_other_frame_rates():
    motion, rig, truth = FX.make_motion(gait="trot", fps=60, duration=3, t0=0.2)
    base = S.detect(motion, rig)
    big = S.detect(replace(motion, positions=motion.positions * 3.0), rig)
    assert np.array_equal(base.contact, big.contact)
    assert big.thresholds["height"] == pytest.approx(3 * base.thresholds["height"])
    assert big.thresholds["height_rel"] == pytest.approx(base.thresholds["height_rel"])
    m120, t120 = BENCH.resample(motion, truth, 120.0)
    fast = S.detect(m120, rig)
    # Clean data: the proposal is the same physical h and v at any frame rate.
    assert fast.thresholds["height"] == pytest.approx(base.thresholds["height"])
    assert fast.thresholds["speed"] == pytest.approx(base.thresholds["speed"])
    assert _score(t120, fast.contact)["f1_min"] >= 0.98


def test_user_thresholds_absolute_and_relative():
    motion, rig, truth = FX.make_motion(gait="walk", fps=30)
    sp = S.detect(motion, rig, height=0.03, speed="0.5L/s")
    th = sp.thresholds
    assert th["height"] == 0.03 and not th["height_auto"] and not th["auto"]
    assert th["speed_rel"] == pytest.approx(0.5) and not th["speed_auto"]
    sp2 = S.detect(motion, rig, height="6%L")
    assert sp2.thresholds["height_rel"] == pytest.approx(0.06)
    assert sp2.thresholds["speed_auto"] and not sp2.thresholds["auto"]
    # The given h and ground are what decides: planted feet 5 cm above a given ground
    # are out of support under h = 3 cm, in support under h = 6 cm.
    assert not S.detect(motion, rig, height=0.03, ground=-0.05).contact.any()
    assert S.detect(motion, rig, height=0.06, ground=-0.05).contact[truth].all()


def test_every_number_used_is_reported():
    motion, rig, _ = FX.make_motion(gait="trot", fps=60)
    th = S.detect(motion, rig).thresholds
    for key in ("height", "speed", "auto", "height_rel", "speed_rel", "leg_length", "noise",
                "ground_auto", "min_phase_s", "min_gap_s", "min_phase_frames", "min_gap_frames",
                "refine", "refined_ends", "rule"):
        assert key in th
    tau = np.sqrt(th["leg_length"] / 9.81)
    assert th["min_phase_s"] == pytest.approx(S.MIN_DURATION_REL * tau)


def test_clean_mask_fills_short_gaps_then_drops_short_phases():
    m = np.zeros((30, 4), bool)
    m[2:10, 0] = True
    m[11:20, 0] = True           # 1-frame gap: filled
    m[24:25, 0] = True           # 1-frame blip: dropped
    m[0:1, 1] = True             # touches the first frame: kept
    m[29:30, 2] = True           # touches the last frame: kept
    m[5:8, 3] = True
    m[12:15, 3] = True           # 4-frame gap: kept
    out = S.clean_mask(m, min_phase=2, min_gap=2)
    assert phases_from_mask(out[:, 0]).tolist() == [[2, 20]]
    assert out[0, 1] and out[29, 2]
    assert phases_from_mask(out[:, 3]).tolist() == [[5, 8], [12, 15]]


def test_hinge_locates_a_break_between_frames():
    # Offsets along the departure of 3 candidates and 3 frames after: planted (0) up to a
    # break tb in (1, 2), then 20 mm per frame, 1 mm of noise.  Frames 0 and 1 stay, frame
    # 2 goes, except where it left less than 3 noise sigmas before it was sampled.
    from mkmquad.analysis import boundary
    rng = np.random.default_rng(0)
    tb = 1 + rng.uniform(size=400)
    t = np.arange(6.0)
    x = 0.02 * np.maximum(t[None, :] - tb[:, None], 0) + rng.normal(0, 0.001, (400, 6))
    m = np.full(400, 3)
    trim = boundary._hinge_trim(x, np.ones_like(x, bool), np.full_like(x, 0.003), m, 3, np.full(400, 0.001))
    assert np.all(np.abs(trim - 1) <= 1)
    hard = (2 - tb) * 0.02 < 0.003                  # the foot left less than 3 sigma from frame 2
    assert np.mean(trim[~hard] == 1) >= 0.95, np.mean(trim[~hard] == 1)

@pytest.mark.parametrize("w,q", [(0.0, 10.0), (3.0, 6.0), (15.0, 2.0), (25.0, 0.0), (20.0, -2.0)])
def test_hinge_locates_the_break_of_a_foot_leaving_from_rest_or_at_speed(w, q):
    # Offsets (noise sigmas) of 3 candidates and 3 frames after: planted (0) up to a break tb
    # uniform in (1, 2), then w d + q d^2 (d = t - tb): from rest accelerating, a slow start,
    # a velocity jump, a fast line, a decelerating lift, 1 sigma of noise.  Frame 2 goes
    # wherever it left at least 3 sigmas before it was sampled, and no answer is off by
    # more than a frame; the ends of one foot (20 per group here) pooled do better still.
    from mkmquad.analysis import boundary
    rng = np.random.default_rng(7)
    n = 2000
    tb = 1 + rng.uniform(size=n)
    d = np.maximum(np.arange(6.0)[None, :] - tb[:, None], 0)
    x = w * d + q * d * d + rng.normal(0, 1.0, (n, 6))
    args = (x, np.ones_like(x, bool), np.full_like(x, 3.0), np.full(n, 3), 3, np.full(n, 1.0))
    flat = boundary._hinge_trim(*args)
    pooled = boundary._hinge_trim(*args, np.arange(n) // 20)
    hard = w * (2 - tb) + q * (2 - tb) ** 2 < 3.0
    for trim in (flat, pooled):
        assert np.all(np.abs(trim - 1) <= 1)
        assert np.mean(trim[~hard] == 1) >= 0.95, np.mean(trim[~hard] == 1)
    assert np.mean(pooled == 1) >= np.mean(flat == 1)


def test_thresholds_parse():
    assert S.parse_threshold("0.05L", "height", 2.0) == pytest.approx(0.1)
    assert S.parse_threshold("5%L", "height", 2.0) == pytest.approx(0.1)
    assert S.parse_threshold("0.3L/s", "speed", 2.0) == pytest.approx(0.6)
    assert S.parse_threshold("0.25", "speed", 2.0) == pytest.approx(0.25)
    assert S.parse_threshold(None, "speed", 2.0) is None
    for bad, kind in (("abc", "height"), ("0.3L/s", "height"), ("0.3L", "speed"), ("-1", "height"),
                      ("nan", "speed"), (0, "height")):
        with pytest.raises(ValidationError):
            S.parse_threshold(bad, kind, 1.0)


# --- bad input ----------------------------------------------------------------------------

def test_fewer_than_two_frames_is_a_clear_error():
    motion, rig, _ = FX.make_motion()
    for n in (0, 1):
        with pytest.raises(ValidationError, match="at least 2 frames.*got %d" % n):
            S.detect(motion.frames(0, n), rig)
    assert S.detect(motion.frames(0, 2), rig).contact.shape == (2, 4)


def test_a_rig_without_four_legs_is_a_clear_error():
    motion, rig, _ = FX.make_motion()
    legs = {f: dict(v) for f, v in rig.legs.items() if f != "RH"}
    with pytest.raises(RigError, match="RH"):
        S.detect(motion, QuadrupedRig(rig.spine, legs, rig.names))
    legs = {f: dict(v) for f, v in rig.legs.items()}
    del legs["LF"]["extremity"]
    with pytest.raises(RigError, match="extremity"):
        S.detect(motion, QuadrupedRig(rig.spine, legs, rig.names))


def test_bad_parameters_are_clear_errors():
    motion, rig, _ = FX.make_motion()
    with pytest.raises(ValidationError, match="ground"):
        S.detect(motion, rig, ground=float("nan"))
    with pytest.raises(ValidationError, match="min_phase"):
        S.detect(motion, rig, min_phase=-1)
    with pytest.raises(ValidationError, match="height"):
        S.detect(motion, rig, height="tall")


def test_speed_only_baseline_is_the_humanml3d_rule():
    motion, rig = _point_motion(0.8, 20.0)
    # 0.8 m/s at 20 fps: 0.04 m per frame, squared 0.0016 < 0.002 -> "contact" everywhere.
    assert speed_only_baseline(motion, rig).contact.all()
    motion, rig = _point_motion(1.0, 20.0)     # 0.0025 m^2 per frame -> never
    assert not speed_only_baseline(motion, rig).contact.any()
    assert speed_only_baseline(motion, rig, threshold=0.003).contact.all()
