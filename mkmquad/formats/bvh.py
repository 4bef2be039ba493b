"""BVH reader and writer.

What the reader converts and keeps (see docs/conventions.md):

* Any channel order per joint; joints with 3 (rotations), 6 (positions + rotations) or any
  subset of the six channels.  Rotation channels are **intrinsic** rotations in the order
  written (``Zrotation Xrotation Yrotation`` is ``R = Rz @ Rx @ Ry``), angles in degrees.
* Position channels **replace** the joint's OFFSET, on the root and on any other joint (as
  Blender, MotionBuilder and bvhio read them); with only some position channels, the
  components without a channel are zero, as in Blender.
* End Sites are joints named ``<parent>_end``.
* Names may contain spaces; CRLF, tabs and scientific notation are accepted.
* BVH declares neither units nor up axis: :func:`read` leaves them undeclared, so
  ``core.build_motion`` uses ``--units`` / ``--up`` or its documented guesses.
* ``Frames:`` must match the number of data lines and ``Frame Time:`` must be positive.

The MOTION block is parsed by numpy in one call; a per-line count check makes every frame's
value count exact without a Python loop over frames.  Errors name the file and line.
"""

from __future__ import annotations

import io
import os
import re
import warnings as _warnings

import numpy as np

from mkmquad.core.motion import MAX_FPS, RawMotion, UNIT_SCALE, world_from_source
from mkmquad.core.rotations import EULER_ORDERS, check_order, cos_sin, euler_entries_from_trig, euler_from_matrix
from mkmquad.errors import FormatError
from mkmquad.formats.magnitude import MAX_MAGNITUDE, check_table, first_bad

_CHANNELS = {"xposition": ("pos", 0), "yposition": ("pos", 1), "zposition": ("pos", 2),
             "xrotation": ("rot", "X"), "yrotation": ("rot", "Y"), "zrotation": ("rot", "Z")}
_CHANNEL_NAMES = ("Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation")
_MOTION_RE = re.compile(rb"^[ \t]*MOTION[ \t]*\r?$", re.MULTILINE)


class _Joint:
    __slots__ = ("name", "parent", "offset", "channels", "line")

    def __init__(self, name, parent, line):
        self.name, self.parent, self.line = name, parent, line
        self.offset = None
        self.channels = []


def read(path, *, encoding: str = "utf-8") -> RawMotion:
    """Read a BVH file into a :class:`RawMotion` (source units and axes, no conversion).

    Parameters
    ----------
    path : str or path-like
    encoding : str
        Text encoding of the file.

    Returns
    -------
    RawMotion
        ``translations (F, J, 3)`` and ``rotations (F, J, 3, 3)`` local to each joint;
        ``metadata`` has ``channels`` (per joint), ``rotation_orders`` (per joint),
        ``frame_time`` and ``declared_frames``.

    Raises
    ------
    FormatError
        With the file, the 1-based line, what was expected and what was found.
    """
    path = os.fspath(path)
    try:
        with open(path, "rb") as fh:
            data = fh.read()
    except OSError as exc:
        raise FormatError(path, f"cannot read file: {exc.strerror or exc}") from None
    if not data or data.isspace():  # no copy of a large file
        raise FormatError(path, "empty file", expected="a BVH file starting with HIERARCHY", found="nothing")
    if b"\x00" in data:
        raise FormatError(path, "binary data in a text file", line=data[: data.index(b"\x00")].count(b"\n") + 1,
                          expected="BVH text", found="a NUL byte")
    m = _MOTION_RE.search(data)
    header_bytes = data[: m.start()] if m else data
    try:
        header = header_bytes.decode(encoding)
    except UnicodeDecodeError as exc:
        line = header_bytes[: exc.start].count(b"\n") + 1
        raise FormatError(path, "undecodable bytes in the hierarchy", line=line,
                          expected=f"{encoding} text", found=repr(header_bytes[exc.start:exc.start + 8])) from None
    joints, order = _parse_hierarchy(path, header)
    if m is None:
        raise FormatError(path, "truncated file: no MOTION section", line=header.count("\n") + 1,
                          expected="MOTION", found="end of file")
    motion_line = header_bytes.count(b"\n") + 1
    n_frames, frame_time, values = _parse_motion(path, data, m.end(), motion_line, joints)
    return _raw_from_parsed(path, joints, order, n_frames, frame_time, values)


def _offset(path, ln, rest) -> list:
    """The three numbers of an OFFSET line (line ``ln``)."""
    vals = rest.split()
    if len(vals) != 3:
        raise FormatError(path, "bad OFFSET", line=ln, expected="3 numbers", found=f"{len(vals)} values")
    try:
        off = [float(v) for v in vals]
    except ValueError:
        raise FormatError(path, "bad OFFSET", line=ln, expected="3 numbers", found=_short(rest)) from None
    if not all(np.isfinite(off)):
        raise FormatError(path, "non-finite OFFSET", line=ln, expected="finite numbers", found=_short(rest))
    if max(abs(v) for v in off) > MAX_MAGNITUDE:
        raise FormatError(path, "OFFSET too large", line=ln, expected=f"|value| <= {MAX_MAGNITUDE:g}",
                          found=_short(rest))
    return off


def _channels(path, ln, rest) -> list:
    """The lower-case channel names of a CHANNELS line (line ``ln``)."""
    parts = rest.split()
    try:
        n = int(parts[0])
    except (ValueError, IndexError):
        raise FormatError(path, "bad CHANNELS", line=ln, expected="a channel count", found=_short(rest)) from None
    names = parts[1:]
    if n != len(names) or n < 0:
        raise FormatError(path, "bad CHANNELS", line=ln, expected=f"{n} channel names", found=f"{len(names)}")
    for c in names:
        if c.lower() not in _CHANNELS:
            raise FormatError(path, "unknown channel", line=ln,
                              expected="one of " + " ".join(_CHANNEL_NAMES), found=repr(c))
    lowered = [c.lower() for c in names]
    if len(set(lowered)) != len(lowered):
        raise FormatError(path, "repeated channel", line=ln, expected="each channel once", found=_short(rest))
    return lowered


def _check_complete(path, joints, n_lines, started, unclosed) -> None:
    """The hierarchy has a root, balanced braces and unique joint names."""
    if not started:
        raise FormatError(path, "not a BVH file", line=1, expected="HIERARCHY", found="nothing")
    if not joints:
        raise FormatError(path, "truncated hierarchy", line=n_lines, expected="ROOT", found="end of hierarchy")
    if unclosed:
        raise FormatError(path, "truncated hierarchy: unbalanced braces", line=n_lines,
                          expected=f"{unclosed} more '}}'", found="MOTION or end of file")
    names = [j.name for j in joints]
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise FormatError(path, f"duplicate joint name {dup!r}",
                          line=[j.line for j in joints if j.name == dup][1], expected="unique names", found=dup)


def _parse_hierarchy(path, header):
    lines = header.splitlines()
    joints: list[_Joint] = []
    stack: list[tuple[int, bool]] = []  # (joint index, is End Site) per open brace
    pending = None  # (joint index, is End Site) declared, waiting for its '{'
    seen_root = False
    closed_root = False
    started = False
    for ln, raw_line in enumerate(lines, start=1):
        line = raw_line.strip()
        if not line:
            continue
        parts = line.split(None, 1)
        word = parts[0]
        rest = parts[1].strip() if len(parts) > 1 else ""
        key = word.upper()
        if not started:
            if key != "HIERARCHY":
                raise FormatError(path, "not a BVH file", line=ln, expected="HIERARCHY", found=_short(line))
            started = True
            continue
        if closed_root:
            raise FormatError(path, "text after the hierarchy", line=ln, expected="MOTION", found=_short(line))
        if key in ("ROOT", "JOINT"):
            if key == "ROOT" and seen_root:
                raise FormatError(path, "a second ROOT", line=ln, expected="one skeleton", found=_short(line))
            if key == "JOINT" and not stack:
                raise FormatError(path, "JOINT outside any joint", line=ln, expected="ROOT", found=_short(line))
            if key == "ROOT" and stack:
                raise FormatError(path, "ROOT inside a joint", line=ln, expected="JOINT", found="ROOT")
            if pending is not None:
                raise FormatError(path, "joint without a body", line=ln, expected="{", found=_short(line))
            if not rest:
                raise FormatError(path, f"{word} without a name", line=ln, expected="a joint name", found="nothing")
            if stack and stack[-1][1]:
                raise FormatError(path, "joint inside an End Site", line=ln, expected="}", found=_short(line))
            parent = stack[-1][0] if stack else -1
            joints.append(_Joint(rest, parent, ln))
            pending = (len(joints) - 1, False)
            seen_root = True
        elif key == "END":
            if not stack or stack[-1][1]:
                raise FormatError(path, "End Site outside a joint", line=ln, expected="JOINT or }", found=_short(line))
            if pending is not None:
                raise FormatError(path, "joint without a body", line=ln, expected="{", found=_short(line))
            parent = stack[-1][0]
            named = rest[4:].strip() if rest.upper().startswith("SITE") else rest
            j = _Joint(named or f"{joints[parent].name}_end", parent, ln)
            j.channels = []
            joints.append(j)
            pending = (len(joints) - 1, True)
        elif line == "{" or key == "{":
            if pending is None:
                raise FormatError(path, "unexpected '{'", line=ln, expected="ROOT, JOINT or End Site before it", found="{")
            stack.append(pending)
            pending = None
        elif line == "}" or key == "}":
            if not stack:
                raise FormatError(path, "unbalanced braces", line=ln, expected="a joint to close", found="}")
            j = joints[stack.pop()[0]]
            if j.offset is None:
                raise FormatError(path, f"joint {j.name!r} has no OFFSET", line=ln, expected="OFFSET x y z", found="}")
            if not stack:
                closed_root = True
        elif key == "OFFSET":
            target = joints[stack[-1][0]] if stack else None
            if target is None:
                raise FormatError(path, "OFFSET outside a joint", line=ln, expected="ROOT", found=_short(line))
            target.offset = _offset(path, ln, rest)
        elif key == "CHANNELS":
            if not stack or stack[-1][1]:
                raise FormatError(path, "CHANNELS outside a joint", line=ln, expected="OFFSET or }", found=_short(line))
            joints[stack[-1][0]].channels = _channels(path, ln, rest)
        else:
            raise FormatError(path, "unexpected text in the hierarchy", line=ln,
                              expected="ROOT, JOINT, End Site, OFFSET, CHANNELS, { or }", found=_short(line))
    _check_complete(path, joints, len(lines), started, len(stack) + (pending is not None))
    return joints, None


def _short(text, n=40):
    text = text.strip()
    return repr(text if len(text) <= n else text[:n] + "...")


def _parse_motion(path, data, start, motion_line, joints):
    n_channels = sum(len(j.channels) for j in joints)
    # 'Frames:' and 'Frame Time:' lines; ``ln`` is the 1-based number of the line at ``pos``.
    nl = data.find(b"\n", start)
    pos = nl + 1 if nl >= 0 else len(data)
    ln = motion_line + 1
    header_vals = {}
    for key in ("frames", "frame time"):
        while True:
            nl = data.find(b"\n", pos)
            line_bytes = data[pos: nl if nl >= 0 else len(data)]
            at_end = nl < 0
            pos = (nl + 1) if nl >= 0 else len(data)
            if line_bytes.strip() or at_end:
                break
            ln += 1
        text = line_bytes.decode("utf-8", errors="replace").strip()
        label, sep, value = text.partition(":")
        if not sep or label.strip().lower() != key:
            raise FormatError(path, "bad MOTION header", line=ln,
                              expected="Frames: N" if key == "frames" else "Frame Time: seconds",
                              found=_short(text) if text else "end of file")
        try:
            header_vals[key] = int(value) if key == "frames" else float(value)
        except ValueError:
            raise FormatError(path, "bad MOTION header", line=ln,
                              expected="an integer" if key == "frames" else "a number", found=_short(value)) from None
        if key == "frames" and header_vals[key] < 0:
            raise FormatError(path, "negative frame count", line=ln, expected="Frames >= 0", found=str(header_vals[key]))
        ln += 1
    n_frames, frame_time = header_vals["frames"], header_vals["frame time"]
    if not (np.isfinite(frame_time) and frame_time > 0):
        raise FormatError(path, "bad frame time", line=ln - 1, expected="Frame Time > 0", found=str(frame_time))
    if 1.0 / frame_time > MAX_FPS:
        raise FormatError(path, "bad frame time", line=ln - 1, expected=f"Frame Time >= {1.0 / MAX_FPS:g} s",
                          found=str(frame_time))
    first_data_line = ln
    values = _load_table(data, pos, n_frames, n_channels)
    if values is not None:
        # Fast path: loadtxt checked every line's value count; only the values' sizes are
        # left (finite, and small enough that no later square or sum overflows).
        if first_bad(values) is not None:
            counts, _ = _tokens_per_line(np.frombuffer(data, dtype=np.uint8, offset=pos))
            nonempty = np.flatnonzero(counts > 0)
            check_table(path, values, line_of_row=lambda f: first_data_line + int(nonempty[f]))
        return n_frames, frame_time, values
    block = data[pos:]
    try:
        values = np.fromstring(block, dtype=np.float64, sep=" ")  # noqa: NPY - fastest numpy text path
    except ValueError:
        values = None
    arr = np.frombuffer(block, dtype=np.uint8)
    counts, line_starts = _tokens_per_line(arr)
    nonempty = np.flatnonzero(counts > 0)
    if values is None or values.size != n_frames * n_channels or nonempty.size != n_frames \
            or (nonempty.size and np.any(counts[nonempty] != n_channels)):
        _diagnose(path, block, line_starts, nonempty, first_data_line, n_frames, n_channels)
    values = values.reshape(n_frames, n_channels) if n_channels else np.zeros((n_frames, 0))
    check_table(path, values, line_of_row=lambda f: first_data_line + int(nonempty[f]))
    return n_frames, frame_time, values


_ODD_SPACE = (b"\x1c", b"\x1d", b"\x1e", b"\x1f")


class _BytesTail(io.RawIOBase):
    """Read-only stream over ``data[start:]`` without copying it (``io.BytesIO`` would)."""

    def __init__(self, data, start):
        super().__init__()
        self._view = memoryview(data)[start:]
        self._pos = 0

    def readable(self):
        return True

    def readinto(self, buf):
        n = min(len(buf), len(self._view) - self._pos)
        buf[:n] = self._view[self._pos:self._pos + n]
        self._pos += n
        return n


def _load_table(data, start, n_frames, n_channels):
    """The MOTION block ``data[start:]`` as an (n_frames, n_channels) array via ``np.loadtxt``, or None.

    ``np.loadtxt`` (numpy's fastest text reader) splits lines on whitespace, skips blank
    lines and checks that every line has the same number of values, so a table of the
    declared shape is exactly what the slow path (``np.fromstring`` + per-line token counts)
    accepts.  Anything else -- a bad line, a lone CR, the ASCII separators 0x1c-0x1f (which
    loadtxt would take for whitespace), non-ASCII bytes, an empty table -- returns None and
    the slow path reads the block and reports the first bad line.
    """
    if n_frames == 0 or n_channels == 0 or any(data.find(sep, start) >= 0 for sep in _ODD_SPACE):
        return None
    try:
        with _warnings.catch_warnings():
            _warnings.simplefilter("ignore")
            stream = io.BufferedReader(_BytesTail(data, start), buffer_size=1 << 20)
            values = np.loadtxt(stream, dtype=np.float64, comments=None, encoding="ascii", ndmin=2)
    except Exception:  # noqa: BLE001 - any failure: the slow path decides and explains
        return None
    return values if values.shape == (n_frames, n_channels) else None


def _tokens_per_line(arr):
    """Number of whitespace-separated tokens on each line of a byte block, vectorized."""
    if arr.size == 0:
        return np.zeros(0, dtype=np.int32), np.zeros(0, dtype=np.int64)
    space = arr <= 32
    starts = np.empty(arr.size, dtype=bool)
    starts[0] = not space[0]
    np.less(space[1:], space[:-1], out=starts[1:])
    nl = np.flatnonzero(arr == 10)
    line_starts = np.concatenate(([0], nl + 1))
    line_starts = line_starts[line_starts < arr.size]
    return np.add.reduceat(starts, line_starts, dtype=np.int32), line_starts


def _diagnose(path, block, line_starts, nonempty, first_line, n_frames, n_channels):
    """Find the first bad data line (slow path, runs only on a broken file)."""
    for k, li in enumerate(nonempty):
        if k >= n_frames:
            raise FormatError(path, "more data lines than Frames declares", line=first_line + int(li),
                              expected=f"{n_frames} frames", found=f"at least {k + 1}")
        end = line_starts[li + 1] if li + 1 < line_starts.size else len(block)
        text = block[line_starts[li]:end]
        tokens = text.split()
        if len(tokens) != n_channels:
            raise FormatError(path, "wrong number of values", line=first_line + int(li), frame=k,
                              expected=f"{n_channels} values", found=f"{len(tokens)}")
        for c, tok in enumerate(tokens):
            try:
                float(tok)
            except ValueError:
                raise FormatError(path, "non-numeric value", line=first_line + int(li), frame=k,
                                  expected="a number", found=f"{_short(tok.decode('utf-8', 'replace'))} in column {c + 1}") from None
    last = first_line + (int(line_starts.size) - 1 if line_starts.size else 0)
    raise FormatError(path, "truncated motion", line=last, expected=f"{n_frames} frames",
                      found=f"{nonempty.size}")


def _raw_from_parsed(path, joints, _order, n_frames, frame_time, values):
    # Built joint-major: each rotation entry / coordinate is a contiguous row of F values, so
    # the per-joint numpy operations stay in cache.
    n = len(joints)
    parents = np.array([j.parent for j in joints], dtype=np.int64)
    offsets = np.array([j.offset for j in joints], dtype=np.float64)
    tr = np.empty((n, 3, n_frames))
    rot = np.empty((n, 3, 3, n_frames))
    width = max((len(j.channels) for j in joints), default=0)
    buf = np.empty((width, n_frames))  # one joint's channel columns as rows, reused
    col = 0
    rot_orders, channels = [], []
    for ji, j in enumerate(joints):
        rot_cols, axes = [], []
        pos_cols = {}
        first = col
        cols = buf[: len(j.channels)]
        for f0 in range(0, n_frames, 2048):  # blocked: the strided reads stay in cache
            np.copyto(cols[:, f0:f0 + 2048], values[f0:f0 + 2048, first:first + len(j.channels)].T)
        for c in j.channels:
            kind, what = _CHANNELS[c]
            if kind == "pos":
                pos_cols[what] = col - first
            else:
                rot_cols.append(col - first)
                axes.append(what)
            col += 1
        # Position channels replace the whole OFFSET; components without a channel are
        # zero (Blender's reading, checked against its importer in tests/data/blender).
        for k in range(3):
            if k in pos_cols:
                tr[ji, k] = cols[pos_cols[k]]
            else:
                tr[ji, k] = 0.0 if pos_cols else offsets[ji, k]
        channels.append([_CHANNEL_NAMES[list(_CHANNELS).index(c)] for c in j.channels])
        order = "".join(axes)
        rot_orders.append(order or None)
        if axes:
            # Complete a partial order with the missing axes at zero angle: same rotation.
            full = order + "".join(a for a in "XYZ" if a not in order)
            # cos/sin of the joint's rotation channels in one go (rows of one block).
            lo = rot_cols[0]
            block = cols[lo:lo + len(rot_cols)] if rot_cols == list(range(lo, lo + len(rot_cols))) \
                else cols[rot_cols]
            cs, sn = cos_sin(block)
            ns = -sn
            trig = [(cs[k], sn[k], ns[k]) for k in range(len(rot_cols))] + [(1.0, 0.0, -0.0)] * (3 - len(rot_cols))
            euler_entries_from_trig(trig, full, out=rot[ji])
        else:
            rot[ji] = np.eye(3)[:, :, None]
    # (F, J, 3) and (F, J, 3, 3) views of the joint-major storage: no transposing copy, and
    # forward_kinematics (which works joint-major) takes them as they are.
    translations = tr.transpose(2, 0, 1)
    rotations = rot.transpose(3, 0, 1, 2)
    meta = {"channels": channels, "rotation_orders": rot_orders, "frame_time": frame_time,
            "declared_frames": n_frames}
    warnings = []
    return RawMotion(path=path, format="bvh", names=[j.name for j in joints], parents=parents,
                     offsets=offsets, fps=1.0 / frame_time, translations=translations,
                     rotations=rotations, metadata=meta, warnings=warnings)


# --------------------------------------------------------------------------- writer

def _local_transforms(motion):
    """Local rotations (F, J, 3, 3) and translations (F, J, 3) of a motion, world axes: its
    own, else fitted from the positions (translations exact: parent world rotation^T
    (p_j - p_parent))."""
    from mkmquad.core.kinematics import forward_kinematics, local_from_world, local_rotations_from_positions
    skel, pos = motion.skeleton, motion.positions
    if motion.local_rotations is not None:
        local_r = motion.local_rotations
    else:
        local_r = local_rotations_from_positions(skel.parents, skel.offsets, pos)
    if motion.local_translations is not None:
        return local_r, motion.local_translations
    _, world_r = forward_kinematics(skel.parents, np.zeros((skel.n_joints, 3)), local_r)
    return local_r, local_from_world(skel.parents, world_r, pos)[1]


def _hierarchy(skel, offsets, children, root, animated, order, precision, six_channels, rename):
    """The HIERARCHY lines and the channel columns ``[(kind, joint), ...]`` in file order."""
    parents, n_joints = skel.parents, skel.n_joints
    name_of = (lambda s: s) if rename is None else rename
    # A leaf is written as an End Site; one not named '<parent>_end' keeps its name on the
    # End Site line (Blender ignores such names, our reader keeps them).  A leaf whose
    # translation moves needs channels: it stays a JOINT, closed by a short End Site.
    is_end = [not children[j] and parents[j] >= 0 and not animated[j] for j in range(n_joints)]
    end_label = ["End Site" if skel.names[j] == f"{skel.names[parents[j]]}_end" else f"End Site {name_of(skel.names[j])}"
                 if is_end[j] else None for j in range(n_joints)]
    rot_names = [f"{a}rotation" for a in order]
    fmt = f"%.{precision}f"
    lines = ["HIERARCHY"]
    columns = []  # (kind, joint) in the order written

    def emit(j, depth):
        ind = "\t" * depth
        if is_end[j]:
            lines.append(f"{ind}{end_label[j]}")
            lines.append(f"{ind}{{")
            lines.append(f"{ind}\tOFFSET " + " ".join(fmt % v for v in offsets[j]))
            lines.append(f"{ind}}}")
            return
        kw = "ROOT" if parents[j] < 0 else "JOINT"
        lines.append(f"{ind}{kw} {name_of(skel.names[j])}")
        lines.append(f"{ind}{{")
        lines.append(f"{ind}\tOFFSET " + " ".join(fmt % v for v in offsets[j]))
        if parents[j] < 0 or six_channels or animated[j]:
            lines.append(f"{ind}\tCHANNELS 6 Xposition Yposition Zposition " + " ".join(rot_names))
            columns.append(("pos", j))
        else:
            lines.append(f"{ind}\tCHANNELS 3 " + " ".join(rot_names))
        columns.append(("rot", j))
        for k in children[j]:
            emit(k, depth + 1)
        if not children[j]:
            tip = offsets[j] * 0.25 if np.linalg.norm(offsets[j]) > 0 else np.array([0.0, 1.0, 0.0])
            lines.append(f"{ind}\tEnd Site")
            lines.append(f"{ind}\t{{")
            lines.append(f"{ind}\t\tOFFSET " + " ".join(fmt % v for v in tip))
            lines.append(f"{ind}\t}}")
        lines.append(f"{ind}}}")

    emit(root, 0)
    return lines, columns


def write(motion, path, *, units: str = "m", up: str = "y", order: str = "ZXY",
          six_channels: bool = False, precision: int = 6, rename=None) -> None:
    """Write a Motion as BVH, atomically.

    Parameters
    ----------
    motion : mkmquad.core.Motion
        Leaves become End Sites (``End Site <name>`` unless named ``<parent>_end``), so they
        read back under their own names.  Needs a hierarchy (joint tracks without one cannot be written as BVH).  When it has
        no local rotations they are computed from positions
        (:func:`mkmquad.core.kinematics.local_rotations_from_positions`).
    path : str or path-like
        The ``.bvh`` file written (atomically: complete or not at all).
    units : {'m', 'cm', 'mm', 'in', 'ft'}
        Units of the written numbers.
    up : {'y', 'z'}
        Up axis of the written file (Z up: X right, Y forward).
    order : str
        Rotation order of every joint, e.g. ``"ZXY"`` (intrinsic, as the channels read).
    six_channels : bool
        Write position channels on every joint (their per-frame local translation), not
        only on the root.
    precision : int
        Decimals of every written number.
    rename : callable, optional
        ``name -> written name``.
    """
    from mkmquad.errors import ValidationError
    from mkmquad.formats.atomic import atomic_write

    order = check_order(order)
    skel = motion.skeleton
    if skel.n_joints > 1 and skel.is_flat:
        raise ValidationError("this motion has no joint hierarchy (joint tracks): BVH needs one; "
                              "write .csv or .npz instead")
    if units not in UNIT_SCALE:
        raise ValidationError(f"units: expected one of {', '.join(UNIT_SCALE)}, got {units!r}")
    c = world_from_source(up)  # source -> world
    scale = 1.0 / UNIT_SCALE[units]
    pos = motion.positions
    n_frames, n_joints = pos.shape[:2]
    parents = skel.parents
    local_r, local_t = _local_transforms(motion)
    # To the file's axes and units: v_src = C^T v_world; R_src = C^T R C.
    src_t = (local_t @ c) * scale
    src_r = np.swapaxes(c, 0, 1) @ local_r @ c
    offsets = (skel.offsets @ c) * scale
    children = [[] for _ in range(n_joints)]
    for j, p in enumerate(parents):
        if p >= 0:
            children[p].append(j)
    roots = [j for j in range(n_joints) if parents[j] < 0]
    if len(roots) != 1:
        raise ValidationError(f"BVH holds one skeleton: expected one root joint, got {len(roots)}")
    # Joints whose translation moves keep position channels even in 3-channel output.
    tol = 1e-9 * max(float(np.abs(pos).max()) if pos.size else 1.0, 1e-12)
    animated = (np.abs(local_t - skel.offsets).max(axis=(0, 2)) > tol) if n_frames else np.zeros(n_joints, bool)
    lines, columns = _hierarchy(skel, offsets, children, roots[0], animated, order, precision, six_channels, rename)
    lines.append("MOTION")
    lines.append(f"Frames: {n_frames}")
    lines.append(f"Frame Time: {1.0 / motion.fps:.10g}")
    blocks = []
    rot_joints = [j for kind, j in columns if kind == "rot"]
    euler = euler_from_matrix(src_r[:, rot_joints], order) if n_frames else np.zeros((0, len(rot_joints), 3))
    rot_col = {j: k for k, j in enumerate(rot_joints)}
    for kind, j in columns:
        blocks.append(src_t[:, j] if kind == "pos" else euler[:, rot_col[j]])
    table = np.concatenate(blocks, axis=1) if blocks else np.zeros((n_frames, 0))
    with atomic_write(path, "w", newline="\n") as fh:
        fh.write("\n".join(lines) + "\n")
        if n_frames:
            np.savetxt(fh, table, fmt=f"%.{precision}f", delimiter=" ")


__all__ = ["read", "write", "EULER_ORDERS"]
