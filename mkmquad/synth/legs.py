"""Analytic leg solver: sphere-sphere intersections in the leg plane (no IK iterations).

The middle joint of a two-segment chain (elbow between shoulder and wrist, knee between hip
and ankle) is where the sphere of radius ``l1`` about the root meets the sphere of radius
``l2`` about the lower joint, in the leg's plane -- MKM's formula (docs/method.md §3.4)::

    d = |root -> low|,   z = (l1**2 - l2**2 + d**2) / (2 d),   y = sqrt(l1**2 - z**2)

``z`` along root -> low, ``y`` perpendicular in the plane, on the side given by a hint
direction: backwards for a fore elbow, forwards for a hind knee (stifle).  The distal
chain (wrist/ankle, phalanx joint, extremity) is laid out from the extremity upwards by the
elevation of each segment above the ground.
"""

from __future__ import annotations

import numpy as np

from mkmquad.core.vocabulary import UP
from mkmquad.core.geometry import norm, place
from mkmquad.errors import ValidationError



def sphere_intersection(a, b, ra, rb, hint):
    """Point where sphere (a, ra) meets sphere (b, rb), on the ``hint`` side of the line a-b.

    Parameters
    ----------
    a, b : ndarray, shape (N, 3)
        Centres (e.g. shoulder and wrist).
    ra, rb : float
        Radii (e.g. humerus and radius lengths).
    hint : ndarray, shape (N, 3) or (3,)
        A direction not parallel to ``b - a``; the result lies in the plane spanned by
        ``b - a`` and ``hint``, on hint's side.

    Returns
    -------
    point : ndarray, shape (N, 3)
    reach : ndarray, shape (N,)
        ``|b - a| / (ra + rb)``: 1 is a straight chain.

    Raises
    ------
    ValidationError
        When ``|b - a|`` is outside ``[|ra - rb|, ra + rb]`` (not reachable) for some row.
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    ab = b - a
    d = np.linalg.norm(ab, axis=-1)
    reach = d / (ra + rb)
    bad = (d > ra + rb + 1e-12) | (d < abs(ra - rb) - 1e-12) | (d < 1e-12)
    if np.any(bad):
        i = int(np.flatnonzero(bad)[0])
        raise ValidationError(f"leg not reachable: distance {d[i]:.4f} m outside "
                              f"[{abs(ra - rb):.4f}, {ra + rb:.4f}] at row {i}")
    h = np.broadcast_to(np.asarray(hint, dtype=np.float64), ab.shape)
    # the plane through a-b containing hint: its normal is ab x hint
    normal = np.cross(ab, h)
    if np.any(norm(normal) < 1e-9 * d):
        raise ValidationError("leg solver: bending direction parallel to the leg")
    return place(a, ab, normal, ra, rb), reach


def elevation_direction(forward, angle_deg):
    """Unit vectors ``(N, 3)`` pointing up and *backwards* at ``angle`` above the ground.

    ``forward`` (N, 3) is horizontal and unit; 0 degrees points straight back, 90 up, more
    than 90 up and forwards.  A segment's upper end is ``lower + length * direction``.
    """
    t = np.radians(np.asarray(angle_deg, dtype=np.float64))
    return -np.cos(t)[:, None] * forward + np.sin(t)[:, None] * UP


def distal_chain(extremity, forward, lengths, angles):
    """Joints above the extremity: phalanx joint then wrist (or the wrist alone).

    Parameters
    ----------
    extremity : ndarray, shape (N, 3)
    forward : ndarray, shape (N, 3)
        Horizontal unit direction the toes point to (the foot's plane is vertical through it).
    lengths : sequence of float, (S,)
        Segment lengths from the extremity up: (phalanges, metapodial), or one length for a
        foot without a phalanx joint.
    angles : ndarray, shape (N, S)
        Elevation of each segment, degrees.

    Returns
    -------
    ndarray, shape (N, S, 3)
        ``[:, 0]`` the joint above the extremity, ``[:, -1]`` the wrist / ankle.
    """
    out = np.empty(extremity.shape[:1] + (len(lengths), 3))
    p = extremity
    for s, length in enumerate(lengths):
        p = p + length * elevation_direction(forward, angles[:, s])
        out[:, s] = p
    return out


def chord(lengths, angles_deg) -> tuple:
    """(length, elevation) of the straight line from the extremity to the wrist.

    For a foot built without its phalanx joint: the rigid foot segment of the stance posture.
    """
    t = np.radians(np.asarray(angles_deg, dtype=np.float64))
    x = -np.sum(np.asarray(lengths) * np.cos(t))
    y = np.sum(np.asarray(lengths) * np.sin(t))
    return float(np.hypot(x, y)), float(np.degrees(np.arctan2(y, -x)))


def max_root_height(l_upper, stance_length, lengths, angles_of_u, margin=0.97, samples=81):
    """Highest root (shoulder / hip) height keeping the whole stance within reach.

    Straight path, constant speed: over stance progress ``u`` the root moves
    ``stance_length`` forward while the distal chain (planted at the extremity) takes the
    elevations ``angles_of_u(u)``; the wrist is under the root at mid-stance.

    Parameters
    ----------
    l_upper : float
        humerus + radius (femur + tibia).
    stance_length : float
        Distance the body travels during one stance (m).
    lengths : sequence of float
        Distal lengths from the extremity up.
    angles_of_u : callable
        ``u (K,) -> elevations (K, S)``.
    margin : float
        Largest allowed |root - wrist| as a fraction of ``l_upper``.
    samples : int
        Stance progress values ``u`` the reach is checked at (evenly spaced over [0, 1]).

    Returns
    -------
    h_max : float
        Root height bound (m), or ``-inf`` when no height reaches.
    wrist_height : ndarray, shape (samples,)
        Wrist height over stance.
    """
    u = np.linspace(0.0, 1.0, samples)
    ang = np.radians(angles_of_u(u))
    ls = np.asarray(lengths, dtype=np.float64)
    back = np.sum(ls * np.cos(ang), axis=1)   # how far the wrist is behind the extremity
    up = np.sum(ls * np.sin(ang), axis=1)
    back_mid = np.sum(ls * np.cos(np.radians(angles_of_u(np.array([0.5])))), axis=1)[0]
    # Root minus wrist, horizontally: the root moves forward; the wrist sits back_mid behind
    # the footprint at mid-stance.
    dh = stance_length * (u - 0.5) + (back - back_mid)
    room = (margin * l_upper) ** 2 - dh ** 2
    if np.any(room <= 0):
        return -np.inf, up
    return float(np.min(up + np.sqrt(room))), up
