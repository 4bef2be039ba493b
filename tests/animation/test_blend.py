"""Blending with priorities (docs/method.md §4.4): Φ, the fold, per-part weighted means."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mkmquad.animation.blend import BODY_PARTS, blend, blend_motions, blend_weights, phi
from mkmquad.core.rotations import quat_from_matrix
from mkmquad.errors import ValidationError

DP, EPS = 0.5, 0.01


def gauss(p1, p2, dp=DP, eps=EPS):
    """The in-band formula, written independently of the module."""
    return math.exp(math.log(eps) * ((p2 - p1) / dp) ** 2)


# --------------------------------------------------------------------------- Φ

def test_phi_three_branches():
    p2 = 3.0
    # P1 >= P2: 1
    assert phi(3.0, p2, DP) == 1.0 and phi(7.5, p2, DP) == 1.0
    # P1 < P2 - ΔP: 0
    assert phi(2.49, p2, DP) == 0.0 and phi(-10.0, p2, DP) == 0.0
    # in between: exp(ln ε ((P2 - P1) / ΔP)²)
    for p1 in (2.5, 2.6, 2.75, 2.9, 2.999):
        assert phi(p1, p2, DP) == pytest.approx(gauss(p1, p2), rel=1e-14)
    # vectorized, broadcasting
    p1 = np.linspace(1.0, 4.0, 31)
    got = phi(p1[:, None], np.array([2.0, 3.0])[None, :], DP)
    assert got.shape == (31, 2)
    want = [[1.0 if a >= b else 0.0 if a < b - DP else gauss(a, b) for b in (2.0, 3.0)] for a in p1]
    assert np.allclose(got, want, rtol=1e-14, atol=0)


def test_phi_band_edges():
    p2, h = 1.0, 1e-9
    # continuous at P1 = P2: the Gaussian is 1 there
    assert phi(p2 - h, p2, DP) == pytest.approx(1.0, abs=1e-12)
    assert phi(p2, p2, DP) == 1.0 and phi(p2 + h, p2, DP) == 1.0
    # at P1 = P2 - ΔP the band ends at ε: inside ε, outside 0 (a jump of exactly ε)
    edge = p2 - DP
    assert phi(edge, p2, DP) == pytest.approx(EPS, rel=1e-12)
    assert phi(edge + h, p2, DP) == pytest.approx(EPS, rel=1e-6)
    assert phi(edge - h, p2, DP) == 0.0
    # within the band Φ is continuous and increasing: no other jump
    x = np.linspace(edge, p2, 10001)
    y = phi(x, p2, DP)
    assert np.all(np.diff(y) > 0)
    assert np.max(np.abs(np.diff(y))) < 1e-3
    # other ε / ΔP
    assert phi(0.0, 2.0, 2.0, eps=0.05) == pytest.approx(0.05)
    for bad in ((0.0, 0.01), (-1.0, 0.01), (1.0, 0.0), (1.0, 1.0)):
        with pytest.raises(ValidationError):
            phi(0.0, 1.0, *bad)


# --------------------------------------------------------------------------- the fold

def test_weights_top_always_contributes_and_the_fold_stops():
    # one frame, four actions, one part
    p = np.array([[[1.0], [3.0], [2.8], [1.9]]])            # (F=1, A=4, P=1)
    w = blend_weights(p, DP)[0, :, 0]
    raw = np.array([0.0, 1.0, gauss(2.8, 3.0), 0.0])          # 1.0 and 1.9 < 3 - 0.5: negligible
    assert np.allclose(w, raw / raw.sum(), rtol=1e-14)
    # ties: both at the top count fully
    w = blend_weights(np.array([[[2.0], [2.0], [0.0]]]), DP)[0, :, 0]
    assert np.allclose(w, [0.5, 0.5, 0.0])
    # a single action always has weight 1, whatever its priority
    assert blend_weights(np.array([[[-7.0]]]), DP)[0, 0, 0] == 1.0
    # invalid actions neither count nor stop the fold
    w = blend_weights(np.array([[[3.0], [2.9], [2.8]]]), DP, valid=np.array([[[True], [False], [True]]]))[0, :, 0]
    raw = np.array([1.0, 0.0, gauss(2.8, 3.0)])
    assert np.allclose(w, raw / raw.sum())


def test_locomotion_and_head_turn_with_priorities_changing_over_time():
    """Locomotion high on the legs, low on the head; a head turn takes the head over time."""
    F = 201
    parts = ("legs", "head")
    turn_head = np.linspace(0.0, 2.0, F)                     # the head turn's head priority rises
    pr = np.zeros((F, 2, 2))
    pr[:, 0] = [2.0, 1.0]                                    # locomotion: legs 2, head 1
    pr[:, 1, 0] = 0.0                                        # head turn: legs 0
    pr[:, 1, 1] = turn_head
    forward, left = np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0])
    leg_dir = np.array([0.0, -1.0, 0.2]) / np.linalg.norm([0.0, -1.0, 0.2])
    params = np.zeros((F, 2, 2, 3))
    params[:, 0, 0] = leg_dir                                 # locomotion's legs
    params[:, 0, 1] = forward                                 # locomotion looks ahead
    params[:, 1, 0] = -leg_dir                                # the turn has (nonsense) legs too
    params[:, 1, 1] = left                                    # the turn looks left
    out = blend(params, pr, DP, EPS, kind="unit")
    assert out.shape == (F, len(parts), 3)
    # legs: locomotion only (the turn is 2 below: negligible) on every frame
    assert np.allclose(out[:, 0], leg_dir, atol=0)
    for k in range(F):
        pt, pl = turn_head[k], 1.0
        if pt < pl - DP:
            wl, wt = 1.0, 0.0                                 # turn negligible
        elif pt <= pl:
            wl, wt = 1.0, gauss(pt, pl)                       # locomotion on top
        elif pt - DP <= pl:
            wl, wt = gauss(pl, pt), 1.0                       # the turn on top
        else:
            wl, wt = 0.0, 1.0                                 # locomotion negligible
        m = (wl * forward + wt * left) / (wl + wt)
        m = m / np.linalg.norm(m)
        assert np.allclose(out[k, 1], m, atol=1e-14), k
    # the regimes are all there, and the ends are pure
    assert np.array_equal(out[0, 1], forward) and np.array_equal(out[-1, 1], left)
    assert np.allclose(np.linalg.norm(out, axis=-1), 1.0)
    # scalars (the leg scalars s1..s3) take the plain weighted mean, no renormalization
    s = np.stack([np.full((F, 2), 0.9), np.full((F, 2), 0.5)], axis=1)
    got = blend(s, pr, DP, EPS, kind="scalar")
    w = blend_weights(pr, DP, EPS)
    assert np.allclose(got, 0.9 * w[:, 0] + 0.5 * w[:, 1])


def test_quaternions_and_batches():
    rng = np.random.default_rng(3)
    F, A, P = 40, 3, 2
    pr = rng.uniform(0, 2, size=(F, A, P))
    q = rng.normal(size=(F, A, P, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    out = blend(q, pr, DP, kind="quaternion")
    assert np.allclose(np.linalg.norm(out, axis=-1), 1.0)
    # q and -q are the same rotation: flipping any input changes nothing (up to sign)
    flip = np.where(rng.uniform(size=(F, A, P, 1)) < 0.5, -1.0, 1.0)
    out2 = blend(q * flip, pr, DP, kind="quaternion")
    assert np.allclose(np.abs(np.sum(out * out2, axis=-1)), 1.0)
    # the top action alone (others negligible) is returned exactly
    pr1 = pr.copy()
    pr1[:, 0] = 10.0
    top = blend(q, pr1, DP, kind="quaternion")
    assert np.allclose(top, q[:, 0])
    # a leading axis of animals: the same as animal by animal
    q_b = np.stack([q, q[:, ::-1]])
    pr_b = np.stack([pr, pr[:, ::-1]])
    both = blend(q_b, pr_b, DP, kind="quaternion")
    assert np.allclose(both[0], out) and np.allclose(both[1], blend(q[:, ::-1], pr[:, ::-1], DP, kind="quaternion"))
    # NaN parameters do not contribute; all-NaN gives NaN
    v = rng.normal(size=(F, A, P, 3))
    v[:, 1] = np.nan
    got = blend(v, pr, DP, kind="vector")
    w = blend_weights(pr, DP, valid=np.isfinite(v).all(-1))
    assert np.allclose(got, np.einsum("fap,fapk->fpk", w, np.nan_to_num(v)))
    assert np.all(np.isnan(blend(np.full((F, A, P), np.nan), pr, DP, kind="scalar")))
    with pytest.raises(ValidationError):
        blend(v[:, :2], pr, DP)
    with pytest.raises(ValidationError):
        blend(q, pr, DP, kind="angles")


# --------------------------------------------------------------------------- motions

def _turned_head(nm, degrees):
    """A head-turn action: the same motion with the head turned left by ``degrees``."""
    from dataclasses import replace
    from mkmquad.core.rotations import matrix_from_quat
    a = np.radians(degrees)
    ry = np.array([[np.cos(a), 0.0, np.sin(a)], [0.0, 1.0, 0.0], [-np.sin(a), 0.0, np.cos(a)]])
    H = matrix_from_quat(nm.head_orientation)
    return replace(nm, head_orientation=quat_from_matrix(ry @ H))


def test_blend_motions(encoded_gait):
    from mkmquad.core.rotations import matrix_from_quat
    from mkmquad.normalized import decode
    nm, _, _ = encoded_gait("dog", "walk")
    turn = _turned_head(nm, 60.0)
    F = nm.n_frames
    ramp = np.linspace(0.0, 3.0, F)
    pr = {p: np.broadcast_to([2.0, 0.0], (F, 2)) for p in BODY_PARTS}
    pr["head"] = np.stack([np.full(F, 1.0), ramp], axis=1)
    out = blend_motions([nm, turn], pr, DP)
    # legs, root, spine: locomotion exactly
    for name in ("leg_direction", "s1", "s2", "s3", "plane_wrist", "root_position", "bust_orientation"):
        assert np.allclose(getattr(out, name), getattr(nm, name), atol=1e-15), name
    assert np.array_equal(out.supports.contact, nm.supports.contact)
    # head: locomotion's while the turn is negligible, the turn's once locomotion is
    early, late = ramp < 1.0 - DP, ramp > 1.0 + DP
    Hl, Ht, Ho = (matrix_from_quat(x.head_orientation) for x in (nm, turn, out))
    assert np.allclose(Ho[early], Hl[early], atol=1e-12) and np.allclose(Ho[late], Ht[late], atol=1e-12)
    # in between the head turns monotonically from 0 to 60 degrees
    rel = Ho @ np.swapaxes(Hl, -1, -2)
    ang = np.degrees(np.arccos(np.clip((np.trace(rel, axis1=-2, axis2=-1) - 1.0) / 2.0, -1.0, 1.0)))
    assert ang[early].max() < 1e-4 and np.abs(ang[late] - 60.0).max() < 1e-4
    assert np.all(np.diff(ang) > -1e-4)
    if getattr(nm, "placement_delta", None) is not None:   # unmapped joints' track, when encoded
        assert np.allclose(out.placement_delta, nm.placement_delta)
    assert out.metadata["blend"]["delta_p"] == DP
    pos, _ = decode(out)
    assert np.all(np.isfinite(pos))
    with pytest.raises(ValidationError):
        blend_motions([nm, turn], {"legs": 1.0}, DP)
