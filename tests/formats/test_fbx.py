"""FBX reader (mkmquad.formats.fbx): Blender exports against their BVH sources, ASCII 6.1
and 7.4, takes, frame rates, overrides, worker isolation and clean errors."""

from __future__ import annotations

import pathlib
import subprocess
import sys

import numpy as np
import pytest

from mkmquad.core.motion import build_motion
from mkmquad.errors import FormatError, MkmquadError
from mkmquad.formats import fbx, load_motion
from tests.data.fbx import make_chain_6100_ascii, make_quadruped_bvh

ufbx = pytest.importorskip("ufbx", reason="FBX support needs the ufbx package (mkmquad[fbx])")

FBX_DIR = pathlib.Path(__file__).resolve().parents[1] / "data" / "fbx"

#: FBX fixture -> (its BVH source, BVH units, BVH up, FBX unit name, FBX up)
BLENDER = {
    "quad_trot_cm_yup.fbx": ("quad_trot_cm_yup.bvh", "cm", "y", "cm", "y"),
    "quad_trot_m_zup.fbx": ("quad_trot_m_zup.bvh", "m", "z", "m", "z"),
    "quad_trot_cm_yup_ascii.fbx": ("quad_trot_cm_yup.bvh", "cm", "y", "cm", "y"),
    "sample_dog_walk.fbx": ("sample_dog_walk.bvh", "cm", "y", "cm", "y"),
    "sample_horse_trot.fbx": ("sample_horse_trot.bvh", "cm", "z", "m", "z"),
    "sample_bear_walk.fbx": ("sample_bear_walk.bvh", "m", "y", "m", "y"),
}


@pytest.fixture(scope="module")
def chain():
    return make_chain_6100_ascii


@pytest.fixture(scope="module")
def blender_reads():
    """Each Blender fixture read once (one worker process each)."""
    return {name: fbx.read(FBX_DIR / name) for name in BLENDER}


# --------------------------------------------------------------------------- Blender FBX = BVH

@pytest.mark.parametrize("name", sorted(BLENDER))
def test_blender_fbx_matches_its_bvh(name, blender_reads):
    bvh_name, units, up, _, _ = BLENDER[name]
    m = build_motion(blender_reads[name])
    ref = load_motion(FBX_DIR / bvh_name, units=units, up=up)
    # Same joints (End Sites <-> Blender's <bone>_end leaf bones), same frames, same rate.
    assert sorted(m.names) == sorted(ref.names)
    assert m.n_frames == ref.n_frames
    assert m.fps == pytest.approx(ref.fps, rel=1e-6)
    idx = [ref.skeleton.index(n) for n in m.names]
    err = np.abs(m.positions - ref.positions[:, idx]).max()
    assert err <= 1e-4 * ref.body_size()
    # Declared, not guessed: the file says its unit and axes.
    assert not m.metadata["units_guessed"] and not m.metadata["up_guessed"]


@pytest.mark.parametrize("name", sorted(BLENDER))
def test_blender_metadata_keeps_the_file_conventions(name, blender_reads):
    _, _, _, fbx_units, fbx_up = BLENDER[name]
    md = blender_reads[name].metadata
    assert md["fbx_units"] == fbx_units
    assert md["fbx_up"] == fbx_up
    assert md["fbx_version"] == 7400
    assert md["fbx_ascii"] is name.endswith("_ascii.fbx")
    assert "Blender" in md["fbx_creator"]
    # The armature object is a Null above the root bone: not a joint, but reported.
    assert len(md["fbx_excluded_ancestors"]) == 1
    assert md["fbx_excluded_ancestors"][0] not in blender_reads[name].names
    assert md["take"] == md["takes"][0] and "|" in md["take"]
    assert set(md["fbx_joint_kinds"]) == {"bone"}


@pytest.fixture(scope="module")
def blender_world():
    """Each Blender fixture as ufbx's evaluated world positions (``local=False``)."""
    return {name: fbx.read(FBX_DIR / name, local=False) for name in BLENDER}


def _fk(raw):
    from mkmquad.core.kinematics import forward_kinematics
    return forward_kinematics(raw.parents, raw.translations, raw.rotations)


@pytest.mark.parametrize("name", sorted(BLENDER) + ["chain_6100_ascii.fbx"])
def test_forward_kinematics_of_the_locals_is_ufbx_evaluation(name, blender_world):
    """The local transforms are ufbx's evaluation re-expressed: FK gives its world
    positions back to rounding (measured <= 2e-15 of the body size); with the rigid bones
    (float32 wobble removed) they stay within the rigid tolerance per bone (measured
    <= 1.7e-6 of the body size)."""
    world = blender_world[name] if name in blender_world else fbx.read(FBX_DIR / name, local=False)
    assert world.rotations is None and world.metadata["fbx_transforms"] == "world"
    exact = fbx.read(FBX_DIR / name, rigid=False)
    assert exact.positions is None and exact.metadata["fbx_transforms"] == "local"
    size = build_motion(world).body_size()
    pos, _ = _fk(exact)
    assert np.abs(pos - world.positions).max() <= 1e-9 * size
    rigid = fbx.read(FBX_DIR / name)
    pos, _ = _fk(rigid)
    depth = max(len(build_motion(rigid).skeleton.chain(j)) for j in range(len(rigid.names)))
    assert np.abs(pos - world.positions).max() <= depth * rigid.metadata["fbx_rigid_tolerance"]
    # the rotations are rotations
    r = rigid.rotations
    assert np.abs(np.swapaxes(r, -1, -2) @ r - np.eye(3)).max() < 1e-12
    assert np.abs(np.linalg.det(r) - 1.0).max() < 1e-12


@pytest.mark.parametrize("name", sorted(BLENDER))
def test_blender_bones_are_exactly_rigid(name, blender_reads):
    """float32 keys make Blender's bones wobble by a few float32 ulps; the reader gives
    them their rest translation: every bone length is then exactly constant."""
    raw = blender_reads[name]
    kids = np.flatnonzero(raw.parents >= 0)
    md = raw.metadata
    assert sorted(md["fbx_rigid_bones"]) == sorted(raw.names[j] for j in kids)
    assert md["fbx_rigid_partial"] == {}
    assert np.array_equal(raw.translations[:, kids], np.broadcast_to(raw.offsets[kids], raw.translations[:, kids].shape))
    m = build_motion(raw)
    assert m.local_rotations is not None
    length = np.linalg.norm(m.positions[:, kids] - m.positions[:, raw.parents[kids]], axis=-1)
    assert np.abs(length - np.linalg.norm(raw.offsets[kids], axis=-1)).max() <= 1e-15 * m.body_size() * 10
    # What was removed is float32 noise: far below the tolerance (measured <= 7.3e-7 m).
    assert md["fbx_rigid_max_change"] <= 0.2 * md["fbx_rigid_tolerance"]


@pytest.mark.parametrize("name", sorted(BLENDER))
def test_blender_rotations_are_the_bvh_rotations(name, blender_reads):
    """Pre-rotations, bone rolls, the armature object and the axis conversion folded
    right: each joint's world rotation, relative to frame 0, is its BVH source's (the BVH
    and FBX rest poses differ: Blender writes the pose of the exported frame)."""
    from mkmquad.core.kinematics import forward_kinematics
    bvh_name, units, up, _, _ = BLENDER[name]
    m = build_motion(blender_reads[name])
    ref = load_motion(FBX_DIR / bvh_name, units=units, up=up)
    idx = [ref.skeleton.index(n) for n in m.names]
    _, wf = forward_kinematics(m.skeleton.parents, m.local_translations, m.local_rotations)
    _, wb = forward_kinematics(ref.skeleton.parents, ref.local_translations, ref.local_rotations)
    wb = wb[:, idx]
    rel_f = wf @ np.swapaxes(wf[:1], -1, -2)
    rel_b = wb @ np.swapaxes(wb[:1], -1, -2)
    assert np.abs(rel_f - rel_b).max() < 1e-5  # measured <= 1.2e-6 (float32 keys)


def test_local_transforms_fold_scale_and_keep_animated_translations():
    """Synthetic world matrices: a scaled, sheared parent chain is reproduced exactly; a
    translation that moves is kept, one within float32 noise of its rest value snapped."""
    from scipy.spatial.transform import Rotation
    rng = np.random.default_rng(5)
    n = 40
    parents = np.array([-1, 0, 1, 2])
    rest = np.zeros((4, 3, 4))
    rest[:, :, :3] = np.eye(3)
    rest[:, :, 3] = [[0, 1, 0], [0, 1, 0.5], [0, 0.5, 0.5], [0, 0.2, 0.5]]
    offsets = rest[:, :, 3].copy()
    offsets[1:] -= rest[parents[1:], :, 3]
    mats = np.zeros((n, 4, 3, 4))
    rot = Rotation.random(n * 4, random_state=1).as_matrix().reshape(n, 4, 3, 3)
    scale = np.diag([2.0, 1.0, 0.5])  # non-uniform: the child frames are sheared
    mats[:, 0, :, :3] = rot[:, 0] @ scale
    mats[:, 0, :, 3] = rng.normal(size=(n, 3))
    step = np.zeros((n, 4, 3))
    step[:, 2] = np.linspace(0, 0.1, n)[:, None] * [1, 0, 0]      # animated: kept
    step[:, 3] = 1e-9 * rng.normal(size=(n, 3))                     # float noise: snapped
    world_rot = [rot[:, 0]]
    for j in (1, 2, 3):
        p = parents[j]
        lin_p = mats[:, p, :, :3]
        t = offsets[j] + step[:, j]
        # world position: the parent's (scaled) frame carries the child's translation
        r_p = fbx.rotation_part(lin_p)
        mats[:, j, :, 3] = mats[:, p, :, 3] + (r_p @ t[..., None])[..., 0]
        mats[:, j, :, :3] = lin_p @ rot[:, j]
        world_rot.append(r_p @ rot[:, j])
    r, tr, info = fbx.local_transforms(parents, mats, rest, offsets, body=1.0)
    from mkmquad.core.kinematics import forward_kinematics
    pos, _ = forward_kinematics(parents, tr, r)
    assert np.abs(pos - mats[..., 3]).max() < 1e-8
    assert info["fbx_rigid_bones"] == [1, 3] and info["fbx_rigid_partial"].get(2, 0) <= 2
    assert np.array_equal(tr[:, 3], np.broadcast_to(offsets[3], (n, 3)))
    assert np.abs(tr[5:, 2] - (offsets[2] + step[5:, 2])).max() < 1e-12
    r0, tr0, _ = fbx.local_transforms(parents, mats, rest, offsets, body=None)
    pos0, _ = forward_kinematics(parents, tr0, r0)
    assert np.abs(pos0 - mats[..., 3]).max() < 1e-14


def test_ascii_74_equals_binary(blender_reads):
    a, b = blender_reads["quad_trot_cm_yup.fbx"], blender_reads["quad_trot_cm_yup_ascii.fbx"]
    assert a.names == b.names and list(a.parents) == list(b.parents)
    assert np.abs(a.translations - b.translations).max() <= 1e-12
    assert np.abs(a.rotations - b.rotations).max() <= 1e-12


def test_rest_offsets_and_hierarchy(blender_reads):
    raw = blender_reads["quad_trot_cm_yup.fbx"]
    m = build_motion(raw)
    gen = make_quadruped_bvh
    # Parents: the BVH hierarchy, by name.
    ref = load_motion(FBX_DIR / "quad_trot_cm_yup.bvh", units="cm", up="y")
    for j, name in enumerate(m.names):
        p = m.skeleton.parents[j]
        rp = ref.skeleton.parents[ref.skeleton.index(name)]
        assert (p < 0 and rp < 0) or m.names[p] == ref.names[rp]
    # Offsets are rest-pose differences: their lengths are the bone lengths.
    for name, _parent, off in gen._JOINTS[1:]:
        j = m.skeleton.index(name)
        assert np.linalg.norm(m.skeleton.offsets[j]) == pytest.approx(np.linalg.norm(off), abs=1e-6)


# --------------------------------------------------------------------------- FBX 6.1 ASCII, takes

def test_ascii_61_chain_is_exact(chain):
    for take in chain.TAKES:
        raw = fbx.read(FBX_DIR / "chain_6100_ascii.fbx", take=take)
        names, expected = chain.expected(take)
        assert raw.names == names  # the mesh, camera and Null parent are not joints
        positions = build_motion(raw).positions  # forward kinematics of the local transforms
        assert positions.shape == expected.shape
        assert np.abs(positions - expected).max() <= 1e-9
        world = fbx.read(FBX_DIR / "chain_6100_ascii.fbx", take=take, local=False)
        assert np.abs(world.positions - expected).max() <= 1e-9
    md = raw.metadata
    assert (md["fbx_version"], md["fbx_ascii"], md["fbx_units"], md["fbx_up"]) == (6100, True, "in", "z")
    assert md["fbx_excluded_ancestors"] == ["Rig"]
    assert md["fbx_joint_kinds"] == ["bone", "bone", "null", "bone", "bone"]  # KneeHelper sits between bones
    assert list(raw.parents) == [-1, 0, 1, 2, 3]


def test_takes_listing_and_selection():
    path = FBX_DIR / "chain_6100_ascii.fbx"
    assert fbx.list_takes(path) == [{"name": "Walk", "begin": 0.0, "end": 1.0},
                                    {"name": "Stand", "begin": 0.0, "end": 0.5}]
    assert fbx.read(path).metadata["take"] == "Walk"  # default: the first
    assert fbx.read(path, take="stand").n_frames == 16  # case-insensitive
    with pytest.raises(FormatError) as exc:
        fbx.read(path, take="Gallop")
    assert str(exc.value) == (f"{path}: no take named 'Gallop' (expected one of 'Walk', 'Stand', "
                              "found 'Gallop')")


def test_blender_take_by_action_name():
    path = FBX_DIR / "quad_trot_m_zup.fbx"
    raw = fbx.read(path, take="quad_trot_m_zup")  # the part after '|'
    assert raw.metadata["take"] == "quad_trot_m_zup|quad_trot_m_zup"


def test_fps_override_resamples(blender_reads):
    base = blender_reads["quad_trot_cm_yup.fbx"]
    raw = fbx.read(FBX_DIR / "quad_trot_cm_yup.fbx", fps=60)
    assert raw.fps == 60 and raw.metadata["frame_rate_source"] == "--fps"
    assert raw.n_frames == 2 * (base.n_frames - 1) + 1
    assert np.abs(build_motion(raw).positions[::2] - build_motion(base).positions).max() <= 1e-9


def test_unit_and_axis_overrides_reinterpret_the_numbers(blender_reads):
    base = blender_reads["quad_trot_cm_yup.fbx"]  # centimetres, Y up
    as_m = fbx.read(FBX_DIR / "quad_trot_cm_yup.fbx", units="m")
    p = build_motion(base).positions
    assert np.allclose(build_motion(as_m).positions, p * 100.0)
    as_z = fbx.read(FBX_DIR / "quad_trot_cm_yup.fbx", up="z")
    # The file's (x, y, z) taken as Z up: mkmquad's (x, z, -y) of the same numbers.
    assert np.allclose(build_motion(as_z).positions, np.stack([p[..., 0], p[..., 2], -p[..., 1]], -1))
    # The frames turn with the axes: local rotations are conjugated, not just moved.
    c = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
    assert np.allclose(as_z.rotations, c @ base.rotations @ c.T, atol=1e-12)


def test_load_motion_dispatches_fbx():
    m = load_motion(FBX_DIR / "chain_6100_ascii.fbx")
    # Converted to metres by the reader; the file's own units (inches) are what is reported.
    assert m.metadata["format"] == "fbx" and m.metadata["source_units"] == "in"
    assert m.metadata["source_up"] == "z" and m.metadata["declared_units"] == "m"
    assert m.n_frames == 31 and m.fps == 30.0


# --------------------------------------------------------------------------- worker isolation

def test_worker_chunks_give_the_same_frames(monkeypatch):
    path = FBX_DIR / "quad_trot_cm_yup.fbx"
    one = fbx.read(path, fps=600)
    monkeypatch.setattr(fbx.reader, "WORKER_BUDGET", 1)  # hand over every 32 frames
    many = fbx.read(path, fps=600)
    assert many.metadata["fbx_workers"] > 1
    assert np.array_equal(one.translations, many.translations)
    assert np.array_equal(one.rotations, many.rotations)


def test_crashing_worker_is_a_clean_error(monkeypatch, tmp_path):
    path = FBX_DIR / "quad_trot_cm_yup.fbx"

    def crash(*a, **k):
        return subprocess.CompletedProcess(a, -11, b"", b"")
    monkeypatch.setattr(fbx.protocol.subprocess, "run", crash)
    with pytest.raises(FormatError) as exc:
        fbx.read(path)
    assert str(exc.value) == f"{path}: truncated or corrupted FBX: the ufbx reader crashed (SIGSEGV)"

    def garbage(*a, **k):
        return subprocess.CompletedProcess(a, 1, b"junk", b"Traceback...\nSystemError: boom\n")
    monkeypatch.setattr(fbx.protocol.subprocess, "run", garbage)
    with pytest.raises(FormatError, match="the ufbx reader failed: SystemError: boom"):
        fbx.read(path)


def test_in_process_mode_gives_the_same_numbers_and_exits_cleanly(blender_reads):
    # In its own interpreter: the in-process mode pins ufbx objects for the process life.
    code = ("import sys, numpy as np; from mkmquad.formats import fbx; "
            f"r = fbx.read({str(FBX_DIR / 'quad_trot_cm_yup.fbx')!r}, isolate=False); "
            "np.save(sys.stdout.buffer, np.concatenate([r.translations[..., None], r.rotations], -1))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, timeout=120)
    assert proc.returncode == 0, proc.stderr.decode()
    import io
    got = np.load(io.BytesIO(proc.stdout))
    raw = blender_reads["quad_trot_cm_yup.fbx"]
    assert np.array_equal(got, np.concatenate([raw.translations[..., None], raw.rotations], -1))


def test_missing_ufbx_message(monkeypatch):
    monkeypatch.setattr(fbx.reader, "_have_ufbx", lambda: False)
    with pytest.raises(MkmquadError) as exc:
        fbx.read(FBX_DIR / "quad_trot_cm_yup.fbx")
    assert str(exc.value) == "FBX support needs the ufbx package: pip install 'mkmquad[fbx]'"


# --------------------------------------------------------------------------- bad files

def _write(tmp_path, data, name="bad.fbx"):
    p = tmp_path / name
    p.write_bytes(data)
    return p


def test_empty_file(tmp_path):
    p = _write(tmp_path, b"")
    with pytest.raises(FormatError) as exc:
        fbx.read(p)
    assert str(exc.value) == f"{p}: empty file (expected an FBX file, found 0 bytes)"


@pytest.mark.parametrize("data", [b"HIERARCHY\nROOT Hips\n{\n", b"\x89PNG\r\n\x1a\n" + bytes(64),
                                  b"frame,a.x,a.y,a.z\n0,1,2,3\n", b"   \n\n"])
def test_not_fbx(tmp_path, data):
    p = _write(tmp_path, data)
    with pytest.raises(FormatError) as exc:
        fbx.read(p)
    msg = str(exc.value)
    assert msg.startswith(f"{p}: not an FBX file (expected 'Kaydara FBX Binary' or an ASCII FBX header, found ")
    assert "\n" not in msg


def test_truncated_binary_names_the_cut(tmp_path):
    data = (FBX_DIR / "quad_trot_cm_yup.fbx").read_bytes()
    p = _write(tmp_path, data[:10000])
    with pytest.raises(FormatError) as exc:
        fbx.read(p)
    msg = str(exc.value)
    assert msg.startswith(f"{p}: truncated or corrupted FBX: ")
    assert "the file ends at byte 10000" in msg
    p = _write(tmp_path, data[:20], "short.fbx")
    with pytest.raises(FormatError, match="header cut short"):
        fbx.read(p)


def test_truncated_ascii(tmp_path):
    text = (FBX_DIR / "chain_6100_ascii.fbx").read_bytes()
    p = _write(tmp_path, text[: len(text) // 3])
    with pytest.raises(FormatError) as exc:
        fbx.read(p)
    assert str(exc.value).startswith(f"{p}: truncated or corrupted FBX: ")


def test_ascii_without_skeleton(tmp_path):
    text = (FBX_DIR / "chain_6100_ascii.fbx").read_text()
    for typ in ('"Root"', '"LimbNode"', '"Limb"', '"Null"'):
        text = text.replace(typ, '"Mesh"')
    p = _write(tmp_path, text.encode())
    with pytest.raises(FormatError) as exc:
        fbx.read(p)
    assert "no skeleton (expected bone (LimbNode/Limb/Root) or null nodes, found " in str(exc.value)


def test_no_bones_falls_back_to_nulls(tmp_path):
    text = (FBX_DIR / "chain_6100_ascii.fbx").read_text()
    for typ in ('"Root"', '"LimbNode"', '"Limb"'):
        text = text.replace(typ, '"Null"')
    raw = fbx.read(_write(tmp_path, text.encode()))
    assert raw.names == ["Rig", "Hip", "Knee", "KneeHelper", "Ankle", "Toe"]
    assert any("null nodes are read as joints" in w for w in raw.warnings)


def test_bad_fps_argument():
    with pytest.raises(FormatError, match="bad frame rate"):
        fbx.read(FBX_DIR / "chain_6100_ascii.fbx", fps=-1)


def test_fbx_to_bvh_keeps_its_rotations_and_rigid_bones(tmp_path, blender_reads):
    """Written as BVH, an FBX motion keeps its own joint rotations, and its rigid bones
    need no position channels: only the root has six."""
    from mkmquad.formats import save_motion
    m = build_motion(blender_reads["sample_dog_walk.fbx"])
    out = tmp_path / "dog.bvh"
    save_motion(m, out, precision=9)
    text = out.read_text()
    assert text.count("CHANNELS 6") == 1
    back = load_motion(out, units="m", up="y")
    idx = [back.skeleton.index(n) for n in m.names]
    assert np.abs(back.positions[:, idx] - m.positions).max() <= 1e-7 * m.body_size()
    assert np.abs(back.local_rotations[:, idx] - m.local_rotations).max() < 1e-7
