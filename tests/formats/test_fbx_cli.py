"""FBX input through the command line: info, convert, detect-supports, encode, gait,
plot-gait, and the one-line errors for bad files.

Commands built by other modules are skipped (with the reason) until their module exists.
For each, the FBX export of a sample motion must give what its source BVH gives.
"""

from __future__ import annotations

import csv
import importlib.util
import json
import pathlib
import shutil

import numpy as np
import pytest

from mkmquad.formats import fbx

pytest.importorskip("ufbx", reason="FBX support needs the ufbx package (mkmquad[fbx])")

FBX_DIR = pathlib.Path(__file__).resolve().parents[1] / "data" / "fbx"
DOG_FBX = FBX_DIR / "sample_dog_walk.fbx"
DOG_BVH = FBX_DIR / "sample_dog_walk.bvh"  # centimetres, Y up: the units guess finds cm


def _need(module, command):
    if importlib.util.find_spec(module) is None:
        pytest.skip(f"`mkmquad {command}` is not built yet ({module.replace('.', '/')}.py missing)")


def _ok(res):
    assert res.exit_code == 0, res.stderr
    return res


def _one_line_error(res, path):
    assert res.exit_code == 1, (res.exit_code, res.stdout, res.stderr)
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith(f"mkmquad: error: {path}: "), lines[0]
    assert "Traceback" not in res.stderr and "internal error" not in res.stderr
    return lines[0]


def _phases(doc):
    return {foot: [tuple(p) for p in v["phases"]] for foot, v in doc["feet"].items()}


def _close_phases(a, b, tol=1):
    """Same support phases, boundaries within ``tol`` frames (positions agree to ~1e-6)."""
    assert a.keys() == b.keys()
    for foot in a:
        assert len(a[foot]) == len(b[foot]), foot
        for (s1, e1), (s2, e2) in zip(a[foot], b[foot]):
            assert abs(s1 - s2) <= tol and abs(e1 - e2) <= tol, (foot, a[foot], b[foot])


# --------------------------------------------------------------------------- info, convert

def test_info_json(run_cli):
    fbx_doc = json.loads(_ok(run_cli("info", DOG_FBX, "--json")).stdout)
    bvh_doc = json.loads(_ok(run_cli("info", DOG_BVH, "--json")).stdout)
    assert fbx_doc["format"] == "fbx"
    assert (fbx_doc["n_frames"], fbx_doc["fps"]) == (76, 30.0)
    assert (fbx_doc["units"], fbx_doc["up"]) == ("cm", "y")  # the file's own, as Blender exported dog_walk
    assert not fbx_doc["units_guessed"] and not fbx_doc["up_guessed"]
    assert sorted(fbx_doc["joints"]) == sorted(bvh_doc["joints"])
    assert fbx_doc["body_size"] == pytest.approx(bvh_doc["body_size"], rel=1e-4)
    assert fbx_doc["rig"] == bvh_doc["rig"]


def test_info_text(run_cli):
    out = _ok(run_cli("info", FBX_DIR / "chain_6100_ascii.fbx")).stdout
    assert "31 frames at 30 fps" in out and "5 joints" in out


def _read_csv(path):
    with open(path, newline="") as fh:
        rows = [r for r in csv.reader(fh) if r and not r[0].startswith("#")]
    header = rows[0]
    return header, np.array([[float(v) for v in r] for r in rows[1:]])


def test_convert_to_csv_matches_the_bvh(run_cli, tmp_path):
    a, b = tmp_path / "from_fbx.csv", tmp_path / "from_bvh.csv"
    _ok(run_cli("convert", DOG_FBX, "-o", a))
    _ok(run_cli("convert", DOG_BVH, "-o", b, "--units", "cm", "--up", "y"))
    ha, va = _read_csv(a)
    hb, vb = _read_csv(b)
    assert sorted(ha) == sorted(hb) and va.shape == vb.shape
    cols = [hb.index(h) for h in ha]
    vb = vb[:, cols]
    pos = [i for i, h in enumerate(ha) if h.endswith((".x", ".y", ".z"))]
    assert np.abs(va[:, pos] - vb[:, pos]).max() <= 1e-4 * 1.2  # 1e-4 of a ~1.2 m dog


# --------------------------------------------------------------------------- analysis commands

def test_detect_supports(run_cli):
    _need("mkmquad.cli.supports_cmd", "detect-supports")
    a = json.loads(_ok(run_cli("detect-supports", DOG_FBX, "--json")).stdout)
    b = json.loads(_ok(run_cli("detect-supports", DOG_BVH, "--json")).stdout)
    assert a["n_frames"] == b["n_frames"] == 76
    _close_phases(_phases(a), _phases(b))


def test_encode(run_cli, tmp_path):
    _need("mkmquad.cli.s4d_cmds", "encode")
    a, b = tmp_path / "fbx.s4d", tmp_path / "bvh.s4d"
    _ok(run_cli("encode", DOG_FBX, "-o", a))
    _ok(run_cli("encode", DOG_BVH, "-o", b))
    da = json.loads(_ok(run_cli("inspect", a, "--json")).stdout)
    db = json.loads(_ok(run_cli("inspect", b, "--json")).stdout)
    assert da["n_frames"] == db["n_frames"] == 76
    assert da["source"]["format"] == "fbx"
    _close_phases(_phases(da), _phases(db))


def test_gait(run_cli):
    _need("mkmquad.cli.gait_cmds", "gait")
    a = json.loads(_ok(run_cli("gait", DOG_FBX, "--json")).stdout)
    b = json.loads(_ok(run_cli("gait", DOG_BVH, "--json")).stdout)
    assert [s["gait"] for s in a["segments"]] == [s["gait"] for s in b["segments"]]


def test_plot_gait(run_cli, tmp_path):
    _need("mkmquad.cli.gait_cmds", "plot-gait")
    out = tmp_path / "dog.png"
    _ok(run_cli("plot-gait", DOG_FBX, "-o", out))
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# --------------------------------------------------------------------------- bad files

def _flipped_header(data: bytes) -> bytes:
    # Damage the first top-level records (FBXHeaderExtension, GlobalSettings ...):
    # 64 bytes of 0xFF right after the 27-byte header.
    return data[:27] + b"\xff" * 64 + data[91:]


BAD = {
    "empty.fbx": lambda d: b"",
    "truncated.fbx": lambda d: d[: len(d) // 2],
    "tiny.fbx": lambda d: d[:20],
    "flipped.fbx": _flipped_header,
    "not_fbx.fbx": lambda d: (FBX_DIR / "sample_dog_walk.bvh").read_bytes(),
    "random.fbx": lambda d: bytes(np.random.default_rng(3).integers(0, 256, 4096, dtype=np.uint8)),
}


@pytest.mark.parametrize("name", sorted(BAD))
@pytest.mark.parametrize("command", ["info", "convert"])
def test_bad_fbx_is_one_clean_line(run_cli, tmp_path, name, command):
    path = tmp_path / name
    path.write_bytes(BAD[name](DOG_FBX.read_bytes()))
    args = [command, path] + (["-o", tmp_path / "out.csv"] if command == "convert" else [])
    line = _one_line_error(run_cli(*args), path)
    expected = {"empty.fbx": "empty file", "not_fbx.fbx": "not an FBX file", "random.fbx": "not an FBX file"}
    message = line[len(f"mkmquad: error: {path}: "):]
    assert message.startswith(expected.get(name, "truncated or corrupted FBX")), message
    assert not (tmp_path / "out.csv").exists()


@pytest.mark.parametrize("command", ["detect-supports", "encode", "plot-gait"])
def test_bad_fbx_in_analysis_commands(run_cli, tmp_path, command):
    module = {"detect-supports": "mkmquad.cli.supports_cmd", "encode": "mkmquad.cli.s4d_cmds",
              "plot-gait": "mkmquad.cli.gait_cmds"}[command]
    _need(module, command)
    path = tmp_path / "cut.fbx"
    path.write_bytes(DOG_FBX.read_bytes()[:5000])
    out = tmp_path / ("out.s4d" if command == "encode" else "out.png")
    args = [command, path] + ([] if command == "detect-supports" else ["-o", out])
    _one_line_error(run_cli(*args), path)
    assert not out.exists()


def test_unknown_take_via_api_names_the_takes():
    with pytest.raises(Exception) as exc:
        fbx.read(FBX_DIR / "chain_6100_ascii.fbx", take="Trot")
    assert "expected one of 'Walk', 'Stand'" in str(exc.value)


def test_missing_ufbx_via_cli(run_cli, monkeypatch, tmp_path):
    monkeypatch.setattr(fbx.reader, "_have_ufbx", lambda: False)
    res = run_cli("info", DOG_FBX)
    assert res.exit_code == 1
    assert res.stderr.strip() == "mkmquad: error: FBX support needs the ufbx package: pip install 'mkmquad[fbx]'"


def test_fbx_with_odd_suffix_case(run_cli, tmp_path):
    path = tmp_path / "DOG.FBX"
    shutil.copy(DOG_FBX, path)
    doc = json.loads(_ok(run_cli("info", path, "--json")).stdout)
    assert doc["n_frames"] == 76


def test_take_and_unit_overrides_reach_the_fbx_reader(run_cli, tmp_path):
    """--take picks the animation stack; --units/--up are applied once, by the FBX reader."""
    import json
    from tests.conftest import DATA
    src = DATA / "fbx" / "chain_6100_ascii.fbx"
    walk = json.loads(run_cli("info", src, "--json").stdout)
    stand = json.loads(run_cli("info", src, "--take", "Stand", "--json").stdout)
    assert walk["n_frames"] == 31 and stand["n_frames"] == 16
    res = run_cli("info", src, "--take", "Nope")
    assert res.exit_code == 1 and "Nope" in res.stderr
    m = run_cli("convert", src, "-o", tmp_path / "m.csv")
    cm = run_cli("convert", src, "-o", tmp_path / "cm.csv", "--units", "cm")
    assert m.exit_code == 0 and cm.exit_code == 0
    from mkmquad.formats import load_motion
    a = load_motion(tmp_path / "m.csv").positions
    b = load_motion(tmp_path / "cm.csv").positions
    # The file says inches; calling it centimetres scales every position by 0.01 / 0.0254.
    import numpy as np
    np.testing.assert_allclose(b, a * (0.01 / 0.0254), rtol=1e-7, atol=1e-12)  # CSV keeps 9 digits
