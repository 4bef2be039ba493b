"""The FBX worker: all ufbx work, in a short-lived process that never frees what ufbx returns.

``python -m mkmquad.formats.fbx.worker --worker`` reads a request on stdin and answers on
stdout; why a subprocess and what the binding lacks: ``docs/fbx.md``.
"""
from __future__ import annotations

import array
import gc
import json
import math
import os
import sys

# Standard library only at import time: the worker process imports the fbx package and
# must start fast (no numpy/scipy; they are imported inside the functions that need them).
from mkmquad.formats.fbx.sniff import _binary_hint
from mkmquad.formats.fbx.protocol import (MAX_FRAMES, NEEDS_UFBX, WORKER_BUDGET, _AXIS_NAMES, _Fail,
                                          _KEEP_FOREVER, _NOT_FBX_EXPECTED, _UNIT_NAMES, _encode, _fail)


# ------------------------------------------------------------------------------------
# Offers:
#   load_file(path, **LoadOpts) / load_memory(bytes, ...) -> Scene; options used here:
#     target_axes (ufbx.axes_right_handed_y_up), target_unit_meters, space_conversion
#     (TRANSFORM_ROOT: the conversion goes into the root node, node_to_world includes it),
#     file_format=FileFormat.FBX (never guess OBJ), ignore_geometry / ignore_embedded.
#   Errors are UfbxError subclasses (EmptyFileError, TruncatedFileError, UnknownError,
#     UnsupportedVersionError ...) whose str() is ufbx's short description ("Truncated
#     file", "Failed to load", "Not an FBX file"); no byte offset is exposed.
#   Scene.nodes (NodeList): Node.name, .parent, .attrib_type (ElementType.BONE for
#     LimbNode/Limb/Root, EMPTY for Null, MESH, CAMERA, LIGHT ...), .typed_id (index in
#     scene.nodes), .node_to_world / .node_to_parent (Matrix of 4 column Vec3s),
#     .local_transform, .inherit_mode, .evaluate_transform(anim, t) (local TRS only).
#   Scene.settings: unit_meters and axes *of the file* (not the converted target),
#     frames_per_second, time_mode, original_unit_meters / original_axis_up (as written by
#     the exporter; Blender writes -1 = unknown).  Scene.metadata: version, ascii, creator,
#     latest_application, root_rotation / root_scale (the conversion ufbx applied),
#     warnings.
#   Scene.anim_stacks: AnimStack.name, .time_begin, .time_end (seconds, from LocalStart /
#     LocalStop), .anim (an Anim to evaluate with).  Scene.anim: all layers.
#   evaluate_scene(scene, anim, t) -> a whole new Scene at time t (what this reader uses:
#     node_to_world there is exactly ufbx's evaluation, pivots, pre/post rotations and
#     inherit modes included).  bake_anim(scene, anim, ...) -> BakedAnim (resampled local
#     TRS keys) also exists; evaluation at an arbitrary time t is therefore available.
# Lacks / broken (and what we do about it):
#   * Reference counting: elements fetched by list indexing (scene.nodes[i],
#     scene.anim_stacks[i]) or find_node() are cached per scene and handed out without a
#     new reference; dropping one and fetching it again, or freeing a scene whose elements
#     were fetched, is a use-after-free (segfaults seen during garbage collection and at
#     interpreter exit, on valid files).  Compensating with Py_IncRef makes it worse (the
#     element<->scene cycle then crashes the collector).  Work-around: subprocess worker,
#     garbage collector off, every returned object kept alive, exit with os._exit.
#   * An evaluated scene costs ~0.2 MB per frame for a 30-joint file and cannot be freed
#     safely, so a worker stops after a memory budget and the parent starts another one
#     for the remaining frames.
#   * No world-space batch API: one evaluate_scene per frame (~0.2 ms for 30 joints).
#   * settings.unit_meters reports the file's unit even after conversion (we rely on
#     metadata.root_scale / root_rotation for what was applied).

# --------------------------------------------------------------------------- worker side

_PINNED = []


def _pin(obj) -> None:
    """Give ``obj`` one reference that is never released, so interpreter teardown cannot
    free it (and with it the ufbx objects it holds).  Done once per object."""
    if any(o is obj for o in _PINNED):
        return
    try:
        import ctypes
        ctypes.pythonapi.Py_IncRef(ctypes.py_object(obj))
    except Exception:  # not CPython: the in-process mode is then only as safe as the binding
        return
    _PINNED.append(obj)


def _extract_bytes(request) -> bytes:
    """Run one extraction request and return the framed answer (never raises).

    The collector stays off and every object from ufbx goes to ``keep`` (kept forever):
    with ufbx 0.0.5, freeing them or letting the collector walk them can crash.
    """
    was_enabled = gc.isenabled()
    gc.disable()
    keep = []
    _KEEP_FOREVER.append(keep)
    try:
        try:
            import ufbx
        except ImportError:
            return _fail(NEEDS_UFBX, kind="no_ufbx")
        except Exception as exc:  # installed but unloadable (broken wheel, wrong platform)
            return _fail(f"the ufbx package does not load: {type(exc).__name__}: {exc}"[:300])
        try:
            return _extract(ufbx, request, keep)
        except _Fail as exc:
            return _fail(*exc.args_)
        except MemoryError:
            return _fail("truncated or corrupted FBX: out of memory while reading")
        except Exception as exc:  # the binding is young: any surprise is a bad file, not a crash
            return _fail(f"truncated or corrupted FBX: {type(exc).__name__}: {exc}"[:300])
    finally:
        if was_enabled:
            # In-process reads only: the kept objects hang from _KEEP_FOREVER, which is
            # never freed (see _pin), so the collector sees them alive and leaves them be.
            _pin(_KEEP_FOREVER)
            gc.enable()


def _load(ufbx, path, keep):
    opts = dict(target_axes=ufbx.axes_right_handed_y_up, target_unit_meters=1.0,
                space_conversion=ufbx.SpaceConversion.TRANSFORM_ROOT,
                file_format=ufbx.FileFormat.FBX, ignore_geometry=True, ignore_embedded=True,
                load_external_files=False)
    try:
        scene = ufbx.load_file(path, **opts)
    except ufbx.EmptyFileError:
        raise _Fail("empty file", expected="an FBX file", found="no FBX content") from None
    except ufbx.UnsupportedVersionError as exc:
        raise _Fail(f"unsupported FBX version: {exc}") from None
    except (ufbx.FileNotFoundError, ufbx.IoError) as exc:
        raise _Fail(f"cannot read file: {exc}") from None
    except ufbx.UfbxError as exc:
        msg = str(exc) or type(exc).__name__
        if "not an fbx" in msg.lower() or isinstance(exc, ufbx.UnrecognizedFileFormatError):
            raise _Fail("not an FBX file", expected=_NOT_FBX_EXPECTED, found=f"ufbx: {msg}") from None
        hint = _binary_hint(path)
        raise _Fail(f"truncated or corrupted FBX: {msg}" + (f" ({hint})" if hint else "")) from None
    keep.append(scene)
    return scene


def _axis_name(axis) -> str:
    v = int(axis)
    return _AXIS_NAMES[v] if 0 <= v < len(_AXIS_NAMES) else "unknown"


def _finite(x) -> bool:
    return isinstance(x, (int, float)) and math.isfinite(x)


def _guard(fn, default=None):
    """``fn()``, or ``default`` when the young binding fails on it: descriptive metadata
    must never make a readable file unreadable."""
    try:
        return fn()
    except Exception:
        return default


def _scene_metadata(scene, keep) -> dict:
    st = scene.settings
    md = scene.metadata
    keep += [st, md]
    axes = _guard(lambda: st.axes)
    keep.append(axes)
    unit = _guard(lambda: float(st.unit_meters))
    unit = unit if _finite(unit) and unit > 0 else None
    unit_name = None
    if unit:
        unit_name = next((n for u, n in _UNIT_NAMES.items() if abs(unit - u) <= 1e-9 * u), None)
    up_axis = _guard(lambda: _axis_name(axes.up), "unknown")
    app = _guard(lambda: md.latest_application)
    keep.append(app)
    warns = []
    try:
        wl = md.warnings
        keep.append(wl)
        for i in range(len(wl)):
            w = wl[i]
            keep.append(w)
            count = int(w.count) if _finite(w.count) else 1
            warns.append(f"ufbx: {w.description}" + (f" (x{count})" if count > 1 else ""))
    except Exception:  # warnings are a courtesy; a broken list must not fail the read
        pass
    rate = _guard(lambda: float(st.frames_per_second))
    meta = {
        "fbx_version": _guard(lambda: int(md.version)),
        "fbx_ascii": _guard(lambda: bool(md.ascii)),
        "fbx_creator": _guard(lambda: str(md.creator), ""),
        "fbx_application": _guard(lambda: " ".join(
            x for x in (str(app.vendor), str(app.name), str(app.version)) if x), ""),
        "fbx_unit_meters": unit, "fbx_units": unit_name,
        "fbx_axes": {"right": _guard(lambda: _axis_name(axes.right), "unknown"), "up": up_axis,
                     "front": _guard(lambda: _axis_name(axes.front), "unknown")},
        "fbx_up": up_axis[1].lower() if up_axis in ("+Y", "+Z", "+X") else up_axis.lower(),
        "fbx_frame_rate": rate if _finite(rate) and rate > 0 else None,
        "fbx_time_mode": _guard(lambda: getattr(st.time_mode, "name", str(st.time_mode)), "unknown"),
        # What ufbx applied: needed to undo it for the units/up overrides.
        "fbx_root_rotation": [float(v) for v in md.root_rotation],
        "fbx_root_scale": float(md.root_scale),
        "converted_by": "ufbx (target: metres, right-handed, Y up)",
    }
    return meta, warns


def _takes(scene, keep):
    stacks = scene.anim_stacks
    keep.append(stacks)
    out = []
    for i in range(len(stacks)):
        s = stacks[i]
        keep.append(s)
        out.append((s, {"name": str(s.name), "begin": float(s.time_begin), "end": float(s.time_end)}))
    return out


def _pick_take(takes, wanted):
    if not takes:
        return None
    if wanted is None:
        return takes[0]
    for test in (lambda n: n == wanted, lambda n: n.lower() == wanted.lower(),
                 lambda n: n.rsplit("|", 1)[-1] == wanted,
                 lambda n: n.rsplit("|", 1)[-1].lower() == wanted.lower()):
        hits = [t for t in takes if test(t[1]["name"])]
        if len(hits) == 1:
            return hits[0]
        if len(hits) > 1:
            raise _Fail(f"take name {wanted!r} is ambiguous", expected="one of " + ", ".join(
                repr(t[1]["name"]) for t in takes), found=", ".join(repr(t[1]["name"]) for t in hits))
    raise _Fail(f"no take named {wanted!r}", expected="one of " + ", ".join(repr(t[1]["name"]) for t in takes),
                found=repr(wanted))


def _joints(order, selected, parent, nodes, is_bone, warnings):
    """The selected nodes as joints, parents first: node indices, unique names (duplicates
    renamed, with a warning), parents in the joint list, kinds, and the names of the non-joint
    nodes above the skeleton."""
    joint_of = {}
    sel, names, parents, jkinds = [], [], [], []
    used = set()
    excluded = []
    for i in order:
        if not selected[i]:
            continue
        p = parent[i]
        while p >= 0 and not selected[p]:
            p = parent[p]
        if p < 0:
            q = parent[i]
            while q >= 0:
                nm = str(nodes[q].name)
                if nm and nm not in excluded:
                    excluded.append(nm)
                q = parent[q]
        name = str(nodes[i].name) or f"node{i}"
        if name in used:
            k = 2
            while f"{name}_{k}" in used:
                k += 1
            warnings.append(f"duplicate joint name {name!r} renamed {name}_{k}")
            name = f"{name}_{k}"
        used.add(name)
        joint_of[i] = len(sel)
        sel.append(i)
        names.append(name)
        parents.append(-1 if p < 0 else joint_of[p])
        jkinds.append("bone" if is_bone[i] else "null")
    return sel, names, parents, jkinds, excluded


def _skeleton(ufbx, scene, keep):
    """Indices (into scene.nodes), names, parents (into the joint list) and kinds."""
    nodes_list = scene.nodes
    keep.append(nodes_list)
    n = len(nodes_list)
    nodes, parent = [], []
    for i in range(n):
        node = nodes_list[i]
        keep.append(node)
        nodes.append(node)
    index = {}
    for i, node in enumerate(nodes):
        index[int(node.typed_id)] = i
    for node in nodes:
        p = node.parent
        keep.append(p)
        parent.append(-1 if p is None else index.get(int(p.typed_id), -1))
    ET = ufbx.ElementType
    kinds = [int(node.attrib_type) for node in nodes]
    is_bone = [k == int(ET.BONE) for k in kinds]
    is_null = [k == int(ET.EMPTY) for k in kinds]
    roots = [i for i in range(n) if parent[i] < 0]
    children = [[] for _ in range(n)]
    for i, p in enumerate(parent):
        if p >= 0:
            children[p].append(i)
    # Bone ancestry and descent, to keep the nulls that sit between two bones.
    order, seen = [], [False] * n
    stack = list(reversed(roots))
    while stack:
        i = stack.pop()
        if seen[i]:
            continue  # a cycle in a corrupted file: visit once
        seen[i] = True
        order.append(i)
        stack.extend(reversed(children[i]))
    above = [False] * n  # some strict ancestor is a bone
    for i in order:
        p = parent[i]
        above[i] = p >= 0 and (above[p] or is_bone[p])
    below = [False] * n  # some strict descendant is a bone
    for i in reversed(order):
        p = parent[i]
        if p >= 0 and (below[i] or is_bone[i]):
            below[p] = True
    warnings = []
    selected = [is_bone[i] or (is_null[i] and above[i] and below[i]) for i in range(n)]
    if not any(selected):
        selected = [is_null[i] and parent[i] >= 0 for i in range(n)]
        if any(selected):
            warnings.append(f"no bone (LimbNode/Limb/Root) nodes: the {sum(selected)} null nodes are "
                            "read as joints")
    if not any(selected):
        counts = {}
        for k in (kinds[i] for i in range(n) if parent[i] >= 0):  # the scene root is no node of the file
            name = ET(k).name.lower() if k in set(int(e) for e in ET) else str(k)
            counts[name] = counts.get(name, 0) + 1
        found = ", ".join(f"{v} {k}" for k, v in sorted(counts.items())) or "no nodes"
        raise _Fail("no skeleton", expected="bone (LimbNode/Limb/Root) or null nodes", found=found)
    sel, names, parents, jkinds, excluded = _joints(order, selected, parent, nodes, is_bone, warnings)
    return nodes, sel, names, parents, jkinds, excluded, warnings


def _matrix(node):
    """``node_to_world`` as 12 floats, column by column (x axis, y axis, z axis, origin)."""
    m = node.node_to_world
    out = []
    for c in (m.c0, m.c1, m.c2, m.c3):
        out += (float(c.x), float(c.y), float(c.z))
    return out


def _rss_bytes() -> int | None:
    """Resident memory of this process now (Linux: /proc/self/statm), else its peak.

    Not the peak on Linux: ``ru_maxrss`` survives ``exec`` there, so a worker started by a
    big parent (a long pytest run) would start at the parent's peak and never see its own
    scenes grow past the budget.
    """
    try:
        with open("/proc/self/statm", "rb") as fh:
            return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError, AttributeError):
        pass
    try:
        import resource
    except ImportError:
        return None
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return rss if sys.platform == "darwin" else rss * 1024


def _extract(ufbx, request, keep) -> bytes:
    path = request["path"]
    scene = _load(ufbx, path, keep)
    takes = _takes(scene, keep)
    if request.get("list_takes"):
        return _encode({"ok": True, "takes": [t[1] for t in takes]})
    meta, warnings = _scene_metadata(scene, keep)
    nodes, sel, names, parents, jkinds, excluded, more = _skeleton(ufbx, scene, keep)
    warnings += more
    if request.get("nodes") is not None:
        # A follow-up worker: same joints as the first one found.
        sel = list(request["nodes"])
        if any(not (0 <= i < len(nodes)) for i in sel):
            raise _Fail("truncated or corrupted FBX: the file changed while it was read")
    chosen = _pick_take(takes, request.get("take"))
    fps = request.get("fps") or meta["fbx_frame_rate"]
    if chosen is None:
        stack, begin, end, take_name = None, 0.0, 0.0, None
        anim = scene.anim
        keep.append(anim)
        warnings.append(f"{path}: no animation take: one frame of the rest pose")
        fps = fps or 30.0
    else:
        stack, info = chosen
        begin, end, take_name = info["begin"], info["end"], info["name"]
        anim = stack.anim
        keep.append(anim)
    if not (_finite(fps) and fps > 0):
        raise _Fail("the file gives no usable frame rate", expected="a frame rate > 0", found=str(fps),
                    hint="fps")
    if not (_finite(begin) and _finite(end)) or end < begin:
        raise _Fail("truncated or corrupted FBX: bad take time span", expected="start <= stop",
                    found=f"{begin} to {end} s")
    span = (end - begin) * fps
    if span > MAX_FRAMES:
        raise _Fail("animation too long to sample", expected=f"at most {MAX_FRAMES} frames",
                    found=f"{begin:g} to {end:g} s at {fps:g} fps")
    n_frames = int(math.floor(span + 1e-6)) + 1
    meta.update(take=take_name, takes=[t[1]["name"] for t in takes], time_begin=begin, time_end=end,
                fbx_joint_kinds=jkinds, fbx_excluded_ancestors=excluded,
                frame_rate_source="--fps" if request.get("fps") else "file")
    rest = array.array("d")
    for i in sel:
        rest.extend(_matrix(nodes[i]))
    start = int(request.get("start") or 0)
    budget = request.get("budget") or WORKER_BUDGET
    rss0 = _rss_bytes()
    mats = array.array("d")
    k = start
    while k < n_frames:
        t = begin + k / fps
        ev = ufbx.evaluate_scene(scene, anim, t)
        keep.append(ev)
        ev_nodes = ev.nodes
        keep.append(ev_nodes)
        if len(ev_nodes) != len(nodes):
            raise _Fail("truncated or corrupted FBX: evaluated scene lost nodes", frame=k)
        for i in sel:
            node = ev_nodes[i]
            keep.append(node)
            mats.extend(_matrix(node))
        k += 1
        if (k - start) % 32 == 0 and rss0 is not None:
            rss = _rss_bytes()
            if rss is not None and rss - rss0 > budget:
                break
    header = {"ok": True, "names": names, "parents": parents, "node_indices": sel, "n_frames": n_frames,
              "start": start, "frames": k - start, "sampled_fps": float(fps), "take": take_name,
              "metadata": meta, "warnings": warnings}
    return _encode(header, [("rest", rest.tobytes()), ("matrices", mats.tobytes())])


def _worker_main() -> None:
    """``python -m mkmquad.formats.fbx.worker --worker``: request JSON on stdin, answer on stdout."""
    gc.disable()
    try:
        request = json.loads(sys.stdin.buffer.read().decode("utf-8"))
        blob = _extract_bytes(request)
    except Exception as exc:  # a malformed request: still answer in the protocol
        blob = _fail(f"bad reader request: {exc}")
    out = sys.stdout.buffer
    out.write(blob)
    out.flush()
    # Never run the interpreter's teardown: freeing ufbx objects is what crashes.
    os._exit(0)


if __name__ == "__main__":
    if sys.argv[1:2] == ["--worker"]:
        _worker_main()
    print("usage: python -m mkmquad.formats.fbx.worker --worker  (internal: reads a request on stdin)",
          file=sys.stderr)
    sys.exit(2)
