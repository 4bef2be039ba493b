"""``read`` and ``list_takes``: the public FBX reader (``docs/fbx.md``).
"""
from __future__ import annotations

import math
import os

# Standard library only at import time: the worker process imports the fbx package and
# must start fast (no numpy/scipy; they are imported inside the functions that need them).
from mkmquad.errors import FormatError, MkmquadError
from mkmquad.formats.fbx.kinematics import local_transforms
from mkmquad.formats.fbx.protocol import NEEDS_UFBX, WORKER_BUDGET, _decode, _have_ufbx, _matrices, _run_worker
from mkmquad.formats.fbx.worker import _extract_bytes
from mkmquad.formats.fbx.sniff import declares_unit, sniff


# --------------------------------------------------------------------------- public API

def _call(path, request, isolate):
    """Run one extraction (worker subprocess or in-process); FormatError on any failure."""
    if isolate:
        blob = _run_worker(path, request)
    else:
        blob = _extract_bytes(request)
    header, arrays = _decode(path, blob)
    if not header.get("ok"):
        err = header.get("error") or {}
        if err.get("kind") == "no_ufbx":
            raise MkmquadError(NEEDS_UFBX, kind="missing_dependency")
        raise FormatError(path, err.get("message", "unreadable FBX"), frame=err.get("frame"),
                          expected=err.get("expected"), found=err.get("found"), hint=err.get("hint"))
    return header, arrays


def _checked_options(path, fps, units, up, isolate):
    """``(fps or None, isolate)`` after checking the options and that ufbx is there."""
    from mkmquad.core.motion import UNIT_SCALE
    from mkmquad.errors import ValidationError
    try:
        rate_ok = fps is None or (math.isfinite(float(fps)) and float(fps) > 0)
    except (TypeError, ValueError):
        rate_ok = False
    if not rate_ok:
        raise FormatError(path, "bad frame rate", expected="fps > 0", found=str(fps))
    fps = None if fps is None else float(fps)
    if units is not None and units not in UNIT_SCALE:
        raise ValidationError(f"units: expected one of {', '.join(UNIT_SCALE)}, got {units!r}")
    if up is not None and up not in ("y", "z"):
        raise ValidationError(f"up axis: expected one of y, z, got {up!r}")
    if isolate is None:
        isolate = os.environ.get("MKMQUAD_FBX_INPROCESS", "") not in ("1", "true", "yes")
    if not _have_ufbx():
        raise MkmquadError(NEEDS_UFBX, kind="missing_dependency")
    return fps, isolate


def _sample(path, request, isolate):
    """Run the worker(s): the header, rest matrices (J, 3, 4), matrices (F, J, 3, 4) and how
    many workers it took (a worker that spends its memory budget hands over to another)."""
    import numpy as np
    header, arrays = _call(path, request, isolate)
    n_total, n_joints = header["n_frames"], len(header["names"])
    rest_m = _matrices(path, arrays["rest"], n_joints)
    if rest_m.shape[0] != 1:
        raise FormatError(path, "truncated or corrupted FBX: unreadable reader output (rest pose)")
    rest_m = rest_m[0]
    chunks = [_matrices(path, arrays["matrices"], n_joints)]
    done = chunks[0].shape[0]
    workers = 1
    while done < n_total:
        # The previous worker spent its memory budget: another one goes on from there.
        request.update(start=done, nodes=header["node_indices"], fps=header["sampled_fps"],
                       take=header["take"])
        _, more = _call(path, request, isolate)
        block = _matrices(path, more["matrices"], n_joints)
        if block.shape[0] == 0:
            raise FormatError(path, "truncated or corrupted FBX: the ufbx worker made no progress",
                              frame=done)
        chunks.append(block)
        done += block.shape[0]
        workers += 1
    return header, rest_m, (np.concatenate(chunks) if len(chunks) > 1 else chunks[0]), workers


def _units_and_axes(path, mats, rest_m, meta, units, up):
    """The matrices in metres, Y up: an undeclared unit guessed, then the overrides applied
    (``meta`` records what was done)."""
    from mkmquad.core.motion import UNIT_SCALE, world_from_source
    meta["fbx_unit_declared"] = declares_unit(path)
    if units is None and not meta["fbx_unit_declared"]:
        # No UnitScaleFactor (old 6.1 exporters): ufbx reads FBX's default, centimetres.
        # Undeclared means guessed, with the guess every other format uses, on the file's
        # own numbers (ufbx's scaling undone).
        from mkmquad.core.motion import guess_units
        guessed = guess_units(mats[..., 3] / float(meta["fbx_root_scale"]))
        meta["fbx_units_guessed"] = guessed
        if UNIT_SCALE[guessed] != float(meta["fbx_root_scale"]):
            mats, rest_m = _reinterpret(mats, rest_m, meta, guessed, None, UNIT_SCALE, world_from_source)
    if units is not None or up is not None:
        mats, rest_m = _reinterpret(mats, rest_m, meta, units, up, UNIT_SCALE, world_from_source)
        meta["fbx_override"] = {"units": units, "up": up}
    return mats, rest_m


def _check_values(path, names, mats, rest_m) -> None:
    """Finite, not absurdly large rest and animated transforms (else a FormatError)."""
    import numpy as np
    from mkmquad.formats.magnitude import MAX_MAGNITUDE, first_bad
    positions, rest = mats[..., 3], rest_m[..., 3]
    if not np.all(np.isfinite(rest_m)):
        j = int(np.flatnonzero(~np.isfinite(rest_m).all(axis=(1, 2)))[0])
        what = "position" if not np.all(np.isfinite(rest[j])) else "transform"
        raise FormatError(path, f"truncated or corrupted FBX: non-finite rest {what}",
                          expected="finite numbers", found=f"{rest_m[j].tolist()} for {names[j]!r}")
    if first_bad(rest_m) is not None:
        j = first_bad(rest_m)[0]
        raise FormatError(path, "rest pose value too large", expected=f"|value| <= {MAX_MAGNITUDE:g} m",
                          found=f"{rest_m[j].tolist()} for {names[j]!r}")
    bad = ~np.isfinite(mats)
    if bad.any():
        f, j = (int(v) for v in np.argwhere(bad)[0][:2])
        if not np.all(np.isfinite(positions[f, j])):
            raise FormatError(path, "truncated or corrupted FBX: non-finite joint position", frame=f,
                              expected="finite numbers", found=f"{positions[f, j].tolist()} for {names[j]!r}")
        raise FormatError(path, "truncated or corrupted FBX: non-finite joint transform", frame=f,
                          expected="finite numbers", found=f"{mats[f, j].tolist()} for {names[j]!r}")
    where = first_bad(mats)
    if where is not None:
        f, j = where[:2]
        raise FormatError(path, "joint transform value too large", frame=f,
                          expected=f"|value| <= {MAX_MAGNITUDE:g} m", found=f"{mats[f, j].tolist()} for {names[j]!r}")


def read(path, take=None, fps=None, *, units=None, up=None, isolate=None, local=True, rigid=True):
    """Read an FBX file into a :class:`~mkmquad.core.motion.RawMotion` (metres, Y up).

    Parameters
    ----------
    path : str or path-like
    take : str, optional
        Animation stack to read (exact, case-insensitive, or the part after ``|``);
        default: the first one.
    fps : float, optional
        Sampling rate; default: the file's frame rate.
    units : {'m', 'cm', 'mm', 'in', 'ft'}, optional
        Override the file's unit: its numbers are taken to be in ``units``.
    up : {'y', 'z'}, optional
        Override the file's axes: its coordinates are taken to be right-handed with
        ``up`` up (Z up: X right, Y forward).
    isolate : bool, optional
        Run ufbx in a worker subprocess (default, unless ``MKMQUAD_FBX_INPROCESS=1``).
    local : bool
        Return local transforms (default): ``translations (F, J, 3)`` and ``rotations
        (F, J, 3, 3)``, from which :func:`~mkmquad.core.motion.build_motion` runs forward
        kinematics.  ``False`` returns ufbx's evaluated world ``positions`` only.
    rigid : bool
        With ``local``: a local translation within ``RIGID_REL`` (1e-5) of the coordinates'
        scale (body size, or the farthest joint from the origin) of its rest value is set to
        the rest value, so bones are exactly rigid (float32 keys make them wobble by a few
        float32 ulps; see :func:`local_transforms`).

    Returns
    -------
    RawMotion
        Metres, Y up (declared ``m`` / ``y``); ``offsets`` = rest-pose world position of
        each joint minus its parent's; the local transforms (or ``positions``);
        ``metadata`` with the file's own unit, axes, frame rate, takes, the take read and
        which bones were made rigid.

    Raises
    ------
    FormatError
        Empty, not FBX, truncated or corrupted file, unknown take, no skeleton.
    MkmquadError
        ``ufbx`` is not installed.
    """
    import numpy as np
    from mkmquad.core.motion import RawMotion, body_size

    path = os.fspath(path)
    sniffed = sniff(path)
    fps, isolate = _checked_options(path, fps, units, up, isolate)
    request = {"path": os.path.abspath(path), "take": take, "fps": fps, "start": 0, "nodes": None,
               "budget": WORKER_BUDGET}
    header, rest_m, mats, workers = _sample(path, request, isolate)
    names, parents = header["names"], header["parents"]
    meta = dict(header["metadata"])
    meta["fbx_workers"] = workers if isolate else 0
    warnings = list(sniffed["warnings"]) + list(header["warnings"])
    mats, rest_m = _units_and_axes(path, mats, rest_m, meta, units, up)
    positions, rest = mats[..., 3], rest_m[..., 3]
    parents_arr = np.asarray(parents, dtype=np.int64)
    offsets = rest.copy()
    has_parent = parents_arr >= 0
    offsets[has_parent] = rest[has_parent] - rest[parents_arr[has_parent]]
    _check_values(path, names, mats, rest_m)
    common = dict(path=path, format="fbx", names=list(names), parents=parents_arr, offsets=offsets,
                  fps=float(header["sampled_fps"]), declared_units="m", declared_up="y", warnings=warnings)
    if not local:
        meta["fbx_transforms"] = "world"
        return RawMotion(positions=np.ascontiguousarray(positions), metadata=meta, **common)
    size = body_size(positions)
    rot, trans, info = local_transforms(parents_arr, mats, rest_m, offsets, size if rigid else None)
    meta["fbx_transforms"] = "local"
    info["fbx_rigid_bones"] = [names[j] for j in info["fbx_rigid_bones"]]
    info["fbx_rigid_partial"] = {names[j]: k for j, k in info["fbx_rigid_partial"].items()}
    meta.update(info)
    return RawMotion(translations=trans, rotations=rot, metadata=meta, **common)


#: float32 keys (FBX ``KeyValueFloat``, Blender's single-precision pose matrices) make the
#: local translation of a rigid bone wobble about its rest value by a few float32 ulps of
#: the coordinates' magnitude (measured on the Blender fixtures: at most 5.9e-7 of
#: ``max(body size, farthest joint from the origin)``, growing with the distance
#: travelled).  A translation within this fraction of that scale of its rest value is
#: taken to be the rest value (a margin of ~17x; 1e-5 of a 1 m dog is 10 micrometres, far
#: below anything animated).
def list_takes(path, *, isolate=None) -> list:
    """Names and time spans of the takes (animation stacks) of an FBX file.

    Returns
    -------
    list of dict
        ``{"name", "begin", "end"}`` (seconds), in file order.
    """
    path = os.fspath(path)
    sniff(path)
    if isolate is None:
        isolate = os.environ.get("MKMQUAD_FBX_INPROCESS", "") not in ("1", "true", "yes")
    if not _have_ufbx():
        raise MkmquadError(NEEDS_UFBX, kind="missing_dependency")
    header, _ = _call(path, {"path": os.path.abspath(path), "list_takes": True}, isolate)
    return header["takes"]


def _reinterpret(mats, rest_mats, meta, units, up, unit_scale, world_from_source):
    """Undo ufbx's unit/axis conversion and apply the user's ``units`` / ``up`` instead
    (on whole world matrices: axes and origins)."""
    from scipy.spatial.transform import Rotation

    q = meta["fbx_root_rotation"]  # (x, y, z, w): file axes -> Y up, applied by ufbx
    r_file = Rotation.from_quat(q).as_matrix()
    s_file = float(meta["fbx_root_scale"])
    r = r_file if up is None else world_from_source(up)
    s = s_file if units is None else unit_scale[units]
    m = (r @ r_file.T) * (s / s_file)
    return m @ mats, m @ rest_mats
