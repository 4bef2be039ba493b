"""The synth job: animal + gait + options -> Motion and its exact ground truth.

Construction, vectorized over frames (loops run over the four feet and the joints):

1. **Timing.** The gait's Hildebrand table gives, for every frame, whether each foot is in
   support, which stance it is in and how far through it (:func:`gaits.schedule`).  This
   contact mask *is* the ground truth; nothing is detected afterwards.
2. **Body.** The pelvis travels along a straight line (or a circle with ``turn``) at the
   gait speed.  The shoulder and hip joints are given target heights (standing height,
   lowered when a long stance needs it, minus a gait bounce); the back (pelvis -> spine ->
   bust, two rigid bones) is pitched in closed form to meet both, with a spine flexion for
   the bounding gaits.  Hips, tail base and hip joints are rigid in the pelvis frame;
   neck base, scapulae and shoulder joints rigid in the bust frame -- so every bone keeps its
   length and every joint with several children moves them rigidly, which is what the BVH
   writer needs to reproduce the positions exactly.
3. **Feet.** A stance's footprint is under the root at mid-stance (the wrist under the
   shoulder).  In stance the extremity stays on its footprint (exactly: the same numbers
   every frame) and the distal chain takes the pattern's posture, rolling about the
   phalanx joint (digitigrade) or the hoof tip (unguligrade); a plantigrade foot lies flat
   and still.  In swing the extremity follows a smooth arc to the next footprint while the
   distal joints flex.
4. **Legs.** Elbow / knee by the analytic sphere intersection (:mod:`legs`), elbows bending
   backwards, knees (stifles) forwards.
"""

from __future__ import annotations

import json
import os
import re
from dataclasses import dataclass, field

import numpy as np

from mkmquad import __version__
from mkmquad.core.contact import SupportPhases
from mkmquad.core.jsonable import json_default
from mkmquad.core.motion import Motion, UNIT_SCALE
from mkmquad.core.rotations import check_order
from mkmquad.core.skeleton import Skeleton
from mkmquad.errors import ValidationError
import mkmquad.synth.legs as L
from mkmquad.core.vocabulary import FEET, FORE, LEG_ROLES, UP
from mkmquad.synth.animals import AnimalMorphology, get_animal, joint_names, rig_truth, stance_roll_of
from mkmquad.synth.gaits import GAITS, Gait, events, get_gait, schedule, stride_parameters

#: |root - wrist| allowed during stance as a fraction of humerus+radius (femur+tibia): the
#: body height is chosen with REACH_PLAN, frames beyond REACH_FAIL are an error.
REACH_PLAN = 0.985
REACH_FAIL = 0.9995
#: smallest mid-stance |root - wrist| / (humerus+radius) accepted when a long stance forces
#: the body down (below it the animal would crawl: lower the speed instead).
MIN_CROUCH = 0.55
#: without a given stride period, strides are shortened so the body stays at least this
#: fraction of its standing height.
AUTO_CROUCH = 0.93
#: ... but never below this fraction of the relative-stride period (else: too fast).
MIN_SHORTENING = 0.6
FORMAT = "mkmquad-synth-expected"
#: leg role -> its word in the document's ``planted``, ``on_ground`` and ``stance_heights``,
#: which name the distal joint ``wrist`` on all four legs (docs/synth.md, "Output")
TRUTH_ROLE_WORDS = {r: "wrist" if r == "distal" else r for r in LEG_ROLES}
FORMAT_VERSION = 1


@dataclass
class SynthResult:
    """A synthesized motion and its truth.

    Attributes
    ----------
    motion : Motion
        Metres, Y up; animal walking along +Z (heading turns with ``turn``).
    contact : ndarray of bool, shape (F, 4)
        Imposed support per foot, ``FEET`` order.
    truth : dict
        The ``.expected.json`` document, without the file-writing fields (units, up ...).
    keys : tuple of str
        Skeleton key of each joint (``pelvis``, ``LF.distal`` ...), naming-scheme free.
    morphology : AnimalMorphology
    gait : Gait
    noiseless_positions : ndarray, shape (F, J, 3)
        Positions before ``noise`` was added (equal to ``motion.positions`` without noise).
    """

    motion: Motion
    contact: np.ndarray
    truth: dict
    keys: tuple
    morphology: AnimalMorphology
    gait: Gait
    noiseless_positions: np.ndarray = field(repr=False, default=None)

    def index(self, key: str) -> int:
        return self.keys.index(key)


# --------------------------------------------------------------------------- geometry

class _Geometry:
    """Rigid offsets of the body (bust / pelvis frames: x left, y up, z forward)."""

    def __init__(self, m: AnimalMorphology):
        self.m = m
        self.a = self.b = m.back / 2.0
        sc = np.radians(m.scapula_angle)
        self.scap_top = {"LF": np.array([m.width / 2, 0.0, 0.0]), "RF": np.array([-m.width / 2, 0.0, 0.0])}
        scap = m.fore_scapula * np.array([0.0, -np.sin(sc), np.cos(sc)])
        self.shoulder = {f: self.scap_top[f] + scap for f in FORE}
        # Hip joints level with the pelvis root, so the hip height is the pelvis height
        # whatever the pitch.
        self.hip = {"LH": np.array([m.width / 2, 0.0, 0.0]), "RH": np.array([-m.width / 2, 0.0, 0.0])}
        self.spine = np.array([0.0, 0.0, self.a])
        self.neck_base = np.array([0.0, 0.0, 0.12 * m.neck])
        self.tail_base = np.array([0.0, 0.05 * m.back, -0.15 * m.back])

    def foot(self, m: AnimalMorphology, f: str, phalanx: bool):
        """Distal chain of foot ``f``: lengths, stance elevations, roll, swing flex (from the extremity up)."""
        fore = f in FORE
        lengths = np.array(m.distal(fore))
        theta0 = np.array(m.distal_angles(fore), dtype=np.float64)
        roll = np.array(stance_roll_of(m.pattern, m.stance_roll))
        flex = np.array(m.distal_flex(fore), dtype=np.float64)
        if not phalanx:
            # One rigid segment: the stance posture's chord; it rolls about the extremity
            # (unless plantigrade) and flexes as the metapodial would.
            length, elev = L.chord(lengths, theta0)
            r = 0.0 if m.pattern == "plantigrade" else m.stance_roll
            lengths, theta0, roll, flex = np.array([length]), np.array([elev]), np.array([r]), flex[1:]
        return lengths, theta0, roll, flex


def _stance_angles(theta0, roll, u):
    """Elevations (N, S) over stance progress u (N,): a linear roll, wrist back at touchdown."""
    return theta0[None, :] + roll[None, :] * (2.0 * np.asarray(u)[:, None] - 1.0)


def _ease(s):
    """0 -> 1 with zero slope at both ends (distal angles through swing)."""
    return 0.5 * (1.0 - np.cos(np.pi * s))


def _travel(s, duty):
    """Horizontal swing travel 0 -> 1 over swing progress ``s``.

    The slope at both ends is ``1 - duty``: in the world the foot leaves and lands moving
    at the body's speed, so relative to the root it never goes further back than at
    lift-off nor further ahead than at touchdown, and the stance extremes bound the leg's
    reach.  (A foot easing off and on with zero world speed would lag behind the root
    right after lift-off and wait ahead of it before touchdown, out of reach.)
    """
    return s - duty * np.sin(2.0 * np.pi * s) / (2.0 * np.pi)


# --------------------------------------------------------------------------- the body

class _Body:
    """Closed-form body trajectory at any times (not only frames)."""

    def __init__(self, geo: _Geometry, gait: Gait, period, speed, turn, h_shoulder, h_hip, t0=0.0):
        # Times given to the body are gait-clock times; the path (position, heading) runs on
        # clip time = gait time + t0, so frame 0 is at the origin heading +Z.
        self.geo, self.gait, self.T, self.v, self.t0 = geo, gait, float(period), float(speed), float(t0)
        self.omega = np.radians(turn)
        self.h_s, self.h_h = float(h_shoulder), float(h_hip)
        m = geo.m
        self.dip_s = gait.bounce * (m.fore_humerus + m.fore_radius)
        self.dip_h = gait.bounce * (m.hind_femur + m.hind_tibia)

    def _load(self, t):
        """Girdle loads (N,) fore, hind in [0, 1]."""
        g = self.gait
        if g.bounce_mode == "breath":
            x = 0.5 * (1.0 - np.cos(2.0 * np.pi * t / self.T))
            return x, x
        sch = schedule(g, self.T, t)
        w = np.where(sch.contact, np.sin(np.pi * sch.progress) ** 2, 0.0)
        fore, hind = w[:, :2].mean(axis=1), w[:, 2:].mean(axis=1)
        if g.bounce_mode == "walk":
            return 1.0 - fore, 1.0 - hind
        return fore, hind

    def __call__(self, t):
        """Body state at gait-clock times ``t`` (N,).

        Returns
        -------
        dict
            ``heading`` (N, 3) horizontal unit forward; ``pelvis``, ``spine``, ``bust``
            (N, 3) positions; ``rot_p``, ``rot_b`` (N, 3, 3) pelvis and bust frames (columns
            left, up, forward).
        """
        t = np.asarray(t, dtype=np.float64).reshape(-1)
        geo, m = self.geo, self.geo.m
        n = t.size
        clip = t + self.t0
        psi = self.omega * clip
        heading = np.stack([np.sin(psi), np.zeros(n), np.cos(psi)], axis=1)
        left = np.stack([np.cos(psi), np.zeros(n), -np.sin(psi)], axis=1)
        if abs(self.omega) < 1e-12:
            ground = np.stack([np.zeros(n), np.zeros(n), self.v * clip], axis=1)
        else:
            r = self.v / self.omega
            ground = np.stack([r * (1.0 - np.cos(psi)), np.zeros(n), r * np.sin(psi)], axis=1)
        load_f, load_h = self._load(t)
        y_s = self.h_s - self.dip_s * load_f
        y_h = self.h_h - self.dip_h * load_h
        # Spine flexion: most flexed (back arched, girdles gathered) at hind touchdown.
        hind_td = 0.5 * (self.gait.phase_of("LH") + self.gait.phase_of("RH"))
        flex = -np.radians(self.gait.spine_flex) * np.cos(2.0 * np.pi * (t / self.T - hind_td))
        # Pitch phi of the pelvis such that the shoulder joint is at y_s when the pelvis
        # (= hip height) is at y_h:  a sin(phi) + R2 sin(phi + flex + d2) = y_s - y_h.
        s_off = geo.shoulder["LF"]
        r2 = np.hypot(self.geo.b + s_off[2], s_off[1])
        d2 = np.arctan2(s_off[1], self.geo.b + s_off[2])
        A = self.geo.a + r2 * np.cos(flex + d2)
        B = r2 * np.sin(flex + d2)
        C = y_s - y_h
        R = np.hypot(A, B)
        if np.any(np.abs(C) > R * 0.999):
            raise ValidationError(f"{m.name}: the back ({m.back} m) is too short for the height difference "
                                  f"between shoulders and hips ({float(np.max(np.abs(C))):.3f} m)")
        phi = np.arcsin(C / R) - np.arctan2(B, A)
        pelvis = ground + y_h[:, None] * UP
        rot_p = _frame(heading, left, phi)
        rot_b = _frame(heading, left, phi + flex)
        spine = pelvis + rot_p @ geo.spine
        bust = spine + self.geo.b * rot_b[:, :, 2]
        return {"t": t, "heading": heading, "pelvis": pelvis, "rot_p": rot_p, "spine": spine,
                "bust": bust, "rot_b": rot_b}

    def root(self, state, foot):
        """World position (N, 3) of the shoulder joint (fore) or hip joint (hind)."""
        if foot in FORE:
            return state["bust"] + state["rot_b"] @ self.geo.shoulder[foot]
        return state["pelvis"] + state["rot_p"] @ self.geo.hip[foot]


def _frame(heading, left, pitch):
    """Rotation matrices (N, 3, 3), columns (left, up, forward), forward pitched up by ``pitch``."""
    c, s = np.cos(pitch)[:, None], np.sin(pitch)[:, None]
    fwd = c * heading + s * UP
    up = -s * heading + c * UP
    return np.stack([left, up, fwd], axis=-1)


# --------------------------------------------------------------------------- heights

def _root_heights(m: AnimalMorphology, geo: _Geometry, gait: Gait, stride: dict, phalanx: bool):
    """Standing and gait root heights (shoulder, hip) and the standing hip height."""
    out = {}
    for girdle, fore, foot in (("fore", True, "LF"), ("hind", False, "LH")):
        lengths, theta0, roll, _ = geo.foot(m, foot, phalanx)
        l_up = float(sum(m.upper(fore)))
        wrist_h = float(np.sum(lengths * np.sin(np.radians(theta0))))
        stand = wrist_h + m.extension * l_up
        if gait.is_stand:
            out[girdle] = (stand, stand)
            continue
        duty = max(gait.duty_of(f) for f in ((("LF", "RF") if fore else ("LH", "RH"))))
        stance_len = stride["speed"] * stride["period"] * duty
        h_max, wrist_u = L.max_root_height(l_up, stance_len, lengths,
                                           lambda u: _stance_angles(theta0, roll, u), margin=REACH_PLAN)
        if not np.isfinite(h_max) or h_max - float(np.max(wrist_u)) < MIN_CROUCH * l_up:
            raise ValidationError(
                f"{m.name} {gait.name}: a {girdle} stance of {stance_len:.3f} m ({stride['speed']:.2f} m/s x "
                f"{stride['period']:.3f} s x duty {duty:g}) is out of reach of the {girdle} legs "
                f"({l_up:.3f} m upper leg)", hint="shorter_stance")
        out[girdle] = (stand, min(stand, h_max))
    return out


def _longest_period(m, geo, gait, speed, phalanx, stand_heights):
    """Longest stride period (s) whose stances keep both girdles above AUTO_CROUCH of standing."""
    cap = np.inf
    if speed <= 0:
        return cap
    for girdle, fore, foot in (("fore", True, "LF"), ("hind", False, "LH")):
        lengths, theta0, roll, _ = geo.foot(m, foot, phalanx)
        l_up = float(sum(m.upper(fore)))
        target = AUTO_CROUCH * stand_heights[girdle][0]

        def ok(stance_len):
            h, _ = L.max_root_height(l_up, stance_len, lengths,
                                     lambda u: _stance_angles(theta0, roll, u), margin=REACH_PLAN)
            return h >= target

        lo, hi = 0.0, 2.0 * l_up
        for _ in range(50):  # bisection on the stance length (h_max decreases with it)
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if ok(mid) else (lo, mid)
        duty = max(gait.duty_of(f) for f in ((("LF", "RF") if fore else ("LH", "RH"))))
        cap = min(cap, lo / (speed * duty))
    return cap


# --------------------------------------------------------------------------- the job

#: the contact rule written into the truth (the definition the footfalls obey)
CONTACT_RULE = ("frame i is in support iff touchdown <= i/fps < liftoff (stride-fraction "
                "tolerance 1e-9); touchdown of foot f at clock_offset + (k + touchdown_phase[f]) * "
                "stride_period, liftoff duty_factor[f] * stride_period later (events: seconds)")


def _check_options(fps, noise, turn) -> None:
    if not (isinstance(fps, (int, float)) and np.isfinite(fps) and fps > 0):
        raise ValidationError(f"fps: expected a positive number, got {fps!r}")
    if not (np.isfinite(noise) and noise >= 0):
        raise ValidationError(f"noise: expected a standard deviation >= 0 (m), got {noise!r}")
    if not np.isfinite(turn) or abs(turn) > 360:
        raise ValidationError(f"turn: expected degrees per second in [-360, 360], got {turn!r}")


def _stride(m, geo, g, stand_heights, speed, froude, period, fps, phalanx):
    """The stride (speed, Froude number, period, length; ``adjusted`` when shortened for
    reach) and its whole number of frames."""
    stride = stride_parameters(g, stand_heights["hind"][0], speed, froude, period)
    stride["adjusted"] = False
    if period is None and not g.is_stand:
        # "Choose the stride accordingly": when the relative stride length would need a
        # crouch deeper than AUTO_CROUCH, take shorter, quicker strides at the same speed.
        t_cap = _longest_period(m, geo, g, stride["speed"], phalanx, stand_heights)
        if stride["period"] > t_cap:
            if t_cap < MIN_SHORTENING * stride["period"]:
                raise ValidationError(
                    f"{m.name} {g.name} at {stride['speed']:.2f} m/s: the legs reach only strides of "
                    f"{t_cap * stride['speed']:.2f} m ({t_cap:.3f} s), far below the "
                    f"{stride['stride_length']:.2f} m this speed calls for", hint="slower_or_period")
            stride.update(period=t_cap, adjusted=True)
    per_stride = max(2, int(round(stride["period"] * fps)))
    if stride["adjusted"] and per_stride / fps > stride["period"]:
        per_stride = max(2, int(np.floor(stride["period"] * fps)))
    stride["period"] = per_stride / fps
    stride["stride_length"] = stride["speed"] * stride["period"]
    if not g.is_stand:
        # Every stance and every swing must cover a couple of frames, or the truth cannot be
        # seen in the motion.
        short = min(min(d, 1.0 - d) for d in g.duty) * per_stride
        if short < 2.0:
            raise ValidationError(f"{g.name} at {fps:g} fps: a stride of {per_stride} frames leaves "
                                  f"{short:.1f} frames to the shortest stance or swing (expected >= 2)",
                                  hint="more_frames_per_stride")
    return stride, per_stride


def _n_frames(g, strides, duration, fps, per_stride) -> int:
    if strides is not None and duration is not None:
        raise ValidationError("strides and duration: expected one, not both", hint="strides_or_duration")
    if duration is not None:
        if not (np.isfinite(duration) and duration > 0):
            raise ValidationError(f"duration: expected a positive number of seconds, got {duration!r}")
        n_frames = int(round(duration * fps))
    else:
        n = (1.0 if g.is_stand else 3.0) if strides is None else float(strides)
        if not (np.isfinite(n) and n > 0):
            raise ValidationError(f"strides: expected a positive number, got {strides!r}")
        n_frames = int(round(n * per_stride))
    if not 1 <= n_frames <= 1_000_000:
        raise ValidationError(f"expected between 1 and 1000000 frames, got {n_frames}")
    return n_frames


def _noisy(pos, noise, seed, keys, parents, offsets):
    """``pos`` with seeded Gaussian noise; end sites keep their rest distance to their parent."""
    rng = np.random.default_rng(seed)
    pos = pos + rng.normal(0.0, noise, size=pos.shape)
    # A BVH End Site has no channels: it stays at its rest distance from its parent.  Keep
    # only the direction part of their noise, so the Motion is what the file holds.
    for j, key in enumerate(keys):
        if key in ("head_end", "tail_end") or key.endswith(".extremity"):
            p = parents[j]
            d = pos[:, j] - pos[:, p]
            pos[:, j] = pos[:, p] + d * (np.linalg.norm(offsets[j]) / np.linalg.norm(d, axis=1))[:, None]
    return pos


def _gait_parameters(g, stride, per_stride, n_frames) -> dict:
    return {**g.to_dict(), "stride_period": stride["period"],
            "stride_frequency": 1.0 / stride["period"] if stride["period"] else None,
            "stride_length": stride["stride_length"], "froude": stride["froude"],
            "frames_per_stride": per_stride,
            "stride_shortened_for_reach": bool(stride["adjusted"]),
            "strides": n_frames / per_stride}


def _rest_offsets(m, geo, keys, parents, stand_heights, phalanx):
    """Offsets ``(J, 3)`` of the rest pose: the standing posture at the origin, heading +Z."""
    rest_body = _Body(geo, GAITS["stand"], 2.0, 0.0, 0.0, stand_heights["fore"][0], stand_heights["hind"][0])
    rest, _, _, _ = _pose(m, geo, GAITS["stand"], rest_body, keys, np.zeros(1), phalanx)
    rest = rest[0]
    return rest - np.where(parents[:, None] >= 0, rest[np.maximum(parents, 0)], 0.0)


def _truth(m, g, supports, n_frames, stride, per_stride, t0, keys, jnames, *, custom_timing, names, phalanx,
           stance_info, pulls, stand_heights, heights, turn, noise, seed) -> dict:
    """The ``.expected.json`` document of a generated motion (docs/synth.md, "Output")."""
    fps = supports.fps
    return {
        "format": FORMAT, "format_version": FORMAT_VERSION, "mkmquad_version": __version__,
        # With --duty/--phases the timing is no longer the preset's: which gait it is then is
        # not known by construction, so the truth says null (the preset stays on record).
        "animal": m.name, "gait": None if custom_timing else g.name,
        "gait_preset": g.name, "pattern": m.pattern,
        "fps": float(fps), "n_frames": int(n_frames), "duration": n_frames / fps,
        "speed": float(stride["speed"]),
        "feet": supports.feet_dict(),
        "contact_rule": CONTACT_RULE,
        "gait_parameters": _gait_parameters(g, stride, per_stride, n_frames),
        "clock_offset": t0,
        "events": {f: [[a + t0, b + t0] for a, b in ev]
                   for f, ev in events(g, stride["period"], n_frames / fps - t0, -t0).items()},
        "rig": rig_truth(keys, jnames),
        "phalanx": bool(phalanx),
        "names": names,
        "planted": _planted_roles(m.pattern, phalanx),
        "on_ground": _planted_roles(m.pattern, phalanx),
        "stance_heights": stance_info,
        # swing frames where the foot had to be pulled towards the root to stay in reach
        # (off the documented arc); 0 for every preset
        "swing_reach_pulls": pulls,
        "heights": {"standing_hip": stand_heights["hind"][0], "standing_shoulder": stand_heights["fore"][0],
                    "shoulder": heights["fore"][1], "hip": heights["hind"][1]},
        "morphology": m.to_dict(),
        "turn": float(turn), "noise": float(noise), "seed": int(seed),
        "heading": "+Z at frame 0, left = +X (metres, Y up inside mkmquad)",
    }


def synthesize(animal: str = "dog", gait: str = "trot", *, fps: float = 60.0, strides=None, duration=None,
               speed=None, froude=None, period=None, duty=None, phases=None, names: str = "mixamo",
               phalanx: bool = True, overrides=None, pattern=None, scale: float = 1.0,
               noise: float = 0.0, seed: int = 0, turn: float = 0.0) -> SynthResult:
    """Generate a quadruped gait with its ground truth.

    Parameters
    ----------
    animal : str
        A preset of :data:`mkmquad.synth.animals.ANIMALS`.
    gait : str
        A preset of :data:`mkmquad.synth.gaits.GAITS`.
    fps : float
        Frame rate.
    strides, duration : float, optional
        Length of the clip: a number of strides (default 3; 1 sway period for ``stand``) or
        seconds; not both.  Frames: ``round(strides * frames_per_stride)`` or
        ``round(duration * fps)``.
    speed, froude : float, optional
        Forward speed (m/s) or Froude number (default: the gait's).
    period : float, optional
        Stride period (s); default from the relative stride length.  Rounded to a whole
        number of frames so the clip loops.
    duty, phases : sequence of float, optional
        Hildebrand overrides (see :func:`gaits.get_gait`).
    names : {'mixamo', 'unreal', 'generic'}
        Joint naming scheme.
    phalanx : bool
        Build the phalanx joints (else legs end wrist -> toe tip).
    overrides : dict, optional
        AnimalMorphology overrides ``{field: value}``.
    pattern : str, optional
        Another locomotion pattern for the animal (its posture defaults).
    scale : float
        Multiplies every length of the animal.
    noise : float
        Standard deviation (m) of Gaussian noise added to every joint position, every frame
        (seeded; the truth is unchanged, bones no longer rigid).  End sites (extremities,
        nose, tail tip) keep their rest distance to their parent, as a BVH End Site must:
        only the direction of their bone is jittered.
    seed : int
        Seed of the noise.
    turn : float
        Yaw rate (degrees per second, positive = to the left, +X).

    Returns
    -------
    SynthResult
    """
    m, g = get_animal(animal, overrides, pattern, scale), get_gait(gait, duty, phases)
    _check_options(fps, noise, turn)
    keys, jnames, parents = joint_names(names, phalanx)
    geo = _Geometry(m)
    # Standing hip height sets the Froude number (Alexander & Jayes use the hip height).
    stand_heights = _root_heights(m, geo, GAITS["stand"], {}, phalanx)
    stride, per_stride = _stride(m, geo, g, stand_heights, speed, froude, period, fps, phalanx)
    heights = _root_heights(m, geo, g, stride, phalanx)
    n_frames = _n_frames(g, strides, duration, fps, per_stride)

    # The gait clock starts t0 (< 1 frame) after frame 0, chosen so that no touchdown or
    # lift-off falls on a frame time: a frame taken exactly at a lift-off would show the
    # foot still on its footprint while the rule calls it swing.
    t0 = _clock_offset(g, per_stride) / fps
    body = _Body(geo, g, stride["period"], stride["speed"], turn, heights["fore"][1], heights["hind"][1], t0)
    pos, contact, stance_info, pulls = _pose(m, geo, g, body, keys, np.arange(n_frames) / fps - t0, phalanx)

    offsets = _rest_offsets(m, geo, keys, parents, stand_heights, phalanx)
    _check_rigid(pos, parents, offsets, jnames)

    clean = pos
    if noise > 0:
        pos = _noisy(pos, noise, seed, keys, parents, offsets)
    motion = Motion(Skeleton(jnames, parents, offsets), float(fps), pos,
                    metadata={"source": f"mkmquad synth {animal} {g.name}", "format": "synth"})
    supports = SupportPhases(contact, float(fps))
    truth = _truth(m, g, supports, n_frames, stride, per_stride, t0, keys, jnames,
                   custom_timing=duty is not None or phases is not None, names=names, phalanx=phalanx,
                   stance_info=stance_info, pulls=pulls, stand_heights=stand_heights, heights=heights,
                   turn=turn, noise=noise, seed=seed)
    return SynthResult(motion, contact, truth, tuple(keys), m, g, clean)


def _clock_offset(g: Gait, per_stride: int) -> float:
    """Offset (frames, in [0, 1)) putting every touchdown/lift-off farthest from a frame time.

    Events sit at fractional frame positions ``p = frac(phase * N)`` and
    ``frac((phase + duty) * N)`` of the gait clock (N frames per stride); shifting the clock
    by ``t0`` moves them to ``p + t0``, so ``-t0`` goes to the middle of the largest gap
    between the ``p``.
    """
    if g.is_stand:
        return 0.0
    ph = np.asarray(g.phase, dtype=np.float64)
    du = np.asarray(g.duty, dtype=np.float64)
    p = np.concatenate([ph * per_stride, (ph + du) * per_stride]) % 1.0
    p = np.unique(np.round(p, 9) % 1.0)
    gaps = np.diff(np.concatenate([p, p[:1] + 1.0]))
    i = int(np.argmax(gaps))
    mid = p[i] + 0.5 * gaps[i]
    return float((-mid) % 1.0)


def _planted_roles(pattern, phalanx):
    """Leg roles on the ground (and still) during stance, by pattern, in the document's words."""
    if pattern == "plantigrade":
        roles = ["distal", "phalanx", "extremity"] if phalanx else ["distal", "extremity"]
        return [TRUTH_ROLE_WORDS[r] for r in roles]
    if pattern == "digitigrade":
        return ["phalanx", "extremity"] if phalanx else ["extremity"]
    return ["extremity"]


def _check_rigid(pos, parents, offsets, names):
    """Every bone keeps its rest length (the BVH writer's exactness needs it)."""
    for j, p in enumerate(parents):
        if p < 0:
            continue
        d = np.linalg.norm(pos[:, j] - pos[:, p], axis=-1)
        err = float(np.max(np.abs(d - np.linalg.norm(offsets[j])))) if d.size else 0.0
        if err > 1e-9:  # pragma: no cover - a construction bug, not a user error
            raise RuntimeError(f"synth: bone {names[p]} -> {names[j]} changes length by {err:.3g} m")


def _pose(m, geo, g, body, keys, times, phalanx):
    """World positions (F, J, 3), contact (F, 4), per-foot stance height ranges, swing pulls."""
    idx = {k: i for i, k in enumerate(keys)}
    n = times.size
    pos = np.zeros((n, len(keys), 3))
    st = body(times)
    T = body.T
    sch = schedule(g, T, times)
    pos[:, idx["pelvis"]] = st["pelvis"]
    pos[:, idx["spine"]] = st["spine"]
    pos[:, idx["bust"]] = st["bust"]
    rot_b, rot_p, heading = st["rot_b"], st["rot_p"], st["heading"]
    neck = st["bust"] + rot_b @ geo.neck_base
    pos[:, idx["neck"]] = neck
    # Head kept steady in the world (animals stabilise the head), nodding twice a stride.
    nod = np.radians(2.0) * np.sin(4.0 * np.pi * times / T) if not g.is_stand else \
        np.radians(1.0) * np.sin(2.0 * np.pi * times / T)
    head = neck + m.neck * _pitched(heading, np.radians(m.neck_angle) + nod)
    pos[:, idx["head"]] = head
    pos[:, idx["head_end"]] = head + m.head * _pitched(heading, np.radians(m.head_angle) + 0.5 * nod)
    # Tail: sways sideways once a stride.
    tail = st["pelvis"] + rot_p @ geo.tail_base
    sway = np.radians(8.0) * np.sin(2.0 * np.pi * times / T)
    t1 = tail + 0.5 * m.tail * _tail_dir(rot_p, np.radians(m.tail_angle), sway)
    pos[:, idx["tail"]] = tail
    pos[:, idx["tail1"]] = t1
    pos[:, idx["tail_end"]] = t1 + 0.5 * m.tail * _tail_dir(rot_p, np.radians(m.tail_angle + 15.0), 1.6 * sway)

    info, pulls = {}, {}
    for fi, f in enumerate(FEET):
        joints, info[f], pulls[f] = _leg_pose(m, geo, g, body, st, sch, fi, phalanx)
        for role, p in joints.items():
            pos[:, idx[f"{f}.{role}"]] = p
    return pos, sch.contact.copy(), info, pulls


def _leg_pose(m, geo, g, body, st, sch, fi, phalanx):
    """One leg's joints over the clip (``{role: (F, 3)}``), its stance height ranges and
    the number of swing frames pulled towards the root to stay in reach."""
    f, T = FEET[fi], body.T
    fore = f in FORE
    lengths, theta0, roll, flex = geo.foot(m, f, phalanx)
    l1, l2 = m.upper(fore)
    c, k, prog = sch.contact[:, fi], sch.stance[:, fi], sch.progress[:, fi]
    # Footprints of every stance this clip touches (current, and next for swings).
    ks = np.unique(np.concatenate([k, k + 1]))
    if g.is_stand:
        t_mid = np.full(ks.shape, 0.5 * T)
    else:
        t_mid = (ks + g.phase_of(f) + 0.5 * g.duty_of(f)) * T
    st_mid = body(t_mid)
    r_mid = body.root(st_mid, f)
    h_mid = st_mid["heading"]
    back_mid = float(np.sum(lengths * np.cos(np.radians(theta0))))
    prints = r_mid * np.array([1.0, 0.0, 1.0]) + back_mid * h_mid
    cur = np.searchsorted(ks, k)
    nxt = np.searchsorted(ks, k + 1)
    # Extremity, foot direction and distal elevations, stance and swing.
    s = np.where(c, 0.0, prog)
    e = _ease(s)
    x = _travel(s, g.duty_of(f))
    bump = np.sin(np.pi * s)
    clearance = g.clearance * m.leg_length(fore)
    ext = np.where(c[:, None], prints[cur],
                   prints[cur] + (prints[nxt] - prints[cur]) * x[:, None] + (clearance * bump)[:, None] * UP)
    fdir = np.where(c[:, None], h_mid[cur], h_mid[cur] + (h_mid[nxt] - h_mid[cur]) * x[:, None])
    fdir = fdir / np.linalg.norm(fdir, axis=1, keepdims=True)
    ang_st = _stance_angles(theta0, roll, np.where(c, prog, 0.5))
    lo, td = theta0 + roll, theta0 - roll
    ang_plain = lo[None, :] + (td - lo)[None, :] * e[:, None]
    # Flexion peaks a third into the swing and is gone by touchdown, so the distal limb
    # unfolds and reaches forward before landing instead of leading with the wrist.
    flexing = 6.75 * s * (1.0 - s) ** 2
    ang_sw = ang_plain + flex[None, :] * flexing[:, None]
    ang = np.where(c[:, None], ang_st, ang_sw)
    # Folding the distal joints lowers the wrist over the extremity by D; lift the
    # extremity by a smooth positive part of D so the wrist keeps (about) its unfolded
    # height -- flexing raises the hoof, it does not drag the wrist down.  The smoothing
    # width e = clearance * sin(pi s) vanishes at lift-off and touchdown (lift = 0 there)
    # and the lift is never below -e/2, so the extremity stays >= clearance/2 * sin(pi s).
    rise = lambda a: np.sum(lengths * np.sin(np.radians(a)), axis=1)  # noqa: E731
    fold = rise(ang_plain) - rise(ang_sw)
    width = clearance * bump
    lift = np.where(c, 0.0, 0.5 * (fold + np.sqrt(fold * fold + width * width)) - 0.5 * width)
    ext = ext + lift[:, None] * UP
    chain = L.distal_chain(ext, fdir, lengths, ang)
    wrist = chain[:, -1]
    root = body.root(st, f)
    # Keep the swinging foot within reach: pull the whole distal chain towards the root
    # (stance frames are never moved; out of reach there is an error).
    d_vec = root - wrist
    d = np.linalg.norm(d_vec, axis=1)
    limit = REACH_FAIL * (l1 + l2)
    if np.any(c & (d > limit)) or np.any(d < abs(l1 - l2) * 1.02 + 1e-6):
        bad = np.flatnonzero((c & (d > limit)) | (d < abs(l1 - l2) * 1.02 + 1e-6))[0]
        raise ValidationError(f"{m.name} {g.name}: leg {f} out of reach at frame {bad} "
                              f"(|root - wrist| = {d[bad]:.4f} m, legs {l1 + l2:.4f} m)", hint="slower")
    pull = np.where(~c & (d > limit), d - limit, 0.0)
    shift = d_vec / np.maximum(d, 1e-12)[:, None] * pull[:, None]
    ext = ext + shift
    chain = chain + shift[:, None, :]
    wrist = chain[:, -1]
    hint = -st["heading"] if fore else st["heading"]
    mid, _ = L.sphere_intersection(root, wrist, l1, l2, hint)
    joints = {"root": root, "mid": mid, "distal": wrist, "extremity": ext}
    if phalanx:
        joints["phalanx"] = chain[:, 0]
    if fore:
        joints["scapula"] = st["bust"] + st["rot_b"] @ geo.scap_top[f]
    info = {}
    if c.any():
        hs = {"extremity": ext[c, 1], "distal": wrist[c, 1]}
        if phalanx:
            hs["phalanx"] = chain[c, 0, 1]
        info = {TRUTH_ROLE_WORDS[r]: [float(v.min()), float(v.max())] for r, v in hs.items()}
    return joints, info, int(np.count_nonzero(pull))


def _pitched(heading, angle):
    """Unit vectors (N, 3) in the vertical plane of ``heading``, ``angle`` (rad) above it."""
    angle = np.broadcast_to(angle, heading.shape[:1])
    return np.cos(angle)[:, None] * heading + np.sin(angle)[:, None] * UP


def _tail_dir(rot_p, droop, sway):
    """Tail bone directions (N, 3) in the pelvis frame: backwards, ``droop`` down, ``sway`` sideways."""
    sway = np.asarray(sway)
    local = np.stack([np.cos(droop) * np.sin(sway), -np.sin(droop) * np.ones_like(sway),
                      -np.cos(droop) * np.cos(sway)], axis=-1)
    return np.einsum("nij,nj->ni", rot_p, local)


# --------------------------------------------------------------------------- writing

def expected_path(path) -> str:
    """``x.bvh`` -> ``x.expected.json`` (beside it)."""
    p = os.fspath(path)
    stem = p[:-4] if p.lower().endswith(".bvh") else p
    return stem + ".expected.json"


#: decimals written for each unit, so read-back planted extremities stay within 1e-9 m
DEFAULT_PRECISION = {"m": 10, "cm": 9, "mm": 8, "in": 9, "ft": 10}


def write_synth(result: SynthResult, path, *, units: str = "m", up: str = "y", order: str = "ZXY",
                six_channels: bool = False, precision=None, command=None) -> str:
    """Write ``path`` (BVH) and its ``.expected.json``; returns the JSON path.

    Parameters
    ----------
    result : SynthResult
        What :func:`synthesize` returned.
    path : str or path-like
        A ``.bvh`` file; the truth goes beside it as ``NAME.expected.json``.
    units, up, order, six_channels, precision
        As :func:`mkmquad.formats.bvh.write`; precision defaults to
        :data:`DEFAULT_PRECISION` for the units.
    command : str, optional
        The command line that made the file (recorded in the JSON).
    """
    from mkmquad.formats import bvh
    from mkmquad.formats.atomic import atomic_write

    path = os.fspath(path)
    if not path.lower().endswith(".bvh"):
        raise ValidationError(f"{path}: output must be a .bvh file (its truth goes to NAME.expected.json)")
    if units not in UNIT_SCALE:
        raise ValidationError(f"units: expected one of {', '.join(UNIT_SCALE)}, got {units!r}")
    if up not in ("y", "z"):
        raise ValidationError(f"up axis: expected y or z, got {up!r}")
    order = check_order(order)
    if precision is None:
        precision = DEFAULT_PRECISION[units]
    if not (isinstance(precision, int) and 3 <= precision <= 15):
        raise ValidationError(f"precision: expected an integer of decimals in [3, 15], got {precision!r}")
    bvh.write(result.motion, path, units=units, up=up, order=order, six_channels=six_channels,
              precision=precision)
    doc = dict(result.truth)
    doc.update(file=os.path.basename(path), units=units, up=up, order=order,
               six_channels=bool(six_channels), precision=precision)
    if command:
        doc["command"] = command
    # Keep the keys a reader looks for first at the top.
    first = ("format", "format_version", "file", "animal", "gait", "pattern", "fps", "n_frames", "duration",
             "units", "up", "order", "six_channels", "precision", "names", "phalanx", "speed", "feet")
    doc = {**{k: doc[k] for k in first if k in doc}, **{k: v for k, v in doc.items() if k not in first}}
    jpath = expected_path(path)
    with atomic_write(jpath, "w", encoding="utf-8", newline="\n") as fh:
        fh.write(_dumps(doc) + "\n")
    return jpath


_FLAT_LIST = re.compile(r"\[\s*([^\[\]{}]*?)\s*\]", re.S)


def _dumps(doc) -> str:
    """Indented JSON with innermost lists (phases, events) on one line (readable, diffable)."""
    text = json.dumps(doc, indent=1, default=json_default)
    return _FLAT_LIST.sub(lambda mo: "[" + ", ".join(x.strip() for x in mo.group(1).split(",")) + "]"
                          if mo.group(1).strip() else "[]", text)

