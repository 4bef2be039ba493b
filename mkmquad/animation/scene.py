"""Scene files of ``mkmquad animate`` (docs/cli.md, "Scene file"): parse, check, run, write.

:func:`load_scene` reads and checks everything before anything runs (unknown keys, missing
clips, speeds no clip covers, heightmaps with NaN, non-positive scales, clips whose rig does
not match the morphology: one :class:`~mkmquad.errors.FormatError` naming the file and the
key); running it and writing ``OUTDIR`` is :mod:`mkmquad.animation.scene_run`.

Extensions of the docs/cli.md format (all optional): ``[blend] delta_p, eps`` (Φ's ΔP and ε,
default 1.0 and 0.01); in ``[[animal]]`` ``units`` / ``up`` of a motion-file morphology,
``priority`` (the locomotion's priority per part, default 2.0 on every part) and ``phase``
(initial cycle phase); in ``[[animal.layer]]`` ``end`` (default: start + the clip's
duration) and priorities given as ``[[time, value], ...]`` keys; in ``[herd]`` ``from``
(names of the ``[[animal]]`` entries the herd is made of, in turn; default: the first).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import numpy as np

from mkmquad.animation.library import JOINT_PARTS
from mkmquad.errors import FormatError, MkmquadError

TOP_KEYS = {"fps", "duration", "library", "terrain", "animal", "herd", "blend"}
LIBRARY_KEYS = {"clips"}
TERRAIN_KEYS = {"heightmap", "slope", "steps"}
ANIMAL_KEYS = {"name", "morphology", "scale", "position", "heading", "speed", "layer", "priority", "phase",
               "units", "up"}
LAYER_KEYS = {"clip", "start", "end", "priority"}
HERD_KEYS = {"count", "seed", "scale", "spread", "from"}
BLEND_KEYS = {"delta_p", "eps"}


@dataclass
class Scene:
    """A checked scene: everything :func:`run_scene` needs."""

    path: str
    fps: float
    duration: float
    library: object
    herd_specs: list
    ground: object
    terrain: dict
    delta_p: float = 1.0
    eps: float = 0.01
    outputs: list = field(default_factory=list)

    @property
    def n_frames(self) -> int:
        return int(math.floor(self.duration * self.fps + 1e-9)) + 1


def _fail(path, key, expected=None, found=None, message=None):
    raise FormatError(path, message or key, expected=expected, found=found)


def _number(path, key, v, *, positive=False, minimum=None):
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        _fail(path, key, "a number", repr(v))
    if positive and not v > 0:
        _fail(path, key, "a positive number", repr(v))
    if minimum is not None and v < minimum:
        _fail(path, key, f"a number >= {minimum:g}", repr(v))
    return float(v)


def _keys(path, where, table, allowed):
    if not isinstance(table, dict):
        _fail(path, where, "a table", type(table).__name__)
    extra = sorted(set(table) - allowed)
    if extra:
        _fail(path, f"{where}{'.' if where else ''}{extra[0]}", message=f"unknown key {where + '.' if where else ''}"
              f"{extra[0]!r}", expected="one of " + ", ".join(sorted(allowed)), found=repr(extra[0]))


def _keys_list(path, key, v):
    """``[[t, value], ...]`` keys, times increasing."""
    if not isinstance(v, list) or not v:
        _fail(path, key, "[[time, value], ...]", repr(v)[:60])
    out = []
    for i, kv in enumerate(v):
        if not (isinstance(kv, list) and len(kv) == 2):
            _fail(path, f"{key}[{i}]", "[time, value]", repr(kv)[:60])
        t = _number(path, f"{key}[{i}][0]", kv[0])
        x = _number(path, f"{key}[{i}][1]", kv[1])
        if out and t <= out[-1][0]:
            _fail(path, f"{key}[{i}][0]", "times increasing", repr(t))
        out.append((t, x))
    return out


def _resolve(base, p):
    return p if os.path.isabs(p) else os.path.normpath(os.path.join(base, p))


def _read_toml(path):
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise FormatError(path, "no such file") from None
    except tomllib.TOMLDecodeError as exc:
        raise FormatError(path, "not a TOML file", found=str(exc)) from None


def _morphology(path, key, file, units=None, up=None):
    from mkmquad.formats import suffix
    from mkmquad.normalized import s4d
    if not os.path.isfile(file):
        _fail(path, key, "an existing file", repr(file))
    try:
        if suffix(file) == ".s4d":
            return s4d.read(file).morphology
        from mkmquad.rigging import map_quadruped
        from mkmquad.formats import load_motion
        from mkmquad.normalized import morphology_from_motion
        motion = load_motion(file, units=units, up=up)
        rig = map_quadruped(motion.skeleton, motion.positions)
        return morphology_from_motion(motion, rig)
    except MkmquadError as exc:
        raise FormatError(path, key, expected="a motion whose rig maps", found=str(exc)) from None


def _check_rig(path, key, clip, morph):
    src = tuple(bool(x) for x in clip.nm.morphology.has_phalanx)
    dst = tuple(bool(x) for x in morph.has_phalanx)
    if src != dst:
        from mkmquad.core.vocabulary import FEET
        show = lambda t: " ".join(f for f, x in zip(FEET, t) if x) or "none"  # noqa: E731
        _fail(path, key, message=f"{key}: clip {os.path.basename(clip.path)} does not match the morphology's rig",
              expected=f"phalanx joints on {show(src)} (the clip's)", found=f"on {show(dst)}")


def load_scene(path) -> Scene:
    """Read and check a scene file (see the module docstring); nothing runs yet."""
    from mkmquad.animation.library import MotionLibrary

    path = os.fspath(path)
    doc = _read_toml(path)
    base = os.path.dirname(os.path.abspath(path))
    _keys(path, "", doc, TOP_KEYS)
    fps = _number(path, "fps", doc.get("fps", 60), positive=True)
    if "duration" not in doc:
        _fail(path, "duration", "seconds", "nothing")
    duration = _number(path, "duration", doc["duration"], minimum=0.0)
    loco = _library_clips(path, base, doc.get("library"))
    ground, terrain_out = _terrain(path, base, doc.get("terrain", {}))
    blend_t = doc.get("blend", {})
    _keys(path, "blend", blend_t, BLEND_KEYS)
    delta_p = _number(path, "blend.delta_p", blend_t.get("delta_p", 1.0), positive=True)
    eps = _number(path, "blend.eps", blend_t.get("eps", 0.01), positive=True)
    if not eps < 1:
        _fail(path, "blend.eps", "a number in (0, 1)", repr(eps))
    animals = doc.get("animal")
    if not isinstance(animals, list) or not animals:
        _fail(path, "animal", "at least one [[animal]]", "nothing" if animals is None else repr(animals)[:40])
    ctx = {"loco": loco, "actions": [], "action_names": {}, "names": set()}
    entries = [_animal(path, base, i, an, ctx) for i, an in enumerate(animals)]
    specs = _herd(path, doc["herd"], entries) if doc.get("herd") is not None else entries
    try:
        lib = MotionLibrary(loco, ctx["actions"])
    except MkmquadError as exc:
        raise FormatError(path, "library.clips", expected="locomotion clips with a regular stride",
                          found=str(exc)) from None
    for e in entries:
        for c in lib.clips:
            _check_rig(path, f"{e['where']}.morphology", c, e["morphology"])
        for ly in e["layers"]:
            _check_rig(path, f"{e['where']}.layer", lib.actions[lib.action_index(ly.clip)], e["morphology"])
    return Scene(path, fps, duration, lib, [_covered(path, lib, e) for e in specs], ground, terrain_out, delta_p, eps)


def _library_clips(path, base, lib_t) -> list:
    """``[(name, file, NormalizedMotion)]`` of ``[library] clips``."""
    from mkmquad.normalized import s4d

    if lib_t is None:
        _fail(path, "library", "a [library] table with clips", "nothing")
    _keys(path, "library", lib_t, LIBRARY_KEYS)
    clips = lib_t.get("clips")
    if not isinstance(clips, list) or not clips or not all(isinstance(c, str) for c in clips):
        _fail(path, "library.clips", "a list of S4D files", repr(clips)[:60])
    loco = []
    for i, c in enumerate(clips):
        f = _resolve(base, c)
        if not os.path.isfile(f):
            _fail(path, f"library.clips[{i}]", message=f"library.clips[{i}]: no such clip", expected="an S4D file",
                  found=repr(c))
        loco.append((os.path.splitext(os.path.basename(f))[0], f, s4d.read(f)))
    if len({n for n, _, _ in loco}) != len(loco):
        _fail(path, "library.clips", "clips with different file names", repr(clips)[:60])
    return loco


def _terrain(path, base, terrain):
    """``(ground, the terrain table of the summary)`` of ``[terrain]``."""
    from mkmquad.animation.ground import FlatGround, SlopeGround, StepsGround

    _keys(path, "terrain", terrain, TERRAIN_KEYS)
    if len(terrain) > 1:
        _fail(path, "terrain", "one of heightmap, slope, steps", ", ".join(sorted(terrain)))
    if "slope" in terrain:
        deg = _number(path, "terrain.slope", terrain["slope"])
        if not -80 < deg < 80:
            _fail(path, "terrain.slope", "degrees in (-80, 80)", repr(deg))
        return SlopeGround(deg), {"slope": deg}
    if "steps" in terrain:
        st = terrain["steps"]
        _keys(path, "terrain.steps", st, {"height", "every"})
        h = _number(path, "terrain.steps.height", st.get("height"))
        ev = _number(path, "terrain.steps.every", st.get("every"), positive=True)
        return StepsGround(h, ev), {"steps": {"height": h, "every": ev}}
    if "heightmap" in terrain:
        return _heightmap(path, base, terrain["heightmap"])
    return FlatGround(0.0), {}


def _heightmap(path, base, hm):
    from mkmquad.animation.ground import HeightmapGround

    if not isinstance(hm, str):
        _fail(path, "terrain.heightmap", "an .npz file", repr(hm))
    f = _resolve(base, hm)
    if not os.path.isfile(f):
        _fail(path, "terrain.heightmap", message="terrain.heightmap: no such file", expected="an .npz file",
              found=repr(hm))
    try:
        with np.load(f, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except Exception as exc:  # numpy raises several types for a file that is not an npz
        raise FormatError(path, "terrain.heightmap", expected="an .npz file", found=f"{hm} ({type(exc).__name__})") \
            from None
    for k in ("height", "origin", "spacing"):
        if k not in arrays:
            _fail(path, f"terrain.heightmap ({hm})", "arrays height, origin, spacing", f"no {k!r}")
    h = np.asarray(arrays["height"], dtype=np.float64)
    if h.ndim == 2 and not np.all(np.isfinite(h)):
        i, k = np.argwhere(~np.isfinite(h))[0]
        _fail(path, f"terrain.heightmap ({hm}): height[{i}, {k}]", "finite metres", str(h[i, k]))
    try:
        ground = HeightmapGround(h, arrays["origin"], arrays["spacing"], f)
    except MkmquadError as exc:
        raise FormatError(path, f"terrain.heightmap ({hm})", expected="height (H, W), origin (x0, z0), spacing > 0",
                          found=str(exc)) from None
    return ground, {"heightmap": f}


def _animal(path, base, i, an, ctx) -> dict:
    """One ``[[animal]]`` entry, checked (its layers' clips join ``ctx["actions"]``)."""
    loco, names = ctx["loco"], ctx["names"]
    w = f"animal[{i}]"
    _keys(path, w, an, ANIMAL_KEYS)
    name = an.get("name", f"animal{i}")
    if not isinstance(name, str) or not name or "/" in name or name.startswith("."):
        _fail(path, f"{w}.name", "a file-name-safe string", repr(name))
    if name in names:
        _fail(path, f"{w}.name", "a name not used by another animal", repr(name))
    names.add(name)
    w = f"animal[{i}] ({name})"
    units, up = an.get("units"), an.get("up")
    if "morphology" in an:
        if not isinstance(an["morphology"], str):
            _fail(path, f"{w}.morphology", "a file", repr(an["morphology"]))
        mfile = _resolve(base, an["morphology"])
        morph = _morphology(path, f"{w}.morphology", mfile, units, up)
        key = f"{mfile}|{units}|{up}"
    else:
        morph, key = loco[0][2].morphology, f"clip:{loco[0][1]}"
    scale = _number(path, f"{w}.scale", an.get("scale", 1.0), positive=True)
    pos = an.get("position", [0.0, 0.0])
    if not (isinstance(pos, list) and len(pos) == 2):
        _fail(path, f"{w}.position", "[x, z]", repr(pos))
    pos = (_number(path, f"{w}.position[0]", pos[0]), _number(path, f"{w}.position[1]", pos[1]))
    hv = an.get("heading", 0.0)
    # degrees, or [[time, degrees], ...] keys: the animal turns (linear between the keys)
    heading = _keys_list(path, f"{w}.heading", hv) if isinstance(hv, list) else _number(path, f"{w}.heading", hv)
    if "speed" not in an:
        _fail(path, f"{w}.speed", "[[time, m/s], ...]", "nothing")
    speed = _keys_list(path, f"{w}.speed", an["speed"])
    if any(v < 0 for _, v in speed):
        _fail(path, f"{w}.speed", "speeds >= 0 m/s", repr([v for _, v in speed if v < 0][0]))
    prio = an.get("priority", {})
    _keys(path, f"{w}.priority", prio, set(JOINT_PARTS))
    prio = {p: _number(path, f"{w}.priority.{p}", v) for p, v in prio.items()}
    phase = _number(path, f"{w}.phase", an.get("phase", 0.0))
    layers = _layers(path, base, w, an.get("layer", []), ctx)
    return dict(name=name, template=key, morphology=morph, scale=scale, position=pos, heading=heading,
                speed=speed, layers=layers, priority=prio, phase=phase, where=w)


def _layers(path, base, w, lay, ctx) -> list:
    """The ``[[animal.layer]]`` tables of one animal as LayerSpec (new clips join ``ctx``)."""
    from mkmquad.animation.herd import LayerSpec
    from mkmquad.normalized import s4d

    loco, actions, action_names = ctx["loco"], ctx["actions"], ctx["action_names"]
    if not isinstance(lay, list):
        _fail(path, f"{w}.layer", "[[animal.layer]] tables", repr(lay)[:40])
    layers = []
    for li, ly in enumerate(lay):
        lw = f"{w}.layer[{li}]"
        _keys(path, lw, ly, LAYER_KEYS)
        c = ly.get("clip")
        if not isinstance(c, str):
            _fail(path, f"{lw}.clip", "an S4D file", repr(c))
        f = _resolve(base, c)
        if not os.path.isfile(f):
            _fail(path, f"{lw}.clip", message=f"{lw}.clip: no such clip", expected="an S4D file", found=repr(c))
        if f not in action_names:
            cname = os.path.splitext(os.path.basename(f))[0]
            if cname in {n for n, _, _ in loco} or cname in {n for n, _, _ in actions}:
                cname = f"{cname}#{len(actions)}"
            actions.append((cname, f, s4d.read(f)))
            action_names[f] = cname
        start = _number(path, f"{lw}.start", ly.get("start", 0.0))
        end = _number(path, f"{lw}.end", ly["end"]) if "end" in ly else None
        pr = ly.get("priority", {})
        _keys(path, f"{lw}.priority", pr, set(JOINT_PARTS))
        pri = {p: (_number(path, f"{lw}.priority.{p}", v) if not isinstance(v, list)
                   else _keys_list(path, f"{lw}.priority.{p}", v)) for p, v in pr.items()}
        layers.append(LayerSpec(action_names[f], start, end, pri))
    return layers


def _herd(path, herd, entries) -> list:
    """The animals once ``[herd]`` has made ``count`` of them from its entries."""
    _keys(path, "herd", herd, HERD_KEYS)
    count = herd.get("count")
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        _fail(path, "herd.count", "a whole number >= 1", repr(count))
    seed = herd.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        _fail(path, "herd.seed", "a whole number >= 0", repr(seed))
    sr = herd.get("scale", [1.0, 1.0])
    if not (isinstance(sr, list) and len(sr) == 2):
        _fail(path, "herd.scale", "[min, max]", repr(sr))
    lo = _number(path, "herd.scale[0]", sr[0], positive=True)
    hi = _number(path, "herd.scale[1]", sr[1], positive=True)
    if hi < lo:
        _fail(path, "herd.scale", "[min, max] with min <= max", repr(sr))
    spread = _number(path, "herd.spread", herd.get("spread", 0.0), minimum=0.0)
    src = herd.get("from", [entries[0]["name"]])
    if not isinstance(src, list) or not src or not all(isinstance(s, str) for s in src):
        _fail(path, "herd.from", "a list of [[animal]] names", repr(src)[:60])
    by = {e["name"]: e for e in entries}
    for s in src:
        if s not in by:
            _fail(path, "herd.from", "names of [[animal]] entries", repr(s))
    rng = np.random.default_rng(seed)
    scales = rng.uniform(lo, hi, count)
    offs = rng.uniform(-0.5 * spread, 0.5 * spread, (count, 2))
    phases = rng.uniform(0.0, 1.0, count)
    counters = {s: 0 for s in src}
    made = []
    for k in range(count):
        e = by[src[k % len(src)]]
        j = counters[e["name"]]
        counters[e["name"]] += 1
        made.append(dict(e, name=f"{e['name']}_{j}", scale=e["scale"] * float(scales[k]),
                         position=(e["position"][0] + float(offs[k, 0]), e["position"][1] + float(offs[k, 1])),
                         phase=float(phases[k])))
    return [e for e in entries if e["name"] not in src] + made


def _covered(path, lib, e):
    """The AnimalSpec of an entry, once some clip covers every speed of its keys on its
    morphology and scale (piecewise-linear keys pass through every speed between their extremes)."""
    from mkmquad.animation.herd import AnimalSpec

    t = lib.add_template(e["template"], e["morphology"])
    cov = [(x * 0.5, x * 2.0) for x in lib.natural_speeds(t) * e["scale"]]
    vals = [s for _, s in e["speed"]]
    lo_v, hi_v = min(vals), max(vals)
    pts = sorted(set([lo_v, hi_v] + [a for a, _ in cov] + [b for _, b in cov]))
    probe = [x for x in pts if lo_v <= x <= hi_v] + [0.5 * (a + b) for a, b in zip(pts, pts[1:])
                                                    if lo_v <= a and b <= hi_v]
    for x in probe:
        if not any(a * (1 - 1e-9) <= x <= b * (1 + 1e-9) for a, b in cov):
            _fail(path, f"{e['where']}.speed", message=f"{e['where']}.speed: no clip covers {x:.3g} m/s",
                  expected=" or ".join(f"{a:.3g}-{b:.3g} m/s" for a, b in cov) + f" (scale {e['scale']:.3g})",
                  found=f"speeds {lo_v:.3g}-{hi_v:.3g} m/s")
    return AnimalSpec(e["name"], e["template"], e["morphology"], e["scale"], e["position"], e["heading"],
                      e["speed"], e["layers"], e["priority"], e["phase"])


