"""Every bundled sample, read back with mkmquad's own BVH reader, shows its ground truth.

Proved per sample (``sample_motions/*.bvh`` + ``*.expected.json``):

* extremities planted during the expected phases: still to 1e-9 m and at ground height
  (noisy sample: within 8 sigma), and for the pattern's other contact joints too;
* the support mask seen in the geometry (extremity on the ground) is exactly the expected
  one, frame by frame, so no frame outside the phases has the foot down;
* footfall timing: stride length in frames, each foot's touchdown phase after LH, the
  footfall order, the diagonality of walks and every complete phase's duty factor agree with
  the gait parameters to the frame; walks have duty factors > 0.5, runs < 0.5;
* the pattern's posture in stance (plantigrade: wrist, phalanx joint and extremity on the
  ground; digitigrade: phalanx joint and extremity down, wrist raised; unguligrade: only the
  extremity down), with §3.2's rule giving back the expected pattern; the extremity is the
  lowest joint of its leg;
* constant bone lengths, nothing below the ground, elbows behind the shoulder-wrist line,
  knees (stifles) in front of the hip-ankle line, hocks behind the knee-phalanx line.
"""

from __future__ import annotations

import numpy as np
import pytest
from mkmquad.synth.generate import TRUTH_ROLE_WORDS
from tests.synth import synth_helpers as H

ROLE_OF_WORD = {w: r for r, w in TRUTH_ROLE_WORDS.items()}

FEET = H.FEET
body_forward = H.body_forward
pytestmark = pytest.mark.skipif(not H.SAMPLE_NAMES, reason="no sample_motions/*.expected.json")


@pytest.fixture(params=H.SAMPLE_NAMES)
def sample(request):
    return H.load_sample(request.param)

#: read-back planted tolerance (m): the text precision (10 decimals in m, 9 in cm) gives ~2e-10
PLANT_TOL = 1e-9


def _tol(s):
    return max(PLANT_TOL, 8.0 * s.noise)


def _phases(s, foot):
    return [tuple(p) for p in s.exp["feet"][foot]["phases"]]


def test_header_matches_the_expected_json(sample):
    s = sample
    assert s.motion.n_frames == s.exp["n_frames"]
    assert s.motion.fps == pytest.approx(s.exp["fps"], rel=1e-8)
    for foot in FEET:
        for a, b in _phases(s, foot):
            assert 0 <= a < b <= s.exp["n_frames"]


def test_rig_truth_names_joints_of_the_file(sample):
    names = set(sample.motion.names)
    rig = sample.exp["rig"]
    for v in rig["spine"].values():
        assert v in names
    for foot in FEET:
        for v in rig["legs"][foot].values():
            assert v in names
        assert ("phalanx" in rig["legs"][foot]) == sample.exp["phalanx"]


def test_phases_follow_the_contact_rule(sample):
    # frame i in support iff touchdown <= i / fps < liftoff, with the recorded events.
    s = sample
    n, fps = s.exp["n_frames"], s.exp["fps"]
    t = np.arange(n) / fps
    for fi, foot in enumerate(FEET):
        mask = np.zeros(n, bool)
        for td, lo in s.exp["events"][foot]:
            mask |= (t >= td - 1e-9 / fps) & (t < lo - 1e-9 / fps)
        assert np.array_equal(mask, s.contact()[:, fi]), foot
        # and no event falls on a frame time (the clock offset keeps them apart)
        ev = np.array(s.exp["events"][foot]).ravel() * fps
        ev = ev[(ev > 0) & (ev < n - 1)]
        if ev.size:
            assert np.min(np.abs(ev - np.round(ev))) > 0.05, foot


def test_extremities_planted_during_the_expected_phases(sample):
    s = sample
    tol = _tol(s)
    worst = 0.0
    for foot in FEET:
        for role in s.exp["planted"]:
            p = s.leg(foot, ROLE_OF_WORD[role])
            for a, b in _phases(s, foot):
                seg = p[a:b]
                worst = max(worst, float(np.abs(seg - seg[0]).max()))
                if role in s.exp["on_ground"]:
                    worst = max(worst, float(np.abs(seg[:, 1]).max()))
    assert worst <= tol, f"{s.name}: planted joints move or leave the ground by {worst:.3g} m (tol {tol:g})"


def test_support_seen_in_the_geometry_is_the_expected_one(sample):
    # Frame by frame: the extremity is on the ground (y ~ 0) exactly in the expected phases.
    s = sample
    if s.noise:
        pytest.skip("noisy sample: the geometry is jittered on purpose")
    contact = s.contact()
    for fi, foot in enumerate(FEET):
        y = s.leg(foot, "extremity")[:, 1]
        on = y <= PLANT_TOL
        assert np.array_equal(on, contact[:, fi]), (foot, np.flatnonzero(on != contact[:, fi])[:5])
        if (~on).any():
            assert y[~on].min() > 1e-3, f"{foot}: swinging extremity only {y[~on].min():.2g} m up"


def _touchdowns(s, foot):
    return [a for a, b in _phases(s, foot) if a > 0]


def test_footfall_timing(sample):
    s = sample
    gp = s.exp["gait_parameters"]
    if s.exp["gait"] == "stand":
        for foot in FEET:
            assert _phases(s, foot) == [(0, s.exp["n_frames"])]
        return
    n = gp["frames_per_stride"]
    td_lh = _touchdowns(s, "LH")
    assert len(td_lh) >= 2
    assert set(np.diff(td_lh)) <= {n - 1, n, n + 1}, "stride length in frames"
    lags = {}
    for foot in FEET:
        got = []
        for t in td_lh[:-1]:
            nxt = [a for a in _touchdowns(s, foot) if t <= a < t + n]
            assert nxt, (foot, t)
            got.append((nxt[0] - t) / n)
        lag = float(np.median(got))
        want = gp["touchdown_phase"][foot] % 1.0
        d = abs(lag - want)
        assert min(d, 1 - d) <= 1.01 / n, (foot, lag, want)
        lags[foot] = lag
    # footfall order: feet sorted by lag, simultaneous feet within a frame of each other
    order = sorted(FEET, key=lambda f: (round(lags[f] * n), ("LH", "RH", "LF", "RF").index(f)))
    flat = [f for group in gp["footfall_order"] for f in group]
    groups_of = {f: i for i, g in enumerate(gp["footfall_order"]) for f in g}
    assert [groups_of[f] for f in order] == sorted(groups_of[f] for f in flat), (order, gp["footfall_order"])
    # diagonality (lag of LF after LH, % of stride) for walks and the symmetrical runs
    assert abs(100 * lags["LF"] - gp["diagonality"]) <= 101.0 / n
    if s.exp["gait"] == "walk":
        assert 0 < gp["diagonality"] < 50  # lateral-sequence walk (Cartmill et al. 2002)
    # duty factor of every complete phase
    for foot in FEET:
        beta = gp["duty_factor"][foot]
        full = [(a, b) for a, b in _phases(s, foot) if a > 0 and b < s.exp["n_frames"]]
        assert full
        for a, b in full:
            assert abs((b - a) / n - beta) <= 1.01 / n, (foot, a, b, beta)
        if s.exp["gait"] == "walk":
            assert beta > 0.5
        else:
            assert beta < 0.5


def _pattern_by_rule(wrist_y, phalanx_y, h):
    """§3.2 on one stance frame: both under h -> plantigrade, phalanx only -> digitigrade."""
    if phalanx_y is None:
        return "plantigrade" if wrist_y < h else "digitigrade-or-unguligrade"
    if phalanx_y < h and wrist_y < h:
        return "plantigrade"
    if phalanx_y < h:
        return "digitigrade"
    return "unguligrade"


def test_pattern_posture_in_stance(sample):
    s = sample
    pattern = s.exp["pattern"]
    morph = s.exp["morphology"]
    tol = _tol(s)
    contact = s.contact()
    for fi, foot in enumerate(FEET):
        fore = foot in ("LF", "RF")
        c = contact[:, fi]
        if not c.any():
            continue
        meta = morph["fore_metacarpal" if fore else "hind_metatarsal"]
        pha = morph["fore_phalanges" if fore else "hind_phalanges"]
        leg_len = sum(morph[k] for k in (("fore_humerus", "fore_radius") if fore else ("hind_femur", "hind_tibia"))) + meta + pha
        ext = s.leg(foot, "extremity")[c, 1]
        wrist = s.leg(foot, "distal")[c, 1]
        ph = s.leg(foot, "phalanx")
        ph = None if ph is None else ph[c, 1]
        assert np.abs(ext).max() <= tol
        if pattern == "plantigrade":
            assert np.abs(wrist).max() <= tol
            if ph is not None:
                assert np.abs(ph).max() <= tol
        elif pattern == "digitigrade":
            assert wrist.min() >= 0.25 * (meta + pha), (foot, wrist.min())
            if ph is not None:
                assert np.abs(ph).max() <= tol
        else:
            assert wrist.min() >= 0.5 * (meta + pha), (foot, wrist.min())
            if ph is not None:
                assert ph.min() >= 0.25 * pha, (foot, ph.min())
        # the extremity is the lowest joint of the leg in stance
        for role in ("root", "mid", "distal", "phalanx"):
            p = s.leg(foot, role)
            if p is not None:
                assert np.all(p[c, 1] >= ext - tol), (foot, role)
        # §3.2's rule with a small height threshold gives the pattern back, every stance frame
        h = 0.02 * leg_len + tol
        kinds = {_pattern_by_rule(w, None if ph is None else p_, h)
                 for w, p_ in zip(wrist, ph if ph is not None else [None] * len(wrist))}
        if ph is None and pattern != "plantigrade":
            assert kinds == {"digitigrade-or-unguligrade"}, (foot, kinds)
        else:
            assert kinds == {pattern}, (foot, kinds)


def test_bone_lengths_constant_and_nothing_below_ground(sample):
    s = sample
    if s.noise:
        pytest.skip("noisy sample: bones jitter on purpose")
    p = s.motion.positions
    parents = s.motion.skeleton.parents
    kids = np.flatnonzero(parents >= 0)
    d = np.linalg.norm(p[:, kids] - p[:, parents[kids]], axis=-1)
    spread = d.max(axis=0) - d.min(axis=0)
    assert spread.max() <= 1e-8, s.motion.names[kids[int(np.argmax(spread))]]
    assert np.allclose(d[0], np.linalg.norm(s.motion.skeleton.offsets[kids], axis=-1), atol=1e-8)
    assert p[:, :, 1].min() >= -PLANT_TOL


def _side(root, mid, low, forward):
    """Signed forward distance (F,) of ``mid`` from the line root -> low."""
    u = low - root
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    v = mid - root
    v = v - np.sum(v * u, axis=1, keepdims=True) * u
    return np.sum(v * forward, axis=1)


def test_elbows_back_knees_forward_hocks_back(sample):
    s = sample
    fwd = body_forward(s)
    for foot in FEET:
        root, mid, wrist = s.leg(foot, "root"), s.leg(foot, "mid"), s.leg(foot, "distal")
        side = _side(root, mid, wrist, fwd)
        if foot in ("LF", "RF"):
            assert side.max() < 0, f"{foot}: elbow in front of the shoulder-wrist line ({side.max():.3g} m)"
        else:
            assert side.min() > 0, f"{foot}: knee behind the hip-ankle line ({side.min():.3g} m)"
            low = s.leg(foot, "phalanx")
            low = s.leg(foot, "extremity") if low is None else low
            hock = _side(mid, wrist, low, fwd)
            assert hock.max() < 0, f"{foot}: hock in front of the knee-phalanx line ({hock.max():.3g} m)"
