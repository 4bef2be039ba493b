"""The real encode job, held back once the batch is midway (the interrupt tests).

A test that interrupts a batch must interrupt it *midway*: on a loaded machine the whole
batch could otherwise finish between the test seeing the third manifest line and its
Ctrl-C or SIGKILL arriving.  With ``GATE`` set in the environment to the JSON
``{"manifest": path, "lines": n, "held": path}``, a job that starts when the manifest
already holds ``n`` lines does not run: it appends a line to the ``held`` marker file (so
the test knows a worker is inside a job) and waits, up to ``HOLD_SECONDS``, for the signal
that ends its worker.  Jobs that started before go on, so
at most ``lines + workers`` inputs finish, however slow the machine.  Everything else is
:func:`mkmquad.batch.jobs.run`, unchanged.

Run a batch with it as ``python -c BOOT batch encode ...`` (the CLI, with the runner's job
function replaced in this process; the pool's spawned workers import this module by name).
"""

from __future__ import annotations

import json
import os
import time

from mkmquad.batch import jobs

#: environment variable: ``{"manifest": path, "lines": n, "held": path}`` (JSON)
GATE = "MKMQUAD_TEST_GATE"
#: a held job gives up after this and runs (so a test that never signals cannot hang)
HOLD_SECONDS = 120.0
#: the CLI with :func:`run` as the batch's job function
BOOT = ("import sys, tests.batch.gated_jobs as g, mkmquad.batch.runner as r; r.run_job = g.run; "
        "from mkmquad.cli import main; sys.argv[0] = 'mkmquad'; main(sys.argv[1:])")


def _lines(path) -> int:
    try:
        with open(path, "rb") as fh:
            return fh.read().count(b"\n")
    except FileNotFoundError:
        return 0


def run(job):
    gate = os.environ.get(GATE)
    if gate:
        gate = json.loads(gate)
        if _lines(gate["manifest"]) >= int(gate["lines"]):
            with open(gate["held"], "a", encoding="utf-8") as fh:
                fh.write(f"{os.getpid()} {job.input}\n")
            end = time.monotonic() + HOLD_SECONDS
            while time.monotonic() < end:
                time.sleep(0.05)
    return jobs.run(job)
