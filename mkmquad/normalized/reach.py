"""Footprints and girdle heights: the rule of decode's constraints and of the terrain adaptation.

MKM (docs/method.md 3.4, 4.6): every support phase of a foot leaves one footprint, at the
mean of the extremity over the phase; a leg's root (shoulder or hip) must reach its
footprint, so the girdle above it (bust or pelvis) can be at most

    h_i = F_y + sqrt(reach² - d_xz²) - (root_y - top_y)

(``d_xz`` the horizontal distance root -> footprint; no limit where the foot is not
supporting or the footprint is horizontally beyond reach), and the girdle is lowered to
``hBust = min(h1, h2, h5)``, ``hRoot = min(h3, h4, h6)`` (``h5``, ``h6`` its own heights).
:func:`mkmquad.normalized.decode.constrain` (flat ground) and
:func:`mkmquad.animation.terrain.adapt_to_terrain` (any ground) both use these functions;
the runtime's compiled kernel (``mkmquad.animation.kernels``) applies the same formulas per
animal.
"""

from __future__ import annotations

import numpy as np


def interval_means(values, start, end):
    """Mean of ``values`` over frames ``[start, end)`` (frames on axis 0), by cumulative sums.

    Parameters
    ----------
    values : ndarray, shape (F, ...)
    start, end : ndarray of int, shape (K,) or (K, ...)
        Intervals (``end > start``; an empty one gives its sum, 0); with trailing axes,
        one interval per column of ``values`` (``(K,) + values.shape[1:start.ndim]``).

    Returns
    -------
    ndarray, shape (K,) + values.shape[1:]
    """
    v = np.asarray(values, dtype=np.float64)
    cs = np.concatenate([np.zeros((1,) + v.shape[1:]), np.cumsum(v, axis=0)])
    start, end = np.asarray(start), np.asarray(end)
    cnt = (end - start).astype(np.float64)
    cnt = np.where(cnt > 0, cnt, 1.0)            # empty intervals (callers mask them): no 0 / 0
    if start.ndim == 1:
        return (cs[end] - cs[start]) / cnt.reshape(cnt.shape + (1,) * (v.ndim - 1))
    extra = v.ndim - start.ndim
    idx_s = start.reshape(start.shape + (1,) * extra)
    idx_e = end.reshape(end.shape + (1,) * extra)
    take = lambda i: np.take_along_axis(cs, np.broadcast_to(i, i.shape[:start.ndim] + v.shape[start.ndim:]),  # noqa: E731
                                        axis=0)
    return (take(idx_e) - take(idx_s)) / cnt.reshape(cnt.shape + (1,) * extra)


def support_intervals(contact):
    """Per frame, the support phase holding it: ``start`` and exclusive ``end`` frames.

    Parameters
    ----------
    contact : ndarray of bool, shape (F, ...)

    Returns
    -------
    start, end : ndarray of int, shape (F, ...)
        Meaningful where ``contact`` (elsewhere the neighbouring phases' bounds).
    """
    c = np.asarray(contact, dtype=bool)
    F = c.shape[0]
    t = np.arange(F).reshape((F,) + (1,) * (c.ndim - 1))
    prev = np.concatenate([np.zeros((1,) + c.shape[1:], dtype=bool), c[:-1]])
    nxt = np.concatenate([c[1:], np.zeros((1,) + c.shape[1:], dtype=bool)])
    start = np.maximum.accumulate(np.where(c & ~prev, t, 0), axis=0)
    end = np.minimum.accumulate(np.where(c & ~nxt, t + 1, F)[::-1], axis=0)[::-1]
    return start, end


def highest_top(root, footprint, support, reach, top_y=None):
    """Highest height of a leg's root (or of its girdle's top) with its footprint in reach.

    Parameters
    ----------
    root, footprint : ndarray, shape (..., 3)
    support : ndarray of bool, shape (...)
    reach : float or ndarray
        The leg's reach (metres), broadcast against ``support``.
    top_y : ndarray, shape (...), optional
        The girdle top's height (bust or pelvis): the limit is then the top's,
        ``F_y + sqrt(reach² - d_xz²) - (root_y - top_y)``; else the root's.

    Returns
    -------
    limit : ndarray, shape (...)
        inf where the foot is not supporting or the footprint is horizontally out of reach.
    beyond : ndarray of bool, shape (...)
        Supporting frames whose footprint is horizontally out of reach.
    """
    dxz = np.hypot(root[..., 0] - footprint[..., 0], root[..., 2] - footprint[..., 2])
    ok = support & (dxz < reach)
    with np.errstate(invalid="ignore"):
        h = footprint[..., 1] + np.sqrt(np.maximum(reach ** 2 - dxz ** 2, 0.0))
    if top_y is not None:
        h = h - (root[..., 1] - top_y)
    return np.where(ok, h, np.inf), support & ~ok


def girdle_drop(h, limits):
    """How far a girdle at height ``h`` comes down: ``h - min(h, limits...)`` (>= 0).

    ``limits (..., n)`` are its legs' :func:`highest_top` (the bust's fore feet, the
    pelvis's hind feet): ``hBust = min(h1, h2, h5)`` is ``h5 - girdle_drop(h5, [h1, h2])``.
    """
    return np.maximum(h - np.minimum(h, np.min(limits, axis=-1)), 0.0)
