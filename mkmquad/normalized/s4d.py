"""S4D files: a normalized quadruped motion, its constraints and pattern, in HDF5.

The schema (every group, dataset and attribute, with shape, frame and units) is in
``docs/s4d.md``.  In short::

    /                 attrs: format = "mkmquad-s4d", format_version = 2, tool, tool_version,
                      created, n_frames, fps, units, up, conventions
    /source           attrs: provenance (file, sha256, format, units, up ...)
    /settings         attrs: creation settings (json + flat scalars)
    /morphology       segment/link/spine lengths, skeleton, roles, placement
    /motion           one dataset per normalized track (mkmquad.normalized.model.TRACKS), and
                      placement_delta (F, N, 3): the unmapped joints' per-frame offsets
                      (optional: files without it decode the rigid placement)
    /constraints      ground height, thresholds; /constraints/<foot>/phases (K, 2) [start, end)
    /pattern          attrs: value, auto, json (evidence)

Integrity: every dataset is gzip-compressed with HDF5's fletcher32 checksum; the file is
written with HDF5 1.10 object headers (``libver=("v110", "v110")``), whose metadata carry
checksums too, and strings are fixed-length UTF-8 (kept in the checksummed headers rather
than the unchecked global heap).  Stock HDF5 1.10+ tools (``h5dump``, HDFView) read it.
Files are written to a temporary file and renamed (:func:`mkmquad.formats.atomic.atomic_path`).

Readers check ``format`` and ``format_version`` first and refuse anything else with one
fixed message (:func:`unreadable_message`); damaged files raise
:class:`~mkmquad.errors.FormatError`.
"""

from __future__ import annotations

import datetime as _dt
import json
import os

import numpy as np

from mkmquad.core.jsonable import json_default
from mkmquad.core.vocabulary import FEET, LEG_ROLES
from mkmquad.errors import FormatError, S4DVersionError

FORMAT = "mkmquad-s4d"
FORMAT_VERSION = 2
#: versions this reader reads: 1 (no placement/keep_lengths, no motion/placement_delta),
#: 2 (both; placement_delta only for motions with unmapped joints) -- docs/s4d.md
READ_VERSIONS = (1, 2)
#: HDF5 file format bounds: 1.10 object headers (checksummed), readable by HDF5 >= 1.10
LIBVER = ("v110", "v110")
HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"
_FILTERS = dict(compression="gzip", compression_opts=4, shuffle=True, fletcher32=True)
#: the role columns of /morphology/roles/legs as the file's description names them (the
#: schema's words, kept as written in version 1 files); column c holds role LEG_ROLES[c]
LEG_ROLE_COLUMNS = ("root", "mid", "wrist", "phalanx", "extremity")
#: role keys as the placement datasets write them ("LF/wrist") <-> role keys inside ("LF/distal")
_KEY_OF_FILE = {f"{foot}/{col}": f"{foot}/{role}" for foot in FEET
                for col, role in zip(LEG_ROLE_COLUMNS, LEG_ROLES) if col != role}
_FILE_OF_KEY = {v: k for k, v in _KEY_OF_FILE.items()}
SPINE_ROLE_COLUMNS = ("head", "neck", "bust", "pelvis", "tail_tip")


def unreadable_message(path, fmt, version) -> str:
    """The one message for a file of an unknown format or version."""
    return (f"{os.fspath(path)}: not an S4D file this mkmquad can read (format {fmt!r} version {version!r}; "
            f"this version reads {FORMAT} versions {', '.join(map(str, READ_VERSIONS))})")


# --------------------------------------------------------------------------- writing

def _str_dtype(n):
    import h5py
    return h5py.string_dtype("utf-8", max(1, n))


def _set_str(obj, name, value):
    b = str(value).encode("utf-8")
    obj.attrs.create(name, np.array(b, dtype=_str_dtype(len(b))))


def _set_attr(obj, name, value):
    """Attribute from a Python scalar: str -> fixed UTF-8, bool, int, float; None -> ''."""
    if value is None:
        _set_str(obj, name, "")
    elif isinstance(value, (bool, np.bool_)):
        obj.attrs[name] = np.bool_(value)
    elif isinstance(value, (int, np.integer)):
        obj.attrs[name] = np.int64(value)
    elif isinstance(value, (float, np.floating)):
        obj.attrs[name] = np.float64(value)
    else:
        _set_str(obj, name, value)


def _json(value) -> str:
    def default(o):
        # Settings may hold enum-like objects or paths: keep what they say, never fail a write.
        try:
            return json_default(o)
        except TypeError:
            return o.value if hasattr(o, "value") else str(o)
    return json.dumps(value, sort_keys=True, default=default)


def _dataset(group, name, data, *, units="", frame="", columns="", description=""):
    data = np.asarray(data)
    ds = group.create_dataset(name, data=data, **_FILTERS)
    for key, val in (("units", units), ("frame", frame), ("columns", columns), ("description", description)):
        if val:
            _set_str(ds, key, val)
    _written(ds)
    return ds


def _written(ds):
    """Write the chunks now: otherwise HDF5 places them when the dataset object is closed, i.e.
    when Python frees it, which a reference held a little longer (a sampling profiler such as
    Dask's holds stack frames) moves, and with it the file layout: same motion, other bytes."""
    ds.flush()


def _str_dataset(group, name, values, description=""):
    enc = [str(v).encode("utf-8") for v in values]
    n = max([len(b) for b in enc] + [1])
    ds = group.create_dataset(name, data=np.array(enc, dtype=_str_dtype(n)).reshape(len(enc)), **_FILTERS)
    if description:
        _set_str(ds, "description", description)
    _written(ds)
    return ds


def _columns(name, shape) -> str:
    """Axis meaning of a track dataset, e.g. ``frame x (LF RF LH RH) x (x y z)``."""
    group = ("pelvis->bust bust->neck neck->head pelvis->tail_tip" if name.startswith("spine")
             else "LF RF LH RH")
    if shape == (3,):
        return "frame x (x y z)"
    if shape == (4,) and "orientation" in name:
        return "frame x (x y z w)"
    if shape == (4,):
        return f"frame x ({group})"
    return f"frame x ({group}) x (x y z)"


def _flat_scalars(group, mapping):
    for key, val in mapping.items():
        if isinstance(val, (str, bool, int, float, np.integer, np.floating, np.bool_)) or val is None:
            _set_attr(group, key, val)


def _created_now() -> str:
    epoch = os.environ.get("SOURCE_DATE_EPOCH")
    when = (_dt.datetime.fromtimestamp(int(epoch), _dt.timezone.utc) if epoch and epoch.isdigit()
            else _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0))
    return when.isoformat()


def _write_motion(mo, nm) -> None:
    """``/motion``: one dataset per track of the table, and the placement track when present."""
    from mkmquad.normalized.model import PLACEMENT_TRACK, TRACKS
    _set_str(mo, "description", "normalized tracks, one row per frame (mkmquad.normalized.model.TRACKS)")
    for name, t in TRACKS.items():
        _dataset(mo, name, getattr(nm, name), units=t.units, frame=t.frame, columns=_columns(name, t.shape),
                 description=t.meaning)
    if nm.placement_delta is not None:
        name, t = PLACEMENT_TRACK
        _dataset(mo, name, nm.placement_delta, units=t.units, frame=t.frame,
                 columns="frame x (morphology/placement/joints) x (x y z)", description=t.meaning)


def _write_constraints(co, nm) -> None:
    """``/constraints``: ground height, thresholds, support phases and duty factor per foot."""
    sup = nm.supports
    co.attrs["ground_height"] = np.float64(nm.ground_height)
    _set_str(co, "ground_units", "m")
    thresholds = dict(getattr(sup, "thresholds", {}) or {})
    _set_str(co, "thresholds_json", _json(thresholds))
    _flat_scalars(co, thresholds)
    _set_str(co, "description", "support phases per foot: (K, 2) int64 [start, end) frame pairs")
    for foot in FEET:
        g = co.create_group(foot)
        ph = sup.phases(foot) if sup is not None else np.zeros((0, 2), np.int64)
        _dataset(g, "phases", np.asarray(ph, dtype=np.int64).reshape(-1, 2), units="frames",
                 columns="start end", description="support phases, half-open [start, end)")
        g.attrs["duty_factor"] = np.float64(sup.duty_factor(foot) if sup is not None else 0.0)


def write(path, nmotion, *, created: str | None = None) -> str:
    """Write a NormalizedMotion to an S4D file, atomically.

    Parameters
    ----------
    path : str or path-like
    nmotion : NormalizedMotion
    created : str, optional
        ISO 8601 creation time to record; default: ``$SOURCE_DATE_EPOCH`` when set (the
        reproducible-builds convention, which ``mkmquad batch`` sets so that the same inputs
        give byte-identical files), else now, UTC.

    Returns
    -------
    str
        The creation time recorded.
    """
    import h5py

    from mkmquad.formats.atomic import atomic_path

    nm = nmotion
    md = nm.metadata or {}
    morph = nm.morphology
    created = created or _created_now()
    with atomic_path(path) as tmp:
        with h5py.File(tmp, "w", libver=LIBVER) as f:
            _set_str(f, "format", FORMAT)
            f.attrs["format_version"] = np.int64(FORMAT_VERSION)
            _set_str(f, "tool", "mkmquad")
            _set_str(f, "tool_version", md.get("tool_version", ""))
            _set_str(f, "created", created)
            f.attrs["n_frames"] = np.int64(nm.n_frames)
            f.attrs["fps"] = np.float64(nm.fps)
            _set_str(f, "units", "m")
            _set_str(f, "up", "y")
            _set_str(f, "conventions", "metres, Y up, right-handed; quaternions (x, y, z, w); frames 0-based, "
                                       "intervals half-open [start, end); feet LF RF LH RH")
            _set_str(f, "schema", "docs/s4d.md of mkmquad")

            src = f.create_group("source")
            _flat_scalars(src, md.get("source", {}))
            st = f.create_group("settings")
            settings = dict(md.get("settings", {}))
            _set_str(st, "json", _json(settings))
            _flat_scalars(st, settings)
            fr = md.get("frames", {})
            for k in ("pelvis", "bust", "head"):
                _set_str(st, f"{k}_frame_from", fr.get(k, "positions"))

            _write_morphology(f.create_group("morphology"), morph)

            _write_motion(f.create_group("motion"), nm)
            _write_constraints(f.create_group("constraints"), nm)

            pa = f.create_group("pattern")
            pat = nm.pattern
            _set_attr(pa, "value", "" if pat is None else pat.get("value"))
            pa.attrs["auto"] = np.bool_(False if pat is None else bool(pat.get("auto", False)))
            _set_str(pa, "json", _json(pat))
        # mkstemp creates the temporary file 0600; give the result the usual umask mode.
        mask = os.umask(0)
        os.umask(mask)
        os.chmod(tmp, 0o666 & ~mask)
    return created


def _write_morphology(g, morph):
    g.attrs["leg_length"] = np.float64(morph.leg_length)
    _set_str(g, "skeleton_from", morph.skeleton_from)
    _set_str(g, "leg_length_units", "m")
    _set_str(g, "description", "source animal: median segment lengths (m), skeleton to rebuild, joint placement")
    _dataset(g, "segment_lengths", morph.segment_lengths, units="m", columns="(LF RF LH RH) x "
             "(humerus/femur radius/tibia metacarpal/metatarsal phalanges)",
             description="median lengths; no phalanx joint: column 3 = wrist/ankle->extremity, column 4 = NaN")
    _dataset(g, "link_lengths", morph.link_lengths, units="m", columns="LF RF LH RH",
             description="bust->shoulder (fore), pelvis->hip (hind), median")
    _dataset(g, "spine_lengths", morph.spine_lengths, units="m",
             columns="pelvis->bust bust->neck neck->head pelvis->tail_tip", description="median; NaN without a tail tip")
    _dataset(g, "spine_rest", morph.spine_rest, units="m", frame="pelvis",
             columns="(pelvis->bust bust->neck neck->head pelvis->tail_tip) x (x y z)",
             description="mean spine segment vectors in the pelvis frame")
    sk = g.create_group("skeleton")
    _str_dataset(sk, "names", morph.skeleton.names, "joint names")
    _dataset(sk, "parents", morph.skeleton.parents.astype(np.int64), description="parent index, -1 for the root")
    _dataset(sk, "offsets", morph.skeleton.offsets, units="m", frame="parent joint (rest pose)", columns="x y z",
             description="rest offsets")
    ro = g.create_group("roles")
    spine = [morph.roles["spine"].get(r, "") for r in SPINE_ROLE_COLUMNS]
    _str_dataset(ro, "spine", spine, "joint name per role " + " ".join(SPINE_ROLE_COLUMNS) + " ('' = absent)")
    legs = [morph.roles["legs"][f].get(r, "") for f in FEET for r in LEG_ROLES]
    ds = _str_dataset(ro, "legs", legs, "joint name per (foot, role), row-major (LF RF LH RH) x "
                      "(" + " ".join(LEG_ROLE_COLUMNS) + "), '' = absent")
    ds.attrs["shape"] = np.array([4, 5], dtype=np.int64)
    pl = g.create_group("placement")
    _set_str(pl, "description", "unmapped joints: base(kind) + anchor frame @ offset (docs/s4d.md)")
    p = morph.placement
    _str_dataset(pl, "joints", p.joints)
    _str_dataset(pl, "anchor", [_FILE_OF_KEY.get(k, k) for k in p.anchor], "role key of the anchor")
    _str_dataset(pl, "target", [_FILE_OF_KEY.get(k, k) for k in p.target], "role key of the far end ('' for kind joint)")
    _str_dataset(pl, "kind", p.kind, "joint | lerp | spline")
    _dataset(pl, "fraction", p.fraction, units="1")
    _dataset(pl, "offset", p.offset, units="m", frame="anchor", columns="x y z")
    _dataset(pl, "residual", p.residual, units="m", description="RMS placement error on the source motion")
    _dataset(pl, "keep_lengths", p.keep_lengths.astype(bool),
             description="put back at its two bone lengths after placement (true/false)")


# --------------------------------------------------------------------------- reading

class _Reader:
    """Checked access to an open S4D file; every problem becomes a FormatError."""

    def __init__(self, path, f):
        self.path, self.f = path, f

    def node(self, name):
        if name not in self.f:
            raise FormatError(self.path, f"missing {'/' + name}", expected="an S4D version 1 file", found="nothing")
        return self.f[name]

    def array(self, name, shape=None, dtype=np.float64):
        ds = self.node(name)
        if not hasattr(ds, "shape"):
            raise FormatError(self.path, f"/{name} is not a dataset", expected="a dataset", found="a group")
        a = ds[()]
        if dtype is not None:
            try:
                a = np.asarray(a, dtype=dtype)
            except (TypeError, ValueError):
                raise FormatError(self.path, f"bad /{name}", expected=str(np.dtype(dtype)), found=str(ds.dtype)) from None
        if shape is not None:
            ok = a.ndim == len(shape) and all(s is None or s == t for s, t in zip(shape, a.shape))
            if not ok:
                want = "(" + ", ".join("n" if s is None else str(s) for s in shape) + ")"
                raise FormatError(self.path, f"bad /{name}", expected=f"shape {want}", found=f"shape {a.shape}")
        return a

    def strings(self, name, n=None):
        a = self.array(name, None if n is None else (n,), dtype=None)
        return [_decode(x) for x in np.atleast_1d(a)]

    def attr(self, obj_name, key, default=KeyError):
        obj = self.f if obj_name == "/" else self.node(obj_name)
        if key not in obj.attrs:
            if default is KeyError:
                raise FormatError(self.path, f"missing attribute {key!r} on {obj_name}", expected="an S4D version 1 file",
                                  found="nothing")
            return default
        return _plain(obj.attrs[key])


def _decode(x):
    if isinstance(x, (bytes, np.bytes_)):
        return bytes(x).decode("utf-8", errors="replace")
    return str(x)


def _plain(v):
    if isinstance(v, (bytes, np.bytes_)):
        return _decode(v)
    if isinstance(v, np.ndarray):
        return v.tolist() if v.ndim else _plain(v[()])
    if isinstance(v, np.bool_):
        return bool(v)
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, np.floating):
        return float(v)
    return v


def _attrs(obj) -> dict:
    return {k: _plain(obj.attrs[k]) for k in obj.attrs}


def check_version(path, f) -> tuple:
    """``(format, format_version)`` of an open file; S4DVersionError unless this reader's."""
    fmt = _plain(f.attrs["format"]) if "format" in f.attrs else None
    ver = _plain(f.attrs["format_version"]) if "format_version" in f.attrs else None
    if fmt != FORMAT or not isinstance(ver, int) or isinstance(ver, bool) or ver not in READ_VERSIONS:
        raise S4DVersionError(unreadable_message(path, fmt, ver))
    return fmt, ver


def _open(path):
    import h5py
    path = os.fspath(path)
    if not os.path.exists(path):
        raise FormatError(path, "no such file")
    try:
        with open(path, "rb") as fh:
            head = fh.read(8)
    except OSError as exc:
        raise FormatError(path, f"cannot read file: {exc.strerror or exc}") from None
    if head != HDF5_SIGNATURE:
        raise S4DVersionError(unreadable_message(path, "not HDF5", None))
    try:
        return h5py.File(path, "r")
    except OSError as exc:
        raise FormatError(path, "corrupted or truncated S4D file", expected="a complete HDF5 file",
                          found=_h5_reason(exc)) from None


def _h5_reason(exc) -> str:
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    return text[:160]


def read(path):
    """Read an S4D file.

    Returns
    -------
    NormalizedMotion
        ``metadata`` holds ``format``, ``format_version``, ``created``, ``tool_version``,
        ``source``, ``settings`` and ``frames``.

    Raises
    ------
    S4DVersionError
        Not an S4D file of this format version (the fixed message).
    FormatError
        Truncated, corrupted (checksum), or missing/ill-shaped datasets.
    """
    f = _open(path)
    try:
        _, version = check_version(path, f)
        return _read(os.fspath(path), f, version)
    except (FormatError, S4DVersionError):
        raise
    except (OSError, KeyError, ValueError, TypeError, RuntimeError, IndexError) as exc:
        raise FormatError(path, "corrupted S4D file", expected="intact datasets (fletcher32 checksums)",
                          found=_h5_reason(exc)) from None
    finally:
        f.close()


def _keep_lengths(r, f, m, version):
    """Version 1 has no keep_lengths: no placed chain joint keeps its bone lengths."""
    if version == 1 and "morphology/placement/keep_lengths" not in f:
        return np.zeros(m, dtype=bool)
    return r.array("morphology/placement/keep_lengths", (m,), bool)


def _read(path, f, version=FORMAT_VERSION):
    from mkmquad.core.contact import SupportPhases, mask_from_phases
    from mkmquad.core.skeleton import Skeleton
    from mkmquad.errors import MkmquadError
    from mkmquad.normalized.model import TRACKS, Morphology, NormalizedMotion, Placement

    r = _Reader(path, f)
    n = r.attr("/", "n_frames")
    fps = r.attr("/", "fps")
    if not isinstance(n, int) or n < 0:
        raise FormatError(path, "bad n_frames", expected="an integer >= 0", found=repr(n))
    if not isinstance(fps, (int, float)) or not (np.isfinite(fps) and fps > 0):
        raise FormatError(path, "bad fps", expected="a positive number", found=repr(fps))
    # morphology
    seg = r.array("morphology/segment_lengths", (4, 4))
    links = r.array("morphology/link_lengths", (4,))
    spine = r.array("morphology/spine_lengths", (4,))
    rest = r.array("morphology/spine_rest", (4, 3))
    names = r.strings("morphology/skeleton/names")
    parents = r.array("morphology/skeleton/parents", (len(names),), np.int64)
    offsets = r.array("morphology/skeleton/offsets", (len(names), 3))
    spine_roles = r.strings("morphology/roles/spine", len(SPINE_ROLE_COLUMNS))
    leg_roles = r.strings("morphology/roles/legs", len(FEET) * len(LEG_ROLE_COLUMNS))
    roles = {"spine": {k: v for k, v in zip(SPINE_ROLE_COLUMNS, spine_roles) if v},
             "legs": {foot: {k: leg_roles[i * 5 + c] for c, k in enumerate(LEG_ROLES) if leg_roles[i * 5 + c]}
                      for i, foot in enumerate(FEET)}}
    pj = r.strings("morphology/placement/joints")
    m = len(pj)
    anchor, target = ([_KEY_OF_FILE.get(k, k) for k in r.strings(f"morphology/placement/{d}", m)]
                      for d in ("anchor", "target"))
    placement = Placement(pj, anchor, target,
                          r.strings("morphology/placement/kind", m), r.array("morphology/placement/fraction", (m,)),
                          r.array("morphology/placement/offset", (m, 3)), r.array("morphology/placement/residual", (m,)),
                          _keep_lengths(r, f, m, version))
    try:
        skel = Skeleton(tuple(names), parents, offsets)
        _check_roles(path, roles, skel, placement)
        skel_from = r.attr("morphology", "skeleton_from", "source")
        if skel_from not in ("source", "roles"):
            raise FormatError(path, "bad /morphology skeleton_from", expected="source or roles", found=repr(skel_from))
        morph = Morphology(seg, links, spine, rest, skel, roles, placement, float(r.attr("morphology", "leg_length")),
                           skel_from)
    except MkmquadError as exc:
        if isinstance(exc, FormatError):
            raise
        raise FormatError(path, "bad /morphology", expected="a valid skeleton and roles", found=str(exc)) from None
    # motion
    tracks = {}
    for name, t in TRACKS.items():
        tracks[name] = r.array(f"motion/{name}", (n,) + t.shape)
    # Optional in version 1 (files written before it existed decode the rigid placement).
    delta = r.array("motion/placement_delta", (n, m, 3)) if "motion/placement_delta" in f else None
    if delta is not None and not np.all(np.isfinite(delta)):
        raise FormatError(path, "bad /motion/placement_delta", expected="finite numbers", found="NaN or infinity")
    # constraints
    cols = []
    for foot in FEET:
        ph = r.array(f"constraints/{foot}/phases", (None, 2), np.int64)
        if ph.size and (np.any(ph[:, 0] < 0) or np.any(ph[:, 1] > n) or np.any(ph[:, 1] <= ph[:, 0])
                        or np.any(ph[1:, 0] < ph[:-1, 1])):
            raise FormatError(path, f"bad /constraints/{foot}/phases", expected=f"sorted disjoint [start, end) within 0..{n}",
                              found=str(ph.tolist()[:4]))
        cols.append(mask_from_phases(ph, n))
    thresholds = _loads(path, r.attr("constraints", "thresholds_json", "{}"), "/constraints thresholds_json")
    ground = float(r.attr("constraints", "ground_height"))
    sup = SupportPhases(np.stack(cols, axis=1) if n else np.zeros((0, 4), bool), float(fps), ground, thresholds)
    pattern = _loads(path, r.attr("pattern", "json", "null"), "/pattern json")
    settings = _loads(path, r.attr("settings", "json", "{}"), "/settings json")
    frames = {k: r.attr("settings", f"{k}_frame_from", "positions") for k in ("pelvis", "bust", "head")}
    meta = {"format": FORMAT, "format_version": version, "created": r.attr("/", "created", ""),
            "tool_version": r.attr("/", "tool_version", ""), "source": _attrs(r.node("source")),
            "settings": settings, "frames": frames, "path": path}
    try:
        return NormalizedMotion(fps=float(fps), **tracks, ground_height=ground, morphology=morph, supports=sup,
                                pattern=pattern, metadata=meta, placement_delta=delta)
    except MkmquadError as exc:
        raise FormatError(path, "bad /motion", found=str(exc)) from None


def _loads(path, text, what):
    try:
        return json.loads(text)
    except (TypeError, ValueError):
        raise FormatError(path, f"bad {what}", expected="JSON", found=repr(str(text)[:40])) from None


def _check_roles(path, roles, skel, placement):
    need = ("pelvis", "bust", "neck", "head")
    missing = [r for r in need if r not in roles["spine"]]
    if missing:
        raise FormatError(path, "bad /morphology/roles/spine", expected="pelvis bust neck head", found=f"missing {missing}")
    for foot in FEET:
        miss = [col for col, r in zip(LEG_ROLE_COLUMNS, LEG_ROLES) if r != "phalanx" and r not in roles["legs"][foot]]
        if miss:
            raise FormatError(path, f"bad /morphology/roles/legs ({foot})", expected=" ".join(LEG_ROLE_COLUMNS),
                              found=f"missing {miss}")
    for name in list(roles["spine"].values()) + [v for leg in roles["legs"].values() for v in leg.values()] \
            + list(placement.joints):
        if name not in skel:
            raise FormatError(path, "bad /morphology", expected="role and placement joints in the skeleton",
                              found=repr(name))


def summary(nm) -> dict:
    """What ``mkmquad inspect --json`` prints (the keys of docs/cli.md first)."""
    md = nm.metadata or {}
    sup = nm.supports
    return {
        "format": md.get("format", FORMAT), "format_version": md.get("format_version", FORMAT_VERSION),
        "created": md.get("created", ""), "tool_version": md.get("tool_version", ""),
        "n_frames": nm.n_frames, "fps": nm.fps, "duration": nm.n_frames / nm.fps,
        "pattern": nm.pattern,
        "feet": sup.feet_dict(),
        "ground_height": nm.ground_height,
        "thresholds": dict(getattr(sup, "thresholds", {}) or {}),
        "source": md.get("source", {}), "settings": md.get("settings", {}),
        "morphology": nm.morphology.to_dict(),
        "placement": [{"joint": j, "anchor": a, "kind": k, "residual": float(r)}
                      for j, a, k, r in zip(nm.morphology.placement.joints, nm.morphology.placement.anchor,
                                            nm.morphology.placement.kind, nm.morphology.placement.residual)],
        "tracks": {name: list(v.shape) for name, v in nm.tracks().items()},
    }

