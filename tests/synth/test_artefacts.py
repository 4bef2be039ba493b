"""Capture artefacts keep the generator's truth exactly (mkmquad.synth.artefacts)."""

from __future__ import annotations

import numpy as np
import pytest

from mkmquad.synth import artefacts as A
from mkmquad.synth import synthesize


@pytest.fixture(scope="module")
def trot():
    from mkmquad.analysis.supports import distal_joints  # noqa: F401  (the rig helpers)
    res = synthesize("dog", "trot", fps=60, strides=4)
    from mkmquad.rigging import map_quadruped
    rig = map_quadruped(res.motion.skeleton, res.motion.positions, None)
    return res, rig


def _foot_index(motion, rig, foot, role="extremity"):
    return motion.skeleton.index(rig.legs[foot][role])


def test_contact_offsets_move_each_foot_by_its_offset(trot):
    res, rig = trot
    m, off = A.contact_offsets(res.motion, rig, offsets=[0.03, -0.02, 0.01, -0.03])
    for k, foot in enumerate(A.FEET):
        j = _foot_index(m, rig, foot)
        d = m.positions[:, j] - res.motion.positions[:, j]
        assert np.allclose(d[:, 1], off[k]) and np.allclose(d[:, [0, 2]], 0.0)
    # the shoulders and hips do not move
    j = m.skeleton.index(rig.legs["LF"]["root"])
    assert np.allclose(m.positions[:, j], res.motion.positions[:, j])
    _, drawn = A.contact_offsets(res.motion, rig, seed=5)
    assert np.all(np.abs(drawn) <= A.CONTACT_OFFSET)


def test_paw_roll_is_zero_at_touchdown_grows_through_the_stance_and_is_continuous(trot):
    res, rig = trot
    m = A.paw_roll(res.motion, rig, res.contact)
    from mkmquad.core.contact import phases_from_mask
    from mkmquad.analysis.supports import leg_lengths
    L = float(np.mean(leg_lengths(res.motion, rig)))
    for k, foot in enumerate(A.FEET):
        j = _foot_index(m, rig, foot)
        d = m.positions[:, j] - res.motion.positions[:, j]
        for s, e in phases_from_mask(res.contact[:, k]):
            rise = d[s:e, 1]
            assert rise[0] < 0.01 * A.ROLL_RISE_REL * L + 1e-12        # ~0 at touchdown
            assert np.all(np.diff(rise) > 0)                            # grows while planted
            assert rise[-1] <= A.ROLL_RISE_REL * L + 1e-12
        # continuous: the lift-off step no larger than the last in-stance steps of the roll (the
        # roll is fastest there), far from a jump back to the joint's own path
        steps = np.abs(np.diff(d[:, 1]))
        assert steps.max() <= 1.01 * A.ROLL_RISE_REL * L * 2.0 / 3.0


def test_soft_tissue_has_the_stated_size_and_is_seeded(trot):
    res, rig = trot
    from mkmquad.analysis.supports import leg_lengths
    L = float(np.mean(leg_lengths(res.motion, rig)))
    a = A.soft_tissue(res.motion, rig, seed=3)
    b = A.soft_tissue(res.motion, rig, seed=3)
    assert np.array_equal(a.positions, b.positions)
    d = a.positions - res.motion.positions
    expected = np.hypot(A.SOFT_TISSUE_REL, A.WHITE_NOISE_REL) * L
    assert d.std() == pytest.approx(expected, rel=0.1)
    # the wobble is smooth: neighbouring frames are strongly correlated
    x = d[:, 5, 0]
    assert np.corrcoef(x[1:], x[:-1])[0, 1] > 0.6


def test_tilted_floor_is_a_rigid_motion(trot):
    res, _ = trot
    m = A.tilt_floor(res.motion, degrees=2.0, offset=0.05)
    p0, p1 = res.motion.positions, m.positions
    assert np.allclose(np.linalg.norm(p1[:, 1] - p1[:, 0], axis=-1),
                       np.linalg.norm(p0[:, 1] - p0[:, 0], axis=-1))
    # walking +Z uphill: the path rises by tan(2 deg) per metre
    root0, root1 = p0[:, 0], p1[:, 0]
    dz = root0[-1, 2] - root0[0, 2]
    assert (root1[-1, 1] - root1[0, 1]) == pytest.approx(np.sin(np.radians(2.0)) * dz, rel=1e-6)


def test_in_place_removes_the_travel_and_reports_the_belt(trot):
    res, rig = trot
    m, belt = A.in_place(res.motion, rig)
    j = m.skeleton.index(rig.spine["pelvis"])
    assert np.allclose(m.positions[-1, j], m.positions[0, j], atol=1e-9)
    assert np.hypot(belt[0], belt[2]) == pytest.approx(res.truth["speed"], rel=1e-3)


def test_single_cycle_and_along_x(trot):
    res, rig = trot
    per = int(res.truth["gait_parameters"]["frames_per_stride"])
    m, c = A.single_cycle(res.motion, res.contact, per, start=3)
    assert m.n_frames == per + 1 and c.shape == (per + 1, 4)
    assert np.array_equal(c, res.contact[3:3 + per + 1])
    x = A.along_x(res.motion)
    j = x.skeleton.index(rig.spine["pelvis"])
    travel = x.positions[-1, j] - x.positions[0, j]
    assert abs(travel[0]) > 10 * abs(travel[2])
