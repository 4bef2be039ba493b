"""``mkmquad animate`` end to end: outputs as docs/cli.md says, determinism, bad scenes."""

from __future__ import annotations

import json
import os
import pathlib

import numpy as np
import pytest

SAMPLES = pathlib.Path(__file__).resolve().parents[2] / "sample_motions"


def scene(tmp_path, clips_dir, body: str, name="scene.toml") -> pathlib.Path:
    p = tmp_path / name
    p.write_text(body.replace("CLIPS", str(clips_dir)))
    return p


BASE = """fps = 30
duration = 3.0
[library]
clips = ["CLIPS/dog_walk.s4d", "CLIPS/dog_trot.s4d"]
[terrain]
slope = 5.0
[[animal]]
name = "rex"
speed = [[0.0, 0.8], [1.5, 2.2]]
[[animal.layer]]
clip = "CLIPS/look_left.s4d"
start = 1.0
priority = { head = 3.0 }
[[animal]]
name = "tiny"
scale = 0.7
position = [1.0, 0.0]
speed = [[0.0, 0.6]]
"""


def test_bvh_outputs_and_summary(tmp_path, clips_dir, run_cli):
    from mkmquad.formats import load_motion
    out = tmp_path / "out"
    r = run_cli("animate", scene(tmp_path, clips_dir, BASE), "-o", out)
    assert r.exit_code == 0, r.stderr
    assert sorted(os.listdir(out)) == ["rex.bvh", "summary.json", "tiny.bvh"]
    doc = json.loads((out / "summary.json").read_text())
    assert doc["fps"] == 30 and doc["n_frames"] == 91
    assert set(doc["timing"]) >= {"animals", "frames", "step_ms_per_frame"} and doc["timing"]["animals"] == 2
    for a in doc["animals"]:
        assert set(a) >= {"name", "frames", "output", "gaits", "transitions", "max_support_slide",
                          "max_terrain_error"}
        assert a["frames"] == 91 and a["output"] == f"{a['name']}.bvh"
        assert a["max_support_slide"] <= 1e-3 and a["max_terrain_error"] <= 1e-3
        m = load_motion(out / a["output"], units="m", up="y")
        assert m.n_frames == 91
    rex = doc["animals"][0]
    assert rex["transitions"] and rex["transitions"][0]["from"] == "walk" and rex["transitions"][0]["to"] == "trot"
    assert all(set(t) >= {"from", "to", "start", "end", "states"} for t in rex["transitions"])
    assert all(set(g) >= {"gait", "start", "end"} for g in rex["gaits"])


def test_npz_and_none(tmp_path, clips_dir, run_cli):
    sc = scene(tmp_path, clips_dir, BASE)
    r = run_cli("animate", sc, "-o", tmp_path / "npz", "--format", "npz")
    assert r.exit_code == 0, r.stderr
    with np.load(tmp_path / "npz" / "herd.npz") as z:
        assert z["positions"].shape[:2] == (2, 91) and z["positions"].shape[3] == 3
        assert z["contacts"].shape == (2, 91, 4) and z["contacts"].dtype == bool
        J = z["positions"].shape[2]
        assert z["names"].shape == (J,) and z["parents"].shape == (J,)
    r = run_cli("animate", sc, "-o", tmp_path / "none", "--format", "none")
    assert r.exit_code == 0, r.stderr
    assert os.listdir(tmp_path / "none") == ["summary.json"]
    doc = json.loads((tmp_path / "none" / "summary.json").read_text())
    assert doc["timing"]["step_ms_per_frame"] > 0 and all(a["output"] is None for a in doc["animals"])


def test_same_scene_same_bytes(tmp_path, clips_dir, run_cli):
    sc = scene(tmp_path, clips_dir, BASE + "[herd]\ncount = 5\nseed = 3\nscale = [0.8, 1.2]\nspread = 4.0\n")
    for fmt in ("bvh", "npz"):
        runs = []
        for k in range(2):
            out = tmp_path / f"{fmt}{k}"
            assert run_cli("animate", sc, "-o", out, "--format", fmt).exit_code == 0
            files = {}
            for f in sorted(os.listdir(out)):
                data = (out / f).read_bytes()
                if f == "summary.json":
                    doc = json.loads(data)
                    doc["timing"].pop("step_ms_per_frame")   # wall time: the one thing that varies
                    data = json.dumps(doc).encode()
                files[f] = data
            runs.append(files)
        assert runs[0] == runs[1]
        assert len(runs[0]) == (6 + 1 if fmt == "bvh" else 2)


def test_no_timing_makes_every_byte_identical(tmp_path, clips_dir, run_cli):
    """``--no-timing``: the wall-clock figure is not written, and nothing else varies."""
    turning = BASE.replace("position = [1.0, 0.0]", "position = [1.0, 0.0]\nheading = [[0.0, 10.0], [2.0, 60.0]]")
    sc = scene(tmp_path, clips_dir, turning + "[herd]\ncount = 3\nseed = 4\nscale = [0.8, 1.2]\nspread = 4.0\n")
    for fmt in ("bvh", "npz", "none"):
        runs = []
        for k in range(2):
            out = tmp_path / f"{fmt}{k}"
            r = run_cli("animate", sc, "-o", out, "--format", fmt, "--no-timing")
            assert r.exit_code == 0, r.stderr
            runs.append({f: (out / f).read_bytes() for f in sorted(os.listdir(out))})
        assert runs[0] == runs[1], fmt
        doc = json.loads(runs[0]["summary.json"])
        assert doc["timing"]["step_ms_per_frame"] is None and doc["timing"]["frames"] > 0


BAD = {
    "unknown key": (BASE.replace("fps = 30", "fps = 30\nspeed_of_light = 3"), "speed_of_light"),
    "unknown animal key": (BASE.replace('name = "tiny"', 'name = "tiny"\nwings = 2'), "wings"),
    "missing clip": (BASE.replace("dog_trot.s4d", "dog_canter.s4d"), "library.clips[1]"),
    "speed no clip covers": (BASE.replace("[[0.0, 0.6]]", "[[0.0, 0.6], [2.0, 9.0]]"), "speed"),
    "negative scale": (BASE.replace("scale = 0.7", "scale = -0.7"), "scale"),
    "rig mismatch": (BASE.replace('name = "tiny"', 'name = "tiny"\nmorphology = "CLIPS/dog_pace_nophalanx.s4d"'),
                     "morphology"),
    "heightmap with NaN": (BASE.replace("slope = 5.0", 'heightmap = "hole.npz"'), "heightmap"),
    "heading keys out of order": (BASE.replace('position = [1.0, 0.0]', 'position = [1.0, 0.0]\nheading = [[1.0, 0.0], [0.5, 90.0]]'),
                                  "heading[1][0]"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_scene_one_line_no_output(tmp_path, clips_dir, run_cli, case):
    h = np.zeros((4, 4))
    h[2, 1] = np.nan
    np.savez(tmp_path / "hole.npz", height=h, origin=np.zeros(2), spacing=np.array(1.0))
    body, key = BAD[case]
    sc = scene(tmp_path, clips_dir, body)
    out = tmp_path / "out"
    r = run_cli("animate", sc, "-o", out)
    assert r.exit_code == 1
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert str(sc) in lines[0] and key in lines[0], lines[0]
    assert "Traceback" not in r.stderr
    assert not out.exists()


def test_failure_while_writing_leaves_nothing(tmp_path, clips_dir, run_cli, monkeypatch):
    from mkmquad.formats import bvh
    calls = []

    def broken(motion, path, **kw):
        calls.append(path)
        if len(calls) == 2:
            raise OSError(28, "No space left on device", str(path))
        return real(motion, path, **kw)

    real = bvh.write
    monkeypatch.setattr(bvh, "write", broken)
    out = tmp_path / "out"
    r = run_cli("animate", scene(tmp_path, clips_dir, BASE), "-o", out)
    assert r.exit_code == 1 and len(r.stderr.strip().splitlines()) == 1
    assert not out.exists()
