"""Test-only batch jobs that misbehave on purpose (imported by the pool's worker processes).

Each input file holds one word saying what its job does: ``ok``, ``segv`` (the worker dies
on SIGSEGV, as in a crashing binding), ``kill`` (SIGKILL, as the kernel's OOM killer does),
``exit`` (``os._exit(3)``) -- these three die only once ``<input>.running`` exists, which
the test creates when the pool has registered the job as running (:func:`mark_running`):
a worker that dies before the pool has read its acknowledgement is not matched to its task,
which then times out instead --, ``sleep`` (hangs inside an atomic write, past any timeout),
``nap`` (4 s: past a 1 s timeout, short enough not to hold up a Dask cluster's shutdown),
``blas`` (reports the BLAS thread pools numpy runs with in this worker), ``fail`` (an error
result, as a bad input gives).
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
import time

from mkmquad.formats.atomic import atomic_write


def job(job):
    word = open(job.input, encoding="utf-8").read().strip()
    summary = {}
    if word == "fail":
        return {"status": "error", "error": f"mkmquad: error: {job.input}: bad", "outputs": [], "summary": {},
                "warnings": [], "seconds": 0.0}
    if word in ("segv", "kill", "exit"):
        _wait_for(job.input + ".running")
    if word == "segv":
        os.kill(os.getpid(), signal.SIGSEGV)
    elif word == "kill":
        os.kill(os.getpid(), signal.SIGKILL)
    elif word == "exit":
        os._exit(3)
    elif word == "sleep":
        with atomic_write(job.output) as fh:
            fh.write("half")
            fh.flush()
            time.sleep(120)
    elif word == "nap":
        time.sleep(4)
    elif word == "blas":
        import numpy  # noqa: F401  (loads the BLAS library whose thread pool is reported)
        from threadpoolctl import threadpool_info
        summary["blas_threads"] = sorted({p["num_threads"] for p in threadpool_info()})
        summary["env"] = os.environ.get("OPENBLAS_NUM_THREADS")
    with atomic_write(job.output) as fh:
        fh.write(word + "\n")
    return {"status": "ok", "error": None, "outputs": [job.output], "summary": summary, "warnings": [],
            "seconds": 0.0}


#: a dying job waits at most this for its ``.running`` marker (then dies anyway)
WAIT_SECONDS = 60.0


def _wait_for(path):
    end = time.monotonic() + WAIT_SECONDS
    while not os.path.exists(path) and time.monotonic() < end:
        time.sleep(0.005)


@contextlib.contextmanager
def mark_running(monkeypatch):
    """While the block runs, ``<input>.running`` is created for every job of the local pool
    as soon as its future is running (the pool has matched the job to its worker)."""
    from mkmquad.batch import executors
    futures, lock, stop = [], threading.Lock(), threading.Event()
    submit = executors.ProcessPool.submit

    def tracked(self, fn, job, timeout=None):
        fut = submit(self, fn, job, timeout)
        with lock:
            futures.append((fut, job.input))
        return fut

    def watch():
        while not stop.is_set():
            with lock:
                waiting = [(f, i) for f, i in futures if f.running() or f.done()]
                futures[:] = [x for x in futures if x not in waiting]
            for _, inp in waiting:
                open(inp + ".running", "w").close()
            stop.wait(0.005)

    monkeypatch.setattr(executors.ProcessPool, "submit", tracked)
    th = threading.Thread(target=watch, daemon=True)
    th.start()
    try:
        yield
    finally:
        stop.set()
        th.join()
