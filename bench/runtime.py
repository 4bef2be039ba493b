"""Runtime speed: milliseconds per ``Herd.step`` for A = 1, 100, 1,000, 10,000 animals, one core.

    python bench/runtime.py [--animals 1,100,1000,10000] [--frames 240] [--out bench/results/runtime.md]

The herd (issue 12's setting): 31-joint dogs and horses (half each; the dog of
``sample_motions/dog_walk.bvh`` and the horse of ``horse_walk.bvh``, sizes 0.8-1.2), the three
dog clips of ``sample_motions/scenes/clips`` (walk, trot, rotary gallop) as the library,
speed commands alternating between a walk and a trot every 10 s with random offsets (so about
a fifth of the animals are in a transition at any time: the measured fraction is printed),
terrain on (the ``hill.heightmap`` heightmap, bilinear), one look layer per animal (head priority
3 over the locomotion's 2).  Each run warms up for 120 frames (the first run on a machine
also compiles the runtime's numba kernels, then cached), then times ``frames`` steps of
1/60 s, both in CPU time of the process (``time.process_time``: what other processes on a
shared machine disturb least) and wall clock (``time.perf_counter``); the process is pinned
to one CPU and BLAS / OpenMP / numba pools to one thread before numpy is imported.

Memory per animal: the bytes of the herd's per-animal state arrays divided by A (the clip
tables, shared by every animal of a morphology, are given apart).
"""

from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ[_v] = "1"

import argparse  # noqa: E402
import pathlib  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
from machine import cpu_name, write_table  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]
CLIPS = ROOT / "sample_motions" / "scenes" / "clips"


def _numba_version() -> str:
    import numba
    return numba.__version__


def pin_one_core() -> str:
    try:
        cpus = sorted(os.sched_getaffinity(0))
        os.sched_setaffinity(0, {cpus[0]})
        return f"pinned to CPU {cpus[0]} of {len(cpus)}"
    except (AttributeError, OSError):  # not Linux
        return "not pinned (no sched_setaffinity)"


def schedule(offset: float, factor: float = 1.0, seconds: float = 600.0):
    """Walk (1.0 m/s) and trot (2.2 m/s) speeds held for 0.5 s, every 10 s, joined by 9.5 s
    linear ramps (so the speed command changes almost every frame: the harder case for the
    runtime's clip-cost cache), shifted by ``offset``, speeds times ``factor`` (a horse's
    legs are 1.83 times a dog's)."""
    keys, t, hi = [], -offset, False
    while t < seconds:
        v = (2.2 if hi else 1.0) * factor
        keys += [(t, v), (t + 0.5, v)]
        t += 10.0
        hi = not hi
    keys = [(max(a, 0.0), b) for a, b in keys]
    out = {}
    for a, b in keys:
        out[round(a, 9)] = b
    items = sorted(out.items())
    return [(a + 1e-6 * k, b) for k, (a, b) in enumerate(items)]


def build(A: int, seed: int = 0):
    from mkmquad.animation.ground import load_heightmap
    from mkmquad.animation.herd import AnimalSpec, Herd, LayerSpec
    from mkmquad.animation.library import MotionLibrary
    from mkmquad.animation.scene import _morphology

    lib = MotionLibrary.from_files([CLIPS / "dog_walk.s4d", CLIPS / "dog_trot.s4d", CLIPS / "dog_rotary_gallop.s4d"],
                                   actions=[CLIPS / "look_left.s4d"])
    dog = lib.clips[0].nm.morphology
    horse = _morphology("bench", "horse", str(ROOT / "sample_motions" / "horse_walk.bvh"), "m", "y")
    rng = np.random.default_rng(seed)
    look = LayerSpec("look_left", 0.0, 1e9, {"head": 3.0})
    specs = []
    ratio = horse.leg_length / dog.leg_length
    for i in range(A):
        kind, morph = ("horse", horse) if i % 2 else ("dog", dog)
        factor = ratio if kind == "horse" else 1.0
        specs.append(AnimalSpec(f"{kind}{i}", kind, morph, float(rng.uniform(0.8, 1.2)),
                                tuple(float(x) for x in rng.uniform(-20.0, 20.0, 2)), float(rng.uniform(-30, 30)),
                                schedule(float(rng.uniform(0.0, 20.0)), factor), [look], phase=float(rng.uniform())))
    herd = Herd(lib, specs, load_heightmap(ROOT / "sample_motions" / "scenes" / "hill.heightmap"))
    # every speed of the schedules is covered by some clip on every animal (as a scene checks)
    assert herd.covers(1.0 * np.where(herd.template == herd.template[0], 1.0, ratio)).all()
    assert herd.covers(2.2 * np.where(herd.template == herd.template[0], 1.0, ratio)).all()
    return herd


def state_bytes(herd) -> tuple:
    """(per-animal state bytes, shared table bytes)."""
    A = len(herd.names)
    per = sum(v.nbytes for v in vars(herd).values() if isinstance(v, np.ndarray) and v.shape[:1] == (A,))
    shared = sum(a.nbytes for g in herd.groups for a in (g.positions, g.reach, g.sub, g.normals, g.bone_lengths))
    return per, shared


def measure(A: int, frames: int) -> dict:
    herd = build(A)
    herd.step(0.0)
    for _ in range(120):
        herd.step(1.0 / 60.0)
    wall = np.empty(frames)
    cpu = np.empty(frames)
    trans = np.empty(frames)
    for f in range(frames):
        c0, t0 = time.process_time(), time.perf_counter()
        herd.step(1.0 / 60.0)
        wall[f], cpu[f] = time.perf_counter() - t0, time.process_time() - c0
        trans[f] = herd.in_transition.mean()
    per, shared = state_bytes(herd)
    return {"A": A, "J": herd.J, "cpu_ms": 1000 * cpu.mean(), "ms_mean": 1000 * wall.mean(),
            "ms_median": 1000 * np.median(wall), "us_per_animal": 1e6 * cpu.mean() / A,
            "transition": float(trans.mean()), "bytes_per_animal": per / A, "shared_bytes": shared}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--animals", default="1,100,1000,10000")
    ap.add_argument("--frames", type=int, default=240)
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "runtime.md"))
    args = ap.parse_args()
    pinned = pin_one_core()
    load0 = os.getloadavg()
    rows = [measure(int(a), args.frames if int(a) < 10000 else max(60, args.frames // 2))
            for a in args.animals.split(",")]
    load1 = os.getloadavg()
    lines = ["# Runtime speed (bench/runtime.py)", "",
             f"{cpu_name()} ({platform.machine()}), {os.cpu_count()} CPUs, {pinned}; python "
             f"{platform.python_version()}, numpy {np.__version__}, numba {_numba_version()}; load average before / after "
             f"{load0[0]:.2f} / {load1[0]:.2f} (1 min) -- other processes shared the cores, so these "
             "are upper bounds.", "",
             "| animals | joints | CPU ms per frame | wall ms per frame (mean) | wall median | CPU µs per animal "
             "| in transition | state bytes per animal | shared tables |",
             "| ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for r in rows:
        lines.append(f"| {r['A']:,} | {r['J']} | {r['cpu_ms']:.3f} | {r['ms_mean']:.3f} | {r['ms_median']:.3f} | "
                     f"{r['us_per_animal']:.2f} | {100 * r['transition']:.0f} % | {r['bytes_per_animal']:.0f} | "
                     f"{r['shared_bytes'] / 1e6:.2f} MB |")
    lines += ["", f"Measured {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} by `python bench/runtime.py`. "
              "Goal (issue 12): 10,000 animals <= 16.7 ms per frame on one core, one animal <= 1 ms; "
              "ozz-animation (C++, SIMD) reference: 54 ms per frame for 10,000."]
    text = "\n".join(lines) + "\n"
    write_table(text, args.out)


if __name__ == "__main__":
    main()
