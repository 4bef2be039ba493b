"""``mkmquad animate``: the real-time animation half run offline over a scene file."""

from __future__ import annotations

import contextlib
import sys
import threading

import click

from mkmquad.cli.common import show


@click.command()
@click.argument("scene", type=click.Path(dir_okay=False))
@click.option("-o", "--output", "outdir", required=True, type=click.Path(file_okay=False),
              help="Output folder: <name>.bvh per animal (or herd.npz) and summary.json.")
@click.option("--format", "fmt", type=click.Choice(["bvh", "npz", "none"]), default="bvh", show_default=True,
              help="bvh: one file per animal on its own skeleton; npz: one herd.npz; none: summary only "
                   "(benchmarks).")
@click.option("--timing/--no-timing", default=True, show_default=True,
              help="Write the measured timing.step_ms_per_frame (wall time) into summary.json; "
                   "--no-timing writes null there, so that the whole OUTDIR is byte-identical between runs "
                   "(the figure is still printed).")
@click.option("--json", "as_json", is_flag=True, help="Print summary.json on stdout too.")
def animate(scene, outdir, fmt, timing, as_json):
    """Run a scene: gait selection by speed, transitions, blending by priority, terrain and
    analytic reconstruction on each animal's morphology (docs/animation.md, "Runtime").

    The scene format is in docs/cli.md ("Scene file"). A progress bar goes to stderr when
    it is a terminal. timing.step_ms_per_frame in summary.json is the wall time inside the
    runtime's per-frame step (pin the process to one core to compare runs: taskset -c 0);
    it is the one value of OUTDIR that differs between two runs of a scene (--no-timing:
    none does).

    \b
    Example:
      mkmquad animate sample_motions/scenes/horse_steps.toml -o out_horse
      mkmquad animate sample_motions/scenes/dog_hill.toml -o out_dog --format npz
    """
    from mkmquad.commands import animate as command

    with contextlib.ExitStack() as stack:
        def progress(n_frames):
            if not sys.stderr.isatty():
                return None
            # numba compiles the runtime's kernels on a machine's first run (about a minute,
            # cached afterwards): say so when the first frame is slow to come
            note = threading.Timer(3.0, click.echo, ("mkmquad: compiling the animation runtime for "
                                                     "this machine (once; later runs load it from "
                                                     "the cache) ...",), {"err": True})
            note.daemon = True
            note.start()
            stack.callback(note.cancel)
            bar = []  # opened at the first frame, so that its rate is the runtime's, not the compiler's

            def tick(k):
                if not bar:
                    note.cancel()
                    bar.append(stack.enter_context(click.progressbar(length=n_frames, label="animate",
                                                                     file=sys.stderr)))
                bar[0].update(k)
            return tick

        result = command.run(scene, outdir, fmt=fmt, timing=timing, progress=progress)
    show(result, as_json, messages=True)
