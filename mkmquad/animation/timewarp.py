"""Stretching a support phase without a speed jump (docs/method.md §4.3).

When synchronization (section 4.1) or a gait transition extends a support phase, playing
the phase slower would divide its velocity by the stretch factor: the speed would jump at
both ends of the phase.  MKM instead rebuilds the phase's velocity curve with a cardinal
spline covering the phase (the report's Fig. 2.13).  Here:

* the velocity of the track (from its interpolating cubic spline) gives one knot per
  frame of the phase plus one at each anchor (the frames just outside it); the knots keep
  their values -- the speed keeps its profile and its magnitude -- and are re-timed by a
  smooth :class:`TimeWarp` that runs at the source's pace at both anchors and faster or
  slower in between;
* the tangents are the **bounded symmetric** differences of the knots -- the cardinal
  spline's ``(1 - c) (v[k+1] - v[k-1]) / (t[k+1] - t[k-1])`` (our reading of the report's
  "symétrique borné"), limited so that no segment overshoots its two knots
  (Fritsch-Carlson), per component;
* at the two outer knots the tangent is the slope of the velocity just outside the phase,
  so the rebuilt velocity joins the untouched parts with the same value and the same
  derivative: C0 and C1 at the phase ends;
* positions are the exact integral of the piecewise-cubic velocity, and what follows the
  phase is translated by the change of displacement: the position stays continuous.

Everything is vectorized over the components of a track (joints, animals, xyz).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from scipy.interpolate import CubicSpline

from mkmquad.errors import ValidationError


# --------------------------------------------------------------------------- Hermite

def hermite(t, knots, values, tangents, derivative: int = 0) -> np.ndarray:
    """Evaluate a piecewise cubic Hermite curve (or its derivative).

    Parameters
    ----------
    t : array_like, shape (N,)
        Where to evaluate; clamped to ``[knots[0], knots[-1]]``.
    knots : array_like, shape (K,)
        Increasing parameters, K >= 2.
    values, tangents : array_like, shape (K, *C)
        Values and first derivatives (per unit of ``t``) at the knots.
    derivative : {0, 1, -1}
        0: the curve, 1: its derivative, -1: its integral from ``knots[0]`` (exact).

    Returns
    -------
    ndarray, shape (N, *C)
    """
    tk = np.asarray(knots, dtype=np.float64)
    p = np.asarray(values, dtype=np.float64)
    m = np.asarray(tangents, dtype=np.float64)
    if tk.ndim != 1 or tk.size < 2 or np.any(np.diff(tk) <= 0):
        raise ValidationError("knots: expected at least two increasing parameters")
    if p.shape[0] != tk.size or m.shape != p.shape:
        raise ValidationError(f"values, tangents: expected ({tk.size}, ...) arrays of one shape, got "
                              f"{p.shape} and {m.shape}")
    t = np.clip(np.asarray(t, dtype=np.float64).reshape(-1), tk[0], tk[-1])
    k = np.clip(np.searchsorted(tk, t, side="right") - 1, 0, tk.size - 2)
    h = (tk[k + 1] - tk[k])
    s = (t - tk[k]) / h
    ex = (slice(None),) + (None,) * (p.ndim - 1)
    hh = h[ex]
    p0, p1, m0, m1 = p[k], p[k + 1], m[k], m[k + 1]
    s_ = s[ex]
    if derivative == 0:
        b = (2 * s_**3 - 3 * s_**2 + 1, s_**3 - 2 * s_**2 + s_, -2 * s_**3 + 3 * s_**2, s_**3 - s_**2)
        return b[0] * p0 + b[1] * hh * m0 + b[2] * p1 + b[3] * hh * m1
    if derivative == 1:
        b = (6 * s_**2 - 6 * s_, 3 * s_**2 - 4 * s_ + 1, -6 * s_**2 + 6 * s_, 3 * s_**2 - 2 * s_)
        return (b[0] * p0 + b[2] * p1) / hh + b[1] * m0 + b[3] * m1
    if derivative == -1:
        # Integral of each basis function from 0 to s, times dt = h ds.
        full = _segment_integrals(tk, p, m)
        before = np.concatenate([np.zeros((1,) + p.shape[1:]), np.cumsum(full, axis=0)])[k]
        b = (s_**4 / 2 - s_**3 + s_, s_**4 / 4 - 2 * s_**3 / 3 + s_**2 / 2, -s_**4 / 2 + s_**3, s_**4 / 4 - s_**3 / 3)
        return before + hh * (b[0] * p0 + b[1] * hh * m0 + b[2] * p1 + b[3] * hh * m1)
    raise ValidationError(f"derivative: expected 0, 1 or -1, got {derivative!r}")


def _segment_integrals(tk, p, m):
    """Integral of each Hermite segment, shape (K - 1, *C)."""
    h = np.diff(tk)[(slice(None),) + (None,) * (p.ndim - 1)]
    return h * (0.5 * (p[:-1] + p[1:]) + h * (m[:-1] - m[1:]) / 12.0)


def cardinal_tangents(knots, values, tension: float = 0.0, bounded: bool = True, start=None, end=None):
    """Tangents of a cardinal spline through ``values`` at ``knots``.

    Parameters
    ----------
    knots : array_like, shape (K,)
    values : array_like, shape (K, *C)
    tension : float
        ``c`` in [0, 1]: 0 is Catmull-Rom, 1 gives zero tangents.
    bounded : bool
        Limit each tangent (per component) so the segments on both sides stay between
        their knots: 0 at a local extremum of the knots, at most 3x the smaller adjacent
        secant otherwise (Fritsch & Carlson 1980).
    start, end : array_like, shape (*C), optional
        Imposed tangents at the first / last knot (the slope outside the curve); default
        the one-sided secant times ``(1 - c)``.

    Returns
    -------
    ndarray, shape (K, *C)
    """
    tk = np.asarray(knots, dtype=np.float64)
    p = np.asarray(values, dtype=np.float64)
    if not 0.0 <= tension <= 1.0:
        raise ValidationError(f"tension: expected a number in [0, 1], got {tension!r}")
    ex = (slice(None),) + (None,) * (p.ndim - 1)
    sec = np.diff(p, axis=0) / np.diff(tk)[ex]
    m = np.empty_like(p)
    m[1:-1] = (1.0 - tension) * (p[2:] - p[:-2]) / (tk[2:] - tk[:-2])[ex]
    m[0] = (1.0 - tension) * sec[0]
    m[-1] = (1.0 - tension) * sec[-1]
    if bounded and p.shape[0] > 2:
        left, right = sec[:-1], sec[1:]
        same = np.sign(left) * np.sign(right) > 0
        lim = 3.0 * np.minimum(np.abs(left), np.abs(right))
        inner = np.clip(m[1:-1], -lim, lim)
        m[1:-1] = np.where(same, inner, 0.0)
    if start is not None:
        m[0] = start
    if end is not None:
        m[-1] = end
    return m


def smooth_ramp(t, t0: float, t1: float, v0, v1) -> np.ndarray:
    """C1 ramp from ``v0`` (before ``t0``) to ``v1`` (after ``t1``).

    The cardinal-spline segment between the two steady values whose end tangents are the
    (zero) slopes of the steady parts: ``v0 + (v1 - v0) (3u² - 2u³)``; its largest slope is
    ``1.5 (v1 - v0) / (t1 - t0)``.  Used for speed changes (gait transitions).
    """
    v0 = np.asarray(v0, dtype=np.float64)
    v1 = np.asarray(v1, dtype=np.float64)
    if not t1 > t0:
        t = np.asarray(t, dtype=np.float64)
        return np.where((t >= t1)[(...,) + (None,) * v0.ndim], v1, v0)
    vals = np.stack([v0, v1])
    return hermite(t, [t0, t1], vals, np.zeros_like(vals))


# --------------------------------------------------------------------------- phases

def _check_phase(n: int, start, end, new_frames):
    start, end, new_frames = int(start), int(end), int(new_frames)
    if not (0 <= start < end <= n):
        raise ValidationError(f"phase: expected 0 <= start < end <= {n}, got [{start}, {end})")
    if new_frames < 1:
        raise ValidationError(f"new_frames: expected at least 1 frame, got {new_frames}")
    return start, end, new_frames


class TimeWarp:
    """The time map of a stretched phase: new frame time -> source frame time.

    The anchors -- the frame before the phase (``start - 1``) and the first frame after it
    (``end``, which becomes ``start + new_frames``); a phase at an end of the clip is
    anchored on its own first / last frame there -- do not move.  Between them the
    source time runs at rate ``τ'(t) = 1 + (ρ - 1) b(u)``: 1 at both anchors (so what is
    replayed joins the untouched parts at the same pace, whence C1), ``ρ`` on a plateau
    in the middle; ``b`` rises from 0 to 1 by a smoothstep over the first and last
    fraction ``w`` of the phase, and ``ρ`` makes the source span come out exactly.  With
    ``w = min(0.25, L / 2L')`` the rate stays positive for any stretch (``L``, ``L'``: old
    and new anchor-to-anchor lengths), so time never runs backwards.

    Attributes
    ----------
    first, last, last_new : int
        Anchors: source ``first`` .. ``last`` maps onto new ``first`` .. ``last_new``.
    w, rho : float
    """

    def __init__(self, n: int, start: int, end: int, new_frames: int):
        self.first = start - 1 if start >= 1 else 0
        self.last = end if end <= n - 1 else n - 1
        self.last_new = self.last + new_frames - (end - start)
        L, Lp = self.last - self.first, self.last_new - self.first
        if L < 1 or Lp < 1:
            raise ValidationError("time warp: a one-frame clip cannot be stretched")
        q = L / Lp
        self.L, self.Lp = float(L), float(Lp)
        self.w = min(0.25, 0.5 * q)
        self.rho = 1.0 - (1.0 - q) / (1.0 - self.w)

    def _B(self, u):
        """Integral of the bump ``b`` from 0 to ``u`` (u in [0, 1])."""
        return bump_integral(u, self.w)

    def _b(self, u):
        w = self.w
        s = lambda x: 3 * x ** 2 - 2 * x ** 3  # noqa: E731
        return np.minimum(s(np.clip(u / w, 0.0, 1.0)), s(np.clip((1.0 - u) / w, 0.0, 1.0)))

    def source(self, t):
        """Source frame time of new frame times ``t`` (between the anchors; linear outside)."""
        t = np.asarray(t, dtype=np.float64)
        u = np.clip((t - self.first) / self.Lp, 0.0, 1.0)
        inside = self.first + self.Lp * (u + (self.rho - 1.0) * self._B(u))
        before = np.minimum(t - self.first, 0.0)
        after = np.maximum(t - self.last_new, 0.0)
        return inside + before + after

    def rate(self, t):
        """``dτ/dt`` at new frame times ``t``."""
        u = np.clip((np.asarray(t, dtype=np.float64) - self.first) / self.Lp, 0.0, 1.0)
        return 1.0 + (self.rho - 1.0) * self._b(u)

    def new(self, tau):
        """New frame times of source frame times ``tau`` (the inverse map, by Newton)."""
        tau = np.asarray(tau, dtype=np.float64)
        t = self.first + (tau - self.first) * self.Lp / self.L
        for _ in range(60):
            step = (self.source(t) - tau) / self.rate(t)
            t = t - step
            if np.all(np.abs(step) < 1e-13 * max(self.Lp, 1.0)):
                break
        return t


def source_times(n: int, start: int, end: int, new_frames: int) -> np.ndarray:
    """Source frame time (float) of each frame of the stretched phase, shape (new_frames,).

    Parameters
    ----------
    n : int
        Frames of the track.
    start, end, new_frames : int
        The phase ``[start, end)`` and its new length (see :class:`TimeWarp`).
    """
    start, end, new_frames = _check_phase(n, start, end, new_frames)
    return TimeWarp(n, start, end, new_frames).source(start + np.arange(new_frames, dtype=np.float64))


def stretch_phase(track, fps: float, start: int, end: int, new_frames: int, *, axis: int = 0,
                  tension: float = 0.0, bounded: bool = True) -> np.ndarray:
    """Stretch frames ``[start, end)`` of a trajectory to ``new_frames`` frames, keeping its speed.

    Parameters
    ----------
    track : array_like, shape (..., F, ...)
        Positions (or any quantity whose rate must stay continuous), frames on ``axis``.
    fps : float
    start, end : int
        The phase ``[start, end)`` (0-based frames).
    new_frames : int
        Its new length (longer or shorter).
    axis : int
        The frame axis (``1`` for a batch of animals ``(A, F, 3)``).
    tension : float
        Cardinal spline tension ``c`` (:func:`cardinal_tangents`).
    bounded : bool
        Limit the tangents (no overshoot of the velocity knots).

    Returns
    -------
    ndarray
        ``F - (end - start) + new_frames`` frames on ``axis``.  Frames before the phase are
        unchanged; over the phase the velocity is the cardinal spline through the
        original per-frame velocities re-timed by :class:`TimeWarp` (C0 and C1 with the
        velocity outside); frames after it are the original ones translated by the change
        of displacement.
    """
    if not (np.isfinite(fps) and fps > 0):
        raise ValidationError(f"fps: expected a positive number, got {fps!r}")
    x = np.moveaxis(np.asarray(track, dtype=np.float64), axis, 0)
    n = x.shape[0]
    start, end, new_frames = _check_phase(n, start, end, new_frames)
    shape = x.shape[1:]
    x = x.reshape(n, -1)
    if n < 2:
        raise ValidationError("stretch_phase: expected at least 2 frames (a velocity)")
    dt = 1.0 / fps
    # Velocity and acceleration of the track from its interpolating cubic spline (exact
    # for cubic paths; central differences would bias the displacement by O(dt^2 x''')).
    spl = CubicSpline(np.arange(n) * dt, x, axis=0)
    v, acc = spl(np.arange(n) * dt, 1), spl(np.arange(n) * dt, 2)
    warp = TimeWarp(n, start, end, new_frames)
    frames = np.arange(warp.first, warp.last + 1)
    # Knots: the velocity of every source frame from anchor to anchor, at its new time.
    t_knots = warp.new(frames.astype(np.float64)) * dt
    t_knots[0], t_knots[-1] = warp.first * dt, warp.last_new * dt
    vk = v[frames]
    # Outer tangents: the acceleration of the untouched side at the anchor (the warp runs
    # at rate 1 there), so the rebuilt velocity joins it C1.  A phase at an end of the clip
    # has no untouched side there: the cardinal default.
    m_start = acc[warp.first] if start >= 1 else None
    m_end = acc[warp.last] if end <= n - 1 else None
    m = cardinal_tangents(t_knots, vk, tension, bounded, m_start, m_end)
    t_new = (start + np.arange(new_frames)) * dt
    # The first knot (an anchor, or the clip's first frame) keeps its position.
    inside = x[warp.first] + hermite(t_new, t_knots, vk, m, -1)
    if end <= n - 1:
        x_end = x[warp.first] + hermite([t_knots[-1]], t_knots, vk, m, -1)[0]
        after = x[end:] - x[end] + x_end
    else:
        after = x[end:]
    out = np.concatenate([x[:start], inside, after], axis=0)
    return np.moveaxis(out.reshape((out.shape[0],) + shape), 0, axis)


def resample_phase(track, start: int, end: int, new_frames: int, *, axis: int = 0, kind: str = "vector"):
    """Time-resample frames ``[start, end)`` to ``new_frames`` frames (postures, not paths).

    Each new frame takes the source time of :func:`source_times` and interpolates the two
    source frames around it linearly; ``unit`` vectors and ``quaternion`` are renormalized
    (quaternions on the hemisphere of the earlier one); ``bool`` tracks (supports) take the
    nearest source frame, so a support state held over the phase is held over the new one.

    Parameters
    ----------
    track : array_like, shape (..., F, ...)
    start, end, new_frames : int
    axis : int
        The frame axis.
    kind : {'scalar', 'vector', 'unit', 'quaternion', 'bool'}

    Returns
    -------
    ndarray, ``F - (end - start) + new_frames`` frames on ``axis``.
    """
    x = np.moveaxis(np.asarray(track), axis, 0)
    n = x.shape[0]
    start, end, new_frames = _check_phase(n, start, end, new_frames)
    src = np.clip(source_times(n, start, end, new_frames), 0.0, n - 1)
    if kind == "bool":
        # Nearest frame, never one outside the phase (a support state belongs to its phase).
        mid = np.clip(np.floor(src + 0.5).astype(np.int64), start, end - 1)
        inside = x[mid]
    else:
        x = x.astype(np.float64)
        i0 = np.floor(src).astype(np.int64)
        i1 = np.minimum(i0 + 1, n - 1)
        f = (src - i0).reshape((-1,) + (1,) * (x.ndim - 1))
        a, b = x[i0], x[i1]
        if kind == "quaternion":
            b = np.where(np.sum(a * b, axis=-1, keepdims=True) < 0, -b, b)
        inside = (1.0 - f) * a + f * b
        if kind in ("unit", "quaternion"):
            inside = inside / np.linalg.norm(inside, axis=-1, keepdims=True)
        elif kind not in ("scalar", "vector"):
            raise ValidationError(f"kind: expected scalar, vector, unit, quaternion or bool, got {kind!r}")
    out = np.concatenate([x[:start], inside, x[end:]], axis=0)
    return np.moveaxis(out, 0, axis)


def stretch_motion(nm, start: int, end: int, new_frames: int, *, tension: float = 0.0, bounded: bool = True):
    """A NormalizedMotion with its frames ``[start, end)`` stretched to ``new_frames``.

    The horizontal root path (X, Z) goes through :func:`stretch_phase` -- the animal keeps
    its speed and covers more (or less) ground; the root height and every posture track go
    through :func:`resample_phase` (a slower posture, no drift of the height), as does the
    unmapped joints' ``placement_delta`` when the motion has one; the supports are
    resampled as a boolean track.  Stretching a phase that is one support
    state (a run of :func:`mkmquad.analysis.gait.support_states`) holds that state over
    the new length.

    Returns
    -------
    NormalizedMotion
        ``metadata["stretch"]`` records the phase and its new length.
    """
    from mkmquad.core.contact import SupportPhases
    from mkmquad.normalized.model import PLACEMENT_TRACK, TRACKS

    root = np.array(nm.root_position, dtype=np.float64)
    xz = stretch_phase(root[:, [0, 2]], nm.fps, start, end, new_frames, tension=tension, bounded=bounded)
    y = resample_phase(root[:, 1], start, end, new_frames, kind="scalar")
    new_root = np.stack([xz[:, 0], y, xz[:, 1]], axis=1)
    tracks = {"root_position": new_root}
    for name, track in TRACKS.items():
        if name == "root_position":
            continue                       # the path above: stretched, not resampled
        kind, arr = track.kind, getattr(nm, name)
        if kind in ("unit",) and np.isnan(arr).any():
            # NaN columns (a tail the animal lacks) stay NaN: resample column by column.
            res = np.full((new_root.shape[0],) + arr.shape[1:], np.nan)
            ok = ~np.isnan(arr).any(axis=(0, -1))
            res[:, ok] = resample_phase(arr[:, ok], start, end, new_frames, kind=kind)
            tracks[name] = res
        else:
            tracks[name] = resample_phase(arr, start, end, new_frames, kind=kind)
    # Per-frame offsets of the unmapped joints, when the morphology has any.
    delta = getattr(nm, "placement_delta", None)
    if delta is not None:
        tracks["placement_delta"] = resample_phase(delta, start, end, new_frames, kind=PLACEMENT_TRACK[1].kind)
    sup = nm.supports
    contact = resample_phase(sup.contact, start, end, new_frames, kind="bool")
    new_sup = SupportPhases(contact, sup.fps, sup.ground_height, dict(sup.thresholds))
    md = dict(nm.metadata)
    md["stretch"] = {"start": int(start), "end": int(end), "new_frames": int(new_frames),
                     "tension": float(tension), "bounded": bool(bounded)}
    return replace(nm, supports=new_sup, metadata=md, **tracks)


# --------------------------------------------------------------------------- two clips in step

def bump_integral(u, w):
    """Integral from 0 to ``u`` (in [0, 1]) of :class:`TimeWarp`'s rate bump ``b`` (plateaus of
    width ``1 - 2 w``, smoothstep ramps of width ``w``): 0 at 0, ``1 - w`` at 1."""
    S = lambda x: x ** 3 - 0.5 * x ** 4  # noqa: E731  (integral of 3x² - 2x³)
    u = np.asarray(u, dtype=np.float64)
    lo = w * S(np.clip(u / w, 0.0, 1.0))
    mid = np.clip(u - w, 0.0, 1.0 - 2 * w)
    hi = w * (0.5 - S(np.clip((1.0 - u) / w, 0.0, 1.0)))
    return lo + mid + np.where(u > 1.0 - w, hi, 0.0)


def phase_segments(knots, phases, rate: float):
    """A clip's cycle phase through support-phase knots, stretched per phase without a speed jump.

    When two clips play together (a transition's body blend A -> B), each one's phase must be
    at given values at the plan's phase boundaries (``knots`` -> ``phases``: the clips are
    synchronized by support phases).  Between two knots the phase is stretched as
    :class:`TimeWarp` stretches a phase (§4.3): its rate is the clip's natural ``rate`` at both
    knots, ``rho x rate`` on a plateau in between, smoothstep ramps of width ``w`` -- so the
    rate is continuous everywhere (C1 phase), positive, and the phase hits every knot exactly.
    A linear map per segment would jump in rate at every knot.

    Parameters
    ----------
    knots : array_like (K,)
        Non-decreasing plan times (s); repeated knots are merged.
    phases : array_like (K,)
        Unwrapped cycle phase at each knot, non-decreasing.
    rate : float
        Natural phase rate of the clip (1 / period, cycles per second).

    Returns
    -------
    knots, phases : ndarray (S + 1,)
        Distinct knots and their phases.
    w, rho : ndarray (S,)
        Ramp width and plateau rate factor of each segment (``w = 0``: linear, for a segment
        whose phase does not advance).
    """
    k = np.asarray(knots, dtype=np.float64)
    p = np.asarray(phases, dtype=np.float64)
    keep = np.concatenate([[True], np.diff(k) > 1e-12])
    k, p = k[keep], p[keep]
    Lp = np.diff(k)
    q = np.diff(p) / rate / np.where(Lp > 0, Lp, 1.0)
    w = np.where(q > 1e-9, np.minimum(0.25, 0.5 * q), 0.0)
    rho = np.where(w > 0, 1.0 - (1.0 - q) / (1.0 - w), q)
    return k, p, w, rho


def warped_phase(t, knots, phases, w, rho, rate: float):
    """Phase at plan times ``t`` of :func:`phase_segments`'s map; outside the knots at the
    natural ``rate``."""
    t = np.asarray(t, dtype=np.float64)
    s = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, max(knots.size - 2, 0))
    out = np.where(t < knots[0], phases[0] + (t - knots[0]) * rate, phases[-1] + (t - knots[-1]) * rate)
    if knots.size < 2:
        return out
    Lp = knots[s + 1] - knots[s]
    u = np.clip((t - knots[s]) / Lp, 0.0, 1.0)
    ws, rs = w[s], rho[s]
    safe = np.where(ws > 0, ws, 0.25)
    warped = phases[s] + rate * Lp * (u + (rs - 1.0) * bump_integral(u, safe))
    linear = phases[s] + (phases[s + 1] - phases[s]) * u
    inside = np.where(ws > 0, warped, linear)
    return np.where((t >= knots[0]) & (t <= knots[-1]), inside, out)
