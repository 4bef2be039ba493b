"""``detect-supports``: support phases per foot (height < h and speed < v) and the locomotion pattern."""

from __future__ import annotations

from mkmquad.commands.inputs import check_output, conversion_report, load_input, load_rig, naming
from mkmquad.commands.result import CommandResult

OUTPUT_SUFFIXES = (".json", ".csv")


def supports_document(path, motion, rig, supports, pattern) -> dict:
    """The JSON document of docs/cli.md (``n_frames fps ground_height thresholds pattern feet`` ...)."""
    from mkmquad.analysis.slides import notices
    th = supports.thresholds or {}
    feet = supports.feet_dict()
    levels = th.get("contact_levels") or {}
    for foot, d in feet.items():
        # each foot's own contact reference; ground_height stays their mean
        d["contact_level"] = levels.get(foot, supports.ground_height)
    return {
        "file": str(path),
        "n_frames": motion.n_frames,
        "fps": motion.fps,
        "duration": motion.duration,
        **conversion_report(motion),
        "ground_height": supports.ground_height,
        "thresholds": supports.thresholds,
        "pattern": pattern.to_dict(),
        "feet": feet,
        "in_place": bool(th.get("in_place", False)),
        "belt_speed": float(th.get("belt_speed", 0.0)),
        "rig": rig.to_dict(),
        "warnings": list(motion.warnings) + list(pattern.warnings) + notices(supports, path),
    }


def write_csv(path, supports) -> None:
    """One row per frame: ``frame,time,LF,RF,LH,RH`` with 0/1 support flags, atomically."""
    from mkmquad.core.vocabulary import FEET
    from mkmquad.formats.atomic import atomic_write
    c = supports.contact.astype(int)
    with atomic_write(path, encoding="utf-8", newline="") as fh:
        fh.write("frame,time," + ",".join(FEET) + "\n")
        fh.writelines(f"{i},{i / supports.fps:.6f}," + ",".join(str(v) for v in row) + "\n"
                      for i, row in enumerate(c))


def write_json(path, doc) -> None:
    import json

    from mkmquad.core.jsonable import json_default
    from mkmquad.formats.atomic import atomic_write
    with atomic_write(path, encoding="utf-8") as fh:
        json.dump(doc, fh, indent=2, default=json_default)
        fh.write("\n")


def run(input, output=None, *, height=None, speed=None, ground=None, pattern=None, min_phase=None, min_gap=None,
        contact_levels=None,
        units=None, up=None, fps=None, joints=None, role_map=None, take=None) -> CommandResult:
    """Detect supports and the pattern; write ``output`` (.json document or .csv flags) when given."""
    from mkmquad.analysis.detection import DetectionSettings, detect_with
    ext = check_output(output, OUTPUT_SUFFIXES) if output is not None else None
    settings = DetectionSettings(height, speed, ground, min_phase, min_gap, pattern, contact_levels)
    with naming(input):
        motion = load_input(input, units, up, fps, joints, take)
        rig = load_rig(motion, role_map)
        supports, pat = detect_with(motion, rig, settings)
    doc = supports_document(input, motion, rig, supports, pat)
    outputs, messages, summary = (), [], []
    if output is not None:
        if ext == ".csv":
            write_csv(output, supports)
        else:
            write_json(output, doc)
        outputs = (str(output),)
        messages.append(f"wrote {output} ({motion.n_frames} frames)")
    else:
        summary = _summary(doc, supports)
    return CommandResult(doc, outputs, summary, list(doc["warnings"]), messages)


def _summary(doc, supports) -> list:
    from mkmquad.core.vocabulary import FEET
    th = doc["thresholds"]
    pat = doc["pattern"]
    auto = lambda b: "proposed" if b else "given"  # noqa: E731
    lines = [f"{doc['file']}: {doc['n_frames']} frames at {doc['fps']:g} fps; "
             f"ground {round(doc['ground_height'], 4) + 0.0:.4f} m ({'estimated' if th['ground_auto'] else 'given'})",
             f"h = {th['height']:.4f} m ({th['height_rel'] * 100:.1f} % leg, {auto(th['height_auto'])}), "
             f"v = {th['speed']:.3f} m/s ({th['speed_rel']:.2f} leg/s, {auto(th['speed_auto'])}), "
             f"leg {th['leg_length']:.3f} m, noise {th['noise'] * 1000:.2f} mm",
             f"pattern: {pat['value']} ({'detected' if pat['auto'] else 'imposed'}; "
             f"{pat['evidence']['basis']})"]
    from mkmquad.render.text_bars import legend, phase_lengths, support_bars
    bars, per_col = support_bars(supports.contact)
    lines.append(legend(per_col, doc["fps"]))
    for k, foot in enumerate(FEET):
        f = doc["feet"][foot]
        lines.append(f"  {foot} {bars[k]}  {len(f['phases']):3d} phases ({phase_lengths(f['phases'])}), "
                     f"duty {f['duty_factor']:.2f}")
    return lines
