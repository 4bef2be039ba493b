"""Gait tables (Hildebrand parameters) and the contact timing they impose.

A symmetrical or asymmetrical gait is described, per foot, by its **duty factor** (fraction
of the stride the foot is on the ground) and its **touchdown phase** (fraction of the stride
after the touchdown of LH, so LH = 0), plus a stride period and a speed (Hildebrand 1965,
1976).  Speed follows the **Froude number** ``Fr = v**2 / (g h)`` with ``h`` the standing hip
height, and the stride length Alexander & Jayes's (1983) relative stride
``lambda / h = 2.3 Fr**0.3`` unless the period or speed is given.

Contact rule (the ground truth): the foot ``f`` touches down at ``t = (k + phase_f) T`` and
lifts off at ``(k + phase_f + duty_f) T`` for every integer ``k``; frame ``i`` is in support
iff its time ``i / fps`` lies in ``[touchdown, liftoff)``.  Boundaries are resolved to 1e-9 of
a stride, so a frame falling exactly on a touchdown is in support and one exactly on a
lift-off is not, whatever the floating-point rounding.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from mkmquad.core.vocabulary import FEET
from mkmquad.core.vocabulary import GRAVITY
from mkmquad.errors import ValidationError

#: stride-fraction tolerance of the contact rule
EPS = 1e-9


@dataclass(frozen=True)
class Gait:
    """A gait preset.

    Attributes
    ----------
    name : str
    duty : tuple of float, (4,)
        Duty factor per foot, ``FEET`` order ``LF RF LH RH``; 1 means always on the ground.
    phase : tuple of float, (4,)
        Touchdown phase per foot in stride fractions after LH (``phase[2] == 0``).
    froude : float
        Default Froude number (speed = sqrt(Fr g h)).
    clearance : float
        Swing height of the extremity, fraction of the leg length.
    bounce : float
        Vertical dip of each girdle, fraction of humerus+radius (femur+tibia).
    bounce_mode : {'run', 'walk', 'breath'}
        ``run``: lowest at mid-stance (bouncing gaits); ``walk``: lowest when the girdle's
        feet are unloaded (vaulting gaits); ``breath``: a slow sine (standing).
    spine_flex : float
        Amplitude (degrees) of the spine's flexion, most flexed at hind touchdown.
    source : str
        Where the numbers come from.
    """

    name: str
    duty: tuple
    phase: tuple
    froude: float
    clearance: float
    bounce: float
    bounce_mode: str
    spine_flex: float
    source: str

    def __post_init__(self):
        check_gait(self)

    def duty_of(self, foot: str) -> float:
        return float(self.duty[FEET.index(foot)])

    def phase_of(self, foot: str) -> float:
        return float(self.phase[FEET.index(foot)])

    @property
    def is_stand(self) -> bool:
        return all(d >= 1.0 for d in self.duty)

    @property
    def diagonality(self) -> float:
        """Lag of the LF touchdown after LH, percent of the stride (Cartmill et al. 2002)."""
        return 100.0 * (self.phase_of("LF") % 1.0)

    def footfall_order(self) -> list:
        """Feet grouped by touchdown phase, from LH on: e.g. trot ``[["LH", "RF"], ["RH", "LF"]]``."""
        ph = {f: self.phase_of(f) % 1.0 for f in FEET}
        order = sorted(FEET, key=lambda f: (ph[f], ("LH", "RH", "LF", "RF").index(f)))
        groups = []
        for f in order:
            if groups and abs(ph[groups[-1][0]] - ph[f]) < 1e-6:
                groups[-1].append(f)
            else:
                groups.append([f])
        return groups

    def to_dict(self) -> dict:
        return {"name": self.name, "duty_factor": {f: self.duty_of(f) for f in FEET},
                "touchdown_phase": {f: self.phase_of(f) for f in FEET},
                "diagonality": self.diagonality, "footfall_order": self.footfall_order(),
                "froude": self.froude, "source": self.source}


def check_gait(g: Gait) -> None:
    if len(g.duty) != 4 or len(g.phase) != 4:
        raise ValidationError(f"gait {g.name}: expected 4 duty factors and 4 phases (LF RF LH RH)")
    for f, d in zip(FEET, g.duty):
        if not (np.isfinite(d) and 0.0 < d <= 1.0):
            raise ValidationError(f"gait {g.name}: duty factor of {f}: expected a number in (0, 1], got {d!r}")
    for f, p in zip(FEET, g.phase):
        if not (np.isfinite(p) and 0.0 <= p < 1.0):
            raise ValidationError(f"gait {g.name}: touchdown phase of {f}: expected a number in [0, 1), got {p!r}")
    if any(d >= 1.0 for d in g.duty) and not all(d >= 1.0 for d in g.duty):
        raise ValidationError(f"gait {g.name}: a duty factor of 1 (never lifted) needs all four at 1 (stand)")
    if g.bounce_mode not in ("run", "walk", "breath"):
        raise ValidationError(f"gait {g.name}: bounce_mode: expected run, walk or breath, got {g.bounce_mode!r}")


def _g(name, duty_fore, duty_hind, lf, rf, lh, rh, froude, clearance, bounce, mode, flex, source):
    return Gait(name, (duty_fore, duty_fore, duty_hind, duty_hind), (lf, rf, lh, rh), froude,
                clearance, bounce, mode, flex, source)


_HILD = "Hildebrand 1965, 1976 (duty factor > 0.5 walk, < 0.5 run)"
#: The presets; touchdown phases LF RF LH RH after LH.  See docs/synth.md for the table.
GAITS = {
    "stand": _g("stand", 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.004, "breath", 0.0,
                "all four feet planted; a slow breathing sway"),
    "walk": _g("walk", 0.65, 0.65, 0.25, 0.75, 0.0, 0.5, 0.15, 0.10, 0.012, "walk", 0.0,
               "lateral-sequence walk, diagonality 25 % (0-50 for LS walks: Cartmill et al. 2002); " + _HILD),
    "amble": _g("amble", 0.42, 0.42, 0.25, 0.75, 0.0, 0.5, 0.6, 0.12, 0.02, "run", 0.0,
                "singlefoot / running walk: walk footfall timing (diagonality 25 %) with duty factor < 0.5; " + _HILD),
    "trot": _g("trot", 0.40, 0.40, 0.5, 0.0, 0.0, 0.5, 0.9, 0.14, 0.03, "run", 0.0,
               "diagonal pairs, diagonality 50 %; " + _HILD),
    "pace": _g("pace", 0.40, 0.40, 0.0, 0.5, 0.0, 0.5, 0.9, 0.14, 0.03, "run", 0.0,
               "lateral pairs, diagonality 0 %; " + _HILD),
    "canter": _g("canter", 0.35, 0.35, 0.30, 0.60, 0.0, 0.30, 1.3, 0.16, 0.03, "run", 4.0,
                 "three-beat, right lead: LH, then RH with LF, then RF; Hildebrand 1977"),
    "transverse_gallop": _g("transverse_gallop", 0.18, 0.29, 0.45, 0.55, 0.0, 0.10, 3.0, 0.18, 0.04, "run", 10.0,
                            "footfall LH RH LF RF; duty factors fore 0.18, hind 0.29 (horse gallop "
                            "at 9-17 m/s, Witte et al. 2006); Hildebrand 1977"),
    "rotary_gallop": _g("rotary_gallop", 0.25, 0.25, 0.60, 0.50, 0.0, 0.10, 3.0, 0.18, 0.04, "run", 14.0,
                        "footfall LH RH RF LF (dogs, cheetahs); Hildebrand 1977"),
    "half_bound": _g("half_bound", 0.25, 0.30, 0.50, 0.60, 0.0, 0.0, 2.5, 0.18, 0.04, "run", 12.0,
                     "hind feet together, fore feet staggered; Hildebrand 1977"),
    "bound": _g("bound", 0.30, 0.30, 0.50, 0.50, 0.0, 0.0, 2.5, 0.18, 0.04, "run", 14.0,
                "hind pair then fore pair; Hildebrand 1977"),
    "pronk": _g("pronk", 0.35, 0.35, 0.0, 0.0, 0.0, 0.0, 1.0, 0.12, 0.05, "run", 0.0,
                "all four feet together (stotting)"),
}
GAIT_NAMES = tuple(GAITS)

#: Period of the standing sway (s); stand has no stride.
STAND_PERIOD = 2.0


def get_gait(name: str, duty=None, phases=None) -> Gait:
    """A preset, optionally with other duty factors or touchdown phases.

    Parameters
    ----------
    name : str
        One of ``GAIT_NAMES``.
    duty : sequence of float, optional
        1 value (all feet), 2 (fore, hind) or 4 (LF RF LH RH).
    phases : sequence of float, optional
        4 touchdown phases LF RF LH RH, stride fractions (taken modulo 1, relative to LH).
    """
    if name not in GAITS:
        raise ValidationError(f"gait: expected one of {', '.join(GAIT_NAMES)}, got {name!r}")
    g = GAITS[name]
    changes = {}
    if duty is not None:
        d = [float(x) for x in duty]
        if len(d) == 1:
            d = d * 4
        elif len(d) == 2:
            d = [d[0], d[0], d[1], d[1]]
        elif len(d) != 4:
            raise ValidationError(f"expected 1, 2 (fore,hind) or 4 (LF,RF,LH,RH) values, got {len(d)}",
                                  option="duty")
        changes["duty"] = tuple(d)
    if phases is not None:
        p = [float(x) for x in phases]
        if len(p) != 4 or not all(np.isfinite(p)):
            raise ValidationError(f"expected 4 numbers LF,RF,LH,RH, got {len(p)}", option="phases")
        lh = p[2]
        changes["phase"] = tuple(float((x - lh) % 1.0) for x in p)
    return replace(g, **changes) if changes else g


def stride_parameters(gait: Gait, hip_height: float, speed=None, froude=None, period=None) -> dict:
    """Speed, Froude number, stride period and length.

    Speed: ``speed`` if given, else from ``froude`` (default: the gait's) as
    ``sqrt(Fr g h)``.  Period: ``period`` if given, else Alexander & Jayes's relative stride
    length ``2.3 h Fr**0.3`` divided by the speed.  Standing: speed 0, period
    ``STAND_PERIOD`` (the sway).

    Returns
    -------
    dict
        ``speed`` (m/s), ``froude``, ``period`` (s), ``stride_length`` (m).
    """
    h = float(hip_height)
    if speed is not None and froude is not None:
        raise ValidationError("speed and froude: expected one, not both", hint="speed_or_froude")
    if gait.is_stand:
        if speed not in (None, 0, 0.0) or froude not in (None, 0, 0.0):
            raise ValidationError("gait stand: expected no speed (the feet never lift)")
        T = STAND_PERIOD if period is None else float(period)
        if not (np.isfinite(T) and T > 0):
            raise ValidationError(f"stride period: expected a positive number of seconds, got {period!r}")
        return {"speed": 0.0, "froude": 0.0, "period": T, "stride_length": 0.0}
    if speed is not None:
        v = float(speed)
        if not (np.isfinite(v) and v >= 0):
            raise ValidationError(f"speed: expected a number of m/s >= 0, got {speed!r}")
        fr = v * v / (GRAVITY * h)
    else:
        fr = gait.froude if froude is None else float(froude)
        if not (np.isfinite(fr) and fr >= 0):
            raise ValidationError(f"froude: expected a number >= 0, got {froude!r}")
        v = float(np.sqrt(fr * GRAVITY * h))
    if period is not None:
        T = float(period)
        if not (np.isfinite(T) and T > 0):
            raise ValidationError(f"stride period: expected a positive number of seconds, got {period!r}")
    else:
        if v <= 0:
            raise ValidationError(f"gait {gait.name}: speed 0 needs a stride period (stepping in place)",
                                  hint="stride_period")
        T = 2.3 * h * fr ** 0.3 / v
    return {"speed": v, "froude": fr, "period": T, "stride_length": v * T}


@dataclass(frozen=True)
class Schedule:
    """Contact timing sampled at given times, per foot (``FEET`` order).

    Attributes
    ----------
    contact : ndarray of bool, shape (N, 4)
        In support (the ground truth).
    stance : ndarray of int, shape (N, 4)
        Index ``k`` of the current stance, or of the last one before this swing.
    progress : ndarray, shape (N, 4)
        Stance progress in [0, 1] when in contact, swing progress in [0, 1) otherwise.
    """

    contact: np.ndarray
    stance: np.ndarray
    progress: np.ndarray


def schedule(gait: Gait, period: float, times) -> Schedule:
    """Sample the contact rule at ``times`` (s, shape (N,)); vectorized over times and feet."""
    t = np.asarray(times, dtype=np.float64).reshape(-1)
    duty = np.asarray(gait.duty, dtype=np.float64)
    phase = np.asarray(gait.phase, dtype=np.float64)
    if gait.is_stand:
        n = t.size
        return Schedule(np.ones((n, 4), bool), np.zeros((n, 4), np.int64), np.full((n, 4), 0.5))
    c = t[:, None] / period - phase[None, :]
    k = np.floor(c + EPS)
    w = c - k  # in [-EPS, 1 - EPS)
    contact = w < duty - EPS
    u = np.clip(w / duty, 0.0, 1.0)
    s = np.clip((w - duty) / (1.0 - duty), 0.0, 1.0)
    return Schedule(contact, k.astype(np.int64), np.where(contact, u, s))


def stance_times(gait: Gait, period: float, foot: str, k) -> tuple:
    """(touchdown, liftoff) times (s) of stance(s) ``k`` of ``foot``."""
    k = np.asarray(k, dtype=np.float64)
    td = (k + gait.phase_of(foot)) * period
    return td, td + gait.duty_of(foot) * period


def events(gait: Gait, period: float, end: float, start: float = 0.0) -> dict:
    """``{foot: [[touchdown, liftoff], ...]}`` (s, gait clock) of every stance overlapping ``[start, end)``."""
    out = {}
    for f in FEET:
        if gait.is_stand:
            out[f] = [[float(start), float(end)]]
            continue
        k = np.arange(int(np.floor(start / period)) - 1, int(np.ceil(end / period)) + 1)
        td, lo = stance_times(gait, period, f, k)
        keep = (lo > start) & (td < end)
        out[f] = [[float(a), float(b)] for a, b in zip(td[keep], lo[keep])]
    return out
