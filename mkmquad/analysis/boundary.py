"""Boundary check of the support detector: where exactly a foot lands and leaves
(docs/supports.md section 4).

The speed test is decided frame by frame, so it keeps a foot that has just begun to leave
(or has almost landed) when it moved less than ``v / fps`` in that frame.  Each phase end
inside the clip is checked here; a touchdown is a lift-off of the motion played backwards,
so one rule serves both.  Only frames of the phase can go, at most ``M`` per end: the check
never adds frames, and it never shortens a stance in which the foot stays on its path.

Every number derives from the noise ``sigma``, the planted feet's spread ``sigma_t``, the
leg length (``PRED_FLOOR_REL L``) or the frame rate (``MAX_SHIFT_S``).  Vectorized over
phase ends; the only loops run over the few candidate frames of an end and over the feet.
"""

from __future__ import annotations

import numpy as np

from mkmquad.analysis.runs import fill_runs, runs

#: how far (frames) an end may move: at least MAX_SHIFT frames, and MAX_SHIFT_S seconds of
#: frames (the speed test can keep a foot that leaves slowly for a few frames; 0.05 s: 3
#: frames at 60 fps, 6 at 120)
MAX_SHIFT = 2
MAX_SHIFT_S = 0.05
#: frames of the stance before the candidates that define its path: the gain of their mean
#: is within 4 % of its limit (sqrt(1 + 1/12)), and a line still describes a creeping paw
PRED_WINDOW = 12
#: a line (a slide) replaces the still point when it predicts the next frame differently by
#: more than K_PRED standard deviations of that difference; the limit of the hinge's frames
#: after the phase is K_PRED standard deviations of a frame's offset
K_PRED = 3.0
#: a candidate has left when its offset along the departure exceeds K_VETO standard
#: deviations of a planted frame's offset from the path (a planted frame strays that far
#: along a given direction in 0.6 % of frames)
K_VETO = 2.5
#: a planted paw's creep (its median step in the stance, beyond the noise) may grow this
#: much per frame towards lift-off (a u^2 roll doubles its step over the last half stance)
ROLL_GROWTH = 2.0
#: steps of pure noise (3-D, sigma per coordinate) have a median of 2.2 sigma
CREEP_NOISE = 3.0
#: frames of the stance that must remain to define its path before more than one frame at
#: an end may be taken out
MIN_PATH_FRAMES = 4
#: a leading frame of the path window whose step to the next exceeds this many median steps
#: of the window (plus the noise margin) is the foot still arriving: not part of the path
ARRIVE_STEPS = 3.0
#: the footprint of a still foot: the frames of the phase within K_FOOTPRINT sigma_t of it
K_FOOTPRINT = 3.5
#: hinge fit of the departure: frames after the phase it may use (at most), its grid
#: (frames: the break to a twentieth of a frame), how many frames earlier than the offset
#: test it may put the break, and, where the departure is a line (fewer than HINGE_QUAD_MIN
#: frames after the phase), the frames beyond HINGE_CAP limits it takes (one: further out a
#: foot that accelerates away is no longer on a line)
HINGE_AFTER = 3
HINGE_STEP = 0.05
HINGE_BACK = 2
HINGE_CAP = 3.0
HINGE_DEPARTED = 1
#: usable frames after the phase for the quadratic departure (three: one more than its two
#: parameters, so that the residual, not the slope alone, tells where the break is)
HINGE_QUAD_MIN = 3
#: ends of one foot (lift-offs, or touchdowns) that make the pooled prior of its departure:
#: a median and a MAD need a few
HINGE_POOL_MIN = 4
#: the hinge assumes white noise about a fixed footprint: it takes frames out only when the
#: planted feet's spread about where they stand is at most this many noise sigmas and their
#: deviations are not correlated from frame to frame (no smooth soft-tissue wobble, no roll);
#: otherwise it may only keep frames the offset test took out
HINGE_WHITE = 1.5
#: ... and only where at least this many stance frames give the footprint (those within
#: K_FOOTPRINT sigma_t of it): as many as the offset test needs to define a path
HINGE_MIN_FRAMES = MIN_PATH_FRAMES
#: the smallest offset that counts, x L (clean data: numerical noise only)
PRED_FLOOR_REL = 2e-4


def _prediction_weights_exact(valid, degree, lead=1):
    """Weights ``(K, W)`` that predict the value at ``t = W - 1 + lead`` from the valid
    samples at ``t = 0 .. W-1`` by least squares with a polynomial of ``degree`` (lower
    degrees where too few samples are valid: a constant from one sample)."""
    k, w = valid.shape
    t = np.arange(w, dtype=np.float64) / w                  # scaled: well conditioned
    m = valid.sum(axis=1)
    deg = np.minimum(degree, np.maximum(m - 1, 0))           # (K,)
    X = np.stack([t ** d for d in range(degree + 1)], axis=1)          # (W, D+1)
    tp = np.broadcast_to((w - 1 + np.asarray(lead, dtype=np.float64)) / w, (k,))
    xp = np.stack([tp ** d for d in range(degree + 1)], axis=1)           # (K, D+1)
    wt = valid.astype(np.float64)
    A = np.einsum("kw,wi,wj->kij", wt, X, X)                            # (K, D+1, D+1)
    # unused powers: identity rows so the system stays solvable, their coefficient 0
    use = np.arange(degree + 1)[None, :] <= deg[:, None]                # (K, D+1)
    A = np.where(use[:, :, None] & use[:, None, :], A, 0.0)
    A[:, np.arange(degree + 1), np.arange(degree + 1)] += np.where(use, 0.0, 1.0)
    rhs = np.where(use, xp, 0.0)                                        # (K, D+1)
    c = np.linalg.solve(A, rhs[..., None])[..., 0]                      # (K, D+1)
    return np.einsum("ki,wi,kw->kw", c * use, X, wt)


_TABLES = {}


def _tables(w, max_lead):
    """Prediction weights of degrees 0, 1, 2 ``(W + 1, max_lead + 1, W)`` for windows whose
    valid frames are the last ``nv`` (``nv = 0 .. W``), leads ``0 .. max_lead``, and their
    noise gains (they depend on ``nv`` and the lead only); cached."""
    key = (w, max_lead)
    if key not in _TABLES:
        nv = np.arange(w + 1)
        valid = np.arange(w)[None, :] >= (w - nv)[:, None]               # (W+1, W) suffixes
        tabs = []
        for degree in (0, 1, 2):
            tab = np.zeros((w + 1, max_lead + 1, w))
            for lead in range(max_lead + 1):        # nv = 0: nothing to predict from (zeros)
                tab[1:, lead] = _prediction_weights_exact(valid[1:], degree, lead)
            tabs.append(tab)
        w0, wl, wq = tabs
        _TABLES[key] = {"w0": w0, "wl": wl, "wq": wq,
                        "g0": np.sqrt(1.0 + (w0 ** 2).sum(axis=2)), "gl": np.sqrt(1.0 + (wl ** 2).sum(axis=2)),
                        "g01": np.sqrt(((wl[:, 1] - w0[:, 1]) ** 2).sum(axis=1)),
                        "g12": np.sqrt(((wq - wl) ** 2).sum(axis=2))}
    return _TABLES[key]


def _gather(p, t, c, j):
    """``p[t, c, j]`` ``(..., 3)`` for ``p (F, 4, 3, 3)`` and broadcastable index arrays
    (``np.take`` on the flat array: several times faster than fancy indexing over 3 axes)."""
    n, nc, nj = p.shape[:3]
    flat = (np.asarray(t) * nc + c) * nj + j
    return np.take(p.reshape(n * nc * nj, 3), flat, axis=0)


def _norm(a):
    """Euclidean norm over the last axis (``np.linalg.norm`` without its overhead)."""
    return np.sqrt(np.einsum("...c,...c->...", a, a))


def _apply(tab, nv, y):
    """``tab[nv[k]] @ y[k]`` ``(K, L+1, 3)`` for weights ``tab (W+1, L+1, W)``."""
    return tab[nv] @ y


def _path(y, valid, sigma, floor, max_lead):
    """The path of the stance frames ``y (K, W, 3)`` (``valid (K, W)``, a suffix of the
    window) extrapolated ``1 .. max_lead`` frames past the last of them.

    The simplest path the stance frames support: the foot still (their mean) unless a line
    (a slide) predicts the next frame differently by more than the noise allows (``K_PRED``
    standard deviations of that difference, plus ``floor``); with a line, the part of the
    quadratic fit's prediction that differs from the line's by more than the noise allows is
    allowed on top (a paw that rolls faster and faster); and so is the creep the stance shows
    frame to frame beyond its noise (median step less ``CREEP_NOISE sigma``), ``ROLL_GROWTH``
    times per frame of lead.

    Returns
    -------
    pred : ndarray, shape (K, max_lead + 1, 3)
        Prediction at lead ``0 .. max_lead`` (lead 0 unused).
    gain : ndarray, shape (K, max_lead + 1)
        Noise gain of a frame minus its prediction, ``sqrt(1 + sum w^2)``.
    allowance : ndarray, shape (K, max_lead + 1)
        Metres allowed on top of the noise (curvature, creep).
    still : ndarray of bool, shape (K,)
        The path is a point (no slide, no creep).
    """
    k, w = valid.shape
    nv = valid.sum(axis=1)
    tb = _tables(w, max_lead)
    const = _apply(tb["w0"], nv, y)                                      # (K, L+1, 3)
    lin = _apply(tb["wl"], nv, y)
    # a line needs 3 frames to be told from noise and an arriving foot; fewer: a point
    moving = (_norm(lin[:, 1] - const[:, 1]) > K_PRED * tb["g01"][nv] * sigma + floor) & (nv >= 3)
    pred = const
    gain = tb["g0"][nv]
    allowance = np.zeros((k, max_lead + 1))
    if moving.any():
        mv, nm = np.flatnonzero(moving), nv[moving]
        quad = _apply(tb["wq"], nm, y[mv])
        pred = const.copy()
        pred[mv] = lin[mv]
        gain = gain.copy()
        gain[mv] = tb["gl"][nm]
        allowance[mv] = np.maximum(_norm(quad - lin[mv]) - K_PRED * tb["g12"][nm] * sigma, 0.0)
    # creep: the median of the valid steps (a suffix of nv - 1 steps); invalid ones sort last
    pair = valid[:, 1:] & valid[:, :-1]
    med = np.where(pair.sum(axis=1) >= 2, _masked_median(_norm(np.diff(y, axis=1)), pair), 0.0)
    creep = np.maximum(med - CREEP_NOISE * sigma, 0.0)
    allowance += ROLL_GROWTH * creep[:, None] * np.arange(max_lead + 1)[None, :]
    return pred, gain, allowance, ~moving & (creep <= 0)


def _masked_median(a, mask):
    """Lower median ``(K,)`` of each row of ``a (K, N)`` over ``mask`` (0 where empty)."""
    srt = np.sort(np.where(mask, a, np.inf), axis=1)
    cnt = mask.sum(axis=1)
    med = srt[np.arange(a.shape[0]), np.maximum(cnt - 1, 0) // 2]
    return np.where((cnt > 0) & np.isfinite(med), med, 0.0)


def _footprint(p, c, j, s, e, wf, tol):
    """Planted position ``(K, 3)`` of joint ``j`` over the last ``wf`` frames of each phase
    ``[s, e)`` of foot ``c``, and how many frames gave it.

    The median over the stiller half of the frames (by the smaller of the steps next to a
    frame; three frames or fewer: the lowest one, an arriving or leaving foot is above it),
    then, twice, the mean of the frames within ``tol`` of the estimate: under noise the mean
    of all planted frames is the efficient estimate, and a frame or two of the foot arriving
    or leaving does not pull it.
    """
    k = c.size
    rows = np.arange(k)
    idx = e[:, None] - wf + np.arange(wf)[None, :]
    val = idx >= s[:, None]
    q = _gather(p, np.maximum(idx, 0), c[:, None], j[:, None])          # (K, wf, 3)
    st = np.where(val[:, 1:] & val[:, :-1], _norm(np.diff(q, axis=1)), np.inf)
    rest = np.minimum(np.concatenate([st[:, :1], st], axis=1), np.concatenate([st, st[:, -1:]], axis=1))
    rest = np.where(val, rest, np.inf)
    nv = val.sum(axis=1)
    med = np.sort(rest, axis=1)[rows, np.maximum(nv - 1, 0) // 2]
    half = val & (rest <= med[:, None])
    # per-coordinate median of the stiller half: sorted with the others last
    nh = half.sum(axis=1)
    srt = np.sort(np.where(half[..., None], q, np.inf), axis=1)
    lo_i, hi_i = np.maximum(nh - 1, 0) // 2, np.maximum(nh, 1) // 2
    a = 0.5 * (srt[rows, lo_i] + srt[rows, hi_i])
    low = np.argmin(np.where(val, q[..., 1], np.inf), axis=1)
    a = np.where(((nv < 4) | (nh == 0))[:, None] | ~np.isfinite(a), q[rows, low], a)
    m = np.ones(k, np.int64)
    for _ in range(2):
        sel = val & (_norm(q - a[:, None, :]) <= tol)
        cnt = sel.sum(axis=1)
        a = np.where((cnt > 0)[:, None], np.einsum("kw,kwc->kc", sel.astype(np.float64), q)
                     / np.maximum(cnt, 1)[:, None], a)
        m = np.where(cnt > 0, cnt, m)
    return a, m


def _next_start(cols, st, c, e, n):
    """Start ``(K,)`` of the next phase of the same foot after each end ``e`` (``n`` if none),
    from the runs ``(cols, st)`` ordered by column then start."""
    key_all = cols * (n + 1) + st
    pos = np.searchsorted(key_all, c * (n + 1) + e)
    pos_c = np.minimum(pos, key_all.size - 1)
    has = (pos < key_all.size) & (cols[pos_c] == c)
    return np.where(has, st[pos_c], n)


def _stance_window(p, hj, c, s, e, shift_max, ts, floor):
    """Joint, candidates and path window of each phase end ``[s, e)``.

    The joint is the lowest distal joint at ``e - 1``; the candidates are the last ``M =
    min(shift_max, e - s - MIN_PATH_FRAMES)`` frames (at least 1) from ``first = e - M``.
    The window: up to ``PRED_WINDOW`` frames before them, without the phase's first frames
    while enough remain (the foot may still be arriving: the other end is checked after this
    one), nor the leading frames whose step to the next exceeds ``ARRIVE_STEPS`` median steps
    of the window plus the noise margin.

    Returns ``j, m, first, y (K, W, 3), valid (K, W)`` (a suffix) and ``start (K,)``, the
    first frame of the window that counts.
    """
    k = c.size
    j = np.argmin(hj[e - 1, c], axis=1)
    m = np.minimum(shift_max, np.maximum(e - s - MIN_PATH_FRAMES, 1))
    first = e - m
    widx = first[:, None] - PRED_WINDOW + np.arange(PRED_WINDOW)[None, :]
    skip = np.minimum(shift_max, np.maximum(first - s - 3, 0))
    valid = widx >= (s + skip)[:, None]
    y = _gather(p, np.maximum(widx, 0), c[:, None], j[:, None])         # (K, W, 3)
    wst = _norm(np.diff(y, axis=1))                  # (K, W-1): frame i -> i+1
    pair = valid[:, 1:]
    big = pair & (wst > ARRIVE_STEPS * _masked_median(wst, pair)[:, None] + K_PRED * np.sqrt(2.0) * ts + floor)
    # leading run of big steps among the valid pairs, leaving at least 2 frames
    lead_run = np.cumprod(np.where(pair, big, True), axis=1).astype(bool) & pair
    n_arrive = np.minimum(lead_run.sum(axis=1), np.maximum(valid.sum(axis=1) - 2, 0))
    first_valid = PRED_WINDOW - valid.sum(axis=1) + n_arrive
    valid = np.arange(PRED_WINDOW)[None, :] >= first_valid[:, None]
    return j, m, first, y, valid, first - PRED_WINDOW + first_valid


def _sequential_trim(p, c, j, m, first, start, direction, sigma, ts, floor, shift_max, path0):
    """Frames ``(K,)`` to take out: the earliest candidate that is off the path of the stance
    frames before it (lead 1), and from which every later candidate is off that path too
    (noise pokes out now and then; a leaving foot stays out).

    Off: the offset along the departure exceeds ``K_VETO`` standard deviations of a planted
    frame's offset (``gain sigma_t``), or ``floor``, plus the path's allowance (curvature,
    creep), all scaled by ``K_VETO / K_PRED`` from the path's limit.  Each candidate is
    predicted from the frames just before it, so a paw that rolls or a wobble that drifts is
    followed frame by frame rather than extrapolated over several.
    """
    n, k, w, sm = p.shape[0], c.size, PRED_WINDOW, shift_max
    # one window from PRED_WINDOW frames before the first candidate to the last: candidate q
    # sees its slice [q, q + W); candidate 0's is the window of the path already fitted
    # (``path0``: prediction, gain, allowance), the others are fitted at once (K (S - 1) rows)
    widx = first[:, None] - w + np.arange(w + sm)[None, :]
    big = _gather(p, np.clip(widx, 0, n - 1), c[:, None], j[:, None])  # (K, W + S, 3)
    qs = np.arange(sm)
    pred = np.empty((k, sm, sm, 3))
    lim = np.empty((k, sm, sm))
    p0, g0, a0 = path0
    pred[:, 0] = p0[:, 1:sm + 1]
    lim[:, 0] = (np.maximum(K_PRED * g0 * ts, floor) + a0)[:, 1:sm + 1]
    if sm > 1:
        sl = qs[1:, None] + np.arange(w)[None, :]                      # (S-1, W)
        y = big[:, sl].reshape(k * (sm - 1), w, 3)
        valid = (widx[:, sl] >= start[:, None, None]).reshape(k * (sm - 1), w)
        pq, gq, aq, _ = _path(y, valid, sigma, floor, sm)
        pred[:, 1:] = pq[:, 1:].reshape(k, sm - 1, sm, 3)
        lim[:, 1:] = (np.maximum(K_PRED * gq * ts, floor) + aq)[:, 1:].reshape(k, sm - 1, sm)
    # candidate q + lead - 1 from the path of candidate q's window, lead 1 .. S
    fr = np.minimum(qs[:, None] + qs[None, :], sm - 1)                 # (S, S)
    r = big[:, w + fr] - pred
    x = np.einsum("kqlc,kc->kql", r, direction)
    past = (qs[None, :, None] + qs[None, None, :] + 1) > m[:, None, None]         # beyond the candidates
    off = (x > (K_VETO / K_PRED) * lim) | past
    hit = np.all(off, axis=2) & (qs[None, :] < m[:, None])                        # (K, S)
    q0 = np.argmax(hit, axis=1)
    return np.where(hit.any(axis=1), m - q0, 0)


def _log_phi(z):
    """``log Phi(z)`` of the standard normal distribution, vectorized (the erfc of Abramowitz
    and Stegun 7.1.26, relative error < 1.5e-7, and the asymptotic tail below z = -5)."""
    z = np.asarray(z, dtype=np.float64)
    a = np.abs(z) / np.sqrt(2.0)
    t = 1.0 / (1.0 + 0.3275911 * a)
    poly = t * (0.254829592 + t * (-0.284496736 + t * (1.421413741 + t * (-1.453152027 + t * 1.061405429))))
    tail = 0.5 * poly * np.exp(-a * a)                  # Phi(-|z|)
    out = np.where(z >= 0, np.log1p(-tail), np.log(np.maximum(tail, 1e-300)))
    zz = np.minimum(z, -5.0)
    asym = -0.5 * zz * zz - np.log(-zz * np.sqrt(2.0 * np.pi)) + np.log1p(-1.0 / (zz * zz))
    return np.where(z < -5.0, asym, out)


def _hinge_logp(sums, s2, quad, mu, prec):
    """Log posterior ``(K, G)`` of the break on its grid and the departure ``(w, q)`` at each
    break, for the hinge's sums ``(s11, s12, s22, b1, b2, xx)`` (``(K, G)``), noise variance
    ``s2 (K, 1)``: the Gaussian evidence of the linear model ``w d + q d^2`` (``quad``; else
    ``w d``) under a Gaussian prior of mean ``mu (K, 2)`` and diagonal precision ``prec (K, 2)``
    (zero: flat), times the prior's share of ``w >= 0``."""
    s11, s12, s22, b1, b2, xx = sums
    qd = quad[:, None]
    pw, pq = prec[:, :1], np.where(qd, prec[:, 1:], 0.0)
    mw, mq = mu[:, :1], np.where(qd, mu[:, 1:], 0.0)
    a11 = s11 / s2 + pw
    a12 = np.where(qd, s12 / s2, 0.0)
    a22 = np.where(qd, s22 / s2 + pq, 1.0)
    r1, r2 = b1 / s2 + pw * mw, np.where(qd, b2 / s2 + pq * mq, 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        det = a11 * a22 - a12 * a12
        inv = 1.0 / np.where(det > 0, det, 1.0)
        w = (a22 * r1 - a12 * r2) * inv
        q = (a11 * r2 - a12 * r1) * inv
        good = (det > 1e-12 * a11 * a22) & (s11 > 0)
        logp = (-0.5 * (xx / s2 + pw * mw * mw + pq * mq * mq - (w * r1 + q * r2))
                - 0.5 * np.log(np.where(good, det, 1.0)) + _log_phi(w / np.sqrt(a22 * inv)))
    return np.where(good, logp, -np.inf), w, q


def _pooled_prior(th, pool, group, s_x, pool_rows):
    """Mean and diagonal precision ``(K, 2)`` of the prior of the departure ``(w, q)`` of each
    end of ``pool_rows``: the median and ``1 / spread^2`` (spread 1.4826 MAD, at least
    ``s_x``) of the fitted departures ``th (K, 2)`` of the ends ``pool`` of its ``group``,
    where the group has at least ``HINGE_POOL_MIN`` of them (else zero precision: flat)."""
    mu, prec = np.zeros_like(th), np.zeros_like(th)
    for g in np.unique(group[pool]):               # the feet: at most four
        sel = pool & (group == g)
        if sel.sum() < HINGE_POOL_MIN:
            continue
        med = np.median(th[sel], axis=0)
        spread = np.maximum(1.4826 * np.median(np.abs(th[sel] - med), axis=0), s_x[sel].min())
        tgt = pool_rows & (group == g)
        mu[tgt], prec[tgt] = med, 1.0 / spread ** 2
    return mu, prec


def _hinge_trim(x, ok, lim, m, shift_max, s_x, group=None):
    """Frames ``(K,)`` the hinge takes out: ``x(t) = 0`` up to a break ``tau``, then a
    departure, fitted to the offsets of the candidates and the frames after the phase
    (``x (K, NA)``, ``ok`` where usable); frames ``t <= tau`` stay.

    The departure is ``w d + q d^2`` (``d = t - tau``: a foot may leave at speed, a velocity
    jump at the event, or from rest, accelerating) when at least ``HINGE_QUAD_MIN`` frames
    after the phase are usable, else a line ``w d`` over the frames up to the
    ``HINGE_DEPARTED``-th beyond ``HINGE_CAP`` limits ``lim`` (further out a foot that
    accelerates away is no longer on a line).  ``tau`` has a uniform prior on a
    ``HINGE_STEP`` grid; the posterior of ``tau`` is the evidence of the departure model
    (:func:`_hinge_logp`: the Gaussian likelihood of the residual, noise ``s_x``, integrated
    over the departure's parameters -- with a flat prior a break just before a frame would
    fit that frame with any slope, however steep, as well as the true break does).  The
    break is the posterior median: the Bayes answer for an event time uniform in the frame
    interval.

    ``group (K,)`` (the foot): the ends of one foot in a clip leave alike (a steady gait
    repeats its strides), so once each end's departure is fitted with a flat prior, the
    median and the spread (1.4826 MAD, at least ``s_x`` per frame) of those of its group
    (``HINGE_POOL_MIN`` ends or more) are the prior of a second fit.
    """
    na, k = x.shape[1], x.shape[0]
    after = np.arange(na)[None, :] >= m[:, None]
    beyond = after & ok & (x > HINGE_CAP * lim)
    prior_beyond = np.cumsum(beyond, axis=1) - beyond
    quad = (after & ok).sum(axis=1) >= HINGE_QUAD_MIN                  # (K,)
    use = np.where(quad[:, None], ok, ok & ~(after & (prior_beyond >= HINGE_DEPARTED)))
    tq = np.arange(na, dtype=np.float64)[None, None, :]
    taus = np.arange(-1.0, shift_max + 1e-9, HINGE_STEP)
    d1 = np.where(use[:, None, :], np.maximum(tq - taus[None, :, None], 0.0), 0.0)   # (K, G, NA)
    d2 = d1 * d1
    xw = np.where(use, x, 0.0)[:, None, :]
    sums = (d2.sum(axis=2), (d2 * d1).sum(axis=2), (d2 * d2).sum(axis=2), (d1 * xw).sum(axis=2),
            (d2 * xw).sum(axis=2), (xw * xw).sum(axis=2))
    s2 = (s_x * s_x)[:, None]
    inside = taus[None, :] <= (m - HINGE_STEP + 1e-9)[:, None]
    rows = np.arange(k)

    def fit(mu, prec):
        logp, w, q = _hinge_logp(sums, s2, quad, mu, prec)
        logp = np.where(inside, logp, -np.inf)
        best = np.argmax(logp, axis=1)
        return logp, logp[rows, best], np.stack([w[rows, best], q[rows, best]], axis=1)

    logp, top, th = fit(np.zeros((k, 2)), np.zeros((k, 2)))
    if group is not None:
        mu, prec = _pooled_prior(th, np.isfinite(top) & quad, group, s_x, quad)
        if np.any(prec > 0):
            logp, top, _ = fit(mu, prec)
    found = np.isfinite(top)
    with np.errstate(invalid="ignore", over="ignore"):
        lik = np.where(np.isfinite(logp), np.exp(logp - top[:, None]), 0.0)
    cum = np.cumsum(lik, axis=1)
    gi = np.argmax(cum >= 0.5 * cum[:, -1:], axis=1)
    planted = np.floor(np.where(found, taus[gi], 0.0) + 1e-9).astype(np.int64) + 1
    return np.where(found, np.clip(m - planted, 0, None), 0)


def _hinge_offsets(p, c, j, m, first, nxt, n, na, ref):
    """Offsets ``x (K, NA)`` of the candidates (``i < M``, frame ``first + i``) and of the
    frames after the phase from the reference ``ref (K, NA, 3)``, along the direction in which
    the first frame after the phase left it, and where they are usable (``ok``: before the
    foot's next phase, at most ``HINGE_AFTER`` frames after the phase)."""
    rows = np.arange(c.size)
    ii = np.arange(na)[None, :]
    u = first[:, None] + ii
    q = _gather(p, np.minimum(u, n - 1), c[:, None], j[:, None]) - ref            # (K, NA, 3)
    r = q[rows, m]
    direction = r / np.maximum(_norm(r)[:, None], 1e-300)
    ok = (u < np.minimum(nxt, n)[:, None]) & (ii < (m + HINGE_AFTER)[:, None])
    return np.einsum("kac,kc->ka", q, direction), ok


def _liftoff_trim(p, hj, contact, sigma, floor, shift_max, tol_sigma=None, smooth=False):
    """Frames ``(K,)`` to take out at the end of each phase that a lift-off ends (phase
    ``[s, e)`` with ``e < F``), and the phases ``(c, s, e)``.

    The stance's path (:func:`_path`) from the window of :func:`_stance_window`; for a still
    foot, its footprint over the whole phase (:func:`_footprint`).  The departure's direction:
    the first frame after the phase from the path.  The offset test of
    :func:`_sequential_trim`, then the hinge (:func:`_hinge_trim`): under white noise, from
    the footprint of every end that has ``HINGE_MIN_FRAMES`` frames in it, taking out at most
    ``HINGE_BACK`` frames more; under deviations that are not white (a wobble, a roll), from
    the stance's path, only keeping frames the offset test took out.
    """
    n = contact.shape[0]
    cols, st, en = runs(contact)
    keep = (en < n) & (en - st >= 3)
    c, s, e = cols[keep], st[keep], en[keep]
    if not c.size:
        return np.zeros(0, np.int64), c, s, e
    ts = sigma if tol_sigma is None else tol_sigma
    j, m, first, y, valid, start = _stance_window(p, hj, c, s, e, shift_max, ts, floor)
    na = shift_max + HINGE_AFTER
    pred, gain, allowance, still = _path(y, valid, sigma, floor, na + 1)
    path0 = (pred, gain, allowance)
    # (noise below the smallest offset that counts is numerical: no noise model to fit)
    white = sigma > floor and (tol_sigma is None or tol_sigma <= HINGE_WHITE * sigma) and not smooth
    # a still foot's path: its footprint over the whole phase; under white noise every end's
    # footprint, for the hinge (a path fitted on the few frames of a short stance may read
    # noise as a creep: whether the foot stands still is what the footprint's frames show)
    fr = np.flatnonzero(np.ones(c.size, bool) if white else still)
    anchor = np.zeros((c.size, 3))
    n_fp = np.zeros(c.size, np.int64)
    if fr.size:
        anchor[fr], n_fp[fr] = _footprint(p, c[fr], j[fr], s[fr], e[fr], PRED_WINDOW + shift_max,
                                          max(K_FOOTPRINT * ts, floor))
    use = still & (n_fp >= 2)
    g_fp = np.sqrt(1.0 + 1.0 / np.maximum(n_fp, 1))
    pred = np.where(use[:, None, None], anchor[:, None, :], pred)
    gain = np.where(use[:, None], g_fp[:, None], gain)
    rows = np.arange(c.size)
    r_out = _gather(p, e, c, j) - pred[rows, m + 1]
    direction = r_out / np.maximum(_norm(r_out)[:, None], 1e-300)
    trim = _sequential_trim(p, c, j, m, first, start, direction, sigma, ts, floor, shift_max, path0)
    nxt = _next_start(cols, st, c, e, n)
    if white:
        # under white noise about a still footprint: the hinge from the footprint, which may
        # take out up to HINGE_BACK frames more than the offset test
        hr = np.flatnonzero(n_fp >= HINGE_MIN_FRAMES)
        if hr.size:
            x, ok = _hinge_offsets(p, c[hr], j[hr], m[hr], first[hr], nxt[hr], n, na,
                                   np.broadcast_to(anchor[hr, None, :], (hr.size, na, 3)))
            s_x = np.maximum(g_fp[hr] * ts, floor)
            lim = np.broadcast_to((K_PRED * s_x)[:, None], x.shape)
            hinge = _hinge_trim(x, ok, lim, m[hr], shift_max, s_x, c[hr])
            trim[hr] = np.maximum(trim[hr], np.minimum(hinge, trim[hr] + HINGE_BACK))
    elif sigma > floor:
        # deviations that are not white (a wobble, a roll): the hinge from the stance's path
        # only keeps frames the offset test took out where the departure seen after the
        # phase puts the break after them
        hr = np.flatnonzero(trim > 0)
        if hr.size:
            x, ok = _hinge_offsets(p, c[hr], j[hr], m[hr], first[hr], nxt[hr], n, na, pred[hr, 1:na + 1])
            s_x = np.maximum(gain[hr, 1] * ts, floor)
            lim = (np.maximum(K_PRED * gain * ts, floor) + allowance)[hr, 1:na + 1]
            hinge = _hinge_trim(x, ok, lim, m[hr], shift_max, s_x, c[hr])
            trim[hr] = np.minimum(trim[hr], hinge)
    return np.minimum(trim, m), c, s, e


def _two_frame_phases(p, hj, out, sigma, tol_sigma, floor):
    """Phases of two frames (inside the clip) have no path to fit: the frame that is not
    planted goes, when the two frames are clearly apart.  Returns how many frames went."""
    n = out.shape[0]
    c2, s2, e2 = runs(out)
    two = ((e2 - s2) == 2) & (s2 > 0) & (e2 < n)
    if two.any():
        c2, s2 = c2[two], s2[two]
        j2 = np.argmin(hj[s2 + 1, c2], axis=1)
        h0 = hj[s2, c2, j2]
        h1 = hj[s2 + 1, c2, j2]
        ts = sigma if tol_sigma is None else tol_sigma
        gap = max(K_PRED * np.sqrt(2.0) * ts, floor)
        q = lambda t: p[t, c2, j2]                            # noqa: E731
        apart = _norm(q(s2 + 1) - q(s2)) > gap
        # the planted frame is the lower one, or, at one height, the one the foot passes
        # slowest (its central step: a foot that stops there)
        cen0 = _norm(q(s2 + 1) - q(s2 - 1))
        cen1 = _norm(q(np.minimum(s2 + 2, n - 1)) - q(s2))
        lower0, lower1 = h0 < h1 - gap, h1 < h0 - gap
        level = ~lower0 & ~lower1
        drop_first = apart & (lower1 | (level & (cen0 > cen1 + gap)))
        drop_second = apart & (lower0 | (level & (cen1 > cen0 + gap)))
        out[s2[drop_first], c2[drop_first]] = False
        out[s2[drop_second] + 1, c2[drop_second]] = False
        return int(drop_first.sum() + drop_second.sum())
    return 0


def boundary_check(p, hj, contact, sigma, L, fps=60.0, tol_sigma=None, smooth=False):
    """Check every phase end inside the clip (see the module docstring).

    Parameters
    ----------
    p : ndarray, shape (F, 4, 3, 3)
        Distal joints (in the belt's frame).
    hj : ndarray, shape (F, 4, 3)
        Their heights above the foot's contact level.
    contact : ndarray of bool, shape (F, 4)
    sigma, L : float
        Noise (m), leg length (m).
    fps : float
    tol_sigma : float, optional
        ``sigma_t``, the spread of the planted feet about where they stand (default sigma).
    smooth : bool
        The planted feet's deviations are correlated from frame to frame (no hinge).

    Returns
    -------
    contact : ndarray of bool, shape (F, 4)
    moved : int
        Phase ends moved.
    """
    n = contact.shape[0]
    out = np.asarray(contact, dtype=bool).copy()
    if n < 4:
        return out, 0
    moved = 0
    shift_max = max(MAX_SHIFT, int(np.ceil(MAX_SHIFT_S * fps - 1e-9)))
    floor = PRED_FLOOR_REL * L
    for rev in (False, True):
        # a touchdown is a lift-off of the motion played backwards
        # (contiguous: the gathers index the flat array)
        pp, hh, cc = (np.ascontiguousarray(p[::-1]), hj[::-1], out[::-1]) if rev else (p, hj, out)
        trim, c, s, e = _liftoff_trim(pp, hh, cc, sigma, floor, shift_max, tol_sigma, smooth)
        new_e = e - trim
        moved += int((new_e != e).sum())
        res = cc.copy()
        sh = new_e < e
        fill_runs(n, c[sh], new_e[sh], e[sh], False, res)
        out = res[::-1].copy() if rev else res
    # a phase of two frames (one the checks above left, or one the speed test found) keeps
    # the frame the foot stands on
    moved += _two_frame_phases(p, hj, out, sigma, tol_sigma, floor)
    return out, moved
