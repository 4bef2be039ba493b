"""The animation half of MKMquad (docs/method.md §4): transitions, time warps, blending, terrain.

::

    transition(a, speed_a, b, speed_b, fps)          -> Transition   (4.2: gait automata)
    stretch_phase(track, fps, start, end, new_frames) -> track       (4.3: no speed jump)
    blend(params, priorities, delta_p, eps)           -> parameters  (4.4: priorities, Φ)
    adapt_to_terrain(positions, morphology, contact, ground_height, fps) -> TerrainResult (4.6)

Everything works on normalized-motion quantities or decoded positions (``mkmquad.normalized``)
and is vectorized over frames and, with a leading axis, over animals.  See
``docs/animation.md``.
"""

from mkmquad.animation.blend import BODY_PARTS, blend, blend_motions, blend_weights, phi
from mkmquad.animation.terrain import TerrainResult, adapt_to_terrain, decode_on_terrain
from mkmquad.animation.timewarp import TimeWarp, resample_phase, smooth_ramp, stretch_motion, stretch_phase
from mkmquad.animation.transition import (Transition, automaton_from_gait, automaton_from_timing, from_report,
                                          transition)

__all__ = ["BODY_PARTS", "blend", "blend_motions", "blend_weights", "phi", "TerrainResult", "adapt_to_terrain",
           "decode_on_terrain", "TimeWarp", "resample_phase", "smooth_ramp", "stretch_motion", "stretch_phase",
           "Transition", "automaton_from_gait", "automaton_from_timing", "from_report", "transition"]
