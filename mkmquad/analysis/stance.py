"""Support detection that holds on real captures (docs/supports.md).

A foot supports where it is **still relative to the ground and low**, measured against its
**own contact reference**, not one floor for all feet:

1. **Belt** (:func:`belt_velocity`): an in-place cycle (root travel removed, the stance feet
   sweep backwards together as on a treadmill) is recognised and its belt velocity
   measured; every position is then seen in the belt's frame (the travel rebuilt), so the
   rest of the pipeline, and the gait speed, see a motion captured on the ground.
2. **Floor** (:func:`floor_model`): a plane ``y = a x + b z`` common to the feet (a floor
   that is slightly tilted) plus one **contact level per foot** (joint centres and markers
   sit above or below the contact point differently per foot), estimated from the frames
   where the foot is still, overridable.
3. **Stillness, robust to paw roll**: per frame and foot, the rest speed of the *stillest*
   of its distal joints that is low (a rolling paw keeps one joint on the ground while the
   others rise), against ``v``; the lowest distal joint's height above the foot's
   reference against ``h``.
4. Clean-up (short gaps filled, short phases dropped), then the **boundary check**: an end
   frame is taken out only where the data shows the foot leaving (its step to the
   neighbour outside clearly above the steps of the stance, and growing), and a frame
   outside is taken in only while its step stays at stance level: a stance in which the
   foot stays still is never shortened, however its lowest joint rolls or slides.
5. Single-frame supports (:func:`isolated_supports`).

Every number derives from the leg length ``L``, the noise estimate ``sigma`` or the frame
rate; all are returned in ``thresholds``.  Vectorized over frames and feet: no Python loop
per frame or per phase.
"""

from __future__ import annotations

import numpy as np

from mkmquad.core.contact import SupportPhases
from mkmquad.core.vocabulary import FEET, GRAVITY
from mkmquad.analysis import feet as _sup
from mkmquad.analysis import ground as _ground
from mkmquad.analysis.boundary import K_VETO, MAX_SHIFT, MAX_SHIFT_S, PRED_FLOOR_REL, boundary_check
from mkmquad.analysis.runs import clean_mask, fill_runs, runs
from mkmquad.errors import ValidationError


# --- thresholds (docs/supports.md, "Proposed h and v") ------------------------------------
HEIGHT_REL = _sup.HEIGHT_REL          #: h floor, x L (above the foot's own contact level)
SPEED_REL = _sup.SPEED_REL            #: v floor, x L/s
K_H, K_V = _sup.K_H, _sup.K_V         #: noise margins of h and v
MIN_DURATION_REL = _sup.MIN_DURATION_REL
# --- floor model ---------------------------------------------------------------------------
#: a foot's contact level: the tallest density peak of its still frames' lowest heights,
#: from at most this many of them
LEVEL_MAX_SAMPLES = 4096
#: inlier band of the floor fit, x L (and at least K_H sigma): a held-up paw is far out
FLOOR_BAND_REL = 0.04
#: a tilt is fitted only when the footprints spread over at least this many leg lengths
TILT_MIN_SPREAD_REL = 1.0
#: a tilt is kept only when it raises the floor by at least this, x L, over the footprints
TILT_MIN_RISE_REL = 0.01
#: ridge of the slope fit, x L per footprint pair: footprints that move less than this
#: along a direction do not decide the slope along it
TILT_RIDGE_REL = 0.1
#: largest tilt accepted (degrees): beyond, it is not a floor but a slope or stairs
TILT_MAX_DEG = 10.0
# --- belt (in-place cycles) ----------------------------------------------------------------
#: in place when the root's net travel speed is below this fraction of the belt speed
IN_PLACE_ROOT_FRACTION = 0.2
#: the belt must move at least this, x L/s (a standing animal has no belt)
BELT_MIN_REL = SPEED_REL
#: fraction of the low foot-frames that must move with the belt (within v of it)
BELT_MIN_SHARE = 0.15
#: how close (in speed thresholds v) a stance foot's velocity is to the belt's
BELT_TOL_V = 2.0
#: fraction of all foot-frames that must move off the belt (swing): a cycle, not a slide
BELT_MIN_SWING = 0.1
#: frames sampled (evenly) for the belt estimate
BELT_MAX_FRAMES = 4096
#: mode search: candidates and the pool they are counted in
BELT_CANDIDATES = 128
BELT_POOL = 2048
#: the planted feet's deviations are smooth (a wobble, a roll: no white-noise hinge at the
#: phase ends) when their lag-1 correlation exceeds what white noise gives by this (~0 for
#: white noise, 0.5-0.9 for soft tissue that wobbles over 40 ms at 60 fps or a paw that rolls)
SMOOTH_LAG1 = 0.3


def _steps(p):
    """Steps ``|p[t+1] - p[t]|`` ``(F-1, ...)`` of positions ``(F, ..., 3)``."""
    d = np.diff(p, axis=0)
    return np.sqrt(np.einsum("...c,...c->...", d, d))


def _rest(step, fps):
    """Rest speed ``min(|p[t] - p[t-1]|, |p[t+1] - p[t]|) * fps`` per frame ``(F, ...)`` (at the
    clip ends the one step there is), from :func:`_steps`."""
    out = np.empty((step.shape[0] + 1,) + step.shape[1:])
    np.minimum(step[:-1], step[1:], out=out[1:-1])
    out[0], out[-1] = step[0], step[-1]
    out *= fps
    return out


def fast_leg_lengths(motion, rig, max_frames: int = 4096) -> np.ndarray:
    """:func:`mkmquad.analysis.supports.leg_lengths` over at most ``max_frames`` evenly
    spaced frames (the median of a segment length does not need every frame)."""
    n = motion.n_frames
    if n <= max_frames:
        return _sup.leg_lengths(motion, rig)
    sel = np.unique(np.linspace(0, n - 1, max_frames).round().astype(np.int64))
    from dataclasses import replace
    return _sup.leg_lengths(replace(motion, positions=motion.positions[sel], local_rotations=None,
                                    local_translations=None), rig)


def isolated_supports(step, hj, contact, h, tol):
    """Supports of one frame (docs/supports.md section 4b) from precomputed steps.

    ``step (F-1, 4, 3)`` steps of the distal joints, ``hj (F, 4, 3)`` their heights above the
    foot's contact level; the joint is the one lowest at ``t``.  Returns the frames to add
    ``(F, 4)``.
    """
    c = np.asarray(contact, dtype=bool)
    n = c.shape[0]
    if n < 4:
        return np.zeros_like(c)
    j = np.argmin(hj, axis=2)                                     # (F, 4)
    hl = _pick(hj, j)
    level = np.array([np.median(hl[c[:, k], k]) if c[:, k].any() else 0.0 for k in range(4)])
    prev, nxt = np.maximum(np.arange(n) - 1, 0), np.minimum(np.arange(n) + 1, n - 1)
    # the geometric conditions first (cheap, and few frames pass), the sub-frame model there
    cand = (~c & ~c[prev] & ~c[nxt] & (hl <= level[None, :] + tol) & (hl < h)
            & (hl <= hl[prev]) & (hl <= hl[nxt]))
    out = np.zeros_like(c)
    t, k = np.nonzero(cand)
    if not t.size:
        return out
    jj = j[t, k]

    def st(u):                                    # step of interval u -> u+1, of joint j(t)
        return step[np.clip(u, 0, n - 2), k, jj]

    s_in, s_out = st(t - 1), st(t)
    s_before = np.where(t >= 2, st(t - 2), st(t + 1))
    s_after = np.where(t <= n - 3, st(t + 1), st(t - 2))
    with np.errstate(divide="ignore", invalid="ignore"):
        a = np.where(s_before > 0, 1.0 - s_in / s_before, 0.0)
        b = np.where(s_after > 0, 1.0 - s_out / s_after, 0.0)
    has_a, has_b = t >= 1, t <= n - 2
    rest = np.where(has_a, a, b) + np.where(has_b, b, a)
    ok = (~has_a | (a > 0)) & (~has_b | (b > 0)) & (rest >= _sup.ISOLATED_REST_MIN)
    out[t[ok], k[ok]] = True
    return out



def noise_sigma(p_low, still) -> float:
    """Position noise (metres) from second differences of the feet's lowest joints over
    still frames: lower quartile of ``|p[t+1] - 2p[t] + p[t-1]|`` / (0.3186 sqrt 6), the
    estimator of the earlier one-floor detector (``bench/legacy_supports.py``).  ``p_low (F, 4, 3)``."""
    if p_low.shape[0] < 3:
        return 0.0
    d2 = p_low[2:] - 2 * p_low[1:-1] + p_low[:-2]
    sel = np.asarray(still, bool)[1:-1]
    if not sel.any():
        sel = np.ones_like(sel)
    return float(np.quantile(np.abs(d2[sel]), 0.25) / (0.3186 * np.sqrt(6.0)))


def _robust_rms(d) -> float:
    """The robust noise estimate of the planted feet (as in the earlier one-floor detector):
    a start ``s0 = 1.4826 median |d|``, the RMS of the deviations within ``NOISE_CLIP s0``
    divided by ``NOISE_CLIP_GAIN``."""
    d = np.abs(d.ravel())
    if not d.size:
        return 0.0
    s0 = 1.4826 * float(np.median(d))
    if s0 <= 0:
        return s0
    inside = d[d <= _sup.NOISE_CLIP * s0]
    return float(np.sqrt(np.mean(inside * inside)) / _sup.NOISE_CLIP_GAIN)


def _lag1(d, same) -> float:
    """Lag-1 correlation of deviations ``d (N, 3)`` within phases (``same (N-1,)``: a pair
    inside one phase)."""
    den = float(np.sum(d * d))
    return float(np.sum(d[1:][same] * d[:-1][same]) / den) if den > 0 else 0.0


def planted_stats(p, hj, contact) -> dict:
    """What the planted feet do, from every phase of at least 3 frames (the first and last
    frames of phases of 6 or more left out: they may be arriving or leaving), the joint
    lowest at the middle of the phase.  Vectorized over phases (``np.repeat`` /
    ``np.add.reduceat``).

    Returns
    -------
    dict
        ``path``: (noise, deviations, lag-1) about the least-squares line in time over each
        phase of 6 frames or more (a paw that slides or rolls slowly is not noise), scaled by
        ``sqrt(m / (m - 2))`` for ``m`` frames; ``mean6``: (noise, deviations) about each such
        phase's mean, scaled by ``sqrt(m / (m - 1))``; ``mean``: (spread, deviations, lag-1,
        lag-1 of white noise) about the mean over every phase of 3 frames or more: what a
        planted foot strays from where it stands, noise, soft tissue and creep together.
        Noise and spread are :func:`_robust_rms` of the deviations' coordinates.
    """
    empty = {"path": (0.0, 0, 0.0), "mean6": (0.0, 0), "mean": (0.0, 0, 0.0, 0.0)}
    c, s, e = runs(contact)
    ok = (e - s) >= 3
    if not ok.any():
        return empty
    c, s, e = c[ok], s[ok], e[ok]
    long = (e - s) >= 6                  # long phases: leave out their first and last frames
    s, e = s + long, e - long
    m = e - s
    j = np.argmin(hj[(s + e) // 2, c], axis=1)
    rep = np.repeat(np.arange(c.size), m)
    start = np.concatenate([[0], np.cumsum(m)[:-1]])
    t = (np.arange(rep.size) - start[rep]).astype(np.float64)            # 0 .. m-1
    nf, nc, nj = p.shape[:3]
    q = np.take(p.reshape(nf * nc * nj, 3), ((s[rep] + t.astype(np.int64)) * nc + c[rep]) * nj + j[rep],
                axis=0)                                                  # (N, 3): p[frame, c, j]
    mf = m.astype(np.float64)
    dq = q - (np.add.reduceat(q, start, axis=0) / mf[:, None])[rep]
    dt = t - ((mf - 1) / 2.0)[rep]
    slope = np.add.reduceat(dt[:, None] * dq, start, axis=0) / np.add.reduceat(dt * dt, start)[:, None]
    same = rep[1:] == rep[:-1]
    d_mean = dq * np.sqrt(mf / (mf - 1.0))[rep, None]
    # what white noise gives about the mean: E[sum d_t d_t+1] / E[sum d_t^2] = -1/m per phase
    white = float(np.sum(-(mf - 1.0) / mf) / np.sum(mf - 1.0))
    out = {"mean": (_robust_rms(d_mean), int(d_mean.size), _lag1(d_mean, same), white)}
    lr = long[rep]
    if not lr.any():
        return {**empty, **out}
    d_path = ((dq - slope[rep] * dt[:, None]) * np.sqrt(mf / np.maximum(mf - 2.0, 1.0))[rep, None])[lr]
    rl = rep[lr]
    same_p = rl[1:] == rl[:-1]
    out["path"] = (_robust_rms(d_path), int(d_path.size), _lag1(d_path, same_p))
    out["mean6"] = (_robust_rms(d_mean[lr]), int(d_mean[lr].size))
    return out


def _lowest(p):
    """Column of the lowest joint ``(F, 4)`` and its position ``(F, 4, 3)`` of ``p (F, 4, 3, 3)``."""
    arg = np.argmin(p[..., 1], axis=2)
    flat = p.reshape(-1, p.shape[2], 3)
    return arg, flat[np.arange(flat.shape[0]), arg.ravel()].reshape(p.shape[0], p.shape[1], 3)


def _pick(a, arg):
    """``a[f, k, arg[f, k]]`` for ``a (F, 4, 3)`` and ``arg (F, 4)`` (faster than
    ``take_along_axis`` for three columns)."""
    return np.where(arg == 0, a[..., 0], np.where(arg == 1, a[..., 1], a[..., 2]))


def belt_velocity(low, root, fps: float, leg_length: float, noise: float = 0.0, forward=None,
                  joints=None) -> dict:
    """Is the clip an in-place cycle, and at what belt velocity?

    In place: the root's net horizontal travel speed is below ``IN_PLACE_ROOT_FRACTION`` of
    the speed at which the feet move while low, and that common velocity (the belt) is at
    least ``BELT_MIN_REL L/s``.  The belt velocity is the robust mean of the horizontal
    velocities of the feet's lowest joints over the frames where they are in the lower
    third of their height range: started at their mode (the velocity with most others within
    ``v``, the speed threshold) and refined by three passes of the mean of those within ``v``;
    at least ``BELT_MIN_SHARE`` of them must agree.

    Parameters
    ----------
    low : ndarray, shape (F, 4, 3)
        Lowest distal joint of each foot.
    root : ndarray, shape (F, 3)
        Pelvis.
    joints : (ndarray (F, 4, 3, 3), ndarray (F, 4)), optional
        The distal joints and the column of the lowest one: velocities are then those of the
        joint lowest at each frame (see the code).

    Returns
    -------
    dict
        ``in_place`` (bool), ``velocity`` (3,) m/s (zero unless in place), ``speed``,
        ``root_speed`` (net horizontal root speed, m/s), ``share``, ``feet_speed`` (the 95th
        percentile of the feet's horizontal speeds, m/s; absent below 3 frames).
    """
    n = low.shape[0]
    out = {"in_place": False, "velocity": np.zeros(3), "speed": 0.0, "root_speed": 0.0, "share": 0.0}
    if n < 3:
        return out
    dur = (n - 1) / fps
    net = root[-1] - root[0]
    root_speed = float(np.hypot(net[0], net[2]) / dur)
    out["root_speed"] = root_speed
    # a clip-level statistic: at most BELT_MAX_FRAMES frames (with their neighbours) decide
    t = np.arange(1, n - 1, max(1, n // BELT_MAX_FRAMES))
    vel = (low[t + 1] - low[t - 1]) * (fps / 2.0)            # 3-D: a belt may be inclined
    # a root that travels at least IN_PLACE_ROOT_FRACTION of what the feet ever reach is no
    # in-place cycle (the belt is never faster than the feet): skip the mode search
    out["feet_speed"] = float(np.quantile(np.hypot(vel[..., 0], vel[..., 2]), 0.95))
    if root_speed >= IN_PLACE_ROOT_FRACTION * out["feet_speed"]:
        return out
    if joints is not None:
        # the velocity of the joint that is lowest at t, not of "the lowest point": where two
        # joints stand on the ground together (digits flat) the lowest flips between them, and
        # its difference would be the digit's length per frame
        p, arg = joints
        flat = ((p[t + 1] - p[t - 1]) * (fps / 2.0)).reshape(-1, p.shape[2], 3)
        vel = flat[np.arange(flat.shape[0]), arg[t].ravel()].reshape(t.size, p.shape[1], 3)
    vel_all = vel.reshape(-1, 3)
    # low relative to the body, so that a clip that climbs (an inclined belt) still works
    y = low[t, :, 1] - root[t, None, 1]
    lo, hi = np.quantile(y, 0.02, axis=0), np.quantile(y, 0.98, axis=0)
    sel = y <= lo + (hi - lo) / 3.0
    v = vel[sel]                                             # (K, 3)
    if v.shape[0] < 8:
        return out
    # stance feet move with the belt give or take their creep and noise: within BELT_TOL_V
    # speed thresholds of it
    tol = BELT_TOL_V * max(SPEED_REL * leg_length, K_V * noise * fps)
    est, share = _belt_mode(v, tol, forward)
    if est is None:
        return out
    speed = float(np.hypot(est[0], est[2]))
    # a cycle: the feet also swing (move off the belt); feet that slide with it all the time
    # are not walking on a treadmill
    swing = float(np.mean(np.linalg.norm(vel_all - est, axis=-1) > tol))
    out.update(share=share, swing_share=swing)
    if (speed >= BELT_MIN_REL * leg_length and share >= BELT_MIN_SHARE and swing >= BELT_MIN_SWING
            and root_speed < IN_PLACE_ROOT_FRACTION * speed):
        out.update(in_place=True, velocity=est, speed=speed)
    return out


def _belt_mode(v, tol, forward):
    """The belt velocity ``(3,)`` among the low foot-frames' velocities ``v (K, 3)`` and the
    share of them within ``tol`` of it, or ``(None, 0)``.

    The mode: the candidate velocity with the most others within ``tol`` (stance feet all
    share the belt's velocity; swinging ones are spread out), ``BELT_CANDIDATES`` candidates
    counted in a pool of ``BELT_POOL`` (seeded); with ``forward``, only candidates moving
    backwards (on a belt the stance feet move backwards; in place, swinging feet move
    forwards).  Refined by three means of those within ``tol``.
    """
    rng = np.random.default_rng(0)
    pool = v if v.shape[0] <= BELT_POOL else v[rng.choice(v.shape[0], BELT_POOL, replace=False)]
    cand = pool[:: max(1, pool.shape[0] // BELT_CANDIDATES)]
    if forward is not None:
        cand = cand[cand @ np.asarray(forward, dtype=np.float64) < 0.0]
        if not cand.shape[0]:
            return None, 0.0
    d2 = ((cand[:, None, :] - pool[None, :, :]) ** 2).sum(axis=-1)
    est = cand[int(np.argmax((d2 <= tol * tol).sum(axis=1)))]
    share = 0.0
    for _ in range(3):
        near = np.linalg.norm(v - est, axis=1) <= tol
        if not near.any():
            return None, 0.0
        est = v[near].mean(axis=0)
        share = float(near.mean())
    return est, share


def _level(y, bandwidth, window=None) -> float:
    """The height a foot keeps most while still: the tallest peak of the density of ``y``
    (Gaussian kernel of ``bandwidth`` metres), refined as the median of the values within
    one bandwidth of it.  At most ``LEVEL_MAX_SAMPLES`` evenly spaced values decide.

    With ``window`` (metres): among the peaks at least ``GROUND_PEAK_FRACTION`` as tall as the
    tallest, the tallest within ``window`` of the lowest one (a paw held still in the air
    makes a peak too, above the ground).  Not simply the lowest: a joint pressed lower in a fast gait (soft tissue
    under a larger load: 3-4 cm on the real Labrador's hind paws at a gallop) is below the
    level and passes the height test anyway, while the level of the slow gaits and of
    standing, where the foot spends most still time, is the one the height test needs."""
    y = np.asarray(y, dtype=np.float64).ravel()
    y = y[np.isfinite(y)]
    if not y.size:
        return 0.0
    if y.size > LEVEL_MAX_SAMPLES:
        y = y[::int(np.ceil(y.size / LEVEL_MAX_SAMPLES))]
    lo, hi = float(y.min()) - 4 * bandwidth, float(y.max()) + 4 * bandwidth
    step = bandwidth / 4.0
    nb = int(min(20000, max(8, np.ceil((hi - lo) / step))))
    counts, edges = np.histogram(y, bins=nb, range=(lo, hi))
    step = edges[1] - edges[0]
    half = int(np.ceil(4 * bandwidth / step))
    ker = np.exp(-0.5 * ((np.arange(-half, half + 1) * step) / bandwidth) ** 2)
    dens = np.convolve(counts.astype(np.float64), ker, mode="same")
    centers = 0.5 * (edges[:-1] + edges[1:])
    if window is None:
        peak = centers[int(np.argmax(dens))]
    else:
        # peaks at least GROUND_PEAK_FRACTION of the tallest; the lowest of them, or the
        # tallest within `window` above it (a level pressed lower in a fast gait does not
        # displace the level of standing and walking; a paw held up higher does not either)
        left = np.concatenate(([-np.inf], dens[:-1]))
        right = np.concatenate((dens[1:], [-np.inf]))
        pk = np.flatnonzero((dens > left) & (dens >= right))
        pk = pk[dens[pk] >= _sup.GROUND_PEAK_FRACTION * dens.max()]
        if not pk.size:
            pk = np.array([int(np.argmax(dens))])
        low = centers[pk[0]]
        cand = pk[centers[pk] <= low + window]
        peak = centers[cand[int(np.argmax(dens[cand]))]]
    near = y[np.abs(y - peak) <= bandwidth]
    return float(np.median(near)) if near.size else float(peak)


def _footprint_slope(low, still, leg_length, band):
    """Floor slope ``(a, b)`` (``dy = a dx + b dz``) from successive footprints of each foot.

    Each run of still frames of a foot is a footprint (mean position of its lowest joint);
    the height difference between two successive footprints of the same foot, over their
    horizontal distance, sees the floor's slope whatever the foot's own contact offset.
    Ridge least squares over all pairs (``TILT_RIDGE_REL L`` per pair), refitted twice on the pairs within ``max(3 robust sigmas,
    band / 4)`` of the fit.  Zero when the footprints spread over less than
    ``TILT_MIN_SPREAD_REL`` leg lengths, when fewer than 3 pairs exist, or when the fitted
    floor rises by less than ``TILT_MIN_RISE_REL`` leg lengths over the footprints.
    """
    c, s, e = runs(still)
    ok = (e - s) >= 2
    c, s, e = c[ok], s[ok], e[ok]
    if c.size < 4:
        return 0.0, 0.0
    n = low.shape[0]
    cum = np.concatenate([np.zeros((1, 4, 3)), np.cumsum(low, axis=0)], axis=0)   # (F+1, 4, 3)
    fp = (cum[e, c] - cum[s, c]) / (e - s)[:, None]                              # (K, 3)
    same = c[1:] == c[:-1]
    d = (fp[1:] - fp[:-1])[same]
    if d.shape[0] < 3:
        return 0.0, 0.0
    spread = max(np.ptp(fp[:, 0]), np.ptp(fp[:, 2]))
    if spread < TILT_MIN_SPREAD_REL * leg_length:
        return 0.0, 0.0
    A = d[:, [0, 2]]
    keep = np.ones(len(d), dtype=bool)
    sol = np.zeros(2)
    for _ in range(3):
        if keep.sum() < 3:
            break
        # ridge: a direction the footprints barely move along (across the path) carries no
        # slope information, and must not get an arbitrary one from noise
        Ak = A[keep]
        lam = keep.sum() * (TILT_RIDGE_REL * leg_length) ** 2
        sol = np.linalg.solve(Ak.T @ Ak + lam * np.eye(2), Ak.T @ d[keep, 1])
        r = d[:, 1] - A @ sol
        mad = 1.4826 * np.median(np.abs(r[keep]))
        keep = np.abs(r) <= max(3.0 * mad, band / 4.0)
    # a tilt that moves the floor by less than TILT_MIN_RISE_REL L over the footprints'
    # whole spread cannot matter to the height test, and fitted noise would only bias the
    # heights along the path
    rise = abs(sol[0]) * np.ptp(fp[:, 0]) + abs(sol[1]) * np.ptp(fp[:, 2])
    if rise < TILT_MIN_RISE_REL * leg_length:
        return 0.0, 0.0
    return float(sol[0]), float(sol[1])


def floor_model(low, still, leg_length: float, noise: float, levels=None) -> dict:
    """The floor under each foot: ``ground(x, z) = a x + b z`` (tilt) plus a level per foot.

    The contact level of a foot is the height its lowest distal point keeps while still: the
    tallest density peak of the lowest heights over its still frames (bandwidth 1 % L,
    :func:`_level`), with the tilt removed.  The tilt is the least-squares plane through the still, low
    frames of all feet (one slope, one level per foot), refitted three times on the frames
    within ``max(FLOOR_BAND_REL L, K_H sigma)`` of the current floor; it is fitted only when
    those frames spread over ``TILT_MIN_SPREAD_REL`` leg lengths, and refused (zero) beyond
    ``TILT_MAX_DEG``.

    Parameters
    ----------
    low : ndarray, shape (F, 4, 3)
        Position of each foot's lowest distal joint.
    still : ndarray of bool, shape (F, 4)
    levels : sequence of 4 float or float, optional
        Contact levels imposed (metres, on the untilted floor); the tilt is then zero.

    Returns
    -------
    dict
        ``slope`` (a, b), ``tilt_deg``, ``levels`` (4,), ``levels_auto``, ``n_still`` (4,).
    """
    bw = _sup.GROUND_BANDWIDTH_REL * leg_length
    band = max(FLOOR_BAND_REL * leg_length, K_H * noise)
    n_still = np.asarray(still, bool).sum(axis=0)
    if levels is not None:
        lv = np.broadcast_to(np.asarray(levels, dtype=np.float64), (4,)).copy()
        return {"slope": (0.0, 0.0), "tilt_deg": 0.0, "levels": lv, "levels_auto": False,
                "n_still": n_still}
    y = low[..., 1]
    sel = np.asarray(still, bool)
    a, b = _footprint_slope(low, sel, leg_length, band)
    tilt = float(np.degrees(np.arctan(np.hypot(a, b))))
    if tilt > TILT_MAX_DEG:
        a = b = tilt = 0.0
    # levels: the density peak of the de-tilted still heights (robust to held-up paws)
    yd = y - (a * low[..., 0] + b * low[..., 2])
    win = HEIGHT_REL * leg_length
    lv = np.array([_level(yd[sel[:, k], k], bw, win) if sel[:, k].sum() >= 3 else _level(yd[:, k], bw, win)
                   for k in range(4)])
    return {"slope": (a, b), "tilt_deg": tilt, "levels": lv, "levels_auto": True, "n_still": n_still}


def detect(motion, rig, *, height=None, speed=None, ground=None, levels=None, min_phase=None,
           min_gap=None, refine: bool = True, isolated: bool = True, belt=None) -> SupportPhases:
    """Support phases of the four feet, robust to real captures (see the module docstring).

    Parameters
    ----------
    motion : Motion
        At least 2 frames.
    rig : QuadrupedRig
    height, speed : float or str, optional
        ``h`` (metres above the foot's contact level, or ``"0.08L"``) and ``v`` (m/s or
        ``"0.4L/s"``).  Default: proposed.
    ground : float, optional
        One ground height for every foot (metres): the contact levels are then all this,
        with no tilt (the detector of one flat floor).
    levels : sequence of 4 float, optional
        Contact level per foot ``LF RF LH RH`` (metres), no tilt.
    min_phase, min_gap : float, optional
        Seconds; default ``MIN_DURATION_REL sqrt(L / g)``.
    refine : bool
        Boundary check (step-based, never shortens a still stance).
    isolated : bool
        Single-frame supports.
    belt : bool or array_like, optional
        ``None``: in-place cycles and per-frame grounds detected; ``False``: never; a
        velocity ``(3,)`` (m/s) or the ground's step at each frame ``(F-1, 3)`` (m): imposed.

    Returns
    -------
    SupportPhases
        ``thresholds`` as :func:`mkmquad.analysis.supports.detect` plus ``contact_levels``
        ``{foot: m}``, ``contact_levels_auto``, ``floor_tilt_deg``, ``floor_slope``,
        ``in_place``, ``belt_velocity``, ``belt_speed``, ``root_speed``, ``belt_kind``
        (``"still"``, ``"constant"`` or ``"per_frame"``).
    """
    _sup._check_inputs(motion, rig)
    cfg = _setup(motion, rig, height, speed, min_phase, min_gap)
    fps, n, L = cfg["fps"], cfg["n"], cfg["L"]
    # 1. noise, from the stiller frames (rest speed in the lower third of each foot's)
    kin = _kinematics(cfg["p"], fps)
    rest_low = _pick(kin["rest"], kin["arg"])
    sigma = noise_sigma(kin["low"], rest_low <= np.quantile(rest_low, 1.0 / 3.0, axis=0))
    # 2. belt: an in-place cycle is seen in the belt's frame
    bt = _belt(motion, rig, belt, kin["low"], kin["arg"], cfg, sigma)
    captured = cfg["p"]
    kin, sigma = _on_ground(cfg, bt, kin, sigma)
    if ground is not None:
        levels = [_sup._finite(ground, "ground height")] * 4
    # 3. thresholds, floor, decision, clean-up, second noise pass
    dec = _decide(cfg, kin, sigma, levels)
    # 4. boundary check and single-frame supports
    p, hj, contact = cfg["p"], dec["hj"], dec["contact"]
    moved = n_iso = 0
    if refine:
        contact, moved = boundary_check(p, hj, contact, dec["sigma"], L, fps, dec["sigma_trim"],
                                        smooth=dec["smooth"])
    if isolated and n >= 4:
        add = isolated_supports(kin["step"], hj, contact, dec["h"], _sup.refine_tolerance(L, dec["sigma"]))
        n_iso = int(add.sum())
        # a single-frame support next to a phase is that phase's end, not a lone support:
        # the clean-up rule (gaps < min_gap filled) holds on the final mask too
        contact = clean_mask(contact | add, 1, cfg["min_gap_f"])
    thresholds = _thresholds(cfg, dec, bt, levels is None, refine, moved, isolated, n_iso)
    opts = dict(height=height, speed=speed, ground=ground, levels=levels, min_phase=min_phase,
                min_gap=min_gap, refine=refine, isolated=isolated)
    if bt.get("kind") == "per_frame" and belt is None:
        # the per-frame ground measured again from the feet found in support
        for _ in range(_ground.REFINE_PASSES):
            contact = (again := detect(motion, rig, **opts, belt=_ground.remeasure(motion, rig, captured, contact, bt))).contact
        return _ground.report(again, bt)
    if bt["in_place"] and belt is None:
        # the belt from the stance feet themselves: in the belt's frame they must not drift;
        # their mean drift over the phases is the error of the first estimate
        drift = _stance_drift(p, contact, fps)
        if drift is not None and np.hypot(drift[0], drift[2]) > 1e-9:
            again = detect(motion, rig, **opts, belt=bt["velocity"] + drift)
            again.thresholds["root_speed"] = float(bt["root_speed"])
            again.thresholds["belt_source"] = "stance feet (mode of low-foot velocities, then their drift)"
            return again
    return SupportPhases(contact, fps, float(np.mean(dec["floor"]["levels"])), thresholds)


def _setup(motion, rig, height, speed, min_phase, min_gap) -> dict:
    """Leg length, distal joints ``p (F, 4, 3, 3)``, root, user thresholds and the clean-up
    durations (seconds and frames) of :func:`detect`."""
    fps = float(motion.fps)
    legs = fast_leg_lengths(motion, rig)
    L = float(np.mean(legs))
    pos = motion.positions
    tau = float(np.sqrt(L / GRAVITY))
    min_phase_s = MIN_DURATION_REL * tau if min_phase is None else _sup._nonneg(min_phase, "min_phase")
    min_gap_s = MIN_DURATION_REL * tau if min_gap is None else _sup._nonneg(min_gap, "min_gap")
    return {"fps": fps, "n": motion.n_frames, "legs": legs, "L": L,
            "p": _sup.distal_positions(motion, rig),
            "root": pos[:, motion.skeleton.index(rig.spine["pelvis"])],
            "h_user": _sup.parse_threshold(height, "height", L),
            "v_user": _sup.parse_threshold(speed, "speed", L),
            "min_phase_s": min_phase_s, "min_gap_s": min_gap_s,
            "min_phase_f": int(np.ceil(min_phase_s * fps - 1e-9)),
            "min_gap_f": int(np.ceil(min_gap_s * fps - 1e-9))}


def _kinematics(p, fps) -> dict:
    """Steps ``(F-1, 4, 3)``, rest speeds ``(F, 4, 3)``, the lowest joint ``(F, 4)`` and its
    position ``(F, 4, 3)`` of the distal joints ``p``."""
    step = _steps(p)
    arg, low = _lowest(p)
    return {"step": step, "rest": _rest(step, fps), "arg": arg, "low": low}


def _on_ground(cfg, bt, kin, sigma):
    """``(kin, sigma)`` of the distal joints seen on the ground (``cfg["p"]`` replaced): in the
    belt's frame for a constant belt; for a ground that moves frame by frame (analysis/ground.py)
    minus its travel, and the noise again in its frame (the captured stance feet accelerated
    with the ground); unchanged on a still ground."""
    fps, n = cfg["fps"], cfg["n"]
    if bt.get("kind") == "per_frame":
        cfg["p"] = cfg["p"] - _ground.travel(bt["steps"])[:, None, None, :]
        kin = _kinematics(cfg["p"], fps)
        rest_low = _pick(kin["rest"], kin["arg"])
        return kin, noise_sigma(kin["low"], rest_low <= np.quantile(rest_low, 1.0 / 3.0, axis=0))
    if bt["in_place"]:
        cfg["p"] = cfg["p"] - _sup.belt_travel(n, fps, bt["velocity"])[:, None, None, :]
        kin = _kinematics(cfg["p"], fps)
    return kin, sigma


def _belt(motion, rig, belt, low, arg, cfg, sigma) -> dict:
    """The belt of :func:`detect`: detected (``belt=None``), refused (``False``) or imposed."""
    root, fps, n = cfg["root"], cfg["fps"], cfg["n"]
    if belt is None:
        bust = motion.positions[:, motion.skeleton.index(rig.spine["bust"])]
        fwd = (bust - root).mean(axis=0)
        fwd[1] = 0.0
        fwd = fwd / max(float(np.linalg.norm(fwd)), 1e-12)
        bt = belt_velocity(low, root, fps, cfg["L"], sigma, forward=fwd, joints=(cfg["p"], arg))
        # or a ground that moves frame by frame (a root pinned at every frame): analysis/ground.py;
        # like a constant belt, only under a root that does not travel
        if bt["root_speed"] < IN_PLACE_ROOT_FRACTION * bt.get("feet_speed", 0.0):
            bt = _ground.choose(motion, rig, cfg["p"], bt, cfg["L"], fps)
        return bt
    if np.ndim(belt) == 2:
        return _ground.per_frame_belt(belt, fps)
    if belt is False:
        return {"in_place": False, "velocity": np.zeros(3), "speed": 0.0,
                "root_speed": float(np.hypot(*(root[-1] - root[0])[[0, 2]]) / max((n - 1) / fps, 1e-12)),
                "share": 0.0}
    v3 = np.asarray(belt, dtype=np.float64).reshape(3)
    return {"in_place": True, "velocity": v3, "speed": float(np.hypot(v3[0], v3[2])),
            "root_speed": 0.0, "share": 1.0}


def _proposed(cfg, sigma):
    """``(h, v)``: the user's, else ``max(HEIGHT_REL L, K_H sigma)``, ``max(SPEED_REL L/s,
    K_V sigma fps)``."""
    L, fps = cfg["L"], cfg["fps"]
    h = max(HEIGHT_REL * L, K_H * sigma) if cfg["h_user"] is None else cfg["h_user"]
    v = max(SPEED_REL * L, K_V * sigma * fps) if cfg["v_user"] is None else cfg["v_user"]
    return h, v


def _support_mask(cfg, kin, hj, h, v):
    """The decision (lowest joint under ``h``, stillest joint under ``h`` slower than ``v``)
    and its clean-up."""
    foot_rest = np.where(hj < h, kin["rest"], np.inf).min(axis=2)
    raw = (hj.min(axis=2) < h) & (foot_rest < v)
    return clean_mask(raw, cfg["min_phase_f"], cfg["min_gap_f"])


def _decide(cfg, kin, sigma, levels) -> dict:
    """Thresholds, floor, heights ``hj (F, 4, 3)`` and the cleaned support mask, with the
    second noise pass (the planted feet's spread about their path or mean: it also sees
    noise correlated from frame to frame, which second differences miss) and the planted
    feet's spread and smoothness the boundary check needs."""
    p, L = cfg["p"], cfg["L"]
    h, v = _proposed(cfg, sigma)
    still0 = np.min(kin["rest"], axis=2) < v
    fm = floor_model(kin["low"], clean_mask(still0, cfg["min_phase_f"], cfg["min_gap_f"]), L, sigma, levels)
    hj = _sup.height_above_floor(p, fm["slope"], fm["levels"][None, :, None])   # (F, 4, 3)
    contact = _support_mask(cfg, kin, hj, h, v)
    stats = planted_stats(p, hj, contact)
    planted, n_dev, lag1 = stats["path"]
    lag1 = lag1 if n_dev >= _sup.NOISE_MIN_SAMPLES else 0.0
    # about the mean is the more precise estimate where the feet are still (one parameter per
    # phase, not two); about the path where they creep (the creep is no noise): the smaller
    about_mean, n_mean = stats["mean6"]
    if n_mean >= _sup.NOISE_MIN_SAMPLES:
        planted = min(planted, about_mean)
    noise_source = "second differences of the stiller frames"
    if n_dev >= _sup.NOISE_MIN_SAMPLES and planted > 0:
        # it replaces the first estimate (as in the earlier one-floor detector): second
        # differences of the stiller frames include feet that still move a little
        sigma, noise_source = planted, "spread of planted feet (about their path or mean, the smaller)"
        h_new, v_new = _proposed(cfg, sigma)
        if h_new != h or v_new != v:
            # the speed threshold only grows (a first pass that kept a foot keeps it)
            h, v = h_new, (max(v, v_new) if cfg["v_user"] is None else v)
            contact = _support_mask(cfg, kin, hj, h, v)
            stats = planted_stats(p, hj, contact)
    # the boundary check tolerates what planted feet do: their spread about where they stand
    # (noise, soft tissue that wobbles smoothly, a paw that creeps) ...
    spread, n_sp, lag1_m, lag1_w = stats["mean"]
    enough = n_sp >= _sup.NOISE_MIN_SAMPLES
    # ... and needs to know whether it is white: deviations about the phases' means correlated
    # from frame to frame beyond what white noise gives (-1/m per phase of m frames) are a
    # wobble or a roll, even where no phase is long enough for the path estimate
    lag1_mean = lag1_m - lag1_w if enough else 0.0
    return {"h": h, "v": v, "sigma": sigma, "noise_source": noise_source, "floor": fm, "hj": hj,
            "contact": contact, "lag1": lag1, "lag1_mean": lag1_mean,
            "smooth": lag1 > SMOOTH_LAG1 or lag1_mean > SMOOTH_LAG1,
            "sigma_trim": max(sigma, spread) if enough else sigma}


def _thresholds(cfg, dec, bt, ground_auto, refine, moved, isolated, n_iso) -> dict:
    """The ``thresholds`` dict of :func:`detect` (docs/supports.md section 5)."""
    L, h, v, fm = cfg["L"], dec["h"], dec["v"], dec["floor"]
    h_user, v_user = cfg["h_user"], cfg["v_user"]
    a, b = fm["slope"]
    return {
        "height": float(h), "speed": float(v),
        "auto": h_user is None and v_user is None,
        "height_auto": h_user is None, "speed_auto": v_user is None,
        "height_rel": float(h / L), "speed_rel": float(v / L),
        "leg_length": L, "leg_lengths": {f: float(x) for f, x in zip(FEET, cfg["legs"])},
        "noise": float(dec["sigma"]), "noise_source": dec["noise_source"],
        "planted_spread": float(dec["sigma_trim"]), "planted_lag1": float(dec["lag1"]),
        "planted_lag1_mean": float(dec["lag1_mean"]), "planted_smooth": bool(dec["smooth"]),
        "refine_tolerance": float(max(PRED_FLOOR_REL * L, K_VETO * dec["sigma_trim"])),
        "ground_auto": ground_auto,
        "contact_levels": {f: float(x) for f, x in zip(FEET, fm["levels"])},
        "contact_levels_auto": bool(fm["levels_auto"]),
        "floor_slope": [float(a), float(b)], "floor_tilt_deg": float(fm["tilt_deg"]),
        "in_place": bool(bt["in_place"]),
        "belt_velocity": [float(x) for x in bt["velocity"]], "belt_speed": float(bt["speed"]),
        "root_speed": float(bt["root_speed"]),
        "belt_kind": bt.get("kind", "constant" if bt["in_place"] else "still"),
        "min_phase_s": float(cfg["min_phase_s"]), "min_gap_s": float(cfg["min_gap_s"]),
        "min_phase_frames": cfg["min_phase_f"], "min_gap_frames": cfg["min_gap_f"],
        "refine": bool(refine), "refined_ends": int(moved),
        "isolated": bool(isolated), "isolated_supports": n_iso,
        "isolated_rest_min": _sup.ISOLATED_REST_MIN,
        "speed_measure": "rest speed (min of backward/forward frame steps) of the stillest low distal joint",
        "rule": (f"support iff the lowest distal joint is < h above the foot's contact level (floor "
                 f"plane + per-foot level) and the stillest distal joint under h has rest speed < v; "
                 f"h = max({HEIGHT_REL:g} L, {K_H:g} sigma), v = max({SPEED_REL:g} L/s, {K_V:g} sigma fps); "
                 f"gaps < min_gap filled, phases < min_phase dropped (min = {MIN_DURATION_REL:g} sqrt(L/g)); "
                 f"an end moved (at most max({MAX_SHIFT}, {MAX_SHIFT_S:g} s) frames) only where the foot is off "
                 f"the stance's path by more than {K_VETO:g} sigma_t (with the path's gain and allowance)"),
    }


def _stance_drift(p, contact, fps):
    """Mean velocity ``(3,)`` (m/s, horizontal) of the feet's extremities over the first half of
    their phases of at least 5 frames (end minus start over the summed durations), or None."""
    c, s, e = runs(contact)
    ok = (e - s) >= 5
    if not ok.any():
        return None
    # the first half of each phase (after its first frame): a paw that rolls creeps mostly
    # towards lift-off, and its creep is not the belt's
    c, s, e = c[ok], s[ok] + 1, (s[ok] + e[ok]) // 2
    q = p[:, :, 2]                                          # extremities (F, 4, 3)
    disp = (q[e, c] - q[s, c]).sum(axis=0)
    dur = float((e - s).sum()) / fps
    out = disp / dur
    out[1] = 0.0
    return out
