"""A small deterministic procedural quadruped for the tests and the golden S4D file.

Not a gait generator (that is :mod:`mkmquad.synth`): joint angles are plain sinusoids, so
the feet are not truly planted; what matters here is a rigid BVH-like hierarchy with every
kind of joint the normalized encoding meets -- mapped spine and leg joints, legs with and
without a phalanx joint, non-coplanar leg joints (3-DOF rotations), and unmapped joints
(scapulae, intermediate spine and tail joints, ears, nose).

Axes: Y up, forward +Z, left +X (docs/conventions.md), metres.
"""

from __future__ import annotations

import numpy as np

from mkmquad.core.kinematics import forward_kinematics
from mkmquad.core.motion import Motion
from mkmquad.core.vocabulary import FEET
from mkmquad.rigging import QuadrupedRig
from mkmquad.core.rotations import matrix_from_euler
from mkmquad.core.skeleton import Skeleton

#: per animal: body scale, fore and hind segment lengths (upper, lower, metacarpal/tarsal,
#: phalanges) as multiples of the dog's, and the trunk length multiple
ANIMALS = {
    "dog": dict(scale=1.0, fore=(1.0, 1.0, 1.0, 1.0), hind=(1.0, 1.0, 1.0, 1.0), trunk=1.0),
    "horse": dict(scale=2.6, fore=(0.8, 1.1, 1.6, 0.6), hind=(0.9, 1.0, 1.5, 0.6), trunk=1.1),
    "bear": dict(scale=1.9, fore=(1.0, 0.9, 0.6, 1.4), hind=(1.0, 0.85, 0.8, 1.4), trunk=1.2),
}


def _skeleton(animal: str, phalanx):
    """Rest hierarchy: list of (name, parent name, offset)."""
    a = ANIMALS[animal]
    s = a["scale"]
    t = a["trunk"]
    fu, fl, fm, fp = a["fore"]
    hu, hl, hm, hp = a["hind"]
    j = [("Hips", None, (0.0, 0.0, 0.0)),
         ("Spine", "Hips", (0.0, 0.02, 0.15 * t)),
         ("Spine1", "Spine", (0.0, 0.01, 0.20 * t)),
         ("Neck", "Spine1", (0.0, 0.08, 0.10)),
         ("Neck1", "Neck", (0.0, 0.07, 0.04)),
         ("Head", "Neck1", (0.0, 0.06, 0.03)),
         ("Head_end", "Head", (0.0, -0.02, 0.15)),
         ("LeftEar", "Head", (0.04, 0.06, -0.01)),
         ("RightEar", "Head", (-0.04, 0.06, -0.01)),
         ("Tail", "Hips", (0.0, 0.02, -0.08)),
         ("Tail1", "Tail", (0.0, -0.01, -0.12)),
         ("Tail1_end", "Tail1", (0.0, -0.03, -0.12))]
    for side, sx in (("Left", 1.0), ("Right", -1.0)):
        ph_f, ph_h = phalanx[0 if side == "Left" else 1], phalanx[2 if side == "Left" else 3]
        j += [(f"{side}Shoulder", "Spine1", (0.06 * sx, -0.03, 0.02)),
              (f"{side}Arm", f"{side}Shoulder", (0.02 * sx, -0.06, 0.0)),
              (f"{side}ForeArm", f"{side}Arm", (0.0, -0.16 * fu, -0.02 * fu)),
              (f"{side}Hand", f"{side}ForeArm", (0.0, -0.16 * fl, 0.01 * fl))]
        if ph_f:
            j += [(f"{side}Finger", f"{side}Hand", (0.0, -0.07 * fm, 0.01 * fm)),
                  (f"{side}Finger_end", f"{side}Finger", (0.0, -0.03 * fp, 0.03 * fp))]
        else:
            j += [(f"{side}Hand_end", f"{side}Hand", (0.0, -0.10 * fm, 0.04 * fm))]
        j += [(f"{side}UpLeg", "Hips", (0.07 * sx, -0.03, -0.02)),
              (f"{side}Leg", f"{side}UpLeg", (0.0, -0.18 * hu, 0.05 * hu)),
              (f"{side}Foot", f"{side}Leg", (0.0, -0.17 * hl, -0.06 * hl))]
        if ph_h:
            j += [(f"{side}Toe", f"{side}Foot", (0.0, -0.10 * hm, 0.02 * hm)),
                  (f"{side}Toe_end", f"{side}Toe", (0.0, -0.03 * hp, 0.03 * hp))]
        else:
            j += [(f"{side}Foot_end", f"{side}Foot", (0.0, -0.13 * hm, 0.05 * hm))]
    names = [n for n, _, _ in j]
    parents = [-1 if p is None else names.index(p) for _, p, _ in j]
    offsets = np.array([o for _, _, o in j], dtype=np.float64) * s
    # Stand the rest pose on the ground: the root at the hind legs' height.
    rest = np.zeros((len(j), 3))
    for k, p in enumerate(parents):
        rest[k] = offsets[k] + (rest[p] if p >= 0 else 0.0)
    offsets[0, 1] = -rest[:, 1].min()
    return Skeleton(tuple(names), np.array(parents), offsets)


def rig_for(skel: Skeleton) -> QuadrupedRig:
    """The hand-made role map of :func:`quadruped`'s skeleton."""
    legs = {}
    for foot, side in zip(FEET, ("Left", "Right", "Left", "Right")):
        if foot in ("LF", "RF"):
            roles = {"root": f"{side}Arm", "mid": f"{side}ForeArm", "distal": f"{side}Hand"}
            if f"{side}Finger" in skel:
                roles.update(phalanx=f"{side}Finger", extremity=f"{side}Finger_end")
            else:
                roles["extremity"] = f"{side}Hand_end"
        else:
            roles = {"root": f"{side}UpLeg", "mid": f"{side}Leg", "distal": f"{side}Foot"}
            if f"{side}Toe" in skel:
                roles.update(phalanx=f"{side}Toe", extremity=f"{side}Toe_end")
            else:
                roles["extremity"] = f"{side}Foot_end"
        legs[foot] = roles
    spine = {"pelvis": "Hips", "bust": "Spine1", "neck": "Neck", "head": "Head", "tail_tip": "Tail1_end"}
    return QuadrupedRig(spine=spine, legs=legs, names=skel.names, method="map")


def quadruped(animal: str = "dog", n_frames: int = 120, fps: float = 60.0, *, phalanx=(True, True, True, True),
              stride_hz: float = 1.5, speed: float = 1.0, turn: float = 0.3, tail_wag: float = 8.0):
    """A procedural trotting quadruped.

    Parameters
    ----------
    animal : {"dog", "horse", "bear"}
        Proportions (see ``ANIMALS``).
    n_frames, fps : int, float
    phalanx : 4 bools
        Which legs (``LF RF LH RH``) have a phalanx joint.
    stride_hz, speed, turn : float
        Stride frequency (Hz), forward speed (body scales per second), heading change
        (radians per second).
    tail_wag : float
        Side-to-side amplitude (degrees) of each tail joint.

    Returns
    -------
    motion : Motion
        With local rotations and translations (like a BVH file read by mkmquad).
    rig : QuadrupedRig
    contact : ndarray of bool, shape (F, 4)
        The stance half of each leg's cycle (``LF RF LH RH``).
    """
    skel = _skeleton(animal, phalanx)
    s = ANIMALS[animal]["scale"]
    n, J = n_frames, skel.n_joints
    t = np.arange(n) / fps
    w = 2 * np.pi * stride_hz
    ang = np.zeros((n, J, 3))  # intrinsic XYZ degrees
    # Trot: diagonal pairs in phase (LF with RH, RF with LH).
    phase = {"LF": 0.0, "RH": 0.0, "RF": np.pi, "LH": np.pi}
    sides = {"LF": "Left", "RF": "Right", "LH": "Left", "RH": "Right"}
    for foot in FEET:
        ph = w * t + phase[foot]
        side = sides[foot]
        if foot in ("LF", "RF"):
            chain = [f"{side}Arm", f"{side}ForeArm", f"{side}Hand"] + ([f"{side}Finger"] if f"{side}Finger" in skel else [])
            flex = [(25.0, 0.0), (-20.0, -25.0), (15.0, 20.0), (-10.0, 20.0)]
        else:
            chain = [f"{side}UpLeg", f"{side}Leg", f"{side}Foot"] + ([f"{side}Toe"] if f"{side}Toe" in skel else [])
            flex = [(-25.0, 0.0), (20.0, 25.0), (-20.0, -20.0), (10.0, -15.0)]
        sx = 1.0 if side == "Left" else -1.0
        for k, name in enumerate(chain):
            j = skel.index(name)
            amp, bias = flex[k]
            ang[:, j, 0] = bias + amp * np.sin(ph - 0.4 * k)
            # Small twist and abduction so the joints of a leg are not coplanar.
            ang[:, j, 1] = 6.0 * np.sin(ph + 0.7 * k + 0.3) * sx
            ang[:, j, 2] = sx * (4.0 + 5.0 * np.cos(ph + 0.5 * k))
        if foot in ("LF", "RF"):
            # The scapula swings with its leg: the bust -> shoulder link is not rigid.
            ang[:, skel.index(f"{side}Shoulder"), 0] = 6.0 * np.sin(ph)
    for name, amp in (("Spine", (3.0, 4.0, 2.0)), ("Spine1", (2.0, 3.0, 2.0)), ("Neck", (8.0, 5.0, 2.0)),
                      ("Neck1", (6.0, 4.0, 3.0)), ("Head", (10.0, 8.0, 4.0)), ("Tail", (4.0, tail_wag, 2.0)),
                      ("Tail1", (5.0, 1.2 * tail_wag, 2.0))):
        j = skel.index(name)
        for c in range(3):
            ang[:, j, c] = amp[c] * np.sin(2 * w * t * (0.5 + 0.25 * c) + j)
    # Root: heading turns slowly, small pitch/roll at twice the stride rate.
    heading = turn * t
    root_rot = matrix_from_euler(np.stack([np.degrees(heading), 3.0 * np.sin(2 * w * t), 2.0 * np.sin(w * t)], axis=-1), "YXZ")
    rot = matrix_from_euler(ang, "XYZ")
    rot[:, 0] = root_rot
    trans = np.broadcast_to(skel.offsets, (n, J, 3)).copy()
    # The path integrates the heading, so the trajectory curves (exact for a constant turn).
    if turn:
        path = np.stack([(1 - np.cos(heading)) / turn, np.zeros(n), np.sin(heading) / turn], axis=-1) * speed * s
    else:
        path = np.stack([np.zeros(n), np.zeros(n), speed * s * t], axis=-1)
    trans[:, 0] = path + np.array([0.0, skel.offsets[0, 1], 0.0]) + np.array([0.0, 0.015 * s, 0.0]) * np.sin(2 * w * t)[:, None]
    pos, _ = forward_kinematics(skel.parents, trans, rot)
    contact = np.stack([np.sin(w * t + phase[f]) < 0 for f in FEET], axis=1)
    md = {"source": "", "format": "procedural", "source_units": "m", "source_up": "y"}
    motion = Motion(skel, float(fps), pos, rot, trans, md, ())
    return motion, rig_for(skel), contact


def as_tracks(motion: Motion, noise: float = 0.0, seed: int = 0, decimals: int | None = None) -> Motion:
    """The same motion as joint tracks (flat skeleton, positions only), optionally noisy.

    ``noise`` is the standard deviation (metres) of isotropic Gaussian noise added to every
    position (seeded), ``decimals`` rounds positions like a text export would.
    """
    pos = motion.positions.copy()
    if noise:
        pos = pos + np.random.default_rng(seed).normal(0.0, noise, pos.shape)
    if decimals is not None:
        pos = np.round(pos, decimals)
    md = dict(motion.metadata, format="tracks")
    return Motion(Skeleton.flat(motion.names), motion.fps, pos, None, None, md, ())


def supports_for(motion: Motion, contact) -> "object":
    """SupportPhases from a contact mask, ground at the lowest extremity height."""
    from mkmquad.core.contact import SupportPhases
    return SupportPhases(np.asarray(contact, bool), motion.fps, 0.0, {"height": 0.0, "speed": 0.0, "auto": False})
