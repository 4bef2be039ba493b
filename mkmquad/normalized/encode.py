"""Encoding a captured motion in the normalized quadruped skeleton (docs/method.md §3.3).

Everything is computed from world positions of the mapped joints (plus, when the source
has joint rotations, the pelvis/bust/head bone rotations to keep those frames rigid with
the bones), so joint tracks and BVH files encode the same way.  The unmapped joints get a
rigid placement (in the morphology) and a per-frame ``placement_delta`` (the rest of their
motion, in their anchor's frame), so decoding gives every source joint back.  Vectorized
over frames.
"""

from __future__ import annotations

import hashlib
import os

import numpy as np

from mkmquad.core.vocabulary import PATTERNS
from mkmquad.core.vocabulary import FEET, FORE
from mkmquad.rigging import QuadrupedRig, check_rig
from mkmquad.core.rotations import quat_from_matrix
from mkmquad.errors import ValidationError
from mkmquad.core.vocabulary import UP
from mkmquad.core.geometry import apply_t, unit
from mkmquad.normalized.model import SPINE_SEGMENTS, NormalizedMotion, rig_roles, role_key
from mkmquad.normalized.morphology import analyse, morphology_from_motion


def pattern_dict(pattern) -> dict | None:
    """A locomotion pattern as a dict with at least ``value`` and ``auto``.

    Accepts None, a pattern name, a dict, or any object with ``to_dict()`` (the
    classifier's ``LocomotionPattern``) or ``value``/``auto`` attributes.
    """
    if pattern is None:
        return None
    if isinstance(pattern, str):
        d = {"value": pattern, "auto": False}
    elif isinstance(pattern, dict):
        d = dict(pattern)
    elif hasattr(pattern, "to_dict"):
        d = dict(pattern.to_dict())
    else:
        d = {"value": getattr(pattern, "value"), "auto": bool(getattr(pattern, "auto", False))}
        if hasattr(pattern, "evidence"):
            d["evidence"] = pattern.evidence
    value = d.get("value")
    if hasattr(value, "value"):  # an Enum
        value = value.value
    if value not in PATTERNS:
        raise ValidationError(f"pattern: expected one of {', '.join(PATTERNS)}, got {value!r}")
    d["value"] = str(value)
    d["auto"] = bool(d.get("auto", False))
    return d


def file_sha256(path) -> str | None:
    """SHA-256 (hex) of a file, None when it cannot be read."""
    try:
        h = hashlib.sha256()
        with open(path, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
        return h.hexdigest()
    except (OSError, TypeError):
        return None


def provenance(motion) -> dict:
    """Source provenance from a Motion's metadata: file name, SHA-256, units, axes."""
    md = motion.metadata or {}
    path = md.get("source")
    out = {
        "file": os.path.basename(path) if path else "",
        "path": str(path) if path else "",
        "sha256": (file_sha256(path) if path else None) or "",
        "format": str(md.get("format") or ""),
        "units": str(md.get("source_units") or "m"),
        "up": str(md.get("source_up") or "y"),
        "units_guessed": bool(md.get("units_guessed", False)),
        "up_guessed": bool(md.get("up_guessed", False)),
        "declared_units": str(md.get("declared_units") or ""),
        "declared_up": str(md.get("declared_up") or ""),
        "n_joints": int(motion.n_joints),
        "n_frames": int(motion.n_frames),
    }
    return out


def _spine_tracks(pos, P, morph, n):
    """``spine_direction (n, 4, 3)`` in the pelvis frame and ``spine_scale (n, 4)``; NaN for a
    segment the rig lacks (a tail tip)."""
    spine_direction = np.full((n, 4, 3), np.nan)
    spine_scale = np.full((n, 4), np.nan)
    for k, (c, p) in enumerate(SPINE_SEGMENTS):
        kc, kp = role_key("spine", c), role_key("spine", p)
        if kc in pos and kp in pos:
            d, length = unit(pos[kc] - pos[kp], fallback=np.array([0.0, 0.0, 1.0]))
            spine_direction[:, k] = apply_t(P, d)
            spine_scale[:, k] = length / morph.spine_lengths[k]
    return spine_direction, spine_scale


def _leg_tracks(pos, P, morph, n):
    """Per foot: link direction and scale, leg direction (pelvis frame), ``s1``, ``s2``, ``s3``."""
    link_direction = np.empty((n, 4, 3))
    link_scale = np.empty((n, 4))
    leg_direction = np.empty((n, 4, 3))
    s1, s2, s3 = (np.empty((n, 4)) for _ in range(3))
    for i, foot in enumerate(FEET):
        top = pos[role_key("spine", "bust" if foot in FORE else "pelvis")]
        R = pos[role_key(foot, "root")]
        W = pos[role_key(foot, "distal")]
        E = pos[role_key(foot, "extremity")]
        d, length = unit(R - top, fallback=np.array([1.0, 0.0, 0.0]))
        link_direction[:, i] = apply_t(P, d)
        link_scale[:, i] = length / morph.link_lengths[i] if morph.link_lengths[i] > 0 else 0.0
        d, limb = unit(E - R, fallback=np.array([0.0, -1.0, 0.0]))
        leg_direction[:, i] = apply_t(P, d)
        s3[:, i] = limb / morph.leg_totals[i]
        s1[:, i] = np.linalg.norm(W - R, axis=-1) / morph.upper_lengths[i]
        s2[:, i] = np.linalg.norm(E - W, axis=-1) / morph.lower_lengths[i]
    return link_direction, link_scale, leg_direction, s1, s2, s3


def encode(motion, rig: QuadrupedRig, supports=None, pattern=None, *, settings: dict | None = None) -> NormalizedMotion:
    """Encode a motion in the normalized skeleton.

    Parameters
    ----------
    motion : mkmquad.core.Motion
        Metres, Y up; world positions are all that is needed.
    rig : QuadrupedRig
        Role mapping of ``motion``'s skeleton (``phalanx`` optional per leg).
    supports : SupportPhases, optional
        Support phases of ``motion`` (same frames); stored as the constraints.  Its
        ``ground_height`` is the ground the root height is measured from.  Default: no
        phases, ground at 0.
    pattern : LocomotionPattern or str or dict, optional
        The locomotion pattern and its evidence.
    settings : dict, optional
        Creation settings to record (thresholds asked for, pattern override, ...).

    Returns
    -------
    NormalizedMotion
        Tracks described in ``mkmquad.normalized.model.TRACKS`` and ``placement_delta``,
        the source morphology (median lengths, rigid placements and their residuals), the
        constraints and pattern, and provenance metadata.
    """
    from mkmquad import __version__
    from mkmquad.core.contact import SupportPhases

    check_rig(rig)
    if tuple(rig.names) != tuple(motion.names):
        raise ValidationError("rig: expected a rig mapped on this motion's skeleton (joint names differ)")
    n = motion.n_frames
    if supports is None:
        supports = SupportPhases(np.zeros((n, 4), bool), motion.fps, 0.0, {})
    if supports.n_frames != n:
        raise ValidationError(f"supports: expected {n} frames, got {supports.n_frames}")
    roles = rig_roles(rig)
    an = analyse(motion, roles)
    morph = morphology_from_motion(motion, roles, an)
    pos, P = an.pos, an.P
    g = float(supports.ground_height)
    root_position = (pos["spine/pelvis"] - g * UP) / morph.leg_length
    root_orientation = quat_from_matrix(P)
    bust_orientation = quat_from_matrix(np.swapaxes(P, -1, -2) @ an.B)
    head_orientation = quat_from_matrix(np.swapaxes(P, -1, -2) @ an.H)

    spine_direction, spine_scale = _spine_tracks(pos, P, morph, n)
    link_direction, link_scale, leg_direction, s1, s2, s3 = _leg_tracks(pos, P, morph, n)

    meta = {
        "tool_version": __version__,
        "source": provenance(motion),
        "settings": dict(settings or {}),
        "frames": dict(an.frame_source),
    }
    nm = NormalizedMotion(
        fps=float(motion.fps), root_position=root_position, root_orientation=root_orientation,
        bust_orientation=bust_orientation, head_orientation=head_orientation,
        spine_direction=spine_direction, spine_scale=spine_scale,
        link_direction=link_direction, link_scale=link_scale, leg_direction=leg_direction,
        s1=s1, s2=s2, s3=s3, plane_wrist=an.local_normals["distal"], plane_mid=an.local_normals["mid"],
        plane_phalanx=an.local_normals["phalanx"], ground_height=g, morphology=morph,
        supports=supports, pattern=pattern_dict(pattern), metadata=meta)
    return _with_placement_tracks(nm, motion)


#: a joint whose rigid placement is within this many leg lengths of the captured joint on
#: every frame stores a zero delta (exactly rigid: the track compresses to nothing)
DELTA_ZERO = 1e-12


def _with_placement_tracks(nm, motion):
    """Add the per-frame ``placement_delta`` of the unmapped joints, and record each one's
    rigid-placement RMS residual (over at most 2000 evenly spaced frames).

    Both come from one decoding of the motion on its own morphology without the track:
    the delta is computed with exactly the bases and anchor frames decoding uses, so
    adding it back gives the captured joint to rounding.
    """
    from dataclasses import replace
    from mkmquad.core.geometry import sample_frames
    from mkmquad.normalized.decode import _decode, placement_bases
    morph = nm.morphology
    pl = morph.placement
    n = nm.n_frames
    if not len(pl):
        return replace(nm, placement_delta=np.zeros((n, 0, 3)))
    dec = _decode(replace(nm, placement_delta=None), None, False)
    rigid, skel = dec["positions"], dec["skeleton"]
    P, B, H = dec["frames"]
    idx = sample_frames(n, 2000)
    captured = {name: motion.positions[:, motion.skeleton.index(name)] for name in pl.joints}
    res = []
    for name in pl.joints:
        d = rigid[idx, skel.index(name)] - captured[name][idx]
        res.append(float(np.sqrt(np.mean(np.sum(d * d, axis=-1)))))
    delta = np.zeros((n, len(pl), 3))
    for k, base, frame in placement_bases(morph, dec["pos"], P, B, H, dec["normals"]):
        d = (apply_t(frame, captured[pl.joints[k]] - base) - pl.offset[k]) / morph.leg_length
        d = np.where(np.isfinite(d), d, 0.0)
        if np.abs(d).max() > DELTA_ZERO:
            delta[:, k] = d
    morph = replace(morph, placement=replace(pl, residual=np.asarray(res)))
    return replace(nm, morphology=morph, placement_delta=delta)
