"""Labrador captures -> encode -> decode onto a Labrador twice the size: what holds.

    .venv/bin/python bench/labrador_retarget.py [--data DIR]   (default: the shared Labrador captures beside the repository)

Per clip: the automatic mapping (the extremities and hind ankle, which the issue was
about), then decoding onto the idle clip's first 60 frames scaled by 2: the largest error of
any target bone (metres and x leg length), the largest extremity slide within a support
phase, the lowest supporting extremity above the ground, the decode time.  The data are
not in the repository (their README is with them).

Sliding supports (``mkmquad.analysis.slides``: a paw that bears weight while it skids) are
not pinned by decoding but reproduced: the slide columns give, over them, the decoded
extremity's slide over the source's scaled by the leg-length ratio (1: the skid as
captured) and the lowest sliding extremity above the ground; "max stance slide" is over the
supports in which the foot stands still, the ones decoding pins.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
FEET = ("LF", "RF", "LH", "RH")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(ROOT.parent / "shared" / "data" / "real" / "labrador"))
    args = ap.parse_args(argv)
    from mkmquad.analysis.slides import sliding_intervals, still_contact
    from mkmquad.analysis.supports import detect
    from mkmquad.core.contact import phases_from_mask
    from mkmquad.core.motion import Motion
    from mkmquad.rigging import map_quadruped
    from mkmquad.core.skeleton import Skeleton
    from mkmquad.formats import load_motion
    from mkmquad.normalized import decode, encode, morphology_from_motion
    files = sorted(pathlib.Path(args.data).glob("*.bvh"))
    if not files:
        raise SystemExit(f"no BVH files in {args.data}")
    idle = load_motion(next((f for f in files if "idle" in f.name), files[0])).frames(0, 60)
    big = Motion(Skeleton(idle.names, idle.skeleton.parents, idle.skeleton.offsets * 2), idle.fps, idle.positions * 2)
    print(f"load average {os.getloadavg()[0]:.1f}")
    print("| clip | frames | LF extremity | LH ankle / phalanx / extremity | max bone error (m, x L) | "
          "max stance slide (mm) | lowest stance extremity above ground (mm) | sliding supports | "
          "their slide decoded / source x scale | lowest sliding extremity above ground (mm) | decode s |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    morph = None
    for path in files:
        m = load_motion(path)
        rig = map_quadruped(m.skeleton, m.positions)
        nm = encode(m, rig, detect(m, rig))
        if morph is None:
            morph = morphology_from_motion(big, map_quadruped(big.skeleton, big.positions))
        t0 = time.perf_counter()
        pos, skel, _ = decode(nm, morph, return_report=True)
        dt = time.perf_counter() - t0
        par = np.asarray(skel.parents)
        kids = np.flatnonzero(par >= 0)
        rest = np.median(np.linalg.norm(big.positions[:, kids] - big.positions[:, par[kids]], axis=-1), axis=0)
        err = float(np.abs(np.linalg.norm(pos[:, kids] - pos[:, par[kids]], axis=-1) - rest).max())
        slide, low = 0.0, np.inf
        pinned = still_contact(nm.supports)
        scale = morph.leg_length / nm.morphology.leg_length
        ratios, low_sl, n_sl = [], np.inf, 0
        for k, foot in enumerate(FEET):
            E = pos[:, skel.index(morph.roles["legs"][foot]["extremity"])]
            Es = m.positions[:, m.skeleton.index(rig.legs[foot]["extremity"])]
            for s, e in phases_from_mask(pinned[:, k]):
                slide = max(slide, float(np.linalg.norm(E[s:e] - E[s], axis=-1).max()))
                low = min(low, float(E[s:e, 1].min() - nm.ground_height))
            for s, e, _ in sliding_intervals(nm.supports)[foot]:
                src = float(np.linalg.norm(Es[s:e] - Es[s], axis=-1).max()) * scale
                ratios.append(float(np.linalg.norm(E[s:e] - E[s], axis=-1).max()) / max(src, 1e-12))
                low_sl = min(low_sl, float(E[s:e, 1].min() - nm.ground_height))
                n_sl += 1
        lh = rig.legs["LH"]
        rat = f"{min(ratios):.2f}-{max(ratios):.2f}" if ratios else "-"
        lsl = f"{low_sl * 1e3:.1f}" if ratios else "-"
        print(f"| {path.stem} | {m.n_frames} | {rig.legs['LF']['extremity']} | {lh['distal']} / {lh.get('phalanx')} / "
              f"{lh['extremity']} | {err:.1e}, {err / morph.leg_length:.1e} | {slide * 1e3:.3f} | {low * 1e3:.1f} | "
              f"{n_sl} | {rat} | {lsl} | {dt:.2f} |")


if __name__ == "__main__":
    main()
