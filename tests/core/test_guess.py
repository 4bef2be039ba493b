"""Units and up-axis guesses (mkmquad.core.guess) on every sample and the real captures,
re-expressed in every unit and axis convention, travelling along X, in place and short.

Truth: the motions are built from known metres / Y-up positions, turned into each source
convention by the inverse of the reader's conversion, so the right answer is known.  Every
guess is right on whole clips; on a 0.4 s excerpt a guess may miss only where its evidence
says it was close (the reader then warns).
"""

from __future__ import annotations

import itertools
import pathlib

import numpy as np
import pytest

from mkmquad.core.motion import UNIT_SCALE, RawMotion, build_motion, world_from_source

ROOT = pathlib.Path(__file__).resolve().parents[2]
SAMPLES = sorted((ROOT / "sample_motions").glob("*.bvh"))
REAL = ROOT.parent / "shared" / "data" / "real" / "labrador"
REAL_FILES = sorted(REAL.glob("*.bvh")) if REAL.is_dir() else []
VARIANTS = ("plain", "along_x", "in_place", "short")


def variants(m):
    p = m.positions
    pel = p[:, 0]
    out = {"plain": p}
    out["along_x"] = np.stack([p[..., 2], p[..., 1], -p[..., 0]], axis=-1)
    v = (pel[-1] - pel[0]) / max(len(pel) - 1, 1)
    v[1] = 0.0
    out["in_place"] = p - (np.arange(len(p))[:, None] * v)[:, None, :]
    out["short"] = out["along_x"][: max(2, min(len(p), int(0.4 * m.fps)))]
    return out


def check(path):
    from mkmquad.formats import load_motion
    m = load_motion(path)
    wrong = []
    for name, q in variants(m).items():
        for unit, up in itertools.product(("m", "cm", "mm"), ("y", "z")):
            src = (q @ world_from_source(up)) / UNIT_SCALE[unit]
            raw = RawMotion(str(path), "bvh", list(m.names), np.asarray(m.skeleton.parents),
                            np.zeros((m.n_joints, 3)), fps=m.fps, positions=src)
            md = build_motion(raw).metadata
            got = (md["source_units"], md["source_up"])
            # A guess may miss only where it says it was close (and warns); never unannounced,
            # never on a whole clip of normal length.
            silent = ((got[0] != unit and not md["units_evidence"]["close"])
                      or (got[1] != up and not md["up_evidence"]["close"]))
            if got != (unit, up) and (silent or name != "short"):
                wrong.append((name, unit, up, got))
            assert md["units_guessed"] and md["up_guessed"]
            assert "up_evidence" in md and "units_evidence" in md
    return wrong


@pytest.mark.parametrize("path", SAMPLES, ids=lambda p: p.stem)
def test_samples_in_every_convention(path):
    assert check(path) == []


@pytest.mark.skipif(not REAL_FILES, reason=f"no real captures at {REAL} (the shared real captures are not here)")
@pytest.mark.parametrize("path", REAL_FILES, ids=lambda p: p.stem)
def test_real_captures_in_every_convention(path):
    assert check(path) == []


def test_evidence_and_close_warning_reach_the_user(run_cli, tmp_path):
    """A body whose size fits two units (an elephant-sized extent of 500 in cm or 0.5 m in
    mm, standing still): the guess is reported close, with its evidence, on one stderr line."""
    import json
    from mkmquad.formats import load_motion, save_motion
    from mkmquad.core.motion import Motion
    from mkmquad.core.skeleton import Skeleton
    m = load_motion(ROOT / "sample_motions" / "bear_stand_nophalanx.bvh")
    k = 5.0 / m.body_size()
    big = Motion(Skeleton(m.names, m.skeleton.parents, m.skeleton.offsets * k), m.fps, m.positions * k)
    save_motion(big, tmp_path / "big.bvh", units="cm")
    r = run_cli("info", tmp_path / "big.bvh", "--json")
    doc = json.loads(r.stdout)
    assert doc["units_evidence"]["close"] and set(doc["units_evidence"]["candidates"]) == {"cm", "mm"}
    warn = [ln for ln in r.stderr.splitlines() if "units guess" in ln]
    assert len(warn) == 1 and "--units" in warn[0]


HUMANS = ROOT / "tests" / "data" / "humans"


def _up_guess(positions_world, parents, up):
    from mkmquad.core.guess import guess_up
    return guess_up(positions_world @ world_from_source(up), parents)


@pytest.mark.parametrize("name", ["cmu_wave", "mixamo_wave", "bandai_wave", "cmu_walk"])
def test_hanging_limbs_decide_where_the_floor_does_not(name):
    """A standing human waving has two feet on the floor and a hand, a head at the top: the
    floor rule is close.  The legs and the lowered arm hang below the body along up, so the
    guess is right in both source conventions, travelling or in place (truth: the generator's
    ``truth.json``, Y up)."""
    import json
    from mkmquad.formats import load_motion
    truth = json.loads((HUMANS / "truth.json").read_text())[f"{name}.bvh"]
    m = load_motion(HUMANS / f"{name}.bvh", units=truth["units"], up=truth["up"])
    p = m.positions
    travel = (p[-1, 0] - p[0, 0]) * np.array([1.0, 0.0, 1.0]) / max(len(p) - 1, 1)
    decided_by_limbs = 0
    for q in (p, p - (np.arange(len(p))[:, None] * travel)[:, None, :]):
        for up in ("y", "z"):
            got, ev = _up_guess(q, m.skeleton.parents, up)
            assert got == up, (name, up, ev)
            if ev["hanging"] is not None:  # the floor was close: the limbs decided
                assert ev["hanging"][up] > ev["hanging"]["z" if up == "y" else "y"], ev
                decided_by_limbs += 1
    assert decided_by_limbs >= 2


def test_hanging_counts_limbs_pointing_down_along_up():
    """An analytic body (Y up, facing +Z): four legs straight down, a neck and head forward
    and up, a tail back and slightly down.  Along Y four limbs hang and the head rises; along
    Z the head rises and the tail hangs, so a horizontal axis scores nothing."""
    from mkmquad.core.guess import _hanging
    #        0 root  1 chest  2-3 LF  4-5 RF  6-7 LH  8-9 RH  10-11 neck/head  12-13 tail
    parents = [-1, 0, 1, 2, 1, 4, 0, 6, 0, 8, 1, 10, 0, 12]
    pos = np.array([[0, .6, 0], [0, .6, .6], [.15, .3, .6], [.15, 0, .6], [-.15, .3, .6], [-.15, 0, .6],
                    [.15, .3, 0], [.15, 0, 0], [-.15, .3, 0], [-.15, 0, 0],
                    [0, .8, .8], [0, .9, 1.0], [0, .55, -.3], [0, .5, -.6]], float)
    leaves = np.array([3, 5, 7, 9, 11, 13])
    groups = np.arange(6)
    got = _hanging(pos[None], parents, leaves, groups, size=1.6)
    # legs: 0.64 m chains > 0.3 * 1.6 m, straight down; head: chest to head tip (0, 0.3, 0.4),
    # 53 deg from up along Y, 37 deg from +Z; tail: (0, -0.1, -0.6), 9 deg from -Z
    assert got == {"y": 4 - 1, "z": 1 - 1}
    # the same body lying on its side (its legs along X): nothing hangs or rises along Y
    side = pos[:, [1, 0, 2]]
    assert _hanging(side[None], parents, leaves, groups, size=1.6)["y"] == 0
    # and a limb shorter than the reach is not counted: a tiny body of the same shape
    assert _hanging(pos[None] * 0.1, parents, leaves, groups, size=1.6) == {"y": 0, "z": 0}
