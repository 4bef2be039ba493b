"""S4D files keep the role keys they were written with: the placement datasets say
``LF/wrist`` for the leg role the library calls ``distal`` (docs/s4d.md, section 5), written
and read back through one table in ``normalized/s4d.py``."""

from __future__ import annotations

from dataclasses import replace

import h5py
import numpy as np

from mkmquad.core.kinematics import forward_kinematics
from mkmquad.core.motion import Motion
from mkmquad.core.skeleton import Skeleton
from mkmquad.normalized import s4d
from mkmquad.normalized.encode import encode
from tests.normalized.quadruped import quadruped, supports_for


def _with_a_joint_below_the_hand(motion):
    """The motion with ``LeftHandProp`` rigid below ``LeftHand`` (an unmapped joint)."""
    sk = motion.skeleton
    hand = sk.index("LeftHand")
    skel = Skeleton(sk.names + ("LeftHandProp",), np.append(sk.parents, hand),
                    np.vstack([sk.offsets, [0.02, -0.01, 0.03]]))
    n = motion.n_frames
    local_r = np.concatenate([motion.local_rotations, np.broadcast_to(np.eye(3), (n, 1, 3, 3))], axis=1)
    local_t = np.concatenate([motion.local_translations, np.broadcast_to(skel.offsets[-1], (n, 1, 3))], axis=1)
    pos, _ = forward_kinematics(skel.parents, local_t, local_r, world_rotations=False)
    return Motion(skel, motion.fps, pos, local_r, local_t, dict(motion.metadata), ())


def test_a_distal_anchor_is_written_as_wrist_and_read_as_distal(tmp_path):
    motion, rig, contact = quadruped("dog", n_frames=60)
    motion = _with_a_joint_below_the_hand(motion)
    rig = replace(rig, names=motion.skeleton.names)
    nm = encode(motion, rig, supports_for(motion, contact))
    k = nm.morphology.placement.joints.index("LeftHandProp")
    assert nm.morphology.placement.anchor[k] == "LF/distal"
    path = tmp_path / "prop.s4d"
    s4d.write(path, nm)
    with h5py.File(path, "r") as f:
        stored = [x.decode() for x in f["morphology/placement/anchor"][()]]
        legs = [x.decode() for x in f["morphology/roles/legs"][()]]
    assert stored[k] == "LF/wrist" and "LF/distal" not in stored
    assert legs[:5] == [rig.legs["LF"][r] for r in ("root", "mid", "distal", "phalanx", "extremity")]
    back = s4d.read(path)
    assert back.morphology.placement.anchor == nm.morphology.placement.anchor
    assert back.morphology.roles == nm.morphology.roles
