"""``plot-gait --curves`` draws what the detector compares with its thresholds.

Truth: the generator's stance frames of a sample (its gait clock), made in place by
``mkmquad.synth.artefacts.in_place`` (root travel removed: the stance feet sweep backwards at
the belt speed).  In the belt's frame, where the detector measures them, stance feet stand
still; in world coordinates they move at the belt speed.
"""

from __future__ import annotations

import json
import pathlib

import numpy as np
import pytest

from bench import supports_accuracy as BENCH
from mkmquad.synth import artefacts as A

ROOT = pathlib.Path(__file__).resolve().parents[2]
SAMPLES = ROOT / "sample_motions"
CASES = ("dog_trot", "horse_canter", "dog_walk")


@pytest.fixture(scope="module", params=CASES)
def in_place_bvh(request, tmp_path_factory):
    from mkmquad.formats import bvh
    exp = json.loads((SAMPLES / f"{request.param}.expected.json").read_text())
    motion, rig, truth = BENCH.synth_at({**exp, "noise": 0.0}, 60.0)
    m, belt = A.in_place(motion, rig)
    path = tmp_path_factory.mktemp("curves") / f"{request.param}_in_place.bvh"
    bvh.write(m, path)
    return path, truth, float(np.hypot(belt[0], belt[2]))


def test_in_place_speed_panel_is_in_the_belt_frame(in_place_bvh):
    from mkmquad.commands.gait_input import load_gait_input
    path, truth, belt = in_place_bvh
    inp = load_gait_input(str(path), need_signals=True)
    th = inp.supports.thresholds
    assert th["in_place"] and th["belt_speed"] == pytest.approx(belt, rel=0.05)
    sig = inp.signals
    assert sig.frame == "belt"
    v = float(th["speed"])
    for k in range(4):
        stance = truth[:, k]
        # interior stance frames (a frame's rest speed at a touchdown also sees the swing)
        inner = stance & np.roll(stance, 1) & np.roll(stance, -1)
        rest = sig.rest_speed[inner, k]
        # near 0 where the foot is planted: the bulk under a tenth of the threshold, all under it
        assert np.median(rest) < 0.1 * v and np.percentile(rest, 95) < v, (k, np.median(rest), v)
    # what world speeds would show: every planted foot at the belt speed, far above v
    from mkmquad.analysis.supports import foot_signals
    from mkmquad.commands.inputs import load_input, load_rig
    motion = load_input(str(path))
    world = foot_signals(motion, load_rig(motion, None), inp.supports.ground_height)
    assert world.frame == "world"
    assert np.median(world.rest_speed[truth]) > 0.8 * belt > v


def test_the_speed_panel_draws_those_speeds(in_place_bvh):
    from mkmquad.analysis.gait import analyse
    from mkmquad.commands.gait_input import load_gait_input
    from mkmquad.render import charts
    path, truth, _ = in_place_bvh
    inp = load_gait_input(str(path), need_signals=True)
    rep = analyse(inp.supports, inp.root, inp.hip_height)
    fig = charts.footfall_chart(inp.supports, rep, inp.signals)
    av = fig.axes[2]
    for k, foot in enumerate(("LF", "RF", "LH", "RH")):
        line = [ln for ln in av.get_lines() if ln.get_gid() == f"curve-speed-{foot}"][0]
        assert np.array_equal(line.get_ydata(), inp.signals.rest_speed[:, k])
    assert "belt" in av.get_ylabel()
