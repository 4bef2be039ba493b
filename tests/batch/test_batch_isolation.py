"""A worker that dies or hangs costs its own input only; workers are replaced; BLAS pinned."""

from __future__ import annotations

import os

from mkmquad.batch import run_batch
from tests.batch import crashing_jobs
from tests.batch.conftest import read_manifest, word_inputs


def test_dead_and_hung_workers_are_that_inputs_error_and_the_rest_goes_on(tmp_path, monkeypatch):
    words = {"a_segv": "segv", "b_kill": "kill", "c_exit": "exit", "d_sleep": "sleep",
             **{f"ok{k}": "ok" for k in range(6)}}
    lib = word_inputs(tmp_path / "lib", words)
    out = tmp_path / "out"
    # the dying jobs die once the pool knows which worker runs them (crashing_jobs)
    with crashing_jobs.mark_running(monkeypatch):
        totals = run_batch("encode", [str(lib)], str(out), jobs=2, timeout=3.0, job_function=crashing_jobs.job)
    assert (totals["ok"], totals["failed"]) == (6, 4)
    errors = {r["input"].rsplit("/", 1)[-1]: r["error"] for r in read_manifest(out / "manifest.jsonl")
              if r["status"] == "error"}
    assert errors == {
        "a_segv.bvh": f"mkmquad: error: {lib}/a_segv.bvh: the worker process died on SIGSEGV",
        "b_kill.bvh": f"mkmquad: error: {lib}/b_kill.bvh: the worker process died on SIGKILL (killed: out of memory?)",
        "c_exit.bvh": f"mkmquad: error: {lib}/c_exit.bvh: the worker process exited with code 3",
        "d_sleep.bvh": f"mkmquad: error: {lib}/d_sleep.bvh: timed out after 3 s",
    }
    # every ok input has its output; the hung one left neither its output nor its temporary file
    assert sorted(p.name for p in out.iterdir() if p.suffix == ".s4d") == [f"ok{k}.s4d" for k in range(6)]
    assert not [p for p in out.iterdir() if p.name.endswith(".tmp")]


def test_workers_run_numpy_with_one_blas_thread(tmp_path):
    lib = word_inputs(tmp_path / "lib", {"a": "blas", "b": "blas"})
    run_batch("encode", [str(lib)], str(tmp_path / "out"), jobs=2, job_function=crashing_jobs.job)
    for rec in read_manifest(tmp_path / "out" / "manifest.jsonl"):
        assert rec["summary"] == {"blas_threads": [1], "env": "1"}


def test_the_runner_restores_its_own_environment(tmp_path, monkeypatch):
    monkeypatch.delenv("OPENBLAS_NUM_THREADS", raising=False)
    lib = word_inputs(tmp_path / "lib", {"a": "ok"})
    run_batch("encode", [str(lib)], str(tmp_path / "out"), jobs=1, job_function=crashing_jobs.job)
    assert "OPENBLAS_NUM_THREADS" not in os.environ
