"""A 3ds Max Biped-style quadruped rig as BVH, for the BVH <-> FBX mapping test.

    .venv/bin/python tests/data/fbx/make_biped_rig_bvh.py tests/data/fbx [--in-place-only]

A synth dog trot (16 frames at 30 fps) rebuilt by mkmquad.synth.rig_variants in the style of
the Labrador rig: clavicles on the neck, HorseLink hind legs named after the calf
(``b_LeftLeg1``), nubs pointing into the floor, armour, twist and footstep joints, a second
sided tail chain.  Centimetres, Y up.  Blender then exports it as FBX (README.md).

``biped_dog_trot_inplace_cm_yup.bvh`` is the same clip in place (``artefacts.in_place``: the
pelvis' mean travel removed, the stance feet sweep back as on a treadmill), as game clips
come; ``--in-place-only`` makes it from the travelling file already there.
"""

import pathlib
import sys



def main(out, in_place_only=False):
    from mkmquad.formats import load_motion, save_motion
    from mkmquad.synth.artefacts import in_place
    from mkmquad.synth.generate import synthesize
    from mkmquad.synth.rig_variants import biped_variant
    v = biped_variant(synthesize("dog", "trot", fps=30.0, duration=16 / 30.0), style="labrador", nubs="down")
    travel = pathlib.Path(out) / "biped_dog_trot_cm_yup.bvh"
    if not in_place_only:
        save_motion(v.motion, travel, units="cm", precision=5)
    # In place from the file just written, so that the two BVH files are one clip.
    still, _ = in_place(load_motion(travel, units="cm"), _Pelvis(v.rig["spine"]["pelvis"]))
    save_motion(still, pathlib.Path(out) / "biped_dog_trot_inplace_cm_yup.bvh", units="cm", precision=5)


class _Pelvis:
    """The one role ``artefacts.in_place`` reads (``spine["pelvis"]``), from the rig's truth."""

    def __init__(self, joint):
        self.spine = {"pelvis": joint}


if __name__ == "__main__":
    sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[3]))
    args = [a for a in sys.argv[1:] if a != "--in-place-only"]
    main(args[0] if args else ".", in_place_only="--in-place-only" in sys.argv[1:])
