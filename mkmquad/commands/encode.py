"""``encode``: normalized encoding + support phases + locomotion pattern into an S4D file."""

from __future__ import annotations

from mkmquad.commands.inputs import check_output, conversion_report, load_input, load_rig, naming
from mkmquad.commands.result import CommandResult

OUTPUT_SUFFIXES = (".s4d",)


def run(input, output, *, height=None, speed=None, ground=None, min_phase=None, min_gap=None, pattern=None,
        contact_levels=None,
        units=None, up=None, fps=None, joints=None, role_map=None, take=None, root_motion=False) -> CommandResult:
    """Detect supports as ``detect-supports`` does, encode, write ``output``; every setting is stored."""
    from mkmquad.analysis.detection import DetectionSettings, detect_with
    from mkmquad.normalized import encode as encode_motion
    from mkmquad.normalized import s4d

    check_output(output, OUTPUT_SUFFIXES)
    with naming(input):
        motion = load_input(input, units, up, fps, joints, take)
        rig = load_rig(motion, role_map)
        det = DetectionSettings(height, speed, ground, min_phase, min_gap, pattern, contact_levels)
        supports, pat = detect_with(motion, rig, det)
        warnings = list(motion.warnings) + list(pat.warnings)
        th = supports.thresholds or {}
        if root_motion and th.get("in_place"):
            # the travel rebuilt at the belt speed: the clip encodes as if captured on the ground
            from mkmquad.analysis.cycles import with_root_motion
            from mkmquad.analysis.ground import clip_travel
            motion = with_root_motion(motion, clip_travel(motion, rig, supports))
            supports, pat = detect_with(motion, rig, det)
        elif root_motion:
            warnings.append(f"{input}: --root-motion: not an in-place cycle (the root travels at "
                            f"{th.get('root_speed', 0.0):.2f} m/s); encoded as captured")
        from mkmquad.analysis.slides import notices
        warnings += notices(supports, input)
        conv = conversion_report(motion)
        settings = {"height": height, "speed": speed, "ground": ground, "min_phase": min_phase, "min_gap": min_gap,
                    "pattern_override": pattern, "contact_levels": contact_levels,
                    "root_motion": bool(root_motion), "units_option": units, "up_option": up, "fps_option": fps,
                    "role_map": role_map, "rig_method": rig.method, "units": conv["units"], "up": conv["up"],
                    "units_guessed": conv["units_guessed"], "up_guessed": conv["up_guessed"],
                    "command": "mkmquad encode"}
        nm = encode_motion(motion, rig, supports, pat, settings=settings)
        created = s4d.write(output, nm)
    doc = s4d.summary(nm)
    doc["created"] = created
    doc["output"] = output
    doc["warnings"] = warnings
    value = nm.pattern["value"] if nm.pattern else "none"
    message = (f"wrote {output} ({nm.n_frames} frames at {nm.fps:g} fps, pattern {value}, "
               + ", ".join(f"{f} {len(supports.phases(f))} phases" for f in ("LF", "RF", "LH", "RH")) + ")")
    return CommandResult(doc, (str(output),), [], warnings, [message])
