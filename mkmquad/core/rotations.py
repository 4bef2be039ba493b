"""Rotation helpers, broadcasting over any leading axes, built on scipy's Rotation.

Conventions (see docs/conventions.md):

* quaternions are **scalar-last** ``(x, y, z, w)`` -- scipy's order;
* matrices rotate column vectors: ``v_parent = R @ v_child``;
* Euler orders are written as BVH writes its channels, e.g. ``"ZXY"``, and mean
  **intrinsic** rotations applied in that order: ``R = Rz @ Rx @ Ry`` (scipy's upper-case
  sequences), angles in degrees unless stated.
"""

from __future__ import annotations

import numpy as np

def _scipy_rotation():
    # scipy.spatial costs ~0.25 s to import: load it only when a conversion needs it, so
    # commands that only read BVH (whose Euler path is plain numpy) start fast.
    from scipy.spatial.transform import Rotation
    return Rotation

from mkmquad.errors import ValidationError

EULER_ORDERS = ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX")


def check_order(order: str) -> str:
    """An intrinsic Euler order (``"ZXY"`` ...), as scipy spells it; anything else is refused.

    Lower case means *extrinsic* in scipy's convention, which mkmquad does not implement, so
    ``"zxy"`` is an error rather than silently read as intrinsic.  BVH channel orders are
    intrinsic: its readers and writers spell them in upper case.
    """
    text = str(order)
    if text.upper() not in EULER_ORDERS:
        raise ValidationError(f"rotation order: expected one of {', '.join(EULER_ORDERS)}, got {text!r}")
    if text not in EULER_ORDERS:
        raise ValidationError(f"rotation order {text!r}: lower case is extrinsic in scipy's convention; mkmquad "
                              f"reads intrinsic orders only (upper case: {text.upper()!r})")
    return text


def _flat(a, tail):
    a = np.asarray(a, dtype=np.float64)
    return a.reshape((-1,) + tail), a.shape[: a.ndim - len(tail)]


def matrix_from_euler(angles, order: str, degrees: bool = True) -> np.ndarray:
    """Rotation matrices from intrinsic Euler angles.

    Parameters
    ----------
    angles : array-like, shape (..., 3)
        Angles about the axes of ``order``, in that order.
    order : str
        One of ``EULER_ORDERS``, intrinsic.
    degrees : bool
        Angles in degrees (default) or radians.

    Returns
    -------
    ndarray, shape (..., 3, 3)
    """
    order = check_order(order)
    angles = np.asarray(angles, dtype=np.float64)
    if angles.ndim == 0 or angles.shape[-1] != 3:
        raise ValidationError("angles: expected shape (..., 3)", expected="(..., 3)", found=str(angles.shape))
    out = np.empty(angles.shape[:-1] + (3, 3))
    euler_entries(angles[..., 0], angles[..., 1], angles[..., 2], order, degrees,
                  out=[[out[..., i, j] for j in range(3)] for i in range(3)])
    return out


def cos_sin(angles, degrees: bool = True):
    """``(cos, sin)`` of angles through the half-angle tangent, ``t = tan(angle / 2)``.

    ``cos = (1 - t^2) / (1 + t^2)``, ``sin = 2 t / (1 + t^2)``: within one unit in the last
    place of 1 of ``np.cos`` / ``np.sin`` (absolute), and several times faster, because numpy's
    float64 ``tan`` is vectorized where ``cos`` and ``sin`` are not.  ``t`` never overflows: no
    double is an odd multiple of pi/2.
    """
    t = np.tan(np.multiply(angles, np.pi / 360.0 if degrees else 0.5))
    if not isinstance(t, np.ndarray) or t.ndim == 0:
        t = float(t)
        r = 1.0 / (1.0 + t * t)
        return (1.0 - t * t) * r, 2.0 * t * r
    t2 = t * t
    r = 1.0 / (1.0 + t2)
    c = np.subtract(1.0, t2, out=t2)
    c *= r
    t += t
    t *= r
    return c, t


def _axis_matrix(axis, c, s, ns):
    """Elementary rotation about ``axis`` as a 3x3 nested list; entries are 0.0, 1.0 or arrays."""
    if axis == "X":
        return [[1.0, 0.0, 0.0], [0.0, c, ns], [0.0, s, c]]
    if axis == "Y":
        return [[c, 0.0, s], [0.0, 1.0, 0.0], [ns, 0.0, c]]
    return [[c, ns, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]


def _is_const(x, value):
    return isinstance(x, float) and x == value


def _sparse_matmul(a, b, out=None):
    """3x3 product of nested lists whose entries are the floats 0.0 / 1.0 or arrays.

    Zero entries are skipped and ones not multiplied.  With ``out`` (3x3 nested writable
    arrays, or an array indexable as ``out[i][j]``) each entry is computed into it.
    """
    res = []
    for i in range(3):
        row = []
        for j in range(3):
            terms = []
            for k in range(3):
                x, y = a[i][k], b[k][j]
                if _is_const(x, 0.0) or _is_const(y, 0.0):
                    continue
                terms.append(y if _is_const(x, 1.0) else (x if _is_const(y, 1.0) else (x, y)))
            if out is None:
                acc = None
                for t in terms:
                    t = t[0] * t[1] if isinstance(t, tuple) else t
                    acc = t if acc is None else acc + t
                row.append(0.0 if acc is None else acc)
                continue
            o = out[i][j]
            if not terms:
                o[...] = 0.0
            elif isinstance(terms[0], tuple):
                np.multiply(terms[0][0], terms[0][1], out=o)
            else:
                o[...] = terms[0]
            for t in terms[1:]:
                o += t[0] * t[1] if isinstance(t, tuple) else t
            row.append(o)
        res.append(row)
    return res


def euler_entries(a, b, c, order: str, degrees: bool = True, out=None):
    """Entries ``m[i][j]`` of ``R = R_order[0](a) @ R_order[1](b) @ R_order[2](c)`` (intrinsic).

    ``a, b, c``: angles (arrays of one shape, or scalars), ``order`` one of
    :data:`EULER_ORDERS` (not checked).  Returns a 3x3 nested list of arrays (a float where an
    entry is constant), or writes them into ``out`` (``out[i][j]``: arrays of the angles'
    shape) and returns it.  Equal to scipy's ``Rotation.from_euler(order, ...).as_matrix()``
    to rounding (tests/core/test_rotations_fast.py), computed directly from cos/sin and
    skipping the zeros of the elementary rotations.
    """
    trig = []
    for ang in (a, b, c):
        cs, sn = cos_sin(ang, degrees)
        trig.append((cs, sn, -sn))
    return euler_entries_from_trig(trig, order, out)


def euler_entries_from_trig(trig, order: str, out=None):
    """:func:`euler_entries` from ``[(cos, sin, -sin)]`` of the three angles (floats allowed)."""
    mats = [_axis_matrix(axis, *t) for axis, t in zip(check_order(order), trig)]
    return _sparse_matmul(_sparse_matmul(mats[0], mats[1]), mats[2], out)


def euler_from_matrix(matrices, order: str, degrees: bool = True) -> np.ndarray:
    """Intrinsic Euler angles ``(..., 3)`` in ``order`` from matrices ``(..., 3, 3)``."""
    flat, lead = _flat(matrices, (3, 3))
    if flat.shape[0] == 0:
        return np.zeros(lead + (3,))
    import warnings
    with warnings.catch_warnings():
        # Gimbal lock is handled by scipy (third angle set to zero); the rotation is still exact.
        warnings.simplefilter("ignore", UserWarning)
        e = _scipy_rotation().from_matrix(flat).as_euler(check_order(order), degrees=degrees)
    return e.reshape(lead + (3,))


def quat_from_matrix(matrices) -> np.ndarray:
    """Unit quaternions ``(..., 4)``, scalar-last, from matrices ``(..., 3, 3)``."""
    flat, lead = _flat(matrices, (3, 3))
    if flat.shape[0] == 0:
        return np.zeros(lead + (4,))
    return _scipy_rotation().from_matrix(flat).as_quat().reshape(lead + (4,))


def matrix_from_quat(quats) -> np.ndarray:
    """Matrices ``(..., 3, 3)`` from quaternions ``(..., 4)`` scalar-last (normalized first)."""
    flat, lead = _flat(quats, (4,))
    if flat.shape[0] == 0:
        return np.zeros(lead + (3, 3))
    return _scipy_rotation().from_quat(flat).as_matrix().reshape(lead + (3, 3))


def quat_multiply(a, b) -> np.ndarray:
    """Hamilton product ``a * b`` of scalar-last quaternions, broadcasting."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    ax, ay, az, aw = np.moveaxis(a, -1, 0)
    bx, by, bz, bw = np.moveaxis(b, -1, 0)
    return np.stack([
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ], axis=-1)


def quat_apply(q, v) -> np.ndarray:
    """Rotate vectors ``v (..., 3)`` by quaternions ``q (..., 4)`` (scalar-last), broadcasting."""
    q = np.asarray(q, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    u, w = q[..., :3], q[..., 3:4]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def rotation_between(a, b) -> np.ndarray:
    """Smallest rotation matrices ``(..., 3, 3)`` turning directions ``a`` onto ``b``.

    Both ``(..., 3)``, any length (not zero).  Antiparallel pairs turn by pi about an axis
    perpendicular to ``a``.
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    a, b = np.broadcast_arrays(a, b)
    a = a / np.linalg.norm(a, axis=-1, keepdims=True)
    b = b / np.linalg.norm(b, axis=-1, keepdims=True)
    v = np.cross(a, b)
    c = np.sum(a * b, axis=-1)
    # Rodrigues in the form R = I + [v]x + [v]x^2 / (1 + c), stable except near c = -1.
    anti = c < -1.0 + 1e-12
    if np.any(anti):
        # Pick any axis perpendicular to a for the half turn.
        helper = np.where(np.abs(a[..., :1]) < 0.9, [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
        perp = np.cross(a, helper)
        perp /= np.linalg.norm(perp, axis=-1, keepdims=True)
        v = np.where(anti[..., None], perp, v)
    vx = skew(v)
    k = np.where(anti, 0.0, 1.0 / np.where(anti, 1.0, 1.0 + c))
    r = np.eye(3) + vx + (vx @ vx) * k[..., None, None]
    if np.any(anti):
        half = 2.0 * perp[..., :, None] * perp[..., None, :] - np.eye(3)
        r = np.where(anti[..., None, None], half, r)
    return r


def skew(v) -> np.ndarray:
    """Cross-product matrices ``(..., 3, 3)`` of vectors ``(..., 3)``."""
    v = np.asarray(v, dtype=np.float64)
    z = np.zeros(v.shape[:-1])
    x, y, w = v[..., 0], v[..., 1], v[..., 2]
    return np.stack([
        np.stack([z, -w, y], axis=-1),
        np.stack([w, z, -x], axis=-1),
        np.stack([-y, x, z], axis=-1),
    ], axis=-2)


def frame_from_two_vectors(primary, secondary, primary_axis: int = 0, secondary_axis: int = 1) -> np.ndarray:
    """Orthonormal frames ``(..., 3, 3)`` (columns = axes) from two directions.

    Column ``primary_axis`` is ``primary`` normalized; column ``secondary_axis`` is the part
    of ``secondary`` orthogonal to it; the third completes a right-handed frame.
    """
    p = np.asarray(primary, dtype=np.float64)
    s = np.asarray(secondary, dtype=np.float64)
    p, s = np.broadcast_arrays(p, s)
    e1 = p / np.linalg.norm(p, axis=-1, keepdims=True)
    s = s - np.sum(s * e1, axis=-1, keepdims=True) * e1
    e2 = s / np.linalg.norm(s, axis=-1, keepdims=True)
    e3 = np.cross(e1, e2)
    out = np.empty(e1.shape[:-1] + (3, 3))
    third = 3 - primary_axis - secondary_axis
    out[..., :, primary_axis] = e1
    out[..., :, secondary_axis] = e2
    # Right-handedness: axis order (primary, secondary, third) is cyclic or not.
    sign = 1.0 if (primary_axis, secondary_axis) in ((0, 1), (1, 2), (2, 0)) else -1.0
    out[..., :, third] = sign * e3
    return out
