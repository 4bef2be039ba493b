"""The shared Labrador captures (3ds Max Biped-based rig, 61 joints + 15 End Sites): mapped
right, encoded, decoded onto a dog twice the size.

No labels exist for these files, so the tests assert what the motion itself proves:
consecutive roles of a leg are joined by rigid bones (a skipped joint, such as the
HorseLink segment ``b_LeftLeg1``, makes a "segment" that changes length); the extremity is
the lowest joint of its leg while the paw is still and is never far under the other feet;
the tail leaves the pelvis on the midline; every clip of the same rig maps the same way.
Skipped, saying so, when the shared real captures (``shared/data/real/labrador`` beside the
repository) are absent.  Never copied here.
"""

from __future__ import annotations

import pathlib

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
REAL = ROOT.parent / "shared" / "data" / "real" / "labrador"
FILES = sorted(REAL.glob("*.bvh")) if REAL.is_dir() else []
pytestmark = pytest.mark.skipif(not FILES, reason=f"no real captures at {REAL} (the shared real captures are not here)")
FEET = ("LF", "RF", "LH", "RH")

#: the mapping argued in docs/rig.md ("The Labrador rig"): the same for every clip
EXPECTED = {
    "spine": {"pelvis": "b_Hips", "bust": "b_Spine3", "neck": "b__Neck", "head": "b_Head", "tail_tip": "b_Tail009"},
    "legs": {"LF": {"shoulder": "b_LeftArm", "elbow": "b_LeftForeArm", "wrist": "b_LeftHand",
                    "extremity": "b__LeftFinger"},
             "RF": {"shoulder": "b_RightArm", "elbow": "b_RightForeArm", "wrist": "b_RightHand",
                    "extremity": "b_RightFinger"},
             "LH": {"hip": "b_LeftLegUpper", "knee": "b_LeftLeg", "ankle": "b_LeftLeg1", "phalanx": "b_LeftAnkle",
                    "extremity": "b_LeftToe"},
             "RH": {"hip": "b_RightLegUpper", "knee": "b_RightLeg", "ankle": "b_RightLeg1",
                    "phalanx": "b_RightAnkle", "extremity": "b_RightToe"}}}


@pytest.fixture(scope="module")
def clips():
    from mkmquad.rigging import map_quadruped
    from mkmquad.formats import load_motion
    out = {}
    for path in FILES:
        m = load_motion(path)
        out[path.stem] = (m, map_quadruped(m.skeleton, m.positions))
    return out


def test_every_clip_maps_the_same_documented_roles(clips):
    for name, (_, rig) in clips.items():
        got = rig.to_dict()
        assert got["spine"] == EXPECTED["spine"], name
        assert got["legs"] == EXPECTED["legs"], name


def test_leg_roles_are_joined_by_rigid_bones(clips):
    for name, (m, rig) in clips.items():
        for foot in FEET:
            chain = rig.leg_chain(foot)
            d = np.linalg.norm(np.diff(m.positions[:, chain], axis=1), axis=-1)
            leg = d.mean(axis=0).sum()
            assert d.std(axis=0).max() < 1e-6 * leg, (name, foot, d.std(axis=0))


def test_extremities_support_the_paw(clips):
    """While the paw's extremity is stillest (its 30 % slowest low frames), it is the lowest
    joint of its leg (the rejected nubs are not: they point up or reach under the floor)."""
    for name, (m, rig) in clips.items():
        for foot in FEET:
            chain = rig.leg_chain(foot)
            E = m.positions[:, chain[-1]]
            step = np.linalg.norm(np.diff(E, axis=0), axis=-1)
            low = np.flatnonzero(E[1:, 1] <= np.median(E[1:, 1]))
            still = 1 + low[np.argsort(step[low])[: max(1, int(0.3 * len(step)))]]
            heights = m.positions[still][:, chain, 1]
            assert np.median(np.argmin(heights, axis=1) == len(chain) - 1) == 1, (name, foot)


def test_the_tail_leaves_the_pelvis_on_the_midline(clips):
    for name, (m, rig) in clips.items():
        sk = m.skeleton
        tip = sk.index(rig.spine["tail_tip"])
        chain = sk.chain(tip)
        base = chain[chain.index(sk.index(rig.spine["pelvis"])) + 1]
        hips = m.positions[:, [sk.index(rig.legs["LH"]["root"]), sk.index(rig.legs["RH"]["root"])]]
        mid = hips.mean(axis=1)
        across = hips[:, 0] - hips[:, 1]
        width = np.linalg.norm(across, axis=-1)
        off = np.abs(np.einsum("fi,fi->f", m.positions[:, base] - mid, across)) / width
        assert np.median(off) < 0.25 * np.median(width), name


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.stem)
def test_decode_onto_a_labrador_twice_the_size(clips, path):
    from mkmquad.analysis.supports import detect
    from mkmquad.core.motion import Motion
    from mkmquad.core.skeleton import Skeleton
    from mkmquad.normalized import decode, encode, morphology_from_motion
    m, rig = clips[path.stem]
    sup = detect(m, rig)
    nm = encode(m, rig, sup)
    idle = clips.get("dog_idle_002", (m, rig))[0].frames(0, 60)
    big = Motion(Skeleton(idle.names, idle.skeleton.parents, idle.skeleton.offsets * 2), idle.fps,
                 idle.positions * 2)
    morph = morphology_from_motion(big, rig)
    pos, skel, report = decode(nm, morph, return_report=True)
    assert skel.names == big.names and list(skel.parents) == list(big.skeleton.parents)
    par = np.asarray(skel.parents)
    kids = np.flatnonzero(par >= 0)
    rest = np.median(np.linalg.norm(big.positions[:, kids] - big.positions[:, par[kids]], axis=-1), axis=0)
    bones = np.linalg.norm(pos[:, kids] - pos[:, par[kids]], axis=-1)
    assert np.abs(bones - rest).max() < 1e-9 * morph.leg_length
    from mkmquad.analysis.slides import still_contact
    from mkmquad.core.contact import phases_from_mask
    g = nm.ground_height
    still = still_contact(nm.supports)
    for k, foot in enumerate(FEET):
        E = pos[:, skel.index(rig.legs[foot]["extremity"])]
        # a still support pinned; a sliding one (a skidding paw) keeps its captured path
        for s, e in phases_from_mask(still[:, k]):
            assert np.linalg.norm(E[s:e] - E[s], axis=-1).max() < 1e-3, (foot, s, e)
        for s, e in nm.supports.phases(foot):
            assert E[s:e, 1].min() >= g - 1e-12, (foot, s, e)


def test_the_labrador_is_not_a_biped(clips):
    from mkmquad.rigging.posture import posture
    for name, (m, rig) in clips.items():
        body = posture(m, rig)
        assert not body["biped"], (name, body)


def test_joint_tracks_of_the_labrador_map_its_legs_alike(clips, tmp_path):
    """The same clip as joint tracks (no hierarchy: names and geometry only): the same legs
    (HorseLink hock, no nubs as toe tips), and it encodes."""
    from mkmquad.rigging import map_quadruped
    from mkmquad.formats import load_motion, save_motion
    from mkmquad.normalized import encode
    m, rig = clips["dog_quad_walkrun_007"] if "dog_quad_walkrun_007" in clips else next(iter(clips.values()))
    save_motion(m, tmp_path / "tracks.csv")
    t = load_motion(tmp_path / "tracks.csv")
    flat = map_quadruped(t.skeleton, t.positions)
    assert flat.legs == rig.legs
    encode(t, flat)
