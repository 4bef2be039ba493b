"""Decoding onto another morphology: exact target segment lengths, feet kept on footprints.

Cases of the issue: a dog at 0.5x and 2x, a horse motion on a bear skeleton, and a change
of leg ratio (a dog on a dog with 30 % longer fore legs).  Motions are synth gaits (their
feet are truly planted, with exact support phases).
"""

from __future__ import annotations

import numpy as np
import pytest

from mkmquad.core.vocabulary import FEET
from mkmquad.normalized import decode, encode, morphology_from_motion
from mkmquad.core.vocabulary import LEG_ROLES

LENGTH_TOL = 1e-6   # metres; reached: ~1e-15
SLIDE_TOL = 1e-3    # metres; reached: 0 (the pinned extremity is the footprint itself)


def leg_segment_errors(positions, skel, morph):
    """Max |decoded segment length - target length| per foot (metres)."""
    out = {}
    for i, foot in enumerate(FEET):
        roles = morph.roles["legs"][foot]
        chain = [skel.index(roles[r]) for r in LEG_ROLES if r in roles]
        lengths = np.linalg.norm(np.diff(positions[:, chain], axis=1), axis=-1)
        out[foot] = float(np.abs(lengths - morph.segment_lengths[i, :len(chain) - 1]).max())
    return out


def slides(positions, skel, morph, supports):
    """Max displacement of each extremity within any of its support phases (metres)."""
    out = {}
    for foot in FEET:
        E = positions[:, skel.index(morph.roles["legs"][foot]["extremity"])]
        worst = 0.0
        for s, e in supports.phases(foot):
            worst = max(worst, float(np.linalg.norm(E[s:e] - E[s], axis=-1).max()))
        out[foot] = worst
    return out


def retarget(nm, morph):
    pos, skel, report = decode(nm, morph, return_report=True)
    assert np.all(np.isfinite(pos))
    seg = leg_segment_errors(pos, skel, morph)
    slide = slides(pos, skel, morph, nm.supports)
    assert max(seg.values()) < LENGTH_TOL, seg
    assert max(slide.values()) < SLIDE_TOL, slide
    assert sum(report["unreachable_frames"].values()) == 0, report
    return pos, skel, report


def _synth_nm(synth_motion, animal, gait, **kw):
    m, rig, sup = synth_motion(animal, gait, **kw)
    return encode(m, rig, sup), m


@pytest.mark.parametrize("k", [0.5, 2.0])
def test_dog_scaled(synth_motion, k):
    nm, m = _synth_nm(synth_motion, "dog", "trot")
    morph = nm.morphology.scaled(k)
    pos, skel, report = retarget(nm, morph)
    # A uniformly scaled animal needs no lowering: its footprints are the scaled ones.
    assert report["lowering"]["bust"] < 1e-9 and report["lowering"]["pelvis"] < 1e-9
    src, _ = decode(nm)
    assert np.allclose(pos[:, 1:] - pos[:, :1], k * (src[:, 1:] - src[:, :1]), atol=1e-9 * k)


def test_horse_motion_on_a_bear(synth_motion):
    nm, _ = _synth_nm(synth_motion, "horse", "walk")
    bm, brig, _ = synth_motion("bear", "stand", strides=1)
    bear = morphology_from_motion(bm, brig)
    pos, skel, report = retarget(nm, bear)
    assert skel.names == bm.skeleton.names
    # the bear's own segment lengths, as its file has them
    for i, foot in enumerate(FEET):
        chain = brig.leg_chain(foot)
        true = np.linalg.norm(np.diff(bm.positions[0, chain], axis=0), axis=-1)
        assert np.allclose(bear.segment_lengths[i, :len(true)], true, atol=1e-9)


def test_longer_fore_legs(synth_motion):
    nm, _ = _synth_nm(synth_motion, "dog", "trot")
    tm, trig, _ = synth_motion("dog", "stand", strides=1,
                               overrides=(("fore_humerus", 0.17 * 1.3), ("fore_radius", 0.18 * 1.3)))
    target = morphology_from_motion(tm, trig)
    assert target.segment_lengths[0, 0] == pytest.approx(0.221) and target.segment_lengths[2, 0] == pytest.approx(0.21)
    retarget(nm, target)


def test_unreachable_footprints_lower_bust_and_pelvis():
    """Feet that slide in the source (the procedural dog's are not planted): pinned on the
    mean footprint, the stance legs cannot reach its ends without lowering the bust and
    pelvis (hBust = min(h1, h2, h5), hRoot = min(h3, h4, h6)); the feet then stay put."""
    from tests.normalized.quadruped import quadruped, supports_for
    m, rig, contact = quadruped("dog", 180, 60.0)
    nm = encode(m, rig, supports_for(m, contact))
    pos, skel, report = retarget(nm, nm.morphology.scaled(1.0))
    assert report["lowering"]["bust"] > 0.01 and report["lowering"]["pelvis"] > 0.01
    free, _ = decode(nm)
    pelvis = skel.index("Hips")
    assert np.all(pos[:, pelvis, 1] <= free[:, pelvis, 1] + 1e-12)


def test_swing_feet_stay_above_ground_with_other_leg_ratios(synth_motion):
    nm, _ = _synth_nm(synth_motion, "dog", "trot")
    for k in (0.7, 1.3):
        tm, trig, _ = synth_motion("dog", "stand", strides=1,
                                   overrides=(("fore_humerus", 0.17 * k), ("fore_radius", 0.18 * k)))
        target = morphology_from_motion(tm, trig)
        pos, skel, report = retarget(nm, target)
        feet = [skel.index(target.roles["legs"][f]["extremity"]) for f in FEET]
        assert pos[:, feet, 1].min() > -1e-3, (k, pos[:, feet, 1].min())


def test_constraints_can_be_switched_off(synth_motion):
    nm, _ = _synth_nm(synth_motion, "dog", "trot")
    morph = nm.morphology.scaled(1.5)
    pos, skel, report = decode(nm, morph, constraints=False, return_report=True)
    assert report["constraints"] is False
    assert max(leg_segment_errors(pos, skel, morph).values()) < LENGTH_TOL


def test_retarget_between_phalanx_and_no_phalanx(synth_motion):
    """Source legs with a phalanx joint onto legs without, and back."""
    nm, _ = _synth_nm(synth_motion, "dog", "trot")
    tm, trig, _ = synth_motion("dog", "stand", strides=1, phalanx=False)
    plain = morphology_from_motion(tm, trig)
    assert not plain.has_phalanx.any()
    retarget(nm, plain)
    nm2, _ = _synth_nm(synth_motion, "dog", "trot", phalanx=False)
    dm, drig, _ = synth_motion("dog", "stand", strides=1)
    retarget(nm2, morphology_from_motion(dm, drig))


def test_unmapped_joint_tracks_follow_the_target():
    """The per-frame placement_delta of the unmapped joints scales with the target: a
    wagging two-bone tail keeps its wag on a 2x animal (exactly 2x the source, constraints
    off); a target that places the joint otherwise gets the rigid placement."""
    from dataclasses import replace
    from mkmquad.normalized.decode import placement_deltas
    from tests.normalized.quadruped import quadruped, supports_for
    m, rig, contact = quadruped("dog", 120, 60.0, tail_wag=30.0)
    nm = encode(m, rig, supports_for(m, contact))
    src, skel = decode(nm)
    big = nm.morphology.scaled(2.0)
    pos, _ = decode(nm, big, constraints=False)
    t = skel.index("Tail1")
    assert np.abs((pos - pos[:, :1]) - 2.0 * (src - src[:, :1])).max() < 1e-12
    assert np.abs(pos[:, t] - 2.0 * src[:, t]).max() < 1e-12
    # the same joint placed another way on the target: no track, its rigid placement
    pl = nm.morphology.placement
    k = pl.joints.index("Tail1")
    other = replace(big, placement=replace(pl, anchor=pl.anchor[:k] + ("spine/tail_tip",) + pl.anchor[k + 1:],
                                           kind=pl.kind[:k] + ("joint",) + pl.kind[k + 1:],
                                           target=pl.target[:k] + ("",) + pl.target[k + 1:],
                                           keep_lengths=np.zeros(len(pl), bool)))
    assert "Tail1" not in placement_deltas(nm, other) and "Tail" in placement_deltas(nm, other)
    pos2, _ = decode(nm, other, constraints=False)
    assert np.abs(pos2[:, t] - pos[:, t]).max() > 0.01
    # and with the constraints the usual guarantees hold (leg lengths, no slide)
    retarget(nm, big)
