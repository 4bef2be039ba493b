"""``mkmquad render``: outputs read back (Pillow, ffmpeg), markers checked on the artists.

Ground truth: the samples' ``.expected.json`` (footfalls imposed by construction, heading
+Z with the left side on +X) and small animate folders written from a sample
(``herd_fixture``), whose contacts are known because the test wrote them.
"""

from __future__ import annotations

import json
import math
import re
import shutil
import subprocess

import numpy as np
import pytest
from PIL import Image

from mkmquad.core.contact import SupportPhases
from mkmquad.render import preview, sources
from mkmquad.render.charts import FOOT_COLORS
from tests.conftest import SAMPLES
from tests.render.herd_fixture import sample, write_herd_dir

FEET = ("LF", "RF", "LH", "RH")


def _rgba(hexcolor):
    return np.array([int(hexcolor[i:i + 2], 16) / 255 for i in (1, 3, 5)] + [1.0])


def _one_error_line(res):
    """Exit 1: the whole stderr is one line.  Exit 2 (click usage): one ``Error:`` line."""
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    if res.exit_code == 1:
        assert len(lines) == 1 and lines[0].startswith("mkmquad: error: "), res.stderr
        return lines[0]
    errors = [ln for ln in lines if ln.startswith("Error:")]
    assert len(errors) == 1, res.stderr
    return errors[0]


def _truth_contact(name):
    exp = json.loads((SAMPLES / name.replace(".bvh", ".expected.json")).read_text())
    return SupportPhases.from_phases(exp["feet"], exp["n_frames"], exp["fps"]).contact


# --------------------------------------------------------------------------- outputs read back

def test_gif_frame_count_size_and_rate(run_cli, tmp_path):
    out = tmp_path / "trot.gif"
    # dog_trot is 60 fps: a GIF shows every 2nd frame at 30 fps (GIF_MAX_FPS = 50)
    res = run_cli("render", SAMPLES / "dog_trot.bvh", "-o", out, "--frames", "10:31", "--size", "291x163")
    assert res.exit_code == 0, res.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["trot.gif"]  # no temporary left
    with Image.open(out) as im:
        assert im.format == "GIF" and im.size == (291, 163)
        assert im.n_frames == 11  # frames 10, 12, ..., 30
        delays = []
        for k in range(im.n_frames):
            im.seek(k)
            delays.append(im.info["duration"])
        # GIF delays are centiseconds: 30 or 40 ms, summing to real time (11 frames at 30 fps)
        assert set(delays) <= {30, 40} and abs(sum(delays) - 11 * 1000 / 30) <= 5
        im.seek(0)
        first = np.asarray(im.convert("RGB"))
        im.seek(5)
        later = np.asarray(im.convert("RGB"))
    assert not np.array_equal(first, later)  # the animal moves


def test_gif_playback_fps(run_cli, tmp_path):
    out = tmp_path / "slow.gif"
    res = run_cli("render", SAMPLES / "dog_walk.bvh", "-o", out, "--frames", "0:6", "--size", "120x80",
                  "--playback-fps", "10")
    assert res.exit_code == 0, res.stderr
    with Image.open(out) as im:
        assert im.n_frames == 6 and im.info["duration"] == 100


def test_png_is_one_still_of_the_requested_frame(run_cli, tmp_path):
    out = tmp_path / "still.png"
    res = run_cli("render", SAMPLES / "dog_walk.bvh", "-o", out, "--size", "400x300")
    assert res.exit_code == 0, res.stderr
    assert "frame 37" in res.stderr  # 76 frames: the middle one
    with Image.open(out) as im:
        assert im.format == "PNG" and im.size == (400, 300)
    res = run_cli("render", SAMPLES / "dog_walk.bvh", "-o", out, "--frames", "12:40")
    assert res.exit_code == 0 and "frame 12" in res.stderr, res.stderr
    with Image.open(out) as im:
        assert im.size == (640, 360)


def _mp4_frames(path, w, h):
    """Frames of an MP4 decoded by ffmpeg to 8-bit grey: their count (bytes / (w h))."""
    raw = subprocess.run([_ffmpeg(), "-v", "error", "-i", str(path), "-f", "rawvideo",
                          "-pix_fmt", "gray", "-"], capture_output=True, check=True).stdout
    assert len(raw) % (w * h) == 0
    return len(raw) // (w * h)


def _ffmpeg():
    """The ffmpeg executable render uses (the PATH's, else imageio-ffmpeg's), or None."""
    import matplotlib

    from mkmquad.render.preview import ffmpeg_available
    return shutil.which(matplotlib.rcParams["animation.ffmpeg_path"]) if ffmpeg_available() else None


@pytest.mark.skipif(not _ffmpeg(), reason="no ffmpeg (PATH or imageio-ffmpeg): MP4 output cannot be written")
def test_mp4_read_back(run_cli, tmp_path):
    out = tmp_path / "trot.mp4"
    res = run_cli("render", SAMPLES / "dog_trot.bvh", "-o", out, "--frames", "0:12", "--size", "160x96")
    assert res.exit_code == 0, res.stderr
    if shutil.which("ffprobe"):
        info = json.loads(subprocess.run(
            [shutil.which("ffprobe"), "-v", "error", "-select_streams", "v:0", "-count_frames", "-show_entries",
             "stream=width,height,nb_read_frames,r_frame_rate", "-of", "json", str(out)],
            capture_output=True, check=True, text=True).stdout)["streams"][0]
        assert (info["width"], info["height"], int(info["nb_read_frames"])) == (160, 96, 12)
        num, den = map(int, info["r_frame_rate"].split("/"))
        assert num / den == pytest.approx(60, rel=1e-3)  # MP4 keeps every frame, real time
    assert _mp4_frames(out, 160, 96) == 12
    probe = subprocess.run([_ffmpeg(), "-hide_banner", "-i", str(out)], capture_output=True, text=True)
    assert re.search(r"160x96\b.*\b60 fps", probe.stderr), probe.stderr


def test_mp4_without_ffmpeg_is_one_line_and_no_file(run_cli, tmp_path, monkeypatch):
    import matplotlib
    monkeypatch.setitem(matplotlib.rcParams, "animation.ffmpeg_path", str(tmp_path / "no-such-ffmpeg"))
    out = tmp_path / "trot.mp4"
    res = run_cli("render", SAMPLES / "dog_trot.bvh", "-o", out, "--frames", "0:4")
    assert res.exit_code == 1
    line = _one_error_line(res)
    assert "ffmpeg" in line and str(out) in line
    assert list(tmp_path.iterdir()) == []


def test_mp4_when_ffmpeg_fails_is_one_line_and_no_file(run_cli, tmp_path, monkeypatch):
    import matplotlib
    fake = tmp_path / "bin" / "ffmpeg"
    fake.parent.mkdir()
    fake.write_text("#!/bin/sh\necho \"Unknown encoder 'h264'\" >&2\nexit 1\n")
    fake.chmod(0o755)
    monkeypatch.setitem(matplotlib.rcParams, "animation.ffmpeg_path", str(fake))
    out = tmp_path / "out" / "trot.mp4"
    out.parent.mkdir()
    res = run_cli("render", SAMPLES / "dog_trot.bvh", "-o", out, "--frames", "0:30", "--size", "120x80")
    assert res.exit_code == 1
    line = _one_error_line(res)
    assert "ffmpeg failed" in line and "Unknown encoder" in line and str(out) in line
    assert list(out.parent.iterdir()) == []


# --------------------------------------------------------------------------- artists

def _projected(pv, p):
    u, v, y = pv._project(p)
    return u, v, y


@pytest.mark.parametrize("name", ["dog_walk.bvh", "horse_canter.bvh"])
def test_support_markers_are_the_detected_supports(name):
    m, rig, sup = sample(name)
    truth = _truth_contact(name)
    src = sources.from_motion(m, rig, sup)
    pv = preview.Preview(src, (200, 120))
    # frames where detection equals the construction's footfalls, some feet up and some down
    ok = np.all(sup.contact == truth, axis=1) & (truth.sum(axis=1) >= 1) & (truth.sum(axis=1) <= 3)
    airborne = np.flatnonzero(~truth.any(axis=1) & ~sup.contact.any(axis=1))
    checked = list(np.flatnonzero(ok)[::7][:4]) + list(airborne[:1])
    assert len(checked) >= 3
    feet = rig_feet = [rig.leg_joint(f, "extremity") for f in FEET]
    for f in checked:
        pv.draw(int(f))
        down = [k for k in range(4) if truth[f, k]]
        side = pv.support_side.get_offsets()
        top = pv.support_top.get_offsets()
        assert side.shape == (len(down), 2) and top.shape == (len(down), 2), (name, f)
        p = m.positions[f, [rig_feet[k] for k in down]]
        u, v, y = _projected(pv, p)
        np.testing.assert_allclose(side, np.stack([u - pv.cam_u[f], y - pv.cam_y[f]], 1), atol=1e-9)
        np.testing.assert_allclose(top, np.stack([u - pv.cam_u[f], v - pv.cam_v[f]], 1), atol=1e-9)
        if down:
            np.testing.assert_allclose(pv.support_side.get_facecolor(),
                                       np.stack([_rgba(FOOT_COLORS[FEET[k]]) for k in down]))
    assert feet == list(src.feet[0])


def test_views_face_the_travel_direction_with_the_left_side_up():
    """dog_walk heads +Z with its left on +X (expected.json): forward +Z, left feet on top."""
    m, rig, sup = sample("dog_walk.bvh")
    pv = preview.Preview(sources.from_motion(m, rig, sup), (200, 120))
    np.testing.assert_allclose(pv.forward, [0, 0, 1], atol=0.02)
    np.testing.assert_allclose(pv.lateral, [1, 0, 0], atol=0.02)
    pv.draw(10)
    top = pv.bone_segments(pv.bones_top)
    lf, rf = (top[pv.src.bone_foot == FEET.index(k)] for k in ("LF", "RF"))
    assert lf[..., 1].mean() > 0 > rf[..., 1].mean()
    # every bone drawn once in each panel, at its joints' projections
    side = pv.bone_segments(pv.bones_side)
    a, c, p = pv.src.bones.T
    u, v, y = _projected(pv, m.positions[10])
    np.testing.assert_allclose(side[:, 0], np.stack([u[c] - pv.cam_u[10], y[c] - pv.cam_y[10]], 1), atol=1e-12)
    np.testing.assert_allclose(top[:, 1], np.stack([u[p] - pv.cam_u[10], v[p] - pv.cam_v[10]], 1), atol=1e-12)
    assert len(pv.bones_side.get_paths()) == len(set(pv.src.bone_foot)) == 5  # one path per colour


def test_caption_frame_time_gait():
    m, rig, sup = sample("dog_trot.bvh")
    pv = preview.Preview(sources.from_motion(m, rig, sup).frames(60, 80), (200, 120), frame_offset=60)
    pv.draw(10)
    text = pv.caption.get_text()
    assert "frame 70" in text and f"{70 / m.fps:.2f} s" in text and "trot" in text


def test_track_file_without_hierarchy_draws_the_rig(tmp_path, run_cli):
    """Joint tracks have no parents: the bones are the rig's chains (spine, legs from their girdle)."""
    m, rig, sup = sample("dog_walk.bvh")
    from mkmquad.formats import save_motion
    save_motion(m, tmp_path / "walk.csv")
    from mkmquad.formats import load_motion
    from mkmquad.rigging import map_quadruped
    t = load_motion(tmp_path / "walk.csv")
    assert t.skeleton.is_flat
    trig = map_quadruped(t.skeleton, t.positions)
    child, parent, leg = sources.rig_bones(t.skeleton.parents, trig)
    n_leg = sum(len(trig.leg_chain(f)) for f in FEET)
    assert len(child) == 3 + 1 + n_leg  # pelvis-bust-neck-head, tail, each leg joint to its parent
    for k, f in enumerate(FEET):
        chain = trig.leg_chain(f)
        assert set(child[leg == k]) == set(chain[1:])
    res = run_cli("render", tmp_path / "walk.csv", "-o", tmp_path / "walk.png", "--size", "160x96")
    assert res.exit_code == 0, res.stderr


def test_s4d_input_renders_with_its_stored_supports(tmp_path, run_cli):
    s4d = tmp_path / "walk.s4d"
    assert run_cli("encode", SAMPLES / "dog_walk.bvh", "-o", s4d).exit_code == 0
    src = sources.from_s4d(s4d)
    from mkmquad.normalized import s4d as s4d_format
    np.testing.assert_array_equal(src.contacts[0], s4d_format.read(s4d).supports.contact)
    res = run_cli("render", s4d, "-o", tmp_path / "walk.gif", "--frames", "0:3", "--size", "120x80")
    assert res.exit_code == 0, res.stderr
    with Image.open(tmp_path / "walk.gif") as im:
        assert im.n_frames == 3


# --------------------------------------------------------------------------- herds

def test_herd_folder_renders_and_marks_its_contacts(tmp_path, run_cli):
    folder = tmp_path / "out"
    m, sup, pos = write_herd_dir(folder, n_animals=3, frames=(0, 24))
    gif = tmp_path / "herd.gif"
    res = run_cli("render", folder, "-o", gif, "--size", "240x136")
    assert res.exit_code == 0, res.stderr
    with Image.open(gif) as im:
        assert im.size == (240, 136) and im.n_frames == 12  # 60 fps: every 2nd frame
    # the folder's herd.npz names the folder too (not a joint-track .npz)
    res = run_cli("render", folder / "herd.npz", "-o", tmp_path / "herd.png", "--size", "120x80")
    assert res.exit_code == 0, res.stderr
    src = sources.from_animate_dir(folder)
    assert src.n_animals == 3 and src.animal_names == ("dog_0", "dog_1", "dog_2")
    pv = preview.Preview(src, (240, 136))
    assert not pv.follow  # a herd is seen whole: the camera stays
    rig_feet = src.feet[0]
    for f in range(0, 24, 5):
        pv.draw(f)
        a, k = np.nonzero(np.broadcast_to(sup.contact[f], (3, 4)))
        u, v, y = _projected(pv, pos[a, f, rig_feet[k]])
        np.testing.assert_allclose(pv.support_top.get_offsets(),
                                   np.stack([u - pv.cam_u[f], v - pv.cam_v[f]], 1), atol=1e-9)
        np.testing.assert_allclose(pv.support_side.get_offsets(),
                                   np.stack([u - pv.cam_u[f], y - pv.cam_y[f]], 1), atol=1e-9)
    # the last animal: trot, a transition over frames [10, 14), then walk (summary.json)
    wide = preview.Preview(src, (640, 120))
    for f, want in ((5, "3 animals: trot 3"), (12, "3 animals: trot 2, transition 1"), (20, "trot 2, walk 1")):
        wide.draw(f)
        assert wide.caption.get_text().endswith(want), (f, wide.caption.get_text())
    # a narrow picture keeps the gaits that fit, the most common first
    narrow = preview.Preview(src, (200, 120))
    narrow.draw(12)
    assert narrow.caption.get_text().endswith("3 animals: trot 2 …")


def test_herd_of_bvh_files_renders(tmp_path, run_cli):
    folder = tmp_path / "out"
    write_herd_dir(folder, n_animals=2, frames=(0, 12), fmt="bvh")
    res = run_cli("render", folder / "summary.json", "-o", tmp_path / "herd.png", "--size", "200x120")
    assert res.exit_code == 0, res.stderr
    with Image.open(tmp_path / "herd.png") as im:
        assert im.size == (200, 120)


def test_herd_terrain_from_the_scene(tmp_path):
    folder = tmp_path / "out"
    write_herd_dir(folder, n_animals=2, frames=(0, 6))
    scene = tmp_path / "scene.toml"
    scene.write_text("fps = 60\n[terrain]\nslope = 8.0\n")
    pv = preview.Preview(sources.from_animate_dir(folder, scene=scene), (200, 120))
    pv.draw(0)
    xy = pv.ground_patch.get_xy()[:97]  # the profile (then the two bottom corners)
    # along the side panel's line, height rises by tan(8°) per metre of +Z
    rise = np.diff(xy[:, 1]) / np.diff(xy[:, 0])
    np.testing.assert_allclose(rise, math.tan(math.radians(8.0)) * pv.forward[2], rtol=1e-9)

    # a heightmap named by summary.json's "scene"
    hm = tmp_path / "hill.npz"
    z, x = np.mgrid[0:5, 0:7] * 1.0
    np.savez(hm, height=0.1 * x + 0.02 * z, origin=np.array([-3.0, -2.0]), spacing=np.array(1.5))
    scene.write_text('[terrain]\nheightmap = "hill.npz"\n')
    summ = json.loads((folder / "summary.json").read_text())
    summ["scene"] = str(scene)
    (folder / "summary.json").write_text(json.dumps(summ))
    src = sources.from_animate_dir(folder)
    assert src.ground.kind == "heightmap"
    # bilinear: exact on a plane inside the map, clamped outside
    assert src.ground.height(-3.0 + 1.5 * 2.5, -2.0 + 1.5 * 1.25) == pytest.approx(0.25 + 0.025)
    assert src.ground.height(100.0, -100.0) == pytest.approx(0.6)
    pv = preview.Preview(src, (200, 120))
    img = [a for a in pv.top.images if a.get_gid() == "terrain-top"]
    assert len(img) == 1


# --------------------------------------------------------------------------- bad input

@pytest.mark.parametrize("args, code, words", [
    (["{tmp}/nowhere", "-o", "{tmp}/x.gif"], 1, ["nowhere", "no such"]),
    (["{tmp}/empty", "-o", "{tmp}/x.gif"], 1, ["summary.json"]),
    (["{samples}/dog_trot.bvh", "-o", "{tmp}/x.avi"], 2, [".gif, .mp4 or .png"]),
    (["{samples}/dog_trot.bvh", "-o", "{tmp}/x.gif", "--size", "640by360"], 2, ["--size", "WxH"]),
    (["{samples}/dog_trot.bvh", "-o", "{tmp}/x.gif", "--size", "10x10"], 2, ["--size"]),
    (["{samples}/dog_trot.bvh", "-o", "{tmp}/x.gif", "--frames", "20:5"], 2, ["--frames"]),
    (["{samples}/dog_trot.bvh", "-o", "{tmp}/x.gif", "--frames", "0:100000"], 2, ["--frames", "130 frames"]),
    (["{samples}/dog_trot.bvh", "-o", "{tmp}/x.gif", "--playback-fps", "0"], 2, ["--playback-fps"]),
    (["{samples}/nothing.bvh", "-o", "{tmp}/x.gif"], 1, ["nothing.bvh", "no such file"]),
    (["{samples}/dog_trot.bvh", "-o", "{tmp}/x.gif", "--scene", "{tmp}/s.toml"], 2, ["--scene"]),
    (["{tmp}/summary_only", "-o", "{tmp}/x.gif"], 1, ["herd.npz", "dog_0.bvh"]),
])
def test_bad_input_one_line_no_output(run_cli, tmp_path, args, code, words):
    work = tmp_path / "work"
    work.mkdir()
    (work / "empty").mkdir()
    only = work / "summary_only"
    write_herd_dir(only, n_animals=1, frames=(0, 4))
    (only / "herd.npz").unlink()
    before = sorted(p.name for p in work.rglob("*"))
    res = run_cli("render", *[a.format(tmp=work, samples=SAMPLES) for a in args])
    assert res.exit_code == code, res
    line = _one_error_line(res)
    for w in words:
        assert w in line, line
    assert sorted(p.name for p in work.rglob("*")) == before  # nothing written


def test_bad_herd_arrays_name_the_file(tmp_path, run_cli):
    folder = tmp_path / "out"
    write_herd_dir(folder, n_animals=2, frames=(0, 4))
    with np.load(folder / "herd.npz") as z:
        arrays = dict(z)
    arrays["contacts"] = arrays["contacts"][:, :, :3]
    np.savez(folder / "herd.npz", **arrays)
    res = run_cli("render", folder, "-o", tmp_path / "x.gif")
    assert res.exit_code == 1
    line = _one_error_line(res)
    assert "herd.npz" in line and "contacts" in line and "(2, 4, 4)" in line
    (folder / "summary.json").write_text('{"fps": 60,\n "animals": [}')
    res = run_cli("render", folder, "-o", tmp_path / "x.gif")
    assert res.exit_code == 1 and "summary.json:2" in _one_error_line(res)
    assert not (tmp_path / "x.gif").exists()


@pytest.mark.parametrize("herd", [False, True])
def test_frozen_background_draws_the_same_pixels(tmp_path, herd):
    """The static parts drawn once behind the moving ones give the picture of a full redraw."""
    if herd:
        write_herd_dir(tmp_path / "out", n_animals=2, frames=(0, 6))
        scene = tmp_path / "scene.toml"
        scene.write_text("[terrain]\nsteps = { height = 0.08, every = 1.5 }\n")
        src = sources.from_animate_dir(tmp_path / "out", scene=scene)
    else:
        src = sources.from_motion(*sample("dog_walk.bvh"))
    pics = []
    for freeze in (True, False):
        pv = preview.Preview(src, (240, 136), freeze=freeze)
        pv.draw(3)
        pv.figure.canvas.draw()
        pics.append(np.asarray(pv.figure.canvas.buffer_rgba()).astype(int))
    assert pics[0].shape == (136, 240, 4)
    assert np.abs(pics[0] - pics[1]).max() <= 2


def test_mixed_species_herd_with_padded_skeletons(tmp_path, run_cli):
    """names/parents (A, J): a horse and a fox of different joint counts, padded with "" and NaN."""
    n = 20
    parts = [sample(name, (0, n)) for name in ("horse_walk.bvh", "fox_pronk_nophalanx.bvh")]
    j = max(m.n_joints for m, _, _ in parts)
    assert len({m.n_joints for m, _, _ in parts}) == 2
    pos = np.full((2, n, j, 3), np.nan)
    names = np.full((2, j), "", dtype=object)
    parents = np.full((2, j), -1)
    for a, (m, _, _) in enumerate(parts):
        pos[a, :, :m.n_joints] = m.positions + [3.0 * a, 0, 0]
        names[a, :m.n_joints] = m.names
        parents[a, :m.n_joints] = m.skeleton.parents
    folder = tmp_path / "out"
    folder.mkdir()
    np.savez(folder / "herd.npz", positions=pos, names=names.astype(str), parents=parents,
             contacts=np.stack([s.contact for _, _, s in parts]))
    (folder / "summary.json").write_text(json.dumps({"fps": parts[0][0].fps, "n_frames": n, "animals": [
        {"name": "horse", "gaits": [{"gait": "walk", "start": 0, "end": n}]},
        {"name": "fox", "gaits": [{"gait": "pronk", "start": 0, "end": n}]}]}))
    src = sources.from_animate_dir(folder)
    for a, (m, rig, _) in enumerate(parts):
        assert list(src.feet[a]) == [rig.leg_joint(f, "extremity") for f in FEET]
        assert (src.bones[:, 0] == a).sum() == int((m.skeleton.parents >= 0).sum())
    pv = preview.Preview(src, (200, 120))
    f = 7
    pv.draw(f)
    a, k = np.nonzero(src.contacts[:, f])
    u, v, y = _projected(pv, pos[a, f, src.feet[a, k]])
    np.testing.assert_allclose(pv.support_top.get_offsets(), np.stack([u - pv.cam_u[f], v - pv.cam_v[f]], 1))
    wide = preview.Preview(src, (640, 120))
    wide.draw(f)
    assert wide.caption.get_text().endswith("2 animals: pronk 1, walk 1")
    res = run_cli("render", folder, "-o", tmp_path / "mixed.gif", "--size", "160x96", "--frames", "0:4")
    assert res.exit_code == 0, res.stderr


def test_fbx_input_renders(tmp_path, run_cli):
    pytest.importorskip("ufbx", reason="FBX input needs the ufbx package (the [fbx] extra)")
    out = tmp_path / "fbx.gif"
    res = run_cli("render", SAMPLES.parent / "tests" / "data" / "fbx" / "quad_trot_cm_yup.fbx", "-o", out,
                  "--frames", "0:4", "--size", "120x80")
    assert res.exit_code == 0, res.stderr
    with Image.open(out) as im:
        assert im.n_frames == 4 and im.size == (120, 80)


def test_render_help_imports_nothing_heavy():
    import sys
    code = ("import sys\nfrom mkmquad.cli import main\ntry:\n    main(['render', '--help'])\nexcept SystemExit:\n"
            "    pass\nprint([m for m in ('matplotlib', 'PIL', 'h5py', 'scipy') if m in sys.modules], file=sys.stderr)")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert res.stderr.strip().splitlines()[-1] == "[]", res.stderr
