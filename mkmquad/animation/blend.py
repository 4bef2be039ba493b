"""Blending of several actions with priorities per body part (docs/method.md §4.4).

Each action ``j`` has, per frame and per body part (or constraint) ``i``, a priority
``P[j, i]``.  With a threshold ``ΔP`` and a small ``ε`` the influence of a priority ``P1``
relative to ``P2`` is

    Φ(P1, P2) = 1                                   if P1 ≥ P2
              = 0                                   if P1 < P2 − ΔP
              = exp(ln(ε) · ((P2 − P1) / ΔP)²)      otherwise

For each part and frame the highest-priority action always contributes (Φ = 1); the other
actions are folded in, in decreasing priority order, until a negligible one (Φ = 0) is
met; the part's parameter is the Φ-weighted mean of the contributing actions' parameters,
the weights being ``Φ(P_j, P_top)``.

Parameters are normalized-motion quantities (:class:`~mkmquad.normalized.NormalizedMotion`
tracks), so blending never meets a length: scalars (``s1``, ``s3`` ...) and vectors are
averaged as they are; unit vectors (directions, plane normals) and quaternions are
renormalized after the mean (a normalized linear blend, not a spherical one), quaternions
being first put on the hemisphere of the top action's one (``q`` and ``-q`` are the same
rotation).  Everything is vectorized over frames and over any leading axes (animals).

Axis convention: ``(..., F, n_actions, n_parts, *components)``; ``...`` are animals.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from mkmquad.core.vocabulary import FEET
from mkmquad.errors import ValidationError
from mkmquad.normalized.model import BODY_PARTS, PLACEMENT_TRACK, TRACK_KINDS, TRACKS

#: default ε of Φ (the report's "ε small, e.g. 0.01")
EPS = 0.01
#: how each kind of parameter is averaged (see :func:`blend`)
KINDS = TRACK_KINDS


def phi(p1, p2, delta_p: float, eps: float = EPS) -> np.ndarray:
    """Influence Φ(P1, P2) of priority ``P1`` relative to ``P2`` (in [0, 1]).

    Parameters
    ----------
    p1, p2 : array_like
        Priorities, broadcast together.
    delta_p : float
        Threshold ΔP > 0: ``P1 < P2 − ΔP`` is negligible.
    eps : float
        ε in (0, 1): the influence just inside the band's lower edge.

    Returns
    -------
    ndarray
        Broadcast shape of ``p1`` and ``p2``.

    Notes
    -----
    Φ is continuous at ``P1 = P2`` (the Gaussian is 1 there) and jumps from ``ε`` to 0 at
    ``P1 = P2 − ΔP``: the spec's formula, taken exactly; ``ε`` is what "negligible" costs.
    """
    _check_band(delta_p, eps)
    p1 = np.asarray(p1, dtype=np.float64)
    p2 = np.asarray(p2, dtype=np.float64)
    x = (p2 - p1) / float(delta_p)
    gauss = np.exp(np.log(eps) * x * x)
    return np.where(p1 >= p2, 1.0, np.where(p1 < p2 - delta_p, 0.0, gauss))


def _check_band(delta_p, eps):
    if not (np.isfinite(delta_p) and delta_p > 0):
        raise ValidationError(f"delta_p: expected a positive threshold, got {delta_p!r}")
    if not (np.isfinite(eps) and 0.0 < eps < 1.0):
        raise ValidationError(f"eps: expected a number in (0, 1), got {eps!r}")


def blend_weights(priorities, delta_p: float, eps: float = EPS, valid=None) -> np.ndarray:
    """Normalized blend weights of every action for every part and frame.

    Parameters
    ----------
    priorities : array_like, shape (..., F, n_actions, n_parts)
    delta_p, eps : float
        See :func:`phi`.
    valid : array_like of bool, shape (..., F, n_actions, n_parts), optional
        False where an action has no value for a part (NaN parameter): it neither
        contributes nor stops the fold.  Where no action is valid the weights are 0.

    Returns
    -------
    ndarray, shape (..., F, n_actions, n_parts)
        Sums to 1 over the action axis (where any action is valid).

    Notes
    -----
    Actions are sorted by decreasing priority (ties keep their order, the first is the
    top); the top gets Φ = 1, each next one ``Φ(P_j, P_top)``, and the fold stops at the
    first negligible one (a cumulative product of ``Φ > 0``).  Because Φ against a fixed
    ``P_top`` decreases with ``P_j``, stopping there is the same as dropping every
    negligible action; the fold is written out anyway so the rule reads as specified.
    """
    p = np.asarray(priorities, dtype=np.float64)
    if p.ndim < 3:
        raise ValidationError(f"priorities: expected shape (..., n_frames, n_actions, n_parts), got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValidationError("priorities: expected finite numbers")
    _check_band(delta_p, eps)
    ok = np.ones(p.shape, dtype=bool) if valid is None else np.broadcast_to(np.asarray(valid, dtype=bool), p.shape)
    # Invalid actions sort last and never count.
    key = np.where(ok, p, -np.inf)
    order = np.argsort(-key, axis=-2, kind="stable")
    ps = np.take_along_axis(key, order, axis=-2)
    oks = np.take_along_axis(ok, order, axis=-2)
    top = ps[..., :1, :]
    w = np.where(oks, phi(np.where(oks, ps, 0.0), np.where(np.isfinite(top), top, 0.0), delta_p, eps), 0.0)
    # Fold in decreasing priority order until the first negligible valid action.
    stop = oks & (w <= 0.0)
    keep = np.cumsum(stop, axis=-2) == 0
    w = np.where(keep, w, 0.0)
    out = np.empty_like(w)
    np.put_along_axis(out, order, w, axis=-2)
    total = out.sum(axis=-2, keepdims=True)
    return np.where(total > 0, out / np.where(total > 0, total, 1.0), 0.0)


def blend(params, priorities, delta_p: float, eps: float = EPS, kind: str = "vector") -> np.ndarray:
    """Φ-weighted mean of the actions' parameters, per part and frame.

    Parameters
    ----------
    params : array_like, shape (..., F, n_actions, n_parts, *components)
        One parameter per action and part: ``components`` is ``()`` for scalars, ``(3,)``
        for vectors, ``(4,)`` for quaternions (``x, y, z, w``).  NaN entries (a track an
        action does not have, e.g. a tail direction without a tail) do not contribute.
    priorities : array_like, shape (..., F, n_actions, n_parts)
    delta_p, eps : float
        See :func:`phi`.
    kind : {'scalar', 'vector', 'unit', 'quaternion'}
        ``unit``: the mean is renormalized (directions, plane normals); ``quaternion``:
        each quaternion is first flipped onto the hemisphere of the top action's, then the
        mean is renormalized.

    Returns
    -------
    ndarray, shape (..., F, n_parts, *components)
        NaN where no action has a value.
    """
    if kind not in KINDS:
        raise ValidationError(f"kind: expected one of {', '.join(KINDS)}, got {kind!r}")
    x = np.asarray(params, dtype=np.float64)
    p = np.asarray(priorities, dtype=np.float64)
    nc = x.ndim - p.ndim
    if nc < 0 or x.shape[:p.ndim] != p.shape:
        raise ValidationError(f"params: expected shape {p.shape} + components, got {x.shape}")
    if kind in ("vector", "unit") and (nc != 1 or x.shape[-1] < 2):
        raise ValidationError(f"params: kind {kind!r} expects vectors in the last axis, got {x.shape}")
    if kind == "quaternion" and (nc != 1 or x.shape[-1] != 4):
        raise ValidationError(f"params: kind 'quaternion' expects (..., 4), got {x.shape}")
    comp = tuple(range(p.ndim, x.ndim))
    valid = np.all(np.isfinite(x), axis=comp) if comp else np.isfinite(x)
    w = blend_weights(p, delta_p, eps, valid)
    if kind == "quaternion":
        # Sign of each quaternion relative to the top (largest-weight) action's one.
        top = np.argmax(w, axis=-2)[..., None, :, None]          # (..., F, 1, P, 1)
        x0 = np.where(np.isfinite(x), x, 0.0)
        q_top = np.take_along_axis(x0, np.broadcast_to(top, top.shape[:-1] + (4,)), axis=-3)
        sign = np.where(np.sum(x * q_top, axis=-1) < 0, -1.0, 1.0)
        x = x * sign[..., None]
    wx = w.reshape(w.shape + (1,) * nc)
    mean = np.sum(np.where(wx > 0, wx * np.where(np.isfinite(x), x, 0.0), 0.0), axis=p.ndim - 2)
    anyv = np.any(w > 0, axis=-2)
    if kind in ("unit", "quaternion"):
        n = np.linalg.norm(mean, axis=-1, keepdims=True)
        # Opposite unit vectors of equal weight have no mean direction: NaN, not a guess.
        ok = n[..., 0] > 1e-12
        mean = np.where(ok[..., None], mean / np.where(n > 0, n, 1.0), np.nan)
    return np.where(anyv.reshape(anyv.shape + (1,) * nc), mean, np.nan)


# --------------------------------------------------------------------------- motions

def _priority_array(priorities, n_frames: int, n_actions: int) -> np.ndarray:
    """``(F, n_actions, len(BODY_PARTS))`` from an array or a ``{part: (F, n_actions)}`` dict."""
    if isinstance(priorities, dict):
        bad = [k for k in priorities if k not in BODY_PARTS]
        if bad:
            raise ValidationError(f"priorities: unknown part {bad[0]!r} (expected {', '.join(BODY_PARTS)})")
        missing = [k for k in BODY_PARTS if k not in priorities]
        if missing:
            raise ValidationError(f"priorities: missing part {missing[0]!r}")
        cols = [np.broadcast_to(np.asarray(priorities[k], dtype=np.float64), (n_frames, n_actions)) for k in BODY_PARTS]
        return np.stack(cols, axis=-1)
    p = np.asarray(priorities, dtype=np.float64)
    try:
        return np.broadcast_to(p, (n_frames, n_actions, len(BODY_PARTS)))
    except ValueError:
        raise ValidationError(f"priorities: expected shape ({n_frames}, {n_actions}, {len(BODY_PARTS)}), "
                              f"got {p.shape}") from None


def _anchor_part(key: str) -> str:
    """The part of BODY_PARTS a placement anchor (``"spine/bust"``, ``"LF/mid"``) belongs to."""
    part, role = key.split("/")
    if part != "spine":
        return part
    return {"pelvis": "root", "bust": "spine", "neck": "head", "head": "head", "tail_tip": "tail"}.get(role, "spine")


def blend_motions(motions, priorities, delta_p: float, eps: float = EPS):
    """Blend synchronized normalized motions part by part (the MKM blending module).

    Parameters
    ----------
    motions : sequence of NormalizedMotion
        The actions, already synchronized (section 4.1): same number of frames and fps.
    priorities : array_like (F, n_actions, len(BODY_PARTS)) or dict
        Priority of each action on each part of :data:`BODY_PARTS` per frame; a dict maps a
        part to ``(F, n_actions)`` (or anything broadcasting to it).
    delta_p, eps : float
        See :func:`phi`.

    Returns
    -------
    NormalizedMotion
        Every track blended with its part's weights (``normalized.model.TRACKS``); the support of
        each foot, a boolean that cannot be averaged, is taken per frame from the action
        with the largest weight on that leg.  The unmapped joints' ``placement_delta``
        (when every action has one) is blended with the part of each joint's anchor.
        Morphology, ground height and pattern are the first action's; ``metadata["blend"]`` records ΔP, ε and the mean weights.
    """
    from mkmquad.core.contact import SupportPhases

    motions = list(motions)
    if not motions:
        raise ValidationError("blend: expected at least one motion")
    n, fps = motions[0].n_frames, motions[0].fps
    for k, m in enumerate(motions):
        if m.n_frames != n or m.fps != fps:
            raise ValidationError(f"blend: motion {k} has {m.n_frames} frames at {m.fps:g} fps, expected "
                                  f"{n} at {fps:g} (synchronize the actions first)")
    p = _priority_array(priorities, n, len(motions))
    part_index = {name: i for i, name in enumerate(BODY_PARTS)}
    out = {}
    for name, track in TRACKS.items():
        x = np.stack([getattr(m, name) for m in motions], axis=1)  # (F, A, ...)
        if isinstance(track.part, str):
            pp = p[..., part_index[track.part]][..., None]      # (F, A, 1)
            x = x[:, :, None]
            out[name] = blend(x, pp, delta_p, eps, track.kind)[:, 0]
        else:
            pp = p[..., [part_index[q] for q in track.part]]    # (F, A, cols)
            out[name] = blend(x, pp, delta_p, eps, track.kind)
    # Per-frame offsets of the unmapped joints: each joint with the part of its placement
    # anchor; blended only when every action has it for the same joints.
    deltas = [getattr(m, "placement_delta", None) for m in motions]
    if hasattr(motions[0], "placement_delta"):
        if all(d is not None for d in deltas) and len({d.shape for d in deltas}) == 1 and deltas[0].shape[1]:
            cols = [part_index[_anchor_part(a)] for a in motions[0].morphology.placement.anchor]
            out["placement_delta"] = blend(np.stack(deltas, axis=1), p[..., cols], delta_p, eps,
                                           PLACEMENT_TRACK[1].kind)
        elif any(d is not None for d in deltas):
            out["placement_delta"] = deltas[0] if all(d is not None for d in deltas) else None
    w = blend_weights(p, delta_p, eps)
    legs = w[..., [part_index[f] for f in FEET]]                  # (F, A, 4)
    best = np.argmax(legs, axis=1)                                 # (F, 4)
    contact = np.stack([m.supports.contact for m in motions], axis=1)  # (F, A, 4)
    chosen = np.take_along_axis(contact, best[:, None, :], axis=1)[:, 0]
    first = motions[0]
    sup = SupportPhases(chosen, fps, first.supports.ground_height, dict(first.supports.thresholds))
    md = dict(first.metadata)
    md["blend"] = {"delta_p": float(delta_p), "eps": float(eps), "n_actions": len(motions),
                   "mean_weights": {part: [float(v) for v in w[..., i].mean(axis=0)] for i, part in enumerate(BODY_PARTS)}}
    return replace(first, supports=sup, metadata=md, **out)
