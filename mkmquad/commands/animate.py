"""``animate``: the animation runtime run offline over a scene file (``docs/animation.md``, "Runtime")."""

from __future__ import annotations

from mkmquad.commands.result import CommandResult


def run(scene, outdir, *, fmt: str = "bvh", timing: bool = True, progress=None) -> CommandResult:
    """Check the scene, step its herd over every frame, write ``OUTDIR`` (docs/cli.md, "Scene file").

    Parameters
    ----------
    scene : str
        The scene file (TOML).
    outdir : str
        Output folder: ``<name>.bvh`` per animal or ``herd.npz``, and ``summary.json``;
        nothing is left there when the run fails.
    fmt : {'bvh', 'npz', 'none'}
    timing : bool
        Write the measured ``timing.step_ms_per_frame`` (wall time) into ``summary.json``;
        False writes null there (every output byte-identical between runs), the figure
        still goes into the message.
    progress : callable, optional
        ``progress(n_frames)`` once, before the run, returning a callable ``(k)`` called
        with 1 after each frame (a progress bar), or None.
    """
    from mkmquad.animation.scene import load_scene
    from mkmquad.animation.scene_run import run_scene, summary, write_outputs

    sc = load_scene(scene)
    tick = progress(sc.n_frames) if progress is not None else None
    run_ = run_scene(sc, record=fmt != "none", progress=tick)
    doc = summary(sc, run_, fmt)
    t = doc["timing"]
    measured = t["step_ms_per_frame"]
    if not timing:
        t["step_ms_per_frame"] = None
    written = write_outputs(sc, run_, outdir, fmt, doc)
    msg = (f"wrote {len(written)} file(s) to {outdir}: {t['animals']} animals x {t['frames']} frames at "
           f"{sc.fps:g} fps, step {measured:.2f} ms per frame")
    return CommandResult(doc, tuple(written), [], [], [msg])
