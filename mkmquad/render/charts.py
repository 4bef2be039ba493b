"""Support-phase (footfall) charts and gait-automaton drawings.

Every function returns a :class:`matplotlib.figure.Figure` built without ``pyplot`` (no
global state, no GUI backend: the Agg canvas draws it), and :func:`save_figure` writes one
atomically as PNG, SVG or PDF.  matplotlib is imported inside the functions, so importing
this module (and starting the CLI) stays cheap.

Artists carry a ``gid`` so tests (and users) can find them without looking at pixels:

* footfall chart: ``support-LF`` ... (one bar collection per foot), ``segment-span`` /
  ``segment-label`` (gait segments), ``curve-height-LF`` ..., ``curve-speed-LF`` ...,
  ``threshold-height``, ``threshold-speed``;
* automaton chart: ``state-<i>`` (node boxes), ``foot-<i>-<foot>-down|up`` (the four feet
  of each node: filled = on the ground, as in the report's Fig. 3.6), ``edge-<i>``
  (arrow from node i to the next), ``duration-<i>``, ``entry``.
"""

from __future__ import annotations

import os

import numpy as np

from mkmquad.core.vocabulary import FEET
from mkmquad.errors import FormatError

#: one colour per foot (Okabe-Ito palette: tells apart with the common colour-vision deficiencies)
FOOT_COLORS = {"LF": "#0072B2", "RF": "#E69F00", "LH": "#009E73", "RH": "#D55E00"}
#: light backgrounds of gait segments
GAIT_TINTS = {
    "stand": "#bbbbbb", "walk": "#a6cee3", "amble": "#b2df8a", "trot": "#fdbf6f", "pace": "#cab2d6",
    "canter": "#fb9a99", "transverse_gallop": "#e31a1c", "rotary_gallop": "#ff7f00",
    "half_bound": "#6a3d9a", "bound": "#1f78b4", "pronk": "#33a02c", "unknown": "#dddddd",
}
FIGURE_SUFFIXES = (".png", ".svg", ".pdf")
#: row of each foot in the footfall chart (top to bottom: LF RF LH RH)
_ROW = {"LF": 3, "RF": 2, "LH": 1, "RH": 0}


def _fmt_threshold(thr: dict) -> str:
    parts = []
    if thr.get("height") is not None:
        parts.append(f"h < {float(thr['height']):.3f} m")
    if thr.get("speed") is not None:
        parts.append(f"v < {float(thr['speed']):.2f} m/s")
    if not parts:
        return ""
    auto = thr.get("auto")
    return ", ".join(parts) + ("" if auto is None else (" (proposed)" if auto else " (given)"))


def chart_title(source=None, fps=None, pattern=None, thresholds=None, report=None) -> str:
    """One-line title: file, fps, locomotion pattern, thresholds, dominant gait and speed."""
    parts = []
    if source:
        parts.append(os.path.basename(os.fspath(source)))
    if fps:
        parts.append(f"{float(fps):g} fps")
    if pattern:
        parts.append(str(pattern))
    t = _fmt_threshold(thresholds or {})
    if t:
        parts.append(t)
    if report is not None:
        g = report.gait.replace("_", " ")
        sp = report.speed
        parts.append(f"gait: {g}" + (f" {sp:.2f} m/s" if sp is not None else ""))
    return "  ·  ".join(parts)


def _draw_bars(ax, supports, fps, n, frames, w0, w1) -> None:
    """One row per foot, a bar per support phase the window ``[w0, w1)`` shows; sliding
    supports (``thresholds["sliding"]``) hatched over their bars."""
    sliding = ((supports.thresholds or {}).get("sliding") or {}).get("feet") or {}
    for foot in FEET:
        ph = supports.phases(foot)
        # only the phases the window shows: a long clip's pages stay small
        ph = ph[(ph[:, 1] > w0) & (ph[:, 0] < w1)] if len(ph) else ph
        spans = [(a / fps, (b - a) / fps) for a, b in ph]
        y = _ROW[foot]
        coll = ax.broken_barh(spans, (y - 0.32, 0.64), facecolors=FOOT_COLORS[foot],
                              edgecolors="none", label=foot)
        coll.set_gid(f"support-{foot}")
        # a sliding support (the paw skids over the floor while it bears weight): hatched
        # over its bar, so the chart shows where the detection counted a moving paw
        slides = [(a, b) for a, b, *_ in sliding.get(foot, []) if b > w0 and a < w1]
        if slides:
            hatch = ax.broken_barh([(a / fps, (b - a) / fps) for a, b in slides], (y - 0.32, 0.64),
                                   facecolors="none", edgecolors="white", hatch="////", linewidth=0.0)
            hatch.set_gid(f"sliding-{foot}")
    ax.set_yticks([_ROW[f] for f in FEET], labels=list(FEET))
    for lab in ax.get_yticklabels():
        lab.set_color(FOOT_COLORS[lab.get_text()])
        lab.set_fontweight("bold")
    ax.set_ylim(-0.6, 4.35)
    ax.set_ylabel("foot")
    t0, t1 = (0.0, n / fps) if frames is None else (frames[0] / fps, frames[1] / fps)
    ax.set_xlim(t0, t1 if t1 > t0 else t0 + 1.0 / fps)
    ax.grid(axis="x", color="#e5e5e5", lw=0.6)
    ax.set_axisbelow(True)


def _draw_segments(ax, report, fps, w0, w1) -> None:
    """Gait segments: shaded spans, a bracket and the gait (and speed) above the bars."""
    for seg in report.segments:
        if seg.end <= w0 or seg.start >= w1:
            continue
        # the part the window shows (a segment of a long clip may start pages earlier)
        a, b = max(seg.start, w0) / fps, min(seg.end, w1) / fps
        span = ax.axvspan(a, b, ymin=0.0, ymax=1.0, facecolor=GAIT_TINTS.get(seg.gait, "#dddddd"),
                          alpha=0.18, edgecolor="none", zorder=0)
        span.set_gid("segment-span")
        ax.plot([a, b], [3.55, 3.55], color="#444444", lw=1.0, solid_capstyle="butt",
                gid="segment-bracket")
        label = seg.gait.replace("_", " ")
        # a narrow segment gets its name only; the speed would overflow into its neighbours
        if seg.speed is not None and (b - a) >= 0.12 * (ax.get_xlim()[1] - ax.get_xlim()[0]):
            label += f"  {seg.speed:.2f} m/s"
        txt = ax.text(0.5 * (a + b), 3.72, label, ha="center", va="bottom", fontsize=9,
                      clip_on=True)
        txt.set_gid("segment-label")


def _draw_curves(axes, signals, thr, w0, w1) -> None:
    """The height and speed panels of the feet's lowest points, with the thresholds."""
    ax = axes[0]
    # the window and one frame either side (curves of a long clip are drawn where seen)
    c0, c1 = max(w0 - 1, 0), min(w1 + 1, signals.height.shape[0])
    t = np.arange(c0, c1) / float(signals.fps)
    speed = getattr(signals, "rest_speed", None)
    speed_name = "rest speed" if speed is not None else "speed"
    speed = (signals.speed if speed is None else speed)[c0:c1]
    heights = signals.height[c0:c1]
    ah, av = axes[1], axes[2]
    for j, foot in enumerate(FEET):
        ah.plot(t, heights[:, j], color=FOOT_COLORS[foot], lw=1.0, label=foot,
                gid=f"curve-height-{foot}")
        av.plot(t, speed[:, j], color=FOOT_COLORS[foot], lw=1.0, label=foot,
                gid=f"curve-speed-{foot}")
    if thr.get("height") is not None:
        h = float(thr["height"])
        ah.axhline(h, color="black", ls="--", lw=1.2, label=f"h = {h:.3f} m", gid="threshold-height")
    if thr.get("speed") is not None:
        v = float(thr["speed"])
        av.axhline(v, color="black", ls="--", lw=1.2, label=f"v = {v:.2f} m/s", gid="threshold-speed")
        # speed spikes of swinging feet would squash the threshold into the x axis
        top = max(6 * v, float(np.nanpercentile(speed, 90)) if speed.size else 0.0)
        av.set_ylim(0.0, 1.05 * top)
    # heights as the detector compares them with h: above each foot's own contact level
    per_foot = getattr(signals, "reference", "ground") == "contact level"
    ah.set_ylabel("lowest point above\nits contact level (m)" if per_foot else "height of lowest\npoint (m)")
    # an in-place clip's speeds are in the belt's frame, where the detector compares them with v
    belt = getattr(signals, "frame", "world") == "belt"
    av.set_ylabel(f"{speed_name} of lowest\npoint{' on the belt' if belt else ''} (m/s)")
    # legends above the panels: the curves fill the whole height
    for a_ in (ah, av):
        a_.legend(loc="lower right", bbox_to_anchor=(1.0, 1.0), ncol=5, fontsize=8, frameon=False,
                  borderaxespad=0.1)
    for a_ in (ah, av):
        a_.grid(color="#e5e5e5", lw=0.6)
    ax.tick_params(labelbottom=False)


def footfall_chart(supports, report=None, signals=None, *, source=None, pattern=None, title=None,
                   frames=None, width=11.0, overview=None):
    """Footfall (Hildebrand) diagram of support phases; with ``signals``, the report's Fig. 2.7.

    Parameters
    ----------
    supports : SupportPhases
        One row per foot, top to bottom ``LF RF LH RH``; a bar per support phase, hatched
        where the support slides (``thresholds["sliding"]``, :mod:`mkmquad.analysis.slides`).
    report : GaitReport, optional
        Gait segments drawn as shaded spans with their gait (and speed) above the bars.
    signals : FootSignals, optional
        Adds two panels: height of each foot's lowest point and its speed (the rest speed
        the detector compares, when the signals have one), with the ``h`` and ``v``
        thresholds of ``supports.thresholds`` as dashed lines.
    source : str, optional
        File name for the title.
    pattern : str, optional
        Locomotion pattern for the title.
    title : str, optional
        Replaces the default title (:func:`chart_title`).
    frames : (int, int), optional
        Show only frames ``[A, B)``.
    width : float
        Figure width in inches.
    overview : (int, int), optional
        Frames of a longer range to draw as an overview strip above the chart, with
        ``frames`` (the detail window) outlined in it (:mod:`mkmquad.render.footfall_pages`;
        ``fig.axes[0]`` stays the detail chart).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    fps = float(supports.fps)
    n = supports.n_frames
    thr = dict(supports.thresholds or {})
    rows = 3 if signals is not None else 1
    top = 1 if overview is not None else 0
    height = (3.4 if rows == 1 else 8.0) + (1.6 if top else 0.0)
    fig = Figure(figsize=(width, height), layout="constrained")
    ratios = ([0.8] if top else []) + ([1.25, 1, 1] if rows == 3 else [1.25])
    gs = fig.add_gridspec(len(ratios), 1, height_ratios=ratios)
    # the detail chart is created first: fig.axes[0] with or without an overview
    ax = fig.add_subplot(gs[top])
    axes = [ax] + [fig.add_subplot(gs[top + k], sharex=ax) for k in (1, 2) if rows == 3]
    w0, w1 = (0, n) if frames is None else (int(frames[0]), int(frames[1]))

    _draw_bars(ax, supports, fps, n, frames, w0, w1)

    if report is not None:
        _draw_segments(ax, report, fps, w0, w1)

    # --- frames on the top axis --------------------------------------------------------
    sec = ax.secondary_xaxis("top", functions=(lambda t: t * fps, lambda f: f / fps))
    sec.set_xlabel("frame", fontsize=9)
    sec.tick_params(labelsize=8)
    ax.set_title(title if title is not None else
                 chart_title(source, fps, pattern, thr, report), fontsize=10, loc="left")

    if signals is not None:
        _draw_curves(axes, signals, thr, w0, w1)
    axes[-1].set_xlabel("time (s)")
    if overview is not None:
        from mkmquad.render.footfall_pages import draw_overview
        draw_overview(fig.add_subplot(gs[0]), supports, report, overview, (w0, w1), colors=FOOT_COLORS,
                      tints=GAIT_TINTS, rows=_ROW)
    return fig


def _node_positions(n: int, radius: float = 1.0) -> np.ndarray:
    """Clockwise from the top: the cycle reads like a clock."""
    ang = np.pi / 2 - 2 * np.pi * np.arange(n) / max(n, 1)
    return radius * np.stack([np.cos(ang), np.sin(ang)], axis=1)


def _ring_radius(n: int) -> float:
    return 1.1 if n <= 6 else 1.1 + 0.09 * (n - 6)


def _draw_automaton(ax, aut) -> None:
    from matplotlib.patches import Circle, FancyArrowPatch, FancyBboxPatch

    from mkmquad.core.vocabulary import FOOT_BITS
    from mkmquad.core.automaton import state_label

    n = len(aut.cycle)
    radius = _ring_radius(n)
    pos = _node_positions(n, radius)
    box = 0.17  # half-size of a node glyph (data units)
    dx = 0.075
    offsets = {"LF": (-dx, dx), "RF": (dx, dx), "LH": (-dx, -dx), "RH": (dx, -dx)}
    for i, (state, (x, y)) in enumerate(zip(aut.cycle, pos)):
        patch = FancyBboxPatch((x - box, y - box), 2 * box, 2 * box, boxstyle="round,pad=0.0,rounding_size=0.05",
                               facecolor="white", edgecolor="#333333", lw=1.0, zorder=2)
        patch.set_gid(f"state-{i}")
        ax.add_patch(patch)
        for foot, (ox, oy) in offsets.items():
            down = bool(int(state) & FOOT_BITS[foot])
            c = Circle((x + ox, y + oy), 0.05, facecolor=FOOT_COLORS[foot] if down else "white",
                       edgecolor=FOOT_COLORS[foot], lw=1.4, zorder=3)
            c.set_gid(f"foot-{i}-{foot}-{'down' if down else 'up'}")
            ax.add_patch(c)
        # label outside the ring, beside the glyph, so it never covers a node or an arrow
        r = np.hypot(x, y) or 1.0
        if x / r > 0.35:
            lx, ly, ha, va = x + box + 0.05, y, "left", "center"
        elif x / r < -0.35:
            lx, ly, ha, va = x - box - 0.05, y, "right", "center"
        elif y > 0:
            lx, ly, ha, va = x, y + box + 0.04, "center", "bottom"
        else:
            lx, ly, ha, va = x, y - box - 0.04, "center", "top"
        t = ax.text(lx, ly, f"{state_label(state)}\n{aut.durations[i] * 1000:.0f} ms", ha=ha,
                    va=va, fontsize=7.5, zorder=4)
        t.set_gid(f"duration-{i}")
    if n == 1:
        return
    for i in range(n):
        p, q = pos[i], pos[(i + 1) % n]
        d = q - p
        L = float(np.hypot(*d)) or 1.0
        u = d / L
        shrink = min(box * 1.45, 0.4 * L)
        arr = FancyArrowPatch(tuple(p + u * shrink), tuple(q - u * shrink), arrowstyle="-|>",
                              mutation_scale=11, connectionstyle="arc3,rad=-0.18", color="#555555",
                              lw=1.1, zorder=1)
        arr.set_gid(f"edge-{i}")
        ax.add_patch(arr)
    # entry: the state entered when LH lands (start of the stride)
    x0, y0 = pos[0]
    ent = FancyArrowPatch((x0 - 0.6, y0), (x0 - box - 0.02, y0), arrowstyle="-|>",
                          mutation_scale=11, color="black", lw=1.3, zorder=1)
    ent.set_gid("entry")
    ax.add_patch(ent)
    ax.text(x0 - 0.63, y0, "LH lands", ha="right", va="center", fontsize=7.5)


def automaton_chart(automata, *, title=None, ncols=3):
    """Gait automata as cycles of support states (the report's Fig. 3.6).

    Parameters
    ----------
    automata : dict or GaitReport
        ``{gait: GaitAutomaton}`` (or a report's ``automata``).
    title : str, optional
    ncols : int
        Panels per row.

    Returns
    -------
    matplotlib.figure.Figure
        One panel per gait.  Each node is a support state drawn as the four feet seen from
        above (fore feet on top, left on the left; filled = on the ground), with its label
        and mean duration; arrows follow the cycle clockwise from the entry state (LH lands).
    """
    from matplotlib.figure import Figure

    if hasattr(automata, "automata"):
        automata = automata.automata
    items = list(automata.items())
    k = max(len(items), 1)
    cols = min(ncols, k)
    nrows = (k + cols - 1) // cols
    fig = Figure(figsize=(max(4.2 * cols, 6.0), 4.4 * nrows + 0.6), layout="constrained")
    if not items:
        ax = fig.add_subplot(1, 1, 1)
        ax.text(0.5, 0.5, "no cyclic gait found", ha="center", va="center", transform=ax.transAxes)
        ax.set_axis_off()
    for idx, (gait, aut) in enumerate(items):
        ax = fig.add_subplot(nrows, cols, idx + 1)
        _draw_automaton(ax, aut)
        lim = _ring_radius(len(aut.cycle)) + 0.75
        ax.set_xlim(-lim, lim)
        ax.set_ylim(-lim, lim)
        ax.set_aspect("equal")
        ax.set_axis_off()
        ax.set_title(f"{gait.replace('_', ' ')}: {len(aut.cycle)} states, period {aut.period:.2f} s\n"
                     f"{aut.support}/{aut.n_strides} strides follow this cycle", fontsize=9.5)
    fig.suptitle(title or "gait automata", fontsize=10)
    fig.supxlabel("each state: LF RF (top), LH RH (bottom); filled = foot on the ground\n"
                  "states follow clockwise from the entry (LH lands)", fontsize=8)
    return fig


def save_figure(fig, path, dpi: int = 150) -> str:
    """Write ``fig`` to ``path`` (``.png``, ``.svg`` or ``.pdf``, by suffix), atomically."""
    from mkmquad.formats.atomic import atomic_path

    ext = os.path.splitext(os.fspath(path))[1].lower()
    if ext not in FIGURE_SUFFIXES:
        raise FormatError(path, "cannot write this figure type", expected=" ".join(FIGURE_SUFFIXES),
                          found=ext or "no suffix")
    import matplotlib
    # Same figure, same bytes: fixed SVG ids, no creation date in SVG / PDF metadata.
    metadata = {".svg": {"Date": None}, ".pdf": {"CreationDate": None}}.get(ext)
    with atomic_path(path) as tmp, matplotlib.rc_context({"svg.hashsalt": "mkmquad"}):
        fig.savefig(tmp, format=ext[1:], dpi=dpi, metadata=metadata)
        # the temporary file is private (0600); a chart is for sharing: the umask's default
        mask = os.umask(0)
        os.umask(mask)
        os.chmod(tmp, 0o666 & ~mask)
    return os.fspath(path)
