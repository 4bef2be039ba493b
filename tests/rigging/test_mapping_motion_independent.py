"""The same rig maps the same way whatever its motion (issue 11: "BVH and FBX of one rig map
identically"; the in-place variant of horse_amble_nophalanx mapped its fore legs clavicle ->
upperarm -> lowerarm -> hand).

Truth is the generator's own role table (``SynthResult.truth["rig"]``): every sample's
generator call is rerun without noise, and the travelling clip, its in-place variant (root
travel removed, the stance feet sweeping back as on a treadmill), one stride of it in place
the clip turned to travel along X, and the clip and its stride with the root pinned at
every frame (``artefacts.pinned_root``) must all map to that table; so must the clip moved
by a random translation at every frame.  On the shared Labrador captures (skipped when
absent) each clip, its in-place and its root-pinned variant map alike.
"""

from __future__ import annotations

import json
import pathlib

import numpy as np
import pytest

from mkmquad.rigging import map_quadruped
from mkmquad.synth import artefacts as A
from mkmquad.synth import synthesize
from tests.samples_moving import moving_samples

ROOT = pathlib.Path(__file__).resolve().parents[2]
SAMPLES = ROOT / "sample_motions"
REAL = ROOT.parent / "shared" / "data" / "real" / "labrador"
LABRADOR_MAP = ROOT / "tests" / "data" / "rigs" / "labrador_real.toml"


def _synth(exp):
    gp = exp.get("gait_parameters", {})
    length = {"strides": gp["strides"]} if gp.get("strides") else {"duration": exp["duration"]}
    return synthesize(exp["animal"], exp["gait"], fps=float(exp["fps"]), names=exp["names"],
                      phalanx=bool(exp["phalanx"]), seed=int(exp.get("seed") or 0), **length)


def _variants(res):
    m, contact = res.motion, np.asarray(res.contact, bool)
    rig = map_quadruped(m.skeleton, m.positions)
    td = np.flatnonzero(np.diff(contact[:, 2].astype(int)) == 1) + 1
    per = int(np.median(np.diff(td)))
    cycle, _ = A.single_cycle(m, contact, per, start=per // 3)
    return {"travelling": m, "in place": A.in_place(m, rig)[0],
            "single cycle in place": A.in_place(cycle, rig)[0], "along x": A.along_x(m),
            "root pinned": A.pinned_root(m, rig)[0], "single cycle pinned": A.pinned_root(cycle, rig)[0]}


@pytest.mark.parametrize("name", moving_samples(turning=False))
def test_every_variant_maps_to_the_generators_roles(name):
    exp = json.loads((SAMPLES / f"{name}.expected.json").read_text())
    res = _synth(exp)
    truth = res.truth["rig"]
    for kind, m in _variants(res).items():
        got = map_quadruped(m.skeleton, m.positions).to_dict()
        assert got["legs"] == truth["legs"], (kind, got["legs"])
        assert got["spine"] == truth["spine"], (kind, got["spine"])


@pytest.mark.parametrize("name", moving_samples(turning=False))
def test_capture_artefacts_do_not_change_the_roles(name):
    """Every capture artefact at once (per-foot contact offsets, paw roll, soft tissue and
    noise, a tilted floor: ``synth.artefacts.all_together``), three seeds, travelling and in
    place: the generator's roles.  Soft-tissue noise made real toe tips read as nubs (the
    leaf seemed to move 1.5-1.6 times as much as its parent over the parent's stillest
    frames, chosen by the parent's own noisy steps)."""
    exp = json.loads((SAMPLES / f"{name}.expected.json").read_text())
    res = _synth(exp)
    truth = res.truth["rig"]
    m, contact = res.motion, np.asarray(res.contact, bool)
    rig = map_quadruped(m.skeleton, m.positions)
    for seed in (0, 1, 2):
        noisy, _ = A.all_together(m, rig, contact, seed=seed)
        variants = {"travelling": noisy}
        if not float(exp.get("turn") or 0.0):
            variants["in place"] = A.in_place(noisy, rig)[0]
        for kind, v in variants.items():
            got = map_quadruped(v.skeleton, v.positions).to_dict()
            assert got["legs"] == truth["legs"], (seed, kind, got["legs"])
            assert got["spine"] == truth["spine"], (seed, kind, got["spine"])


def _roles(rig):
    d = rig.to_dict()
    return d["spine"], d["legs"]


REAL_FILES = sorted(REAL.glob("*.bvh")) if REAL.is_dir() else []


@pytest.mark.parametrize("name", moving_samples(turning=False)[::3])
def test_any_translation_per_frame_maps_alike(name):
    """Every joint moved by the same random walk, a different translation at every frame
    (steps of 0.3 leg lengths, larger than any foot's): the ground's motion is read from
    the joints relative to each other, so the mapping does not change."""
    exp = json.loads((SAMPLES / f"{name}.expected.json").read_text())
    m = _synth(exp).motion
    rig = map_quadruped(m.skeleton, m.positions)
    chain = m.positions[:, list(rig.leg_chain("LF"))]
    leg = float(np.linalg.norm(np.diff(chain, axis=1), axis=-1).sum(axis=1).mean())
    walk = np.cumsum(np.random.default_rng(7).normal(0.0, 0.3 * leg, (m.n_frames, 3)), axis=0)
    walk[:, 1] = 0.0
    moved = m.positions + walk[:, None, :]
    assert _roles(map_quadruped(m.skeleton, moved)) == _roles(rig)


def _real_variants(m, rig):
    """The pelvis' mean horizontal travel removed (a treadmill: the ground moves back at a
    constant velocity), and its horizontal position removed at every frame (the root
    pinned: the ground moves at minus the pelvis' velocity)."""
    from mkmquad.core.motion import Motion
    pelvis = m.positions[:, m.skeleton.index(rig.spine["pelvis"])]
    t = np.arange(m.n_frames) / m.fps
    travel = (pelvis[-1] - pelvis[0]) / t[-1] * t[:, None] * np.array([1.0, 0.0, 1.0])
    return {"in place": Motion(m.skeleton, m.fps, m.positions - travel[:, None, :]),
            "root pinned": A.pinned_root(m, rig)[0]}


def _real(path):
    from mkmquad.formats import load_motion
    from mkmquad.rigging import load_role_map
    m = load_motion(path)
    rig = map_quadruped(m.skeleton, m.positions)
    assert _roles(rig) == _roles(map_quadruped(m.skeleton, m.positions, load_role_map(LABRADOR_MAP)))
    return m, rig


@pytest.mark.skipif(not REAL_FILES, reason=f"no real captures at {REAL}")
@pytest.mark.parametrize("path", REAL_FILES, ids=lambda p: p.stem)
def test_real_clips_map_alike_with_the_root_travel_removed(path):
    """The pelvis' mean horizontal travel removed (a treadmill: the ground moves back at a
    constant velocity), as ``mkmquad.synth.artefacts.in_place`` does; the travelling clip
    maps as docs/rig.md argues (``tests/data/rigs/labrador_real.toml``)."""
    m, rig = _real(path)
    v = _real_variants(m, rig)["in place"]
    assert _roles(map_quadruped(v.skeleton, v.positions)) == _roles(rig)


@pytest.mark.skipif(not REAL_FILES, reason=f"no real captures at {REAL}")
@pytest.mark.parametrize("path", REAL_FILES, ids=lambda p: p.stem)
def test_real_clips_map_alike_with_the_root_pinned(path):
    """The pelvis' horizontal position removed at every frame (``artefacts.pinned_root``):
    the ground moves under the body at minus the pelvis' velocity, which changes within every
    stride and from the walk to the run."""
    m, rig = _real(path)
    v = _real_variants(m, rig)["root pinned"]
    assert _roles(map_quadruped(v.skeleton, v.positions)) == _roles(rig)
