"""``gait``: support states, strides, gait type and speed (``docs/gait.md``)."""

from __future__ import annotations

from mkmquad.commands.gait_input import load_gait_input
from mkmquad.commands.inputs import naming
from mkmquad.commands.result import CommandResult


def run(input, *, frames=None, height=None, speed=None, ground=None, min_phase=None, min_gap=None, pattern=None,
        contact_levels=None,
        units=None, up=None, fps=None, joints=None, role_map=None, take=None) -> CommandResult:
    """Analyse a motion (supports detected with the detect-supports settings) or an S4D file
    (its stored supports); ``frames`` = ``(a, b)``."""
    from mkmquad.analysis.detection import DetectionSettings
    from mkmquad.analysis.gait import analyse

    with naming(input):
        inp = load_gait_input(input, units=units, up=up, fps=fps, joints=joints, role_map=role_map, take=take,
                              cyclic=True,
                              detection=DetectionSettings(height, speed, ground, min_phase, min_gap, pattern,
                                                          contact_levels))
        clip = getattr(inp, "clip_supports", inp.supports)
        frames = check_frames(frames, clip.n_frames)
        window = frames
        if frames is not None and inp.cycle is not None:
            # a window of a loop: the same frames of the middle copy of the repeated clip
            off = int(inp.cycle["offset"])
            window = (frames[0] + off, frames[1] + off)
        report = analyse(inp.supports, inp.root, inp.hip_height, frames=window, loop=inp.cycle is not None)
    doc = {"file": input, "input": inp.kind, "pattern": inp.pattern,
           "ground_height": float(inp.supports.ground_height),
           "thresholds": dict(inp.supports.thresholds or {}), **report.to_dict(),
           "feet": inp.supports.feet_dict(), "warnings": list(inp.warnings)}
    th = inp.supports.thresholds or {}
    doc["in_place"] = bool(th.get("in_place", False))
    doc["belt_speed"] = float(th.get("belt_speed", 0.0))
    doc["cyclic"] = inp.cycle is not None
    if doc["cyclic"]:
        _untile(doc, inp.cycle)
        # supports as detect-supports finds them on the clip (the analysis saw the tiled clip)
        doc["feet"] = clip.feet_dict()
        doc["thresholds"] = dict(clip.thresholds or {})
        doc["ground_height"] = float(clip.ground_height)
        if frames is not None:
            doc["frames"] = list(frames)
            doc["n_frames"] = doc["n_frames_analysed"] = frames[1] - frames[0]
    if inp.rest is not None:
        _mark_rest(doc, inp.rest)
    return CommandResult(doc, (), text_report(input, inp, doc, report), list(inp.warnings))


def _untile(doc, cycle) -> None:
    """A one-cycle clip analysed repeated (``cycle``: frames, offset, copies): its segments,
    strides and support states in the clip's own frames, clipped to it; those outside the
    middle copy dropped."""
    n, off = int(cycle["frames"]), int(cycle["offset"])

    def clip(items):
        out = []
        for it in items:
            a, b = it["start"] - off, it["end"] - off
            if b <= 0 or a >= n - 1:
                continue
            out.append({**it, "start": max(a, 0), "end": min(b, n)})
        return out

    doc["n_frames_analysed"] = doc.get("n_frames")
    doc["n_frames"] = n
    doc["cycle"] = dict(cycle)
    every = doc.get("strides", [])
    # the strides of the loop: those that start in the middle copy (a one-stride cycle holds one)
    kept = [i for i, s in enumerate(every) if off <= s["start"] < off + n - 1]
    if not kept:
        kept = [i for i, s in enumerate(every) if s["end"] - off > 0 and s["start"] - off < n - 1]
    doc["strides"] = clip([every[i] for i in kept])
    new = {i: k for k, i in enumerate(kept)}
    segments = clip(doc.get("segments", []))
    for seg in segments:
        # indices into the strides kept; a segment counts the loop's strides, not the copies'
        if seg.get("strides"):
            seg["strides"] = [new[i] for i in seg["strides"] if i in new]
            seg["n_strides"] = len(seg["strides"])
    doc["segments"] = segments
    fps = float(doc.get("fps") or 1.0)
    doc["support_states"] = [{**r, "duration": (r["end"] - r["start"]) / fps}
                             for r in clip(doc.get("support_states", []))]


def loop_window(frames, cycle):
    """The frames of the repeated clip that a window ``frames`` (or the whole clip, None) of a
    one-cycle clip stands for: the same frames of the middle copy."""
    n, off = int(cycle["frames"]), int(cycle["offset"])
    a, b = frames if frames is not None else (0, n)
    return a + off, b + off


def loop_report(report, cycle):
    """``report`` of a repeated one-cycle clip with its segments in the clip's own frames
    (shifted to the middle copy, clipped to the clip; those outside dropped), as
    :func:`_untile` does for the JSON."""
    from dataclasses import replace
    n, off = int(cycle["frames"]), int(cycle["offset"])
    segs = tuple(replace(s, start=max(s.start - off, 0), end=min(s.end - off, n)) for s in report.segments
                 if s.end - off > 0 and s.start - off < n - 1)
    frames = None if report.frames is None else (report.frames[0] - off, report.frames[1] - off)
    return replace(report, segments=segs, frames=frames)


def _mark_rest(doc, rest) -> None:
    """Stationary segments (``stand``, ``unknown``) whose body is lowered over most of their
    frames become ``rest`` (docs/gait.md); the headline gait is recomputed."""
    import numpy as np
    from mkmquad.analysis.gait.report import headline_gait
    r = np.asarray(rest, dtype=bool)
    for seg in doc.get("segments", []):
        a, b = int(seg["start"]), int(seg["end"])
        if seg.get("gait") in ("stand", "unknown") and b > a and r[a:b].mean() >= 0.8:
            seg["gait"] = "rest"
            seg["reason"] = "stationary with the body lowered (sitting or lying): pelvis below 0.55 L"
    segs = doc.get("segments", [])
    if segs:
        doc["gait"] = headline_gait([(s["gait"], s["end"] - s["start"], int(s.get("n_strides") or 0))
                                     for s in segs])


def frames_window(text: str, n_frames: int) -> tuple:
    """``"A:B"`` -> ``(A, B)``, 0-based, half-open; ``A:`` and ``:B`` allowed; negative values
    count from the end of the motion's ``n_frames``. Whether the window lies inside the motion
    is :func:`check_frames`'s business."""
    from mkmquad.errors import ValidationError
    value = text.strip()
    if value.count(":") != 1:
        raise ValidationError("expected A:B (frames, half-open)", option="frames", found=repr(text))
    a_s, b_s = (s.strip() for s in value.split(":"))
    try:
        a = int(a_s) if a_s else 0
        b = int(b_s) if b_s else n_frames
    except ValueError:
        raise ValidationError("expected integers A:B", option="frames", found=repr(text)) from None
    return (a + n_frames if a < 0 else a), (b + n_frames if b < 0 else b)


def check_frames(frames, n_frames: int):
    """``frames`` as ``(a, b)`` (0-based, half-open) or None; it may be a function of ``n_frames``
    (the CLI's ``--frames`` counts negatives from the end)."""
    from mkmquad.errors import ValidationError
    if callable(frames):
        frames = frames(n_frames)
    if frames is not None and not (0 <= frames[0] < frames[1] <= n_frames):
        raise ValidationError("frames: expected a window inside the motion", expected=f"0 <= A < B <= {n_frames}",
                              found=f"{frames[0]}:{frames[1]}")
    return frames


def _fmt(x, spec=".2f", none="-"):
    return none if x is None else format(x, spec)


def text_report(path, inp, doc, report) -> list:
    """The text of ``mkmquad gait``: from the JSON document ``doc`` (the clip's own frames,
    also for a loop analysed repeated) and the automata of ``report``."""
    from mkmquad.core.automaton import state_label
    thr = doc.get("thresholds") or {}
    fps = float(doc["fps"])
    src = "stored supports" if inp.kind == "s4d" else (
        f"supports detected (h < {_fmt(thr.get('height'), '.3f')} m, v < {_fmt(thr.get('speed'))} m/s"
        f"{', proposed' if thr.get('auto') else ''})")
    n_clip = int(doc["cycle"]["frames"]) if doc.get("cycle") else int(doc["n_frames"])
    if not doc.get("cycle") and doc.get("frames"):
        n_clip = inp.supports.n_frames
    lines = [f"{path}: {n_clip} frames at {fps:g} fps; {src}" + (f"; {inp.pattern}" if inp.pattern else "")
             + ("; one loop (analysed repeated)" if doc.get("cycle") else "")]
    if doc.get("frames"):
        lines.append(f"window: frames [{doc['frames'][0]}, {doc['frames'][1]})")
    sp, hip = doc.get("speed"), doc.get("hip_height")
    lines.append(f"gait: {doc['gait']}" + (f", {sp:.2f} m/s" if sp is not None else "")
                 + (f" (hip height {hip:.2f} m)" if hip else ""))
    lines.append(f"{len(doc['strides'])} strides, {len(doc['support_states'])} support-state runs")
    lines.append("segments:")
    for s in doc["segments"]:
        duty = " ".join(f"{f} {x:.2f}" for f, x in s["duty_factor"].items())
        lines.append(f"  [{s['start']}, {s['end']})  {s['start'] / fps:.2f}-{s['end'] / fps:.2f} s  "
                     f"{s['gait']:<17} speed {_fmt(s['speed'])} m/s  Fr {_fmt(s['froude'])}  "
                     f"strides {s['n_strides']}  period {_fmt(s['period'])} s  duty {duty}  "
                     f"diagonality {_fmt(s['diagonality'])}  lags fore {_fmt(s['fore_lag'])} "
                     f"hind {_fmt(s['hind_lag'])} pair {_fmt(s['pair_lag'])}")
        lines.append(f"      {s['reason']}")
    for g, a in report.automata.items():
        cyc = " -> ".join(f"{state_label(st)} {d * 1000:.0f} ms" for st, d in zip(a.cycle, a.durations))
        lines.append(f"automaton {g} ({a.support}/{a.n_strides} strides): {cyc} -> (again)")
    return lines
