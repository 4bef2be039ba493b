"""Joint tracks: header / header-less, separators, time column, NPZ, round trips."""

from __future__ import annotations

import numpy as np
import pytest

from mkmquad.core import Skeleton
from mkmquad.core.motion import Motion
from mkmquad.errors import FormatError
from mkmquad.formats import load_motion, save_motion, read_raw

RNG = np.random.default_rng(11)
POS = RNG.normal(size=(5, 3, 3))
NAMES = ["Hips", "Left Hand", "tail_tip"]


def _rows(sep, with_header=True, lead=None):
    out = []
    if with_header:
        cols = [f"{n}.{a}" for n in NAMES for a in "xyz"]
        out.append(sep.join(([lead] if lead else []) + cols))
    for f in range(POS.shape[0]):
        vals = [repr(float(v)) for v in POS[f].reshape(-1)]
        if lead == "time":
            vals = [repr(f / 50.0)] + vals
        elif lead == "frame":
            vals = [str(f)] + vals
        out.append(sep.join(vals))
    return "\n".join(out) + "\n"


@pytest.mark.parametrize("sep", [",", "\t", ", "])
def test_header_separators(tmp_path, sep):
    p = tmp_path / "t.csv"
    p.write_text(_rows(sep))
    raw = read_raw(p, fps=30)
    assert raw.names == NAMES
    np.testing.assert_array_equal(raw.positions, POS)


def test_spaces_separator_without_spaces_in_names(tmp_path):
    names = ["a", "b", "c"]
    text = " ".join(f"{n}.{x}" for n in names for x in "xyz") + "\n"
    text += "\n".join("  ".join(repr(float(v)) for v in POS[f].reshape(-1)) for f in range(5)) + "\n"
    p = tmp_path / "t.txt"
    p.write_text(text)
    np.testing.assert_array_equal(read_raw(p, fps=30).positions, POS)


def test_time_column_gives_fps(tmp_path):
    p = tmp_path / "t.csv"
    p.write_text(_rows(",", lead="time"))
    m = load_motion(p, units="m", up="y")
    assert m.fps == pytest.approx(50.0)
    np.testing.assert_array_equal(m.positions, POS)


def test_headerless_with_joints_and_frame_column(tmp_path):
    p = tmp_path / "t.csv"
    p.write_text(_rows(",", with_header=False, lead="frame"))
    raw = read_raw(p, joints=NAMES, fps=24)
    assert raw.fps == 24 and raw.names == NAMES
    np.testing.assert_array_equal(raw.positions, POS)
    with pytest.raises(FormatError, match="does not match the joint names"):
        read_raw(p, joints=NAMES[:2], fps=24)


def test_axis_columns_in_any_order(tmp_path):
    cols = ["b.z", "a.x", "b.x", "a.z", "a.y", "b.y"]
    p = tmp_path / "t.csv"
    p.write_text(",".join(cols) + "\n1,2,3,4,5,6\n")
    raw = read_raw(p, fps=30)
    assert raw.names == ["b", "a"]
    np.testing.assert_array_equal(raw.positions[0], [[3, 6, 1], [2, 5, 4]])


def test_write_read_csv_and_npz(tmp_path):
    m = Motion(Skeleton.flat(NAMES), 60.0, POS * 3)
    for ext in (".csv", ".npz"):
        out = tmp_path / f"o{ext}"
        save_motion(m, out)
        back = load_motion(out)
        # The file declares metres, Y up and the frame rate: nothing is guessed.
        assert back.metadata["units_guessed"] is False and back.metadata["up_guessed"] is False
        assert back.fps == 60.0 and back.names == tuple(NAMES)
        np.testing.assert_allclose(back.positions, m.positions, rtol=1e-8, atol=1e-12)


def test_no_fps_is_a_clear_error(tmp_path):
    p = tmp_path / "t.csv"
    p.write_text(_rows(","))
    from mkmquad.errors import ValidationError
    from mkmquad.commands import error_line
    with pytest.raises(ValidationError, match="the file gives no frame rate") as err:
        load_motion(p)
    # the library states the fact; the CLI line adds the option that helps
    assert err.value.hint == "fps" and "--fps" not in str(err.value)
    assert error_line(err.value) == f"mkmquad: error: {p}: the file gives no frame rate; pass --fps"


def test_bad_npz(tmp_path):
    p = tmp_path / "x.npz"
    np.savez(p, positions=np.zeros((2, 3, 3)))
    with pytest.raises(FormatError, match="missing array 'names'"):
        read_raw(p)
    p.write_bytes(b"not a zip")
    with pytest.raises(FormatError, match="not a readable .npz"):
        read_raw(p)
    np.savez(p, positions=np.zeros((2, 3, 2)), names=np.array(["a", "b", "c"]))
    with pytest.raises(FormatError, match="bad positions array"):
        read_raw(p)


def test_atomic_output_has_ordinary_permissions(tmp_path):
    import os
    m = Motion(Skeleton.flat(NAMES), 60.0, POS)
    out = tmp_path / "o.csv"
    old = os.umask(0o022)
    try:
        save_motion(m, out)
    finally:
        os.umask(old)
    assert (out.stat().st_mode & 0o777) == 0o644


def test_unit_and_up_guesses_on_every_sample_as_flat_tracks():
    """Hierarchy-less tracks of every sample, in the sample's own units and axes."""
    import json
    from mkmquad.core.motion import RawMotion, build_motion, _source_positions
    from mkmquad.formats import bvh
    from tests.conftest import SAMPLES
    paths = sorted(SAMPLES.glob("*.bvh"))
    assert len(paths) >= 15
    for path in paths:
        truth = json.loads(path.with_suffix(".expected.json").read_text())
        raw = bvh.read(path)
        pos = _source_positions(raw)
        n = len(raw.names)
        flat = RawMotion(str(path), "tracks", raw.names, -np.ones(n, dtype=int), np.zeros((n, 3)),
                         fps=raw.fps, positions=pos)
        m = build_motion(flat)
        assert (m.metadata["source_up"], m.metadata["source_units"]) == (truth["up"], truth["units"]), path.name
