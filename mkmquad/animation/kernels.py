"""Compiled per-animal kernels of :meth:`mkmquad.animation.herd.Herd.step` (numba).

Why compiled: a step is a few thousand small operations per animal (31 joints, four legs,
one terrain pass).  Written as numpy over the animals, each of them is a pass over an
``(A, ...)`` temporary, so 10,000 animals cost about nine times the 16.7 ms of a 60 Hz
frame in memory traffic, and one animal a few hundred numpy calls of ~1-2 µs each.  One
loop over the animals, compiled, keeps every intermediate of an animal in registers or a
small scratch buffer and does the same arithmetic once (bench/runtime.py).

The arithmetic is the numpy pipeline's, animal by animal: the same formulas in the same
order of operations where that matters (the leg solver is
:func:`mkmquad.normalized.decode.fit_triangle` and :func:`mkmquad.core.geometry.place`
written for one leg; ``tests/runtime/test_kernels.py`` checks them against those on random
legs).  Everything is float64 (the clip tables are stored float32 and widened on read).
``cache=True`` keeps the compiled code next to this module: the first run on a machine
compiles (about a minute, the helpers being inlined), later ones load it.

Only the runtime imports this module (it imports numba): other commands start without it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numba.core import cgutils
from numba.extending import intrinsic

_JIT = dict(cache=True, nogil=True, error_model="numpy")
#: helpers are inlined into the two entry points (numba IR inlining): a call per helper per
#: animal otherwise costs argument passing and reference counting of every array it takes
#: (a third of a step at 10,000 animals), and inlined, the compiler optimizes across them
_INL = dict(_JIT, inline="always")

#: ground kinds of :func:`ground_params`
FLAT, SLOPE, STEPS, HEIGHTMAP = 0, 1, 2, 3
#: ``JOINT_PARTS.index("LF")``: parts before it are the body's, from it the legs'
FIRST_LEG_PART = 5


def _borrowed(context, builder, ty, value):
    """The array ``value`` of type ``ty`` without its reference count (a null meminfo)."""
    src = context.make_array(ty)(context, builder, value=value)
    dst = context.make_array(ty)(context, builder)
    for name in ("nitems", "itemsize", "data", "shape", "strides"):
        setattr(dst, name, getattr(src, name))
    dst.meminfo = cgutils.get_null_value(dst.meminfo.type)
    dst.parent = cgutils.get_null_value(dst.parent.type)
    return dst._getvalue()


@intrinsic
def _borrow_all(typingctx, tup):
    """The tuple ``tup`` with every array in it borrowed (a null meminfo; other items
    unchanged): for arrays the caller keeps alive for the whole call (``pose_group``'s and
    ``advance``'s arguments, and the scratch ``_keep`` keeps).  Numba increfs and decrefs an
    array at every inlined helper taking it, atomically; with a null meminfo those are a
    test and a return (they were about a fifth of a step).  This reads numba's array data
    model (its ``meminfo`` field): pyproject admits the numba versions it was tested with."""
    from numba.core import types

    def codegen(context, builder, signature, args):
        out = [_borrowed(context, builder, ty, builder.extract_value(args[0], i))
               if isinstance(ty, types.Array) else builder.extract_value(args[0], i)
               for i, ty in enumerate(tup.types)]
        return context.make_tuple(builder, tup, out)
    return tup(tup), codegen


@njit(**_INL)
def _scratch(J, K, M):
    """``pose_group``'s per-animal scratch arrays (two tuples)."""
    return ((np.empty((J, 3)), np.empty((J, 3)), np.empty((J, 3)), np.empty((4, K)), np.empty((4, K)),
             np.empty((4, 3)), np.empty((4, 3, 3)), np.empty((4, 3)), np.empty((2, 3)), np.empty((2, 3)),
             np.empty(2)),
            (np.zeros(M, dtype=np.int64), np.zeros(M), np.empty(4), np.empty(4), np.empty(4, dtype=np.bool_),
             np.empty(4), np.empty(M), np.empty(M, dtype=np.bool_), np.empty(M, dtype=np.int64), np.empty(M)))


@njit(cache=True, nogil=True)
def _keep(arrays):
    """Nothing: a call numba cannot drop, so the arrays behind borrowed scratch live until
    it (numba frees a variable after its last use)."""
    return None


def ground_params(ground):
    """``(kind, params (6,), padded grid (H+1, W+1))`` of a ground of
    :mod:`mkmquad.animation.ground` for :func:`ground_height`."""
    from mkmquad.animation import ground as G

    par = np.zeros(6)
    grid = np.zeros((1, 1))
    if isinstance(ground, G.HeightmapGround):
        h, w = ground.grid.shape
        par[:5] = ground.origin[0], ground.origin[1], ground.spacing, h, w
        return HEIGHTMAP, par, np.ascontiguousarray(ground._pad)
    if isinstance(ground, G.SlopeGround):
        par[0] = ground.tan
        return SLOPE, par, grid
    if isinstance(ground, G.StepsGround):
        par[:2] = ground.rise, ground.every
        return STEPS, par, grid
    if isinstance(ground, G.FlatGround):
        par[0] = ground.level
        return FLAT, par, grid
    raise TypeError(f"ground: expected a ground of mkmquad.animation.ground, got {type(ground).__name__}")


@njit(**_INL)
def ground_height(kind, par, grid, x, z):
    """The height of :mod:`mkmquad.animation.ground`'s grounds at ``(x, z)`` (same formulas)."""
    return _ground_at(kind, (par[0], par[1], par[2], par[3], par[4]), grid, x, z)


@njit(**_INL)
def _ground_at(kind, gp, grid, x, z):
    """:func:`ground_height` with the params as a tuple ``gp`` (NaN off a heightmap's
    defined points: non-finite ``x`` or ``z``)."""
    if kind != HEIGHTMAP:
        return _analytic(kind, gp, z)
    if math.isfinite(x) and math.isfinite(z):
        return _bilinear(grid, gp, x, z)
    return math.nan


@njit(**_INL)
def _analytic(kind, gp, z):
    """:func:`ground_height` of the flat, slope and steps grounds (``gp``: its params, a tuple)."""
    if kind == SLOPE:
        return gp[0] * z
    if kind == STEPS:
        return gp[0] * math.floor(z / gp[1])
    return gp[0]


@njit(**_INL)
def _bilinear(grid, gp, x, z):
    """:func:`ground_height` of a heightmap at finite ``(x, z)``.  Straight-line code, so the
    reference count of ``grid`` inlined here is pruned (in a branchy helper it is not)."""
    h, w = gp[3], gp[4]
    gx = min(max((x - gp[0]) / gp[2], 0.0), w - 1.0)
    gz = min(max((z - gp[1]) / gp[2], 0.0), h - 1.0)
    k0, i0 = int(gx), int(gz)
    tx, tz = gx - k0, gz - i0
    top = grid[i0, k0] + (grid[i0, k0 + 1] - grid[i0, k0]) * tx
    bottom = grid[i0 + 1, k0] + (grid[i0 + 1, k0 + 1] - grid[i0 + 1, k0]) * tx
    return top + (bottom - top) * tz


# --------------------------------------------------------------------------- leg solver

@njit(**_INL)
def fit_triangle1(a, b, limb, amin, amax, bmin, bmax):
    """:func:`mkmquad.normalized.decode.fit_triangle` for one leg: ``(a, b, reached)``."""
    a = min(max(a, amin), amax)
    b = min(max(b, bmin), bmax)
    if limb > a + b:
        lam = limb / (a + b)
        a2 = min(a * lam, amax)
        b2 = limb - a2
        if b2 > bmax:
            b2 = bmax
            a2 = min(limb - bmax, amax)
        a, b = a2, b2
    if abs(a - b) > limb:
        if a > b:
            a = min(max(b + limb, amin), amax)
        else:
            b = min(max(a + limb, bmin), bmax)
    return a, b, limb <= a + b + 1e-12 * max(limb, 1.0)


@njit(**_INL)
def place1(out, o0, o1, o2, t0, t1, t2, n0, n1, n2, a, b):
    """:func:`mkmquad.core.geometry.place` for one apex, written into ``out (3,)``: the
    intersection of spheres ``(o, a)``, ``(o + t, b)`` and the half-plane of normal ``n``."""
    out[0], out[1], out[2] = _apex(o0, o1, o2, t0, t1, t2, n0, n1, n2, a, b)


@njit(**_INL)
def _apex(o0, o1, o2, t0, t1, t2, n0, n1, n2, a, b):
    """:func:`place1` returning the apex ``(x, y, z)``: no array argument, so no reference
    count per call (an output array inlined into branchy code keeps two atomic operations
    per call that numba's pruning cannot remove)."""
    d = math.sqrt(t0 * t0 + t1 * t1 + t2 * t2)
    if d > 0:
        inv = 1.0 / d
        u0, u1, u2 = t0 * inv, t1 * inv, t2 * inv
    else:
        u0, u1, u2 = 0.0, -1.0, 0.0
    v0, v1, v2 = n1 * u2 - n2 * u1, n2 * u0 - n0 * u2, n0 * u1 - n1 * u0
    vn = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    if vn > 1e-9:
        inv = 1.0 / vn
        v0, v1, v2 = v0 * inv, v1 * inv, v2 * inv
    else:
        # the plane contains the segment (only off the source morphology): any perpendicular
        if abs(u0) < 0.9:
            h0, h1, h2 = 1.0, 0.0, 0.0
        else:
            h0, h1, h2 = 0.0, 0.0, 1.0
        c0, c1, c2 = u1 * h2 - u2 * h1, u2 * h0 - u0 * h2, u0 * h1 - u1 * h0
        v0, v1, v2 = c1 * u2 - c2 * u1, c2 * u0 - c0 * u2, c0 * u1 - c1 * u0
        vn = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
        v0, v1, v2 = v0 / vn, v1 / vn, v2 / vn
    z = (a * a - b * b + d * d) / (2.0 * d) if d > 0 else 0.0
    y = math.sqrt(max((a - z) * (a + z), 0.0))
    return o0 + z * u0 + y * v0, o1 + z * u1 + y * v1, o2 + z * u2 + y * v2


# --------------------------------------------------------------------------- sampling

@njit(**_INL)
def _row(n, b0, frame):
    """Table row of ``frame`` of a clip of ``n`` rows from row ``b0`` and the weight of the
    next row (clamped)."""
    f = min(max(frame, 0.0), n - 1.0)
    i0 = min(int(f), n - 2)
    return b0 + i0, f - i0


@njit(**_INL)
def _sample_body(X, pos, row, w, J):
    for j in range(J):
        for d in range(3):
            p0 = np.float64(pos[row, j, d])
            X[j, d] = p0 + (np.float64(pos[row + 1, j, d]) - p0) * w


@njit(**_INL)
def _blend_transition(X, XB, B, pos, bl, parents, joints, row_a, w_a, row_b, w_b, wt):
    """The body blended A -> B in bone space (bone lengths blended too: never stretched)."""
    J = joints.size
    _sample_body(XB, pos, row_b, w_b, J)
    for q in range(J):
        j = joints[q]
        p = parents[j]
        la = np.float64(bl[row_a, j]) + (np.float64(bl[row_a + 1, j]) - np.float64(bl[row_a, j])) * w_a
        lb = np.float64(bl[row_b, j]) + (np.float64(bl[row_b + 1, j]) - np.float64(bl[row_b, j])) * w_b
        ell = (1.0 - wt) * la + wt * lb
        nb = 0.0
        for d in range(3):
            ba = X[j, d] - (X[p, d] if p >= 0 else 0.0)
            bb = XB[j, d] - (XB[p, d] if p >= 0 else 0.0)
            B[j, d] = (1.0 - wt) * ba + wt * bb
            nb += B[j, d] * B[j, d]
        nb = math.sqrt(nb)
        if p >= 0 and nb > 0:
            for d in range(3):
                B[j, d] = B[j, d] / nb * ell
    for q in range(J):
        j = joints[q]
        p = parents[j]
        for d in range(3):
            X[j, d] = B[j, d] + (X[p, d] if p >= 0 else 0.0)


@njit(**_INL)
def _blend_layers(X, B, pos, bl, legtab, legq, parents, joints, part, closure, wts, a, rows, ws, nl):
    """Φ-weighted layers: body bones of the parts a layer touches (and the joints below them)
    rebuilt from the weighted bones and lengths; the legs' quantities weighted alike.
    ``wts[a] (1 + L, P)``: locomotion then layer weights; ``rows, ws (L,)``: layer table rows;
    ``closure (J,)``: bit ``p`` set where body part ``p`` is on the joint's path from the root."""
    touched = 0
    for pt in range(FIRST_LEG_PART):
        for l in range(nl):
            if wts[a, 1 + l, pt] > 0:
                touched |= 1 << pt
    if touched:
        for q in range(joints.size):
            j = joints[q]
            if not (closure[j] & touched):
                continue
            p = parents[j]
            pt = part[j]
            w0 = wts[a, 0, pt]
            ln = 0.0
            for d in range(3):
                bo = X[j, d] - (X[p, d] if p >= 0 else 0.0)
                ln += bo * bo
                B[j, d] = w0 * bo
            ell = w0 * math.sqrt(ln)
            for l in range(nl):
                wl = wts[a, 1 + l, pt]
                if wl == 0.0:
                    continue
                r, wr = rows[l], ws[l]
                for d in range(3):
                    s0 = np.float64(pos[r, j, d])
                    sj = s0 + (np.float64(pos[r + 1, j, d]) - s0) * wr
                    sp = 0.0
                    if p >= 0:
                        s0 = np.float64(pos[r, p, d])
                        sp = s0 + (np.float64(pos[r + 1, p, d]) - s0) * wr
                    B[j, d] += wl * (sj - sp)
                b0 = np.float64(bl[r, j])
                ell += wl * (b0 + (np.float64(bl[r + 1, j]) - b0) * wr)
            nb = math.sqrt(B[j, 0] ** 2 + B[j, 1] ** 2 + B[j, 2] ** 2)
            if p >= 0 and nb > 0:
                for d in range(3):
                    B[j, d] = B[j, d] / nb * ell
        for q in range(joints.size):        # parents first: each moved joint on its parent
            j = joints[q]
            if closure[j] & touched:
                p = parents[j]
                for d in range(3):
                    X[j, d] = B[j, d] + (X[p, d] if p >= 0 else 0.0)
    for i in range(4):
        pt = FIRST_LEG_PART + i
        lw = 0.0
        for l in range(nl):
            lw += wts[a, 1 + l, pt]
        if lw <= 0:
            continue
        w0 = wts[a, 0, pt]
        for k in range(legq.shape[1]):
            v = w0 * legq[i, k]
            for l in range(nl):
                wl = wts[a, 1 + l, pt]
                if wl > 0:
                    r, wr = rows[l], ws[l]
                    q0 = legtab[r, i, k]
                    v += wl * (q0 + (legtab[r + 1, i, k] - q0) * wr)
            legq[i, k] = v


@njit(**_INL)
def _sample_legs(legq, legtab, count, base, clip, frames, ph):
    """Reach, sub-chain lengths and plane normals ``(4, 14)`` of each leg at its own phase."""
    for i in range(4):
        r, w = _row(count[clip], base[clip], ph[i] * frames[clip])
        for k in range(legq.shape[1]):
            q0 = legtab[r, i, k]
            legq[i, k] = q0 + (legtab[r + 1, i, k] - q0) * w


# --------------------------------------------------------------------------- terrain

@njit(**_INL)
def _feet(tgt, E, stance, u, started, a, contact, fp, clear, lxz, ly, gkind, gp, grid):
    """Extremity targets: footprints dropped on the ground at touchdown and held; in swing
    the clip's path with the lift-off offset faded out, never below the ground."""
    for i in range(4):
        gE = _ground_at(gkind, gp, grid, E[i, 0], E[i, 2])
        prev = contact[a, i] if started else False
        st = stance[i]
        if st and not prev:
            fp[a, i, 0], fp[a, i, 1], fp[a, i, 2] = E[i, 0], gE + E[i, 1], E[i, 2]
            clear[a, i] = E[i, 1]
        if not started:
            lxz[a, i, 0], lxz[a, i, 1] = 0.0, 0.0
            ly[a, i] = gE
        if prev and not st:
            lxz[a, i, 0], lxz[a, i, 1] = fp[a, i, 0] - E[i, 0], fp[a, i, 2] - E[i, 2]
            ly[a, i] = fp[a, i, 1] - clear[a, i]
        contact[a, i] = st
        if st:
            tgt[i, 0], tgt[i, 1], tgt[i, 2] = fp[a, i, 0], fp[a, i, 1], fp[a, i, 2]
        else:
            uu = min(max(u[i], 0.0), 1.0)
            s = uu * uu * (3.0 - 2.0 * uu)
            x = E[i, 0] + (1.0 - s) * lxz[a, i, 0]
            z = E[i, 2] + (1.0 - s) * lxz[a, i, 1]
            g = _ground_at(gkind, gp, grid, x, z)
            tgt[i, 0], tgt[i, 1], tgt[i, 2] = x, max(E[i, 1] + (1.0 - s) * ly[a, i] + s * g, g), z


@njit(**_INL)
def _front_turn(c5, s5, q, v1, fl, ax0, ax2, hu0, hu2, S, F, reach, down):
    """Turn angle of the front about the pelvis: ``hBust = min(h1, h2, h5)`` in closed form.

    ``ang5 = asin(q) - atan2(v1, fl)`` turns the bust to h5 (``c5, s5``: its cosine and sine).  Each shoulder (``S (2,
    3)``, relative to the pelvis, before the turn) moves on a circle about the horizontal
    axis ``(ax0, 0, ax2) = hu x UP``; in the turn's plane (``hu``, ``UP``) it is at polar angle
    ``phi0 + a`` after a turn by ``a``, its footprint (``F (2, 3)``, relative to the pelvis) at
    ``psi``, and ``|S - E|² = r² + rho² + (a_s - a_e)² - 2 r rho cos(phi - psi)``: the foot is
    within ``reach`` where ``cos(phi - psi) >= kappa``.  Turning down from ``ang5``, a
    supporting foot out of reach comes within it at ``phi = psi + arccos(kappa)``; the turn is
    the smallest of those angles (and ``ang5``).  Where no turn reaches (``kappa > 1``) the
    front turns to the footprint's nearest approach and the foot stops at the leg's length.

    Returns ``(angle, True)`` when some foot asks for more than ``ang5``, else ``(nan,
    False)``.  The test ``cos(phi5 - psi) >= kappa`` is written with products (``cos(phi0 -
    psi)``, ``sin(phi0 - psi)`` from the vectors, ``c5``, ``s5``): the angles themselves are
    computed only for a foot out of reach.
    """
    best, more, ang5 = math.inf, False, math.nan
    for i in range(2):
        if not down[i]:
            continue                         # a foot in swing never asks for a turn
        s1, s2 = S[i, 0] * hu0 + S[i, 2] * hu2, S[i, 1]
        a_s = S[i, 0] * ax0 + S[i, 2] * ax2
        p1, p2 = F[i, 0] * hu0 + F[i, 2] * hu2, F[i, 1]
        a_e = F[i, 0] * ax0 + F[i, 2] * ax2
        r, rho = math.sqrt(s1 * s1 + s2 * s2), math.sqrt(p1 * p1 + p2 * p2)
        if not (r > 0 and rho > 0):
            continue                         # kappa = -inf: always within reach
        off = r * r + rho * rho + (a_s - a_e) ** 2
        kappa = (off - reach[i] * reach[i]) / (2.0 * r * rho)
        rr = r * rho
        cos_d = ((s1 * p1 + s2 * p2) * c5 - (s2 * p1 - s1 * p2) * s5) / rr      # cos(phi5 - psi)
        if cos_d >= kappa:
            continue
        if not more:
            ang5 = math.asin(q) - math.atan2(v1, fl)
        psi, beta = math.atan2(p2, p1), math.acos(min(max(kappa, -1.0), 1.0))
        phi5 = math.atan2(s2, s1) + ang5
        dec = (phi5 - (psi + beta)) % (2.0 * math.pi)
        best, more = min(best, ang5 - dec), True
    return (best if more else math.nan), more


@njit(**_INL)
def _girdles(W, a, J, nrm, tgt, E, stance, k, legs, totals, i_pelvis, i_bust, front, low, S, F, reach):
    """``hRoot = min(h3, h4, h6)`` lowers the whole body; ``hBust = min(h1, h2, h5)`` turns the
    front about the pelvis (:mod:`mkmquad.normalized.reach`'s rule, per animal).  In place on
    ``W[a]`` and the fore legs' normals; ``low[a] (2,)`` receives the bust's and pelvis's lowering."""
    f_fore = 0.5 * ((tgt[0, 1] - E[0, 1]) + (tgt[1, 1] - E[1, 1]))
    f_hind = 0.5 * ((tgt[2, 1] - E[2, 1]) + (tgt[3, 1] - E[3, 1]))
    h6 = W[a, i_pelvis, 1] + f_hind
    lowest = h6
    for i in range(2, 4):
        tot = totals[i] * k
        R = legs[i, 0]
        dx, dz = W[a, R, 0] - tgt[i, 0], W[a, R, 2] - tgt[i, 2]
        d2 = dx * dx + dz * dz
        if stance[i] and d2 < tot * tot:
            allowed = tgt[i, 1] + math.sqrt(max(tot * tot - d2, 0.0)) - (W[a, R, 1] - W[a, i_pelvis, 1])
            lowest = min(lowest, allowed)
    drop_p = max(h6 - lowest, 0.0)
    dy = f_hind - drop_p
    for j in range(J):
        W[a, j, 1] += dy
    p0, p1, p2 = W[a, i_pelvis, 0], W[a, i_pelvis, 1], W[a, i_pelvis, 2]
    h5 = W[a, i_bust, 1] - f_hind + drop_p + f_fore
    v0, v1, v2 = W[a, i_bust, 0] - p0, W[a, i_bust, 1] - p1, W[a, i_bust, 2] - p2
    length = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    fl = math.sqrt(v0 * v0 + v2 * v2)
    if fl > 0:
        hu0, hu2 = v0 / fl, v2 / fl
    else:
        hu0, hu2 = 0.0, 1.0
    ax0, ax2 = -hu2, hu0                     # hu x UP: horizontal, unit
    # ang5 = asin(q) - theta0 (theta0 = atan2(v1, fl), the back's elevation); its cosine and
    # sine from the vectors, the angle itself only where a foot asks for more
    q = min(max((h5 - p1) / (length if length > 0 else 1.0), -1.0), 1.0)
    ct, st0 = (fl / length, v1 / length) if length > 0 else (1.0, 0.0)
    cq = math.sqrt(1.0 - q * q)
    c5, s5 = cq * ct + q * st0, q * ct - cq * st0
    for i in range(2):
        R = legs[i, 0]
        reach[i] = totals[i] * k
        for d in range(3):
            S[i, d] = W[a, R, d] - W[a, i_pelvis, d]
            F[i, d] = tgt[i, d] - W[a, i_pelvis, d]
    ang, more = _front_turn(c5, s5, q, v1, fl, ax0, ax2, hu0, hu2, S, F, reach, stance)
    c, s = (math.cos(ang), math.sin(ang)) if more else (c5, s5)
    if s != 0.0:
        # Rodrigues about the horizontal axis (ax0, 0, ax2)
        C = 1.0 - c
        r00, r01, r02 = c + ax0 * ax0 * C, -ax2 * s, ax0 * ax2 * C
        r10, r11, r12 = ax2 * s, c, -ax0 * s
        r20, r21, r22 = ax2 * ax0 * C, ax0 * s, c + ax2 * ax2 * C
        for qq in range(front.size):
            j = front[qq]
            x, y, z = W[a, j, 0] - p0, W[a, j, 1] - p1, W[a, j, 2] - p2
            W[a, j, 0] = r00 * x + r01 * y + r02 * z + p0
            W[a, j, 1] = r10 * x + r11 * y + r12 * z + p1
            W[a, j, 2] = r20 * x + r21 * y + r22 * z + p2
        for i in range(2):
            for m in range(3):
                x, y, z = nrm[i, m, 0], nrm[i, m, 1], nrm[i, m, 2]
                nrm[i, m, 0] = r00 * x + r01 * y + r02 * z
                nrm[i, m, 1] = r10 * x + r11 * y + r12 * z
                nrm[i, m, 2] = r20 * x + r21 * y + r22 * z
    low[a, 0] = max(h5 - W[a, i_bust, 1], 0.0)
    low[a, 1] = drop_p


@njit(**_INL)
def _legs(W, an, nrm, tgt, legq, stance, k, legs, seg, bounds, has_ph, unreach):
    """Legs rebuilt analytically: decode's reach rule and sphere/sphere/plane solver."""
    for i in range(4):
        R = legs[i, 0]
        r0, r1, r2 = W[an, R, 0], W[an, R, 1], W[an, R, 2]
        l0, l1, l2 = tgt[i, 0] - r0, tgt[i, 1] - r1, tgt[i, 2] - r2
        limb = math.sqrt(l0 * l0 + l1 * l1 + l2 * l2)
        a, b, reached = fit_triangle1(legq[i, 3] * k, legq[i, 4] * k, limb, bounds[i, 0] * k, bounds[i, 1] * k,
                                      bounds[i, 2] * k, bounds[i, 3] * k)
        if reached:
            e0, e1, e2 = tgt[i, 0], tgt[i, 1], tgt[i, 2]
        else:
            if limb > 0:
                u0, u1, u2 = l0 / limb, l1 / limb, l2 / limb
            else:
                u0, u1, u2 = 0.0, -1.0, 0.0
            e0, e1, e2 = r0 + u0 * (a + b), r1 + u1 * (a + b), r2 + u2 * (a + b)
        unreach[an, i] = stance[i] and not reached
        w0, w1, w2 = _apex(r0, r1, r2, e0 - r0, e1 - r1, e2 - r2, nrm[i, 0, 0], nrm[i, 0, 1], nrm[i, 0, 2], a, b)
        m0, m1, m2 = _apex(r0, r1, r2, w0 - r0, w1 - r1, w2 - r2, nrm[i, 1, 0], nrm[i, 1, 1], nrm[i, 1, 2],
                           seg[i, 0] * k, seg[i, 1] * k)
        M = legs[i, 1]
        W[an, M, 0], W[an, M, 1], W[an, M, 2] = m0, m1, m2
        Wr = legs[i, 2]
        W[an, Wr, 0], W[an, Wr, 1], W[an, Wr, 2] = w0, w1, w2
        X = legs[i, 4]
        W[an, X, 0], W[an, X, 1], W[an, X, 2] = e0, e1, e2
        if has_ph[i]:
            h0, h1, h2 = _apex(w0, w1, w2, e0 - w0, e1 - w1, e2 - w2, nrm[i, 2, 0], nrm[i, 2, 1], nrm[i, 2, 2],
                               seg[i, 2] * k, seg[i, 3] * k)
            Ph = legs[i, 3]
            W[an, Ph, 0], W[an, Ph, 1], W[an, Ph, 2] = h0, h1, h2


# --------------------------------------------------------------------------- clocks

@njit(**_INL)
def eval_keys1(times, vals, t):
    """Piecewise-linear keys at ``t`` (constant outside): ``herd._eval_keys`` for one row."""
    K = times.size
    lo, hi = 0, K                    # c = number of keys at or before t (times non-decreasing)
    while lo < hi:
        mid = (lo + hi) // 2
        if times[mid] <= t:
            lo = mid + 1
        else:
            hi = mid
    i = min(max(lo - 1, 0), K - 2)
    t0, t1 = times[i], times[i + 1]
    u = min(max((t - t0) / (t1 - t0 if t1 > t0 else 1.0), 0.0), 1.0)
    return vals[i] + (vals[i + 1] - vals[i]) * u


@njit(**_INL)
def eval_keys_from(times, vals, a, t, cursor):
    """:func:`eval_keys1` on row ``a`` from a remembered interval: ``(value, cursor)``, ``cursor`` the
    number of keys at or before ``t`` (what :func:`eval_keys1`'s search finds).  The herd's
    time moves by a frame, so the count moves by 0 or 1 key: walking from the last one reads
    one or two cache lines of the animal's keys where the binary search reads ~log2 K, each a
    cache miss on 10,000 animals' schedules."""
    K = times.shape[1]
    c = min(max(cursor, 0), K)
    while c < K and times[a, c] <= t:
        c += 1
    while c > 0 and times[a, c - 1] > t:
        c -= 1
    i = min(max(c - 1, 0), K - 2)
    t0, t1 = times[a, i], times[a, i + 1]
    u = min(max((t - t0) / (t1 - t0 if t1 > t0 else 1.0), 0.0), 1.0)
    v0 = vals[a, i]
    return v0 + (vals[a, i + 1] - v0) * u, c


@njit(**_INL)
def _eval_keys4(times, vals, a, l, p, t):
    """:func:`eval_keys1` on ``times[a, l, p], vals[a, l, p]`` (a layer's priority keys, a
    few) indexed in place: a row view per animal costs two atomic reference counts."""
    K = times.shape[3]
    c = 0
    while c < K and times[a, l, p, c] <= t:
        c += 1
    i = min(max(c - 1, 0), K - 2)
    t0, t1 = times[a, l, p, i], times[a, l, p, i + 1]
    u = min(max((t - t0) / (t1 - t0 if t1 > t0 else 1.0), 0.0), 1.0)
    v0 = vals[a, l, p, i]
    return v0 + (vals[a, l, p, i + 1] - v0) * u


@njit(**_INL)
def _smoothstep(u):
    u = min(max(u, 0.0), 1.0)
    return u * u * (3.0 - 2.0 * u)


@njit(**_JIT)
def advance(dt, t, cmd_times, cmd_vals, natural, period, leg_length, rate_lo, rate_hi, hysteresis, acceleration,
            pair_index, p_t0, p_t1, p_r0, p_r1, p_mk, p_mf,
            in_tr, clip, pending, target_clip, pair, phase, speed, tau, rho, v0, v1, position, head_times,
            head_vals, heading, memo):
    """Steps 1-3 of a herd step for every animal, in place on the clock state: speed command,
    gait selection with hysteresis, steady clocks, running and starting transitions, the
    heading (its keys at ``t``) and the root's path along it.

    ``memo``: what depends only on inputs that rarely change, kept from the last frame
    (``Herd._init_state``): the key cursors ``(A, 2)`` of the command and the heading, the
    command the clip costs were computed for ``(A,)`` (NaN: none), the costs and selection
    keys per clip ``(A, C)``, and the heading the ``sin, cos (A, 2)`` were computed for
    ``(A,)``; the same values as recomputing them, so the step's output does not change."""
    cursor, cost_cmd, cost_tab, key_tab, trig_head, trig = memo
    # borrowed (see pose_group): no atomic reference counts in the loop
    cmd_times, cmd_vals, natural, period, leg_length, pair_index, p_t0, p_t1, p_r0, p_r1, p_mk, p_mf = _borrow_all(
        (cmd_times, cmd_vals, natural, period, leg_length, pair_index, p_t0, p_t1, p_r0, p_r1, p_mk, p_mf))
    in_tr, clip, pending, target_clip, pair, phase, speed, tau, rho, v0, v1, position = _borrow_all(
        (in_tr, clip, pending, target_clip, pair, phase, speed, tau, rho, v0, v1, position))
    head_times, head_vals, heading, cursor, cost_cmd, cost_tab, key_tab, trig_head, trig = _borrow_all(
        (head_times, head_vals, heading, cursor, cost_cmd, cost_tab, key_tab, trig_head, trig))
    A, C = natural.shape
    for a in range(A):
        cmd, cursor[a, 0] = eval_keys_from(cmd_times, cmd_vals, a, t, cursor[a, 0])
        h, cursor[a, 1] = eval_keys_from(head_times, head_vals, a, t, cursor[a, 1])
        heading[a] = h
        if not (h == trig_head[a]):
            trig[a, 0], trig[a, 1] = math.sin(h), math.cos(h)
            trig_head[a] = h
        steady = not in_tr[a]
        c = clip[a]
        best, best_cost, cur = _select(a, c, cmd, natural, rate_lo, rate_hi, cost_cmd, cost_tab, key_tab)
        if steady:
            if best != c and (best_cost < cur - hysteresis or not math.isfinite(cur)):
                pending[a] = best
            else:
                pending[a] = -1
            amax = acceleration * leg_length[a] * dt
            speed[a] = speed[a] + min(max(cmd - speed[a], -amax), amax)
        if dt <= 0:
            continue
        new_phase = phase[a] + speed[a] / natural[a, c] * dt / period[c]
        start = steady and new_phase >= 1.0 and pending[a] >= 0
        if steady:
            phase[a] = new_phase % 1.0
        rho[a] = 0.0
        if not steady:
            p = pair[a]
            S = _ramp(p_r0[p], p_r1[p], tau[a])
            va, vb = natural[a, c], natural[a, target_clip[a]]
            vplan = (va + (vb - va) * S) * _reach(p_mk, p_mf, p, tau[a])
            rho[a] = speed[a] / vplan
            tau[a] += rho[a] * dt
            speed[a] = v0[a] + (v1[a] - v0[a]) * _ramp(p_r0[p], p_r1[p], tau[a])
            if tau[a] >= p_t1[p]:
                b = target_clip[a]
                phase[a] = ((tau[a] - p_t1[p]) / period[b]) % 1.0
                clip[a] = b
                in_tr[a] = False
                target_clip[a] = -1
                pending[a] = -1
        if start:
            b = pending[a]
            p = pair_index[c, b]
            pair[a], target_clip[a], in_tr[a] = p, b, True
            tau[a] = p_t0[p] + phase[a] * period[c]
            v0[a] = speed[a]
            nb = natural[a, b]
            v1[a] = min(max(cmd, nb * rate_lo), nb * rate_hi)
            pending[a] = -1
        position[a, 0] += speed[a] * dt * trig[a, 0]
        position[a, 1] += speed[a] * dt * trig[a, 1]


@njit(**_INL)
def _select(a, c, cmd, natural, rate_lo, rate_hi, cost_cmd, cost_tab, key_tab):
    """Gait selection of animal ``a`` (current clip ``c``) for the command ``cmd``: ``(best
    clip, its cost, the current clip's cost)``; cost ``|log(cmd / natural)|``, inf where the
    clip cannot cover ``cmd``.  The costs are kept per animal and recomputed when ``cmd``
    changes (a held command costs no logarithm)."""
    C = natural.shape[1]
    if not (cmd == cost_cmd[a]):
        for q in range(C):
            r = cmd / natural[a, q]
            raw = abs(math.log(r)) if r > 0 else math.inf
            ok = r >= rate_lo * (1 - 1e-9) and r <= rate_hi * (1 + 1e-9)
            cost_tab[a, q] = raw if ok else math.inf
            key_tab[a, q] = raw if ok else 1e300 + raw
        cost_cmd[a] = cmd
    best, best_key, best_cost, cur = 0, math.inf, math.inf, math.inf
    for q in range(C):
        cost, key = cost_tab[a, q], key_tab[a, q]
        if q == 0 or key < best_key:
            best, best_key, best_cost = q, key, cost
        if q == c:
            cur = cost
    return best, best_cost, cur


@njit(**_INL)
def _ramp(r0, r1, tau):
    """The plan's C1 speed ramp (``timewarp.smooth_ramp(u, 0, 1, 0, 1)`` written out)."""
    u = min(max((tau - r0) / (r1 - r0 if r1 > r0 else 1.0), 0.0), 1.0)
    return u * u * (3.0 - 2.0 * u)


@njit(**_INL)
def _reach(mk, mf, p, tau):
    """The plan's distance factor ``m(tau)`` (piecewise constant)."""
    c = 0
    for i in range(mk.shape[1]):
        if mk[p, i] <= tau:
            c += 1
    return mf[p, min(max(c - 1, 0), mf.shape[1] - 1)]


@njit(**_INL)
def _bump_integral(u, w):
    """:func:`mkmquad.animation.timewarp.bump_integral` at one ``u``."""
    x = min(max(u / w, 0.0), 1.0)
    lo = w * (x ** 3 - 0.5 * x ** 4)
    mid = min(max(u - w, 0.0), 1.0 - 2 * w)
    hi = 0.0
    if u > 1.0 - w:
        y = min(max((1.0 - u) / w, 0.0), 1.0)
        hi = w * (0.5 - (y ** 3 - 0.5 * y ** 4))
    return lo + mid + hi


@njit(**_INL)
def warped_phase1(tau, knots, phases, w, rho, n, p, g, rate):
    """:func:`mkmquad.animation.timewarp.warped_phase` at one plan time: plan ``p``'s map of gait ``g`` (``n`` knots; indexed in place, no row views)."""
    if tau < knots[p, g, 0] or n < 2:
        return phases[p, g, 0] + (tau - knots[p, g, 0]) * rate
    if tau > knots[p, g, n - 1]:
        return phases[p, g, n - 1] + (tau - knots[p, g, n - 1]) * rate
    s = 0
    while s < n - 2 and knots[p, g, s + 1] <= tau:
        s += 1
    Lp = knots[p, g, s + 1] - knots[p, g, s]
    u = min(max((tau - knots[p, g, s]) / Lp, 0.0), 1.0)
    if w[p, g, s] > 0:
        return phases[p, g, s] + rate * Lp * (u + (rho[p, g, s] - 1.0) * _bump_integral(u, w[p, g, s]))
    return phases[p, g, s] + (phases[p, g, s + 1] - phases[p, g, s]) * u


@njit(**_INL)
def _leg_state(a, c, phase, in_tr, target_clip, pair, tau, on, duty, period, p_bounds, p_stance, p_t0, p_t1,
               sync_k, sync_p, sync_w, sync_r, sync_n, pha, phb, st, u):
    """Each leg's phase in the current (and target) clip, stance, stance/swing progress; in a
    transition the plan's support intervals time-warped onto each clip's own stance and
    swing.  Returns ``(blend weight, body phase in A, body phase in B)``."""
    ph = phase[a]
    for i in range(4):
        x = (ph - on[c, i]) % 1.0
        d = duty[c, i]
        st[i] = x < d
        u[i] = x / d if st[i] else (x - d) / (1.0 - d)
        pha[i] = ph
        phb[i] = ph
    if not in_tr[a]:
        return 0.0, ph, ph
    p = pair[a]
    T = tau[a]
    cb = target_clip[a]
    K = p_bounds.shape[2]
    for i in range(4):
        cnt = 0
        for k in range(K):
            if p_bounds[p, i, k] <= T:
                cnt += 1
        k = min(max(cnt - 1, 0), K - 2)
        b0, b1 = p_bounds[p, i, k], p_bounds[p, i, k + 1]
        den = b1 - b0 if (math.isfinite(b1) and b1 > b0) else 1.0
        uu = min(max((T - b0) / den, 0.0), 1.0)
        kind = p_stance[p, i, k]
        st[i], u[i] = kind, uu
        for src in range(2):
            cl = c if src == 0 else cb
            o, dd = on[cl, i], duty[cl, i]
            v = (o + uu * dd) % 1.0 if kind else (o + dd + uu * (1.0 - dd)) % 1.0
            if src == 0:
                pha[i] = v
            else:
                phb[i] = v
    w = _smoothstep((T - p_t0[p]) / (p_t1[p] - p_t0[p]))
    body_a = warped_phase1(T, sync_k, sync_p, sync_w, sync_r, sync_n[p, 0], p, 0, 1.0 / period[c])
    body_b = warped_phase1(T, sync_k, sync_p, sync_w, sync_r, sync_n[p, 1], p, 1, 1.0 / period[cb])
    return w, body_a % 1.0, body_b % 1.0


@njit(**_INL)
def _phi(p1, p2, delta_p, log_eps):
    if p1 >= p2:
        return 1.0
    if p1 < p2 - delta_p:
        return 0.0
    x = (p2 - p1) / delta_p
    return math.exp(log_eps * x * x)


@njit(**_INL)
def _weights(a, t, wts, prio, valid, order, col, loco_priority, l_parts, l_action, l_start, l_end, l_valid,
             l_ptimes, l_pvals, delta_p, log_eps):
    """Φ weights ``wts[a] (1 + L, P)`` of one animal (:func:`mkmquad.animation.blend.blend_weights`
    per part: actions by decreasing priority, ties in order, folded until a negligible one)."""
    M = wts.shape[1]
    L = M - 1
    wts[a, :, :] = 0.0
    wts[a, 0, :] = 1.0
    for pi in range(l_parts.size):
        pt = l_parts[pi]
        prio[0] = loco_priority[a, pt]
        valid[0] = True
        for l in range(L):
            act = l_action[a, l]
            active = act >= 0 and t >= l_start[a, l] and t < l_end[a, l]
            prio[1 + l] = _eval_keys4(l_ptimes, l_pvals, a, l, pi, t)
            valid[1 + l] = l_valid[a, l, pt] and active
        # stable insertion sort by decreasing key (invalid ones last)
        for m in range(M):
            order[m] = m
        for m in range(1, M):
            j = m
            while j > 0 and _key(prio, valid, order[j]) > _key(prio, valid, order[j - 1]):
                order[j], order[j - 1] = order[j - 1], order[j]
                j -= 1
        top = _key(prio, valid, order[0])
        if not math.isfinite(top):
            top = 0.0
        stopped = False
        total = 0.0
        for r in range(M):
            m = order[r]
            w = 0.0
            if valid[m] and not stopped:
                w = _phi(prio[m], top, delta_p, log_eps)
                if w <= 0.0:
                    stopped = True
            col[m] = w
            total += w
        for m in range(M):
            wts[a, m, pt] = col[m] / total if total > 0 else 0.0


@njit(**_INL)
def _key(prio, valid, m):
    return prio[m] if valid[m] else -math.inf


# --------------------------------------------------------------------------- one group

@njit(**_INL)
def _place_world(Wa, a, X, E, nrm, legq, legs, k, sh, ch, px, pz, J):
    """World placement: yaw by the heading (its sine ``sh`` and cosine ``ch``), uniform scale
    ``k``, on the root's path; the extremities' clip positions ``E (4, 3)`` and the legs'
    plane normals ``nrm (4, 3, 3)``."""
    cc, ss = ch * k, sh * k
    kk = math.sqrt(cc * cc + ss * ss)
    for j in range(J):
        x, y, z = X[j, 0], X[j, 1], X[j, 2]
        Wa[a, j, 0] = cc * x + ss * z + px
        Wa[a, j, 1] = kk * y
        Wa[a, j, 2] = cc * z - ss * x + pz
    kn = math.sqrt(ch * ch + sh * sh)
    for i in range(4):
        R = legs[i, 0]
        x, y, z = legq[i, 0], legq[i, 1], legq[i, 2]
        E[i, 0] = Wa[a, R, 0] + (cc * x + ss * z)
        E[i, 1] = Wa[a, R, 1] + kk * y
        E[i, 2] = Wa[a, R, 2] + (cc * z - ss * x)
        for m in range(3):
            x, y, z = legq[i, 5 + 3 * m], legq[i, 6 + 3 * m], legq[i, 7 + 3 * m]
            nrm[i, m, 0] = ch * x + sh * z
            nrm[i, m, 1] = kn * y
            nrm[i, m, 2] = ch * z - sh * x


@njit(**_INL)
def _posture(X, XB, B, legq, qb, rows, ws, pos, bl, legtab, count, base, frames, parents, joints, part, closure,
             sample, pha, phb, wts, a, l_action, l_start, act_fps, n_loco, t):
    """Local posture of animal ``a``: the body sampled at its clip phase (A -> B blended in
    bone space in a transition), each leg's table row at its own phase, then the layers.
    (Arrays are passed whole and indexed by ``a``: a per-animal row view costs two atomic
    reference counts, a fifth of a step at 10,000 animals.)  ``sample``: ``(clip, target clip
    or -1, body phase in A, in B, transition weight)``."""
    clip, cb, body_a, body_b, wtr = sample
    ra, wa = _row(count[clip], base[clip], body_a * frames[clip])
    _sample_body(X, pos, ra, wa, joints.size)
    _sample_legs(legq, legtab, count, base, clip, frames, pha)
    if cb >= 0:
        rb, wb = _row(count[cb], base[cb], body_b * frames[cb])
        _blend_transition(X, XB, B, pos, bl, parents, joints, ra, wa, rb, wb, wtr)
        _sample_legs(qb, legtab, count, base, cb, frames, phb)
        for i in range(4):
            for m in range(legq.shape[1]):
                legq[i, m] += (qb[i, m] - legq[i, m]) * wtr
    nl = l_action.shape[1]
    if nl:
        for l in range(nl):
            act = l_action[a, l]
            if act >= 0:
                rows[l], ws[l] = _row(count[n_loco + act], base[n_loco + act], max(t - l_start[a, l], 0.0) * act_fps[act])
        _blend_layers(X, B, pos, bl, legtab, legq, parents, joints, part, closure, wts, a, rows, ws, nl)


@njit(**_JIT)
def pose_group(tb, sk, clock, plans, layers, place, terrain, out):
    """Pose the ``n`` animals of one template (herd.py's steps 4-8), one animal at a time.

    Tuples (``Herd._pose_group`` builds them; per-animal arrays have the group's animals on
    their first axis):

    * ``tb``: the template's tables ``pos (N, J, 3)`` float32, ``bl (N, J)`` float32,
      ``legtab (N, 4, 14)``, ``count, base`` per clip, ``frames`` per locomotion clip,
      ``parents``, ``joints`` (parents first), ``part`` per joint and its ``closure`` (bit ``p``:
      body part ``p`` on the path from the root);
    * ``sk``: ``legs (4, 5)``, ``seg (4, 4)``, ``bounds (4, 4)``, ``totals (4,)``, ``has_ph``,
      ``i_pelvis``, ``i_bust``, ``front``;
    * ``clock``: ``clip, phase, in_tr, target_clip, pair, tau`` and the clips' ``on, duty, period``;
    * ``plans``: ``p_bounds, p_stance, p_t0, p_t1`` and the synchronized body phase maps;
    * ``layers``: priorities, windows, keys, ``delta_p, log_eps, act_fps, n_loco, t``;
    * ``place``: ``scale``, the heading's ``sin, cos (n, 2)`` (``advance``'s), ``position``;
    * ``terrain``: the ground, ``started`` and the footprint state (updated in place);
    * ``out``: ``W (n, J, 3)``, ``target (n, 4, 3)``, ``lowering (n, 2)``, ``unreachable (n, 4)``,
      ``weights (n, 1 + L, P)``, ``body_phase (n, 2)``.
    """
    # every array borrowed (no reference counting inside the loop): the arguments live in
    # the caller, the scratch until _keep below
    pos, bl, legtab, count, base, frames, parents, joints, part, closure = _borrow_all(tb)
    legs, seg, bounds, totals, has_ph, i_pelvis, i_bust, front = _borrow_all(sk)
    clip, phase, in_tr, target_clip, pair, tau, on, duty, period = _borrow_all(clock)
    p_bounds, p_stance, p_t0, p_t1, sync_k, sync_p, sync_w, sync_r, sync_n = _borrow_all(plans)
    loco_priority, l_parts, l_action, l_start, l_end, l_valid, l_ptimes, l_pvals, delta_p, log_eps, act_fps, n_loco, \
        t = _borrow_all(layers)
    scale, trig, position = _borrow_all(place)
    gkind, gpar, grid, started, contact, footprint, lift_xz, lift_y, clearance = _borrow_all(terrain)
    W, target, lowering, unreachable, weights, body_phase = _borrow_all(out)
    n, J, M = clip.size, joints.size, l_action.shape[1] + 1
    gp = (gpar[0], gpar[1], gpar[2], gpar[3], gpar[4])
    own1, own2 = _scratch(J, legtab.shape[2], M)
    X, XB, B, legq, qb, E, nrm, tgt, S, F, reach = _borrow_all(own1)
    rows, ws, pha, phb, st, u, prio, valid, order, col = _borrow_all(own2)
    for a in range(n):
        c = clip[a]
        wtr, body_a, body_b = _leg_state(a, c, phase, in_tr, target_clip, pair, tau, on, duty, period, p_bounds,
                                         p_stance, p_t0, p_t1, sync_k, sync_p, sync_w, sync_r, sync_n, pha, phb, st, u)
        body_phase[a, 0], body_phase[a, 1] = body_a, (body_b if in_tr[a] else math.nan)
        _weights(a, t, weights, prio, valid, order, col, loco_priority, l_parts, l_action, l_start, l_end,
                 l_valid, l_ptimes, l_pvals, delta_p, log_eps)
        cb = target_clip[a] if in_tr[a] else -1
        _posture(X, XB, B, legq, qb, rows, ws, pos, bl, legtab, count, base, frames, parents, joints, part, closure,
                 (c, cb, body_a, body_b, wtr), pha, phb, weights, a, l_action, l_start, act_fps, n_loco, t)
        k = scale[a]
        _place_world(W, a, X, E, nrm, legq, legs, k, trig[a, 0], trig[a, 1], position[a, 0], position[a, 1], J)
        _feet(tgt, E, st, u, started, a, contact, footprint, clearance, lift_xz, lift_y, gkind, gp, grid)
        _girdles(W, a, J, nrm, tgt, E, st, k, legs, totals, i_pelvis, i_bust, front, lowering, S, F, reach)
        _legs(W, a, nrm, tgt, legq, st, k, legs, seg, bounds, has_ph, unreachable)
        for i in range(4):
            for d in range(3):
                target[a, i, d] = tgt[i, d]
    _keep(own1)
    _keep(own2)
