"""Locomotion pattern (docs/method.md §3.2): which part of the foot stands on the ground.

During the detected support phases, look at the phalanx joint and the wrist/ankle:

* both under ``h`` (the support height threshold) -> **plantigrade**;
* only the phalanx joint under ``h`` -> **digitigrade**;
* otherwise -> **unguligrade**.

"Under h" is decided over the support frames pooled over the four feet: a joint is on the
ground when it is below ``h`` in at least ``ON_GROUND_FRACTION`` of them (a plantigrade
heel lifts before the toes at the end of each stance, so "all frames" would be too strict).

Rigs without a phalanx joint (wrist/ankle -> toe tip) cannot show the phalanx joint, so:
the wrist under ``h`` still means plantigrade; otherwise the straight distal segment
wrist -> extremity decides.  A digitigrade foot lays its digits flat and raises the
metapodial, so that segment rises at a moderate angle (35-55 degrees for a dog or a cat);
an ungulate stands on the tip of a near-vertical cannon and pastern (70-85 degrees).
Median elevation below ``DIGITIGRADE_MAX_ELEVATION`` -> digitigrade, else unguligrade.
The evidence says which rule was used.  The rules are documented in ``docs/supports.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mkmquad.core.contact import SupportPhases
from mkmquad.rigging import QuadrupedRig, check_rig
from mkmquad.core.vocabulary import FEET, PATTERNS
from mkmquad.errors import Notice, RigError, ValidationError

#: a joint is "under h" when it is below h in at least this fraction of support frames
ON_GROUND_FRACTION = 0.5
#: digitigrade / unguligrade boundary for the wrist -> extremity elevation (degrees), rigs
#: without a phalanx joint
DIGITIGRADE_MAX_ELEVATION = 60.0


@dataclass(frozen=True)
class LocomotionPattern:
    """The locomotion pattern of a motion.

    Attributes
    ----------
    value : str
        ``plantigrade``, ``digitigrade`` or ``unguligrade``.
    auto : bool
        False when the user imposed it (``override``).
    evidence : dict
        ``wrist_under_h`` / ``phalanx_under_h`` ``{foot: fraction of its support frames
        the joint was below h, or None}``, ``has_phalanx`` ``{foot: bool}``,
        ``distal_elevation_deg`` ``{foot: median elevation of wrist -> extremity over its
        support frames, or None}``, ``support_frames`` ``{foot: n}``, ``pooled``
        (the same fractions over all feet), ``height`` (h, m), ``basis`` (which joints
        decided) and ``rule`` (text); ``anatomy`` (:mod:`mkmquad.analysis.anatomy`: the
        per-foot segment angles, proportions and votes that decide the value).
    confidence : float
        Share of the anatomical votes that agree with the value (0..1).
    warnings : tuple of str
        ``uncertain`` when the confidence is below ``anatomy.CONFIDENT``.
    """

    value: str
    auto: bool = True
    evidence: dict = field(default_factory=dict)
    confidence: float = 1.0
    warnings: tuple = ()

    def to_dict(self) -> dict:
        """``{"value", "auto", "confidence", "evidence"}`` (CLI JSON)."""
        return {"value": self.value, "auto": self.auto, "confidence": self.confidence,
                "evidence": self.evidence}


def _index(motion, name) -> int:
    if name not in motion.skeleton:
        raise RigError(f"quadruped rig: joint {name!r} is not in the motion's skeleton")
    return motion.skeleton.index(name)


def _fraction(num, den):
    return None if den == 0 else float(num) / float(den)


def check_pattern(value) -> str:
    """A pattern name, or ValidationError listing the valid ones."""
    if value not in PATTERNS:
        raise ValidationError(f"pattern: expected one of {', '.join(PATTERNS)}, got {value!r}")
    return value


#: the rule, as the evidence states it
RULE = ("during support, pooled over the feet: wrist/ankle and phalanx joint under h in "
        f">= {ON_GROUND_FRACTION:g} of the frames -> plantigrade; phalanx joint only -> "
        "digitigrade; otherwise unguligrade. Without a phalanx joint: wrist under h -> "
        f"plantigrade, else wrist->extremity elevation < {DIGITIGRADE_MAX_ELEVATION:g} deg -> "
        "digitigrade, else unguligrade")


def _decide(n_support, has, wrist_down, phal_pooled, elev_pooled):
    """``(pattern, basis)`` from the pooled evidence (docs/supports.md section 6)."""
    any_phalanx = any(has.values())
    if n_support == 0:
        return "unguligrade", "no support frames: nothing was under h (rule's 'otherwise')"
    if any_phalanx:
        phal_down = phal_pooled is not None and phal_pooled >= ON_GROUND_FRACTION
        basis = "phalanx joint and wrist/ankle heights during support"
        if not all(has.values()):
            basis += f" (phalanx joint on {', '.join(f for f in FEET if has[f])} only)"
        if wrist_down and phal_down:
            return "plantigrade", basis
        if phal_down:
            return "digitigrade", basis
        if wrist_down:
            basis += "; wrist under h but phalanx joint not: inconsistent rig, rule's 'otherwise'"
        return "unguligrade", basis
    basis = ("no phalanx joint: wrist/ankle height during support, then the elevation of "
             f"wrist -> extremity (< {DIGITIGRADE_MAX_ELEVATION:g} deg digitigrade)")
    if wrist_down:
        return "plantigrade", basis
    if elev_pooled is not None and elev_pooled < DIGITIGRADE_MAX_ELEVATION:
        return "digitigrade", basis
    return "unguligrade", basis


def _height_evidence(motion, rig, contact, h, g):
    """Per foot, over its support frames: the share with the wrist/ankle and the phalanx joint
    under ``h`` above ``g``, the median elevation of wrist -> extremity, whether the foot
    has a phalanx joint, its support frames; the pooled counts; the pooled median elevation
    of the feet without a phalanx joint (None without any)."""
    pos = motion.positions
    wrist_under, phal_under, elev, has, n_sup = {}, {}, {}, {}, {}
    tot = {"support": 0, "distal": 0, "phal_support": 0, "phal": 0}
    angles_nophal = []
    for k, foot in enumerate(FEET):
        leg = rig.legs[foot]
        sup = contact[:, k]
        n = int(sup.sum())
        n_sup[foot] = n
        w = pos[:, _index(motion, leg["distal"])]
        e = pos[:, _index(motion, leg["extremity"])]
        wu = (w[sup, 1] - g) < h
        wrist_under[foot] = _fraction(wu.sum(), n)
        tot["support"] += n
        tot["distal"] += int(wu.sum())
        has[foot] = "phalanx" in leg
        if has[foot]:
            p = pos[:, _index(motion, leg["phalanx"])]
            pu = (p[sup, 1] - g) < h
            phal_under[foot] = _fraction(pu.sum(), n)
            tot["phal_support"] += n
            tot["phal"] += int(pu.sum())
        else:
            phal_under[foot] = None
        d = w[sup] - e[sup]
        ang = np.degrees(np.arctan2(d[:, 1], np.linalg.norm(d[:, [0, 2]], axis=1)))
        elev[foot] = float(np.median(ang)) if n else None
        if not has[foot]:
            angles_nophal.append(ang)
    elev_pooled = float(np.median(np.concatenate(angles_nophal))) if angles_nophal and \
        sum(a.size for a in angles_nophal) else None
    return wrist_under, phal_under, elev, has, n_sup, tot, elev_pooled


def classify_pattern(motion, rig: QuadrupedRig, supports: SupportPhases, *, override=None) -> LocomotionPattern:
    """Locomotion pattern from the joints on the ground during support.

    Parameters
    ----------
    motion : Motion
        ``positions (F, J, 3)``, metres, Y up.
    rig : QuadrupedRig
    supports : SupportPhases
        From :func:`mkmquad.analysis.supports.detect`: its ``contact (F, 4)``,
        ``ground_height`` and ``thresholds["height"]`` (h) are used.
    override : str, optional
        Impose the pattern (``auto`` False); the evidence is still computed.

    Returns
    -------
    LocomotionPattern
    """
    check_rig(rig)
    if override is not None:
        check_pattern(override)
    contact = np.asarray(supports.contact, dtype=bool)
    if contact.shape != (motion.n_frames, 4):
        raise ValidationError(f"supports: expected contact of shape ({motion.n_frames}, 4), "
                              f"got {contact.shape}")
    h = supports.thresholds.get("height")
    if h is None or not np.isfinite(h) or h <= 0:
        raise ValidationError(f"supports: expected a positive height threshold, got {h!r}")
    wrist_under, phal_under, elev, has, n_sup, tot, elev_pooled = _height_evidence(
        motion, rig, contact, float(h), float(supports.ground_height))
    wrist_pooled = _fraction(tot["distal"], tot["support"])
    phal_pooled = _fraction(tot["phal"], tot["phal_support"])
    wrist_down = wrist_pooled is not None and wrist_pooled >= ON_GROUND_FRACTION
    value, basis = _decide(tot["support"], has, wrist_down, phal_pooled, elev_pooled)
    evidence = {
        "wrist_under_h": wrist_under,
        "phalanx_under_h": phal_under,
        "has_phalanx": has,
        "distal_elevation_deg": elev,
        "support_frames": n_sup,
        "pooled": {"wrist_under_h": wrist_pooled, "phalanx_under_h": phal_pooled,
                   "distal_elevation_deg": elev_pooled},
        "height": float(h),
        "on_ground_fraction": ON_GROUND_FRACTION,
        "detected": value,
        "basis": basis,
        "rule": RULE,
    }
    # the value comes from how the distal segments lie during locomotion supports
    # (mkmquad.analysis.anatomy); the height rule above stays as evidence
    from mkmquad.analysis.anatomy import CONFIDENT, classify_anatomy
    value, confidence, anat = classify_anatomy(motion, rig, supports)
    evidence["height_rule"] = evidence["detected"]
    evidence["detected"] = value
    evidence["anatomy"] = anat
    evidence["basis"] = (f"{evidence['basis']}; value from the anatomy: distal segment angles and "
                         "proportions during locomotion supports")
    warnings = ()
    if confidence < CONFIDENT:
        votes = ", ".join(f"{k} {v}" for k, v in anat["votes"].items() if v)
        warnings = (Notice(f"locomotion pattern {value} is uncertain (confidence {confidence:.2f}; votes {votes})",
                           hint="pattern"),)
    if override is not None:
        return LocomotionPattern(override, False, evidence, confidence, warnings)
    return LocomotionPattern(value, True, evidence, confidence, warnings)
