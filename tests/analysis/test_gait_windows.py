"""A window ``--frames A:B`` agrees with the whole clip's segmentation.

Truth: generated motions (``mkmquad.synth``) of known gaits joined end to end, so the gait
of every frame and the boundaries between gaits are known; and the real Labrador (no
labels: there the test asserts that a window equal to a segment gets that segment's
gait, speed and duty factors, which the data cannot contradict).
"""

from __future__ import annotations

import pathlib

import numpy as np
import pytest

from mkmquad.analysis.gait import analyse
from mkmquad.core.contact import SupportPhases

FPS = 60.0
#: (gait, strides) joined in this order; each gait a different rule of docs/gait.md
PARTS = (("walk", 5), ("trot", 6), ("rotary_gallop", 6), ("amble", 5), ("bound", 5), ("pronk", 5))

ROOT = pathlib.Path(__file__).resolve().parents[2]
DATA = ROOT.parent / "shared" / "data" / "real" / "labrador"
if not DATA.is_dir():
    DATA = pathlib.Path("/work/shared/data/real/labrador")
CLIPS = sorted(DATA.glob("*.bvh")) if DATA.is_dir() else []


@pytest.fixture(scope="module")
def joined():
    """Contact (F, 4) and pelvis (F, 3) of the PARTS joined, and each part's [start, end)."""
    from mkmquad.synth import synthesize
    contact, root, bounds, at = [], [], [], 0
    shift = np.zeros(3)
    for gait, n in PARTS:
        r = synthesize("dog", gait, fps=FPS, strides=n)
        pel = r.motion.positions[:, r.index("pelvis")]
        # the travel continues where the previous part stopped (one frame's step on)
        step = pel[1] - pel[0]
        shift = (root[-1][-1] + step - pel[0]) if root else -pel[0]
        shift[1] = 0.0
        contact.append(r.contact)
        root.append(pel + shift)
        bounds.append((at, at + r.contact.shape[0]))
        at += r.contact.shape[0]
    return np.concatenate(contact), np.concatenate(root), bounds


def _same(seg, win):
    assert (win.start, win.end) == (seg.start, seg.end)
    assert win.gait == seg.gait, (seg.gait, win.gait, win.reason)
    assert win.n_strides == seg.n_strides
    if seg.speed is None:
        assert win.speed is None
    else:
        assert win.speed == pytest.approx(seg.speed, rel=1e-9)
    for f, x in seg.duty_factor.items():
        assert win.duty_factor[f] == pytest.approx(x, abs=1e-9)


def test_every_segment_as_a_window_gets_its_gait_speed_and_duty(joined):
    c, root, _ = joined
    sup = SupportPhases(c, FPS)
    whole = analyse(sup, root, 0.5)
    found = [s.gait for s in whole.segments if s.n_strides >= 2]
    assert [g for g, _ in PARTS] == [g for g in dict.fromkeys(found) if g != "unknown"]
    for seg in whole.segments:
        rep = analyse(sup, root, 0.5, frames=(seg.start, seg.end))
        _same(seg, rep.segments[0])
        assert rep.gait == seg.gait


def test_a_window_on_a_known_part_is_that_gait(joined):
    """The window of each generated part (its true boundaries) is that part's gait, even
    though the part's first stride starts at the window's first frame or the part's edge
    strides straddle a gait change."""
    c, root, bounds = joined
    sup = SupportPhases(c, FPS)
    for (gait, _), (a, b) in zip(PARTS, bounds):
        seg = analyse(sup, root, 0.5, frames=(a, b)).segments[0]
        assert seg.gait == gait, (a, b, seg.reason)
        assert seg.n_strides >= 3


def test_every_stride_inside_a_part_has_its_gait(joined):
    """Run labels at a gait change: the last stride of one gait and the first of the next
    are not averaged into a third gait or into unknown.  (A stride beside the change may be
    irregular, a foot landing twice in its search window: that one is unknown, as a gait
    change is; at most one per change.)"""
    c, root, bounds = joined
    rep = analyse(SupportPhases(c, FPS), root, 0.5)
    checked = irregular = 0
    for (gait, _), (a, b) in zip(PARTS, bounds):
        for s in rep.strides:
            if not (a <= s.start and s.end <= b):
                continue
            if not s.regular:
                irregular += 1
                assert s.run_gait == "unknown"
                continue
            assert s.run_gait == gait, (gait, s.start, s.end, s.gait, s.run_gait)
            checked += 1
    assert irregular <= len(PARTS) - 1
    assert checked >= sum(n for _, n in PARTS) - 2 * len(PARTS)


def test_a_window_starting_on_a_touchdown_keeps_that_stride():
    """A stride that starts at the window's first frame (LH lands there) is the window's."""
    from mkmquad.synth import synthesize
    r = synthesize("dog", "trot", fps=FPS, strides=6)
    sup = SupportPhases(r.contact, FPS)
    whole = analyse(sup)
    s0 = whole.strides[1]
    rep = analyse(sup, frames=(s0.start, s0.end))
    assert [(s.start, s.end) for s in rep.strides] == [(s0.start, s0.end)]
    assert rep.gait == "trot"


def test_a_window_over_two_gaits_is_mixed(joined):
    c, root, bounds = joined
    (a, _), (_, b) = bounds[0], bounds[1]
    # as many walk strides as trot strides: no gait holds two thirds
    seg = analyse(SupportPhases(c, FPS), root, frames=(a, b)).segments[0]
    assert seg.gait == "unknown" and "mixed" in seg.reason


@pytest.mark.skipif(not CLIPS, reason=f"real Labrador captures not found in {DATA} "
                                      "(the shared real data is not part of the repository)")
@pytest.mark.parametrize("path", CLIPS, ids=[p.stem for p in CLIPS])
def test_labrador_windows_equal_to_segments(path):
    from mkmquad.commands.gait_input import load_gait_input
    inp = load_gait_input(str(path))
    whole = analyse(inp.supports, inp.root, inp.hip_height)
    for seg in whole.segments:
        win = analyse(inp.supports, inp.root, inp.hip_height, frames=(seg.start, seg.end)).segments[0]
        _same(seg, win)


@pytest.mark.parametrize("name", ["dog_trot", "horse_canter", "dog_walk"])
def test_a_window_of_a_one_stride_loop_agrees_with_the_loop(name, tmp_path):
    """A one-cycle clip is analysed repeated; its windows too (in the middle copy), so a
    window equal to a segment gets that segment's gait, speed and duty factors, and the text
    speaks of the clip's own frames."""
    import json

    from bench import supports_accuracy as BENCH
    from mkmquad.commands import gait
    from mkmquad.formats import bvh
    from mkmquad.synth import artefacts as A
    exp = json.loads((ROOT / "sample_motions" / f"{name}.expected.json").read_text())
    motion, rig, truth = BENCH.synth_at({**exp, "noise": 0.0}, 60.0)
    td = np.flatnonzero(np.diff(truth[:, 2].astype(int)) == 1) + 1
    per = int(np.median(np.diff(td)))
    path = tmp_path / f"{name}_cycle.bvh"
    bvh.write(A.single_cycle(motion, truth, per, start=per // 3)[0], path)
    whole = gait.run(str(path)).document
    assert whole["cyclic"] and whole["gait"] == exp["gait"]
    n = whole["n_frames"]
    for seg in whole["segments"]:
        res = gait.run(str(path), frames=(seg["start"], seg["end"]))
        doc = res.document
        assert doc["frames"] == [seg["start"], seg["end"]] and len(doc["segments"]) == 1
        win = doc["segments"][0]
        assert (win["start"], win["end"]) == (seg["start"], seg["end"])
        assert win["gait"] == seg["gait"] and win["n_strides"] == seg["n_strides"]
        assert win["speed"] == pytest.approx(seg["speed"], rel=1e-6)
        for f, x in seg["duty_factor"].items():
            assert win["duty_factor"][f] == pytest.approx(x, abs=0.01)
        assert res.summary[0].split(": ")[1].startswith(f"{n} frames")
    # plot-gait analyses it as gait does (before: unknown, the clip alone holds no stride)
    from mkmquad.commands import plot_gait
    chart = plot_gait.run(str(path), str(tmp_path / "chart.png")).document
    assert chart["gait"] == whole["gait"] and chart["speed"] == pytest.approx(whole["speed"], rel=1e-9)
    # every frame of the text and JSON is the clip's own
    for item in whole["segments"] + whole["strides"] + whole["support_states"]:
        assert 0 <= item["start"] < item["end"] <= n
    assert all(i < len(whole["strides"]) for seg in whole["segments"] for i in seg["strides"])
