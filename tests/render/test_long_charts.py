"""Issue 14.1: footfall charts of long clips stay readable (overview strip + detail window,
PDF pages); measured on the drawn artists in display pixels, not on image pixels."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mkmquad.core.contact import SupportPhases
from mkmquad.render import charts, footfall_pages as pages

FEET = ("LF", "RF", "LH", "RH")


def _drawn(fig):
    """Lay the figure out as it is saved (Agg canvas, the figure's own size and dpi)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    FigureCanvasAgg(fig).draw()
    return fig


def bar_widths_px(ax, foot):
    """Display-pixel widths of the support bars of ``foot`` (their paths through transData)."""
    (coll,) = [c for c in ax.collections if c.get_gid() == f"support-{foot}"]
    out = []
    for path in coll.get_paths():
        x = ax.transData.transform(path.vertices)[:, 0]
        # the visible part: clipped by the axes box
        lo, hi = ax.bbox.x0, ax.bbox.x1
        out.append(min(x.max(), hi) - max(x.min(), lo))
    return np.array(out)


def four_frame_supports(n=20_000, fps=60.0, period=20):
    """Every foot on the ground 4 frames of every ``period`` (truth by construction)."""
    t = np.arange(n)
    offs = {"LF": 0, "RF": 10, "LH": 5, "RH": 15}
    c = np.stack([((t - offs[f]) % period) < 4 for f in FEET], axis=1)
    return SupportPhases(c, fps, 0.0, {"height": 0.03, "speed": 0.3, "auto": True})


def test_whole_20000_frame_range_on_one_axis_is_unreadable():
    """What the issue saw: the same supports drawn whole are well under 2 pixels wide."""
    sp = four_frame_supports()
    fig = _drawn(charts.footfall_chart(sp))
    assert bar_widths_px(fig.axes[0], "LF").max() < 1.0


def test_default_window_keeps_a_4_frame_support_2_pixels_wide():
    sp = four_frame_supports()
    windows = pages.detail_windows(0, sp.n_frames, sp.fps)
    assert len(windows) > 1 and windows[0] == (0, pages.window_frames(sp.fps))
    fig = _drawn(charts.footfall_chart(sp, frames=windows[0], overview=(0, sp.n_frames)))
    ax = fig.axes[0]
    assert ax.get_xlim() == pytest.approx((0.0, windows[0][1] / sp.fps))
    for foot in FEET:
        w = bar_widths_px(ax, foot)
        assert len(w) >= 10
        assert w.min() >= 2.0, foot
    # the overview strip covers the whole clip and outlines the detail window
    (ov,) = [a for a in fig.axes if any(p.get_gid() == "detail-window" for p in a.patches)]
    assert ov.get_xlim() == pytest.approx((0.0, sp.n_frames / sp.fps))
    (box,) = [p for p in ov.patches if p.get_gid() == "detail-window"]
    assert (box.get_x(), box.get_x() + box.get_width()) == pytest.approx((0.0, windows[0][1] / sp.fps))


@pytest.mark.parametrize("fps", [24.0, 60.0, 120.0, 240.0, 1000.0])
def test_window_is_readable_at_every_frame_rate(fps):
    """The window is 10 s but never more than MAX_DETAIL_FRAMES: 4 frames stay >= 2 px."""
    sp = four_frame_supports(n=20_000, fps=fps)
    window = pages.detail_windows(0, sp.n_frames, fps)[0]
    assert window[1] - window[0] <= pages.MAX_DETAIL_FRAMES
    fig = _drawn(charts.footfall_chart(sp, frames=window, overview=(0, sp.n_frames)))
    assert bar_widths_px(fig.axes[0], "RH").min() >= 2.0


def test_support_fraction_of_the_overview():
    sp = four_frame_supports(n=2000, period=20)
    edges, frac = pages.support_fraction(sp.contact, 0, 2000, n_bins=10)
    assert list(edges) == list(range(0, 2001, 200))
    assert np.allclose(frac, 4 / 20)  # 200-frame bins hold whole periods
    edges, frac = pages.support_fraction(sp.contact, 0, 10, n_bins=600)
    assert len(edges) == 11  # no more bins than frames
    assert np.array_equal(frac[0], sp.contact[:10, 0].astype(float))


def test_short_ranges_are_drawn_whole():
    assert pages.detail_windows(0, 1200, 60.0) == [(0, 1200)]
    assert pages.detail_windows(100, 1300, 240.0) == [(100, 1300)]
    w = pages.detail_windows(0, 1201, 60.0)
    assert w == [(0, 600), (600, 1200), (1200, 1201)]


# --------------------------------------------------------------------------- through the CLI

def _runs(mask):
    from mkmquad.core.contact import phases_from_mask
    return phases_from_mask(mask)


@pytest.fixture(scope="module")
def gallop_20000(tmp_path_factory):
    """A 20,000-frame synthetic rotary gallop at 40 fps: every support is 4 frames (ground truth)."""
    from mkmquad.formats import bvh
    from mkmquad.synth.generate import synthesize

    out = synthesize("dog", "rotary_gallop", fps=40.0, duration=500.0)
    motion = out.motion
    assert motion.n_frames == 20_000
    lengths = {int(b - a) for f in range(4) for a, b in _runs(out.contact[:, f])}
    assert lengths <= {2, 4}  # 4-frame supports (and a 2-frame one at a clip end)
    path = tmp_path_factory.mktemp("long") / "gallop.bvh"
    bvh.write(motion, path)
    return path


def test_cli_default_chart_of_20000_frames(run_cli, monkeypatch, tmp_path, gallop_20000):
    saved = []
    real = charts.save_figure
    monkeypatch.setattr(charts, "save_figure", lambda fig, path, **kw: (saved.append(fig), real(fig, path, **kw)))
    out = tmp_path / "gallop.png"
    res = run_cli("plot-gait", gallop_20000, "-o", out, "--json")
    assert res.exit_code == 0, res.stderr
    doc = json.loads(res.stdout)
    assert doc["n_frames"] == 20_000 and doc["frames"] == [0, 20_000]
    assert doc["windows"] == [[0, 400]] and doc["n_windows"] == 50 and doc["pages"] == 1
    assert out.stat().st_size > 0
    (fig,) = saved
    ax = _drawn(fig).axes[0]
    shown = 0
    for foot in FEET:
        ph = np.array(doc["feet"][foot]["phases"])
        four = ph[(ph[:, 1] - ph[:, 0] <= 4) & (ph[:, 0] < 400)]
        assert len(four) >= 10  # the clip has the short supports the test is about
        w = bar_widths_px(ax, foot)
        assert w.min() >= 2.0, foot
        shown += len(w)
    assert shown >= 40


def test_the_human_line_says_which_frames_are_drawn():
    text = pages.describe_windows((0, 20_000), pages.detail_windows(0, 20_000, 40.0), 40.0)
    assert text.startswith("frames [0, 400) of [0, 20000) in detail (the first 10 s window of 50")
    assert "--frames" not in text  # the command says how to see the rest (commands/plot_gait)
    assert pages.describe_windows((5, 50), [(5, 50)], 40.0) == "frames [5, 50)"


def test_cli_says_how_to_see_the_other_windows(run_cli, tmp_path, gallop_20000):
    res = run_cli("plot-gait", gallop_20000, "-o", tmp_path / "w.png", "--frames", "0:2000")
    assert res.exit_code == 0, res.stderr
    assert "frames [0, 400) of [0, 2000) in detail" in res.stderr
    assert "--frames A:B for another window, -o NAME.pdf for one page per window" in res.stderr


def test_cli_frames_window_and_pdf_pages(run_cli, tmp_path, gallop_20000):
    res = run_cli("plot-gait", gallop_20000, "-o", tmp_path / "w.svg", "--frames", "5000:5300", "--json")
    doc = json.loads(res.stdout)
    assert doc["frames"] == [5000, 5300] and doc["windows"] == [[5000, 5300]] and doc["n_windows"] == 1
    # a long --frames range: a PDF page per 400-frame window of it, each with the overview
    out = tmp_path / "gallop.pdf"
    res = run_cli("plot-gait", gallop_20000, "-o", out, "--frames", "4000:6000")
    assert res.exit_code == 0, res.stderr
    assert "5 pages, one per 400-frame window" in res.stderr
    data = out.read_bytes()
    assert data.startswith(b"%PDF")
    import re
    assert len(re.findall(rb"/Type\s*/Page[^s]", data)) == 5
