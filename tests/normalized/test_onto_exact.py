"""``decode --onto`` writes the target's skeleton exactly: its joints (names, hierarchy, no
new end joints), every bone at the target's length (legs, spine, links, head, tail, and the
joints no role maps), stance feet still and never under the ground.

Sources and targets are synth gaits (exact supports) on different rigs: the plain synth
skeleton and 3ds Max Biped-style variants (clavicles on the neck, HorseLink hind legs,
nubs, armour, twist and footstep joints, a second tail chain), scaled; and the shared real
Labrador captures (skipped when absent) in place and with the root pinned, onto the
Labrador rig twice the size in place.
"""

from __future__ import annotations

import pathlib

import numpy as np
import pytest

from mkmquad.analysis.slides import still_contact
from mkmquad.core.contact import phases_from_mask
from mkmquad.core.motion import Motion
from mkmquad.core.vocabulary import FEET
from mkmquad.rigging import map_quadruped
from mkmquad.core.skeleton import Skeleton
from mkmquad.normalized import decode, encode, morphology_from_motion
from tests.normalized.quadruped import supports_for
from mkmquad.synth.generate import synthesize
from mkmquad.synth.rig_variants import biped_variant

BONE_TOL = 1e-9    # x leg length
SLIDE_TOL = 1e-3   # metres


def scaled(m: Motion, k: float) -> Motion:
    sk = Skeleton(m.names, m.skeleton.parents, m.skeleton.offsets * k)
    return Motion(sk, m.fps, m.positions * k, None, None, dict(m.metadata), ())


def bone_errors(pos, skel):
    par = np.asarray(skel.parents)
    kids = np.flatnonzero(par >= 0)
    d = np.linalg.norm(pos[:, kids] - pos[:, par[kids]], axis=-1)
    err = np.abs(d - np.linalg.norm(skel.offsets[kids], axis=-1)).max(axis=0)
    return {skel.names[k]: float(e) for k, e in zip(kids, err)}


def check_onto(nm, target):
    rig = map_quadruped(target.skeleton, target.positions)
    morph = morphology_from_motion(target, rig)
    pos, skel, report = decode(nm, morph, return_report=True)
    assert skel.names == target.names and list(skel.parents) == list(target.skeleton.parents)
    errs = bone_errors(pos, skel)
    worst = max(errs, key=errs.get)
    assert errs[worst] < BONE_TOL * morph.leg_length, (worst, errs[worst])
    g = nm.ground_height
    still = still_contact(nm.supports)
    for i, foot in enumerate(FEET):
        E = pos[:, skel.index(rig.legs[foot]["extremity"])]
        # still supports pinned; a sliding support (a skidding paw) keeps its captured path
        for s, e in phases_from_mask(still[:, i]):
            assert np.linalg.norm(E[s:e] - E[s], axis=-1).max() < SLIDE_TOL, foot
        for s, e in nm.supports.phases(foot):
            assert E[s:e, 1].min() >= g - 1e-12, foot
    return pos, skel, report


@pytest.fixture(scope="module")
def walk():
    return synthesize("dog", "walk", strides=3, names="unreal")


@pytest.mark.parametrize("k", [0.5, 2.0])
@pytest.mark.parametrize("style", ["labrador", "biped"])
def test_plain_dog_onto_biped_style_dogs(walk, style, k):
    rig = map_quadruped(walk.motion.skeleton, walk.motion.positions)
    nm = encode(walk.motion, rig, supports_for(walk.motion, walk.contact))
    target = scaled(biped_variant(synthesize("dog", "trot", strides=1), style=style, nubs="down").motion, k)
    check_onto(nm, target)


@pytest.mark.parametrize("nubs", ["down", "side"])
def test_biped_style_dog_onto_a_plain_horse(walk, nubs):
    v = biped_variant(walk, nubs=nubs)
    rig = map_quadruped(v.motion.skeleton, v.motion.positions)
    nm = encode(v.motion, rig, supports_for(v.motion, walk.contact))
    check_onto(nm, synthesize("horse", "walk", strides=1).motion)


def test_biped_style_onto_itself_twice_the_size(walk):
    v = biped_variant(walk, style="biped", nubs="up")
    rig = map_quadruped(v.motion.skeleton, v.motion.positions)
    nm = encode(v.motion, rig, supports_for(v.motion, walk.contact))
    check_onto(nm, scaled(v.motion.frames(0, 10), 2.0))


def test_cli_onto_writes_exactly_the_target_joints(walk, tmp_path, run_cli):
    from mkmquad.formats import save_motion
    src = tmp_path / "src.bvh"
    save_motion(walk.motion, src, precision=9)
    target = tmp_path / "big.bvh"
    save_motion(scaled(biped_variant(synthesize("dog", "trot", strides=1), nubs="down").motion, 2.0), target,
                units="cm", precision=9)
    assert run_cli("encode", src, "-o", tmp_path / "w.s4d").exit_code == 0
    r = run_cli("decode", tmp_path / "w.s4d", "--onto", target, "-o", tmp_path / "out.bvh")
    assert r.exit_code == 0, r.stderr
    # In the file: bones at the target's lengths up to the written precision (9 decimals).
    _assert_written_onto(target, tmp_path / "out.bvh")


def test_onto_a_rig_with_twist_joints_in_its_legs(walk):
    rig = map_quadruped(walk.motion.skeleton, walk.motion.positions)
    nm = encode(walk.motion, rig, supports_for(walk.motion, walk.contact))
    target = biped_variant(synthesize("horse", "trot", strides=1), style="biped", twist_in_chain=True).motion
    check_onto(nm, target)


# --------------------------------------------------------------------------- real captures

REAL = pathlib.Path(__file__).resolve().parents[2].parent / "shared" / "data" / "real" / "labrador"
REAL_FILES = sorted(REAL.glob("*.bvh")) if REAL.is_dir() else []
needs_real = pytest.mark.skipif(not REAL_FILES, reason=f"no real captures at {REAL} (the shared Labrador "
                                                        "captures are not here)")


def _roles(rig):
    d = rig.to_dict()
    return d["spine"], d["legs"]


@pytest.fixture(scope="module")
def labrador_target():
    """The Labrador rig twice the size, in place: the idle clip's first 60 frames scaled by 2,
    the pelvis' mean travel removed; it must map as the clip that travels."""
    from mkmquad.formats import load_motion
    from mkmquad.synth import artefacts as A
    idle = next((f for f in REAL_FILES if "idle" in f.name), REAL_FILES[0])
    big = scaled(load_motion(idle).frames(0, 60), 2.0)
    target = A.in_place(big, map_quadruped(big.skeleton, big.positions))[0]
    assert _roles(map_quadruped(target.skeleton, target.positions)) == _roles(
        map_quadruped(big.skeleton, big.positions))
    return target


@needs_real
@pytest.mark.parametrize("kind", ["in place", "root pinned"])
@pytest.mark.parametrize("path", REAL_FILES, ids=lambda p: p.stem)
def test_labrador_variants_onto_a_labrador_twice_the_size_in_place(labrador_target, path, kind):
    """A real clip in place (its travel rebuilt from the belt, as ``encode --root-motion``
    does) or with its root pinned at every frame, encoded with the supports detected on it,
    decoded onto the in-place Labrador twice the size: exactly the target's joints and
    hierarchy, every bone at the target's length to 1e-9 leg length, stance feet still
    within 1 mm and never under the ground (``check_onto``)."""
    from mkmquad.analysis.cycles import with_root_motion
    from mkmquad.analysis.detection import DetectionSettings, detect_with
    from mkmquad.formats import load_motion
    from mkmquad.synth import artefacts as A
    m = load_motion(path)
    rig = map_quadruped(m.skeleton, m.positions)
    v = A.in_place(m, rig)[0] if kind == "in place" else A.pinned_root(m, rig)[0]
    assert _roles(map_quadruped(v.skeleton, v.positions)) == _roles(rig)
    sup, _ = detect_with(v, rig, DetectionSettings())
    if kind == "in place" and (sup.thresholds or {}).get("in_place"):
        v = with_root_motion(v, sup.thresholds["belt_velocity"])
        sup, _ = detect_with(v, rig, DetectionSettings())
    check_onto(encode(v, rig, sup), labrador_target)


@needs_real
def test_cli_onto_an_in_place_labrador_writes_exactly_its_joints(labrador_target, tmp_path, run_cli):
    """``encode --root-motion`` of a real clip in place, then ``decode --onto`` the in-place
    Labrador twice the size, through the files: the written BVH has the target's joints,
    hierarchy and End Sites, and its bones the target's lengths to the written precision."""
    from mkmquad.formats import load_motion, save_motion
    from mkmquad.synth import artefacts as A
    path = next((f for f in REAL_FILES if "walkrun_007" in f.name), REAL_FILES[0])
    m = load_motion(path)
    src, target = tmp_path / "in_place.bvh", tmp_path / "big_in_place.bvh"
    save_motion(A.in_place(m, map_quadruped(m.skeleton, m.positions))[0], src, units="cm", precision=6)
    save_motion(labrador_target, target, units="cm", precision=9)
    assert run_cli("encode", src, "--root-motion", "-o", tmp_path / "w.s4d").exit_code == 0
    r = run_cli("decode", tmp_path / "w.s4d", "--onto", target, "-o", tmp_path / "out.bvh")
    assert r.exit_code == 0, r.stderr
    _assert_written_onto(target, tmp_path / "out.bvh")


def _assert_written_onto(target, written):
    """The decoded file has exactly the target's joints and hierarchy, and its bones the
    target's lengths up to the written precision (the target is written with 9 decimals)."""
    from mkmquad.formats import load_motion
    t, out = load_motion(target), load_motion(written, units="m")
    assert out.names == t.names and list(out.skeleton.parents) == list(t.skeleton.parents)
    par = np.asarray(t.skeleton.parents)
    kids = np.flatnonzero(par >= 0)
    lt = np.median(np.linalg.norm(t.positions[:, kids] - t.positions[:, par[kids]], axis=-1), axis=0)
    lo = np.linalg.norm(out.positions[:, kids] - out.positions[:, par[kids]], axis=-1)
    assert np.abs(lo - lt).max() < 1e-6
