"""Runs of a per-frame mask, vectorized over columns and runs (no loop per frame or run)."""

from __future__ import annotations

import numpy as np


def runs(mask):
    """``(col, start, end)`` arrays of every True run of ``mask (F, C)``, ordered by column
    then start (``np.nonzero`` on the transposed difference gives that order)."""
    m = np.asarray(mask, dtype=np.int8)
    pad = np.zeros((1, m.shape[1]), np.int8)
    d = np.diff(np.concatenate([pad, m, pad], axis=0), axis=0).T       # (C, F+1)
    cs, st = np.nonzero(d == 1)
    _, en = np.nonzero(d == -1)
    return cs, st, en


def fill_runs(n, cols, starts, ends, value, out):
    """Set ``out[starts[i]:ends[i], cols[i]] = value`` for every run, vectorized."""
    if not len(starts):
        return out
    d = np.zeros((n + 1, out.shape[1]), np.int64)
    np.add.at(d, (starts, cols), 1)
    np.add.at(d, (ends, cols), -1)
    sel = np.cumsum(d[:-1], axis=0) > 0
    out[sel] = value
    return out


def clean_mask(mask, min_phase: int, min_gap: int) -> np.ndarray:
    """Interior gaps shorter than ``min_gap`` frames filled, then interior phases shorter
    than ``min_phase`` dropped (runs touching the clip ends are kept)."""
    out = np.asarray(mask, dtype=bool).copy()
    n = out.shape[0]
    if min_gap > 1:
        c, s, e = runs(~out)
        short = ((e - s) < min_gap) & (s > 0) & (e < n)
        fill_runs(n, c[short], s[short], e[short], True, out)
    if min_phase > 1:
        c, s, e = runs(out)
        short = ((e - s) < min_phase) & (s > 0) & (e < n)
        fill_runs(n, c[short], s[short], e[short], False, out)
    return out
