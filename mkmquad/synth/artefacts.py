"""Capture artefacts applied to generated motions, with their exact truth kept.

Real captures differ from :func:`mkmquad.synth.synthesize`'s motions in ways the analysis
must survive (``docs/supports.md``): joint centres above or below the true contact point, differently per foot; paws that roll, so that their lowest joint rises
and slides a few millimetres while the foot supports; noise and soft tissue on every joint;
a floor that is offset or slightly tilted; clip libraries that store one loopable stride, or
cycles captured in place (no root travel, the stance feet sweep backwards as on a
treadmill); travel along X; millimetre units.

Every function takes positions ``(F, J, 3)`` (metres, Y up) or a :class:`Motion` and returns
a new one; none changes *when* a foot is on the ground, so the generator's contact mask
stays the truth (:func:`single_cycle` slices it with the frames).  Magnitudes are given
relative to the leg length ``L`` so an artefact means the same on a cat and a horse.  The
defaults are what the benchmark applies (``bench/supports_accuracy.py``) and are documented
in ``docs/synth.md`` ("Capture artefacts").

The rotations of the source are dropped (``local_rotations = None``): after an artefact the
bones are no longer rigid, and a BVH writer must give every joint position channels.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from mkmquad.errors import ValidationError

FEET = ("LF", "RF", "LH", "RH")
#: default magnitudes (see docs/synth.md, "Capture artefacts")
CONTACT_OFFSET = 0.03          #: metres: per-foot offset of the contact joints, uniform in +-this
ROLL_RISE_REL = 0.01          #: paw roll: rise of the foot's joints by lift-off, x L
ROLL_SLIDE_REL = 0.01         #: paw roll: forward slide by lift-off, x L
SOFT_TISSUE_REL = 0.003        #: soft tissue: std of the slow wobble, x L
SOFT_TISSUE_TAU = 0.04         #: soft tissue: correlation time (s) of the wobble
WHITE_NOISE_REL = 0.001        #: marker noise: white, x L
TILT_DEG = 2.0                 #: floor tilt (degrees, about the X axis: the floor rises along +Z)
FLOOR_OFFSET = 0.05            #: metres added to every height


def _motion_with(motion, positions, **kw):
    return replace(motion, positions=np.ascontiguousarray(positions, dtype=np.float64),
                   local_rotations=None, local_translations=None, **kw)


def _descendants(parents, roots) -> np.ndarray:
    """Boolean ``(J,)``: the joints ``roots`` and everything below them (parents come first)."""
    out = np.zeros(len(parents), dtype=bool)
    out[list(roots)] = True
    for j in range(len(parents)):
        if parents[j] >= 0 and out[parents[j]]:
            out[j] = True
    return out


def foot_joints(motion, rig) -> list:
    """Per foot, the skeleton indices of its distal joints (wrist/ankle and below), as a list
    of 4 boolean ``(J,)`` masks: what a marker offset or a rolling paw moves."""
    out = []
    for foot in FEET:
        out.append(_descendants(motion.skeleton.parents, [motion.skeleton.index(rig.legs[foot]["distal"])]))
    return out


def _leg_length(motion, rig) -> float:
    from mkmquad.analysis.supports import leg_lengths
    return float(np.mean(leg_lengths(motion, rig)))


def contact_offsets(motion, rig, offsets=None, seed: int = 0):
    """Move each foot's distal joints up or down by a constant: joint centres or markers that
    sit above or below the true contact point, differently per foot.

    Parameters
    ----------
    motion : Motion
    rig : QuadrupedRig
        Its ``distal`` joints and everything below them move.
    offsets : sequence of 4 float, optional
        Metres, ``LF RF LH RH``.  Default: uniform in ``+-CONTACT_OFFSET``, seeded.
    seed : int
        Seed of the default offsets.

    Returns
    -------
    motion : Motion
    offsets : ndarray, shape (4,)
    """
    if offsets is None:
        offsets = np.random.default_rng(seed).uniform(-CONTACT_OFFSET, CONTACT_OFFSET, 4)
    offsets = np.asarray(offsets, dtype=np.float64).reshape(4)
    pos = motion.positions.copy()
    for k, sel in enumerate(foot_joints(motion, rig)):
        pos[:, sel, 1] += offsets[k]
    return _motion_with(motion, pos), offsets


def _travel_direction(motion, rig) -> np.ndarray:
    """Unit horizontal ``(F, 3)`` direction of the body (pelvis -> bust), per frame."""
    p = motion.positions[:, motion.skeleton.index(rig.spine["pelvis"])]
    b = motion.positions[:, motion.skeleton.index(rig.spine["bust"])]
    d = b - p
    d[:, 1] = 0.0
    return d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12)


def paw_roll(motion, rig, contact, rise=None, slide=None):
    """The foot rolls from heel pad to toe while it supports: its joints rise by ``rise`` and
    slide forward by ``slide`` (metres, default ``ROLL_*_REL * L``) over each stance, as
    ``u^2`` of stance progress ``u`` (slow at touchdown, fastest at lift-off), and come back
    during the swing as ``(1 - s)^2`` of swing progress ``s`` (zero again at the next
    touchdown), so the path stays continuous.  Frames before a foot's first support are left
    as they are.

    Parameters
    ----------
    motion : Motion
    rig : QuadrupedRig
    contact : ndarray of bool, shape (F, 4)
        The truth (unchanged by this artefact).
    rise, slide : float, optional
        Metres; defaults ``ROLL_RISE_REL * L`` and ``ROLL_SLIDE_REL * L``.
    """
    from mkmquad.core.contact import phases_from_mask
    L = _leg_length(motion, rig)
    rise = ROLL_RISE_REL * L if rise is None else float(rise)
    slide = ROLL_SLIDE_REL * L if slide is None else float(slide)
    n = motion.n_frames
    fwd = _travel_direction(motion, rig)
    pos = motion.positions.copy()
    c = np.asarray(contact, dtype=bool)
    for k, sel in enumerate(foot_joints(motion, rig)):
        amount = np.zeros(n)
        ph = phases_from_mask(c[:, k])
        for i, (s, e) in enumerate(ph):
            u = (np.arange(s, e) - s + 0.5) / (e - s)
            amount[s:e] = u ** 2
            nxt = ph[i + 1][0] if i + 1 < len(ph) else n
            if nxt > e:
                sw = (np.arange(e, nxt) - e + 0.5) / (nxt - e)
                amount[e:nxt] = (1.0 - sw) ** 2
        disp = amount[:, None] * (slide * fwd)
        disp[:, 1] += amount * rise
        pos[:, sel] += disp[:, None, :]
    return _motion_with(motion, pos)


def _smooth_noise(rng, shape, n_sigma_frames: float) -> np.ndarray:
    """Gaussian white noise along axis 0 filtered by a Gaussian of ``n_sigma_frames``,
    rescaled to unit std."""
    w = rng.normal(0.0, 1.0, shape)
    if n_sigma_frames <= 0.3:
        return w
    half = int(np.ceil(4 * n_sigma_frames))
    x = np.arange(-half, half + 1)
    ker = np.exp(-0.5 * (x / n_sigma_frames) ** 2)
    ker /= np.sqrt(np.sum(ker ** 2))           # unit variance after filtering
    flat = w.reshape(shape[0], -1)
    pad = np.pad(flat, ((half, half), (0, 0)), mode="reflect")
    out = np.empty_like(flat)
    # FFT-free: the kernel is short (a few frames), a loop over its taps is vectorized over joints
    out[:] = 0.0
    for i, kv in enumerate(ker):
        out += kv * pad[i:i + shape[0]]
    return out.reshape(shape)


def soft_tissue(motion, rig, seed: int = 0, wobble=None, tau: float = SOFT_TISSUE_TAU, white=None):
    """Noise and soft tissue on every joint: a slow wobble (Gaussian noise filtered over
    ``tau`` seconds, std ``wobble``, default ``SOFT_TISSUE_REL * L``) plus white marker noise
    (std ``white``, default ``WHITE_NOISE_REL * L``), independent per joint and coordinate,
    seeded."""
    L = _leg_length(motion, rig)
    wobble = SOFT_TISSUE_REL * L if wobble is None else float(wobble)
    white = WHITE_NOISE_REL * L if white is None else float(white)
    rng = np.random.default_rng(seed)
    shape = motion.positions.shape
    pos = (motion.positions + wobble * _smooth_noise(rng, shape, tau * float(motion.fps))
           + rng.normal(0.0, white, shape))
    return _motion_with(motion, pos)


def tilt_floor(motion, degrees: float = TILT_DEG, offset: float = FLOOR_OFFSET):
    """The whole capture on a floor tilted by ``degrees`` about the X axis (rising along +Z:
    the animal walks uphill) and raised by ``offset`` metres."""
    a = np.radians(float(degrees))
    rot = np.array([[1.0, 0.0, 0.0], [0.0, np.cos(a), np.sin(a)], [0.0, -np.sin(a), np.cos(a)]])
    pos = motion.positions @ rot.T
    pos[..., 1] += float(offset)
    return _motion_with(motion, pos)


def along_x(motion):
    """The animal travels along +X instead of +Z (a rotation of -90 degrees about +Y... i.e.
    ``(x, y, z) -> (z, y, -x)``)."""
    p = motion.positions
    pos = np.stack([p[..., 2], p[..., 1], -p[..., 0]], axis=-1)
    return _motion_with(motion, pos)


def in_place(motion, rig, speed: float | None = None):
    """Root travel removed, as in game clips and treadmill captures: every joint moves back by
    the body's mean travel ``v t`` (the pelvis' mean velocity over the clip, a climb on a
    tilted floor included, or ``speed`` m/s along it), so the body stays in place and the stance feet sweep backwards at
    the belt speed ``|v|``.

    Returns
    -------
    motion : Motion
    belt : ndarray, shape (3,)
        The belt velocity (m/s) the stance feet now move with (``-v``).
    """
    p = motion.positions[:, motion.skeleton.index(rig.spine["pelvis"])]
    n, fps = motion.n_frames, float(motion.fps)
    if n < 2:
        raise ValidationError("in_place: expected at least 2 frames")
    t = np.arange(n) / fps
    v = (p[-1] - p[0]) / t[-1]          # along the path, climbing included (an inclined belt)
    if speed is not None:
        v = v / max(np.linalg.norm(v), 1e-12) * float(speed)
    pos = motion.positions - (t[:, None] * v[None, :])[:, None, :]
    return _motion_with(motion, pos), -v


def pinned_root(motion, rig):
    """The root pinned frame by frame, as some exporters and retargeting tools write clips:
    the pelvis' horizontal position subtracted from every joint at *every* frame (not just
    its mean travel, :func:`in_place`), so the pelvis stays above its first position and
    the ground moves under the body at minus the pelvis' velocity, which changes within
    every stride.  Heights are kept.

    Returns
    -------
    motion : Motion
    belt : ndarray, shape (F - 1, 3)
        The ground's step at each frame (metres per frame) in the new clip.
    """
    p = motion.positions[:, motion.skeleton.index(rig.spine["pelvis"])]
    shift = (p - p[0]) * np.array([1.0, 0.0, 1.0])
    return _motion_with(motion, motion.positions - shift[:, None, :]), -np.diff(shift, axis=0)


def single_cycle(motion, contact, frames_per_stride: int, start: int = 0):
    """One loopable stride, as clip libraries store it: frames ``[start, start + P]``
    (``P + 1`` frames, the last pose equal to the first up to the travel of one stride).

    Returns
    -------
    motion : Motion
    contact : ndarray of bool, shape (P + 1, 4)
    """
    p = int(frames_per_stride)
    if start < 0 or start + p >= motion.n_frames:
        raise ValidationError(f"single_cycle: frames [{start}, {start + p}] outside the clip "
                              f"of {motion.n_frames} frames")
    sl = slice(start, start + p + 1)
    return _motion_with(motion, motion.positions[sl]), np.asarray(contact, bool)[sl].copy()


def all_together(motion, rig, contact, seed: int = 0):
    """Every artefact that keeps the frames, with the defaults: contact offsets, paw roll,
    soft tissue and noise, a tilted and raised floor.  Returns ``(motion, offsets)``."""
    m, off = contact_offsets(motion, rig, seed=seed)
    m = paw_roll(m, rig, contact)
    m = soft_tissue(m, rig, seed=seed)
    m = tilt_floor(m)
    return m, off


#: braking skid: the paw slides forward at this fraction of the body's horizontal velocity
SKID_FRACTION = 0.5


def braking_skid(motion, rig, contact, foot: str = "RF", fraction: float = SKID_FRACTION, every: int = 1):
    """A braking paw that the floor does not stop: during its supports the foot's joints
    (``distal`` and below) slide forward along the floor at ``fraction`` of the body's
    horizontal velocity (the pelvis'), never still, so that the body still passes over the
    paw (relative to it the paw moves backwards, as a supporting foot does); their heights
    are left as they are (the paw stays on the floor, level).  During the swing that follows,
    the displacement keeps growing at the slide velocity while it fades out by the smooth
    step ``(1 - s)^2 (1 + 2 s)`` of swing progress ``s`` (no stop at lift-off, no jump), so the
    next touchdown lands where the source's does.

    Parameters
    ----------
    motion : Motion
    rig : QuadrupedRig
    contact : ndarray of bool, shape (F, 4)
        The truth (unchanged: a skidding paw bears weight, it is in support).
    foot : str
        The foot that skids (``LF RF LH RH``).
    fraction : float
        Slide velocity over the body's, in ``(0, 1)``.
    every : int
        Every ``every``-th support of the foot skids (1: all of them), counting from its
        first; the others stay planted.

    Returns
    -------
    motion : Motion
    skids : ndarray of bool, shape (F,)
        The frames of the foot's supports that skid (the truth of its sliding supports).
    """
    from mkmquad.core.contact import phases_from_mask
    if foot not in FEET:
        raise ValidationError(f"braking_skid: expected a foot among {' '.join(FEET)}, got {foot!r}")
    if not 0.0 < float(fraction) < 1.0 or int(every) < 1:
        raise ValidationError(f"braking_skid: expected 0 < fraction < 1 and every >= 1, got {fraction}, {every}")
    k = FEET.index(foot)
    n, fps = motion.n_frames, float(motion.fps)
    root = motion.positions[:, motion.skeleton.index(rig.spine["pelvis"])]
    vel = np.gradient(root, 1.0 / fps, axis=0) if n > 1 else np.zeros_like(root)
    vel[:, 1] = 0.0
    c = np.asarray(contact, dtype=bool)[:, k]
    ph = phases_from_mask(c)
    disp = np.zeros((n, 3))
    skids = np.zeros(n, dtype=bool)
    for i, (s, e) in enumerate(ph):
        if i % int(every):
            continue
        skids[s:e] = True
        # the paw's displacement from where it landed: the integral of fraction * body velocity
        steps = float(fraction) * vel[s:e] / fps
        d = np.concatenate([np.zeros((1, 3)), np.cumsum(steps[:-1], axis=0)])
        disp[s:e] = d
        nxt = ph[i + 1][0] if i + 1 < len(ph) else n
        if nxt > e:
            sw = (np.arange(e, nxt) - e + 1.0) / (nxt - e + 1.0)
            carry = d[-1] + steps[-1] * (np.arange(e, nxt) - e + 1.0)[:, None]
            disp[e:nxt] = ((1.0 - sw) ** 2 * (1.0 + 2.0 * sw))[:, None] * carry
    pos = motion.positions.copy()
    sel = foot_joints(motion, rig)[k]
    pos[:, sel] += disp[:, None, :]
    return _motion_with(motion, pos), skids
