"""Strides: one LH touchdown to the next; duty factors, phases, lags, period, speed, Froude.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from mkmquad.core.vocabulary import FEET, GRAVITY
from mkmquad.core.automaton import support_states
from mkmquad.errors import ValidationError
from mkmquad.analysis.gait.classify import (Classification, DEFAULT_BANDS, GaitBands, _circ,
                                            classify_gait, gait_numbers)
from mkmquad.analysis.gait.states import run_lengths

# --------------------------------------------------------------------------------------
# Strides
# --------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Stride:
    """One stride: from a touchdown of LH to the next (frames ``[start, end)``).

    Attributes
    ----------
    start, end : int
        Frames (absolute).
    period, frequency : float
        Seconds, Hz.
    duty_factor : dict
        ``{foot: fraction of the stride in support}``.
    touchdown_phase : dict
        ``{foot: phase of its touchdown relative to LH}`` (None when the foot does not touch
        down exactly once in the stride).
    touchdowns : dict
        ``{foot: number of touchdowns in the stride}``.
    regular : bool
        Every foot touches down exactly once: the stride is a gait cycle.
    diagonality, fore_lag, hind_lag, pair_lag : float or None
        See :func:`gait_numbers`.
    aerial : float
        Fraction of the stride with no foot down.
    speed : float or None
        m/s, horizontal root displacement over the stride / period.
    froude : float or None
        ``speed² / (g · hip height)``.
    states : tuple of int
        The support states of the stride in order (its run-length sequence).
    gait, reason, symmetry, sequence, lead
        From :func:`classify_gait` on this stride alone.
    run_gait : str or None
        The run-level label (see ``GaitBands.smooth``) that segments are built from.
    """

    start: int
    end: int
    period: float
    frequency: float
    duty_factor: dict
    touchdown_phase: dict
    touchdowns: dict
    regular: bool
    diagonality: float | None
    fore_lag: float | None
    hind_lag: float | None
    pair_lag: float | None
    aerial: float
    speed: float | None
    froude: float | None
    states: tuple
    durations: tuple
    gait: str
    reason: str
    symmetry: str | None = None
    sequence: str | None = None
    lead: dict | None = None
    run_gait: str | None = None

    @property
    def n_frames(self) -> int:
        return self.end - self.start

    def to_dict(self) -> dict:
        d = asdict(self)
        d["states"] = [int(s) for s in self.states]
        d["durations"] = [float(x) for x in self.durations]
        return d


def _touchdowns(contact) -> list:
    """Per foot, the frames where it lands (False -> True); frame 0 never counts."""
    c = np.asarray(contact, dtype=bool)
    rise = c[1:] & ~c[:-1]
    return [np.flatnonzero(rise[:, j]) + 1 for j in range(4)]


def _speeds(root, starts, ends, fps):
    """Horizontal (XZ, Y up) chord speed of the root from each start to each end frame."""
    if root is None:
        return None
    e = np.minimum(ends, root.shape[0] - 1)
    d = root[e][:, [0, 2]] - root[starts][:, [0, 2]]
    dt = (e - starts) / fps
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(dt > 0, np.linalg.norm(d, axis=1) / np.where(dt > 0, dt, 1), np.nan)


def _touchdown_phases(tds, a, b, n, bands: GaitBands = DEFAULT_BANDS):
    """Per stride ``[a, b)`` (``n`` frames) and foot: the number of touchdowns and the phase
    of the first one, ``(S, 4)`` each.

    A foot that lands once inside the stride, clear of its ends, is counted there.  A foot
    that lands *with* LH (trot, bound, pronk: within ``sync + guard`` of the stride's ends,
    :class:`GaitBands`) is looked for in a one-stride window centred on its typical phase
    instead, so that it does not flip between strides when detection puts it a frame
    before or after LH; so is a foot that lands zero or two times inside the stride.  The
    typical phase is local: the circular mean of the foot's touchdown phases in the stride
    and the ``smooth // 2`` strides either side, so that in a clip that changes gait (walk,
    then bound) it follows the gait of the stride, not the mean of the whole clip.
    """
    reach = max(int(bands.smooth), 1) // 2
    edge = np.maximum(bands.sync, 0.5 / n) + bands.guard
    counts = np.zeros((a.size, 4), dtype=np.int64)
    phase = np.zeros((a.size, 4))
    idx = np.arange(a.size)
    for j, t in enumerate(tds):
        if t.size == 0:
            continue
        k = np.searchsorted(a, t, side="right") - 1
        ok = (k >= 0) & (t < b[np.maximum(k, 0)])
        # unit phasors of the touchdowns inside each stride, summed per stride and then over
        # the neighbourhood of each stride (a sliding sum over stride indices)
        z = np.zeros(a.size, dtype=np.complex128)
        np.add.at(z, k[ok], np.exp(2j * np.pi * (t[ok] - a[k[ok]]) / n[k[ok]]))
        cz = np.concatenate(([0], np.cumsum(z)))
        zs = cz[np.minimum(idx + reach + 1, a.size)] - cz[np.maximum(idx - reach, 0)]
        m = np.zeros(a.size) if j == FEET.index("LH") else _circ(np.angle(zs) / (2 * np.pi))
        lo = a + (m - 0.5) * n
        i0 = np.searchsorted(t, lo, side="left")
        centred = np.searchsorted(t, lo + n, side="left") - i0
        centred_phase = _circ((t[np.minimum(i0, t.size - 1)] - a) / n)
        # inside the stride itself
        r0 = np.searchsorted(t, a, side="left")
        inside = np.searchsorted(t, b, side="left") - r0
        inside_phase = (t[np.minimum(r0, t.size - 1)] - a) / n
        own = (j != FEET.index("LH")) & (inside == 1) & (inside_phase >= edge) & (inside_phase <= 1.0 - edge)
        counts[:, j] = np.where(own, 1, centred)
        phase[:, j] = np.where(own, inside_phase, centred_phase)
    return counts, phase


def find_strides(contact, fps: float, root_positions=None, hip_height=None, *, offset: int = 0,
                 bands: GaitBands = DEFAULT_BANDS, exclude=()) -> list:
    """Strides of a motion and their numbers, each classified.

    Parameters
    ----------
    contact : array_like of bool, (F, 4)
    fps : float
    root_positions : array_like, (F, 3), optional
        Metres, Y up; gives the speed and Froude number.
    hip_height : float, optional
        Metres; gives the Froude number.
    offset : int
        Absolute frame number of ``contact[0]`` (for a window).
    bands : GaitBands
    exclude : sequence of (start, end)
        Frame intervals (relative to ``contact``) no stride may overlap (``stand`` runs).

    Returns
    -------
    list of Stride
    """
    c = np.asarray(contact, dtype=bool)
    nf = c.shape[0]
    tds = _touchdowns(c)
    ref = tds[FEET.index("LH")]
    if ref.size < 2:
        return []
    a, b = ref[:-1], ref[1:]
    keep = np.ones(a.size, dtype=bool)
    for s, e in exclude:
        keep &= (b <= s) | (a >= e)
    a, b = a[keep], b[keep]
    if a.size == 0:
        return []
    n = (b - a).astype(np.float64)
    cum = np.concatenate((np.zeros((1, 4), np.int64), np.cumsum(c, axis=0)))
    duty = (cum[b] - cum[a]) / n[:, None]
    counts, phase = _touchdown_phases(tds, a, b, n, bands)
    regular = np.all(counts == 1, axis=1)
    states = support_states(c)
    flight = np.concatenate(([0], np.cumsum(states == 0)))
    aerial = (flight[b] - flight[a]) / n
    root = None if root_positions is None else np.asarray(root_positions, dtype=np.float64)
    if root is not None and root.shape != (nf, 3):
        raise ValidationError(f"root_positions: expected shape ({nf}, 3), got {root.shape}")
    speed = _speeds(root, a, b, fps)
    nums = gait_numbers({f: phase[:, i] for i, f in enumerate(FEET)})
    out = []
    for k in range(a.size):
        s_k, e_k = int(a[k]), int(b[k])
        st, ss, se = run_lengths(states[s_k:e_k])
        ph = {f: (float(phase[k, i]) if counts[k, i] == 1 else None) for i, f in enumerate(FEET)}
        df = {f: float(duty[k, i]) for i, f in enumerate(FEET)}
        v = None if speed is None or not np.isfinite(speed[k]) else float(speed[k])
        fr = froude(v, hip_height)
        if regular[k]:
            cl = classify_gait(ph, df, n[k], bands)
            num = {key: float(nums[key][k]) for key in ("diagonality", "fore_lag", "hind_lag", "pair_lag")}
        else:
            odd = ", ".join(f"{f} {int(counts[k, i])}" for i, f in enumerate(FEET) if counts[k, i] != 1)
            cl = Classification("unknown", f"irregular stride: touchdowns {odd} (expected one per foot)")
            num = dict.fromkeys(("diagonality", "fore_lag", "hind_lag", "pair_lag"))
        out.append(Stride(
            start=s_k + offset, end=e_k + offset, period=n[k] / fps, frequency=fps / n[k],
            duty_factor=df, touchdown_phase=ph,
            touchdowns={f: int(counts[k, i]) for i, f in enumerate(FEET)}, regular=bool(regular[k]),
            aerial=float(aerial[k]), speed=v, froude=fr,
            states=tuple(int(x) for x in st), durations=tuple(float(x) for x in (se - ss) / fps),
            gait=cl.gait, reason=cl.reason, symmetry=cl.symmetry, sequence=cl.sequence, lead=cl.lead,
            **num))
    return out


def froude(speed, hip_height) -> float | None:
    """Froude number ``v² / (g · h)`` (Alexander & Jayes 1983); None without both inputs."""
    if speed is None or hip_height is None or not hip_height > 0:
        return None
    return float(speed) ** 2 / (GRAVITY * float(hip_height))
