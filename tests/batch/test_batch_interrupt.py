"""Killing a batch midway leaves a valid manifest and no partial output; --resume finishes it."""

from __future__ import annotations

import json
import os
import pathlib
import signal
import subprocess
import sys
import time

import pytest

from mkmquad.normalized import s4d
from tests.batch import gated_jobs
from tests.batch.conftest import copy_samples, read_manifest

ROOT = pathlib.Path(__file__).resolve().parents[2]


def _start(lib, out, held):
    """The batch CLI over ``lib`` whose jobs are held once 3 manifest lines exist
    (``gated_jobs``): it cannot finish before the test's signal arrives."""
    gate = {"manifest": str(out / "manifest.jsonl"), "lines": 3, "held": str(held)}
    env = {**os.environ, gated_jobs.GATE: json.dumps(gate),
           "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))}
    return subprocess.Popen([sys.executable, "-c", gated_jobs.BOOT, "batch", "encode", str(lib), "-o", str(out),
                             "--jobs", "2"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            cwd=ROOT, env=env,
                            start_new_session=True)  # its own process group, as a terminal's job


def _wait_until_held(out, held, proc, limit=120.0):
    """3 manifest lines are written and a worker is inside a held job: the batch is midway."""
    end = time.monotonic() + limit
    path = out / "manifest.jsonl"
    while time.monotonic() < end:
        if path.exists() and path.read_bytes().count(b"\n") >= 3 and held.exists():
            return
        if proc.poll() is not None:
            pytest.fail(f"the batch ended before it was interrupted: {proc.stderr.read()}")
        time.sleep(0.05)
    pytest.fail("no manifest line in time")


def _check_outputs(out, lines):
    """Every output an ok line names is a complete S4D file; no other output is partial."""
    for rec in lines:
        for o in rec["outputs"]:
            assert s4d.read(o).n_frames == rec["summary"]["frames"]
    for p in out.rglob("*.s4d"):
        s4d.read(p)  # a file present is a whole file (written to a temporary, then renamed)


#: 2 x 6 inputs: at most 3 + 4 (the jobs in flight, two per worker, when the third line is
#: written) finish before the held jobs wait for the signal
SOME = {"dog_trot", "dog_walk_noise", "cat_half_bound", "horse_canter", "bear_amble", "dog_rotary_gallop"}
N = 2 * len(SOME)


@pytest.fixture
def library(tmp_path):
    copy_samples(tmp_path / "lib" / "one", SOME)
    copy_samples(tmp_path / "lib" / "two", SOME)
    return tmp_path / "lib", tmp_path / "out", tmp_path / "held"


def test_ctrl_c_leaves_a_valid_manifest_and_no_partial_file(library):
    lib, out, held = library
    proc = _start(lib, out, held)
    _wait_until_held(out, held, proc)
    os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C: the whole foreground process group
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 1 and err.strip().splitlines()[-1] == "mkmquad: aborted", err
    lines = read_manifest(out / "manifest.jsonl")
    assert 3 <= len(lines) < N and all(r["status"] == "ok" for r in lines)
    _check_outputs(out, lines)
    assert not [p for p in out.rglob("*") if p.name.endswith(".tmp")]
    assert (out / "manifest.csv").exists()


def test_sigkill_leaves_a_valid_manifest_and_resume_finishes_cleanly(library):
    lib, out, held = library
    proc = _start(lib, out, held)
    _wait_until_held(out, held, proc)
    os.killpg(proc.pid, signal.SIGKILL)  # no cleanup at all: runner and workers die at once
    proc.communicate(timeout=60)
    lines = read_manifest(out / "manifest.jsonl")  # whole lines only
    assert 3 <= len(lines) < N
    _check_outputs(out, lines)
    res = subprocess.run([sys.executable, "-m", "mkmquad", "batch", "encode", str(lib), "-o", str(out), "--jobs", "2",
                          "--resume", "--json"], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    totals = json.loads(res.stdout)
    assert totals["skipped"] == len(lines) and totals["ok"] == N - len(lines)
    assert not [p for p in out.rglob("*") if p.name.endswith(".tmp")]  # a killed write's leftovers removed
    assert len(list(out.rglob("*.s4d"))) == N
