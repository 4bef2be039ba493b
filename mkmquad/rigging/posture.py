"""Is a mapped skeleton a quadruped at all?  Upright bodies (humans) are told apart.

A human skeleton maps as a quadruped (the arms as fore legs) because its names and chains
look like one.  What tells it apart is the posture, measured in the frame the hind legs
give (so a wrong up-axis guess does not matter):

* the *down* direction is the mean direction hip -> hind extremity (median over frames):
  legs hang;
* the *spine angle* is the angle between pelvis -> bust and up (minus down), median over
  frames: about 90 degrees for a quadruped, near 0 for a standing human;
* the *fore clearance* is the lowest height, over the whole clip, of the fore extremities
  above the hind feet's floor (the lowest hind extremity of each frame along down), over
  the hind leg length: a fore foot that bears weight comes down to the floor (near 0), a
  human hand never does (about 0.9).

Upright (spine angle below ``UPRIGHT_DEG``) with fore limbs that never come within
``FORE_CLEARANCE`` hind leg lengths of the floor: a biped.  Analysis commands then refuse the
automatic mapping ("looks like a biped: ...; give --map to force"); a role map given with
``--map`` is used as it is.
"""

from __future__ import annotations

import numpy as np

UPRIGHT_DEG = 45.0        #: spine closer than this to the legs' vertical: upright
FORE_CLEARANCE = 0.25     #: fore extremities never lower than this x hind leg length: no weight


def _unit(v):
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 0, n, 1.0)


def posture(motion, rig) -> dict:
    """``{"biped", "spine_angle_deg", "fore_clearance", "rule"}`` (JSON-able) of a mapped motion."""
    p = motion.positions
    if p.shape[0] == 0:
        return {"biped": False, "spine_angle_deg": None, "fore_clearance": None}
    idx = lambda n: motion.skeleton.index(n)  # noqa: E731
    hips = [idx(rig.legs[f]["root"]) for f in ("LH", "RH")]
    feet = [idx(rig.legs[f]["extremity"]) for f in ("LH", "RH")]
    fore = [idx(rig.legs[f]["extremity"]) for f in ("LF", "RF")]
    legs = p[:, feet] - p[:, hips]                                   # (F, 2, 3)
    down = _unit(np.median(_unit(legs.mean(axis=1)), axis=0))
    up = -down
    spine = _unit(p[:, idx(rig.spine["bust"])] - p[:, idx(rig.spine["pelvis"])])
    angle = float(np.degrees(np.arccos(np.clip(np.median(spine @ up), -1.0, 1.0))))
    leg_len = float(np.median(np.linalg.norm(legs, axis=-1)))
    floor = (p[:, feet] @ up).min(axis=1)                              # (F,)
    clearance = float(((p[:, fore] @ up) - floor[:, None]).min() / leg_len) if leg_len > 0 else 0.0
    biped = angle < UPRIGHT_DEG and clearance > FORE_CLEARANCE
    return {"biped": bool(biped), "spine_angle_deg": angle, "fore_clearance": clearance,
            "rule": f"biped when the spine (pelvis -> bust) is within {UPRIGHT_DEG:g} degrees of the hind legs' "
                    f"vertical and the fore extremities never come within {FORE_CLEARANCE:g} hind leg lengths "
                    f"of the hind feet's floor"}


def describe(p: dict) -> str:
    """``looks like a biped: ...`` for a posture that is one."""
    return (f"looks like a biped: the spine is {p['spine_angle_deg']:.0f} degrees from vertical and the fore limbs "
            f"never bear weight (never lower than {p['fore_clearance']:.2f} leg lengths above the floor)")
