"""Encode -> decode on the source morphology gives the captured joints back.

Which joints are exact and which approximate (docs/s4d.md, "Decoded skeleton"):

* leg joints (shoulder/hip, elbow/knee, wrist/ankle, phalanx joint, extremity) of a rigid
  skeleton -- BVH, FBX (bones made exactly rigid by the reader), the samples: exact --
  asserted at 1e-6 of the leg length (reached: ~1e-14, at worst ~1e-8 where a joint is
  nearly straight and the sphere intersection is ill-conditioned);
* spine control points (pelvis, bust, neck, head, tail tip): exact (1e-12 of leg length);
* every other (unmapped) joint: its rigid placement plus its per-frame
  ``placement_delta``: exact (asserted 1e-9 of the body size, reached ~2e-15); the rigid
  placement alone (a target without the track) has its RMS error recorded;
* through a BVH export (9 decimals): leg joints 1e-6 of the leg length, every joint 1e-7
  of the body size (reached ~1e-8 and ~2e-9);
* joint tracks with wobbling bone lengths: extremities and wrists/ankles exact, elbows/knees
  and phalanx joints within a small multiple of the measured length wobble, unmapped joints
  exact.
"""

from __future__ import annotations

import glob
import os

import numpy as np
import pytest

from mkmquad.core.vocabulary import FEET
from mkmquad.normalized import decode, decode_motion, encode
from mkmquad.normalized.decode import spine_curve
from tests.normalized.quadruped import as_tracks, quadruped, supports_for

LEG_TOL = 1e-6
#: unmapped joints on the source, relative to the body size (the issue asks 1 %)
OTHER_TOL = 1e-9
#: every joint through a BVH export written with 9 decimals, relative to the body size
BVH_TOL = 1e-7
SAMPLES = os.path.join(os.path.dirname(__file__), "..", "..", "sample_motions")
FBX_DIR = os.path.join(os.path.dirname(__file__), "..", "data", "fbx")


def _groups(rig):
    legs = [n for f in FEET for n in rig.legs[f].values()]
    spine = list(rig.spine.values())
    return legs, spine


def _errors(motion, nm, positions=None, skel=None):
    if positions is None:
        positions, skel = decode(nm)
    idx = [skel.index(n) for n in motion.names]
    return dict(zip(motion.names, np.linalg.norm(positions[:, idx] - motion.positions, axis=-1).max(axis=0)))


def _check_exact(motion, rig, nm, err, leg_tol=LEG_TOL):
    L = nm.morphology.leg_length
    legs, spine = _groups(rig)
    worst_leg = max(err[n] for n in legs) / L
    worst_spine = max(err[n] for n in spine) / L
    others = {n: e / motion.body_size() for n, e in err.items() if n not in legs and n not in spine}
    assert worst_leg < leg_tol, worst_leg
    assert worst_spine < 1e-12, worst_spine
    assert all(v < OTHER_TOL for v in others.values()), others
    return worst_leg, worst_spine, others


def _check_bvh_export(motion, rig, nm, tmp_path):
    """decode_motion -> BVH (9 decimals) -> read back: legs to LEG_TOL of the leg length,
    every joint to BVH_TOL of the body size."""
    from mkmquad.formats import load_motion, save_motion
    out = tmp_path / "rt.bvh"
    save_motion(decode_motion(nm), out, precision=9)
    back = load_motion(out, units="m", up="y")
    err = _errors(motion, nm, back.positions, back.skeleton)
    legs, _ = _groups(rig)
    worst_leg = max(err[n] for n in legs) / nm.morphology.leg_length
    worst = max(err.values()) / motion.body_size()
    assert worst_leg < LEG_TOL, worst_leg
    assert worst < BVH_TOL, worst
    return worst_leg, worst


@pytest.mark.parametrize("phalanx", [(True, True, True, True), (False, True, False, True), (False,) * 4])
def test_procedural_rigid_skeleton_round_trip(phalanx):
    m, rig, contact = quadruped("dog", 90, 60.0, phalanx=phalanx, tail_wag=5.0)
    nm = encode(m, rig, supports_for(m, contact), "digitigrade")
    worst_leg, _, _ = _check_exact(m, rig, nm, _errors(m, nm))
    assert worst_leg < 1e-12  # float64: far better than asked
    assert np.array_equal(nm.morphology.has_phalanx, phalanx)
    # Bone frames of the BVH-like source keep joints rigid with pelvis/bust/head exact.
    assert nm.metadata["frames"] == {"pelvis": "rotations", "bust": "rotations", "head": "rotations"}
    rigid = [n for n, r in zip(nm.morphology.placement.joints, nm.morphology.placement.residual) if r < 1e-12]
    assert {"Spine", "Tail", "LeftShoulder", "RightShoulder", "LeftEar", "Head_end"} <= set(rigid)


@pytest.mark.parametrize("animal,gait", [("dog", "trot"), ("horse", "walk"), ("bear", "walk"), ("cat", "rotary_gallop")])
def test_synth_round_trip(animal, gait, synth_motion):
    m, rig, sup = synth_motion(animal, gait)
    nm = encode(m, rig, sup)
    _check_exact(m, rig, nm, _errors(m, nm))


def test_round_trip_through_bvh_export(tmp_path, synth_motion):
    m, rig, sup = synth_motion("dog", "trot")
    nm = encode(m, rig, sup)
    _check_bvh_export(m, rig, nm, tmp_path)


RIGID_SAMPLES = sorted(os.path.basename(p) for p in glob.glob(os.path.join(SAMPLES, "*.bvh"))
                       if not p.endswith("_noise.bvh"))


@pytest.mark.skipif(not RIGID_SAMPLES, reason="sample motions not generated")
@pytest.mark.parametrize("name", RIGID_SAMPLES)
def test_samples_round_trip(name, tmp_path):
    """Every rigid bundled sample: the issue's bounds on the source and through BVH."""
    from mkmquad.rigging import map_quadruped
    from mkmquad.formats import load_motion
    m = load_motion(os.path.join(SAMPLES, name))
    rig = map_quadruped(m.skeleton, m.positions)
    nm = encode(m, rig, None)
    assert nm.metadata["frames"] == {"pelvis": "rotations", "bust": "rotations", "head": "rotations"}
    _check_exact(m, rig, nm, _errors(m, nm))
    _check_bvh_export(m, rig, nm, tmp_path)


def test_bvh_source_round_trip(tmp_path):
    """A BVH file read back (rotations from the file) encodes and decodes exactly."""
    from mkmquad.formats import bvh, load_motion
    m0, rig, contact = quadruped("horse", 60, 30.0, phalanx=(True, True, False, False), tail_wag=4.0)
    path = tmp_path / "horse.bvh"
    bvh.write(m0, path, precision=8)
    m = load_motion(path, units="m", up="y")
    from tests.normalized.quadruped import rig_for
    rig = rig_for(m.skeleton)
    nm = encode(m, rig, supports_for(m, contact))
    _check_exact(m, rig, nm, _errors(m, nm))
    assert nm.metadata["source"]["file"] == "horse.bvh"
    assert len(nm.metadata["source"]["sha256"]) == 64


def test_joint_tracks_extremities_exact_intermediates_within_wobble(apex_errors):
    from mkmquad.synth import synthesize
    from mkmquad.rigging import map_quadruped
    r = synthesize("dog", "trot", fps=60.0, strides=2, noise=0.001, seed=3)
    m = as_tracks(r.motion, decimals=5)  # a text export's rounding on top of the noise
    rig = map_quadruped(m.skeleton, m.positions)
    nm = encode(m, rig, supports_for(m, r.contact))
    pos, skel = decode(nm)
    L = nm.morphology.leg_length
    # unmapped joints (noisy too): their per-frame track puts them back exactly
    legs, spine = _groups(rig)
    others = [n for n in m.names if n not in legs and n not in spine]
    assert others and max(np.abs(pos[:, skel.index(n)] - m.joint(n)).max() for n in others) < 1e-12
    for i, f in enumerate(FEET):
        ch = rig.leg_chain(f)
        true = m.positions[:, ch]
        lens = np.linalg.norm(np.diff(true, axis=1), axis=-1)
        wobble = np.abs(lens - np.median(lens, axis=0)).max(axis=0)  # per segment
        got = pos[:, [skel.index(m.names[j]) for j in ch]]
        err = np.linalg.norm(got - true, axis=-1).max(axis=0)
        # root, wrist/ankle and extremity: exact (their distances are stored as scalars)
        assert err[0] / L < 1e-12 and err[2] / L < 1e-12 and err[-1] / L < 1e-12, err
        # elbow/knee and phalanx joint: their whole error is the capture's length wobble ...
        for e, explained in apex_errors(true, got, nm.morphology.segment_lengths[i]):
            assert np.all(e <= explained + 1e-12), f
        # ... a few times the wobble of the adjacent segments
        assert err[1] <= 4.0 * wobble[:2].max() and err[3] <= 4.0 * wobble[2:].max(), (f, err, wobble)


def test_tracks_skeleton_gets_a_hierarchy_and_bvh_export(tmp_path):
    from mkmquad.formats import load_motion, save_motion
    m0, rig, contact = quadruped("dog", 40, 30.0, tail_wag=3.0)
    m = as_tracks(m0)
    nm = encode(m, rig, supports_for(m, contact))
    skel = nm.morphology.skeleton
    assert not skel.is_flat and skel.parents[0] == -1 and skel.names[0] == "Hips"
    dm = decode_motion(nm)
    save_motion(dm, tmp_path / "t.bvh", precision=9)
    back = load_motion(tmp_path / "t.bvh", units="m", up="y")
    err = _errors(m, nm, back.positions, back.skeleton)
    legs, spine = _groups(rig)
    assert max(err[n] for n in legs + spine) / nm.morphology.leg_length < LEG_TOL
    assert max(err.values()) / m.body_size() < BVH_TOL


def test_wagging_tail_comes_back_exactly():
    """A strongly wagging two-joint tail: one spline through pelvis and tail tip cannot
    hold its middle joint (the rigid placement is ~5 % of the body size off, and its
    recorded residual says so); the per-frame placement_delta puts it back exactly."""
    from dataclasses import replace
    m, rig, contact = quadruped("dog", 120, 60.0, tail_wag=30.0)
    nm = encode(m, rig, supports_for(m, contact))
    err = _errors(m, nm)
    assert err["Tail1"] < 1e-12 * m.body_size()
    assert err["Tail1_end"] < 1e-12  # the tail tip is a control point
    pl = nm.morphology.placement
    res = dict(zip(pl.joints, pl.residual))
    assert res["Tail1"] > 0.005 * m.body_size()
    rigid = _errors(m, replace(nm, placement_delta=None))  # a file without the track
    assert rigid["Tail1"] > 0.01 * m.body_size()
    # joints rigid with their anchor store zeros (nothing to compress)
    k = pl.joints.index("LeftEar")
    assert not np.any(nm.placement_delta[:, k])


def test_ladder_zero_one_and_two_frames():
    m, rig, contact = quadruped("dog", 2, 30.0)
    for n in (1, 2):
        mm = m.frames(0, n)
        nm = encode(mm, rig, supports_for(mm, contact[:n]))
        pos, skel = decode(nm)
        assert pos.shape == (n, skel.n_joints, 3)
        _check_exact(mm, rig, nm, _errors(mm, nm))
    with pytest.raises(Exception, match="at least one frame"):
        encode(m.frames(0, 0), rig, supports_for(m.frames(0, 0), contact[:0]))


def test_spine_curve_passes_through_control_points():
    m, rig, contact = quadruped("dog", 30, 30.0)
    nm = encode(m, rig, supports_for(m, contact))
    curve = spine_curve(nm, 9)
    assert curve.shape == (30, 9, 3)
    head, tail = m.joint("Head"), m.joint("Tail1_end")
    assert np.allclose(curve[:, 0], head, atol=1e-12) and np.allclose(curve[:, -1], tail, atol=1e-12)


def test_normalized_tracks_are_adimensional():
    """Scaling the captured animal changes the morphology, not the normalized tracks."""
    m, rig, contact = quadruped("dog", 30, 30.0)
    from mkmquad.core.motion import Motion
    big = Motion(m.skeleton, m.fps, m.positions * 2.0, m.local_rotations, m.local_translations * 2.0)
    a = encode(m, rig, supports_for(m, contact))
    b = encode(big, rig, supports_for(big, contact))
    for name, v in a.tracks().items():
        assert np.allclose(v, getattr(b, name), atol=1e-12, equal_nan=True), name
    assert np.allclose(b.morphology.segment_lengths, 2 * a.morphology.segment_lengths, equal_nan=True)


FBX_FIXTURES = ["quad_trot_cm_yup.fbx", "quad_trot_cm_yup_ascii.fbx", "quad_trot_m_zup.fbx",
                "sample_dog_walk.fbx", "sample_horse_trot.fbx", "sample_bear_walk.fbx"]


@pytest.mark.parametrize("name", FBX_FIXTURES)
def test_fbx_round_trip(name, tmp_path):
    """Blender FBX (float32 keys): the reader gives local transforms with exactly rigid
    bones, so FBX round-trips like BVH: leg joints to 1e-6 of the leg length (reached
    <= 8e-9, ~1e-14 on most), spine exact, every other joint exact (the wagging two-bone
    tail of quad_trot included), body frames from the bone rotations; through BVH too."""
    pytest.importorskip("ufbx")
    from mkmquad.rigging import map_quadruped
    from mkmquad.formats import load_motion
    path = os.path.join(FBX_DIR, name)
    if not os.path.exists(path):
        pytest.skip("FBX fixtures absent")
    m = load_motion(path)
    assert m.local_rotations is not None
    rig = map_quadruped(m.skeleton, m.positions)
    nm = encode(m, rig, None)
    assert nm.metadata["frames"] == {"pelvis": "rotations", "bust": "rotations", "head": "rotations"}
    _check_exact(m, rig, nm, _errors(m, nm))
    _check_bvh_export(m, rig, nm, tmp_path)


def test_bvh_export_twists_leg_bones_with_their_planes():
    """The mid-plane normal seen from the elbow/knee bone's own frame is constant: the
    bone turns about its axis with its reference plane.  On this motion (3-DOF leg joints,
    turning path, joint tracks) a swing-only fit drifts by up to 0.28 (unit vector)."""
    m0, rig, contact = quadruped("dog", 120, 60.0)
    m = as_tracks(m0)
    nm = encode(m, rig, supports_for(m, contact))
    dm = decode_motion(nm)
    skel, local = dm.skeleton, dm.local_rotations
    world = np.empty_like(local)
    for j, p in enumerate(skel.parents):
        world[:, j] = local[:, j] if p < 0 else world[:, p] @ local[:, j]
    for f in FEET:
        roles = nm.morphology.roles["legs"][f]
        R, M, W = (dm.joint(roles[r]) for r in ("root", "mid", "distal"))
        n = np.cross(W - R, M - R)
        n /= np.linalg.norm(n, axis=-1, keepdims=True)
        seen = np.einsum("fji,fj->fi", world[:, skel.index(roles["mid"])], n)  # in the bone's frame
        assert np.abs(seen - seen.mean(axis=0)).max() < 1e-9, f


def test_placement_delta_follows_the_frames():
    """Slicing every track (tracks()) slices the per-frame placement_delta too; tracks
    resampled without it (code that predates it) drop it with a warning, and the unmapped
    joints fall back to their rigid placement; a wrong joint count is an error."""
    from dataclasses import replace
    from mkmquad.errors import MkmquadWarning, ValidationError
    m, rig, contact = quadruped("dog", 30, 30.0, tail_wag=20.0)
    nm = encode(m, rig, supports_for(m, contact))
    sub = replace(nm, **{k: v[5:20] for k, v in nm.tracks().items()},
                  supports=supports_for(m.frames(5, 20), contact[5:20]))
    pos, skel = decode(sub)
    assert np.abs(pos[:, skel.index("Tail1")] - m.joint("Tail1")[5:20]).max() < 1e-12
    fixed = {k: v[5:20] for k, v in nm.tracks().items() if k != "placement_delta"}
    with pytest.warns(MkmquadWarning, match="placement_delta has 30 frames, the other tracks 15: dropped"):
        old = replace(nm, **fixed, supports=sub.supports)
    assert old.placement_delta is None
    with pytest.raises(ValidationError, match="placement_delta: expected shape"):
        replace(nm, placement_delta=nm.placement_delta[:, 1:])
