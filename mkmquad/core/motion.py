"""RawMotion (what a reader found) and Motion (validated, metres, Y up).

Readers fill a permissive :class:`RawMotion`; :func:`build_motion` is the one step that
converts units and axes, runs forward kinematics and validates, so every later stage can
trust a :class:`Motion`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from mkmquad.core.geometry import sample_frames
from mkmquad.core.kinematics import forward_kinematics
from mkmquad.core.skeleton import Skeleton
from mkmquad.errors import Notice, ValidationError

#: highest frame rate accepted: beyond it, speeds (differences times fps) of ordinary
#: positions overflow long before any capture needs it
MAX_FPS = 1e6
#: metres per source unit
UNIT_SCALE = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254, "ft": 0.3048}
UP_AXES = ("y", "z")


def world_from_source(up: str) -> np.ndarray:
    """Matrix (3, 3) taking right-handed source coordinates with ``up`` up to mkmquad's Y up.

    Z up (X right, Y forward, Z up -- Blender's convention) maps ``(x, y, z) -> (x, z, -y)``.
    """
    if up == "y":
        return np.eye(3)
    if up == "z":
        return np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
    raise ValidationError(f"up axis: expected one of {', '.join(UP_AXES)}, got {up!r}")


@dataclass
class RawMotion:
    """A motion as found in a file, before any conversion.

    Exactly one of ``positions`` (world positions, e.g. joint tracks) or
    ``rotations`` (+ ``translations``: local transforms, e.g. BVH) is set.

    Attributes
    ----------
    path : str
        Source file.
    format : str
        ``"bvh"``, ``"tracks"``, ``"fbx"`` ...
    names : list of str, (J,)
    parents : ndarray of int, (J,)
        -1 for roots (every joint for hierarchy-less tracks).
    offsets : ndarray, (J, 3)
        Rest offsets in source units and axes (zeros when unknown).
    fps : float or None
    positions : ndarray (F, J, 3) or None
        World positions, source units and axes.
    translations : ndarray (F, J, 3) or None
        Local translations per frame, source units and axes.
    rotations : ndarray (F, J, 3, 3) or None
        Local rotation matrices, source axes.
    declared_units, declared_up : str or None
        What the file itself says (None when it says nothing).
    metadata : dict
        Everything else worth keeping (channels, rotation orders, header values ...).
    warnings : list of str
    """

    path: str
    format: str
    names: list
    parents: np.ndarray
    offsets: np.ndarray
    fps: float | None = None
    positions: np.ndarray | None = None
    translations: np.ndarray | None = None
    rotations: np.ndarray | None = None
    declared_units: str | None = None
    declared_up: str | None = None
    metadata: dict = field(default_factory=dict)
    warnings: list = field(default_factory=list)

    @property
    def n_frames(self) -> int:
        arr = self.positions if self.positions is not None else self.rotations
        return 0 if arr is None else int(arr.shape[0])


@dataclass
class Motion:
    """A validated motion: metres, Y up, right-handed, frames 0-based.

    Attributes
    ----------
    skeleton : Skeleton
        Offsets in metres, Y up.
    fps : float
        Frames per second (> 0).
    positions : ndarray, shape (F, J, 3)
        World positions of every joint, metres, Y up.
    local_rotations : ndarray, shape (F, J, 3, 3), or None
        Local rotation matrices where the source has them (``v_parent = R @ v_local``).
    local_translations : ndarray, shape (F, J, 3), or None
        Local translation of each joint per frame (root trajectory, animated offsets).
    metadata : dict
        Provenance: ``source`` (path), ``format``, ``source_units``, ``source_up``,
        ``units_guessed``, ``up_guessed`` and reader-specific entries.
    warnings : tuple of str
    """

    skeleton: Skeleton
    fps: float
    positions: np.ndarray
    local_rotations: np.ndarray | None = None
    local_translations: np.ndarray | None = None
    metadata: dict = field(default_factory=dict)
    warnings: tuple = ()

    def __post_init__(self):
        check_motion(self)

    @property
    def n_frames(self) -> int:
        return int(self.positions.shape[0])

    @property
    def n_joints(self) -> int:
        return int(self.positions.shape[1])

    @property
    def names(self) -> tuple:
        return self.skeleton.names

    @property
    def duration(self) -> float:
        """Seconds spanned by the frames: ``n_frames / fps``."""
        return self.n_frames / self.fps

    @property
    def rotations(self) -> np.ndarray | None:
        """Local rotations as quaternions ``(F, J, 4)``, scalar-last ``(x, y, z, w)``."""
        if self.local_rotations is None:
            return None
        from mkmquad.core.rotations import quat_from_matrix
        return quat_from_matrix(self.local_rotations)

    def joint(self, name: str) -> np.ndarray:
        """World positions ``(F, 3)`` of joint ``name``."""
        return self.positions[:, self.skeleton.index(name)]

    def frames(self, start: int, end: int) -> "Motion":
        """The frames ``[start, end)`` as a new Motion."""
        sl = slice(start, end)
        return replace(
            self,
            positions=self.positions[sl],
            local_rotations=None if self.local_rotations is None else self.local_rotations[sl],
            local_translations=None if self.local_translations is None else self.local_translations[sl],
        )

    def body_size(self) -> float:
        """A length scale (metres): the largest extent of the skeleton, median over frames."""
        return body_size(self.positions)


def body_size(positions) -> float:
    """Largest bounding-box extent of the joints, median over (at most 64 sampled) frames."""
    positions = np.asarray(positions, dtype=np.float64)
    if positions.shape[0] == 0:
        return 0.0
    p = positions[sample_frames(positions.shape[0], 64)]
    ext = (p.max(axis=1) - p.min(axis=1)).max(axis=1)
    return float(np.median(ext))


def check_motion(m: Motion) -> None:
    """Shapes, finiteness and frame rate of a Motion ("expected ... got ..." errors)."""
    j = m.skeleton.n_joints
    p = np.asarray(m.positions)
    if p.ndim != 3 or p.shape[1:] != (j, 3):
        raise ValidationError(f"positions: expected shape (n_frames, {j}, 3), got {p.shape}")
    if not (np.isfinite(m.fps) and m.fps > 0):
        raise ValidationError(f"fps: expected a positive number, got {m.fps}")
    if m.local_rotations is not None and m.local_rotations.shape != (p.shape[0], j, 3, 3):
        raise ValidationError(
            f"local_rotations: expected shape ({p.shape[0]}, {j}, 3, 3), got {m.local_rotations.shape}")
    if m.local_translations is not None and m.local_translations.shape != p.shape:
        raise ValidationError(
            f"local_translations: expected shape {p.shape}, got {m.local_translations.shape}")
    bad = ~np.isfinite(p)
    if bad.any():
        f, jj, _ = np.argwhere(bad)[0]
        raise ValidationError(f"positions: expected finite values, got {p[f, jj].tolist()} "
                              f"for joint {m.skeleton.names[jj]!r} at frame {f}")


def guess_units(positions_source, fps=None) -> str:
    """The documented units guess (:func:`mkmquad.core.guess.guess_units`: body size, and the
    Froude number of the travel when ``fps`` is given) for source positions ``(F, J, 3)``."""
    import mkmquad.core.guess as guess  # the submodule: 'from mkmquad.core import' is a cycle
    return guess.guess_units(positions_source, fps)[0]


def _source_positions(raw: RawMotion, frames=None) -> np.ndarray:
    """World positions in source units/axes (FK when the source is local transforms)."""
    if raw.positions is not None:
        return raw.positions if frames is None else raw.positions[frames]
    rot = raw.rotations if frames is None else raw.rotations[frames]
    tr = raw.translations if frames is None else raw.translations[frames]
    pos, _ = forward_kinematics(raw.parents, tr, rot)
    return pos


def build_motion(raw: RawMotion, units: str | None = None, up: str | None = None,
                 fps: float | None = None) -> Motion:
    """Convert a RawMotion to a validated Motion in metres, Y up.

    Parameters
    ----------
    raw : RawMotion
    units : {'m', 'cm', 'mm', 'in', 'ft'}, optional
        Source units; default: the file's declaration, else :func:`mkmquad.core.guess.guess_units`.
    up : {'y', 'z'}, optional
        Source up axis; default: the file's declaration, else :func:`mkmquad.core.guess.guess_up`.
    fps : float, optional
        Overrides the file's frame rate (required when the file has none).
    """
    warnings = list(raw.warnings)
    rate = fps if fps is not None else raw.fps
    if rate is None:
        raise ValidationError("the file gives no frame rate", path=raw.path, hint="fps")
    if not (np.isfinite(rate) and 0 < rate <= MAX_FPS):
        raise ValidationError(f"{raw.path}: fps: expected a positive number up to {MAX_FPS:g}, got {rate}")
    sample = None
    if (units or raw.declared_units) is None or (up or raw.declared_up) is None:
        n = raw.n_frames
        sample = sample_frames(n, 32) if n else None
        src_sample = _source_positions(raw, sample) if n else np.zeros((0, len(raw.names), 3))
    import mkmquad.core.guess as guess  # the submodule itself: 'from mkmquad.core import' is a cycle
    units_guessed = up_guessed = False
    evidence = {}
    if up is None:
        up = raw.declared_up
    if up is None:
        up, evidence["up_evidence"] = guess.guess_up(src_sample, raw.parents)
        up_guessed = True
    if units is None:
        units = raw.declared_units
    if units is None:
        # Froude evidence needs the travel: the whole clip, at most 256 frames of it.
        n = raw.n_frames
        every = np.arange(0, n, max(1, n // 256)) if n else None
        src_all = _source_positions(raw, every) if n else np.zeros((0, len(raw.names), 3))
        step = (every[1] - every[0]) if n and len(every) > 1 else 1
        units, evidence["units_evidence"] = guess.guess_units(src_all, rate / step, 1 if up == "y" else 2)
        units_guessed = True
    if units not in UNIT_SCALE:
        raise ValidationError(f"units: expected one of {', '.join(UNIT_SCALE)}, got {units!r}")
    for key, what, value in (("up_evidence", "up axis", up), ("units_evidence", "units", units)):
        ev = evidence.get(key)
        if ev is not None and ev.get("close"):
            warnings.append(Notice(f"{raw.path}: the {what} guess {value!r} was close ({guess.summary(key, ev)})",
                                   hint="up" if key == "up_evidence" else "units"))
    c = world_from_source(up) * UNIT_SCALE[units]
    r = world_from_source(up)
    offsets = np.asarray(raw.offsets, dtype=np.float64) @ c.T
    skel = Skeleton(tuple(raw.names), raw.parents, offsets)
    local_r = local_t = None
    if raw.positions is not None:
        positions = np.asarray(raw.positions, dtype=np.float64) @ c.T
    else:
        local_t = np.asarray(raw.translations, dtype=np.float64)
        if up != "y":
            local_t = local_t @ c.T
        elif UNIT_SCALE[units] != 1.0:
            local_t = local_t * UNIT_SCALE[units]  # c = scale * I: the same values, no matmul
        local_r = np.asarray(raw.rotations, dtype=np.float64)
        if up != "y":
            local_r = r @ local_r @ r.T
        positions, _ = forward_kinematics(skel.parents, local_t, local_r, world_rotations=False)
    meta = dict(raw.metadata)
    meta.update(source=raw.path, format=raw.format, source_units=units, source_up=up,
                units_guessed=units_guessed, up_guessed=up_guessed,
                declared_units=raw.declared_units, declared_up=raw.declared_up)
    meta.update(evidence)
    return Motion(skel, float(rate), positions, local_r, local_t, meta, tuple(warnings))
