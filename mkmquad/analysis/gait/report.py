"""Segments of one gait and the whole report: :func:`analyse` (``docs/gait.md``).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace

import numpy as np

from mkmquad.core.vocabulary import FEET
from mkmquad.core.automaton import support_states
from mkmquad.errors import ValidationError
from mkmquad.analysis.gait.automata import build_automaton
from mkmquad.analysis.gait.classify import (_mean_dict, Classification, DEFAULT_BANDS, GaitBands, _circ_mean,
                                            _mean_classification, gait_numbers, run_labels)
from mkmquad.analysis.gait.states import SupportSequence, run_lengths
from mkmquad.analysis.gait.strides import _speeds, _touchdowns, find_strides, froude

# --------------------------------------------------------------------------------------
# Segments and automata
# --------------------------------------------------------------------------------------

@dataclass(frozen=True)
class GaitSegment:
    """A run of frames with one gait.

    Attributes
    ----------
    start, end : int
        Frames ``[start, end)`` (absolute): whole strides, a ``stand`` run, or the window.
    gait, reason : str
    speed : float or None
        m/s: total horizontal root displacement stride by stride / total time.
    duty_factor : dict
        ``{foot: mean duty factor}`` over the segment's strides (over its frames for a
        ``stand`` or a segment without strides).
    n_strides : int
    strides : list of int
        Indices into :attr:`GaitReport.strides`.
    period, frequency : float or None
        Mean stride period (s) and its inverse (Hz).
    touchdown_phase : dict or None
        ``{foot: circular mean phase relative to LH}``.
    diagonality, fore_lag, hind_lag, pair_lag, aerial, froude : float or None
    symmetry, sequence, lead
        As in :class:`Classification`.
    fps : float
    """

    start: int
    end: int
    gait: str
    reason: str
    speed: float | None
    duty_factor: dict
    n_strides: int
    strides: list
    period: float | None
    frequency: float | None
    touchdown_phase: dict | None
    diagonality: float | None
    fore_lag: float | None
    hind_lag: float | None
    pair_lag: float | None
    aerial: float | None
    froude: float | None
    fps: float
    symmetry: str | None = None
    sequence: str | None = None
    lead: dict | None = None

    @property
    def n_frames(self) -> int:
        return self.end - self.start

    def to_dict(self) -> dict:
        d = asdict(self)
        d["start_time"] = self.start / self.fps
        d["end_time"] = self.end / self.fps
        d["duration"] = (self.end - self.start) / self.fps
        del d["fps"]
        return d


@dataclass(frozen=True)
class GaitReport:
    """Everything :func:`analyse` found.

    Attributes
    ----------
    n_frames : int
        Frames analysed (the window's length with ``frames``).
    fps : float
    frames : tuple of int or None
        The window ``(start, end)`` when one was given.
    states : SupportSequence
        Run-length support-state sequence (absolute frames).
    strides : tuple of Stride
    segments : tuple of GaitSegment
    automata : dict
        ``{gait: GaitAutomaton}`` for every cyclic gait found.
    hip_height : float or None
    has_speed : bool
        Whether root positions were given.
    bands : GaitBands
    """

    n_frames: int
    fps: float
    frames: tuple | None
    states: SupportSequence
    strides: tuple
    segments: tuple
    automata: dict
    hip_height: float | None
    has_speed: bool
    bands: GaitBands = field(default=DEFAULT_BANDS)

    @property
    def gait(self) -> str:
        """The main locomotion gait (:func:`headline_gait`)."""
        return headline_gait([(s.gait, s.n_frames, int(s.n_strides or 0)) for s in self.segments])

    @property
    def speed(self) -> float | None:
        """Speed (m/s) over the frames of the dominant gait's segments."""
        segs = [s for s in self.segments if s.gait == self.gait and s.speed is not None]
        if not segs:
            return None
        w = np.array([s.n_frames for s in segs], dtype=np.float64)
        return float(np.average([s.speed for s in segs], weights=w))

    def to_dict(self) -> dict:
        return {
            "n_frames": self.n_frames,
            "fps": self.fps,
            "frames": list(self.frames) if self.frames else None,
            "gait": self.gait,
            "speed": self.speed,
            "hip_height": self.hip_height,
            "segments": [s.to_dict() for s in self.segments],
            "strides": [s.to_dict() for s in self.strides],
            "automata": {g: a.to_dict() for g, a in self.automata.items()},
            "support_states": self.states.to_dict(),
            "bands": self.bands.to_dict(),
        }


def headline_gait(segments) -> str:
    """The clip's headline gait from ``[(gait, n_frames, n_strides), ...]``: among the
    locomotion gaits (not ``stand``, ``rest``, ``unknown``) that have a segment of at least
    two strides and cover at least 10 % of the segments' frames, the one covering the most
    frames; without any, the gait covering the most frames (``unknown`` without segments).
    A stride or two of a gait among irregular ones is no gait the clip moves in."""
    tot, run = {}, {}
    for g, nf, ns in segments:
        tot[g] = tot.get(g, 0) + nf
        run[g] = max(run.get(g, 0), ns)
    if not tot:
        return "unknown"
    total = sum(tot.values())
    moving = {g: n for g, n in tot.items() if g not in ("stand", "rest", "unknown")
              and run.get(g, 0) >= 2 and n >= 0.1 * total}
    return max((moving or tot).items(), key=lambda kv: kv[1])[0]


def _segment_from_strides(strides, idx, fps, hip_height, gait=None, reason=None, cl=None,
                          start=None, end=None) -> GaitSegment:
    ss = [strides[i] for i in idx]
    reg = [s for s in ss if s.regular]
    frames = np.array([s.n_frames for s in ss], dtype=np.float64)
    speeds = [s.speed for s in ss]
    speed = None
    if ss and all(v is not None for v in speeds):
        # distance stride by stride over total time: robust to lateral sway and curved paths
        speed = float(np.sum(np.array(speeds) * frames) / frames.sum())
    nums = dict.fromkeys(("touchdown_phase", "diagonality", "fore_lag", "hind_lag", "pair_lag"))
    if reg:
        ph = {f: float(_circ_mean([s.touchdown_phase[f] for s in reg])) for f in FEET}
        gn = gait_numbers(ph)
        nums = {"touchdown_phase": ph, **{k: float(gn[k]) for k in ("diagonality", "fore_lag",
                                                                     "hind_lag", "pair_lag")}}
    first = ss[0] if ss else None
    cl = cl or (Classification(first.gait, first.reason, first.symmetry, first.sequence, first.lead)
                if first else Classification("unknown", "no stride"))
    period = float(frames.mean() / fps) if ss else None
    return GaitSegment(
        start=ss[0].start if start is None else start, end=ss[-1].end if end is None else end,
        gait=gait or cl.gait, reason=reason or cl.reason, speed=speed,
        duty_factor=_mean_dict([s.duty_factor for s in ss]), n_strides=len(ss), strides=list(idx),
        period=period, frequency=(1.0 / period) if period else None,
        aerial=float(np.mean([s.aerial for s in ss])), froude=froude(speed, hip_height), fps=fps,
        symmetry=cl.symmetry, sequence=cl.sequence, lead=cl.lead, **nums)


def _run_segment(strides, idx, fps, hip_height, bands) -> GaitSegment:
    """Segment of consecutive strides that share one label; its reason from the mean stride."""
    ss = [strides[i] for i in idx]
    g = ss[0].run_gait
    reg = [s for s in ss if s.regular]
    if g == "unknown" or not reg:
        reasons = list(dict.fromkeys(s.reason for s in ss))
        cl = Classification("unknown", f"{len(ss)} stride(s) not classified: " + "; ".join(reasons[:3]))
        return _segment_from_strides(strides, idx, fps, hip_height, cl=cl)
    mean = _mean_classification(reg, bands)
    own = sum(s.gait == g for s in ss)
    why = f"{len(ss)} consecutive {g} stride(s) ({own} on their own); mean stride: {mean.reason}"
    if mean.gait != g:
        why += f" (the mean stride alone would say {mean.gait})"
    cl = Classification(g, why, mean.symmetry, mean.sequence, mean.lead)
    return _segment_from_strides(strides, idx, fps, hip_height, cl=cl)


def _plain_segment(c, start, end, offset, fps, root, hip_height, gait, reason) -> GaitSegment:
    """A segment without strides (stand, or nothing recognisable): numbers over its frames."""
    sub = c[start:end]
    speed = None
    if root is not None and end - start > 1:
        v = _speeds(root, np.array([start]), np.array([end - 1]), fps)
        speed = float(v[0]) if np.isfinite(v[0]) else None
    duty = {f: float(sub[:, i].mean()) if sub.size else 0.0 for i, f in enumerate(FEET)}
    aerial = float(np.mean(~sub.any(axis=1))) if sub.size else None
    return GaitSegment(start + offset, end + offset, gait, reason, speed, duty, 0, [], None, None,
                       None, None, None, None, None, aerial, froude(speed, hip_height), fps)


def _segments(c, strides, stand, offset, fps, root, hip_height, bands) -> list:
    """The whole motion cut into segments: runs of strides of one gait, stands between them
    (or one unknown segment when there is neither)."""
    nf = c.shape[0]
    segments = []
    pieces = [("stride", s.start - offset, i) for i, s in enumerate(strides)]
    pieces += [("stand", x, (x, y)) for x, y in stand]
    pieces.sort(key=lambda p: p[1])
    run = []

    def flush():
        if run:
            segments.append(_run_segment(strides, list(run), fps, hip_height, bands))
            run.clear()

    for kind, _, item in pieces:
        if kind == "stand":
            flush()
            x, y = item
            segments.append(_plain_segment(c, x, y, offset, fps, root, hip_height, "stand",
                                           f"all four feet down for {(y - x) / fps:.2f} s "
                                           f"(>= {bands.stand_min:g} s)"))
            continue
        s = strides[item]
        prev = strides[run[-1]] if run else None
        if prev is not None and (prev.run_gait != s.run_gait or prev.end != s.start):
            flush()
        run.append(item)
    flush()
    if not segments and nf:
        segments.append(_plain_segment(c, 0, nf, offset, fps, root, hip_height, "unknown",
                                       _no_stride_reason(c)))
    return segments


def _automata(segments, strides) -> dict:
    """Per gait found: the automaton of its regular strides (when they give one)."""
    automata = {}
    for g in dict.fromkeys(s.gait for s in segments):
        if g in ("stand", "unknown"):
            continue
        members = [strides[i] for seg in segments if seg.gait == g for i in seg.strides
                   if strides[i].regular]
        aut = build_automaton(g, members)
        if aut is not None:
            automata[g] = aut
    return automata


def analyse(supports, root_positions=None, hip_height=None, *, frames=None, loop: bool = False,
            bands: GaitBands = DEFAULT_BANDS) -> GaitReport:
    """Gait analysis of a motion from its support phases.

    Parameters
    ----------
    supports : SupportPhases or array_like of bool (F, 4)
        Support (contact) per frame and foot, ``FEET`` order ``LF RF LH RH``.  A bare array
        needs ``fps`` from a SupportPhases, so pass a SupportPhases unless testing.
    root_positions : array_like, (F, 3), optional
        Root (pelvis) trajectory in metres, Y up: gives speeds (m/s).  Without it every
        speed is None: the gait is found from the supports alone.
    hip_height : float, optional
        Hip height above the ground (m) for the Froude number.
    frames : (int, int), optional
        Window ``[A, B)``: one segment for the window, from the strides of the whole motion
        that lie inside it (stands, strides and run labels are found on the whole motion):
        the run label that at least two thirds of them carry, else ``unknown``. A window
        equal to a segment of the whole-motion analysis gets that segment's gait, speed and
        duty factors.
    loop : bool
        The motion is a loop repeated (a one-cycle clip analysed tiled, ``docs/gait.md``):
        a window's strides are those that *start* inside it (the loop carries them on).
    bands : GaitBands
        Classification bands (``docs/gait.md``).

    Returns
    -------
    GaitReport

    Examples
    --------
    >>> import numpy as np
    >>> from mkmquad.core.contact import SupportPhases
    >>> rep = analyse(SupportPhases(np.ones((60, 4), bool), fps=30.0))
    >>> rep.gait
    'stand'
    """
    from mkmquad.core.contact import SupportPhases

    if isinstance(supports, SupportPhases):
        c_all, fps = supports.contact, float(supports.fps)
    else:
        raise ValidationError("supports: expected a SupportPhases "
                              f"(contact (n_frames, 4) and fps), got {type(supports).__name__}")
    nf_all = c_all.shape[0]
    root_all = None
    if root_positions is not None:
        root_all = np.asarray(root_positions, dtype=np.float64)
        if root_all.shape != (nf_all, 3):
            raise ValidationError(f"root_positions: expected shape ({nf_all}, 3), got {root_all.shape}")
    if hip_height is not None and not (np.isfinite(hip_height) and hip_height > 0):
        raise ValidationError(f"hip_height: expected a positive number of metres, got {hip_height}")
    window = None
    if frames is not None:
        window = (int(frames[0]), int(frames[1]))
        if not (0 <= window[0] < window[1] <= nf_all):
            raise ValidationError(f"frames: expected A:B with 0 <= A < B <= {nf_all}, "
                                  f"got {window[0]}:{window[1]}")
    # strides, stands and run labels come from the whole clip, also for a window: a window
    # then sees the touchdown at its first frame and its edge strides' neighbours, so a
    # window equal to a segment of the whole-clip segmentation gets that segment's strides
    stand = _stand_runs(c_all, fps, bands)
    strides = find_strides(c_all, fps, root_all, hip_height, bands=bands, exclude=stand)
    strides = [replace(s, run_gait=cl.gait) for s, cl in zip(strides, run_labels(strides, bands))]

    if window is None:
        seq = SupportSequence.from_contact(c_all, fps)
        segments = _segments(c_all, strides, stand, 0, fps, root_all, hip_height, bands)
    else:
        a, b = window
        seq = SupportSequence.from_contact(c_all[a:b], fps, a)
        strides = [s for s in strides if a <= s.start < b and (loop or s.end <= b)]
        segments = [_window_segment(c_all, strides, a, b, fps, root_all, hip_height, bands)]
    automata = _automata(segments, strides)
    nf = nf_all if window is None else window[1] - window[0]
    return GaitReport(nf, fps, window, seq, tuple(strides), tuple(segments), automata,
                      None if hip_height is None else float(hip_height), root_all is not None, bands)


def _stand_runs(c, fps, bands) -> list:
    """``[(start, end)]`` of the stands: four-foot support for at least ``bands.stand_min`` s,
    or over the whole motion (no foot ever moves)."""
    nf = c.shape[0]
    st, s0, s1 = run_lengths(support_states(c))
    min_len = max(1, int(round(bands.stand_min * fps)))
    return [(int(x), int(y)) for s, x, y in zip(st, s0, s1)
            if s == 15 and (y - x >= min_len or (x == 0 and y == nf))]


def _no_stride_reason(c, a: int = 0, b: int | None = None) -> str:
    """Why frames ``[a, b)`` of the motion ``c (F, 4)`` hold no stride."""
    b = c.shape[0] if b is None else b
    w = c[a:b]
    if not w.size:
        return "no frames"
    if not w.any():
        return "no foot is ever in support"
    lifts = [f for i, f in enumerate(FEET) if not w[:, i].all()]
    lh = _touchdowns(c)[FEET.index("LH")]
    lh = lh[(lh >= a) & (lh < b)]
    if lh.size < 2:
        return f"no complete stride: LH lands {lh.size} time(s) (a stride runs from one LH touchdown " \
               f"to the next); feet that lift: {' '.join(lifts) or 'none'}"
    return "no complete stride outside the stand phases" if (a, b) == (0, c.shape[0]) else \
        "no complete stride inside the window (outside the stand phases)"


def _window_segment(c, strides, a, b, fps, root, hip_height, bands) -> GaitSegment:
    """The single segment of a window ``[a, b)`` of the motion ``c`` (whole clip), from the
    whole clip's strides that lie inside it: its gait is the run label that at least two
    thirds of them carry (all of them for a window equal to a segment), else ``unknown``."""
    if c[a:b].all():
        return _plain_segment(c, a, b, 0, fps, root, hip_height, "stand",
                              "all four feet down over the whole window")
    if not strides:
        return _plain_segment(c, a, b, 0, fps, root, hip_height, "unknown", _no_stride_reason(c, a, b))
    idx = list(range(len(strides)))
    labels = [s.run_gait for s in strides]
    count = {g: labels.count(g) for g in dict.fromkeys(labels)}
    g = max(count, key=count.get)                    # ties: the label seen first
    if len(count) == 1:
        seg = _run_segment(strides, idx, fps, hip_height, bands)
        return replace(seg, start=a, end=b)
    mixed = ", ".join(f"{k} x{n}" for k, n in count.items())
    if g != "unknown" and 3 * count[g] >= 2 * len(strides):
        mean = _mean_classification([s for s in strides if s.run_gait == g and s.regular], bands)
        cl = Classification(g, f"{count[g]}/{len(strides)} strides {g} ({mixed}); mean {g} stride: "
                            f"{mean.reason}", mean.symmetry, mean.sequence, mean.lead)
    else:
        cl = Classification("unknown", f"mixed strides in the window ({mixed}): no gait holds two "
                            "thirds of them")
    return _segment_from_strides(strides, idx, fps, hip_height, cl=cl, start=a, end=b)
