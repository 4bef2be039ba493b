"""Gait classification: bands from the literature turn stride numbers into a gait name.

Every rule and its source: ``docs/gait.md``; ``unknown`` when a value is ambiguous.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from mkmquad.core.vocabulary import FEET
from mkmquad.analysis.gait.states import _SIDE

# --------------------------------------------------------------------------------------
# Classification bands
# --------------------------------------------------------------------------------------

@dataclass(frozen=True)
class GaitBands:
    """Bands that turn stride numbers into gait names (fractions of the stride).

    Every default and its source is in ``docs/gait.md``.  A value closer than ``guard`` to a
    band boundary makes the stride ``unknown`` instead of picking a side.

    Attributes
    ----------
    symmetric_min : float
        Both the fore lag and the hind lag (left-right touchdown offsets within a girdle,
        0..0.5) at least this: a symmetrical gait (left and right feet half a stride apart
        within 10 % of the stride).
    asymmetric_max : float
        A girdle lag below this: an asymmetrical gait.  Between the two: ``unknown``.
    pace_max : float
        Diagonality (limb phase) within this of 0 (or 1): lateral couplets, a pace.
    trot_min, trot_max : float
        Diagonality inside: diagonal couplets, a trot.
    walk_duty : float
        Singlefoot gaits: mean hind duty factor at least this is a walk, below it an amble.
    sync : float
        Two touchdowns closer than this (or than half a frame, whichever is larger) land
        "together" (bound, pronk, half-bound, the canter's diagonal).
    guard : float
        Half-width of the ambiguous zone around each boundary.
    stand_min : float
        Seconds of uninterrupted four-foot support that make a ``stand`` segment.
    smooth : int
        Run-level classification: each stride is labelled from the mean numbers of up to
        ``smooth`` consecutive regular strides centred on it (1: every stride alone).  A
        support detector places touchdowns to a frame, which at 30 fps can be 1/12 of a trot
        stride; the mean over neighbouring strides of a steady gait cancels that jitter.
    """

    symmetric_min: float = 0.40
    asymmetric_max: float = 0.35
    pace_max: float = 0.10
    trot_min: float = 0.40
    trot_max: float = 0.60
    walk_duty: float = 0.50
    sync: float = 0.04
    guard: float = 0.02
    stand_min: float = 1.0
    smooth: int = 3

    def to_dict(self) -> dict:
        return asdict(self)


DEFAULT_BANDS = GaitBands()


def _mean_dict(dicts):
    if not dicts:
        return dict.fromkeys(FEET, 0.0)
    return {f: float(np.mean([d[f] for d in dicts])) for f in FEET}


def _circ(x):
    """Phase in [0, 1)."""
    return np.mod(x, 1.0)


def _circ_dist(x):
    """Distance of a phase difference from 0 around the unit circle, in [0, 0.5]."""
    x = np.mod(x, 1.0)
    return np.minimum(x, 1.0 - x)


def _circ_mean(x, axis=None):
    """Circular mean of phases (fractions of a cycle), in [0, 1)."""
    a = 2 * np.pi * np.asarray(x, dtype=np.float64)
    m = np.arctan2(np.sin(a).mean(axis=axis), np.cos(a).mean(axis=axis)) / (2 * np.pi)
    return np.mod(m, 1.0)


@dataclass(frozen=True)
class Classification:
    """Result of :func:`classify_gait` for one stride or one window.

    Attributes
    ----------
    gait : str
        One of :data:`GAITS`.
    reason : str
        The rule that decided, with the numbers (why ``unknown``, too).
    symmetry : str or None
        ``"symmetrical"``, ``"asymmetrical"`` or None when undecided.
    sequence : str or None
        Symmetrical singlefoot gaits: ``"lateral"`` (LF follows LH) or ``"diagonal"``.
    lead : dict or None
        Asymmetrical gaits: ``{"fore": foot, "hind": foot}`` -- the leading foot of each
        girdle, the second of the pair to touch down.
    """

    gait: str
    reason: str
    symmetry: str | None = None
    sequence: str | None = None
    lead: dict | None = None


def gait_numbers(phase: dict) -> dict:
    """Diagonality and lags from touchdown phases relative to LH.

    Parameters
    ----------
    phase : dict
        ``{foot: touchdown phase}`` (fractions of the stride; LH is 0), floats or arrays.

    Returns
    -------
    dict
        ``diagonality`` (Hildebrand's limb phase, Cartmill's D / 100: how far into the
        stride each fore foot lands after the hind foot of its side, mean of both sides),
        ``fore_lag`` / ``hind_lag`` (0..0.5: from the first to the second touchdown of the
        girdle), ``trailing`` / ``leading`` feet of each girdle, ``pair_lag`` (0..1: from
        the first fore touchdown to the first hind touchdown, Abourachid's antero-posterior
        order).
    """
    p = {f: np.asarray(phase[f], dtype=np.float64) for f in FEET}
    diag = _circ_mean(np.stack([_circ(p["LF"] - p["LH"]), _circ(p["RF"] - p["RH"])]), axis=0)
    xf = _circ(p["RF"] - p["LF"])
    xh = _circ(p["RH"] - p["LH"])
    fore_first_left = xf <= 0.5
    hind_first_left = xh <= 0.5
    fore_lag = np.where(fore_first_left, xf, 1.0 - xf)
    hind_lag = np.where(hind_first_left, xh, 1.0 - xh)
    first_fore = np.where(fore_first_left, p["LF"], p["RF"])
    first_hind = np.where(hind_first_left, p["LH"], p["RH"])
    pair_lag = _circ(first_hind - first_fore)
    return {"diagonality": diag, "fore_lag": fore_lag, "hind_lag": hind_lag, "pair_lag": pair_lag,
            "fore_first_left": fore_first_left, "hind_first_left": hind_first_left}


def _together(a, b, sync, guard):
    """True / False / None (ambiguous) for two touchdown phases."""
    x = float(_circ_dist(a - b))
    if x <= sync:
        return True
    if x >= sync + guard:
        return False
    return None


def _asymmetrical(phase, n, bands, lags, sync):
    """Rule 2: an asymmetrical gait by which feet land together, then by the leads."""
    g = bands.guard
    df, dh = float(n["fore_lag"]), float(n["hind_lag"])

    def together(a, b):
        return _together(a, b, sync, g)

    sym = "asymmetrical"
    first_fore = "LF" if n["fore_first_left"] else "RF"
    lead_fore = "RF" if first_fore == "LF" else "LF"
    first_hind = "LH" if n["hind_first_left"] else "RH"
    lead_hind = "RH" if first_hind == "LH" else "LH"
    lead = {"fore": lead_fore, "hind": lead_hind}
    fore_t = together(phase["LF"], phase["RF"])
    hind_t = together(phase["LH"], phase["RH"])
    if fore_t is None or hind_t is None:
        which = "fore" if fore_t is None else "hind"
        return Classification("unknown", f"{sym} ({lags}) but the {which} feet are neither together "
                              f"nor apart (sync {sync:.3f} + guard {g:g})", sym)
    if fore_t and hind_t:
        pair_t = together(phase[first_fore], phase[first_hind])
        if pair_t is None:
            return Classification("unknown", f"{sym}: both girdles land together, the pairs neither "
                                  f"together nor apart (pair lag {float(n['pair_lag']):.2f})", sym)
        if pair_t:
            return Classification("pronk", f"{sym}: all four feet land together ({lags}, pair lag "
                                  f"{float(n['pair_lag']):.2f})", sym)
        return Classification("bound", f"{sym}: fore feet together, hind feet together, pairs apart "
                              f"(pair lag {float(n['pair_lag']):.2f})", sym)
    if hind_t and not fore_t:
        return Classification("half_bound", f"{sym}: hind feet together, fore feet apart ({lags})",
                              sym, lead={"fore": lead_fore, "hind": None})
    if fore_t and not hind_t:
        return Classification("unknown", f"{sym}: fore feet together but hind feet apart ({lags}): "
                              "no gait of the list", sym)
    # both girdles apart: the canter / gallop family, told by the leads
    if max(df, dh) >= bands.asymmetric_max:
        return Classification("unknown", f"{sym} ({lags}) but one girdle is near half a stride: "
                              "its leading foot is undefined", sym)
    diag_t = together(phase[lead_hind], phase[first_fore])
    if diag_t is None:
        return Classification("unknown", f"{sym}: leading hind {lead_hind} and trailing fore "
                              f"{first_fore} neither together nor apart (canter or gallop)", sym, lead=lead)
    if diag_t:
        if _SIDE[lead_hind] != _SIDE[first_fore]:
            return Classification("canter", f"{sym}: leading hind {lead_hind} and trailing fore "
                                  f"{first_fore} land together (a diagonal pair), {lags}", sym, lead=lead)
        return Classification("unknown", f"{sym}: leading hind {lead_hind} and trailing fore {first_fore} "
                              "land together but are a lateral pair (rotary canter is not in the list)",
                              sym, lead=lead)
    if _SIDE[lead_fore] == _SIDE[lead_hind]:
        return Classification("transverse_gallop", f"{sym}: leading fore {lead_fore} on the side of the "
                              f"leading hind {lead_hind}, {lags}", sym, lead=lead)
    return Classification("rotary_gallop", f"{sym}: leading fore {lead_fore} opposite the leading "
                          f"hind {lead_hind}, {lags}", sym, lead=lead)


def _symmetrical(d, duty_factor, bands, lags):
    """Rule 1: a symmetrical gait by its diagonality (and the hind duty factor)."""
    g = bands.guard
    sym = "symmetrical"
    edges = [bands.pace_max, bands.trot_min, bands.trot_max, 1.0 - bands.pace_max]
    near = [e for e in edges if abs(d - e) < g]
    if near:
        return Classification("unknown", f"{sym} ({lags}) but diagonality {d:.3f} is within "
                              f"{g:g} of the band boundary {near[0]:g}", sym)
    if d <= bands.pace_max or d >= 1.0 - bands.pace_max:
        return Classification("pace", f"{sym} ({lags}), diagonality {d:.3f} within "
                              f"{bands.pace_max:g} of 0: lateral couplets", sym, "lateral")
    if bands.trot_min <= d <= bands.trot_max:
        return Classification("trot", f"{sym} ({lags}), diagonality {d:.3f} in "
                              f"[{bands.trot_min:g}, {bands.trot_max:g}]: diagonal couplets", sym)
    seq = "lateral" if d < 0.5 else "diagonal"
    hind = 0.5 * (float(duty_factor["LH"]) + float(duty_factor["RH"]))
    if abs(hind - bands.walk_duty) < g:
        return Classification("unknown", f"{sym} singlefoot ({seq} sequence, diagonality {d:.3f}) "
                              f"but hind duty factor {hind:.3f} is within {g:g} of "
                              f"{bands.walk_duty:g} (walk / amble)", sym, seq)
    name = "walk" if hind >= bands.walk_duty else "amble"
    rel = ">=" if name == "walk" else "<"
    return Classification(name, f"{sym} singlefoot, {seq} sequence (diagonality {d:.3f}), "
                          f"hind duty factor {hind:.3f} {rel} {bands.walk_duty:g}", sym, seq)


def classify_gait(phase: dict, duty_factor: dict, stride_frames: float | None = None,
             bands: GaitBands = DEFAULT_BANDS) -> Classification:
    """Gait name of one stride (or of mean stride numbers) from touchdown phases.

    Parameters
    ----------
    phase : dict
        ``{foot: touchdown phase relative to LH}``, fractions of the stride in [0, 1).
    duty_factor : dict
        ``{foot: fraction of the stride in support}``.
    stride_frames : float, optional
        Stride length in frames: touchdowns half a frame apart always count as together
        (the rounding of touchdowns to frames).
    bands : GaitBands

    Returns
    -------
    Classification

    Notes
    -----
    Order of the rules (details and sources in ``docs/gait.md``):

    1. symmetrical (both girdle lags ≥ ``symmetric_min``): by diagonality -- near 0 pace,
       near 0.5 trot, otherwise singlefoot: walk (hind duty factor ≥ ``walk_duty``) or
       amble, lateral or diagonal sequence;
    2. asymmetrical (a girdle lag < ``asymmetric_max``): both girdles together -- pronk when
       the pairs land together too, else bound; hind together, fore apart -- half-bound;
       both apart -- canter when the leading hind and the trailing fore (a diagonal pair)
       land together, else transverse gallop (leading fore on the leading hind's side) or
       rotary gallop;
    3. anything else, or any value within ``guard`` of a boundary: ``unknown``.
    """
    sync = bands.sync
    if stride_frames:
        # each touchdown is rounded to a frame: half a frame of the difference is noise
        sync = max(sync, 0.5 / float(stride_frames) + 1e-9)
    n = {k: (v.item() if isinstance(v, np.ndarray) else v) for k, v in gait_numbers(phase).items()}
    df, dh = float(n["fore_lag"]), float(n["hind_lag"])
    d = float(n["diagonality"])
    lags = f"fore lag {df:.2f}, hind lag {dh:.2f}"

    if min(df, dh) >= bands.symmetric_min:
        return _symmetrical(d, duty_factor, bands, lags)
    if min(df, dh) >= bands.asymmetric_max:
        return Classification("unknown", f"{lags}: between symmetrical (>= {bands.symmetric_min:g}) "
                              f"and asymmetrical (< {bands.asymmetric_max:g})")
    return _asymmetrical(phase, n, bands, lags, sync)


def _mean_classification(ss, bands) -> Classification:
    """Classification of the mean numbers of regular strides (circular mean phases)."""
    ph = {f: float(_circ_mean([s.touchdown_phase[f] for s in ss])) for f in FEET}
    return classify_gait(ph, _mean_dict([s.duty_factor for s in ss]),
                    float(np.mean([s.n_frames for s in ss])), bands)


def run_labels(strides, bands: GaitBands = DEFAULT_BANDS) -> list:
    """Run-level labels: each regular stride classified from the mean of its neighbours.

    The neighbourhood is up to ``bands.smooth`` consecutive (touching, regular) strides
    centred on the stride, less a neighbour on the far side of a gait change
    (:func:`_one_gait`); irregular strides keep ``unknown``.

    Returns
    -------
    list of Classification
    """
    h = max(int(bands.smooth), 1) // 2
    out = []
    for i, s in enumerate(strides):
        if not s.regular:
            out.append(Classification(s.gait, s.reason, s.symmetry, s.sequence, s.lead))
            continue
        lo = hi = i
        while lo - 1 >= 0 and i - (lo - 1) <= h and strides[lo - 1].regular and strides[lo - 1].end == strides[lo].start:
            lo -= 1
        while hi + 1 < len(strides) and (hi + 1) - i <= h and strides[hi + 1].regular and strides[hi].end == strides[hi + 1].start:
            hi += 1
        if hi == lo:
            out.append(Classification(s.gait, s.reason, s.symmetry, s.sequence, s.lead))
        else:
            out.append(_mean_classification(_one_gait(strides, i, lo, hi), bands))
    return out


def _one_gait(strides, i, lo, hi) -> list:
    """The strides ``lo..hi`` around stride ``i`` that may be one gait with it.

    At a gait change (``g g | h h``: the stride's own label ``g`` on its other side too, the
    neighbour's ``h`` beyond it too) the neighbour of the other run is left out, so the
    last stride of one gait and the first of the next are not averaged into a third.  A
    lone stride of another label (a stride a frame off a band, or strides that alternate)
    stays in: that is the jitter the run-level mean is there to cancel."""
    g = strides[i].gait

    def same(a, b, label):
        """Stride ``b`` (next to ``a``) regular, touching ``a`` and labelled ``label``."""
        if not 0 <= b < len(strides) or not strides[b].regular or strides[b].gait != label:
            return False
        first, second = sorted((a, b))
        return strides[first].end == strides[second].start

    out = []
    for j in range(lo, hi + 1):
        h = strides[j].gait
        if j != i and g != "unknown" and h not in ("unknown", g):
            step = 1 if j > i else -1
            if same(j, j + step, h) and same(i, i - step, g):
                continue
        out.append(strides[j])
    return out
