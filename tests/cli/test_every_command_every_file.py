"""Every command (render and batch included) on every file: the samples, their perturbed
variants, production-style rig variants and the shared real data.  A command may refuse an input (exit 1 with one line
saying what to change) but never exits with ``internal error`` or a traceback.

Perturbed variants come from :mod:`mkmquad.synth.artefacts` when it exists (capture
artefacts with exact truth), else from the simple ones below (noise, travel along X,
millimetres, in place, one stride).  Real data: the shared Labrador captures beside the repository (skipped,
saying so, when absent).
"""

from __future__ import annotations

import json
import pathlib

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
SAMPLES = sorted((ROOT / "sample_motions").glob("*.bvh"))
REAL = ROOT.parent / "shared" / "data" / "real" / "labrador"
REAL_FILES = sorted(REAL.glob("*.bvh")) if REAL.is_dir() else []
#: one sample per pattern (digitigrade, unguligrade, plantigrade) and one without phalanx
#: joints for the perturbed variants (every sample is run as is)
PERTURBED = ("dog_trot", "horse_walk", "bear_amble", "dog_pace_nophalanx")
VARIANTS = ("artefacts", "along_x", "mm", "in_place", "single_cycle", "noise")


def _commands(path, tmp):
    """(argv, expect success?) for every command on ``path``."""
    s4d = tmp / "x.s4d"
    return [["info", path, "--json"], ["info", path],
            ["detect-supports", path, "--json"], ["detect-supports", path, "-o", tmp / "s.csv"],
            ["gait", path, "--json"], ["gait", path],
            ["convert", path, "-o", tmp / "c.bvh"], ["convert", path, "-o", tmp / "c.csv"],
            ["convert", path, "-o", tmp / "c.npz"],
            ["plot-gait", path, "-o", tmp / "p.png"],
            ["encode", path, "-o", s4d], ["inspect", s4d, "--json"],
            ["decode", s4d, "-o", tmp / "d.bvh"], ["decode", s4d, "--scale", "2", "-o", tmp / "d2.csv"],
            ["decode", s4d, "--onto", tmp / "c.bvh", "--scale", "0.5", "-o", tmp / "o.bvh"],
            ["render", path, "-o", tmp / "r.png"]]


def run_all(run_cli, path, tmp):
    failures = []
    for argv in _commands(path, tmp):
        r = run_cli(*argv)
        lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
        if "internal error" in r.stderr or "Traceback" in r.stderr:
            failures.append(f"{' '.join(map(str, argv))}: {r.stderr.strip()}")
        elif r.exit_code != 0:
            # A refusal: exactly one line (a prerequisite file missing counts as the same refusal).
            errs = [ln for ln in lines if ln.startswith("mkmquad: error:")]
            if r.exit_code not in (1, 2) or len(errs) != 1:
                failures.append(f"{' '.join(map(str, argv))}: exit {r.exit_code}, stderr {r.stderr!r}")
    return failures


@pytest.mark.parametrize("path", SAMPLES, ids=lambda p: p.stem)
def test_samples(run_cli, path, tmp_path):
    assert run_all(run_cli, path, tmp_path) == []


def _perturbed(name, variant, out):
    from mkmquad.rigging import QuadrupedRig
    from mkmquad.formats import load_motion, save_motion
    from mkmquad.core.motion import Motion
    from mkmquad.core.skeleton import Skeleton
    path = ROOT / "sample_motions" / f"{name}.bvh"
    exp = json.loads((ROOT / "sample_motions" / f"{name}.expected.json").read_text())
    m = load_motion(path)
    rig = QuadrupedRig.from_dict(dict(exp["rig"], method="map"), m.names)
    contact = np.zeros((m.n_frames, 4), bool)
    for i, f in enumerate(("LF", "RF", "LH", "RH")):
        for a, b in exp["feet"][f]["phases"]:
            contact[a:b, i] = True
    try:
        from mkmquad.synth import artefacts as art
    except ImportError:
        art = None
    units = "m"
    pos = m.positions
    if variant == "mm":
        units = "mm"
    elif variant == "along_x":
        pos = np.stack([pos[..., 2], pos[..., 1], -pos[..., 0]], axis=-1)
    elif variant == "noise":
        pos = pos + np.random.default_rng(0).normal(0.0, 0.002, pos.shape)
    elif variant == "in_place":
        pel = pos[:, m.skeleton.index(exp["rig"]["spine"]["pelvis"])]
        v = (pel[-1] - pel[0]) / max(m.n_frames - 1, 1)
        v[1] = 0.0
        pos = pos - (np.arange(m.n_frames)[:, None] * v)[:, None, :]
    elif variant == "single_cycle":
        per = int(exp["gait_parameters"]["frames_per_stride"])
        pos = pos[: per + 1]
    elif variant == "artefacts":
        if art is not None:
            pos = art.all_together(m, rig, contact)[0].positions
        else:
            pos = pos + np.random.default_rng(1).normal(0.0, 0.003, pos.shape)
            pos[..., 1] += 0.05
    p0 = pos[0]
    par = m.skeleton.parents
    offsets = np.where((par >= 0)[:, None], p0 - p0[np.maximum(par, 0)], p0)
    mm = Motion(Skeleton(m.names, par, offsets), m.fps, pos, None, None, dict(m.metadata), ())
    target = out / f"{name}_{variant}.bvh"
    save_motion(mm, target, units=units, precision=6)
    return target


@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("name", PERTURBED)
def test_perturbed_samples(run_cli, name, variant, tmp_path):
    path = _perturbed(name, variant, tmp_path)
    assert run_all(run_cli, path, tmp_path) == []


@pytest.mark.parametrize("style,nubs", [("labrador", "down"), ("biped", "up"), ("labrador", "side")])
def test_rig_variants(run_cli, style, nubs, tmp_path):
    from mkmquad.formats import save_motion
    from mkmquad.synth.generate import synthesize
    from mkmquad.synth.rig_variants import biped_variant
    v = biped_variant(synthesize("dog", "trot", strides=2), style=style, nubs=nubs)
    path = tmp_path / f"{style}_{nubs}.bvh"
    save_motion(v.motion, path, units="cm", precision=6)
    assert run_all(run_cli, path, tmp_path) == []


@pytest.mark.skipif(not REAL_FILES, reason=f"no real captures at {REAL} (the shared real captures are not here)")
@pytest.mark.parametrize("path", REAL_FILES, ids=lambda p: p.stem)
def test_real_captures(run_cli, path, tmp_path):
    assert run_all(run_cli, path, tmp_path) == []


HUMANS = sorted((ROOT / "tests" / "data" / "humans").glob("*.bvh"))


@pytest.mark.parametrize("path", HUMANS, ids=lambda p: p.stem)
def test_human_fixtures(run_cli, path, tmp_path):
    """Refused in one line by the analysis commands (a biped), never an internal error."""
    assert run_all(run_cli, path, tmp_path) == []


def test_batch_reports_every_failure_as_an_error_line(run_cli, tmp_path):
    """``batch`` over samples, a human and the real captures: no input ends in an internal error."""
    inputs = [SAMPLES[0], SAMPLES[-1]] + HUMANS[:1] + REAL_FILES[:1]
    for command in ("info", "detect-supports", "encode"):
        out = tmp_path / command
        r = run_cli("batch", command, *inputs, "-o", out, "--jobs", "1")
        assert "internal error" not in r.stderr, r.stderr
        lines = [json.loads(ln) for ln in (out / "manifest.jsonl").read_text().splitlines() if ln.strip()]
        assert len(lines) == len(inputs)
        assert not any("internal error" in (ln.get("error") or "") for ln in lines), lines
