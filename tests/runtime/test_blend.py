"""Priority blending through ``Herd.step`` (docs/method.md 4.4), the seed's example.

Locomotion has priority 2 on the legs and 1 on the head; a head turn (an action clip whose
head turns 60° to the left) has a head priority ramping 0 -> 3.  The Φ weights are computed
here by hand from the report's formula, frame by frame, and compared with the runtime's.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from mkmquad.animation.library import JOINT_PARTS

from .conftest import run_herd

DELTA_P, EPS = 1.0, 0.01
T0, T1, END = 1.0, 4.0, 5.0       # the ramp of the turn's head priority, the layer's end


def phi_by_hand(p1, p2):
    if p1 >= p2:
        return 1.0
    if p1 < p2 - DELTA_P:
        return 0.0
    return math.exp(math.log(EPS) * ((p2 - p1) / DELTA_P) ** 2)


def weights_by_hand(p_loco, p_turn):
    """(locomotion, turn) weights of one part, the turn valid."""
    if p_turn > p_loco:            # the turn is the top action
        w = (phi_by_hand(p_loco, p_turn), 1.0)
    else:                          # ties: the locomotion (first) is the top
        w = (1.0, phi_by_hand(p_turn, p_loco))
    s = sum(w)
    return w[0] / s, w[1] / s


@pytest.fixture(scope="module")
def runs(clips_dir):
    from mkmquad.animation.herd import AnimalSpec, Herd, LayerSpec
    from mkmquad.animation.library import MotionLibrary
    lib = MotionLibrary.from_files([f"{clips_dir}/dog_walk.s4d"], actions=[f"{clips_dir}/look_left.s4d"])
    morph = lib.clips[0].nm.morphology
    prio = {p: 2.0 for p in JOINT_PARTS}
    prio["head"] = 1.0
    turn = LayerSpec("look_left", T0, END, {"head": [(T0, 0.0), (T1, 3.0)]})
    spec = dict(name="rex", template="dog", morphology=morph, speed=[(0.0, 0.8)], priority=prio)
    with_turn = Herd(lib, [AnimalSpec(layers=[turn], **spec)], delta_p=DELTA_P, eps=EPS)
    without = Herd(lib, [AnimalSpec(**spec)], delta_p=DELTA_P, eps=EPS)
    return with_turn, run_herd(with_turn, 6.0), run_herd(without, 6.0)


def test_phi_weights_frame_by_frame(runs):
    herd, rec, _ = runs
    w = rec["weights"][:, 0]                         # (F, 2 actions, parts)
    head, legs = JOINT_PARTS.index("head"), [JOINT_PARTS.index(f) for f in ("LF", "RF", "LH", "RH")]
    n_band = 0
    for f in range(w.shape[0]):
        t = f / 60.0
        if not (T0 <= t < END):
            continue                                 # the layer is off: nothing blended
        p_turn = 3.0 * min(max((t - T0) / (T1 - T0), 0.0), 1.0)
        lo, tu = weights_by_hand(1.0, p_turn)
        assert w[f, 0, head] == pytest.approx(lo, abs=1e-12), (f, p_turn)
        assert w[f, 1, head] == pytest.approx(tu, abs=1e-12), (f, p_turn)
        n_band += 0 < tu < 1
        # the turn has no priority on the legs: the locomotion's alone
        assert np.all(w[f, 0, legs] == 1.0) and np.all(w[f, 1, legs] == 0.0)
    assert n_band > 60                               # frames inside the Φ band were checked


def test_the_head_follows_the_weights(runs):
    herd, rec, ref = runs
    g = herd.groups[0]
    # the head's own joint hangs from the neck; its tip (the head's child) turns with it
    head = int(np.flatnonzero(g.parents == g.tpl.index["spine/head"])[0])
    pelvis = g.tpl.index["spine/pelvis"]
    w = rec["weights"][:, 0, 1, JOINT_PARTS.index("head")]
    d = np.linalg.norm(rec["pos"][:, 0, head] - ref["pos"][:, 0, head], axis=-1)
    off = w == 0
    assert d[off].max() <= 1e-12                     # untouched where the turn weighs nothing
    late = (w > 0.9) & (np.arange(w.size) / 60.0 > T0 + 1.0)   # the clip's head has turned > 20°
    assert late.sum() > 30 and d[late].min() > 0.02              # turned where it dominates
    # legs and pelvis are the locomotion's on every frame
    legs = [j for j in g.legs.ravel() if j >= 0] + [pelvis]
    assert np.abs(rec["pos"][:, 0, legs] - ref["pos"][:, 0, legs]).max() <= 1e-12
