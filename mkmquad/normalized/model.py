"""The normalized (generic) quadruped skeleton: data types (docs/method.md §3.3).

A motion is stored as per-frame *normalized* quantities -- unit directions, scalars,
reference-plane normals and orientations -- that carry no length, plus the
:class:`Morphology` (segment lengths) of the animal it was captured on.  Multiplying the
normalized quantities by another animal's lengths puts the motion on that animal
(section 4.5); :mod:`mkmquad.normalized.decode` does it analytically (section 3.4).

Conventions (docs/conventions.md): metres, Y up, right-handed; quaternions scalar-last
``(x, y, z, w)``; frames 0-based; arrays over feet in ``FEET`` order ``LF RF LH RH``.

Frames used by the model (all right-handed, columns = axes ``x y z``)
--------------------------------------------------------------------
* **pelvis frame** ``P`` (the root frame): ``z`` forward (pelvis -> bust), ``x`` left
  (right hip -> left hip, made orthogonal), ``y = z x x`` up.  Hip frame of the hind legs.
* **bust frame** ``B``: ``z`` forward (pelvis -> bust), ``x`` left (right shoulder -> left
  shoulder).  Shoulder frame of the fore legs.
* **head frame** ``H``: ``z`` along neck -> head, ``x`` the bust's left axis.
  For sources with joint rotations (BVH) each of ``P B H`` is instead the joint's own
  world rotation times the constant that best aligns it with the frame above, so it
  stays rigid with the bone (section "Frames" of docs/s4d.md).
* **leg segment frame** (anchoring of joints that are not mapped to a role): ``y`` along
  the segment, ``x`` the normal of the segment's reference plane, ``z = x x y``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from mkmquad.core.vocabulary import FEET, FORE, LEG_ROLES
from mkmquad.core.contact import SupportPhases
from mkmquad.core.skeleton import Skeleton
from mkmquad.errors import ValidationError, warn

#: spine control points in spline order (head first); ``tail_tip`` optional
SPINE_ORDER = ("head", "neck", "bust", "pelvis", "tail_tip")
#: spine segments as (child, parent): each control point hangs from its neighbour toward the pelvis
SPINE_SEGMENTS = (("bust", "pelvis"), ("neck", "bust"), ("head", "neck"), ("tail_tip", "pelvis"))
#: names of the four leg segments, fore and hind (the 4th is absent without a phalanx joint)
SEGMENT_NAMES = {"fore": ("humerus", "radius", "metacarpal", "phalanges"),
                 "hind": ("femur", "tibia", "metatarsal", "phalanges")}
#: how an unmapped joint is placed (see :class:`Placement`)
PLACEMENT_KINDS = ("joint", "lerp", "spline")


def role_key(part: str, role: str) -> str:
    """Key of a mapped joint: ``"spine/pelvis"`` or ``"LF/mid"`` (generic leg roles)."""
    return f"{part}/{role}"


@dataclass(frozen=True)
class Placement:
    """How joints that no role names are rebuilt (rigidly, relative to mapped joints).

    Each unmapped joint ``j`` is placed at ``base(t) + A(t) @ offset`` where ``A`` is the
    frame of its anchor role and ``base`` depends on ``kind``; a motion adds its per-frame
    ``NormalizedMotion.placement_delta`` to ``offset`` (times the leg length), which makes
    every joint exact on the source:

    * ``"joint"``: the anchor joint itself;
    * ``"lerp"``: ``p_anchor + fraction * (p_target - p_anchor)`` (a joint between two
      mapped joints of a chain, e.g. a scapula between bust and shoulder, a roll joint);
    * ``"spline"``: the spine spline at ``fraction`` of the way from the anchor's control
      point to the target's (intermediate spine, neck and tail joints).

    Attributes
    ----------
    joints : tuple of str, (N,)
        Names in the morphology's skeleton.
    anchor : tuple of str, (N,)
        Role keys (``"spine/bust"``, ``"LH/mid"`` ...).
    target : tuple of str, (N,)
        Role key of the far end for ``lerp``/``spline``, ``""`` otherwise.
    kind : tuple of str, (N,)
        One of ``PLACEMENT_KINDS``.
    fraction : ndarray, shape (N,)
    offset : ndarray, shape (N, 3)
        Metres, in the anchor's frame.
    residual : ndarray, shape (N,)
        Metres: RMS distance between the rigid placement (without the motion's
        ``placement_delta``) and the captured joint over the source motion: how far from
        rigid the joint is (0 for a joint rigid with its anchor), and how far off a target
        that has no per-frame track for it would place it.
    keep_lengths : ndarray of bool, shape (N,)
        After placement, put the joint back at its two bone lengths (parent and only,
        mapped, child): chosen where that brought it closer to the captured joint.
    """

    joints: tuple = ()
    anchor: tuple = ()
    target: tuple = ()
    kind: tuple = ()
    fraction: np.ndarray = field(default_factory=lambda: np.zeros(0))
    offset: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    residual: np.ndarray = field(default_factory=lambda: np.zeros(0))
    keep_lengths: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))

    def __post_init__(self):
        n = len(self.joints)
        object.__setattr__(self, "joints", tuple(str(x) for x in self.joints))
        object.__setattr__(self, "anchor", tuple(str(x) for x in self.anchor))
        object.__setattr__(self, "target", tuple(str(x) for x in self.target))
        object.__setattr__(self, "kind", tuple(str(x) for x in self.kind))
        object.__setattr__(self, "fraction", np.asarray(self.fraction, dtype=np.float64).reshape(n))
        object.__setattr__(self, "offset", np.asarray(self.offset, dtype=np.float64).reshape(n, 3))
        res = np.asarray(self.residual, dtype=np.float64).reshape(-1)
        object.__setattr__(self, "residual", res if res.size == n else np.full(n, np.nan))
        keep = np.asarray(self.keep_lengths, dtype=bool).reshape(-1)
        object.__setattr__(self, "keep_lengths", keep if keep.size == n else np.zeros(n, dtype=bool))
        if not (len(self.anchor) == len(self.target) == len(self.kind) == n):
            raise ValidationError("placement: joints, anchor, target and kind must have the same length")
        bad = [k for k in self.kind if k not in PLACEMENT_KINDS]
        if bad:
            raise ValidationError(f"placement kind: expected one of {', '.join(PLACEMENT_KINDS)}, got {bad[0]!r}")

    def __len__(self):
        return len(self.joints)


@dataclass(frozen=True)
class Morphology:
    """Segment lengths of one animal: what decoding multiplies the normalized motion by.

    Attributes
    ----------
    segment_lengths : ndarray, shape (4, 4)
        Metres; rows ``LF RF LH RH``; columns humerus/femur, radius/tibia,
        metacarpal/metatarsal, phalanges.  Without a phalanx joint the 3rd column is
        wrist/ankle -> extremity and the 4th is NaN.  Median over frames of the distance
        between consecutive leg joints.
    link_lengths : ndarray, shape (4,)
        Metres: bust -> shoulder (fore), pelvis -> hip (hind); median distances.
    spine_lengths : ndarray, shape (4,)
        Metres, the segments of ``SPINE_SEGMENTS`` (pelvis->bust, bust->neck, neck->head,
        pelvis->tail tip); NaN where the skeleton has no tail tip.
    spine_rest : ndarray, shape (4, 3)
        Mean over frames of each spine segment vector in the pelvis frame (metres); used
        only to place a tail tip that the decoded motion does not have.
    skeleton : Skeleton
        The joints to rebuild, with their hierarchy and rest offsets (metres).
    roles : dict
        ``{"spine": {role: joint name}, "legs": {foot: {generic role: joint name}}}``.
    placement : Placement
        How the skeleton's unmapped joints are placed.
    leg_length : float
        Metres: mean over the four legs of the sum of their segment lengths.  Root
        positions are divided by it.
    skeleton_from : str
        ``"source"`` (the captured hierarchy) or ``"roles"`` (built from the roles for a
        source without hierarchy, joint tracks: its rest pose is then the first decoded
        frame when written as BVH).
    """

    segment_lengths: np.ndarray
    link_lengths: np.ndarray
    spine_lengths: np.ndarray
    spine_rest: np.ndarray
    skeleton: Skeleton
    roles: dict
    placement: Placement = field(default_factory=Placement)
    leg_length: float = float("nan")
    skeleton_from: str = "source"

    def __post_init__(self):
        seg = np.asarray(self.segment_lengths, dtype=np.float64)
        if seg.shape != (4, 4):
            raise ValidationError(f"segment_lengths: expected shape (4, 4), got {seg.shape}")
        link = np.asarray(self.link_lengths, dtype=np.float64).reshape(-1)
        spine = np.asarray(self.spine_lengths, dtype=np.float64).reshape(-1)
        rest = np.asarray(self.spine_rest, dtype=np.float64)
        if link.shape != (4,) or spine.shape != (4,) or rest.shape != (4, 3):
            raise ValidationError("link_lengths, spine_lengths: expected shape (4,), spine_rest (4, 3)")
        if not np.all(np.isfinite(seg[:, :3])) or np.any(seg[:, :3] <= 0):
            raise ValidationError(f"segment_lengths: expected positive lengths, got {seg.tolist()}")
        object.__setattr__(self, "segment_lengths", seg)
        object.__setattr__(self, "link_lengths", link)
        object.__setattr__(self, "spine_lengths", spine)
        object.__setattr__(self, "spine_rest", rest)
        if not np.isfinite(self.leg_length):
            object.__setattr__(self, "leg_length", float(np.mean(self.leg_totals)))

    # ---- derived -----------------------------------------------------------------
    @property
    def has_phalanx(self) -> np.ndarray:
        """``(4,)`` bool: the leg has a phalanx joint (a 4th segment)."""
        return np.isfinite(self.segment_lengths[:, 3])

    @property
    def leg_totals(self) -> np.ndarray:
        """``(4,)`` metres: sum of each leg's segment lengths (its maximum length)."""
        return np.nansum(self.segment_lengths, axis=1)

    @property
    def upper_lengths(self) -> np.ndarray:
        """``(4,)`` metres: shoulder/hip -> wrist/ankle at full extension (``l1 + l2``)."""
        return self.segment_lengths[:, 0] + self.segment_lengths[:, 1]

    @property
    def lower_lengths(self) -> np.ndarray:
        """``(4,)`` metres: wrist/ankle -> extremity at full extension (``l3 [+ l4]``)."""
        return np.nansum(self.segment_lengths[:, 2:], axis=1)

    def joint_name(self, key: str) -> str | None:
        """Joint name of a role key (``"spine/head"``, ``"RF/distal"``), None when absent."""
        part, role = key.split("/")
        if part == "spine":
            return self.roles["spine"].get(role)
        return self.roles["legs"][part].get(role)

    def role_keys(self) -> list:
        """Role keys of every mapped joint, spine first (``SPINE_ORDER``), then legs."""
        keys = [role_key("spine", r) for r in SPINE_ORDER if r in self.roles["spine"]]
        for foot in FEET:
            keys += [role_key(foot, r) for r in LEG_ROLES if r in self.roles["legs"][foot]]
        return keys

    def scaled(self, k: float) -> "Morphology":
        """The same animal uniformly scaled by ``k`` (lengths, offsets, placements)."""
        k = float(k)
        if not (np.isfinite(k) and k > 0):
            raise ValidationError(f"scale: expected a positive number, got {k}")
        skel = Skeleton(self.skeleton.names, self.skeleton.parents, self.skeleton.offsets * k)
        pl = replace(self.placement, offset=self.placement.offset * k, residual=self.placement.residual * k)
        return replace(self, segment_lengths=self.segment_lengths * k, link_lengths=self.link_lengths * k,
                       spine_lengths=self.spine_lengths * k, spine_rest=self.spine_rest * k,
                       skeleton=skel, placement=pl, leg_length=self.leg_length * k)

    def to_dict(self) -> dict:
        """Segment lengths by name (CLI JSON)."""
        legs = {}
        for i, foot in enumerate(FEET):
            names = SEGMENT_NAMES["fore" if foot in FORE else "hind"]
            row = self.segment_lengths[i]
            if not self.has_phalanx[i]:
                names = names[:2] + (names[2] + "+phalanges",)
            legs[foot] = {n: float(v) for n, v in zip(names, row) if np.isfinite(v)}
            legs[foot]["link"] = float(self.link_lengths[i])
            legs[foot]["total"] = float(self.leg_totals[i])
        spine = {f"{p}->{c}": float(v) for (c, p), v in zip(SPINE_SEGMENTS, self.spine_lengths) if np.isfinite(v)}
        return {"leg_length": float(self.leg_length), "legs": legs, "spine": spine,
                "n_joints": self.skeleton.n_joints}


def rig_roles(rig) -> dict:
    """A QuadrupedRig as the morphology's role dict (leg roles of ``LEG_ROLES``)."""
    legs = {foot: dict(rig.legs[foot]) for foot in FEET}
    spine = {r: rig.spine[r] for r in SPINE_ORDER if r in rig.spine}
    return {"spine": spine, "legs": legs}


def rig_from_roles(roles: dict, names, method: str = "s4d"):
    """The QuadrupedRig of a morphology's role dict."""
    from mkmquad.rigging import QuadrupedRig
    legs = {foot: {r: roles["legs"][foot][r] for r in LEG_ROLES if r in roles["legs"][foot]} for foot in FEET}
    return QuadrupedRig(spine=dict(roles["spine"]), legs=legs, names=tuple(names), method=method)


#: body parts of a normalized motion: what a track's values belong to (blending weighs each
#: part with its own priority, ``mkmquad.animation.blend``)
BODY_PARTS = ("root", "spine", "head", "tail") + FEET
#: how a track's values are interpolated and blended: as they are (``scalar``, ``vector``),
#: renormalized (``unit``: directions, plane normals), on one hemisphere then renormalized
#: (``quaternion``)
TRACK_KINDS = ("scalar", "vector", "unit", "quaternion")


@dataclass(frozen=True)
class Track:
    """One per-frame track of a :class:`NormalizedMotion`.

    Attributes
    ----------
    shape : tuple
        Trailing shape (after the frame axis); ``"joints"`` stands for the number of
        placement joints.
    frame : str
        The frame its vectors are expressed in.
    kind : str
        One of :data:`TRACK_KINDS`.
    part : str or tuple of str
        The :data:`BODY_PARTS` entry of the whole track, or one per column (first trailing
        axis); ``"anchor"``: each joint's placement anchor.
    units : str
    meaning : str
    """

    shape: tuple
    frame: str
    kind: str
    part: object
    units: str
    meaning: str


#: parts of the SPINE_SEGMENTS columns: bust <- pelvis, neck <- bust, head <- neck, tail tip <- pelvis
_SPINE_COLUMNS = ("spine", "head", "head", "tail")

#: the per-frame tracks of a NormalizedMotion (the dataclass fields, the S4D datasets, the
#: blending and the time warps all follow this table)
TRACKS = {
    "root_position": Track((3,), "world", "vector", "root", "leg lengths",
                           "pelvis position minus the ground height (on Y), divided by leg_length"),
    "root_orientation": Track((4,), "world", "quaternion", "root", "1",
                              "pelvis frame P as a quaternion (x, y, z, w), world <- P"),
    "bust_orientation": Track((4,), "pelvis", "quaternion", "spine", "1",
                              "bust frame B relative to P (x, y, z, w): B = P @ R(q)"),
    "head_orientation": Track((4,), "pelvis", "quaternion", "head", "1",
                              "head frame H relative to P (x, y, z, w): H = P @ R(q)"),
    "spine_direction": Track((4, 3), "pelvis", "unit", _SPINE_COLUMNS, "1",
                             "unit direction of each spine segment (SPINE_SEGMENTS), parent -> child; NaN without a tail tip"),
    "spine_scale": Track((4,), "-", "scalar", _SPINE_COLUMNS, "1",
                         "spine segment length / morphology spine length (1 when rigid)"),
    "link_direction": Track((4, 3), "pelvis", "unit", FEET, "1",
                            "unit direction bust -> shoulder (fore), pelvis -> hip (hind)"),
    "link_scale": Track((4,), "-", "scalar", FEET, "1", "link length / morphology link length (1 for a rigid link)"),
    "leg_direction": Track((4, 3), "pelvis", "unit", FEET, "1", "unit direction shoulder/hip -> extremity"),
    "s1": Track((4,), "-", "scalar", FEET, "1", "|shoulder/hip -> wrist/ankle| / (l1 + l2)"),
    "s2": Track((4,), "-", "scalar", FEET, "1", "|wrist/ankle -> extremity| / (l3 + l4)"),
    "s3": Track((4,), "-", "scalar", FEET, "1", "|shoulder/hip -> extremity| / (l1 + l2 + l3 + l4)"),
    "plane_wrist": Track((4, 3), "shoulder/hip", "unit", FEET, "1",
                         "unit normal of the plane (root, wrist, extremity): (E - R) x (W - R)"),
    "plane_mid": Track((4, 3), "shoulder/hip", "unit", FEET, "1",
                       "unit normal of the plane (root, elbow/knee, wrist): (W - R) x (M - R)"),
    "plane_phalanx": Track((4, 3), "shoulder/hip", "unit", FEET, "1",
                           "unit normal of the plane (wrist, phalanx joint, extremity): (E - W) x (Ph - W); "
                           "NaN without a phalanx joint"),
}

#: the per-frame track of the unmapped joints, present only for a morphology with placement
#: joints (its middle axis follows ``Placement.joints``)
PLACEMENT_TRACK = ("placement_delta", Track(
    ("joints", 3), "anchor (placement/anchor)", "vector", "anchor", "leg lengths",
    "captured position minus its rigid placement (base + A offset), in the anchor frame A, "
    "divided by leg_length; one row per placement joint"))


@dataclass(frozen=True)
class NormalizedMotion:
    """A motion in the normalized quadruped skeleton, with its constraints.

    Every per-frame array has ``n_frames`` rows; see ``TRACKS`` for the frame each is
    expressed in.  Arrays over legs have 4 columns in ``FEET`` order, arrays over spine
    segments 4 columns in ``SPINE_SEGMENTS`` order.

    Attributes
    ----------
    fps : float
    root_position : ndarray (F, 3)
    root_orientation, bust_orientation, head_orientation : ndarray (F, 4)
        Quaternions scalar-last.
    spine_direction : ndarray (F, 4, 3)
    spine_scale : ndarray (F, 4)
    link_direction : ndarray (F, 4, 3)
    link_scale : ndarray (F, 4)
    leg_direction : ndarray (F, 4, 3)
    s1, s2, s3 : ndarray (F, 4)
    plane_wrist, plane_mid, plane_phalanx : ndarray (F, 4, 3)
    placement_delta : ndarray (F, N, 3) or None
        Per unmapped joint (``morphology.placement`` order): the captured position minus
        its rigid placement, in the anchor frame, divided by the leg length.  Decoding adds
        it back (times the target's leg length), so every joint of the source comes back
        exactly; None (a file written before it existed) decodes the rigid placement.
    ground_height : float
        Metres (Y) of the flat ground the motion stands on; decoding keeps it.
    morphology : Morphology
        The source animal.
    supports : SupportPhases
        Support phases per foot (frames of this motion).
    pattern : dict or None
        Locomotion pattern: ``value``, ``auto`` and the classifier's evidence.
    metadata : dict
        ``source`` (provenance), ``settings`` (creation settings), ``tool_version``.
    """

    fps: float
    root_position: np.ndarray
    root_orientation: np.ndarray
    bust_orientation: np.ndarray
    head_orientation: np.ndarray
    spine_direction: np.ndarray
    spine_scale: np.ndarray
    link_direction: np.ndarray
    link_scale: np.ndarray
    leg_direction: np.ndarray
    s1: np.ndarray
    s2: np.ndarray
    s3: np.ndarray
    plane_wrist: np.ndarray
    plane_mid: np.ndarray
    plane_phalanx: np.ndarray
    ground_height: float
    morphology: Morphology
    supports: SupportPhases
    pattern: dict | None = None
    metadata: dict = field(default_factory=dict)
    placement_delta: np.ndarray | None = None

    def __post_init__(self):
        n = np.asarray(self.root_position).shape[0]
        for name, track in TRACKS.items():
            a = np.asarray(getattr(self, name), dtype=np.float64)
            if a.shape != (n,) + track.shape:
                raise ValidationError(f"{name}: expected shape {(n,) + track.shape}, got {a.shape}")
            object.__setattr__(self, name, a)
        if self.placement_delta is not None:
            a = np.asarray(self.placement_delta, dtype=np.float64)
            want = (n, len(self.morphology.placement), 3)
            if a.ndim == 3 and a.shape[1:] == want[1:] and a.shape[0] != n:
                # Tracks resampled without it: the unmapped joints fall back to their rigid
                # placement (what a motion without the track decodes to).
                warn(f"placement_delta has {a.shape[0]} frames, the other tracks {n}: dropped (unmapped "
                     "joints get their rigid placement); resample it with the other tracks")
                object.__setattr__(self, "placement_delta", None)
                a = None
            elif a.shape != want:
                raise ValidationError(f"placement_delta: expected shape {want}, got {a.shape}")
        if self.placement_delta is not None:
            if not np.all(np.isfinite(a)):
                raise ValidationError("placement_delta: expected finite values")
            object.__setattr__(self, "placement_delta", a)
        if not (np.isfinite(self.fps) and self.fps > 0):
            raise ValidationError(f"fps: expected a positive number, got {self.fps}")
        if self.supports is not None and self.supports.n_frames != n:
            raise ValidationError(f"supports: expected {n} frames, got {self.supports.n_frames}")

    @property
    def n_frames(self) -> int:
        return int(self.root_position.shape[0])

    def tracks(self) -> dict:
        """``{name: array}`` of every per-frame track (``TRACKS`` order, then
        ``placement_delta`` when the motion has it): slicing them all slices the motion."""
        out = {name: getattr(self, name) for name in TRACKS}
        if self.placement_delta is not None:
            out["placement_delta"] = self.placement_delta
        return out
