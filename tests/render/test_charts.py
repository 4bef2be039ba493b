"""Charts checked by their artists (bars, labels, axes, threshold lines), not by pixels."""

from __future__ import annotations

import os
from types import SimpleNamespace

import numpy as np
import pytest

from mkmquad.analysis import gait as G
from mkmquad.core import automaton, vocabulary
from mkmquad.core.contact import SupportPhases
from mkmquad.errors import FormatError
from mkmquad.render import charts

FEET = ("LF", "RF", "LH", "RH")
FPS = 50.0


def trot_contact(stride=20, n_strides=6, duty=0.4, lead_in=3):
    """Diagonal couplets: LH with RF at phase 0, RH with LF at 0.5."""
    t = np.arange(lead_in + stride * n_strides + 2)
    phase = {"LF": 0.5, "RF": 0.0, "LH": 0.0, "RH": 0.5}
    return np.stack([np.mod((t - lead_in) / stride - phase[f], 1.0) < duty for f in FEET], axis=1)


@pytest.fixture
def case():
    c = trot_contact()
    sp = SupportPhases(c, FPS, 0.0, {"height": 0.025, "speed": 0.35, "auto": True})
    root = np.zeros((c.shape[0], 3))
    root[:, 0] = np.arange(c.shape[0]) / FPS * 1.8
    rep = G.analyse(sp, root, 0.5)
    n = c.shape[0]
    rng = np.random.default_rng(0)
    sig = SimpleNamespace(height=np.where(c, 0.01, 0.08) + 0.002 * rng.random((n, 4)),
                          speed=np.where(c, 0.05, 1.5), rest_speed=np.where(c, 0.01, 1.4), fps=FPS)
    return sp, rep, sig


def _bars(ax, foot):
    colls = [c for c in ax.collections if c.get_gid() == f"support-{foot}"]
    assert len(colls) == 1
    out = []
    for p in colls[0].get_paths():
        v = p.vertices
        out.append((round(float(v[:, 0].min()), 6), round(float(v[:, 0].max()), 6)))
    return sorted(out)


def test_footfall_bars_rows_and_axes(case):
    sp, rep, _ = case
    fig = charts.footfall_chart(sp, rep, source="sample_motions/dog_trot.bvh", pattern="digitigrade")
    ax = fig.axes[0]
    for foot in FEET:
        want = [(round(a / FPS, 6), round(b / FPS, 6)) for a, b in sp.phases(foot)]
        assert _bars(ax, foot) == want
        coll = [c for c in ax.collections if c.get_gid() == f"support-{foot}"][0]
        assert np.allclose(coll.get_facecolor()[0][:3],
                           np.array([int(charts.FOOT_COLORS[foot][i:i + 2], 16) for i in (1, 3, 5)]) / 255)
    # rows top to bottom LF RF LH RH
    ticks = sorted(zip(ax.get_yticks(), [t.get_text() for t in ax.get_yticklabels()]), reverse=True)
    assert [name for _, name in ticks] == list(FEET)
    assert ax.get_xlabel() == "time (s)"
    assert ax.get_xlim() == pytest.approx((0.0, sp.n_frames / FPS))
    # frames on the top axis
    sec = [a for a in ax.child_axes if a.get_xlabel() == "frame"]
    assert sec
    title = ax.get_title(loc="left")
    for part in ("dog_trot.bvh", "50 fps", "digitigrade", "h < 0.025 m", "v < 0.35 m/s", "trot"):
        assert part in title


def test_footfall_segment_labels(case):
    sp, rep, _ = case
    ax = charts.footfall_chart(sp, rep).axes[0]
    labels = [t for t in ax.texts if t.get_gid() == "segment-label"]
    assert [t.get_text() for t in labels] == ["trot  1.80 m/s"]
    seg = rep.segments[0]
    assert labels[0].get_position()[0] == pytest.approx((seg.start + seg.end) / 2 / FPS)
    spans = [p for p in ax.patches if p.get_gid() == "segment-span"]
    assert len(spans) == 1
    # label above the top row (LF at y = 3)
    assert labels[0].get_position()[1] > 3.4


def test_footfall_without_report_has_no_segments(case):
    sp, _, _ = case
    ax = charts.footfall_chart(sp).axes[0]
    assert not [t for t in ax.texts if t.get_gid() == "segment-label"]
    assert "50 fps" in ax.get_title(loc="left")


def test_curves_panels_and_thresholds(case):
    sp, rep, sig = case
    fig = charts.footfall_chart(sp, rep, sig)
    ax, ah, av = fig.axes[:3]
    h = [ln for ln in ah.lines if ln.get_gid() == "threshold-height"]
    v = [ln for ln in av.lines if ln.get_gid() == "threshold-speed"]
    assert len(h) == 1 and list(h[0].get_ydata()) == [0.025, 0.025]
    assert len(v) == 1 and list(v[0].get_ydata()) == [0.35, 0.35]
    for j, foot in enumerate(FEET):
        (lh,) = [ln for ln in ah.lines if ln.get_gid() == f"curve-height-{foot}"]
        (lv,) = [ln for ln in av.lines if ln.get_gid() == f"curve-speed-{foot}"]
        assert np.allclose(lh.get_ydata(), sig.height[:, j])
        assert np.allclose(lv.get_ydata(), sig.rest_speed[:, j])  # what the detector compares
        assert lh.get_color() == charts.FOOT_COLORS[foot]
    assert "height" in ah.get_ylabel() and "speed" in av.get_ylabel()
    assert av.get_xlabel() == "time (s)"
    # the threshold stays visible: the speed axis is not squashed by swing speeds
    assert av.get_ylim()[1] >= 0.35
    labels = [t.get_text() for t in ah.get_legend().get_texts()]
    assert labels[:4] == list(FEET) and labels[4] == "h = 0.025 m"


def test_frames_window_sets_xlim(case):
    sp, rep, _ = case
    ax = charts.footfall_chart(sp, rep, frames=(10, 60)).axes[0]
    assert ax.get_xlim() == pytest.approx((10 / FPS, 60 / FPS))


def test_automaton_chart_artists(case):
    _, rep, _ = case
    fig = charts.automaton_chart(rep)
    (ax,) = fig.axes
    aut = rep.automata["trot"]
    n = len(aut.cycle)
    edges = [p for p in ax.patches if (p.get_gid() or "").startswith("edge-")]
    assert len(edges) == n
    for i, state in enumerate(aut.cycle):
        for foot in FEET:
            down = bool(state & vocabulary.FOOT_BITS[foot])
            gid = f"foot-{i}-{foot}-{'down' if down else 'up'}"
            (c,) = [p for p in ax.patches if p.get_gid() == gid]
            assert (c.get_facecolor()[:3] != (1.0, 1.0, 1.0)) == down
        (t,) = [t for t in ax.texts if t.get_gid() == f"duration-{i}"]
        assert f"{aut.durations[i] * 1000:.0f} ms" in t.get_text()
        assert automaton.state_label(state) in t.get_text()
    assert [p for p in ax.patches if p.get_gid() == "entry"]
    assert "trot" in ax.get_title() and "4 states" in ax.get_title()


def test_automaton_chart_empty():
    fig = charts.automaton_chart({})
    assert "no cyclic gait" in fig.axes[0].texts[0].get_text()


@pytest.mark.parametrize("ext,magic", [(".png", b"\x89PNG"), (".svg", b"<?xml"), (".pdf", b"%PDF")])
def test_save_figure_formats(tmp_path, case, ext, magic):
    sp, rep, _ = case
    out = tmp_path / f"chart{ext}"
    charts.save_figure(charts.footfall_chart(sp, rep), out)
    assert out.read_bytes()[:5].startswith(magic)
    assert os.listdir(tmp_path) == [out.name]  # no temporary file left behind


def test_save_figure_bad_suffix(tmp_path, case):
    sp, _, _ = case
    with pytest.raises(FormatError, match="expected .png .svg .pdf"):
        charts.save_figure(charts.footfall_chart(sp), tmp_path / "chart.jpg")
    assert os.listdir(tmp_path) == []


def test_saved_chart_has_default_permissions(tmp_path, case):
    sp, _, _ = case
    out = tmp_path / "chart.png"
    mask = os.umask(0o022)
    try:
        charts.save_figure(charts.footfall_chart(sp), out)
    finally:
        os.umask(mask)
    assert (out.stat().st_mode & 0o777) == 0o644


def test_sliding_supports_are_hatched_over_their_bars(case):
    """A sliding support recorded in the thresholds (as ``analysis.slides`` records it) is
    drawn hatched exactly over its frames, on its foot's row only; no record, no hatching."""
    sp, rep, _ = case
    (s, e), = [tuple(p) for p in sp.phases("RF")[1:2]]
    thr = dict(sp.thresholds, sliding={"feet": {"LF": [], "RF": [[int(s), int(e), 1.2]], "LH": [], "RH": []}})
    slid = SupportPhases(sp.contact, FPS, 0.0, thr)
    ax = charts.footfall_chart(slid, rep).axes[0]
    hatched = [c for c in ax.collections if (c.get_gid() or "").startswith("sliding-")]
    assert [c.get_gid() for c in hatched] == ["sliding-RF"]
    v = hatched[0].get_paths()[0].vertices
    assert (round(float(v[:, 0].min()), 6), round(float(v[:, 0].max()), 6)) == (round(s / FPS, 6), round(e / FPS, 6))
    assert hatched[0].get_hatch() == "////"
    plain = charts.footfall_chart(sp, rep).axes[0]
    assert not [c for c in plain.collections if (c.get_gid() or "").startswith("sliding-")]
