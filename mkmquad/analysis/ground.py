"""The ground under a clip whose root is pinned frame by frame (docs/supports.md, "Ground that
moves frame by frame").

Game exporters and retargeting tools often subtract the pelvis' horizontal position at
every frame: the ground then moves under the body at minus the pelvis' velocity, which
changes within every stride and with every change of speed.  Neither a still ground nor one
constant belt velocity (:func:`mkmquad.analysis.stance.belt_velocity`) describes it.

Three readings of the ground are compared, as the rig mapping does
(``mkmquad.rigging.tree._Ctx.read_ground``): still, a constant belt, and frame by frame
(:func:`steps`: the median step of the joints that move with the most backward one, the
rule of :func:`mkmquad.rigging.belt.ground_steps` made robust to noise and to flight).  Each
foot is judged, on the steps where another foot gives the ground its step too, with the
ground read from the *other* feet, so that a foot is never still merely because it gave
the ground its step; the reading in which the feet are stillest holds (:func:`read`).

The frame-by-frame ground is then measured from the supports themselves (:func:`refine`):
the median step of the feet detected in support at each frame; a step where no foot
supports (flight) keeps the last supported one (a body in flight keeps its horizontal
velocity).  Its cumulative sum (:func:`travel`) rebuilds the travel, so that the detector,
the gait speed and ``encode --root-motion`` see the clip as if captured on the ground
(:func:`clip_travel`).  Every constant is documented in docs/supports.md.
"""

from __future__ import annotations

import warnings

import numpy as np

from mkmquad.analysis.feet import HEIGHT_REL, SPEED_REL, belt_travel, distal_positions

#: per frame must make the feet's stance motion smaller than in the better other reading
#: by this fraction of it.  None is needed: read from the *other* feet, the per-frame
#: ground carries their noise and their single supports, so on a still or constant ground
#: it scores higher, never lower (12-48 % higher on the noisy dog walk and the real in-place
#: Labrador clips); on the pinned real Labrador it scores 3.8-7 times lower.
PER_FRAME_MARGIN_REL = 0.0
#: ... and by more than this, x L per frame and foot: motion below a millionth of the leg
#: length per frame is the rounding of the positions (a constant belt's stance feet keep it)
PER_FRAME_MIN_REL = 1e-6
#: fraction of the foot-steps that must move off the ground (swing), as
#: ``stance.BELT_MIN_SWING``: feet that slide with a moving ground all the time do not walk
MIN_SWING = 0.1
#: joints within this many speed thresholds ``v`` of the most backward one share the
#: ground's step (as ``stance.BELT_TOL_V``: a stance foot's velocity on a constant belt)
BELT_TOL_V = 2.0
#: passes of :func:`refine` (each from the supports the previous ground gave): the second
#: still moves the real Labrador's duty factors by 0.01-0.03, a third by under 0.01
REFINE_PASSES = 2
#: steps (evenly spaced) that decide the reading (as ``stance.BELT_MAX_FRAMES``)
READ_MAX_STEPS = 2048

#: a foot's low level: this quantile of its lowest joint's heights (the floor under a clip
#: where each foot supports for at least a few per cent of the frames)
LOW_QUANTILE = 0.02


def forward(bust, pelvis):
    """The body's forward axis at each frame ``(F, 3)``: bust minus pelvis, horizontal, unit."""
    v = (np.asarray(bust, dtype=np.float64) - np.asarray(pelvis, dtype=np.float64)) * [1.0, 0.0, 1.0]
    return v / np.maximum(np.linalg.norm(v, axis=1, keepdims=True), 1e-300)


def low_feet(p, height, level=None):
    """Feet low at each frame ``(F, 4)``: the lowest of the foot's joints under ``height``
    (metres) above ``level (4,)``, by default the ``LOW_QUANTILE`` of its own lowest heights
    (a pinned root keeps heights, so this holds before the ground's motion is known)."""
    y = np.asarray(p, dtype=np.float64)[..., 1].min(axis=2)                 # (F, 4)
    level = np.quantile(y, LOW_QUANTILE, axis=0) if level is None else level
    return y < np.asarray(level)[None, :] + height


def _hold(g, have):
    """``g (T, 3)`` with each step where ``have`` is False replaced by the last step where it
    is True (the first such step before it); unchanged when ``have`` is nowhere True."""
    t = np.flatnonzero(have)
    if not t.size:
        return g
    return g[t[np.clip(np.searchsorted(t, np.arange(g.shape[0]), side="right") - 1, 0, None)]]


def steps(p, fwd, tol, low=None):
    """The ground's horizontal step at each frame ``(F-1, 3)`` from the distal joints ``p (F, 4,
    3, 3)`` and the forward axis ``fwd (F, 3)``.  Horizontal only: a pinned root keeps heights
    (an inclined belt is the constant reading's).

    The median step of the joints whose step along the forward axis is within ``tol``
    (metres per frame) of the most backward one (the rule of
    :func:`mkmquad.rigging.belt.ground_steps`, whose most backward joint alone is the extreme
    of the stance joints' noise, biased backwards by one or two sigma a frame).  With ``low
    (F, 4)`` (:func:`low_feet`) only the joints of feet low at both ends of the step count, and
    a step with none keeps the last one with some (flight).
    """
    lw = None if low is None else np.asarray(low, dtype=bool)
    d = np.diff(np.asarray(p, dtype=np.float64), axis=0)
    return _steps_of(d, np.asarray(fwd, dtype=np.float64)[:-1], tol, None if lw is None else lw[:-1] & lw[1:])


def _steps_of(d, fwd0, tol, low, near_mask=False):
    """:func:`steps` with ``tol`` from the joints' steps ``d (T, n, 3, 3)``, the forward axis at
    each step's start ``(T, 3)`` and the feet low at both its ends ``(T, n)`` (or None); with
    ``near_mask``, also the joints ``(T, 3 n)`` that gave each step."""
    d = d.reshape(d.shape[0], -1, 3)                                   # (T, K, 3)
    ahead = np.einsum("tkc,tc->tk", d, fwd0)
    ahead = np.where(np.isfinite(ahead), ahead, np.inf)
    if low is not None:
        # a joint that rises or sinks faster than v is not still on any ground (heights do
        # not depend on the ground's horizontal motion): the detector's own rule
        # and under a root that does not travel, a joint on the ground moves backwards (as
        # on a belt: ``stance._belt_mode``); a swinging foot low under the body moves forwards
        ok = np.repeat(low, 3, axis=1) & (np.abs(d[..., 1]) <= tol / BELT_TOL_V) & (ahead < 0.0)
        ahead = np.where(ok, ahead, np.inf)
    m = ahead.min(axis=1, keepdims=True)
    near = (ahead <= m + tol) & np.isfinite(m)
    # the median, not the mean: a joint leaving the ground within tol does not pull it
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)           # a step with no such joint
        g = np.nanmedian(np.where(near[..., None], d, np.nan), axis=1)
    g = np.where(np.isfinite(g), g, 0.0)
    have = near.any(axis=1)
    if low is not None:
        g = _hold(g, have)
    g[:, 1] = 0.0
    return (g, near) if near_mask else g


def _residual(d, ground):
    """Per step, how far the stillest of a foot's joints moves on the ground: ``d (T, 3, 3)``
    its joints' steps, ``ground`` None, (3,) or (T, 3); returns ``(T,)`` metres."""
    if ground is not None:
        d = d - (ground[:, None, :] if np.ndim(ground) == 2 else ground)
    return np.sqrt(np.einsum("tjc,tjc->tj", d, d)).min(axis=1)


def read(d, fwd0, tol, low, leg_length: float = 0.0, constant=None) -> dict:
    """Which reading of the ground the feet support: ``still``, ``constant`` or ``per_frame``.

    The evidence is the steps where at least two feet give the ground its step together
    (their joints within ``tol`` of the most backward one, :func:`steps`): there a foot's
    ground can be read from the *other* feet, so that no foot is still merely because it
    gave the ground its step.  Per reading, the median over those steps of how far the
    foot's stillest joint moves on the ground, summed over the feet; per frame holds when it
    is lower than the better of the other two by more than ``PER_FRAME_MARGIN_REL`` of it
    and the rounding floor ``PER_FRAME_MIN_REL L``.

    Parameters
    ----------
    d : ndarray, shape (T, 4, 3, 3)
        Steps of the distal, phalanx and extremity joints of ``LF RF LH RH`` (metres, Y up).
    fwd0 : ndarray, shape (T, 3)
        The body's forward axis at each step's start (:func:`forward`).
    tol : float
        As in :func:`steps`.
    low : ndarray of bool, shape (T, 4)
        Feet low at both ends of each step (:func:`low_feet`).
    leg_length : float
        Metres: scales the rounding floor.
    constant : array_like, shape (3,), optional
        A second candidate of the constant reading's step (m per frame): the belt support
        detection found (the first is the median of the co-measured steps; the stiller holds).

    Returns
    -------
    dict
        ``kind`` (the winning reading), ``scores`` ``{kind: m per frame}``, ``margin``,
        ``steps`` (how many co-measured steps decided).
    """
    lw = np.asarray(low, dtype=bool)
    g_all, near = _steps_of(d, fwd0, tol, lw, near_mask=True)
    feet_in = near.reshape(near.shape[0], 4, 3).any(axis=2)               # (T, 4)
    co = feet_in.sum(axis=1) >= 2
    if co.sum() < 3:
        return {"kind": "still", "scores": {}, "margin": 0.0, "steps": int(co.sum())}
    c = np.median(g_all[co], axis=0)
    c2 = c if constant is None else np.asarray(constant, dtype=np.float64)
    total = np.zeros(4)
    for k in range(4):
        sel = co & feet_in[:, k]
        if sel.sum() < 3:
            continue
        others = [i for i in range(4) if i != k]
        g = _steps_of(d[sel][:, others], fwd0[sel], tol, lw[sel][:, others])
        dk = d[sel, k]
        total += [float(np.median(_residual(dk, x))) for x in (None, c, c2, g)]
    score = {"still": float(total[0]), "constant": float(min(total[1], total[2])), "per_frame": float(total[3])}
    other = min(score["still"], score["constant"])
    margin = max(PER_FRAME_MARGIN_REL * other, 4 * PER_FRAME_MIN_REL * leg_length)
    kind = "per_frame" if score["per_frame"] < other - margin else (
        "still" if score["still"] <= score["constant"] else "constant")
    return {"kind": kind, "scores": score, "margin": float(margin), "steps": int(co.sum())}


def refine(p, contact, first, centre=None):
    """The ground's step at each frame ``(F-1, 3)`` from the feet in support: the median of
    the steps of the lowest-at-``t`` joint of every foot in support at both ``t`` and ``t+1``; a
    step with none keeps the last supported step (a body in flight keeps its horizontal
    velocity), steps before the first supported one take it; with no such step at all,
    ``first``.  With ``centre (F-1, 3)``, the steps of the body's centre
    (:func:`centre_steps`) in the clip, what a flight keeps is the ground's step *minus the centre's*: in
    the air the centre of mass keeps its velocity, not the pinned joint (a galloping
    dog's pelvis swings about it).

    ``p (F, 4, 3, 3)`` distal joints as captured, ``contact (F, 4)`` support mask,
    ``first (F-1, 3)`` the first estimate (:func:`steps`).
    """
    p = np.asarray(p, dtype=np.float64)
    c = np.asarray(contact, dtype=bool)
    both = c[:-1] & c[1:]                                             # (F-1, 4)
    d = np.diff(p, axis=0)                                            # (F-1, 4, 3, 3)
    arg = np.argmin(p[:-1, ..., 1], axis=2)                           # (F-1, 4)
    flat = d.reshape(-1, 3, 3)
    s = flat[np.arange(flat.shape[0]), arg.ravel()].reshape(d.shape[0], 4, 3)
    s = np.where(both[..., None], s, np.nan)
    have = both.any(axis=1)
    if not have.any():
        return np.asarray(first, dtype=np.float64).copy()
    with np.errstate(all="ignore"):
        g = np.nanmedian(s[have], axis=1)                             # (K, 3)
    # a step with no foot on the ground keeps the last supported step's (no horizontal force
    # in flight: the body keeps its velocity, the ground under it too); before the first, the first
    c = np.zeros((d.shape[0], 3)) if centre is None else np.asarray(centre, dtype=np.float64)
    out = np.zeros((d.shape[0], 3))
    out[have] = g - c[have]
    out = _hold(out, have) + c
    out[:, 1] = 0.0
    return out


def travel(step):
    """The ground's cumulative travel ``(F, 3)`` from its steps ``(F-1, 3)`` (0 at frame 0)."""
    s = np.asarray(step, dtype=np.float64)
    out = np.zeros((s.shape[0] + 1, 3))
    np.cumsum(s, axis=0, out=out[1:])
    return out


def centre_steps(motion, rig):
    """Steps ``(F-1, 3)`` of the trunk's centre (midway between pelvis and bust): the body's
    centre of mass as far as the trunk carries it (the legs' joints, many and swinging,
    would weigh far more than their mass)."""
    pos = motion.positions
    mid = 0.5 * (pos[:, motion.skeleton.index(rig.spine["pelvis"])] + pos[:, motion.skeleton.index(rig.spine["bust"])])
    return np.diff(np.asarray(mid, dtype=np.float64), axis=0)


def _forward_of(motion, rig):
    pos = motion.positions
    return forward(pos[:, motion.skeleton.index(rig.spine["bust"])],
                   pos[:, motion.skeleton.index(rig.spine["pelvis"])])


def per_frame_belt(step, fps: float, root_speed: float = 0.0, scores=None) -> dict:
    """The belt record of support detection for a ground moving frame by frame: ``kind``
    ``"per_frame"``, ``steps (F-1, 3)``, ``velocity`` the mean ground velocity (m/s),
    ``speed`` the mean ground speed (mean horizontal step length times ``fps``)."""
    s = np.asarray(step, dtype=np.float64)
    return {"in_place": True, "kind": "per_frame", "steps": s,
            "velocity": s.mean(axis=0) * fps if s.size else np.zeros(3),
            "speed": float(np.mean(np.hypot(s[:, 0], s[:, 2])) * fps) if s.size else 0.0,
            "root_speed": float(root_speed), "share": 1.0, "scores": scores}


def _first(motion, rig, p, leg_length: float, fps: float):
    """Forward axis, and the :func:`steps` options of support detection: ``tol`` =
    ``BELT_TOL_V`` speed thresholds ``SPEED_REL L/s`` per frame (as a stance foot's velocity
    on a constant belt), ``low`` the feet under the height floor ``HEIGHT_REL L``."""
    return _forward_of(motion, rig), _tol(leg_length, fps), low_feet(p, HEIGHT_REL * leg_length)


def _tol(leg_length: float, fps: float) -> float:
    """:func:`steps`' ``tol`` for support detection (metres per frame): ``BELT_TOL_V`` speed
    thresholds ``SPEED_REL L/s``, as a stance foot's velocity on a constant belt."""
    return BELT_TOL_V * SPEED_REL * leg_length / fps


def choose(motion, rig, p, bt, leg_length: float, fps: float) -> dict:
    """The belt of support detection once the per-frame reading had its say (:func:`read`):
    ``bt`` (still or constant, from ``stance.belt_velocity``) unless per frame wins, then
    :func:`per_frame_belt` of the first estimate :func:`steps` over all four feet."""
    n = p.shape[0]
    if n < 4:
        return bt
    # a clip-level statistic: at most READ_MAX_STEPS evenly spaced steps decide
    t = np.arange(0, n - 1, max(1, (n - 1) // READ_MAX_STEPS))
    pos = motion.positions
    fwd0 = forward(pos[t, motion.skeleton.index(rig.spine["bust"])],
                   pos[t, motion.skeleton.index(rig.spine["pelvis"])])
    h, tol = HEIGHT_REL * leg_length, _tol(leg_length, fps)
    y0, y1 = p[t, ..., 1].min(axis=2), p[t + 1, ..., 1].min(axis=2)
    level = np.quantile(y0, LOW_QUANTILE, axis=0)
    d, low = p[t + 1] - p[t], (y0 < level + h) & (y1 < level + h)
    r = read(d, fwd0, tol, low, leg_length,
             np.asarray(bt["velocity"]) / fps if bt.get("in_place") else None)
    if r["kind"] != "per_frame":
        return bt
    # a cycle, not a slide: the feet must also swing (move off the ground), as on a belt
    dev = d - _steps_of(d, fwd0, tol, low)[:, None, None, :]
    swing = float(np.mean(np.sqrt(np.einsum("tkjc,tkjc->tkj", dev, dev)).min(axis=2) > tol))
    if swing < MIN_SWING:
        return bt
    fwd, tol, low = _first(motion, rig, p, leg_length, fps)
    return per_frame_belt(steps(p, fwd, tol=tol, low=low), fps, bt.get("root_speed", 0.0),
                          {k: float(v) for k, v in r["scores"].items()})


def remeasure(motion, rig, p, contact, bt):
    """The per-frame ground's steps ``(F-1, 3)`` measured again (:func:`refine`) from the
    supports ``contact`` found on the previous estimate: ``p`` the distal joints as captured,
    ``bt`` the record of :func:`per_frame_belt` (its ``steps``, the first estimate)."""
    return refine(p, contact, bt["steps"], centre_steps(motion, rig))


def report(supports, bt):
    """The last detection on the per-frame ground, with its record: ``root_speed`` (the
    clip's, not the imposed ground's), ``belt_source``, ``ground_scores``."""
    supports.thresholds["root_speed"] = float(bt["root_speed"])
    supports.thresholds["belt_source"] = "per-frame ground (the joints moving with the most backward one, then the feet in support)"
    supports.thresholds["ground_scores"] = bt["scores"]
    return supports


def clip_travel(motion, rig, supports) -> np.ndarray:
    """The ground's travel ``(F, 3)`` (metres) under a clip, as its support detection read it:
    zeros on a still ground, ``belt_velocity t`` for a constant belt, and for a ground moving
    frame by frame (``belt_kind: "per_frame"``) the cumulative :func:`refine` of the clip's
    still supports (a skidding paw, ``analysis.slides``, does not move with the ground).
    Subtracted from every joint, it rebuilds the clip as captured on the ground."""
    th = supports.thresholds or {}
    n, fps = motion.n_frames, float(motion.fps)
    if not th.get("in_place"):
        return np.zeros((n, 3))
    if th.get("belt_kind") == "per_frame":
        p = distal_positions(motion, rig)
        fwd, tol, low = _first(motion, rig, p, float(th.get("leg_length", 1.0)), fps)
        from mkmquad.analysis.slides import still_contact
        return travel(refine(p, still_contact(supports), steps(p, fwd, tol=tol, low=low), centre_steps(motion, rig)))
    return belt_travel(n, fps, th.get("belt_velocity", (0.0, 0.0, 0.0)))
