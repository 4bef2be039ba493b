"""Adaptation to uneven ground (docs/method.md §4.6): footprints on the terrain, hBust / hRoot, legs rebuilt."""

from __future__ import annotations

import numpy as np
import pytest

from mkmquad.animation.terrain import adapt_to_terrain, decode_on_terrain
from mkmquad.core.vocabulary import FEET
from mkmquad.errors import ValidationError
from mkmquad.core.vocabulary import LEG_ROLES

FPS = 60.0
GROUND_TOL = 1e-6     # metres (reached: ~1e-16)
LENGTH_TOL = 1e-9     # metres (reached: ~5e-16)

GROUNDS = {
    "slope": lambda x, z: 0.15 * z - 0.05 * x,
    "step_down": lambda x, z: np.where(z > 0.5, -0.15, 0.0),
    "step_up": lambda x, z: np.where(z > 0.5, 0.12, 0.0),
    "bumps": lambda x, z: 0.03 * np.sin(6.0 * z) + 0.02 * np.cos(5.0 * x),
}


def legs(morph, skel):
    return {f: [skel.index(morph.roles["legs"][f][r]) for r in LEG_ROLES if r in morph.roles["legs"][f]]
            for f in FEET}


def check(res, pos, morph, skel, contact, ground):
    P = res.positions
    assert np.all(np.isfinite(P))
    chains = legs(morph, skel)
    for i, f in enumerate(FEET):
        ch = chains[f]
        E = P[:, ch[-1]]
        c = contact[:, i]
        # every support frame: the extremity on the terrain (plus its clearance, 0 here)
        assert np.abs(E[c, 1] - ground(E[c, 0], E[c, 2])).max() < GROUND_TOL, f
        # not moved horizontally: the footprint is dropped vertically
        assert np.abs(E[c][:, [0, 2]] - pos[c][:, ch[-1]][:, [0, 2]]).max() < 1e-12
        # segment lengths of the morphology, exactly
        L = np.linalg.norm(np.diff(P[:, ch], axis=1), axis=-1)
        assert np.abs(L - morph.segment_lengths[i, :len(ch) - 1]).max() < LENGTH_TOL, f
        # in swing the foot never goes below the terrain
        assert np.all(E[~c, 1] >= ground(E[~c, 0], E[~c, 2]) - 1e-12)
    # every bone of the skeleton keeps its length (the front turns rigidly, no stretch)
    par = skel.parents
    for j in range(1, skel.n_joints):
        if par[j] >= 0:
            d0 = np.linalg.norm(pos[:, j] - pos[:, par[j]], axis=-1)
            d1 = np.linalg.norm(P[:, j] - P[:, par[j]], axis=-1)
            assert np.abs(d1 - d0).max() < LENGTH_TOL, skel.names[j]
    assert not res.unreachable.any()


def test_flat_offset_ground_is_a_translation(encoded_gait):
    nm, pos, skel = encoded_gait("dog", "walk")
    res = adapt_to_terrain(pos, nm.morphology, nm.supports.contact, lambda x, z: np.full_like(x, 0.1), FPS)
    assert np.abs(res.positions - (pos + [0.0, 0.1, 0.0])).max() < 1e-12
    assert np.all(res.lowering == 0.0) and np.allclose(res.follow, 0.1)
    # on the flat ground itself nothing moves
    same = adapt_to_terrain(pos, nm.morphology, nm.supports.contact, lambda x, z: 0.0 * x, FPS)
    assert np.abs(same.positions - pos).max() < 1e-12


@pytest.mark.parametrize("name", sorted(GROUNDS))
@pytest.mark.parametrize("gait", ["walk", "trot"])
def test_feet_on_the_terrain(encoded_gait, gait, name):
    nm, pos, skel = encoded_gait("dog", gait)
    g = GROUNDS[name]
    for smooth in (0.0, 0.1):
        res = adapt_to_terrain(pos, nm.morphology, nm.supports.contact, g, FPS, smooth=smooth)
        check(res, pos, nm.morphology, skel, nm.supports.contact, g)


def extension(res, morph, skel, contact, reach):
    """Per frame and foot: |root - extremity| / (reach x leg length) in support, 0 in swing."""
    P = res.positions
    ch = legs(morph, skel)
    ext = np.stack([np.linalg.norm(P[:, ch[f][-1]] - P[:, ch[f][0]], axis=-1) / (morph.leg_totals[i] * reach)
                    for i, f in enumerate(FEET)], axis=1)
    return np.where(contact, ext, 0.0)


@pytest.mark.parametrize("depth,reach", [(0.15, 1.0), (0.2, 0.97), (0.25, 0.95)])
def test_lowered_only_when_a_leg_cannot_reach(encoded_gait, depth, reach):
    nm, pos, skel = encoded_gait("dog", "walk")
    morph, contact = nm.morphology, nm.supports.contact
    g = lambda x, z: np.where(z > 0.5, -depth, 0.0)  # noqa: E731
    res = adapt_to_terrain(pos, morph, contact, g, FPS, smooth=0.0, reach=reach)
    check(res, pos, morph, skel, contact, g)
    ext = extension(res, morph, skel, contact, reach)
    # no supporting leg beyond its reach
    assert ext.max() <= 1.0 + 1e-9
    bust, pelvis = skel.index(morph.roles["spine"]["bust"]), skel.index(morph.roles["spine"]["pelvis"])
    h5 = pos[:, bust, 1] + res.follow[:, 0]
    h6 = pos[:, pelvis, 1] + res.follow[:, 1]
    for k, (h, got, cols) in enumerate(((h5, res.bust_height, [0, 1]), (h6, res.pelvis_height, [2, 3]))):
        low = res.lowering[:, k]
        assert np.allclose(h - got, low, atol=1e-12)
        lowered = low > 1e-12
        # not lowered: exactly at the original height carried over the terrain
        assert np.abs(got - h)[~lowered].max(initial=0.0) < 1e-12
        # lowered: one of the girdle's supporting legs is exactly at its full reach -- or,
        # for the pelvis, a fore leg that no turn of the front about the pelvis could
        # bring within reach (fore feet far down a step)
        if lowered.any():
            legs_at = ext[lowered][:, cols if k == 0 else [0, 1, 2, 3]].max(axis=1)
            assert np.abs(legs_at - 1.0).max() < 1e-9
    assert res.lowering[:, 1].max() > 0.01      # the step does lower the pelvis
    if depth >= 0.2:
        assert res.lowering[:, 0].max() > 0.0   # ... and the bust


def test_smoothed_lowering_is_never_less_than_needed(encoded_gait):
    nm, pos, skel = encoded_gait("dog", "walk")
    g = lambda x, z: np.where(z > 0.5, -0.2, 0.0)  # noqa: E731
    res = adapt_to_terrain(pos, nm.morphology, nm.supports.contact, g, FPS, smooth=0.1, reach=0.97)
    assert np.all(res.lowering >= res.needed - 1e-12)
    assert extension(res, nm.morphology, skel, nm.supports.contact, 0.97).max() <= 1.0 + 1e-9
    # far from any frame that needs it, no lowering: the running maximum spreads the need
    # by w frames, the running mean by w more
    w = int(round(0.1 * FPS))
    for k in range(2):
        need = res.needed[:, k] > 0
        near = np.convolve(need.astype(float), np.ones(4 * w + 1), mode="same") > 0
        assert np.all(res.lowering[~near, k] < 1e-12)
    # the lowering is smooth: no step larger than the raw need's largest step
    assert np.abs(np.diff(res.lowering, axis=0)).max() <= np.abs(np.diff(res.needed, axis=0)).max() + 1e-12


def test_batches_of_animals(encoded_gait):
    nm, pos, skel = encoded_gait("dog", "trot")
    g = GROUNDS["bumps"]
    two = np.stack([pos, pos + [0.7, 0.0, -0.3]])
    contact = np.stack([nm.supports.contact, np.roll(nm.supports.contact, 3, axis=0)])
    both = adapt_to_terrain(two, nm.morphology, contact, g, FPS)
    for k in range(2):
        one = adapt_to_terrain(two[k], nm.morphology, contact[k], g, FPS)
        assert np.allclose(both.positions[k], one.positions, atol=1e-12)
        assert np.allclose(both.lowering[k], one.lowering, atol=1e-12)
    assert both.positions.shape == two.shape and both.targets.shape == (2, nm.n_frames, 4, 3)


def test_decode_on_terrain_retargeted(encoded_gait):
    nm, _, _ = encoded_gait("dog", "walk")
    big = nm.morphology.scaled(1.3)
    g = GROUNDS["slope"]
    res = decode_on_terrain(nm, g, big)
    from mkmquad.normalized import decode
    pos, skel = decode(nm, big)
    check(res, pos, big, skel, nm.supports.contact, g)


def test_unreachable_is_reported(encoded_gait):
    nm, pos, skel = encoded_gait("dog", "walk")
    # a 60 cm drop under a dog: footprints horizontally out of reach once lowered as far as allowed
    g = lambda x, z: np.where(z > 0.5, -0.6, 0.0)  # noqa: E731
    res = adapt_to_terrain(pos, nm.morphology, nm.supports.contact, g, FPS, reach=0.9)
    assert res.unreachable.any() and sum(res.report["unreachable_frames"].values()) > 0
    assert np.all(np.isfinite(res.positions))


def test_bad_inputs_are_errors(encoded_gait):
    nm, pos, skel = encoded_gait("dog", "walk")
    with pytest.raises(ValidationError):
        adapt_to_terrain(pos, nm.morphology, nm.supports.contact, 0.0, FPS)
    with pytest.raises(ValidationError):
        adapt_to_terrain(pos[:, :5], nm.morphology, nm.supports.contact, GROUNDS["slope"], FPS)
    with pytest.raises(ValidationError):
        adapt_to_terrain(pos, nm.morphology, nm.supports.contact[:10], GROUNDS["slope"], FPS)
    with pytest.raises(ValidationError):
        adapt_to_terrain(pos, nm.morphology, nm.supports.contact, GROUNDS["slope"], FPS, reach=1.5)
    with pytest.raises(ValidationError):
        adapt_to_terrain(pos, nm.morphology, nm.supports.contact, lambda x, z: x * np.nan, FPS)
