"""What the gait commands need from an input file: supports, pelvis trajectory, hip height, pattern."""

from __future__ import annotations

from mkmquad.commands.inputs import load_input, load_rig, suffix
from mkmquad.errors import ValidationError


class GaitInput:
    """What the gait commands need from an input file.

    Attributes
    ----------
    supports : SupportPhases
    root : ndarray (F, 3) or None
        Pelvis trajectory (m, Y up).
    hip_height : float or None
        Median height of the hips above the ground (m).
    pattern : str or None
    signals : FootSignals or None
        Only for motion files (the ``--curves`` panels).
    kind : str
        ``"motion"`` or ``"s4d"``.
    warnings : list of str
    """

    def __init__(self, supports, root=None, hip_height=None, pattern=None, signals=None, kind="motion",
                 warnings=()):
        self.supports, self.root, self.hip_height = supports, root, hip_height
        self.pattern, self.signals, self.kind, self.warnings = pattern, signals, kind, list(warnings)
        #: ``{"frames", "offset", "copies"}`` when a one-cycle clip was analysed tiled
        self.cycle = None
        #: frames (F,) where the body is stationary and lowered (sitting, lying), or None
        self.rest = None


def load_gait_input(path, *, units=None, up=None, fps=None, joints=None, role_map=None, take=None, detection=None,
                    need_signals=False, cyclic=False) -> GaitInput:
    """Supports (+ root, hip height, pattern) from a motion file or an S4D file.

    ``detection`` (:class:`~mkmquad.analysis.detection.DetectionSettings`) applies to motion
    files, as in ``detect-supports``; an S4D file holds its phases and refuses them.
    """
    from mkmquad.analysis.detection import DetectionSettings, detect_with

    detection = detection or DetectionSettings()
    if suffix(path) == ".s4d":
        given = detection.given()
        if given:
            raise ValidationError(f"support detection settings ({', '.join(given)}) apply to motion files; an S4D "
                                  "file holds its support phases and pattern already", path=path)
        return _load_s4d(path, need_signals=need_signals)
    from mkmquad.analysis.supports import foot_signals

    import numpy as np

    from mkmquad.analysis import cycles

    motion = load_input(path, units, up, fps, joints, take)
    rig = load_rig(motion, role_map)
    sup, pat = detect_with(motion, rig, detection)
    th = sup.thresholds or {}
    pel = rig.spine_index("pelvis")
    legs = th.get("leg_lengths") or {}
    hind = float(np.mean([legs.get("LH", 0.0), legs.get("RH", 0.0)])) or float(th.get("leg_length", 1.0))
    rest = cycles.rest_frames(motion.positions[:, pel], sup.ground_height, hind, motion.fps)
    cycle, analysed, asup = None, motion, sup
    loops, turn = (cycles.loop_kind(motion.positions, pel, float(th.get("leg_length", 1.0)),
                                    float(th.get("noise", 0.0))) if cyclic else (False, 0.0))
    if loops:
        # one cycle of a loop (docs/gait.md): analysed repeated, so a single stride has strides
        analysed, offset = cycles.tile(motion, pel, turn=turn)
        asup, _ = detect_with(analysed, rig, detection)
        cycle = {"frames": motion.n_frames, "offset": int(offset), "copies": cycles.TILE_COPIES}
        rest = None
    root, hip_h = root_and_hip_height(analysed, rig, asup.ground_height)
    ath = asup.thresholds or {}
    travel = None
    if ath.get("in_place"):
        # the travel rebuilt (a constant belt, or the ground frame by frame): the gait speed is
        # the ground's speed
        from mkmquad.analysis.ground import clip_travel
        travel = clip_travel(analysed, rig, asup)
        root = root - travel
    signals = (foot_signals(motion, rig, sup.ground_height,
                            floor=_floor(motion, rig, sup, travel if analysed is motion else None))
               if need_signals else None)
    from mkmquad.analysis.slides import notices
    out = GaitInput(asup, root, hip_h, pat.value, signals, "motion",
                    list(motion.warnings) + list(pat.warnings) + notices(sup, path))
    out.cycle, out.rest = cycle, rest
    out.clip_supports = sup          # detected on the clip itself (what detect-supports gives)
    return out


def _floor(motion, rig, sup, travel=None) -> dict:
    """What :func:`~mkmquad.analysis.supports.foot_signals` needs to see the feet as the
    detector did: the thresholds, and for a ground read frame by frame its travel (``travel``
    when the caller has it already: ``clip_travel(motion, rig, sup)``)."""
    th = dict(sup.thresholds or {})
    if th.get("in_place") and th.get("belt_kind") == "per_frame":
        from mkmquad.analysis.ground import clip_travel
        th["travel"] = clip_travel(motion, rig, sup) if travel is None else travel
    return th


def root_and_hip_height(motion, rig, ground):
    """Pelvis trajectory (F, 3) and the median hip height above the ground (None if not above)."""
    import numpy as np

    root = motion.positions[:, rig.spine_index("pelvis")]
    hips = [rig.leg_joint(f, "root") for f in ("LH", "RH")]
    hip_h = float(np.median(motion.positions[:, hips, 1].mean(axis=1))) - float(ground)
    return root, (hip_h if hip_h > 0 else None)


def _load_s4d(path, *, need_signals=False) -> GaitInput:
    """Stored supports and pattern; root trajectory and hips from the analytic decode."""
    from mkmquad.normalized import s4d
    from mkmquad.normalized.decode import decode_motion
    from mkmquad.normalized.model import rig_from_roles

    nm = s4d.read(path)
    sup = nm.supports
    pattern = nm.pattern.get("value") if isinstance(nm.pattern, dict) else nm.pattern
    # The source morphology reproduces the captured joints: pelvis and hips in metres.
    motion = decode_motion(nm, rotations=False)
    rig = rig_from_roles(nm.morphology.roles, motion.names, "s4d")
    root, hip_h = root_and_hip_height(motion, rig, sup.ground_height)
    signals = None
    if need_signals:
        from mkmquad.analysis.supports import foot_signals
        signals = foot_signals(motion, rig, sup.ground_height, floor=sup.thresholds)
    return GaitInput(sup, root, hip_h, pattern, signals, "s4d", ())
