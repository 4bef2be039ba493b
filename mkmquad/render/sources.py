"""What a preview draws: animals' joints, bones, feet, supports, gaits and the ground.

:class:`PreviewSource` holds one or many animals as arrays over animals and frames; it is
built from a motion (:func:`from_motion`, supports from the library's detection), from an
S4D file (:func:`from_s4d`, its stored supports, positions from the analytic decode) or
from a ``mkmquad animate`` output folder (:func:`from_animate_dir`: ``herd.npz`` or one BVH
per animal, and ``summary.json``).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass

import numpy as np

from mkmquad.core.vocabulary import FEET
from mkmquad.errors import FormatError
from mkmquad.render.ground import FlatGround, terrain_from_scene, terrain_from_table

#: gait code of a frame outside every gait segment
NO_GAIT = -1


@dataclass
class PreviewSource:
    """Animals to draw, as arrays (metres, Y up; frames 0-based).

    Attributes
    ----------
    positions : ndarray (A, F, J, 3)
        World joint positions; NaN for the padding of animals with fewer than J joints.
    bones : ndarray of int (B, 3)
        ``(animal, child joint, parent joint)`` of every bone drawn.
    bone_foot : ndarray of int (B,)
        Index into ``FEET`` (``LF RF LH RH``) of the leg a bone belongs to, -1 for the body.
    feet : ndarray of int (A, 4)
        Joint marking each foot (its extremity), ``FEET`` order.
    contacts : ndarray of bool (A, F, 4)
        Support of each foot, ``FEET`` order.
    fps : float
        Frame rate of the motion.
    gait_codes : ndarray of int (A, F)
        Index into ``gait_names`` of each frame's gait, ``NO_GAIT`` outside every segment.
    gait_names : tuple of str
    ground : FlatGround, SlopeGround, StepsGround or HeightmapGround
    title : str
        Caption prefix (the file or folder name).
    animal_names : tuple of str, (A,)
    body_size : float
        Median largest extent of one animal (metres).
    """

    positions: np.ndarray
    bones: np.ndarray
    bone_foot: np.ndarray
    feet: np.ndarray
    contacts: np.ndarray
    fps: float
    gait_codes: np.ndarray
    gait_names: tuple
    ground: object
    title: str
    animal_names: tuple
    body_size: float

    @property
    def n_animals(self) -> int:
        return int(self.positions.shape[0])

    @property
    def n_frames(self) -> int:
        return int(self.positions.shape[1])

    def frames(self, start: int, end: int) -> "PreviewSource":
        """The frames ``[start, end)`` (gait codes and contacts cut with them)."""
        from dataclasses import replace
        return replace(self, positions=self.positions[:, start:end], contacts=self.contacts[:, start:end],
                       gait_codes=self.gait_codes[:, start:end])


# --------------------------------------------------------------------------- skeletons

def rig_bones(parents, rig):
    """Bones ``(child, parent)`` and their leg (index into FEET, -1 body) for one skeleton.

    A skeleton with a hierarchy draws every joint-to-parent link; a hierarchy-less one
    (joint tracks) draws the rig's chains: pelvis-bust-neck-head, pelvis-tail tip, and each
    leg from its girdle (bust for the fore legs, pelvis for the hind legs) to its extremity.
    A leg's own bones (below its root joint) get the leg's colour.
    """
    parents = np.asarray(parents, dtype=np.int64)
    leg_of = np.full(parents.shape[0], -1, dtype=np.int64)
    chains = {f: rig.leg_chain(f) for f in FEET}
    for k, f in enumerate(FEET):
        leg_of[chains[f][1:]] = k
    if np.any(parents >= 0):
        child = np.flatnonzero(parents >= 0)
        return child, parents[child], leg_of[child]
    links = []
    sp = [rig.spine_index(r) for r in ("pelvis", "bust", "neck", "head")]
    links += list(zip(sp[1:], sp[:-1]))
    tail = rig.spine_index("tail_tip")
    if tail is not None:
        links.append((tail, sp[0]))
    for f in FEET:
        ch = chains[f]
        girdle = sp[1] if f in ("LF", "RF") else sp[0]
        links += list(zip(ch, [girdle] + ch[:-1]))
    arr = np.array(links, dtype=np.int64).reshape(-1, 2)
    return arr[:, 0], arr[:, 1], leg_of[arr[:, 0]]


def foot_joints(rig) -> np.ndarray:
    """The extremity joint of each foot, ``FEET`` order, ``(4,)``."""
    return np.array([rig.leg_joint(f, "extremity") for f in FEET], dtype=np.int64)


def gait_codes_from_segments(segments_per_animal, n_frames: int):
    """``(A, F)`` codes and the gait names from ``[[(gait, start, end), ...], ...]``."""
    names = sorted({g for segs in segments_per_animal for g, _, _ in segs})
    codes = np.full((len(segments_per_animal), n_frames), NO_GAIT, dtype=np.int64)
    for a, segs in enumerate(segments_per_animal):
        for g, s, e in segs:
            codes[a, max(int(s), 0):max(min(int(e), n_frames), 0)] = names.index(g)
    return codes, tuple(names)


def _stack(parts, body_size, fps, segments, ground, title, names):
    """One PreviewSource from per-animal ``(positions (F, J, 3), child, parent, leg, feet, contact)``."""
    n_frames = parts[0][0].shape[0]
    j_max = max(p[0].shape[1] for p in parts)
    pos = np.full((len(parts), n_frames, j_max, 3), np.nan)
    bones, legs, feet, contacts = [], [], [], []
    for a, (p, child, parent, leg, ft, ct) in enumerate(parts):
        pos[a, :, :p.shape[1]] = p
        bones.append(np.stack([np.full(child.shape, a), child, parent], axis=1))
        legs.append(leg)
        feet.append(ft)
        contacts.append(ct)
    codes, gait_names = gait_codes_from_segments(segments, n_frames)
    return PreviewSource(pos, np.concatenate(bones).astype(np.int64), np.concatenate(legs),
                         np.stack(feet), np.stack(contacts).astype(bool), float(fps), codes, gait_names,
                         ground, title, tuple(names), float(body_size))


# --------------------------------------------------------------------------- single motions

def from_motion(motion, rig, supports, *, title=None, segments=None) -> PreviewSource:
    """A single motion with its support phases and gait segments.

    Parameters
    ----------
    motion : mkmquad.core.Motion
    rig : QuadrupedRig
    supports : SupportPhases
        Drawn as the supporting-feet markers; ``ground_height`` is the flat ground drawn.
    title : str, optional
        Default: the motion's source file name.
    segments : list of (gait, start, end), optional
        Default: the gait analysis of the supports and the pelvis trajectory.
    """
    if segments is None:
        segments = gait_segments(motion.positions, rig, supports)
    child, parent, leg = rig_bones(motion.skeleton.parents, rig)
    title = title or os.path.basename(str(motion.metadata.get("source", "")))
    return _stack([(motion.positions, child, parent, leg, foot_joints(rig), supports.contact)],
                  motion.body_size(), motion.fps, [segments], FlatGround(supports.ground_height), title,
                  (title,))


def gait_segments(positions, rig, supports) -> list:
    """``[(gait, start, end), ...]`` from the library's gait analysis."""
    from mkmquad.analysis.gait import analyse

    root = positions[:, rig.spine_index("pelvis")]
    hips = [rig.leg_joint(f, "root") for f in ("LH", "RH")]
    hip_h = float(np.median(positions[:, hips, 1].mean(axis=1))) - float(supports.ground_height)
    report = analyse(supports, root, hip_h if hip_h > 0 else None)
    return [(s.gait, s.start, s.end) for s in report.segments]


def rig_from_s4d(nm, names):
    """The QuadrupedRig stored in an S4D morphology."""
    from mkmquad.normalized.model import rig_from_roles

    return rig_from_roles(nm.morphology.roles, names, "s4d")


def from_s4d(path) -> PreviewSource:
    """An S4D file on its source morphology (analytic decode) with its stored supports."""
    from mkmquad.normalized import s4d
    from mkmquad.normalized.decode import decode_motion

    nm = s4d.read(path)
    motion = decode_motion(nm, rotations=False)
    rig = rig_from_s4d(nm, motion.names)
    return from_motion(motion, rig, nm.supports, title=os.path.basename(os.fspath(path)))


# --------------------------------------------------------------------------- animate folders

SUMMARY = "summary.json"
HERD = "herd.npz"


def _read_summary(path):
    try:
        with open(path, encoding="utf-8") as fh:
            doc = json.load(fh)
    except json.JSONDecodeError as exc:
        raise FormatError(path, "expected JSON", line=exc.lineno, found=exc.msg) from None
    except UnicodeDecodeError:
        raise FormatError(path, "expected UTF-8 JSON text", found="undecodable bytes") from None
    if not isinstance(doc, dict):
        raise FormatError(path, "expected a JSON object", found=type(doc).__name__)
    fps = doc.get("fps")
    if isinstance(fps, bool) or not isinstance(fps, (int, float)) or not fps > 0:
        raise FormatError(path, "fps", expected="a positive number", found=repr(fps))
    animals = doc.get("animals")
    if not isinstance(animals, list) or not all(isinstance(a, dict) and isinstance(a.get("name"), str)
                                                for a in animals):
        raise FormatError(path, "animals", expected="a list of {name, gaits, ...}", found=repr(animals)[:60])
    return doc


#: the caption's name of a frame inside one of an animal's ``transitions``
TRANSITION = "transition"


def _segments_of(summary_path, animal) -> list:
    """``[(gait, start, end), ...]`` of an animal: its ``gaits``, then its ``transitions``
    (named :data:`TRANSITION`; they win where both cover a frame)."""
    out = []
    for key in ("gaits", "transitions"):
        for i, g in enumerate(animal.get(key) or []):
            try:
                out.append((str(g["gait"]) if key == "gaits" else TRANSITION, int(g["start"]), int(g["end"])))
            except (KeyError, TypeError, ValueError):
                raise FormatError(summary_path, f"animals[{animal['name']}].{key}[{i}]",
                                  expected="{gait, start, end}" if key == "gaits" else "{from, to, start, end}",
                                  found=repr(g)[:60]) from None
    return out


def _herd_arrays(path, n_listed):
    try:
        with np.load(path, allow_pickle=False) as z:
            arr = {k: z[k] for k in z.files}
    except Exception as exc:  # numpy raises several types for a file that is not an npz
        raise FormatError(path, "cannot read", expected="an .npz file", found=type(exc).__name__) from None
    missing = [k for k in ("positions", "names", "parents", "contacts") if k not in arr]
    if missing:
        raise FormatError(path, "missing arrays", expected="positions, names, parents, contacts",
                          found=", ".join(sorted(arr)) or "none")
    pos = np.asarray(arr["positions"], dtype=np.float64)
    if pos.ndim != 4 or pos.shape[-1] != 3:
        raise FormatError(path, "positions", expected="shape (A, F, J, 3)", found=str(pos.shape))
    a, f, j, _ = pos.shape
    if n_listed != a:
        raise FormatError(path, "positions", expected=f"{n_listed} animals (summary.json)", found=str(a))
    names = np.asarray(arr["names"]).astype(str)
    parents = np.asarray(arr["parents"]).astype(np.int64)
    for key, v in (("names", names), ("parents", parents)):
        if v.shape not in ((j,), (a, j)):
            raise FormatError(path, key, expected=f"shape ({j},) or ({a}, {j})", found=str(v.shape))
    contacts = np.asarray(arr["contacts"])
    if contacts.shape != (a, f, 4):
        raise FormatError(path, "contacts", expected=f"shape ({a}, {f}, 4)", found=str(contacts.shape))
    return pos, np.broadcast_to(names, (a, j)), np.broadcast_to(parents, (a, j)), contacts.astype(bool)


def _map_herd_skeletons(path, pos, names, parents, role_map=None):
    """Bones and feet of each animal; the rig is mapped once per distinct skeleton."""
    from mkmquad.rigging import map_quadruped
    from mkmquad.core.skeleton import Skeleton
    from mkmquad.errors import RigError

    keys = [(tuple(n), tuple(p)) for n, p in zip(names, parents)]
    mapped = {}
    for a, key in enumerate(keys):
        if key in mapped:
            continue
        # padding joints (an animal with fewer joints than J) are named "" and have no data
        valid = np.array([bool(n) for n in key[0]])
        nv = int(valid.sum())
        par = np.asarray(key[1][:nv])
        p0 = pos[a, 0, :nv]
        offsets = np.where((par >= 0)[:, None], p0 - p0[np.maximum(par, 0)], p0)
        try:
            rig = map_quadruped(Skeleton(key[0][:nv], par, offsets), pos[a, :, :nv], role_map)
        except RigError as exc:
            raise FormatError(path, f"animal {a}: skeleton does not map to a quadruped", found=str(exc)) from None
        mapped[key] = (rig_bones(par, rig), foot_joints(rig))
    return [mapped[k] for k in keys]


def resolve_terrain(outdir, summary, scene=None):
    """The ground of an animate folder: ``scene`` (a TOML file) if given, else ``summary.json``'s
    ``terrain`` table or ``scene`` path, else flat ``y = 0`` (the scene default)."""
    where = os.path.join(outdir, SUMMARY)
    if scene is not None:
        g = terrain_from_scene(scene)
    elif isinstance(summary.get("terrain"), dict):
        g = terrain_from_table(summary["terrain"], (outdir, os.getcwd()), where)
    elif isinstance(summary.get("scene"), str):
        path = summary["scene"]
        path = path if os.path.isabs(path) else os.path.join(outdir, path)
        g = terrain_from_scene(path) if os.path.isfile(path) else None
    else:
        g = None
    return g if g is not None else FlatGround(0.0)


def from_animate_dir(outdir, *, scene=None, role_map=None) -> PreviewSource:
    """A ``mkmquad animate`` output folder: ``herd.npz`` or ``<name>.bvh`` files, ``summary.json``.

    Parameters
    ----------
    outdir : str
        The folder (docs/cli.md, "Scene file": outputs).
    scene : str, optional
        The scene file, for its terrain when ``summary.json`` does not give one.
    role_map : dict, optional
        A role map (``load_role_map``) for the animals' skeletons; default automatic.
    """
    from mkmquad.core.motion import body_size

    outdir = os.fspath(outdir)
    if not os.path.isdir(outdir):
        raise FormatError(outdir, "no such folder")
    spath = os.path.join(outdir, SUMMARY)
    if not os.path.isfile(spath):
        raise FormatError(outdir, "not an animate output folder", expected=SUMMARY, found="no such file")
    summary = _read_summary(spath)
    animals = summary["animals"]
    if not animals:
        raise FormatError(spath, "animals", expected="at least one animal", found="none")
    segments = [_segments_of(spath, a) for a in animals]
    names = [a["name"] for a in animals]
    hpath = os.path.join(outdir, HERD)
    if os.path.isfile(hpath):
        pos, jnames, parents, contacts = _herd_arrays(hpath, len(animals))
        maps = _map_herd_skeletons(hpath, pos, jnames, parents, role_map)
        parts = [(pos[a], *maps[a][0], maps[a][1], contacts[a]) for a in range(len(animals))]
        sizes = [body_size(pos[a][:, np.isfinite(pos[a, 0, :, 0])]) for a in range(len(animals))]
    else:
        parts, sizes = _bvh_parts(outdir, animals, role_map)
    n = {p[0].shape[0] for p in parts}
    if len(n) != 1:
        raise FormatError(outdir, "animals of different lengths", expected="one frame count",
                          found=", ".join(str(k) for k in sorted(n)))
    ground = resolve_terrain(outdir, summary, scene)
    title = os.path.basename(os.path.normpath(outdir))
    return _stack(parts, float(np.median(sizes)), summary["fps"], segments, ground, title, names)


def _bvh_parts(outdir, animals, role_map=None):
    """One BVH per animal: joints, rig and supports detected on each (loop over files)."""
    from mkmquad.analysis.supports import detect
    from mkmquad.rigging import map_quadruped
    from mkmquad.formats import load_motion

    parts, sizes = [], []
    for a in animals:
        out = a.get("output")
        path = out if isinstance(out, str) and out.endswith(".bvh") else f"{a['name']}.bvh"
        path = path if os.path.isabs(path) else os.path.join(outdir, os.path.basename(path))
        if not os.path.isfile(path):
            raise FormatError(outdir, f"no motion for animal {a['name']!r}",
                              expected=f"{HERD} or {os.path.basename(path)}",
                              found="neither (a summary only: the scene was animated without motion output)")
        m = load_motion(path)
        rig = map_quadruped(m.skeleton, m.positions, role_map)
        sup = detect(m, rig)
        child, parent, leg = rig_bones(m.skeleton.parents, rig)
        parts.append((m.positions, child, parent, leg, foot_joints(rig), sup.contact))
        sizes.append(m.body_size())
    return parts, sizes
