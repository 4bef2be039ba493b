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
compiles (a few seconds), later ones load it.

Only the runtime imports this module (it imports numba): other commands start without it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_JIT = dict(cache=True, nogil=True, error_model="numpy")

#: ground kinds of :func:`ground_params`
FLAT, SLOPE, STEPS, HEIGHTMAP = 0, 1, 2, 3
#: ``PARTS.index("LF")``: parts before it are the body's, from it the legs'
FIRST_LEG_PART = 5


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


@njit(**_JIT)
def ground_height(kind, par, grid, x, z):
    """The height of :mod:`mkmquad.animation.ground`'s grounds at ``(x, z)`` (same formulas)."""
    if kind == SLOPE:
        return par[0] * z
    if kind == STEPS:
        return par[0] * math.floor(z / par[1])
    if kind == HEIGHTMAP:
        if not (math.isfinite(x) and math.isfinite(z)):
            return math.nan
        h, w = par[3], par[4]
        gx = min(max((x - par[0]) / par[2], 0.0), w - 1.0)
        gz = min(max((z - par[1]) / par[2], 0.0), h - 1.0)
        k0, i0 = int(gx), int(gz)
        tx, tz = gx - k0, gz - i0
        top = grid[i0, k0] + (grid[i0, k0 + 1] - grid[i0, k0]) * tx
        bottom = grid[i0 + 1, k0] + (grid[i0 + 1, k0 + 1] - grid[i0 + 1, k0]) * tx
        return top + (bottom - top) * tz
    return par[0]


# --------------------------------------------------------------------------- leg solver

@njit(**_JIT)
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


@njit(**_JIT)
def place1(out, o0, o1, o2, t0, t1, t2, n0, n1, n2, a, b):
    """:func:`mkmquad.core.geometry.place` for one apex, written into ``out (3,)``: the
    intersection of spheres ``(o, a)``, ``(o + t, b)`` and the half-plane of normal ``n``."""
    d = math.sqrt(t0 * t0 + t1 * t1 + t2 * t2)
    if d > 0:
        u0, u1, u2 = t0 / d, t1 / d, t2 / d
    else:
        u0, u1, u2 = 0.0, -1.0, 0.0
    v0, v1, v2 = n1 * u2 - n2 * u1, n2 * u0 - n0 * u2, n0 * u1 - n1 * u0
    vn = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    if vn > 1e-9:
        v0, v1, v2 = v0 / vn, v1 / vn, v2 / vn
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
    out[0] = o0 + z * u0 + y * v0
    out[1] = o1 + z * u1 + y * v1
    out[2] = o2 + z * u2 + y * v2


# --------------------------------------------------------------------------- sampling

@njit(**_JIT)
def _row(count, base, clip, frame):
    """Table row of ``frame`` of ``clip`` and the weight of the next row (clamped)."""
    n = count[clip]
    f = min(max(frame, 0.0), n - 1.0)
    i0 = min(int(f), n - 2)
    return base[clip] + i0, f - i0


@njit(**_JIT)
def _sample_body(X, pos, row, w, J):
    for j in range(J):
        for d in range(3):
            p0 = np.float64(pos[row, j, d])
            X[j, d] = p0 + (np.float64(pos[row + 1, j, d]) - p0) * w


@njit(**_JIT)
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


@njit(**_JIT)
def _chain(X, B, parents, joints, moved):
    """``X`` rebuilt from bones ``B`` at the ``moved`` ``joints`` (parents first)."""
    for q in range(joints.size):
        j = joints[q]
        if not moved[j]:
            continue
        p = parents[j]
        for d in range(3):
            X[j, d] = B[j, d] + (X[p, d] if p >= 0 else 0.0)


@njit(**_JIT)
def _blend_layers(X, B, moved, pos, bl, legtab, legq, parents, joints, part, wts, rows, ws, nl):
    """Φ-weighted layers: body bones of the parts a layer touches (and the joints below them)
    rebuilt from the weighted bones and lengths; the legs' quantities weighted alike.
    ``wts (1 + L, P)``: locomotion then layer weights; ``rows, ws (L,)``: layer table rows."""
    any_w = False
    for l in range(nl):
        for pt in range(wts.shape[1]):
            if wts[1 + l, pt] > 0:
                any_w = True
    if not any_w:
        return
    for q in range(joints.size):
        j = joints[q]
        p = parents[j]
        pt = part[j]
        touched = False
        if pt < FIRST_LEG_PART:
            for l in range(nl):
                if wts[1 + l, pt] > 0:
                    touched = True
        moved[j] = touched or (p >= 0 and moved[p])
        if not moved[j]:
            continue
        w0 = wts[0, pt]
        ln = 0.0
        for d in range(3):
            bo = X[j, d] - (X[p, d] if p >= 0 else 0.0)
            ln += bo * bo
            B[j, d] = w0 * bo
        ell = w0 * math.sqrt(ln)
        for l in range(nl):
            wl = wts[1 + l, pt]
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
    _chain(X, B, parents, joints, moved)
    for q in range(joints.size):
        moved[joints[q]] = False
    for i in range(4):
        pt = FIRST_LEG_PART + i
        lw = 0.0
        for l in range(nl):
            lw += wts[1 + l, pt]
        if lw <= 0:
            continue
        w0 = wts[0, pt]
        for k in range(legq.shape[1]):
            v = w0 * legq[i, k]
            for l in range(nl):
                wl = wts[1 + l, pt]
                if wl > 0:
                    r, wr = rows[l], ws[l]
                    q0 = legtab[r, i, k]
                    v += wl * (q0 + (legtab[r + 1, i, k] - q0) * wr)
            legq[i, k] = v


@njit(**_JIT)
def _sample_legs(legq, legtab, count, base, clip, frames, ph):
    """Reach, sub-chain lengths and plane normals ``(4, 14)`` of each leg at its own phase."""
    for i in range(4):
        r, w = _row(count, base, clip, ph[i] * frames[clip])
        for k in range(legq.shape[1]):
            q0 = legtab[r, i, k]
            legq[i, k] = q0 + (legtab[r + 1, i, k] - q0) * w


# --------------------------------------------------------------------------- terrain

@njit(**_JIT)
def _feet(tgt, E, stance, u, started, contact, fp, clear, lxz, ly, gkind, gpar, grid):
    """Extremity targets: footprints dropped on the ground at touchdown and held; in swing
    the clip's path with the lift-off offset faded out, never below the ground."""
    for i in range(4):
        gE = ground_height(gkind, gpar, grid, E[i, 0], E[i, 2])
        prev = contact[i] if started else False
        st = stance[i]
        if st and not prev:
            fp[i, 0], fp[i, 1], fp[i, 2] = E[i, 0], gE + E[i, 1], E[i, 2]
            clear[i] = E[i, 1]
        if not started:
            lxz[i, 0], lxz[i, 1] = 0.0, 0.0
            ly[i] = gE
        if prev and not st:
            lxz[i, 0], lxz[i, 1] = fp[i, 0] - E[i, 0], fp[i, 2] - E[i, 2]
            ly[i] = fp[i, 1] - clear[i]
        contact[i] = st
        if st:
            tgt[i, 0], tgt[i, 1], tgt[i, 2] = fp[i, 0], fp[i, 1], fp[i, 2]
        else:
            uu = min(max(u[i], 0.0), 1.0)
            s = uu * uu * (3.0 - 2.0 * uu)
            x = E[i, 0] + (1.0 - s) * lxz[i, 0]
            z = E[i, 2] + (1.0 - s) * lxz[i, 1]
            g = ground_height(gkind, gpar, grid, x, z)
            tgt[i, 0], tgt[i, 1], tgt[i, 2] = x, max(E[i, 1] + (1.0 - s) * ly[i] + s * g, g), z


@njit(**_JIT)
def _front_turn(ang5, ax0, ax2, hu0, hu2, S, F, reach, down):
    """Turn angle of the front about the pelvis: ``hBust = min(h1, h2, h5)`` in closed form.

    ``ang5`` turns the bust to h5.  Each shoulder (``S (2, 3)``, relative to the pelvis,
    before the turn) moves on a circle about the horizontal axis ``(ax0, 0, ax2) = hu x UP``;
    in the turn's plane (``hu``, ``UP``) it is at polar angle ``phi0 + a`` after a turn by
    ``a``, its footprint (``F (2, 3)``, relative to the pelvis) at ``psi``, and
    ``|S - E|² = r² + rho² + (a_s - a_e)² - 2 r rho cos(phi - psi)``: the foot is within
    ``reach`` where ``cos(phi - psi) >= kappa``.  Turning down from ``ang5``, a supporting
    foot out of reach comes within it at ``phi = psi + arccos(kappa)``; the turn is the
    smallest of those angles (and ``ang5``).  Where no turn reaches (``kappa > 1``) the front
    turns to the footprint's nearest approach and the foot stops at the leg's length.
    """
    best = ang5
    for i in range(2):
        s1, s2 = S[i, 0] * hu0 + S[i, 2] * hu2, S[i, 1]
        a_s = S[i, 0] * ax0 + S[i, 2] * ax2
        p1, p2 = F[i, 0] * hu0 + F[i, 2] * hu2, F[i, 1]
        a_e = F[i, 0] * ax0 + F[i, 2] * ax2
        r, rho = math.hypot(s1, s2), math.hypot(p1, p2)
        off = r * r + rho * rho + (a_s - a_e) ** 2
        if r > 0 and rho > 0:
            kappa = (off - reach[i] * reach[i]) / (2.0 * r * rho)
        else:
            kappa = -math.inf
        psi, beta = math.atan2(p2, p1), math.acos(min(max(kappa, -1.0), 1.0))
        phi5 = math.atan2(s2, s1) + ang5
        inside = math.cos(phi5 - psi) >= kappa
        if down[i] and not inside:
            dec = (phi5 - (psi + beta)) % (2.0 * math.pi)
            best = min(best, ang5 - dec)
    return best


@njit(**_JIT)
def _girdles(W, J, nrm, tgt, E, stance, k, legs, totals, i_pelvis, i_bust, front, low, S, F, reach):
    """``hRoot = min(h3, h4, h6)`` lowers the whole body; ``hBust = min(h1, h2, h5)`` turns the
    front about the pelvis.  In place on ``W`` and the fore legs' normals; ``low (2,)``
    receives the bust's and pelvis's lowering."""
    f_fore = 0.5 * ((tgt[0, 1] - E[0, 1]) + (tgt[1, 1] - E[1, 1]))
    f_hind = 0.5 * ((tgt[2, 1] - E[2, 1]) + (tgt[3, 1] - E[3, 1]))
    h6 = W[i_pelvis, 1] + f_hind
    lowest = h6
    for i in range(2, 4):
        tot = totals[i] * k
        R = legs[i, 0]
        dxz = math.hypot(W[R, 0] - tgt[i, 0], W[R, 2] - tgt[i, 2])
        if stance[i] and dxz < tot:
            allowed = tgt[i, 1] + math.sqrt(max(tot * tot - dxz * dxz, 0.0)) - (W[R, 1] - W[i_pelvis, 1])
            lowest = min(lowest, allowed)
    drop_p = max(h6 - lowest, 0.0)
    dy = f_hind - drop_p
    for j in range(J):
        W[j, 1] += dy
    p0, p1, p2 = W[i_pelvis, 0], W[i_pelvis, 1], W[i_pelvis, 2]
    h5 = W[i_bust, 1] - f_hind + drop_p + f_fore
    v0, v1, v2 = W[i_bust, 0] - p0, W[i_bust, 1] - p1, W[i_bust, 2] - p2
    length = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    fl = math.sqrt(v0 * v0 + v2 * v2)
    if fl > 0:
        hu0, hu2 = v0 / fl, v2 / fl
    else:
        hu0, hu2 = 0.0, 1.0
    ax0, ax2 = -hu2, hu0                     # hu x UP: horizontal, unit
    theta0 = math.atan2(v1, fl)
    ang5 = math.asin(min(max((h5 - p1) / (length if length > 0 else 1.0), -1.0), 1.0)) - theta0
    for i in range(2):
        R = legs[i, 0]
        reach[i] = totals[i] * k
        for d in range(3):
            S[i, d] = W[R, d] - W[i_pelvis, d]
            F[i, d] = tgt[i, d] - W[i_pelvis, d]
    ang = _front_turn(ang5, ax0, ax2, hu0, hu2, S, F, reach, stance)
    if ang != 0.0:
        # Rodrigues about the horizontal axis (ax0, 0, ax2)
        c, s = math.cos(ang), math.sin(ang)
        C = 1.0 - c
        r00, r01, r02 = c + ax0 * ax0 * C, -ax2 * s, ax0 * ax2 * C
        r10, r11, r12 = ax2 * s, c, -ax0 * s
        r20, r21, r22 = ax2 * ax0 * C, ax0 * s, c + ax2 * ax2 * C
        for q in range(front.size):
            j = front[q]
            x, y, z = W[j, 0] - p0, W[j, 1] - p1, W[j, 2] - p2
            W[j, 0] = r00 * x + r01 * y + r02 * z + p0
            W[j, 1] = r10 * x + r11 * y + r12 * z + p1
            W[j, 2] = r20 * x + r21 * y + r22 * z + p2
        for i in range(2):
            for m in range(3):
                x, y, z = nrm[i, m, 0], nrm[i, m, 1], nrm[i, m, 2]
                nrm[i, m, 0] = r00 * x + r01 * y + r02 * z
                nrm[i, m, 1] = r10 * x + r11 * y + r12 * z
                nrm[i, m, 2] = r20 * x + r21 * y + r22 * z
    low[0] = max(h5 - W[i_bust, 1], 0.0)
    low[1] = drop_p


@njit(**_JIT)
def _legs(W, nrm, tgt, sub, stance, k, legs, seg, bounds, has_ph, unreach, tmp):
    """Legs rebuilt analytically: decode's reach rule and sphere/sphere/plane solver."""
    for i in range(4):
        R = legs[i, 0]
        r0, r1, r2 = W[R, 0], W[R, 1], W[R, 2]
        l0, l1, l2 = tgt[i, 0] - r0, tgt[i, 1] - r1, tgt[i, 2] - r2
        limb = math.sqrt(l0 * l0 + l1 * l1 + l2 * l2)
        a, b, reached = fit_triangle1(sub[i, 0] * k, sub[i, 1] * k, limb, bounds[i, 0] * k, bounds[i, 1] * k,
                                      bounds[i, 2] * k, bounds[i, 3] * k)
        if reached:
            e0, e1, e2 = tgt[i, 0], tgt[i, 1], tgt[i, 2]
        else:
            if limb > 0:
                u0, u1, u2 = l0 / limb, l1 / limb, l2 / limb
            else:
                u0, u1, u2 = 0.0, -1.0, 0.0
            e0, e1, e2 = r0 + u0 * (a + b), r1 + u1 * (a + b), r2 + u2 * (a + b)
        unreach[i] = stance[i] and not reached
        place1(tmp, r0, r1, r2, e0 - r0, e1 - r1, e2 - r2, nrm[i, 0, 0], nrm[i, 0, 1], nrm[i, 0, 2], a, b)
        w0, w1, w2 = tmp[0], tmp[1], tmp[2]
        place1(tmp, r0, r1, r2, w0 - r0, w1 - r1, w2 - r2, nrm[i, 1, 0], nrm[i, 1, 1], nrm[i, 1, 2],
               seg[i, 0] * k, seg[i, 1] * k)
        M = legs[i, 1]
        W[M, 0], W[M, 1], W[M, 2] = tmp[0], tmp[1], tmp[2]
        Wr = legs[i, 2]
        W[Wr, 0], W[Wr, 1], W[Wr, 2] = w0, w1, w2
        X = legs[i, 4]
        W[X, 0], W[X, 1], W[X, 2] = e0, e1, e2
        if has_ph[i]:
            place1(tmp, w0, w1, w2, e0 - w0, e1 - w1, e2 - w2, nrm[i, 2, 0], nrm[i, 2, 1], nrm[i, 2, 2],
                   seg[i, 2] * k, seg[i, 3] * k)
            Ph = legs[i, 3]
            W[Ph, 0], W[Ph, 1], W[Ph, 2] = tmp[0], tmp[1], tmp[2]


# --------------------------------------------------------------------------- one group

@njit(**_JIT)
def pose_group(pos, bl, legtab, count, base, frames, parents, joints, part, legs, seg, bounds, totals, has_ph,
               i_pelvis, i_bust, front,
               clip, target_clip, tr, body_a, body_b, wtr, ph, phb, stance, u,
               scale, heading, position,
               wts, l_action, l_start, act_fps, n_loco, t,
               gkind, gpar, grid, started,
               contact, footprint, lift_xz, lift_y, clearance,
               W, target, lowering, unreachable):
    """Pose the ``n`` animals of one template (herd.py's steps 4-8), one animal at a time.

    Tables of the template: ``pos (N, J, 3)`` float32, ``bl (N, J)`` float32, ``legtab (N, 4,
    14)``; per animal (first axis ``n``): clip state and leg phases from ``Herd._leg_state``,
    ``wts (n, 1 + L, P)`` Φ weights, the terrain state (updated in place), and the outputs
    ``W (n, J, 3)`` world positions, ``target (n, 4, 3)``, ``lowering (n, 2)``,
    ``unreachable (n, 4)``.
    """
    n = clip.size
    J = joints.size
    nl = l_action.shape[1]
    X = np.empty((J, 3))
    XB = np.empty((J, 3))
    B = np.empty((J, 3))
    moved = np.zeros(J, dtype=np.bool_)
    legq = np.empty((4, legtab.shape[2]))
    qb = np.empty((4, legtab.shape[2]))
    E = np.empty((4, 3))
    nrm = np.empty((4, 3, 3))
    tgt = np.empty((4, 3))
    S = np.empty((2, 3))
    F = np.empty((2, 3))
    reach = np.empty(2)
    tmp = np.empty(3)
    rows = np.zeros(max(nl, 1), dtype=np.int64)
    ws = np.zeros(max(nl, 1))
    for a in range(n):
        c = clip[a]
        ra, wa = _row(count, base, c, body_a[a] * frames[c])
        _sample_body(X, pos, ra, wa, J)
        _sample_legs(legq, legtab, count, base, c, frames, ph[a])
        if tr[a]:
            cb = target_clip[a]
            rb, wb = _row(count, base, cb, body_b[a] * frames[cb])
            _blend_transition(X, XB, B, pos, bl, parents, joints, ra, wa, rb, wb, wtr[a])
            _sample_legs(qb, legtab, count, base, cb, frames, phb[a])
            for i in range(4):
                for m in range(legq.shape[1]):
                    legq[i, m] += (qb[i, m] - legq[i, m]) * wtr[a]
        if nl:
            for l in range(nl):
                act = l_action[a, l]
                if act >= 0:
                    rows[l], ws[l] = _row(count, base, n_loco + act, max(t - l_start[a, l], 0.0) * act_fps[act])
            _blend_layers(X, B, moved, pos, bl, legtab, legq, parents, joints, part, wts[a], rows, ws, nl)
        # world placement: yaw by the heading, uniform scale, on the root's path
        k = scale[a]
        ch, sh = math.cos(heading[a]), math.sin(heading[a])
        cc, ss = ch * k, sh * k
        kk = math.sqrt(cc * cc + ss * ss)
        px, pz = position[a, 0], position[a, 1]
        Wa = W[a]
        for j in range(J):
            x, y, z = X[j, 0], X[j, 1], X[j, 2]
            Wa[j, 0] = cc * x + ss * z + px
            Wa[j, 1] = kk * y
            Wa[j, 2] = cc * z - ss * x + pz
        kn = math.sqrt(ch * ch + sh * sh)
        for i in range(4):
            R = legs[i, 0]
            x, y, z = legq[i, 0], legq[i, 1], legq[i, 2]
            E[i, 0] = Wa[R, 0] + (cc * x + ss * z)
            E[i, 1] = Wa[R, 1] + kk * y
            E[i, 2] = Wa[R, 2] + (cc * z - ss * x)
            for m in range(3):
                x, y, z = legq[i, 5 + 3 * m], legq[i, 6 + 3 * m], legq[i, 7 + 3 * m]
                nrm[i, m, 0] = ch * x + sh * z
                nrm[i, m, 1] = kn * y
                nrm[i, m, 2] = ch * z - sh * x
        _feet(tgt, E, stance[a], u[a], started, contact[a], footprint[a], clearance[a], lift_xz[a], lift_y[a],
              gkind, gpar, grid)
        _girdles(Wa, J, nrm, tgt, E, stance[a], k, legs, totals, i_pelvis, i_bust, front, lowering[a], S, F, reach)
        _legs(Wa, nrm, tgt, legq[:, 3:5], stance[a], k, legs, seg, bounds, has_ph, unreachable[a], tmp)
        for i in range(4):
            for d in range(3):
                target[a, i, d] = tgt[i, d]
