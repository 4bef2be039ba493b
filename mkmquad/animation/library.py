"""Motion library of the runtime: S4D clips, their gait cycles, and their tables per morphology.

A :class:`MotionLibrary` holds the encoded clips (``mkmquad.normalized.NormalizedMotion``)
the herd plays.  For each **locomotion** clip it finds, with the library's own analyses:

* the gait and speed (:func:`mkmquad.analysis.gait.analyse` on the stored supports and the
  decoded pelvis);
* one **cycle**: a regular stride, LH touchdown to LH touchdown (frames ``[s, e]``; the
  runtime plays phase ``φ in [0, 1)`` at frame ``s + φ (e - s)``), with each foot's
  touchdown phase ``on`` and duty factor ``duty`` measured on it;
* the cycle's automaton, rebuilt exactly from that timing
  (:func:`~mkmquad.animation.transition.automaton_from_timing`), so the transition plans
  between two clips (:func:`~mkmquad.animation.transition.transition`) start and end on the
  clips' own cycles.

**Action** clips (layers: a head turn ...) are played once from their first frame.

For each morphology *template* (one per distinct morphology of the herd; animals scale it
uniformly), every clip is decoded once on the template (:func:`mkmquad.normalized.decode`:
analytic, on the source without constraints, on another animal with decode's footprint
and reach constraints) and tabulated in the clip's **local frame**: origin on the clip's
mean path on the ground (the pelvis's steady advance over the cycle), ``z`` along the
travel, ``y`` up, ``x`` left.  The runtime then only samples tables, blends and rebuilds
the legs analytically; no decode runs per frame.

Tables of one (template, clip) pair, ``n`` sampled frames:

* ``positions (n, J, 3)``: every joint, local frame, metres of the template;
* ``reach (n, 4, 3)``: extremity minus leg root (``LF RF LH RH``);
* ``sub (n, 4, 2)``: the sub-chain lengths ``|root distal|``, ``|distal extremity|``;
* ``normals (n, 4, 3, 3)``: unit normals of the leg planes (distal, mid, phalanx; the
  conventions of ``normalized.model.TRACKS``), local frame.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from mkmquad.core.geometry import fill_invalid, norm, plane_normal
from mkmquad.core.vocabulary import FEET, LEG_ROLES, UP
from mkmquad.errors import ValidationError
from mkmquad.normalized.model import role_key

#: the part each joint of a template belongs to: the keys of a scene's priorities and the
#: columns of the runtime's priority blending (docs/method.md 4.4), in array order.  Not the
#: track parts of a normalized motion (``normalized.model.BODY_PARTS``, no neck)
JOINT_PARTS = ("root", "spine", "neck", "head", "tail") + FEET
#: a clip plays at ``rate`` times its own cadence for speeds ``rate * natural speed``, rate in this range
RATE_RANGE = (0.5, 2.0)
#: plan timing: one steady cycle of the first gait before the ramp, two of the second after
#: it (the runtime plays the plan from the ramp to the start of the last cycle, where every
#: leg is back on the second clip's own cycle)
PLAN_BEFORE, PLAN_AFTER = 1, 2


@dataclass
class Clip:
    """One clip of the library.

    Attributes
    ----------
    name : str
        File stem.
    path : str
    nm : NormalizedMotion
    kind : str
        ``"locomotion"`` or ``"action"``.
    gait : str
        From the gait analysis (``"action"`` clips: their analysed gait too, unused).
    analysed_speed : float or None
        m/s on the source, from the analysis.
    cycle : (int, int)
        Frames ``(s, e)`` of the cycle (locomotion), ``(0, n - 1)`` for actions.
    period : float
        Seconds of the cycle (``(e - s) / fps``).
    speed : float
        m/s on the source over the cycle (stride length / period); 0 for actions.
    on, duty : ndarray (4,)
        Touchdown phase (after LH's) and duty factor per foot, on the cycle.
    automaton : GaitAutomaton or None
    """

    name: str
    path: str
    nm: object
    kind: str
    gait: str
    analysed_speed: float | None
    cycle: tuple
    period: float
    speed: float
    on: np.ndarray
    duty: np.ndarray
    automaton: object = None

    @property
    def fps(self) -> float:
        return float(self.nm.fps)

    def has_phalanx(self) -> tuple:
        return tuple(bool(x) for x in self.nm.morphology.has_phalanx)


@dataclass
class Tables:
    """Tabulated clip on one template (see the module docstring)."""

    positions: np.ndarray
    reach: np.ndarray
    sub: np.ndarray
    normals: np.ndarray
    speed: float          # m/s of the clip on the template at rate 1
    bone_lengths: np.ndarray  # (n, J) |joint - parent| (0 for the root)


@dataclass
class Template:
    """One morphology the herd's animals are uniform scalings of.

    Attributes
    ----------
    key : str
    morphology : Morphology
    index : dict
        Role key -> joint index.
    legs : ndarray of int (4, 5)
        Joint index of root mid distal phalanx extremity per leg; the phalanx column is -1
        where the leg has none.
    part : ndarray of int (J,)
        Index into ``JOINT_PARTS`` of every joint.
    front : ndarray of bool (J,)
        Joints that turn with the bust about the pelvis (terrain).
    levels : list of ndarray
        Joints by depth (root first): the order bones are chained in.
    tables : dict
        Clip name -> :class:`Tables`.
    """

    key: str
    morphology: object
    index: dict
    legs: np.ndarray
    part: np.ndarray
    front: np.ndarray
    levels: list
    tables: dict = field(default_factory=dict)

    @property
    def n_joints(self) -> int:
        return self.morphology.skeleton.n_joints

    @property
    def parents(self) -> np.ndarray:
        return np.asarray(self.morphology.skeleton.parents, dtype=np.int64)


# --------------------------------------------------------------------------- clips

def _cycle_timing(contact, s: int, e: int):
    """Touchdown phase (after LH's) and duty factor per foot over frames ``[s, e)``."""
    c = np.asarray(contact[s:e], dtype=bool)
    n = e - s
    duty = c.mean(axis=0)
    prev = np.roll(c, 1, axis=0)
    on = np.zeros(4)
    for i in range(4):
        td = np.flatnonzero(c[:, i] & ~prev[:, i])
        if td.size != 1 or not (0 < duty[i] < 1):
            raise ValidationError(f"cycle [{s}, {e}): foot {FEET[i]} touches down {td.size} times (expected once)")
        on[i] = td[0] / n
    return on - on[FEET.index("LH")], duty


def analyse_clip(nm, name: str, path: str, kind: str = "locomotion") -> Clip:
    """Gait, speed and cycle of an encoded clip (see the module docstring)."""
    from mkmquad.analysis.gait import analyse
    from mkmquad.animation.transition import automaton_from_timing
    from mkmquad.normalized.decode import decode

    pos, skel = decode(nm)
    pelvis = pos[:, skel.index(nm.morphology.roles["spine"]["pelvis"])]
    hips = [skel.index(nm.morphology.roles["legs"][f]["root"]) for f in ("LH", "RH")]
    hip_h = float(np.median(pos[:, hips, 1].mean(axis=1))) - float(nm.ground_height)
    report = analyse(nm.supports, pelvis, hip_h if hip_h > 0 else None)
    n = nm.n_frames
    if kind == "action":
        return Clip(name, path, nm, kind, report.gait, report.speed, (0, n - 1), (n - 1) / nm.fps, 0.0,
                    np.zeros(4), np.ones(4))
    regular = [s for s in report.strides if s.regular and s.end < n]
    if not regular:
        raise ValidationError(f"{path}: no regular stride (every foot touching down once) to loop: "
                              f"gait {report.gait}, {len(report.strides)} strides")
    mid = 0.5 * n
    st = min(regular, key=lambda x: abs(0.5 * (x.start + x.end) - mid))
    s, e = int(st.start), int(st.end)
    on, duty = _cycle_timing(nm.supports.contact, s, e)
    period = (e - s) / nm.fps
    d = pelvis[e] - pelvis[s]
    speed = float(np.hypot(d[0], d[2]) / period)
    gait = st.run_gait or report.gait
    aut = automaton_from_timing(duty, np.mod(on, 1.0), period, gait)
    return Clip(name, path, nm, kind, gait, report.speed, (s, e), period, speed, np.mod(on, 1.0), duty, aut)


# --------------------------------------------------------------------------- templates

def _subtree(parents, j) -> set:
    out, todo = set(), [j]
    while todo:
        k = todo.pop()
        out.add(k)
        todo.extend(int(c) for c in np.flatnonzero(parents == k))
    return out


def make_template(key: str, morph) -> Template:
    """Joint classification of a morphology (roles, parts, front, levels)."""
    skel = morph.skeleton
    parents = np.asarray(skel.parents, dtype=np.int64)
    J = skel.n_joints
    index = {k: skel.index(morph.joint_name(k)) for k in morph.role_keys()}
    legs = np.full((4, 5), -1, dtype=np.int64)
    for i, foot in enumerate(FEET):
        for r, role in enumerate(LEG_ROLES):
            k = role_key(foot, role)
            if k in index:
                legs[i, r] = index[k]
    pelvis, bust = index["spine/pelvis"], index["spine/bust"]
    neck, head = index.get("spine/neck", bust), index.get("spine/head", bust)
    part = np.full(J, JOINT_PARTS.index("root"), dtype=np.int64)
    front = np.zeros(J, dtype=bool)
    chain_bust = skel.chain(bust)
    first = chain_bust[chain_bust.index(pelvis) + 1] if pelvis in chain_bust and bust != pelvis else bust
    leg_sets = [(_subtree(parents, legs[i, 0]) - {int(legs[i, 0])}) for i in range(4)]
    for j in range(J):
        chain = skel.chain(j)
        if j == pelvis:
            continue
        if first in chain:
            front[j] = True
        leg = [i for i in range(4) if j in leg_sets[i]]
        if leg:
            part[j] = JOINT_PARTS.index(FEET[leg[0]])
        elif head in chain and j != neck:
            part[j] = JOINT_PARTS.index("head")
        elif neck in chain and neck != bust:
            part[j] = JOINT_PARTS.index("neck")
        elif bust in chain or (first in chain):
            part[j] = JOINT_PARTS.index("spine")
        elif j in (legs[2, 0], legs[3, 0]):
            part[j] = JOINT_PARTS.index("root")
        else:
            part[j] = JOINT_PARTS.index("tail")
    depth = np.zeros(J, dtype=np.int64)
    for j in range(J):
        depth[j] = len(skel.chain(j)) - 1
    levels = [np.flatnonzero(depth == d) for d in range(1, int(depth.max()) + 1)] if J else []
    return Template(key, morph, index, legs, part, front, levels)


def _local_frame(nm, pos, i_pelvis, cycle, kind):
    """Per frame: the path point (F, 3) on the ground and the clip's rotation (3, 3) (columns x y z)."""
    from mkmquad.core.rotations import matrix_from_quat

    pelvis = pos[:, i_pelvis]
    s, e = cycle
    F = pos.shape[0]
    d = pelvis[e] - pelvis[s]
    d[1] = 0.0
    if kind == "action" or np.hypot(d[0], d[2]) < 1e-6 * max(nm.morphology.leg_length, 1e-9):
        fwd = matrix_from_quat(nm.root_orientation)[:, :, 2].mean(axis=0)
        fwd[1] = 0.0
        path = pelvis.copy()
    else:
        fwd = d.copy()
        t = (np.arange(F) - s) / float(e - s)
        path = pelvis[s] + t[:, None] * d[None, :]
    fwd = fwd / max(np.linalg.norm(fwd), 1e-300)
    left = np.cross(UP, fwd)
    rot = np.stack([left, UP, fwd], axis=1)
    path = path.copy()
    path[:, 1] = nm.ground_height
    return path, rot


def tabulate(template: Template, clip: Clip) -> Tables:
    """Decode ``clip`` on ``template`` and tabulate it in the clip's local frame."""
    from mkmquad.normalized.decode import decode

    nm, morph = clip.nm, template.morphology
    src = nm.morphology
    same = (src.skeleton.names == morph.skeleton.names and np.array_equal(src.skeleton.parents, morph.skeleton.parents)
            and np.allclose(src.segment_lengths, morph.segment_lengths, equal_nan=True, rtol=1e-12, atol=0)
            and np.allclose(src.skeleton.offsets, morph.skeleton.offsets, rtol=1e-12, atol=1e-15))
    pos, skel = decode(nm) if same else decode(nm, morph)
    path, rot = _local_frame(nm, pos, template.index["spine/pelvis"], clip.cycle, clip.kind)
    s, e = clip.cycle
    local = (pos[s:e + 1] - path[s:e + 1, None, :]) @ rot
    L = template.legs
    R, M, W, E = (local[:, L[:, r]] for r in (0, 1, 2, 4))
    has_ph = L[:, 3] >= 0
    Ph = np.where(has_ph[None, :, None], local[:, np.maximum(L[:, 3], 0)], W)
    reach = E - R
    sub = np.stack([norm(W - R), norm(E - W)], axis=-1)
    lat = np.array([1.0, 0.0, 0.0])
    nw, ok_w = plane_normal(E - R, W - R)
    nw = fill_invalid(nw, ok_w, lat)
    nmid, ok_m = plane_normal(W - R, M - R)
    nmid = fill_invalid(nmid, ok_m, lat)
    nph, ok_p = plane_normal(E - W, Ph - W)
    nph = np.where(has_ph[None, :, None], fill_invalid(nph, ok_p | ~has_ph[None, :], lat), nw)
    normals = np.stack([nw, nmid, nph], axis=2)
    par = template.parents
    bones = local - local[:, np.maximum(par, 0)]
    bl = np.where(par[None, :] >= 0, norm(bones), 0.0)
    speed = 0.0
    if clip.kind == "locomotion":
        d = pos[e, template.index["spine/pelvis"]] - pos[s, template.index["spine/pelvis"]]
        speed = float(np.hypot(d[0], d[2]) / clip.period)
    return Tables(local, reach, sub, normals, float(speed), bl)


# --------------------------------------------------------------------------- plans

@dataclass
class Plan:
    """A transition A -> B tabulated for the runtime (times in seconds of plan time).

    Attributes
    ----------
    transition : Transition
        :func:`~mkmquad.animation.transition.transition` with one steady cycle before and
        two after.
    t_start, t_end : float
        The runtime plays ``[t_start, t_end)``: from the ramp (the end of the first cycle
        of A) to the start of the last cycle of B.
    ramp : (float, float)
        The speed ramp (start of the ramp, B's entry).
    bounds : ndarray (4, K)
        Per leg: start times of its support/swing intervals, then the end (+inf padded).
    stance : ndarray of bool (4, K)
        Kind of each interval.
    knots_a, phase_a, knots_b, phase_b : ndarray
        Plan time -> unwrapped cycle phase of A (and B) at the start of each phase of the
        plan taken from that gait; extrapolated at the gait's own rate.
    sync_a, sync_b : tuple of ndarray
        ``(knots, phases, w, rho)`` of :func:`~mkmquad.animation.timewarp.phase_segments`:
        the body phase of A (and B) while the two play together, through the same knots
        (synchronized by support phases) but stretched per phase at the clip's natural rate
        at every knot (no speed jump, §4.3).
    reach_knots, reach_factor : ndarray (M + 1,), (M,)
        Piecewise-constant factor ``m(tau) <= 1`` of the distance the body covers per plan
        second (``m x`` the plan's speed): the smallest, over the feet down at ``tau``, of
        ``natural stance length / plan stance length`` of their support interval.  The plan
        knows support states only; at its own speed a foot kept down across the break point
        would have to cover up to three times its clip's stance (beyond any leg's reach), so
        the runtime runs the plan's clock faster there and every support covers at most the
        longer of its two clips' own stances.
    """

    transition: object
    t_start: float
    t_end: float
    ramp: tuple
    bounds: np.ndarray
    stance: np.ndarray
    knots_a: np.ndarray
    phase_a: np.ndarray
    knots_b: np.ndarray
    phase_b: np.ndarray
    reach_knots: np.ndarray = None
    reach_factor: np.ndarray = None
    sync_a: tuple = None
    sync_b: tuple = None


def _reach_factor(plan_bounds, plan_stance, ramp, a, b):
    """``(knots, factor)`` of :attr:`Plan.reach_factor`."""
    from mkmquad.animation.timewarp import smooth_ramp

    def distance(t0, t1):
        tt = np.linspace(t0, t1, 257)
        S = smooth_ramp(np.clip((tt - ramp[0]) / (ramp[1] - ramp[0]), 0.0, 1.0), 0.0, 1.0, 0.0, 1.0)
        v = a.speed + (b.speed - a.speed) * S
        return float(np.sum(0.5 * (v[1:] + v[:-1]) * np.diff(tt)))

    cuts = np.unique(plan_bounds[np.isfinite(plan_bounds)])
    factor = np.ones(cuts.size - 1)
    mids = 0.5 * (cuts[1:] + cuts[:-1])
    for i in range(4):
        nat = max(a.speed * a.period * a.duty[i], b.speed * b.period * b.duty[i])
        bd = plan_bounds[i]
        for k in range(np.sum(np.isfinite(bd)) - 1):
            if not plan_stance[i, k]:
                continue
            d = distance(bd[k], bd[k + 1])
            f = min(1.0, nat / d) if d > 0 else 1.0
            inside = (mids >= bd[k]) & (mids < bd[k + 1])
            factor[inside] = np.minimum(factor[inside], f)
    return cuts, factor


def make_plan(a: Clip, b: Clip, fps: float = 1000.0) -> Plan:
    from mkmquad.animation.timewarp import phase_segments
    from mkmquad.animation.transition import plan as plan_phases, transition

    tr = transition(a.automaton, a.speed, b.automaton, b.speed, fps, cycles_before=PLAN_BEFORE, ramp_cycles=1,
                    cycles_after=PLAN_AFTER)
    direction = tr.direction
    ph = plan_phases(a.automaton, b.automaton, direction, cycles_before=PLAN_BEFORE, ramp_cycles=1,
                     cycles_after=PLAN_AFTER)["phases"]
    starts = np.concatenate([[0.0], np.cumsum(tr.durations)])
    total = starts[-1]
    states = np.asarray(tr.states, dtype=np.int64)
    bits = np.array([1, 2, 4, 8])
    down = (states[:, None] & bits[None, :]) > 0           # (K, 4)
    Kmax = len(states) + 1
    bounds = np.full((4, Kmax), np.inf)
    stance = np.zeros((4, Kmax), dtype=bool)
    for i in range(4):
        change = np.flatnonzero(np.diff(down[:, i].astype(np.int8)) != 0) + 1
        t = np.concatenate([[starts[0]], starts[change], [total]])
        bounds[i, :t.size] = t
        kinds = np.concatenate([[down[0, i]], down[change, i]])
        stance[i, :kinds.size] = kinds
    # cycle phase maps
    def knots(which, aut):
        cum = np.concatenate([[0.0], np.cumsum(aut.durations)]) / aut.period
        ks, ps = [], []
        cyc = 0
        last = None
        for k, (_, _, _, src) in enumerate(ph):
            if src[0] != which:
                continue
            pos = src[1]
            if last is not None and pos <= last:
                cyc += 1
            last = pos
            ks.append(starts[k])
            ps.append(cyc + cum[pos])
            end_k = starts[k + 1]
            ks.append(end_k)
            ps.append(cyc + cum[pos + 1])
        return np.array(ks), np.array(ps)
    ka, pa = knots("a", a.automaton)
    kb, pb = knots("b", b.automaton)
    parts = list(tr.parts)
    t_start = float(starts[parts.index("ramp")])
    t_ramp_end = float(starts[parts.index("after")])
    nb = len(b.automaton.cycle)
    t_end = float(starts[len(ph) - nb])
    rk, rf = _reach_factor(bounds, stance, (t_start, t_ramp_end), a, b)
    return Plan(tr, t_start, t_end, (t_start, t_ramp_end), bounds, stance, ka, pa, kb, pb, rk, rf,
                phase_segments(ka, pa, 1.0 / a.period), phase_segments(kb, pb, 1.0 / b.period))


# --------------------------------------------------------------------------- library

class MotionLibrary:
    """Clips, templates and transition plans (see the module docstring).

    Parameters
    ----------
    locomotion : list of (name, path, NormalizedMotion)
    actions : list of (name, path, NormalizedMotion)
    """

    def __init__(self, locomotion, actions=()):
        self.clips = [analyse_clip(nm, n, p, "locomotion") for n, p, nm in locomotion]
        if not self.clips:
            raise ValidationError("library: expected at least one locomotion clip")
        self.actions = [analyse_clip(nm, n, p, "action") for n, p, nm in actions]
        self.templates: list = []
        self.plans: dict = {}
        for i, a in enumerate(self.clips):
            for j, b in enumerate(self.clips):
                if i != j:
                    self.plans[(i, j)] = make_plan(a, b)

    @classmethod
    def from_files(cls, paths, actions=()):
        from mkmquad.normalized import s4d
        loco = [(os.path.splitext(os.path.basename(p))[0], str(p), s4d.read(p)) for p in paths]
        acts = [(os.path.splitext(os.path.basename(p))[0], str(p), s4d.read(p)) for p in actions]
        return cls(loco, acts)

    def clip_names(self) -> list:
        return [c.name for c in self.clips]

    def action_index(self, name: str) -> int:
        return [c.name for c in self.actions].index(name)

    def add_template(self, key: str, morph) -> int:
        """Tabulate every clip on ``morph``; returns the template's index (reused by key)."""
        for k, t in enumerate(self.templates):
            if t.key == key:
                return k
        t = make_template(key, morph)
        for c in self.clips + self.actions:
            t.tables[c.name] = tabulate(t, c)
        self.templates.append(t)
        return len(self.templates) - 1

    def natural_speeds(self, template: int) -> np.ndarray:
        """m/s of each locomotion clip on a template at rate 1, ``(C,)``."""
        t = self.templates[template]
        return np.array([t.tables[c.name].speed for c in self.clips])

    def coverage(self, template: int, scale: float = 1.0):
        """Speed intervals ``[(lo, hi)]`` (m/s) the clips cover on a template scaled by ``scale``."""
        v = self.natural_speeds(template) * scale
        return [(float(x * RATE_RANGE[0]), float(x * RATE_RANGE[1])) for x in v]
