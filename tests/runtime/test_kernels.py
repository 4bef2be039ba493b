"""The compiled runtime's leg solver and grounds are decode's and ground.py's, leg by leg."""

from __future__ import annotations

import numpy as np

from mkmquad.animation import kernels
from mkmquad.animation.ground import FlatGround, HeightmapGround, SlopeGround, StepsGround
from mkmquad.core.geometry import place
from mkmquad.normalized.decode import fit_triangle


def test_fit_triangle1_is_decodes_rule():
    rng = np.random.default_rng(5)
    n = 4000
    s = rng.uniform(0.05, 0.5, (n, 4))                      # four segment lengths per leg
    amin, amax = np.abs(s[:, 0] - s[:, 1]), s[:, 0] + s[:, 1]
    bmin, bmax = np.abs(s[:, 2] - s[:, 3]), s[:, 2] + s[:, 3]
    a, b = rng.uniform(0.0, 1.0, n), rng.uniform(0.0, 1.0, n)
    limb = rng.uniform(0.0, 2.0, n)                          # short, fitting and out of reach
    ea, eb, er = fit_triangle(a, b, limb, amin, amax, bmin, bmax)
    got = np.array([kernels.fit_triangle1(*args) for args in zip(a, b, limb, amin, amax, bmin, bmax)])
    assert er.any() and (~er).any()
    np.testing.assert_array_equal(got[:, 2].astype(bool), er)
    np.testing.assert_allclose(got[:, 0], ea, rtol=0, atol=1e-15)
    np.testing.assert_allclose(got[:, 1], eb, rtol=0, atol=1e-15)


def test_place1_is_geometry_place():
    rng = np.random.default_rng(6)
    n = 2000
    o, t, nrm = rng.normal(size=(n, 3)), rng.normal(size=(n, 3)), rng.normal(size=(n, 3))
    nrm[:50] = t[:50] * 2.0                                  # plane containing the segment: fallback
    t[50:60] = 0.0                                           # zero base: fallback direction
    a, b = rng.uniform(0.1, 2.0, n), rng.uniform(0.1, 2.0, n)
    want = place(o, t, nrm, a, b)
    out = np.empty(3)
    got = np.empty((n, 3))
    for i in range(n):
        kernels.place1(out, *o[i], *t[i], *nrm[i], a[i], b[i])
        got[i] = out
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


def test_ground_height_is_ground_py():
    rng = np.random.default_rng(7)
    x, z = rng.uniform(-6, 6, 500), rng.uniform(-6, 6, 500)
    grounds = [FlatGround(0.3), SlopeGround(10.0), StepsGround(0.08, 0.5),
               HeightmapGround(rng.uniform(0, 1, (7, 9)), (-2.0, -3.0), 0.7)]
    for g in grounds:
        kind, par, grid = kernels.ground_params(g)
        got = np.array([kernels.ground_height(kind, par, grid, xi, zi) for xi, zi in zip(x, z)])
        np.testing.assert_allclose(got, g.height(x, z), rtol=0, atol=1e-15, err_msg=g.kind)
