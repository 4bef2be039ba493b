"""``plot-gait``: support-phase (footfall) chart, or the gait automata, as PNG, SVG or PDF.

A range longer than :data:`mkmquad.render.footfall_pages.MAX_DETAIL_FRAMES` frames is drawn
as an overview strip above a detail window of 10 s (``render/footfall_pages.py``): PNG and
SVG show the first window, a PDF has one page per window.
"""

from __future__ import annotations

from mkmquad.commands.gait import check_frames, loop_report, loop_window
from mkmquad.commands.gait_input import load_gait_input
from mkmquad.commands.inputs import check_output, naming
from mkmquad.commands.result import CommandResult

OUTPUT_SUFFIXES = (".png", ".svg", ".pdf")


def run(input, output, *, frames=None, curves=False, automaton=False, height=None, speed=None, ground=None,
        min_phase=None, min_gap=None, pattern=None,
        contact_levels=None, units=None, up=None, fps=None, joints=None, role_map=None,
        take=None) -> CommandResult:
    """Draw the chart of ``input`` into ``output``; the document says which frames were drawn
    (``frames``, ``windows``, ``pages``) and the phases (``feet``)."""
    import os

    from mkmquad.analysis.detection import DetectionSettings
    from mkmquad.analysis.gait import analyse

    ext = check_output(output, OUTPUT_SUFFIXES)
    with naming(input):
        inp = load_gait_input(input, units=units, up=up, fps=fps, joints=joints, role_map=role_map, take=take,
                              detection=DetectionSettings(height, speed, ground, min_phase, min_gap, pattern,
                                                          contact_levels),
                              need_signals=curves and not automaton, cyclic=True)
        sup = getattr(inp, "clip_supports", inp.supports)
        frames = check_frames(frames, sup.n_frames)
        if inp.cycle is None:
            report = analyse(inp.supports, inp.root, inp.hip_height, frames=frames)
        else:
            # a one-cycle clip is analysed repeated, as by `gait`; drawn in its own frames
            report = loop_report(analyse(inp.supports, inp.root, inp.hip_height, loop=True,
                                         frames=None if frames is None else loop_window(frames, inp.cycle)),
                                 inp.cycle)
    from mkmquad.render import charts, footfall_pages as pages
    span = frames or (0, sup.n_frames)
    windows = pages.detail_windows(*span, sup.fps)
    long_range = len(windows) > 1

    def chart(window):
        return charts.footfall_chart(sup, report, inp.signals, source=input, pattern=inp.pattern, frames=window,
                                     overview=span if long_range else None)

    if automaton:
        charts.save_figure(charts.automaton_chart(report, title=f"{os.path.basename(input)}: gait automata"), output)
        drawn, n_pages = [], 1
    elif long_range and ext == ".pdf":
        n_pages = pages.save_pages((chart(w) for w in windows), output)
        drawn = windows
    else:
        charts.save_figure(chart(windows[0] if long_range else frames), output)
        drawn, n_pages = windows[:1], 1
    doc = {"file": input, "output": output, "chart": "automaton" if automaton else "footfall",
           "n_frames": sup.n_frames, "fps": sup.fps, "frames": list(span), "windows": [list(w) for w in drawn],
           "n_windows": 0 if automaton else len(windows), "pages": n_pages,
           "window_frames": pages.window_frames(sup.fps) if long_range else None, "gait": report.gait,
           "speed": report.speed,
           "pattern": inp.pattern, "ground_height": float(sup.ground_height),
           "thresholds": dict(sup.thresholds or {}), "feet": sup.feet_dict(), "warnings": list(inp.warnings)}
    shown = ""
    if long_range and not automaton:
        shown = "; " + (f"{n_pages} pages, one per {pages.window_frames(sup.fps)}-frame window, overview strip on "
                        "each" if n_pages > 1 else pages.describe_windows(span, windows, sup.fps))
        if n_pages == 1 and len(windows) > 1:
            shown += "; --frames A:B for another window, -o NAME.pdf for one page per window"
    return CommandResult(doc, (str(output),), [], list(inp.warnings),
                         [f"wrote {output} (gait: {report.gait}{shown})"])
