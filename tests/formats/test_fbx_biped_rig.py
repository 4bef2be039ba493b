"""BVH and FBX of one production-style rig map identically (issue 11, item 6).

``tests/data/fbx/biped_dog_trot_cm_yup.bvh`` is a synth dog on a 3ds Max Biped-style rig
(``make_biped_rig_bvh.py``: clavicles on the neck, HorseLink hind legs named after the calf,
nubs into the floor, armour, twist, footsteps, a second tail chain); the ``.fbx`` beside it
is Blender's export.  Blender gives the zero-length End Sites below the nubs a length (its
leaf bones), so the FBX chains end one joint later: both must still map to the rig's truth.
``biped_dog_trot_inplace_cm_yup.bvh`` / ``.fbx`` are the same clip in place (the pelvis' mean
travel removed, as game clips come) and its Blender export: they map exactly as the
travelling pair.
"""

from __future__ import annotations

import pathlib

import pytest

pytest.importorskip("ufbx", reason="FBX support needs the ufbx package (mkmquad[fbx])")

FBX_DIR = pathlib.Path(__file__).resolve().parents[1] / "data" / "fbx"
STEM = "biped_dog_trot_cm_yup"


def _rig(path):
    from mkmquad.rigging import map_quadruped
    from mkmquad.formats import load_motion
    m = load_motion(path)
    return map_quadruped(m.skeleton, m.positions).to_dict()


def _truth():
    from mkmquad.synth.generate import synthesize
    from mkmquad.synth.rig_variants import biped_variant
    return biped_variant(synthesize("dog", "trot", fps=30.0, duration=16 / 30.0), style="labrador",
                         nubs="down").rig


@pytest.mark.parametrize("stem", [STEM, "biped_dog_trot_inplace_cm_yup"])
def test_bvh_and_fbx_map_to_the_rigs_truth(stem):
    truth = _truth()
    for ext in ("bvh", "fbx"):
        rig = _rig(FBX_DIR / f"{stem}.{ext}")
        assert rig["spine"] == truth["spine"], ext
        assert rig["legs"] == truth["legs"], ext


def test_the_in_place_files_are_the_travelling_clip_in_place():
    """The fixture is what it claims: the same joints, the pelvis still on average, and the
    travelling clip's positions minus one constant velocity (to the BVH's 5 decimals)."""
    import numpy as np
    from mkmquad.formats import load_motion
    for ext in ("bvh", "fbx"):
        a = load_motion(FBX_DIR / f"{STEM}.{ext}")
        b = load_motion(FBX_DIR / f"biped_dog_trot_inplace_cm_yup.{ext}")
        assert a.skeleton.names == b.skeleton.names, ext
        shift = a.positions - b.positions                       # (F, J, 3): v t, the same for all joints
        assert np.abs(shift - shift[:, :1]).max() < 1e-6, ext
        t = np.arange(a.n_frames)
        v = np.polyfit(t, shift[:, 0], 1)[0]
        assert np.abs(shift[:, 0] - np.outer(t, v) - shift[0, 0]).max() < 1e-6, ext
        p = b.positions[:, b.skeleton.index("b_Hips")]
        assert np.linalg.norm((p[-1] - p[0])[[0, 2]]) < 1e-6, ext


def test_existing_fbx_exports_map_like_their_bvh():
    for stem in ("quad_trot_cm_yup", "quad_trot_m_zup", "sample_dog_walk", "sample_bear_walk", "sample_horse_trot"):
        a, b = _rig(FBX_DIR / f"{stem}.bvh"), _rig(FBX_DIR / f"{stem}.fbx")
        assert (a["spine"], a["legs"]) == (b["spine"], b["legs"]), stem
