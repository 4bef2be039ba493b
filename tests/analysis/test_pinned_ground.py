"""A ground that moves frame by frame (the root pinned at every frame, as game exporters and
retargeting tools write clips): detected, its step measured, supports and gait as the clip
captured on the ground (docs/supports.md, "Ground that moves frame by frame").

Truth: each sample's generator call rerun at 60 fps (exact contact truth, its own noise left
out), made a variant with ``mkmquad.synth.artefacts.pinned_root`` (which returns the
ground's true step).  A pinned clip of a steady generator has a nearly constant ground, so
a *surge* is added too: a horizontal translation that oscillates along the body's forward
axis within every stride (the ground then changes speed by up to +-60 % of the travel speed
inside every stride), held over flight (a body in the air keeps its velocity).  A
translation changes nothing on the ground, so the generator's contact truth still holds
exactly.
"""

from __future__ import annotations

import json
import pathlib
from dataclasses import replace

import numpy as np
import pytest

from mkmquad.analysis import ground as G
from mkmquad.analysis.feet import distal_positions
from mkmquad.analysis.supports import detect
from mkmquad.synth import artefacts as A

ROOT = pathlib.Path(__file__).resolve().parents[2]
SAMPLES = ROOT / "sample_motions"

from bench import supports_accuracy as BENCH  # noqa: E402
from tests.samples_moving import frames_per_stride, moving_samples  # noqa: E402

#: the surge: amplitude of the ground's speed change, as a fraction of the travel speed
SURGE_REL = 0.6


def _surged(motion, rig, truth, speed):
    """``pinned_root`` plus an oscillating translation along the body's forward axis: the
    ground's speed varies by ``SURGE_REL`` of ``speed`` at 1.3 times the stride frequency
    (so that the surge is not in step with the stride).  Returns ``(motion, true steps)``."""
    m, belt = A.pinned_root(motion, rig)
    pel = m.positions[:, m.skeleton.index(rig.spine["pelvis"])]
    bust = m.positions[:, m.skeleton.index(rig.spine["bust"])]
    fwd = G.forward(bust, pel).mean(axis=0)
    fwd /= np.linalg.norm(fwd)
    t = np.arange(m.n_frames - 1) / m.fps
    w = 2 * np.pi * 1.3 * m.fps / frames_per_stride(truth[:, 2])
    u = SURGE_REL * speed * np.cos(w * t) / m.fps        # step (m per frame) of the surge
    # a body in flight keeps its velocity: no surge change over a step with no foot on the ground
    held = np.flatnonzero((truth[:-1] & truth[1:]).any(axis=1))
    u = u[held[np.clip(np.searchsorted(held, np.arange(u.size), side="right") - 1, 0, None)]]
    x = np.concatenate(([0.0], np.cumsum(u)))
    shift = x[:, None] * fwd[None, :]
    out = replace(m, positions=m.positions + shift[:, None, :], local_rotations=None, local_translations=None)
    return out, belt + np.diff(shift, axis=0)


def _case(name):
    exp = json.loads((SAMPLES / f"{name}.expected.json").read_text())
    out = BENCH.synth_at({**exp, "noise": 0.0}, 60.0)
    assert out is not None
    return exp, out


@pytest.mark.parametrize("kind", ["pinned", "pinned surge"])
@pytest.mark.parametrize("name", moving_samples())
def test_pinned_supports_are_the_generators(name, kind):
    exp, (motion, rig, truth) = _case(name)
    if kind == "pinned":
        m, steps = A.pinned_root(motion, rig)
    else:
        m, steps = _surged(motion, rig, truth, float(exp["speed"]))
    sup = detect(m, rig)
    th = sup.thresholds
    f1 = BENCH.f1_per_foot(truth, sup.contact)
    travelling = BENCH.f1_per_foot(truth, detect(motion, rig).contact)
    assert f1.min() >= min(0.95, travelling.min()), (f1, travelling, th["belt_kind"])
    assert th["in_place"] and th["belt_kind"] in ("constant", "per_frame")
    if kind == "pinned surge":
        # no constant belt describes a ground that changes speed inside every stride
        assert th["belt_kind"] == "per_frame"
    true_speed = float(np.mean(np.hypot(steps[:, 0], steps[:, 2])) * motion.fps)
    assert th["belt_speed"] == pytest.approx(true_speed, rel=0.05)


@pytest.mark.parametrize("name", moving_samples())
def test_ground_steps_against_the_truth(name):
    """The ground's step measured from the supports equals pinned_root's truth (to rounding)
    with the generator's supports, and within the speed threshold with the detected ones."""
    exp, (motion, rig, truth) = _case(name)
    m, steps = _surged(motion, rig, truth, float(exp["speed"]))
    p = distal_positions(m, rig)
    L = float(np.mean(detect(motion, rig).thresholds["leg_length"]))
    fwd, tol, low = G._first(m, rig, p, L, m.fps)
    first = G.steps(p, fwd, tol=tol, low=low)
    exact = G.refine(p, truth, first)
    # exact where a foot supports; over a flight the measure keeps the last supported step
    # (a body in the air keeps its velocity), which the generator's turning pelvis does not
    held = (truth[:-1] & truth[1:]).any(axis=1)
    assert np.max(np.abs(exact - steps)[held][:, [0, 2]]) < 1e-9 * L
    sup = detect(m, rig)
    measured = np.diff(G.clip_travel(m, rig, sup), axis=0)
    err = np.hypot(*(measured - steps)[:, [0, 2]].T) * m.fps
    from mkmquad.analysis.feet import SPEED_REL
    assert np.median(err) < SPEED_REL * L / 10 and np.mean(err) < SPEED_REL * L, (np.median(err), np.mean(err))


@pytest.mark.parametrize("name", moving_samples())
def test_still_and_constant_grounds_keep_their_reading(name):
    """The per-frame reading never wins on a clip captured on the ground, nor on an
    in-place cycle whose belt is constant."""
    exp, (motion, rig, truth) = _case(name)
    assert detect(motion, rig).thresholds["belt_kind"] == "still"
    sup = detect(A.in_place(motion, rig)[0], rig)
    if float(exp.get("turn") or 0.0):
        # a turning path with its mean travel removed leaves the ground turning a little
        # under the body: either reading describes it, the supports must be the source's
        assert sup.thresholds["belt_kind"] in ("constant", "per_frame")
        assert BENCH.f1_per_foot(truth, sup.contact).min() >= 0.95
    else:
        assert sup.thresholds["belt_kind"] == "constant"


@pytest.mark.parametrize("name", ["dog_trot", "horse_canter", "dog_rotary_gallop", "cat_walk"])
def test_gait_and_root_motion_of_a_surging_pinned_clip(tmp_path, name):
    """``mkmquad gait`` on the pinned, surging clip: the source's gait, its speed within 5 %,
    ``belt_kind: per_frame``; ``with_root_motion`` of its ground travel gives back supports
    as the travelling clip's."""
    from mkmquad.analysis.cycles import with_root_motion
    from mkmquad.commands import gait
    from mkmquad.formats import save_motion
    exp, (motion, rig, truth) = _case(name)
    m, _ = _surged(motion, rig, truth, float(exp["speed"]))
    path = tmp_path / f"{name}.bvh"
    save_motion(m, path, units="m", precision=9)
    doc = gait.run(str(path), up="y", units="m").document
    assert doc["in_place"] and doc["thresholds"]["belt_kind"] == "per_frame"
    assert doc["gait"] == exp["gait"], (doc["gait"], [s["gait"] for s in doc["segments"]])
    assert doc["speed"] == pytest.approx(exp["speed"], rel=0.05)
    sup = detect(m, rig)
    rebuilt = with_root_motion(m, G.clip_travel(m, rig, sup))
    again = detect(rebuilt, rig)
    assert again.thresholds["belt_kind"] == "still"
    assert BENCH.f1_per_foot(truth, again.contact).min() >= 0.95


def test_foot_signals_of_a_surging_pinned_clip_are_on_its_ground():
    """The chart's curves (``plot-gait --curves``) see the feet as the detector does: on the
    ground read frame by frame, the stance feet's speed is under ``v`` as on the travelling
    clip, where with the mean ground velocity alone they sweep with the surge."""
    from mkmquad.analysis.supports import foot_signals
    from mkmquad.commands.gait_input import _floor
    exp, (motion, rig, truth) = _case("dog_trot")
    m, _ = _surged(motion, rig, truth, float(exp["speed"]))
    sup = detect(m, rig)
    v = sup.thresholds["speed"]
    on_ground = foot_signals(m, rig, sup.ground_height, floor=_floor(m, rig, sup)).rest_speed
    mean_belt = foot_signals(m, rig, sup.ground_height, floor=sup.thresholds).rest_speed
    travelling = foot_signals(motion, rig, sup.ground_height).rest_speed
    assert np.mean(on_ground[truth] < v) >= np.mean(travelling[truth] < v) - 0.02
    assert np.mean(mean_belt[truth] < v) < np.mean(on_ground[truth] < v) - 0.2
