"""Run one command over many inputs: plan, resume, order, execute, record.

The runner alone writes the manifest (workers only compute and write their outputs), one
line per finished input, in the order inputs finish.
"""

from __future__ import annotations

import collections
import concurrent.futures as cf
import os
import time

import mkmquad.batch.manifest as manifest
from mkmquad.batch.discover import WRITES, PlanError, plan_inputs, plan_outputs
from mkmquad.batch.executors import failure, open_executor
from mkmquad.batch.jobs import Job
from mkmquad.batch.jobs import run as run_job

#: how often (seconds) the runner looks for overdue tasks while it waits
_POLL = 0.5


def output_suffix(command: str, to: str | None) -> str | None:
    """The output suffix (``.s4d`` ...) of ``command``: ``to`` if given, else its default."""
    choices = WRITES[command]
    if to is None:
        if choices[0] is None:
            raise PlanError(f"batch {command}: choose the output type: "
                               + " ".join(c for c in choices if c))
        return choices[0]
    to = to if to.startswith(".") else "." + to
    if to.lower() not in choices:
        raise PlanError(f"batch {command}: cannot write {to} (expected "
                           + " ".join(c for c in choices if c) + ")")
    return to.lower()


def run_batch(command, arguments, outdir, *, options=None, to=None, jobs=None, scheduler=None,
              resume=False, timeout=None, on_record=None, job_function=None) -> dict:
    """Run ``command`` over every input of ``arguments``; record each in ``outdir/manifest.jsonl``.

    Parameters
    ----------
    command : str
        ``info convert detect-supports encode gait plot-gait``.
    arguments : sequence of str
        Files, folders (walked for the suffixes the command reads) and glob patterns.
    outdir : str
        Outputs mirror the input tree here, beside ``manifest.jsonl`` and ``manifest.csv``.
    options : dict, optional
        The command's options by parameter name (the values its CLI parses), for every input.
    to : str, optional
        Output suffix where the command has a choice (``convert``: required).
    jobs : int, optional
        Worker processes (default: the cores); ignored with ``scheduler``.
    scheduler : str, optional
        Address of a Dask distributed scheduler to run the jobs on instead.
    resume : bool
        Skip inputs whose sha256, command and options match an ``ok`` line of the existing
        manifest whose outputs (the ones this run would write) are still there; keep the
        manifest's lines and append.
    timeout : float, optional
        Seconds one input may take; past it the input is recorded as failed.
    on_record : callable, optional
        ``on_record(record, done, total)`` after each manifest line (progress).
    job_function : callable, optional
        ``f(Job) -> dict`` run per input (default :func:`mkmquad.batch.jobs.run`; tests
        substitute jobs that crash).

    Returns
    -------
    dict
        Totals: ``inputs ok failed skipped manifest table outdir frames seconds``.

    Raises
    ------
    PlanError
        Nothing to do: no input found, two inputs with one output, no output type.
    KeyboardInterrupt
        After the pool is stopped; the manifest holds every input finished before.
    """
    t0 = time.perf_counter()
    options = dict(options or {})
    suffix = output_suffix(command, to)
    os.makedirs(outdir, exist_ok=True)
    inputs = plan_inputs(command, arguments, outdir)
    outputs = plan_outputs(inputs, outdir, suffix)
    recorded = dict(options, **({"to": suffix} if len(WRITES[command]) > 1 else {}))
    path = os.path.join(outdir, manifest.MANIFEST)
    base = {item.path: {"input": item.path, "sha256": manifest.sha256(item.path), "command": command,
                        "options": recorded} for item in inputs}
    done_before = _finished_before(path) if resume else {}
    _prepare_outputs(outputs)
    with manifest.Writer(path, append=resume) as writer:
        tally = _Tally(writer, len(inputs), on_record)
        todo = _skip_finished(inputs, outputs, base, done_before, tally.record)
        # Largest first: the long inputs start early and the short ones fill the gaps at the end.
        todo.sort(key=lambda io: (-io[0].size, io[0].path))
        try:
            if todo:
                epoch = os.environ.get("SOURCE_DATE_EPOCH", "0")
                _execute(todo, command, options, epoch, job_function or run_job, jobs, scheduler, timeout, base,
                         tally.record)
        finally:
            manifest.write_table(os.path.join(outdir, manifest.TABLE), manifest.read(path))
    counts = tally.counts
    return {"inputs": len(inputs), "ok": counts["ok"], "failed": counts["error"], "skipped": counts["skipped"],
            "manifest": path, "table": os.path.join(outdir, manifest.TABLE), "outdir": outdir,
            "frames": tally.frames, "seconds": round(time.perf_counter() - t0, 3)}


def _finished_before(path) -> dict:
    """Resume key -> line of the existing manifest for inputs done (ok or skipped) whose
    outputs are all still there."""
    return {manifest.resume_key(rec): rec for rec in manifest.read(path)
            if rec.get("status") in ("ok", "skipped") and all(os.path.exists(o) for o in rec.get("outputs") or [])}


def _prepare_outputs(outputs):
    """The output folders exist and no temporary file of a killed run is left beside them."""
    for out in outputs:
        if out is not None:
            os.makedirs(os.path.dirname(out) or ".", exist_ok=True)
    _remove_stale_temporaries([o for o in outputs if o is not None])


class _Tally:
    """Manifest lines as inputs finish: written, counted by status (frames of the ok ones),
    reported to ``on_record(record, done, total)``."""

    def __init__(self, writer, total, on_record):
        self.writer, self.total, self.on_record = writer, total, on_record
        self.counts = collections.Counter()
        self.frames = 0

    def record(self, rec):
        self.writer.write(rec)
        self.counts[rec["status"]] += 1
        if rec["status"] == "ok":
            self.frames += (rec.get("summary") or {}).get("frames") or 0
        if self.on_record is not None:
            self.on_record(rec, sum(self.counts.values()), self.total)


def _skip_finished(inputs, outputs, base, done_before, record) -> list:
    """Record the inputs a resumed run finished before as ``skipped``; the others to do,
    as ``(input, output)`` pairs."""
    todo = []
    for item, out in zip(inputs, outputs):
        old = done_before.get(manifest.resume_key(base[item.path]))
        if (old is not None and base[item.path]["sha256"] is not None
                and old.get("outputs") == ([out] if out else [])):
            record({**base[item.path], "status": "skipped", "error": None, "outputs": old.get("outputs"),
                    "summary": old.get("summary"), "warnings": old.get("warnings"), "seconds": 0.0})
        else:
            todo.append((item, out))
    return todo


def _execute(todo, command, options, epoch, fn, jobs, scheduler, timeout, base, record):
    pending = collections.deque(todo)
    inflight = {}
    executor = open_executor(jobs, scheduler)
    finished = False
    try:
        while pending or inflight:
            while pending and len(inflight) < executor.capacity:
                item, out = pending.popleft()
                job = Job(command, item.path, out, options, epoch)
                inflight[executor.submit(fn, job, timeout)] = item
            done, _ = cf.wait(list(inflight), timeout=_POLL, return_when=cf.FIRST_COMPLETED)
            for fut in done:
                item = inflight.pop(fut)
                try:
                    res = fut.result()
                except Exception as exc:  # the job has no result: its worker died, timed out...
                    res = _failed(item, failure(executor, exc, timeout))
                record({**base[item.path], **res, "seconds": round(res["seconds"], 4)})
            for fut in executor.overdue():
                item = inflight.pop(fut, None)
                if item is not None:
                    record({**base[item.path], **_failed(item, failure(executor, TimeoutError(), timeout)),
                            "seconds": float(timeout)})
        finished = True
    finally:
        executor.close(cancel=not finished)


def _failed(item, text) -> dict:
    return {"status": "error", "error": f"mkmquad: error: {item.path}: {text}", "outputs": [], "summary": {},
            "warnings": [], "seconds": 0.0}


def _remove_stale_temporaries(outputs):
    """Temporary files that atomic writes of ``outputs`` left when their process was killed.

    ``formats.atomic`` names them ``.<output name>.<random>.tmp`` beside the output.
    """
    names = collections.defaultdict(set)
    for out in outputs:
        folder, name = os.path.split(out)
        names[folder or "."].add(name)
    for folder, wanted in names.items():
        for entry in os.listdir(folder):
            if entry.startswith(".") and entry.endswith(".tmp") and entry[1:-4].rsplit(".", 1)[0] in wanted:
                try:
                    os.unlink(os.path.join(folder, entry))
                except OSError:
                    pass
