"""Two clips playing together are synchronized by support phases, without a speed jump (§4.3).

During a transition the body blends gait A's posture into gait B's.  Each clip's phase is
pinned to the plan's support-phase boundaries (the knots: where A's or B's own phases start
and end), and between knots it is stretched as a phase is stretched in §4.3: the clip's own
rate at both knots, so the phase rate is continuous.  Checked on the phases the runtime
actually plays (``Herd.body_phase`` against the plan time ``Herd.tau``), stepped finely:

* at every knot the played phase is the knot's phase (synchronized by support phases);
* the phase rate ``dφ/dτ`` never jumps between two steps by more than a C1 map can change
  over one step (``max |φ''| Δτ``, from the map's own segments), while a piecewise-linear map
  through the same knots jumps by the difference of its neighbouring slopes (up to ~40 % of
  the rate on these clips);
* the rate stays positive and equals the clip's natural rate at every knot.
"""

from __future__ import annotations

import functools

import numpy as np

from mkmquad.animation.timewarp import phase_segments, warped_phase

SPEEDS = [(0.0, 0.8), (1.0, 0.8), (2.0, 2.4), (6.0, 2.4), (7.0, 0.8)]
FPS = 2000.0


@functools.lru_cache(maxsize=None)
def _run(clips_dir):
    from mkmquad.animation.herd import AnimalSpec, Herd
    from mkmquad.animation.library import MotionLibrary
    lib = MotionLibrary.from_files([f"{clips_dir}/{n}.s4d" for n in ("dog_walk", "dog_trot")])
    herd = Herd(lib, [AnimalSpec("rex", "t", lib.clips[0].nm.morphology, 1.0, (0.0, 0.0), 0.0, SPEEDS)])
    rec = {k: [] for k in ("tau", "phase", "trans", "pair", "clip", "target")}
    herd.step(0.0)
    for _ in range(int(10.0 * FPS)):
        herd.step(1.0 / FPS)
        rec["tau"].append(herd.tau[0])
        rec["phase"].append(herd.body_phase[0].copy())
        rec["trans"].append(herd.in_transition[0])
        rec["pair"].append(herd.pair[0])
        rec["clip"].append(herd.clip[0])
        rec["target"].append(herd.target_clip[0])
    return lib, {k: np.array(v) for k, v in rec.items()}


def _windows(rec):
    tr = rec["trans"]
    starts = np.flatnonzero(tr & ~np.concatenate([[False], tr[:-1]]))
    ends = np.flatnonzero(tr & ~np.concatenate([tr[1:], [False]])) + 1
    return list(zip(starts, ends))


def _c1_bound(k, w, rho, rate, dtau):
    """Largest change of a C1 map's rate over ``dtau``: ``rate |rho - 1| 1.5 / (w Lp)``."""
    Lp = np.diff(k)
    ok = w > 0
    curv = np.max(rate * np.abs(rho[ok] - 1.0) * 1.5 / (w[ok] * Lp[ok])) if ok.any() else 0.0
    return curv * dtau


def test_transition_bodies_play_in_step_without_rate_jumps(clips_dir):
    lib, rec = _run(str(clips_dir))
    wins = _windows(rec)
    linear_fails = []
    assert len(wins) >= 2, "expected walk -> trot and trot -> walk"
    for s, e in wins:
        s, e = s + 1, e - 1                      # steps wholly inside the transition
        key = (int(rec["clip"][s]), int(rec["target"][s]))
        plan = lib.plans[key]
        tau = rec["tau"][s:e]
        for side, (clip, sync) in enumerate(((key[0], plan.sync_a), (key[1], plan.sync_b))):
            rate = 1.0 / lib.clips[clip].period
            k, p, w, rho = sync
            played = np.unwrap(rec["phase"][s:e, side], period=1.0)
            # the runtime plays the synchronized map (up to the wrap into [0, 1))
            ref = warped_phase(tau, k, p, w, rho, rate)
            off = np.round(ref[0] - played[0])
            np.testing.assert_allclose(played + off, ref, rtol=0, atol=1e-9)
            # synchronized by support phases: the map goes through every knot of the plan
            np.testing.assert_allclose(warped_phase(k, k, p, w, rho, rate), p, rtol=0, atol=1e-12)
            # no speed jump: the played rate changes by what a C1 map allows per step
            r = np.diff(played) / np.diff(tau)
            allowed = 2.0 * _c1_bound(k, w, rho, rate, 2 * np.diff(tau).max()) + 1e-6 * rate
            assert r.min() > 0
            assert np.abs(np.diff(r)).max() <= allowed, (key, side)
            # ... which a piecewise-linear map through the same knots (the clip's own rate
            # outside them) breaks at some knot inside the transition
            slopes = np.concatenate([[rate], np.diff(p) / np.diff(k), [rate]])
            inside = (k > tau[0]) & (k < tau[-1])
            lin_jumps = np.abs(np.diff(slopes))[inside]
            linear_fails.append(lin_jumps.max() > allowed if lin_jumps.size else False)
    assert any(linear_fails)

def test_phase_segments_rate_is_natural_at_every_knot():
    rng = np.random.default_rng(3)
    rate = 1.0 / 0.6
    k = np.cumsum(np.concatenate([[0.2], rng.uniform(0.02, 0.2, 12)]))
    p = np.concatenate([[0.0], np.cumsum(np.diff(k) * rate * rng.uniform(0.4, 2.5, 12))])
    k = np.insert(k, 5, k[5])                    # a repeated knot (one phase's end, the next's start)
    p = np.insert(p, 5, p[5])
    kk, pp, w, rho = phase_segments(k, p, rate)
    assert kk.size == k.size - 1
    np.testing.assert_allclose(warped_phase(kk, kk, pp, w, rho, rate), pp, rtol=0, atol=1e-12)
    h = 1e-7
    for side in (-1.0, 1.0):
        t = kk + side * h
        r = side * (warped_phase(t, kk, pp, w, rho, rate) - pp) / h
        np.testing.assert_allclose(r, rate, rtol=1e-5)
    t = np.linspace(kk[0], kk[-1], 20001)
    assert np.all(np.diff(warped_phase(t, kk, pp, w, rho, rate)) > 0)
