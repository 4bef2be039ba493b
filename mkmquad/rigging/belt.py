"""The ground's motion under a clip, frame by frame, from the legs that stand on it.

A clip may have the ground still and the body travelling (a capture), the body in place
and the ground moving back under it at a constant velocity (game cycles, treadmills), or
the root pinned at every frame (the pelvis' horizontal position subtracted frame by frame:
the ground then moves at minus the pelvis' velocity, which changes within every stride).
The mapping's motion evidence (``nubs.leaf_evidence``: a nub that moves while its parent
stays) must be the same in all three, so it is read in the ground's frame.

The ground's step at each frame ``t -> t + 1`` is the step of the joint, among those that
may stand on it, that moves furthest backwards along the body's forward axis (leg tops,
fore minus hind, at that frame).  While the body progresses nothing moves backwards over
the ground, so a paw that stands on it is the most backward joint relative to the body,
even when it stands alone (a gallop's single supports).  The estimate depends on the
joints' steps relative to each other only: adding any translation ``T(t)`` to every joint
adds exactly ``T(t + 1) - T(t)`` to it, so the steps read in the ground's frame do not
change.  Which reading of the ground holds (still, a constant belt, or frame by frame) is
decided by the feet (``tree._Ctx.read_ground``).
"""

from __future__ import annotations

import numpy as np

#: joints of each leg that may stand on the ground: the lowest three of its chain
#: (a digitigrade's phalanx joint and digits, a nub; an ungulate's fetlock and hoof)
STANCE_JOINTS = 3
#: fraction of frames taken as a joint's stillest
STILL_FRACTION = 0.3


def ground_steps(positions, legs, forward):
    """The ground's step at each frame, as the clip's frame sees it (module docstring).

    Parameters
    ----------
    positions : ndarray, shape (F, J, 3)
        Joint positions (metres, Y up), frames in order.
    legs : sequence of sequences of int
        Per leg, the joints that may touch the ground.
    forward : ndarray, shape (F, 3)
        The body's forward axis at each frame (unit, horizontal).

    Returns
    -------
    ndarray, shape (F - 1, 3)
        Metres per frame, (x, y, z); NaN steps never win, a step left undefined is 0.
    """
    p = np.asarray(positions, dtype=np.float64)
    n = p.shape[0]
    joints = [j for leg in legs for j in leg]
    if n < 2 or not joints:
        return np.zeros((max(n - 1, 0), 3))
    step = np.diff(p[:, joints], axis=0)                                       # (F-1, K, 3)
    ahead = np.einsum("tkc,tc->tk", step, np.asarray(forward, dtype=np.float64)[:-1])
    ahead = np.where(np.isfinite(ahead), ahead, np.inf)
    g = step[np.arange(n - 1), np.argmin(ahead, axis=1)]
    return np.where(np.isfinite(g), g, 0.0)


def forward_axis(positions, fore, hind):
    """The body's forward axis at each frame: the mean of the ``fore`` joints minus that of
    the ``hind`` joints, horizontal, unit; ``(F, 3)`` (a zero vector where they coincide)."""
    p = np.asarray(positions, dtype=np.float64)
    v = (np.mean(p[:, list(fore)], axis=1) - np.mean(p[:, list(hind)], axis=1)) * [1.0, 0.0, 1.0]
    return v / np.maximum(np.linalg.norm(v, axis=1, keepdims=True), 1e-300)


def stillest(height, step):
    """Frames where a joint supports: the stillest 30 % of those in the lower half of its
    height range (indices into ``step``)."""
    low = np.flatnonzero(height <= np.median(height))
    if not len(low):
        low = np.arange(len(step))
    k = max(1, int(STILL_FRACTION * len(step)))
    return low[np.argsort(step[low], kind="stable")[:k]]


def stance_candidates(chains):
    """The joints of each leg chain (top -> leaf) that may touch the ground."""
    return [list(c[-STANCE_JOINTS:]) for c in chains]
