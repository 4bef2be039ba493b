"""Sliding supports: a foot that bears weight while it slides along the floor (docs/supports.md,
"Sliding supports").

The detector (:mod:`mkmquad.analysis.stance`) calls a foot in support where it is low *and
still*.  A fore paw that brakes a gallop on a smooth floor can skid: it lands, stays on the
floor, carries the body, and slides forward the whole time, never still.  Such a landing is
found here, from the detection's own thresholds and floor, by these rules (numbered as in
the docs):

1. **Frame of reference**: the distal joints (wrist/ankle, phalanx, extremity) as the
   detector sees them: in the belt's frame for an in-place cycle, heights above the foot's
   own floor (the plane through its contact level, tilt included).
2. **Low**: a distal joint less than ``h`` above the foot's contact level (the detector's
   height band, ``h = max(0.08 L, 5 sigma)``).
3. **Level**: the low joint whose vertical speed is smallest (the one lying on the floor)
   moves vertically slower than ``v`` (the detector's speed threshold, ``max(0.4 L/s,
   5 sigma fps)``): the foot neither lands nor lifts.  Central differences.
4. **Bearing**: that joint moves backwards relative to the body by more than ``v``: its
   horizontal velocity minus the pelvis', along the body's axis (pelvis -> bust,
   horizontal), is below ``-v``; and over the floor it moves slower than the body (its
   horizontal speed below the pelvis').  The body passes over a supporting foot; a swinging
   foot, or a toe dragged along the floor, moves forwards relative to it (where it turns,
   noise alone would pass a plain sign test); a foot that sweeps backwards faster than the
   body moves is on a floor that moves (a root pinned at every frame), not skidding.
5. **A landing without still support**: the run of frames in which that joint (the lowest
   one where none is low) moves backwards relative to the body holds no frame of a still
   support of that foot, a support phase of at least ``max(min_phase, 2)`` frames.  The foot
   swings forwards between two landings; a paw that skids at touchdown and then grips
   belongs to that still support, whose ends the detector places.  One frame cannot show a
   foot still (its rest speed is a single step: a paw that lands slowly and skids on passes).
6. **Long enough, on the floor**: the frames meeting rules 2-5 form a run; its leading and
   trailing frames at which no low joint is within ``tol`` (the detector's tolerance of a
   planted point, ``thresholds["refine_tolerance"] = max(2e-4 L, 2.5 sigma_t)``) of its own
   median height over the run are left out (the paw arriving, or rising off the floor slower
   than ``v``); what is left must last at least ``max(min_phase, 2)`` frames, ``min_phase =
   ceil(0.15 sqrt(L / g) fps)`` the detector's minimum support (one frame has no velocity of
   its own to show a slide).

Such a run is a **sliding support** ``[start, end)``; its **slide speed** is the median
horizontal speed (m/s) of the rule-3 joint over it.  Sliding supports bear weight, so
:func:`add_sliding` puts them in the contact mask (contact, duty factors and gaits count
them) and lists them in ``thresholds["sliding"]``.  Vectorized over frames and feet.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from mkmquad.core.vocabulary import FEET
from mkmquad.analysis import feet as _sup
from mkmquad.analysis.runs import fill_runs, runs

#: the rule as reported in ``thresholds["sliding"]["rule"]``
RULE = ("sliding support: frames not in support where a distal joint is < h above the foot's contact "
        "level and the low joint of least vertical speed moves vertically slower than v and backwards "
        "relative to the body (pelvis, along pelvis -> bust) faster than v and over the floor slower than "
        "the body, in a run of backward frames "
        "holding no support of >= max(min_phase, 2) frames of that foot; ends off the run's floor by more "
        "than refine_tolerance left out; at least max(min_phase, 2) frames")


def _empty(th) -> dict:
    return {"feet": {f: [] for f in FEET}, "height": float(th.get("height", 0.0)),
            "vertical_speed": float(th.get("speed", 0.0)), "tolerance": float(th.get("refine_tolerance", 0.0)),
            "min_frames": max(int(th.get("min_phase_frames", 1)), 2), "rule": RULE}


def sliding_supports(motion, rig, supports) -> dict:
    """Sliding supports of a detection (the rules of the module docstring).

    Parameters
    ----------
    motion : Motion
        ``positions (F, J, 3)``, metres, Y up.
    rig : QuadrupedRig
    supports : SupportPhases
        A detection of :func:`mkmquad.analysis.stance.detect` on ``motion`` (its
        ``thresholds``: ``height``, ``speed``, ``contact_levels``, ``floor_slope``,
        ``in_place``, ``belt_velocity``, ``min_phase_frames``).

    Returns
    -------
    dict
        ``feet``: ``{foot: [[start, end, slide speed m/s], ...]}`` (frames half-open), and the
        numbers used: ``height`` (m, rule 2), ``vertical_speed`` (m/s, rules 3 and 4),
        ``tolerance`` (m, rule 6), ``min_frames`` (rules 5 and 6), ``rule``.
    """
    th = supports.thresholds or {}
    out = _empty(th)
    if motion.n_frames < 3 or "contact_levels" not in th:
        return out
    sig = _signals(motion, rig, th)
    n, need, v = sig["n"], out["min_frames"], float(th["speed"])
    contact = np.asarray(supports.contact, dtype=bool)
    cand = _candidates(sig, contact, v)
    # rule 5: a run of frames moving backwards that holds a still support is that support's
    # landing (the foot swings forwards between two landings); a support of fewer than
    # max(min_phase, 2) frames is no still support: one frame cannot show a foot still (its
    # rest speed is one step, and a paw that lands slowly and then skids is slow over it)
    sc, ss, se = runs(contact)
    short = (se - ss) < need
    still = fill_runs(n, sc[short], ss[short], se[short], False, contact.copy())
    cc, cs, ce = runs(cand)
    # a run touching a still support is in that support's backward run (cheap, first)
    keep = ((ce - cs) >= need) & ~still[np.maximum(cs - 1, 0), cc] & ~still[np.minimum(ce, n - 1), cc]
    if not keep.any():
        return out
    backwards = np.zeros_like(contact)
    for k in np.unique(cc[keep]).tolist():                           # per foot with candidates
        t = np.arange(n)
        backwards[:, k] = _along(sig, t, np.full(n, k), _joint(sig, t, k, v)) < 0.0
    bc, bs, be = runs(backwards)
    cum = np.concatenate([np.zeros((1, 4), np.int64), np.cumsum(still, axis=0)])
    held = cum[be, bc] > cum[bs, bc]
    free = fill_runs(n, bc[~held], bs[~held], be[~held], True, np.zeros_like(contact))
    cc, cs, ce = runs(cand & free)
    keep = (ce - cs) >= need
    tol = float(th.get("refine_tolerance", 0.0))
    for k, s, e in zip(cc[keep].tolist(), cs[keep].tolist(), ce[keep].tolist()):   # per run (few)
        s, e = _on_floor(sig["hj"][s:e, k], sig["low_j"][s:e, k], tol, s, e)
        if e - s >= need:                                            # rule 6
            t = np.arange(s, e)
            speed = np.median(np.hypot(*_velocity(sig, t, np.full(t.size, k), _joint(sig, t, k, v))[[0, 2]]))
            out["feet"][FEET[k]].append([int(s), int(e), float(speed)])
    return out


def _signals(motion, rig, th) -> dict:
    """Rule 1: the distal joints ``p (F, 4, 3, 3)``, their heights ``hj`` above the foot's floor and ``low_j = hj < h`` (rule 2), vertical
    velocities ``vy (F, 4, 3)``, the pelvis' velocity ``root_v (F, 3)``, and the body's
    horizontal axis ``ax (F, 2)`` (pelvis -> bust, x and z); in the belt's frame for an
    in-place cycle."""
    n, fps, pos = motion.n_frames, float(motion.fps), motion.positions
    ix = np.concatenate([_sup.distal_joints(motion, rig).ravel(),
                         [motion.skeleton.index(rig.spine["pelvis"]), motion.skeleton.index(rig.spine["bust"])]])
    q = np.take(pos, ix, axis=1)                                     # (F, 14, 3)
    if th.get("in_place"):
        # the belt's frame, as the detector saw the clip (a uniform shift: the body's axis
        # does not change)
        q = q - _sup.belt_travel(n, fps, th["belt_velocity"])[:, None, :]
    p = q[:, :12].reshape(n, 4, 3, 3)
    levels = np.array([float(th["contact_levels"][f]) for f in FEET])
    hj = _sup.height_above_floor(p, th.get("floor_slope") or (0.0, 0.0), levels[None, :, None])
    axis = q[:, 13, [0, 2]] - q[:, 12, [0, 2]]
    return {"n": n, "fps": fps, "p": p, "hj": hj, "low_j": hj < float(th["height"]),
            "vy": _rate(p[..., 1], fps), "root_v": _rate(q[:, 12], fps),
            "ax": axis / np.maximum(np.hypot(axis[:, 0], axis[:, 1]), 1e-12)[:, None]}


def _candidates(sig, contact, v):
    """Rules 2-4: frames ``(F, 4)`` out of support where rule 3's joint is low, moves
    vertically slower than ``v`` and backwards relative to the body faster than ``v``.  Found
    where some low, level joint moves so (few frames: the search stays cheap where nothing
    slides), then checked on rule 3's joint."""
    low_j = sig["low_j"]
    t, k, j = np.nonzero(low_j & (np.abs(sig["vy"]) < v) & ~contact[..., None])
    t, k, j = (a[_bearing(sig, t, k, j, v)] for a in (t, k, j))
    cand = np.zeros_like(contact)
    if t.size:
        cand[t, k] = True
        t, k = np.nonzero(cand)
        jj = np.argmin(np.where(low_j[t, k], np.abs(sig["vy"][t, k]), np.inf), axis=1)
        cand[t, k] = _bearing(sig, t, k, jj, v)
    return cand


def _bearing(sig, t, k, j, v):
    """Rule 4 at ``(t, k, j)``: the joint moves backwards relative to the body faster than
    ``v``, and over the floor slower than the body (the body passes over it; a floor that
    itself moves under a pinned root, or a paw kicked backwards, is no skid)."""
    vel = _velocity(sig, t, k, j)
    rv, ax = sig["root_v"][t], sig["ax"][t]
    along = (vel[0] - rv[:, 0]) * ax[:, 0] + (vel[2] - rv[:, 2]) * ax[:, 1]
    return (along < -v) & (np.hypot(vel[0], vel[2]) < np.hypot(rv[:, 0], rv[:, 2]))


def _joint(sig, t, k, v):
    """Rule 3's joint ``(N,)`` at frames ``t`` of foot ``k``: the low joint of least vertical
    speed, the lowest where none is low."""
    low = sig["low_j"][t, k]
    vy = np.where(low, np.abs(sig["vy"][t, k]), np.inf)
    return np.where(low.any(axis=1), np.argmin(vy, axis=1), np.argmin(sig["hj"][t, k], axis=1))


def _velocity(sig, t, k, j):
    """Velocity ``(3, N)`` (m/s) of joints ``j`` of feet ``k`` at frames ``t``: central
    differences, one-sided at the clip's ends."""
    n = sig["n"]
    t0, t1 = np.maximum(t - 1, 0), np.minimum(t + 1, n - 1)
    rate = sig["fps"] / (t1 - t0)
    p = sig["p"]
    return ((p[t1, k, j] - p[t0, k, j]) * rate[:, None]).T


def _along(sig, t, k, j):
    """Rule 4: horizontal velocity (m/s) of joints ``j`` of feet ``k`` at frames ``t`` minus
    the pelvis', along the body's axis (negative: backwards)."""
    vel = _velocity(sig, t, k, j)
    rv, ax = sig["root_v"][t], sig["ax"][t]
    return (vel[0] - rv[:, 0]) * ax[:, 0] + (vel[2] - rv[:, 2]) * ax[:, 1]


def _rate(a, fps):
    """Central differences along axis 0 (one-sided at the ends), per second: ``np.gradient``
    with spacing ``1 / fps``, on slices."""
    out = np.empty_like(a)
    out[1:-1] = (a[2:] - a[:-2]) * (0.5 * fps)
    out[0] = (a[1] - a[0]) * fps
    out[-1] = (a[-1] - a[-2]) * fps
    return out


def _on_floor(height, low, tol, s, e):
    """Rule 6's run ``[s, e)`` without its leading and trailing frames at which no low joint is
    within ``tol`` of its own median height over the run (``height, low (m, 3)``): the paw
    arriving on, or rising off, the floor it slides on, slower than ``v`` but not on it.  One
    joint staying there suffices (a paw that rolls keeps one on the floor)."""
    on = (low & (np.abs(height - np.median(height, axis=0)) <= tol)).any(axis=1)
    if not on.any():
        return s, s
    idx = np.flatnonzero(on)
    return s + int(idx[0]), s + int(idx[-1]) + 1


def add_sliding(motion, rig, supports):
    """``supports`` with its sliding supports (:func:`sliding_supports`) in the contact mask and
    in ``thresholds["sliding"]``."""
    found = sliding_supports(motion, rig, supports)
    contact = np.asarray(supports.contact, dtype=bool).copy()
    items = [(FEET.index(f), s, e) for f in FEET for s, e, _ in found["feet"][f]]
    if items:
        k, s, e = (np.array(x, dtype=np.int64) for x in zip(*items))
        fill_runs(contact.shape[0], k, s, e, True, contact)
    return replace(supports, contact=contact, thresholds={**(supports.thresholds or {}), "sliding": found})


def sliding_intervals(supports) -> dict:
    """``{foot: [[start, end, speed], ...]}`` recorded in a detection's thresholds (empty lists
    for a detection without them)."""
    rec = ((supports.thresholds or {}).get("sliding") or {}).get("feet") or {}
    return {f: [list(x) for x in rec.get(f, [])] for f in FEET}


def still_contact(supports) -> np.ndarray:
    """The contact mask ``(F, 4)`` of ``supports`` without its sliding supports: the supports
    in which the foot stands still (what decoding pins to a footprint)."""
    contact = np.asarray(supports.contact, dtype=bool).copy()
    items = [(FEET.index(f), s, e) for f, v in sliding_intervals(supports).items() for s, e, _ in v]
    if items:
        k, s, e = (np.array(x, dtype=np.int64) for x in zip(*items))
        fill_runs(contact.shape[0], k, s, e, False, contact)
    return contact


def notices(supports, source=None) -> list:
    """One :class:`~mkmquad.errors.Notice` per foot with sliding supports: the foot, its
    intervals and slide speeds (the facts; ``commands.result`` words the hint)."""
    from mkmquad.errors import Notice
    out = []
    where = f"{source}: " if source else ""
    for foot, items in sliding_intervals(supports).items():
        if not items:
            continue
        spans = ", ".join(f"[{s}, {e}) at {sp:.2f} m/s" for s, e, sp in items)
        out.append(Notice(f"{where}{foot} slides along the floor in support, never still, at frames "
                          f"{spans}: counted as support", hint="sliding"))
    return out
