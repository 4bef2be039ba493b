"""Single-cycle, in-place, X-travel and mm-unit variants of every sample are classified as
their source: gait, speed within 5 %, pattern (issue 11, "Must show").

Each sample's generator call is rerun at 60 fps (exact truth; its own noise left out), the
variant made with ``mkmquad.synth.artefacts`` and written as BVH, and ``mkmquad gait`` run on
it through its library entry point (``mkmquad.commands.gait.run``).  The X-travel and mm
files are read with explicit ``--up y`` and ``--units`` (the guesses of up axis and units are
the other half of issue 11: these tests do not depend on them).
"""

from __future__ import annotations

import json
import pathlib

import numpy as np
import pytest

from mkmquad.synth import artefacts as A

ROOT = pathlib.Path(__file__).resolve().parents[2]
SAMPLES = ROOT / "sample_motions"


from bench import supports_accuracy as BENCH  # noqa: E402
from tests.samples_moving import frames_per_stride, moving_samples  # noqa: E402


def _variant(kind, motion, rig, truth):
    if kind == "single cycle":
        per = int(frames_per_stride(truth[:, 2]))
        return A.single_cycle(motion, truth, per, start=per // 3)[0], {}
    if kind == "single cycle in place":
        per = int(frames_per_stride(truth[:, 2]))
        m, _ = A.single_cycle(motion, truth, per, start=per // 3)
        m, belt = A.in_place(m, rig)
        return m, {"belt": belt}
    if kind == "in place":
        m, belt = A.in_place(motion, rig)
        return m, {"belt": belt}
    if kind == "along x":
        return A.along_x(motion), {"up": "y", "units": "m"}
    if kind == "mm":
        return motion, {"up": "y", "units": "mm", "write_units": "mm"}
    raise ValueError(kind)


@pytest.mark.parametrize("kind", ["single cycle", "single cycle in place", "in place", "along x", "mm"])
@pytest.mark.parametrize("name", moving_samples())
def test_variant_is_classified_as_its_source(tmp_path, name, kind):
    from mkmquad.commands import gait
    from mkmquad.formats import save_motion
    exp = json.loads((SAMPLES / f"{name}.expected.json").read_text())
    out = BENCH.synth_at({**exp, "noise": 0.0}, 60.0)
    assert out is not None
    motion, rig, truth = out
    m, opts = _variant(kind, motion, rig, truth)
    path = tmp_path / f"{name}.bvh"
    save_motion(m, path, units=opts.pop("write_units", "m"), precision=9)
    # explicit axes and units: the guesses are the other half of issue 11, not tested here
    doc = gait.run(str(path), up=opts.get("up", "y"), units=opts.get("units", "m")).document
    assert doc["gait"] == exp["gait"], (doc["gait"], [s["gait"] for s in doc["segments"]])
    assert doc["speed"] == pytest.approx(exp["speed"], rel=0.05)
    assert doc["pattern"] == exp["pattern"]
    if "cycle" in kind:
        assert doc["cyclic"]
    if "in place" in kind:
        # the belt's speed: the speed of the travel the variant removed (on a turning path its
        # chord, below the path's speed, which is the gait speed)
        belt = float(np.hypot(opts["belt"][0], opts["belt"][2]))
        assert doc["in_place"] and doc["belt_speed"] == pytest.approx(belt, rel=0.05)
