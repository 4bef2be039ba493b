"""Hand-built quadruped motions whose support truth is known by construction.

The support tests (and the pattern tests) use these until/besides ``mkmquad.synth``: a
body translating at constant speed, four legs whose extremity is *planted* (exactly still
on the ground) during stance and follows a swing arc otherwise, and a distal chain
(wrist/ankle, optional phalanx joint, extremity) laid out as a plantigrade, digitigrade or
unguligrade foot.  The truth is the stance interval of each foot's gait clock, so it never
comes from the detector under test.

The other test files import it (``from tests.analysis import supports_fixtures as FX``);
``test_supports_fixtures.py`` checks the construction itself.
"""

from __future__ import annotations

import numpy as np

from mkmquad.core.motion import Motion
from mkmquad.core.vocabulary import FEET, FORE, LEG_ROLES, ROLE_NAMES
from mkmquad.rigging import QuadrupedRig
from mkmquad.core.skeleton import Skeleton

G = 9.81

#: gait -> (duty factor, phase offset per foot LF RF LH RH, period in sqrt(L/g), stride in L)
GAITS = {
    "walk": (0.70, (0.25, 0.75, 0.0, 0.5), 3.2, 1.0),
    "trot": (0.45, (0.0, 0.5, 0.5, 0.0), 2.4, 1.6),
    "pace": (0.50, (0.0, 0.5, 0.0, 0.5), 2.4, 1.5),
    "gallop": (0.30, (0.55, 0.65, 0.0, 0.1), 1.9, 2.6),
    "bound": (0.30, (0.5, 0.5, 0.0, 0.0), 1.9, 2.2),
}

#: pattern -> distal geometry in leg lengths / degrees:
#: (phalanges length, metapodial length, phalanx elevation, metapodial elevation at rest)
PATTERNS = {
    "plantigrade": (0.07, 0.13, 6.0, 12.0),
    "digitigrade": (0.07, 0.13, 14.0, 62.0),
    "unguligrade": (0.13, 0.20, 55.0, 88.0),
}


def _names(foot, phalanx):
    out = [(r, f"{foot}_{ROLE_NAMES[foot][r]}") for r in LEG_ROLES if phalanx or r != "phalanx"]
    # The extremity is named as a BVH End Site of its parent, so the BVH writer keeps it
    # where it is (a leaf joint would get an extra End Site hanging off it).
    out[-1] = ("extremity", out[-2][1] + "_end")
    return out


def build_skeleton(phalanx=True):
    """Skeleton names/parents and the rig, for legs with or without a phalanx joint.

    ``phalanx`` may be a bool or a dict ``{foot: bool}``.
    """
    has = phalanx if isinstance(phalanx, dict) else {f: phalanx for f in FEET}
    names, parents = ["Hips", "Spine", "Neck", "Head"], [-1, 0, 1, 2]
    legs = {}
    for foot in FEET:
        legs[foot] = {}
        parent = 1 if foot in FORE else 0
        for role, name in _names(foot, has[foot]):
            names.append(name)
            parents.append(parent)
            parent = len(names) - 1
            legs[foot][role] = name
    rig = QuadrupedRig(spine={"pelvis": "Hips", "bust": "Spine", "neck": "Neck", "head": "Head"},
                       legs=legs, names=tuple(names), method="map")
    return names, np.array(parents), rig


def _swing_profile(s, kind):
    """Height (fraction of the swing height) and forward progress at swing fraction s."""
    if kind == "sin":         # lifts off with a vertical velocity
        y = np.sin(np.pi * s)
    else:                     # "smooth": leaves and reaches the ground with zero velocity
        y = 0.5 * (1 - np.cos(2 * np.pi * s))
    x = s - np.sin(2 * np.pi * s) / (2 * np.pi)   # zero horizontal velocity at both ends
    return y, x


def _distal(ext, theta_ph, theta_mc, l_ph, l_mc, has_phalanx):
    """Phalanx joint and wrist from the extremity, backwards-up in the sagittal (x, y) plane."""
    def up(a):
        a = np.radians(a)
        return np.stack([-np.cos(a), np.sin(a), np.zeros_like(a)], axis=-1)
    ph = ext + l_ph[..., None] * up(theta_ph)
    wr = ph + l_mc[..., None] * up(theta_mc)
    return ph, wr


def _knee(root, wrist, l1, l2, bend):
    """Two-link solution in the (x, y) plane; ``bend`` +1 puts the middle joint forward."""
    d = wrist - root
    dist = np.linalg.norm(d, axis=-1, keepdims=True)
    dist = np.minimum(dist, 0.999 * (l1 + l2))
    a = (l1 ** 2 - l2 ** 2 + dist ** 2) / (2 * dist)
    hgt = np.sqrt(np.maximum(l1 ** 2 - a ** 2, 0.0))
    u = d / np.linalg.norm(d, axis=-1, keepdims=True)
    perp = np.stack([-u[..., 1], u[..., 0], np.zeros_like(u[..., 0])], axis=-1)
    perp *= np.sign(perp[..., :1] + 1e-12) * bend   # forward (+x) when bend = +1
    return root + a * u + hgt * perp


def make_motion(*, gait="trot", pattern="digitigrade", fps=60.0, duration=3.0, leg=0.5,
                phalanx=True, swing="sin", swing_height=0.12, ground=0.0, noise=0.0,
                seed=0, mode="gait", raised_foot="LF", raise_height=0.3, t0=0.0, period_scale=1.0):
    """A quadruped motion with known supports.

    Parameters
    ----------
    gait : str
        Key of ``GAITS`` (mode ``"gait"``).
    pattern : str
        Key of ``PATTERNS``: how the distal chain stands.
    fps, duration : float
        Frame rate and seconds.
    leg : float
        Leg length (shoulder -> extremity along the chain), metres.
    phalanx : bool or dict
        Whether the rig has a phalanx joint (per foot with a dict).
    swing : {"sin", "smooth"}
        Vertical swing profile (see ``_swing_profile``).
    swing_height : float
        Swing apex, in leg lengths.
    ground : float
        Height of the ground (metres).
    noise : float
        Std of Gaussian noise added to every coordinate, in leg lengths (seeded).
    t0 : float
        Time of frame 0 on the gait clock (s): shifts where the frames fall in the stride.
    period_scale : float
        Multiplies the stride period (and the stride length, so the speed is kept).
    mode : {"gait", "stand", "raise"}
        ``"stand"``: four feet down the whole time (the body sways);
        ``"raise"``: standing, with ``raised_foot`` lifted ``raise_height`` leg lengths
        from 0.5 s to 1 s before the end, held still in the air in between.

    Returns
    -------
    motion : Motion
        Hierarchical skeleton (so it can be written as BVH), positions ``(F, J, 3)``.
    rig : QuadrupedRig
    truth : ndarray of bool, shape (F, 4)
        Support by construction, columns ``LF RF LH RH``.
    """
    names, parents, rig = build_skeleton(phalanx)
    has = phalanx if isinstance(phalanx, dict) else {f: phalanx for f in FEET}
    n = int(round(duration * fps))
    t = t0 + np.arange(n) / fps
    l_ph, l_mc, a_ph, a_mc = PATTERNS[pattern]
    l_ph, l_mc = l_ph * leg, l_mc * leg
    l_up = leg - l_ph - l_mc
    l1, l2 = 0.5 * l_up, 0.5 * l_up
    half_len, half_w = 0.6 * leg, 0.22 * leg
    if mode == "gait":
        duty, offsets, period, stride = GAITS[gait]
        period *= np.sqrt(leg / G) * period_scale
        stride *= leg * period_scale
        speed = stride / period
    else:
        duty, offsets, period, stride, speed = 1.0, (0.0,) * 4, 1.0, 0.0, 0.0
    body_x = speed * t
    # Rest geometry: wrist over the root at mid-stance with the upper leg 92 % extended.
    wrist_rest_y = (l_ph * np.sin(np.radians(a_ph)) + l_mc * np.sin(np.radians(a_mc)))
    body_y = ground + wrist_rest_y + 0.92 * l_up
    sway = 0.01 * leg * np.sin(2 * np.pi * 0.7 * t) if mode != "gait" else 0.0
    pos = np.zeros((n, len(names), 3))
    idx = {nm: i for i, nm in enumerate(names)}
    pos[:, idx["Hips"]] = np.stack([body_x - half_len, np.full(n, body_y) + sway, np.zeros(n)], -1)
    pos[:, idx["Spine"]] = pos[:, idx["Hips"]] + [2 * half_len, 0.05 * leg, 0.0]
    pos[:, idx["Neck"]] = pos[:, idx["Spine"]] + [0.25 * leg, 0.3 * leg, 0.0]
    pos[:, idx["Head"]] = pos[:, idx["Neck"]] + [0.25 * leg, 0.1 * leg, 0.0]
    truth = np.zeros((n, 4), dtype=bool)
    back = 0.5 * (l_ph * np.cos(np.radians(a_ph)) + l_mc * np.cos(np.radians(a_mc)))
    for k, foot in enumerate(FEET):
        fore = foot in FORE
        z = half_w if foot[0] == "L" else -half_w
        root_x0 = half_len if fore else -half_len
        # The extremity sits ahead of the root by half the distal chain's run at rest.
        foot_x0 = root_x0 + back
        height = np.zeros(n)
        ext_x = np.zeros(n)
        flex = np.zeros(n)     # extra flexion of the distal chain (degrees)
        if mode == "gait":
            cyc = t / period - offsets[k]
            kk = np.floor(cyc)
            p = cyc - kk
            stance = p < duty
            t_start = (kk + offsets[k]) * period
            x_k = speed * (t_start + duty * period / 2) + foot_x0
            s = np.clip((p - duty) / (1 - duty), 0, 1)
            yprof, xprof = _swing_profile(s, swing)
            ext_x = np.where(stance, x_k, x_k + stride * xprof)
            height = np.where(stance, 0.0, swing_height * leg * yprof)
            # Heel-off / toe flexion in the last 30 % of stance, flexed chain in swing.
            roll = np.clip((p / duty - 0.7) / 0.3, 0, 1)
            flex = np.where(stance, 25.0 * roll, 25.0 + 20.0 * np.sin(np.pi * s))
            truth[:, k] = stance
        else:
            ext_x[:] = foot_x0
            truth[:, k] = True
            if mode == "raise" and foot == raised_foot:
                t0, t1 = 0.5, duration - 1.0
                up = np.clip((t - t0) / 0.3, 0, 1)
                down = np.clip((t1 - t) / 0.3, 0, 1)
                lift = np.minimum(up, down)
                height = raise_height * leg * 0.5 * (1 - np.cos(np.pi * lift))
                flex = 40.0 * lift
                truth[:, k] = ~((t > t0) & (t < t1))
        ext = np.stack([ext_x, ground + height, np.full(n, z)], -1)
        ph, wr = _distal(ext, a_ph + flex, a_mc + 0.6 * flex,
                         np.full(n, l_ph), np.full(n, l_mc), True)
        root = np.stack([body_x + root_x0, np.full(n, body_y) + sway, np.full(n, z)], -1)
        mid = _knee(root, wr, l1, l2, +1 if not fore else -1)
        pos[:, idx[rig.legs[foot]["root"]]] = root
        pos[:, idx[rig.legs[foot]["mid"]]] = mid
        pos[:, idx[rig.legs[foot]["distal"]]] = wr
        if has[foot]:
            pos[:, idx[rig.legs[foot]["phalanx"]]] = ph
        pos[:, idx[rig.legs[foot]["extremity"]]] = ext
    if noise:
        rng = np.random.default_rng(seed)
        pos = pos + rng.normal(0.0, noise * leg, pos.shape)
    offsets = pos[0] - np.where(parents[:, None] >= 0, pos[0][np.maximum(parents, 0)], 0.0)
    skel = Skeleton(tuple(names), parents, offsets)
    motion = Motion(skel, float(fps), pos, metadata={"source": f"<{mode}:{gait}:{pattern}>"})
    return motion, rig, truth
