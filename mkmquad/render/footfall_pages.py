"""Footfall charts of long clips: an overview strip above a readable detail window.

A 20,000-frame clip drawn on one 11-inch axis gives every support phase a fraction of a
pixel: a black band.  So a range longer than :data:`MAX_DETAIL_FRAMES` frames is cut into
detail windows of :func:`window_frames` frames (:data:`DETAIL_SECONDS` seconds, at most
:data:`MAX_DETAIL_FRAMES` frames), and each chart of such a range shows

* an **overview strip** of the whole range: per foot, the fraction of each time bin spent
  in support (opacity of the foot's colour), the gait segments as tinted spans, and the
  detail window outlined (artist gid ``detail-window``);
* the **detail window** below, drawn exactly as a short clip is (one bar per support phase).

With :data:`MAX_DETAIL_FRAMES` = 1200 frames on the default 11-inch figure (about 1000
pixels of axis at matplotlib's 100 dpi), a 4-frame support is at least 3 pixels wide.
A PNG or SVG shows the first window; a PDF has one page per window.

matplotlib is imported inside the functions.
"""

from __future__ import annotations

import numpy as np

#: seconds of motion in one detail window of a long range
DETAIL_SECONDS = 10.0
#: a range of at most this many frames is drawn whole; windows never hold more
MAX_DETAIL_FRAMES = 1200
#: time bins of the overview strip (at most; one per frame for shorter ranges)
OVERVIEW_BINS = 600
#: seconds per overview bin at least: a bin holds a few strides, so the support fraction
#: shows changes of gait and duty factor, not a moire of single steps
OVERVIEW_MIN_BIN_S = 2.0


def window_frames(fps: float) -> int:
    """Frames in one detail window: ``min(DETAIL_SECONDS * fps, MAX_DETAIL_FRAMES)`` (at least 1)."""
    return max(1, min(int(round(DETAIL_SECONDS * float(fps))), MAX_DETAIL_FRAMES))


def detail_windows(start: int, end: int, fps: float) -> list:
    """Detail windows ``[(a, b), ...]`` (half-open frames) covering ``[start, end)``.

    One window, the whole range, when it has at most :data:`MAX_DETAIL_FRAMES` frames;
    otherwise consecutive windows of :func:`window_frames` frames (the last one shorter).
    """
    start, end = int(start), int(end)
    if end - start <= MAX_DETAIL_FRAMES:
        return [(start, end)]
    w = window_frames(fps)
    edges = list(range(start, end, w)) + [end]
    return [(a, b) for a, b in zip(edges[:-1], edges[1:])]


def support_fraction(contact, start: int, end: int, n_bins: int = OVERVIEW_BINS):
    """Fraction of frames in support per time bin of ``[start, end)``.

    Parameters
    ----------
    contact : ndarray of bool, shape (F, 4)
        Feet in ``LF RF LH RH`` order.
    start, end : int
        Frames (half-open).
    n_bins : int
        At most this many bins (fewer when the range is shorter).

    Returns
    -------
    edges : ndarray of int, shape (B + 1,)
        Bin edges in frames.
    fraction : ndarray, shape (4, B)
        Support fraction of each foot in each bin (0..1).
    """
    c = np.asarray(contact[start:end], dtype=np.float64)
    n = c.shape[0]
    b = max(1, min(int(n_bins), n))
    edges = start + np.linspace(0, n, b + 1).round().astype(np.int64)
    csum = np.concatenate([np.zeros((1, 4)), np.cumsum(c, axis=0)])
    rel = edges - start
    width = np.maximum(np.diff(rel), 1)
    frac = (csum[rel[1:]] - csum[rel[:-1]]) / width[:, None]
    return edges, frac.T


def draw_overview(ax, supports, report, span, window, *, colors, tints, rows) -> None:
    """Draw the overview strip of frames ``span`` on ``ax`` with ``window`` outlined.

    Parameters
    ----------
    ax : matplotlib Axes
    supports : SupportPhases
    report : GaitReport or None
        Its segments are tinted spans (labelled when wide enough).
    span, window : (int, int)
        Frames of the whole range and of the detail window (half-open).
    colors, tints, rows : dict
        Foot colours, gait tints and the row of each foot (as the detail chart).
    """
    from matplotlib.colors import to_rgb
    from matplotlib.patches import Rectangle

    fps = float(supports.fps)
    a, b = span
    bins = min(OVERVIEW_BINS, max(1, int((b - a) / (OVERVIEW_MIN_BIN_S * fps))))
    edges, frac = support_fraction(supports.contact, a, b, bins)
    feet = ("LF", "RF", "LH", "RH")
    # One RGBA image, row r from the bottom = the foot with rows[foot] == r: its colour,
    # opaque in proportion to the time spent in support.
    img = np.ones((4, frac.shape[1], 4))
    for k, foot in enumerate(feet):
        img[rows[foot], :, :3] = to_rgb(colors[foot])
        img[rows[foot], :, 3] = frac[k]
    im = ax.imshow(img, origin="lower", aspect="auto", interpolation="nearest",
                   extent=(a / fps, b / fps, -0.5, 3.5))
    im.set_gid("overview-support")
    if report is not None:
        total = (b - a) / fps
        for seg in report.segments:
            s0, s1 = max(seg.start, a) / fps, min(seg.end, b) / fps
            if s1 <= s0:
                continue
            sp = ax.axvspan(s0, s1, ymin=0.0, ymax=1.0, facecolor=tints.get(seg.gait, "#dddddd"),
                            alpha=0.25, edgecolor="none", zorder=0)
            sp.set_gid("overview-segment")
            if s1 - s0 >= 0.08 * total:
                t = ax.text(0.5 * (s0 + s1), 3.62, seg.gait.replace("_", " "), ha="center", va="bottom",
                            fontsize=8, clip_on=True)
                t.set_gid("overview-segment-label")
    wa, wb = window
    rect = Rectangle((wa / fps, -0.55), (wb - wa) / fps, 4.1, fill=False, edgecolor="black", lw=1.4,
                     zorder=5)
    rect.set_gid("detail-window")
    ax.add_patch(rect)
    ax.set_xlim(a / fps, b / fps)
    ax.set_ylim(-0.6, 4.3)
    ax.set_yticks([rows[f] for f in feet], labels=list(feet), fontsize=7)
    bin_s = (edges[1] - edges[0]) / fps if edges.size > 1 else 1.0 / fps
    ax.set_title(f"overview: frames [{a}, {b}), {(b - a) / fps:.1f} s; opacity = time in support per "
                 f"{bin_s:.2g} s bin; box = the window below, frames [{wa}, {wb})", fontsize=8, loc="left")
    ax.tick_params(axis="x", labelsize=7)
    ax.set_xlabel("time (s)", fontsize=7, labelpad=1)


def describe_windows(span, windows, fps: float) -> str:
    """Which frames a chart shows in detail, of which range (facts; the command adds how to
    see the other windows)."""
    a, b = span
    if len(windows) <= 1:
        return f"frames [{a}, {b})"
    wa, wb = windows[0]
    return (f"frames [{wa}, {wb}) of [{a}, {b}) in detail (the first {(wb - wa) / float(fps):.3g} s window of "
            f"{len(windows)}; overview strip above)")


def save_pages(figures, path) -> int:
    """Write an iterable of figures as the pages of one PDF, atomically; returns the page count."""
    import os

    from matplotlib.backends.backend_pdf import PdfPages

    from mkmquad.formats.atomic import atomic_path

    count = 0
    with atomic_path(path) as tmp:
        with PdfPages(tmp) as pdf:
            for fig in figures:
                pdf.savefig(fig)
                count += 1
        mask = os.umask(0)
        os.umask(mask)
        os.chmod(tmp, 0o666 & ~mask)
    return count


__all__ = ["DETAIL_SECONDS", "MAX_DETAIL_FRAMES", "window_frames", "detail_windows", "support_fraction",
           "draw_overview", "describe_windows", "save_pages"]
