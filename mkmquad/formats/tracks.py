"""Joint tracks: per-frame world positions of named joints, no hierarchy.

This is what FBX tools and mocap pipelines export.  Text files (``.csv`` / ``.txt``) hold one
row per frame and either

* a header row naming columns ``<joint>.x <joint>.y <joint>.z`` (``_x`` and ``:x`` are
  accepted too), optionally preceded by a ``frame`` or ``time`` column, or
* no header, with the joint names given by ``--joints`` (3 columns per joint, optionally a
  leading frame/time column: then there are ``3 J + 1`` columns).

Separators: comma, tab, spaces, or comma followed by spaces (detected from the first row).
Lines starting with ``#`` are comments; a comment may declare ``units=``, ``up=`` and
``fps=`` (mkmquad writes ``# mkmquad joint tracks: units=m up=y fps=30``).

``.npz``: arrays ``positions (n_frames, n_joints, 3)``, ``names (n_joints,)``, optional
``fps``, ``units``, ``up``.

What the reader converts: nothing -- positions are returned in the file's units and axes
with the declared (or no) units/up, and ``core.build_motion`` converts them.  A ``time``
column gives the frame rate (1 / median step) when neither the file nor ``--fps`` does.
"""

from __future__ import annotations

import os
import re

import numpy as np

from mkmquad.core.motion import RawMotion, UNIT_SCALE, UP_AXES
from mkmquad.formats.bvh import _tokens_per_line
from mkmquad.errors import FormatError
from mkmquad.formats.magnitude import check_table, describe, first_bad

_AXIS_RE = re.compile(r"^(?P<joint>.+?)[._:](?P<axis>[xyzXYZ])$")
_DECL_RE = re.compile(r"\b(units|up|fps)\s*=\s*([^\s,;]+)")


def read(path, *, joints=None, fps=None) -> RawMotion:
    """Read a joint-track file (``.csv``, ``.txt`` or ``.npz``) into a RawMotion.

    Parameters
    ----------
    path : str or path-like
    joints : list of str, optional
        Joint names of a header-less text file, in column order.
    fps : float, optional
        Frame rate when the file gives none (it then takes precedence over the file).

    Returns
    -------
    RawMotion
        ``positions (F, J, 3)`` in the file's units and axes, a flat hierarchy.
    """
    path = os.fspath(path)
    if path.lower().endswith(".npz"):
        return _read_npz(path, fps)
    return _read_text(path, joints, fps)


def _read_npz(path, fps):
    try:
        with np.load(path, allow_pickle=False) as z:
            files = set(z.files)
            for key in ("positions", "names"):
                if key not in files:
                    raise FormatError(path, f"missing array {key!r}", expected="positions, names",
                                      found=", ".join(sorted(files)) or "no arrays")
            pos = np.asarray(z["positions"], dtype=np.float64)
            names = [str(n) for n in np.asarray(z["names"]).reshape(-1)]
            file_fps = float(z["fps"]) if "fps" in files else None
            units = str(z["units"]) if "units" in files else None
            up = str(z["up"]) if "up" in files else None
    except FormatError:
        raise
    except (OSError, ValueError, EOFError) as exc:
        raise FormatError(path, f"not a readable .npz file ({exc})") from None
    except Exception as exc:  # zipfile.BadZipFile, pickle refusals ...
        raise FormatError(path, f"not a readable .npz file ({type(exc).__name__}: {exc})") from None
    if pos.ndim != 3 or pos.shape[2] != 3 or pos.shape[1] != len(names):
        raise FormatError(path, "bad positions array", expected=f"shape (n_frames, {len(names)}, 3)",
                          found=str(pos.shape))
    where = first_bad(pos)
    if where is not None:
        f, j, _ = where
        message, expected = describe(float(pos[where]))
        raise FormatError(path, message.replace("value", "position"), frame=int(f), expected=expected,
                          found=f"{pos[f, j].tolist()} for joint {names[j]!r} in array 'positions'")
    return _raw(path, names, pos, fps if fps is not None else file_fps, units, up, {})


def _split_fn(first_row: str):
    if "," in first_row:
        return lambda s: [t.strip() for t in s.split(",")]
    if "\t" in first_row:
        return lambda s: [t.strip() for t in s.split("\t")]
    return lambda s: s.split()


def _is_number(tok: str) -> bool:
    try:
        float(tok)
        return True
    except ValueError:
        return False


def _text_lines(path) -> list:
    """The lines of a UTF-8 text file (a NUL byte or undecodable bytes: a FormatError at its line)."""
    try:
        with open(path, "rb") as fh:
            data = fh.read()
    except OSError as exc:
        raise FormatError(path, f"cannot read file: {exc.strerror or exc}") from None
    if b"\x00" in data:
        raise FormatError(path, "binary data in a text file", line=data[: data.index(b"\x00")].count(b"\n") + 1,
                          expected="text rows", found="a NUL byte")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise FormatError(path, "undecodable bytes", line=data[: exc.start].count(b"\n") + 1,
                          expected="UTF-8 text", found=repr(data[exc.start:exc.start + 8])) from None
    return text.splitlines()


def _declarations(path, lines):
    """``# key=value`` declarations before the first row, and the index of that row."""
    decl = {}
    first = None
    for i, line in enumerate(lines):
        s = line.strip()
        if not s:
            continue
        if s.startswith("#"):
            decl.update(dict(_DECL_RE.findall(s)))
            continue
        first = i
        break
    if first is None:
        raise FormatError(path, "empty file", expected="rows of joint positions", found="nothing")
    return decl, first


def _declared_fps(path, decl):
    if "fps" in decl:
        try:
            return float(decl["fps"])
        except ValueError:
            raise FormatError(path, "bad fps declaration", expected="fps=<number>", found=decl["fps"]) from None
    return None


def _read_text(path, joints, fps):
    lines = _text_lines(path)
    decl, first = _declarations(path, lines)
    split = _split_fn(lines[first])
    head = split(lines[first].strip())
    has_header = not all(_is_number(t) for t in head if t)
    time_col = None
    if has_header:
        cols = head
        lead = cols[0].strip().lower()
        if lead in ("frame", "time", "frames", "t"):
            time_col = lead
            cols = cols[1:]
        names, order = _columns(path, first + 1, cols)
        data_start = first + 1
        n_cols = len(cols) + (time_col is not None)
    else:
        if not joints:
            raise FormatError(path, "no header row and no joint names", line=first + 1,
                              expected="a header <joint>.x,<joint>.y,<joint>.z or joint names",
                              found=_short(lines[first]), hint="joints")
        names = list(joints)
        n_found = len(head)
        if n_found == 3 * len(names) + 1:
            time_col = "frame"
        elif n_found != 3 * len(names):
            raise FormatError(path, "column count does not match the joint names", line=first + 1, option="joints",
                              expected=f"{3 * len(names)} columns ({len(names)} joints x 3)",
                              found=f"{n_found}")
        order = np.arange(3 * len(names))
        data_start = first
        n_cols = n_found
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})
        raise FormatError(path, "duplicate joint names", expected="unique names", found=", ".join(dup))
    values, body_lines = _parse_rows(path, lines, data_start, n_cols, split)
    if time_col is not None:
        times = values[:, 0]
        values = values[:, 1:]
    pos = values[:, order].reshape(values.shape[0], len(names), 3)
    file_fps = _declared_fps(path, decl)
    if time_col is not None and values.shape[0] >= 2:
        steps = np.diff(times)
        if np.any(steps <= 0):
            k = int(np.flatnonzero(steps <= 0)[0]) + 1
            raise FormatError(path, f"{time_col} column does not increase", line=_line_of(body_lines, k),
                              frame=k, expected=f"{time_col} > {times[k - 1]:g}", found=f"{times[k]:g}")
        if file_fps is None and time_col in ("time", "t"):
            file_fps = 1.0 / float(np.median(steps))
    units = decl.get("units")
    if units is not None and units not in UNIT_SCALE:
        raise FormatError(path, "bad units declaration", expected=" ".join(UNIT_SCALE), found=units)
    up = decl.get("up")
    if up is not None and up.lower() not in UP_AXES:
        raise FormatError(path, "bad up declaration", expected=" ".join(UP_AXES), found=up)
    return _raw(path, names, pos, fps if fps is not None else file_fps, units, up and up.lower(),
                {"time_column": time_col, "header": has_header})


def _columns(path, line, cols):
    """Map header columns to (names in first-seen order, column index per (joint, axis))."""
    names, idx = [], {}
    for c, col in enumerate(cols):
        m = _AXIS_RE.match(col.strip())
        if not m:
            raise FormatError(path, "bad column name", line=line, expected="<joint>.x, <joint>.y or <joint>.z",
                              found=repr(col))
        joint, axis = m.group("joint"), "xyz".index(m.group("axis").lower())
        if joint not in idx:
            names.append(joint)
            idx[joint] = [None, None, None]
        if idx[joint][axis] is not None:
            raise FormatError(path, "repeated column", line=line, expected="each axis once per joint", found=repr(col))
        idx[joint][axis] = c
    for joint in names:
        if None in idx[joint]:
            missing = "xyz"[idx[joint].index(None)]
            raise FormatError(path, f"joint {joint!r} lacks a column", line=line,
                              expected=f"{joint}.x, {joint}.y and {joint}.z", found=f"no {joint}.{missing}")
    order = np.array([idx[j][a] for j in names for a in range(3)], dtype=np.int64)
    return names, order


def _parse_rows(path, lines, start, n_cols, split):
    body = [(i, ln) for i, ln in enumerate(lines[start:], start=start)
            if ln.strip() and not ln.lstrip().startswith("#")]
    if not body:
        return np.zeros((0, n_cols)), []
    # Fast path: one numpy parse of the whole block, then an exact count check.
    block = "\n".join(ln for _, ln in body).replace(",", " ")
    try:
        flat = np.fromstring(block, dtype=np.float64, sep=" ")
    except ValueError:
        flat = None
    if flat is None or flat.size != len(body) * n_cols:
        _diagnose(path, body, n_cols, split)
    values = flat.reshape(len(body), n_cols)
    check_table(path, values, line_of_row=lambda r: body[r][0] + 1)
    # The total can match while rows are ragged (one long, one short): count every row.
    counts, _ = _tokens_per_line(np.frombuffer(block.encode(), dtype=np.uint8))
    if counts.size != len(body) or np.any(counts != n_cols):
        _diagnose(path, body, n_cols, split)
    return values, [i for i, _ in body]


def _line_of(body_lines, k):
    return body_lines[k] + 1 if k < len(body_lines) else None


def _diagnose(path, body, n_cols, split):
    for k, (i, ln) in enumerate(body):
        toks = split(ln.strip())
        if len(toks) != n_cols:
            raise FormatError(path, "ragged row", line=i + 1, frame=k, expected=f"{n_cols} values", found=f"{len(toks)}")
        for c, t in enumerate(toks):
            if not _is_number(t):
                raise FormatError(path, "non-numeric value", line=i + 1, frame=k, expected="a number",
                                  found=f"{_short(t)} in column {c + 1}")
    raise FormatError(path, "unreadable rows", expected=f"{n_cols} numbers per row", found="something else")


def _short(text, n=40):
    text = text.strip()
    return repr(text if len(text) <= n else text[:n] + "...")


def _raw(path, names, pos, fps, units, up, meta):
    n = len(names)
    return RawMotion(path=path, format="tracks", names=list(names), parents=-np.ones(n, dtype=np.int64),
                     offsets=np.zeros((n, 3)), fps=fps, positions=pos, declared_units=units,
                     declared_up=up, metadata=meta)


def write(motion, path) -> None:
    """Write world positions as joint tracks (metres, Y up), atomically.

    ``.csv``/``.txt``: a declaration comment, then a header ``frame,<joint>.x,...`` and one
    row per frame; ``.npz``: ``positions``, ``names``, ``fps``, ``units``, ``up``.
    """
    from mkmquad.formats.atomic import atomic_path, atomic_write

    pos = motion.positions
    names = list(motion.names)
    if os.fspath(path).lower().endswith(".npz"):
        with atomic_path(path) as tmp:
            with open(tmp, "wb") as fh:
                np.savez_compressed(fh, positions=pos, names=np.array(names), fps=np.float64(motion.fps),
                                    units=np.array("m"), up=np.array("y"))
        return
    header = ",".join(["frame"] + [f"{n}.{a}" for n in names for a in "xyz"])
    table = np.concatenate([np.arange(pos.shape[0], dtype=np.float64)[:, None],
                            pos.reshape(pos.shape[0], 3 * len(names))], axis=1)
    with atomic_write(path, "w", newline="\n") as fh:
        fh.write(f"# mkmquad joint tracks: units=m up=y fps={motion.fps:.10g}\n")
        fh.write(header + "\n")
        if pos.shape[0]:
            fmt = ["%d"] + ["%.9g"] * (table.shape[1] - 1)
            np.savetxt(fh, table, fmt=fmt, delimiter=",")
