"""The moving samples of ``sample_motions/`` and the stride length of a generated truth, shared
by the tests that rerun every sample's generator (variants, pinned roots, rig mapping)."""

from __future__ import annotations

import json
import pathlib

import numpy as np

SAMPLES = pathlib.Path(__file__).resolve().parents[1] / "sample_motions"


def moving_samples(*, turning: bool = True) -> list:
    """Names of the samples whose gait is not ``stand`` (turning ones unless ``turning`` is
    False)."""
    out = []
    for p in sorted(SAMPLES.glob("*.expected.json")):
        exp = json.loads(p.read_text())
        if exp.get("gait") in (None, "stand"):
            continue
        if not turning and float(exp.get("turn") or 0.0):
            continue
        out.append(p.name[: -len(".expected.json")])
    return out


def frames_per_stride(contact_foot) -> float:
    """Median frames between touchdowns of one foot's true contact ``(F,)`` bool."""
    td = np.flatnonzero(np.diff(np.asarray(contact_foot).astype(int)) == 1) + 1
    return float(np.median(np.diff(td)))
