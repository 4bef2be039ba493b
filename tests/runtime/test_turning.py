"""Animals turn: heading keys (degrees over time) steer the path and the body, feet stay put.

A dog walks, then turns by 90° (0° = +Z to 90° = +X) over four seconds, then walks on.
Truth from the command alone: after the turn the root travels along +X and the body
(pelvis -> bust, averaged over a stride) faces +X; during the turn no supporting foot
slides (<= 1 mm between frames), and every leg segment keeps its length.
"""

from __future__ import annotations

import functools

import numpy as np

from mkmquad.core.vocabulary import FEET

from .conftest import run_herd

HEADING = [(0.0, 0.0), (2.0, 0.0), (6.0, 90.0)]
SECONDS = 9.0


@functools.lru_cache(maxsize=None)
def _run(clips_dir):
    from mkmquad.animation.herd import AnimalSpec, Herd
    from mkmquad.animation.library import MotionLibrary
    lib = MotionLibrary.from_files([f"{clips_dir}/{n}.s4d" for n in ("dog_walk", "dog_trot")])
    morph = lib.clips[0].nm.morphology
    herd = Herd(lib, [AnimalSpec("rex", "t", morph, 1.0, (0.0, 0.0), HEADING, [(0.0, 0.8)])])
    return herd, morph, run_herd(herd, SECONDS)


def _angle(v):
    """Heading (degrees, 0 = +Z, 90 = +X) of horizontal vectors ``(..., 3)``."""
    return np.degrees(np.arctan2(v[..., 0], v[..., 2]))


def test_path_and_body_follow_the_heading(clips_dir):
    herd, morph, rec = _run(str(clips_dir))
    fps = 60
    pos = rec["pos"][:, 0]
    g = herd.groups[0]
    pel, bust = pos[:, g.i_pelvis], pos[:, g.i_bust]
    for (t0, t1), want in (((0.5, 2.0), 0.0), ((7.0, SECONDS), 90.0)):
        f0, f1 = int(t0 * fps), int(t1 * fps)
        travel = pel[f1] - pel[f0]
        assert abs(_angle(travel) - want) < 2.0, (want, _angle(travel))
        facing = (bust - pel)[f0:f1].mean(axis=0)
        assert abs(_angle(facing) - want) < 2.0, (want, _angle(facing))
    # in the middle of the turn the body faces the command's heading at that time
    f = int(4.0 * fps)
    facing = (bust - pel)[f - 30:f + 30].mean(axis=0)
    assert abs(_angle(facing) - 45.0) < 5.0


def test_supporting_feet_do_not_slide_while_turning(clips_dir):
    herd, morph, rec = _run(str(clips_dir))
    g = herd.groups[0]
    E = rec["pos"][:, 0][:, g.legs[:, 4]]                      # (F, 4, 3)
    c = rec["contact"][:, 0]
    held = c[1:] & c[:-1]
    step = np.linalg.norm(np.diff(E, axis=0), axis=-1)
    assert held[120:360].any()                                 # the turn has supports
    assert step[held].max() <= 1e-3


def test_segment_lengths_kept_while_turning(clips_dir):
    herd, morph, rec = _run(str(clips_dir))
    g = herd.groups[0]
    pos = rec["pos"][:, 0]
    seg = morph.segment_lengths
    for i, foot in enumerate(FEET):
        chain = [j for j in g.legs[i] if j >= 0]
        lengths = [s for s in seg[i] if np.isfinite(s)]
        for (a, b), ell in zip(zip(chain[:-1], chain[1:]), lengths):
            d = np.linalg.norm(pos[:, b] - pos[:, a], axis=-1)
            assert np.abs(d - ell).max() <= 1e-9 * morph.leg_length, foot
