"""One set of support-detection settings, shared by every command that detects supports.

``detect-supports``, ``encode``, ``gait`` and ``plot-gait`` (and anything else that finds
support phases in a motion) take the same options and must find the same phases with
them; :class:`DetectionSettings` carries those options and :func:`detect_with` is the one
place they are applied.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass


@dataclass(frozen=True)
class DetectionSettings:
    """What the user gave for support detection (``None``: proposed from the motion).

    Attributes
    ----------
    height : float or str or None
        ``h``: metres, or relative to the leg length (``"0.06L"``, ``"6%L"``).
    speed : float or str or None
        ``v``: m/s, or relative (``"0.4L/s"``).
    ground : float or None
        Ground height (metres, Y up).
    min_phase, min_gap : float or None
        Seconds: shorter support phases are dropped, shorter gaps filled.
    pattern : str or None
        Imposed locomotion pattern (``plantigrade``, ``digitigrade``, ``unguligrade``).
    contact_levels : str or sequence of 4 float or None
        Contact level of each foot ``LF,RF,LH,RH`` (metres, Y up); default: estimated
        per foot with the floor's tilt.
    """

    height: object = None
    speed: object = None
    ground: float | None = None
    min_phase: float | None = None
    min_gap: float | None = None
    pattern: str | None = None
    contact_levels: object = None

    def given(self) -> dict:
        """The settings the user gave, by option name (``min_phase`` ...), others left out."""
        return {k: v for k, v in asdict(self).items() if v is not None}

    def to_dict(self) -> dict:
        return asdict(self)


def threshold_value(value):
    """A threshold as given on the command line: a plain number (metres, m/s) stays a float,
    a relative form (``0.06L``, ``0.4L/s``) stays text for :func:`~mkmquad.analysis.supports.parse_threshold`."""
    if value is None or isinstance(value, (int, float)):
        return value
    try:
        return float(value)
    except ValueError:
        return value


def parse_levels(value):
    """``--contact-levels``: one contact level per foot, ``LF,RF,LH,RH`` metres (text or four
    numbers), or None."""
    if value is None:
        return None
    from mkmquad.errors import ValidationError
    parts = value.split(",") if isinstance(value, str) else list(value)
    try:
        out = [float(x) for x in parts]
    except (TypeError, ValueError):
        out = []
    if len(out) != 4 or not all(abs(x) < float("inf") for x in out):
        raise ValidationError("contact levels: expected four numbers LF,RF,LH,RH (metres)",
                              expected="LF,RF,LH,RH", found=str(value), option="contact_levels")
    return out


def detect_with(motion, rig, settings: DetectionSettings | None = None):
    """Support phases and locomotion pattern of ``motion`` with the given settings.

    Parameters
    ----------
    motion : Motion
    rig : QuadrupedRig
    settings : DetectionSettings, optional

    Returns
    -------
    supports : SupportPhases
    pattern : LocomotionPattern
    """
    from mkmquad.analysis.pattern import classify_pattern
    from mkmquad.analysis.supports import detect

    s = settings or DetectionSettings()
    supports = detect(motion, rig, height=threshold_value(s.height), speed=threshold_value(s.speed),
                      ground=s.ground, min_phase=s.min_phase, min_gap=s.min_gap,
                      levels=parse_levels(s.contact_levels))
    return supports, classify_pattern(motion, rig, supports, override=s.pattern)
