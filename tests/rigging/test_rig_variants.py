"""Production-style rigs (mkmquad.synth.rig_variants): mapped right, encoded, decoded onto.

Truth comes from the generator: a variant only renames and re-parents the synth skeleton's
joints and adds joints that carry no role, so every role's joint is known.
"""

from __future__ import annotations

import numpy as np
import pytest

from mkmquad.core.vocabulary import FEET
from mkmquad.rigging import map_quadruped
from mkmquad.synth.generate import synthesize
from mkmquad.synth.rig_variants import biped_variant

ANIMALS = (("dog", "walk"), ("horse", "trot"), ("bear", "walk"), ("cat", "trot"))


@pytest.fixture(scope="module")
def synth():
    cache = {}

    def get(animal, gait):
        if (animal, gait) not in cache:
            cache[animal, gait] = synthesize(animal, gait, strides=3)
        return cache[animal, gait]
    return get


def wrong_roles(rig, truth):
    got = rig.to_dict()
    bad = {f"spine.{k}": (got["spine"].get(k), v) for k, v in truth["spine"].items() if got["spine"].get(k) != v}
    for f in FEET:
        for k, v in truth["legs"][f].items():
            if got["legs"][f].get(k) != v:
                bad[f"{f}.{k}"] = (got["legs"][f].get(k), v)
        extra = set(got["legs"][f]) - set(truth["legs"][f])
        bad.update({f"{f}.{k}": (got["legs"][f][k], None) for k in extra})
    return bad


@pytest.mark.parametrize("nubs", ["down", "up", "side", "along", None])
@pytest.mark.parametrize("style", ["labrador", "biped"])
@pytest.mark.parametrize("animal,gait", ANIMALS)
def test_variants_map_to_their_truth(synth, animal, gait, style, nubs):
    v = biped_variant(synth(animal, gait), style=style, nubs=nubs)
    rig = map_quadruped(v.motion.skeleton, v.motion.positions)
    assert wrong_roles(rig, v.rig) == {}


def test_nubs_pointing_differently_per_foot_map_alike_on_both_sides(synth):
    """One foot's nub points into the floor, its pair's along the toe: both sides drop it."""
    v = biped_variant(synth("dog", "walk"), nubs={"LF": "down", "RF": "along", "LH": "side", "RH": "up"})
    rig = map_quadruped(v.motion.skeleton, v.motion.positions)
    assert wrong_roles(rig, v.rig) == {}


def test_rest_pose_alone_maps_the_same(synth):
    """Without motion (the skeleton's rest offsets = frame 0), lengths and directions decide."""
    v = biped_variant(synth("dog", "trot"), nubs="up")
    rig = map_quadruped(v.motion.skeleton)
    assert wrong_roles(rig, v.rig) == {}


def test_bust_on_neck_is_one_joint_below_the_neck(synth):
    v = biped_variant(synth("dog", "walk"), style="biped")
    sk = v.motion.skeleton
    neck = sk.index(v.rig["spine"]["neck"])
    assert int(sk.parents[sk.index("Bip01 L Clavicle")]) == neck     # Biped: the clavicles on the neck
    rig = map_quadruped(sk, v.motion.positions)
    assert rig.spine["bust"] == v.rig["spine"]["bust"] and rig.spine["neck"] == v.rig["spine"]["neck"]
    assert any("one joint below" in n for n in rig.notes)


def test_bust_on_neck_encodes_and_decodes_exactly(synth):
    """The encode crash of the issue (x must be strictly increasing) is gone; on the source the
    mapped joints come back exactly."""
    from mkmquad.normalized import decode, encode
    from tests.normalized.quadruped import supports_for
    r = synth("dog", "walk")
    v = biped_variant(r, style="biped")
    rig = map_quadruped(v.motion.skeleton, v.motion.positions)
    nm = encode(v.motion, rig, supports_for(v.motion, r.contact))
    pos, skel = decode(nm)
    for name in list(rig.spine.values()) + [n for f in FEET for n in rig.legs[f].values()]:
        j = v.motion.skeleton.index(name)
        assert np.abs(pos[:, skel.index(name)] - v.motion.positions[:, j]).max() < 1e-9, name


def test_same_joint_for_bust_and_neck_is_refused_clearly(synth, tmp_path, run_cli):
    from mkmquad.formats import save_motion
    v = biped_variant(synth("dog", "walk"), style="labrador")
    path = tmp_path / "lab.bvh"
    save_motion(v.motion, path, precision=9)
    toml = tmp_path / "map.toml"
    toml.write_text('[spine]\nbust = "b__Neck"\nneck = "b__Neck"\n')
    r = run_cli("encode", path, "--map", toml, "-o", tmp_path / "x.s4d")
    assert r.exit_code == 1 and "internal error" not in r.stderr
    assert "bust -> neck" in r.stderr and "--map" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_unmapped_joints_follow_their_own_ancestors(synth):
    """An elephant-like trunk hangs from the head down to the fore feet: its tip is placed
    from the head chain, never from the fore leg it is nearest to."""
    from mkmquad.core.motion import Motion
    from mkmquad.core.skeleton import Skeleton
    from mkmquad.normalized import encode
    from tests.normalized.quadruped import supports_for
    r = synth("dog", "walk")
    m = r.motion
    names = list(m.names)
    head = names.index(r.truth["rig"]["spine"]["head"])
    lf = names.index(r.truth["rig"]["legs"]["LF"]["extremity"])
    # trunk: three joints from the head to 3 cm in front of the LF toe tip
    a, b = m.positions[:, head], m.positions[:, lf] + np.array([0.0, 0.03, 0.03])
    pts = [a + (b - a) * t for t in (1 / 3, 2 / 3, 1.0)]
    pos = np.concatenate([m.positions, np.stack(pts, axis=1)], axis=1)
    parents = list(m.skeleton.parents) + [head, len(names), len(names) + 1]
    names += ["Trunk1", "Trunk2", "TrunkTip"]
    p0 = pos[0]
    par = np.asarray(parents)
    off = np.where((par >= 0)[:, None], p0 - p0[np.maximum(par, 0)], p0)
    mm = Motion(Skeleton(tuple(names), par, off), m.fps, pos)
    rig = map_quadruped(mm.skeleton, mm.positions)
    nm = encode(mm, rig, supports_for(mm, r.contact))
    pl = nm.morphology.placement
    for j in ("Trunk1", "Trunk2", "TrunkTip"):
        anchor = pl.anchor[pl.joints.index(j)]
        assert anchor.startswith("spine/"), (j, anchor)


@pytest.mark.parametrize("style", ["labrador", "biped"])
def test_twist_joints_inside_the_leg_chains(synth, style):
    v = biped_variant(synth("dog", "trot"), style=style, twist_in_chain=True)
    assert any(n.endswith("Twist") for n in v.added)
    rig = map_quadruped(v.motion.skeleton, v.motion.positions)
    assert wrong_roles(rig, v.rig) == {}


@pytest.mark.parametrize("style", ["labrador", "biped"])
def test_tracks_of_a_biped_style_rig_encode(synth, style):
    """Joint tracks (no hierarchy) of a rig whose clavicles sit by the neck: bust and neck
    are different joints, and encoding works (the crash of the issue)."""
    from mkmquad.normalized import encode
    from tests.normalized.quadruped import as_tracks, supports_for
    r = synth("dog", "walk")
    v = biped_variant(r, style=style)
    t = as_tracks(v.motion)
    rig = map_quadruped(t.skeleton, t.positions)
    assert rig.spine["bust"] != rig.spine["neck"]
    assert rig.to_dict()["legs"] == {f: v.rig["legs"][f] for f in FEET}
    encode(t, rig, supports_for(t, r.contact))
