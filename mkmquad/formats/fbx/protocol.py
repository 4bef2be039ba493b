"""The parent side of the FBX worker protocol: start a worker, decode its answer.

The worker (:mod:`mkmquad.formats.fbx.worker`) answers on stdout with ``MKMQFBX2``, a JSON
header and raw float64 arrays; a failure is a header with ``error`` (see ``docs/fbx.md``).
"""
from __future__ import annotations

import json
import os
import re
import signal
import struct
import subprocess
import sys

# Standard library only at import time: the worker process imports the fbx package and
# must start fast (no numpy/scipy; they are imported inside the functions that need them).
from mkmquad.errors import FormatError


NEEDS_UFBX = "FBX support needs the ufbx package: pip install 'mkmquad[fbx]'"
BINARY_MAGIC = b"Kaydara FBX Binary  \x00"
TESTED_VERSIONS = (6100, 7700)
MAX_FRAMES = 1_000_000
#: bytes of evaluated scenes one worker may accumulate before handing over to the next
WORKER_BUDGET = int(os.environ.get("MKMQUAD_FBX_WORKER_BUDGET", 256 * 2 ** 20))
WORKER_TIMEOUT = float(os.environ.get("MKMQUAD_FBX_TIMEOUT", 600))
_RESULT_MAGIC = b"MKMQFBX2"
_NOT_FBX_EXPECTED = "'Kaydara FBX Binary' or an ASCII FBX header"
_ASCII_KEY = re.compile(rb"^[ \t]*[A-Za-z_][A-Za-z0-9_]*[ \t]*:")
_UNIT_NAMES = {1.0: "m", 0.01: "cm", 0.001: "mm", 0.0254: "in", 0.3048: "ft"}
_AXIS_NAMES = ("+X", "-X", "+Y", "-Y", "+Z", "-Z")

# Objects handed out by ufbx during in-process reads: never freed (see the notes above).
_KEEP_FOREVER: list = []


# --------------------------------------------------------------------------- parent side

def _have_ufbx() -> bool:
    import importlib.util
    try:
        return importlib.util.find_spec("ufbx") is not None
    except (ImportError, ValueError):
        return False


def _worker_env():
    env = dict(os.environ)
    # The worker imports this package: make the copy we run from the first one it finds.
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
    old = env.get("PYTHONPATH")
    env["PYTHONPATH"] = root + (os.pathsep + old if old else "")
    env.pop("MKMQUAD_FBX_INPROCESS", None)
    return env


def _run_worker(path, request) -> bytes:
    cmd = [sys.executable, "-m", "mkmquad.formats.fbx.worker", "--worker"]
    try:
        proc = subprocess.run(cmd, input=json.dumps(request).encode("utf-8"), capture_output=True,
                              timeout=WORKER_TIMEOUT, env=_worker_env())
    except subprocess.TimeoutExpired:
        raise FormatError(path, f"truncated or corrupted FBX: ufbx did not finish in {WORKER_TIMEOUT:g} s"
                          " (MKMQUAD_FBX_TIMEOUT)") from None
    except OSError as exc:
        raise FormatError(path, f"cannot start the FBX reader process: {exc.strerror or exc}") from None
    if proc.returncode < 0:
        try:
            name = signal.Signals(-proc.returncode).name
        except ValueError:
            name = f"signal {-proc.returncode}"
        raise FormatError(path, f"truncated or corrupted FBX: the ufbx reader crashed ({name})")
    if proc.returncode != 0 or not proc.stdout.startswith(_RESULT_MAGIC):
        tail = proc.stderr.decode("utf-8", "replace").strip().splitlines()
        last = tail[-1] if tail else f"exit code {proc.returncode}"
        raise FormatError(path, f"truncated or corrupted FBX: the ufbx reader failed: {last[:200]}")
    return proc.stdout


def _decode(path, blob):
    try:
        if not blob.startswith(_RESULT_MAGIC):
            raise ValueError("bad magic")
        pos = len(_RESULT_MAGIC)
        (n,) = struct.unpack_from("<Q", blob, pos)
        pos += 8
        header = json.loads(blob[pos:pos + n].decode("utf-8"))
        pos += n
        arrays = {}
        for name, nbytes in header.get("arrays", []):
            arrays[name] = blob[pos:pos + nbytes]
            if len(arrays[name]) != nbytes:
                raise ValueError("short payload")
            pos += nbytes
    except (ValueError, struct.error, UnicodeDecodeError) as exc:
        raise FormatError(path, f"truncated or corrupted FBX: unreadable reader output ({exc})") from None
    return header, arrays


def _matrices(path, blob, n_joints):
    """World matrices ``(F, J, 3, 4)`` from the worker's bytes (12 floats per joint, by column)."""
    import numpy as np
    a = np.frombuffer(blob, dtype=np.float64)
    if n_joints <= 0 or a.size % (12 * n_joints):
        raise FormatError(path, "truncated or corrupted FBX: unreadable reader output (matrix block)")
    return np.ascontiguousarray(a.reshape(-1, n_joints, 4, 3).transpose(0, 1, 3, 2))


def _encode(header, arrays=()) -> bytes:
    header = dict(header)
    header["arrays"] = [[name, len(data)] for name, data in arrays]
    head = json.dumps(header).encode("utf-8")
    return b"".join([_RESULT_MAGIC, struct.pack("<Q", len(head)), head] + [d for _, d in arrays])


def _fail(message, expected=None, found=None, frame=None, kind="format", hint=None):
    return _encode({"ok": False, "error": {"kind": kind, "message": message, "expected": expected,
                                            "found": found, "frame": frame, "hint": hint}})


class _Fail(Exception):
    """A clean error raised inside the extraction (turned into an error header)."""

    def __init__(self, message, expected=None, found=None, frame=None, hint=None):
        super().__init__(message)
        self.args_ = (message, expected, found, frame, "format", hint)
