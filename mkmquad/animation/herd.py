"""A herd of animals in struct-of-arrays form, and its per-frame ``step`` (docs/method.md 4).

::

    lib = MotionLibrary.from_files(["walk.s4d", "trot.s4d", "gallop.s4d"])
    herd = Herd(lib, [AnimalSpec("rex", "dog", morphology, scale=1.0, speed=[(0, 0.8), (4, 4.5)])],
                ground=SlopeGround(10))
    pos = herd.step(0.0)          # (A, J, 3) world joint positions at t = 0
    pos = herd.step(1 / 60)       # ... and each next frame

Every array of the state has the animals on its first axis (``A``); animals sharing a
morphology template are contiguous (``Herd.groups``).  ``step`` is one compiled call for
every animal's clocks (:func:`mkmquad.animation.kernels.advance`) and one per group for the
pose (:func:`mkmquad.animation.kernels.pose_group`), each a compiled loop over the animals;
Python loops only over the groups.  This module builds the state and the tables the
kernels read.  The pipeline of one step (docs/animation.md, "Runtime"):

1. speed command (piecewise-linear keys) -> the root's speed ``v`` (bounded acceleration);
2. gait selection by speed with hysteresis; a change of clip is armed and starts at the
   next cycle start as a transition (the clips' :class:`~mkmquad.animation.library.Plan`);
3. clocks: a steady clip advances its phase at ``v / natural speed``; a transition advances
   its plan time at ``v / plan speed`` while ``v`` follows the plan's C1 ramp; the heading
   follows its keys and the root's path the heading;
4. posture: the body sampled from the clip tables (two clips blended A -> B in bone space
   during a transition, bone lengths kept, each clip's phase synchronized with the plan's
   support phases by :func:`~mkmquad.animation.timewarp.phase_segments`), each leg sampled
   at its own phase (in a transition: its stance/swing time-warped onto the source clips'
   own stance/swing);
5. layers blended by priority per body part (Φ, :func:`~mkmquad.animation.blend.blend_weights`);
6. world placement (position, heading, scale);
7. terrain: footprints dropped on the ground at touchdown and held, swing feet blended
   between footprints and never below the ground; ``hRoot = min(h3, h4, h6)`` lowers the
   whole body, ``hBust = min(h1, h2, h5)`` turns the front about the pelvis;
8. legs rebuilt analytically (decode's ``fit_triangle`` and sphere/sphere/plane solver).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mkmquad.animation import kernels
from mkmquad.animation.blend import blend_weights
from mkmquad.animation.ground import FlatGround
from mkmquad.animation.library import JOINT_PARTS, RATE_RANGE, MotionLibrary
from mkmquad.errors import ValidationError

#: log-speed margin before the gait selection leaves the current clip for a better one
HYSTERESIS = float(np.log(1.25))
#: m/s² per metre of leg length: bound of the root's acceleration outside transitions
ACCELERATION = 2.0
#: default priority of the locomotion on every part (docs/cli.md: 2.0)
LOCOMOTION_PRIORITY = 2.0


@dataclass
class LayerSpec:
    """An action blended over the locomotion.

    Attributes
    ----------
    clip : str
        Name of an action clip of the library.
    start : float
        Seconds.
    end : float or None
        Seconds; default: ``start`` + the clip's duration (its last frame is held).
    priority : dict
        Part (``JOINT_PARTS``) -> a number or ``[(time, value), ...]`` keys (linear between).
    """

    clip: str
    start: float = 0.0
    end: float | None = None
    priority: dict = field(default_factory=dict)


@dataclass
class AnimalSpec:
    """One animal of a herd (see :class:`Herd`).

    Attributes
    ----------
    name : str
    template : str
        Key of its morphology template (animals with the same key share one).
    morphology : Morphology
    scale : float
    position : (float, float)
        ``x, z`` at t = 0.
    heading : float or list of (time, degrees)
        Degrees about +Y, 0 = +Z: constant, or piecewise-linear keys (the animal turns).
    speed : list of (time, m/s)
    layers : list of LayerSpec
    priority : dict
        Locomotion priority per part (default 2.0 on every part).
    phase : float
        Initial cycle phase in [0, 1).
    """

    name: str
    template: str
    morphology: object
    scale: float = 1.0
    position: tuple = (0.0, 0.0)
    heading: float = 0.0
    speed: list = field(default_factory=lambda: [(0.0, 1.0)])
    layers: list = field(default_factory=list)
    priority: dict = field(default_factory=dict)
    phase: float = 0.0


def _clamp(x, lo, hi):
    """``np.clip`` without its wrapper's overhead (it dominates on a few animals)."""
    return np.minimum(np.maximum(x, lo), hi)


def _pick(table, idx):
    """``table[..., idx]`` along the last axis, ``idx`` with the leading shape of ``table``."""
    # one flat gather: np.indices and a tuple index cost more than the lookup on few animals
    K = table.shape[-1]
    return table.reshape(-1)[np.arange(0, idx.size * K, K).reshape(idx.shape) + idx]


def _keys_table(keys_list, width: int | None = None):
    """Padded ``(N, K)`` times and values of piecewise-linear keys (constant outside)."""
    K = max(2, width or 0, max(len(k) for k in keys_list))
    times = np.zeros((len(keys_list), K))
    vals = np.zeros((len(keys_list), K))
    for n, keys in enumerate(keys_list):
        t = [float(a) for a, _ in keys]
        v = [float(b) for _, b in keys]
        while len(t) < K:
            t.append(t[-1] + 1e9)
            v.append(v[-1])
        times[n], vals[n] = t, v
    return times, vals


def _heading_keys(heading):
    """``[(time, radians)]`` keys of a heading: degrees, constant or ``[(time, degrees), ...]``."""
    if np.isscalar(heading):
        return [(0.0, float(np.radians(float(heading))))]
    return [(float(t), float(np.radians(float(d)))) for t, d in heading]


def _eval_keys(times, vals, t):
    """Piecewise-linear values at time ``t`` (scalar or broadcast), constant outside the keys."""
    t = np.asarray(t, dtype=np.float64)
    t = np.broadcast_to(t, times.shape[:-1])
    idx = _clamp(np.sum(times <= t[..., None], axis=-1) - 1, 0, times.shape[-1] - 2)
    t0, t1 = _pick(times, idx), _pick(times, idx + 1)
    v0, v1 = _pick(vals, idx), _pick(vals, idx + 1)
    u = _clamp((t - t0) / np.where(t1 > t0, t1 - t0, 1.0), 0.0, 1.0)
    return v0 + (v1 - v0) * u


class _Group:
    """Animals of one template: a contiguous slice and the template's stacked tables."""

    def __init__(self, lib: MotionLibrary, t: int, sl: slice):
        self.t, self.sl = t, sl
        tpl = lib.templates[t]
        self.tpl = tpl
        names = [c.name for c in lib.clips] + [c.name for c in lib.actions]
        tabs = [tpl.tables[n] for n in names]
        self.count = np.array([tb.positions.shape[0] for tb in tabs])
        self.base = np.concatenate([[0], np.cumsum(self.count)[:-1]])
        # float32 where precision allows: the body's table (sampled for every animal every
        # frame; 0.1 µm at 1 m); legs are rebuilt in float64 (lengths exact to 1e-15)
        self.positions = np.concatenate([tb.positions for tb in tabs]).astype(np.float32)
        self.reach = np.concatenate([tb.reach for tb in tabs])
        self.sub = np.concatenate([tb.sub for tb in tabs])
        self.normals = np.concatenate([tb.normals for tb in tabs])
        self.legtab = np.concatenate([self.reach, self.sub, self.normals.reshape(self.normals.shape[:2] + (9,))], -1)
        self.bone_lengths = np.concatenate([tb.bone_lengths for tb in tabs]).astype(np.float32)
        self.n_loco = len(lib.clips)
        m = tpl.morphology
        seg = m.segment_lengths
        has_ph = np.isfinite(seg[:, 3])
        l4 = np.where(has_ph, seg[:, 3], 0.0)
        self.seg = np.stack([seg[:, 0], seg[:, 1], seg[:, 2], l4], axis=-1)   # (4, 4)
        self.has_ph = has_ph
        self.bounds = np.stack([np.abs(seg[:, 0] - seg[:, 1]), seg[:, 0] + seg[:, 1],
                                np.abs(seg[:, 2] - l4), seg[:, 2] + l4], axis=-1)
        self.totals = np.nansum(seg, axis=1)
        self.legs = tpl.legs
        self.parents = tpl.parents
        self.order = np.concatenate(tpl.levels) if tpl.levels else np.zeros(0, np.int64)
        self.all_joints = np.concatenate([np.flatnonzero(tpl.parents < 0), self.order]).astype(np.int64)
        self.depth = np.zeros(tpl.parents.size, dtype=np.int64)
        for d, lvl in enumerate(tpl.levels):
            self.depth[lvl] = d + 1
        self.i_pelvis = tpl.index["spine/pelvis"]
        self.i_bust = tpl.index["spine/bust"]
        self.front = np.flatnonzero(tpl.front)
        self.part = np.asarray(tpl.part, dtype=np.int64)
        frames = np.array([c.cycle[1] - c.cycle[0] for c in lib.clips], dtype=np.float64)
        # bit p: body part p on the joint's path from the root (a layer on p moves the joint)
        closure = np.zeros(tpl.parents.size, dtype=np.int64)
        for j in self.all_joints:
            par = self.parents[j]
            own = (1 << int(self.part[j])) if self.part[j] < kernels.FIRST_LEG_PART else 0
            closure[j] = own | (closure[par] if par >= 0 else 0)
        self.kernel_tables = (self.positions, self.bone_lengths, self.legtab, self.count.astype(np.int64),
                              self.base.astype(np.int64), frames, self.parents, self.all_joints, self.part, closure)
        self.kernel_skeleton = (self.legs, self.seg, self.bounds, self.totals, self.has_ph, int(self.i_pelvis),
                                int(self.i_bust), self.front.astype(np.int64))


class Herd:
    """The animals' state (struct of arrays) and the runtime's :meth:`step`.

    Attributes (``A`` animals, ``J`` the largest joint count)
    ----------
    names : list of str
        In state order (animals grouped by template).
    scale, heading : ndarray (A,)
    position : ndarray (A, 2)
        ``x, z`` of the root's path.
    speed : ndarray (A,)
        m/s along the heading.
    clip, pending, target : ndarray of int (A,)
        Current locomotion clip, the clip the gait selection asks for (-1: none), the
        clip of a running transition.
    phase : ndarray (A,)
        Cycle phase of the current clip in [0, 1).
    in_transition : ndarray of bool (A,)
    tau : ndarray (A,)
        Plan time of a running transition (s).
    contact : ndarray of bool (A, 4)
        Support of each foot at the last step.
    footprint : ndarray (A, 4, 3)
        Held footprint of each supporting foot.
    target : ndarray (A, 4, 3)
        Extremity targets of the last step (after terrain).
    weights : ndarray (A, 1 + L, P)
        Φ blend weights of the last step: locomotion then each layer, per part ``JOINT_PARTS``.
    body_phase : ndarray (A, 2)
        Cycle phase the body was sampled at in the current clip and (in a transition) the
        target clip, NaN outside transitions.
    time : float
    key_cursor, cost_cmd, cost_tab, cost_key, trig_heading, heading_trig : ndarray
        What :func:`~mkmquad.animation.kernels.advance` keeps between frames: the speed and
        heading key cursors ``(A, 2)``, the clips' costs and selection keys ``(A, C)`` for
        the command ``cost_cmd (A,)``, the heading's ``sin, cos (A, 2)`` for ``trig_heading (A,)``.
    """

    def __init__(self, lib: MotionLibrary, specs, ground=None, *, delta_p: float = 1.0, eps: float = 0.01):
        self.lib = lib
        self.ground = ground if ground is not None else FlatGround(0.0)
        self.delta_p, self.eps = float(delta_p), float(eps)
        keys = []
        for s in specs:
            if s.template not in keys:
                keys.append(s.template)
        specs = sorted(specs, key=lambda s: keys.index(s.template))
        self.specs = specs
        self.names = [s.name for s in specs]
        A = len(specs)
        if A == 0:
            raise ValidationError("herd: expected at least one animal")
        tidx = np.array([lib.add_template(s.template, s.morphology) for s in specs])
        self.groups = []
        for t in dict.fromkeys(tidx.tolist()):
            idx = np.flatnonzero(tidx == t)
            self.groups.append(_Group(lib, t, slice(int(idx[0]), int(idx[-1]) + 1)))
        self.template = tidx
        self.J = max(lib.templates[t].n_joints for t in set(tidx.tolist()))
        self.scale = np.array([float(s.scale) for s in specs])
        if not np.all(np.isfinite(self.scale) & (self.scale > 0)):
            raise ValidationError("herd: scale must be positive")
        self.head_times, self.head_vals = _keys_table([_heading_keys(s.heading) for s in specs])
        self.heading = _eval_keys(self.head_times, self.head_vals, 0.0)
        self.position = np.array([[float(s.position[0]), float(s.position[1])] for s in specs])
        self.cmd_times, self.cmd_vals = _keys_table([s.speed for s in specs])
        # natural speeds (A, C) and clip timing tables
        self.natural = np.stack([lib.natural_speeds(t) for t in tidx]) * self.scale[:, None]
        self.period = np.array([c.period for c in lib.clips])
        self.on = np.stack([c.on for c in lib.clips])          # (C, 4)
        self.duty = np.stack([c.duty for c in lib.clips])
        self.frames = np.array([c.cycle[1] - c.cycle[0] for c in lib.clips], dtype=np.float64)
        self._init_plans(lib)
        self._init_layers(lib, specs)
        self.leg_length = np.array([lib.templates[t].morphology.leg_length for t in tidx]) * self.scale
        self.l_parts = np.flatnonzero(self.l_valid.any(axis=(0, 1))) if self.n_layers else np.zeros(0, np.int64)
        self.loco_priority = np.array([[float(s.priority.get(p, LOCOMOTION_PRIORITY)) for p in JOINT_PARTS] for s in specs])
        self.act_fps = np.array([float(a.fps) for a in lib.actions], dtype=np.float64)
        self._ground = kernels.ground_params(self.ground)
        self._kernels = kernels
        self.log_eps = float(np.log(self.eps))
        self._plan_tables = (self.p_bounds, self.p_stance, self.p_t0, self.p_t1, self.sync_k, self.sync_p,
                             self.sync_w, self.sync_r, self.sync_n)
        self._init_state(specs)
        self._warm()

    def _init_plans(self, lib):
        """The library's plans padded into arrays (``p_*``, ``sync_*``) for per-animal lookups
        (a library of one clip has none: zero-length arrays)."""
        C = len(lib.clips)
        pairs = sorted(lib.plans)
        self.pair_index = np.full((C, C), -1, dtype=np.int64)
        for p, key in enumerate(pairs):
            self.pair_index[key] = p
        plans = [lib.plans[k] for k in pairs]
        P = len(plans)
        Kb = max([p.bounds.shape[1] for p in plans] + [2])
        Km = max([p.reach_knots.size for p in plans] + [1])
        Ks = max([max(p.sync_a[0].size, p.sync_b[0].size) for p in plans] + [1])
        self.p_bounds = np.full((P, 4, Kb), np.inf)
        self.p_stance = np.zeros((P, 4, Kb), dtype=bool)
        self.p_mk = np.full((P, Km), np.inf)
        self.p_mf = np.ones((P, Km))
        # the body phase maps of A and B while they play together (timewarp.phase_segments)
        self.sync_k = np.full((P, 2, Ks), np.inf)
        self.sync_p = np.zeros((P, 2, Ks))
        self.sync_w = np.zeros((P, 2, Ks))
        self.sync_r = np.ones((P, 2, Ks))
        self.sync_n = np.zeros((P, 2), dtype=np.int64)
        for p, pl in enumerate(plans):
            self.p_bounds[p, :, :pl.bounds.shape[1]] = pl.bounds
            self.p_stance[p, :, :pl.stance.shape[1]] = pl.stance
            self.p_mk[p, :pl.reach_knots.size] = pl.reach_knots
            self.p_mf[p, :pl.reach_factor.size] = pl.reach_factor
            for s, (k, ph, w, r) in enumerate((pl.sync_a, pl.sync_b)):
                self.sync_k[p, s, :k.size], self.sync_p[p, s, :k.size] = k, ph
                self.sync_w[p, s, :w.size], self.sync_r[p, s, :r.size] = w, r
                self.sync_n[p, s] = k.size
        self.p_t0 = np.array([p.t_start for p in plans], dtype=np.float64)
        self.p_t1 = np.array([p.t_end for p in plans], dtype=np.float64)
        self.p_r0 = np.array([p.ramp[0] for p in plans], dtype=np.float64)
        self.p_r1 = np.array([p.ramp[1] for p in plans], dtype=np.float64)

    def _init_layers(self, lib, specs):
        """Layer slots (one per layer position of the specs): actions, windows, priority keys."""
        A = len(specs)
        L = max(len(s.layers) for s in specs)
        self.n_layers = L
        self.l_action = np.full((A, L), -1, dtype=np.int64)
        self.l_start = np.zeros((A, L))
        self.l_end = np.zeros((A, L))
        self.l_valid = np.zeros((A, L, len(JOINT_PARTS)), dtype=bool)
        prio_keys = []
        for a, s in enumerate(specs):
            for l in range(L):
                row = []
                if l < len(s.layers):
                    ly = s.layers[l]
                    ai = lib.action_index(ly.clip)
                    self.l_action[a, l] = ai
                    self.l_start[a, l] = ly.start
                    dur = lib.actions[ai].period
                    self.l_end[a, l] = ly.end if ly.end is not None else ly.start + dur
                for p, part in enumerate(JOINT_PARTS):
                    keys_p = [(0.0, 0.0)]
                    if l < len(s.layers) and part in s.layers[l].priority:
                        v = s.layers[l].priority[part]
                        keys_p = [(0.0, float(v))] if np.isscalar(v) else [(float(x), float(y)) for x, y in v]
                        self.l_valid[a, l, p] = True
                    row.append(keys_p)
                prio_keys.append(row)
        self.l_ptimes_p = np.zeros((A, L, 0, 2))
        self.l_pvals_p = np.zeros((A, L, 0, 2))
        if L:
            K = max(len(k) for row in prio_keys for k in row)
            flat = [k for row in prio_keys for k in row]
            pt, pv = _keys_table(flat, K)
            self.l_ptimes = pt.reshape(A, L, len(JOINT_PARTS), -1)
            self.l_pvals = pv.reshape(A, L, len(JOINT_PARTS), -1)
            parts = np.flatnonzero(self.l_valid.any(axis=(0, 1)))
            self.l_ptimes_p = np.ascontiguousarray(self.l_ptimes[:, :, parts])
            self.l_pvals_p = np.ascontiguousarray(self.l_pvals[:, :, parts])

    def _init_state(self, specs):
        """The animals' state at t = 0 (clip chosen by the speed command, no transition)."""
        A, L = len(specs), self.n_layers
        self.time = 0.0
        v0 = _eval_keys(self.cmd_times, self.cmd_vals, 0.0)
        self.speed = v0.copy()
        self.clip = self._desired(v0)
        self.pending = np.full(A, -1, dtype=np.int64)
        self.target_clip = np.full(A, -1, dtype=np.int64)
        self.pair = np.full(A, -1, dtype=np.int64)
        self.phase = np.mod([float(s.phase) for s in specs], 1.0)
        self.in_transition = np.zeros(A, dtype=bool)
        self.tau = np.zeros(A)
        self.rho = np.zeros(A)
        self.v0 = np.zeros(A)
        self.v1 = np.zeros(A)
        self.contact = np.zeros((A, 4), dtype=bool)
        self.footprint = np.zeros((A, 4, 3))
        self.lift_xz = np.zeros((A, 4, 2))
        self.lift_y = np.zeros((A, 4))
        self.target = np.zeros((A, 4, 3))
        self.clearance = np.zeros((A, 4))
        self.weights = np.zeros((A, 1 + L, len(JOINT_PARTS)))
        self.lowering = np.zeros((A, 2))
        self.unreachable = np.zeros((A, 4), dtype=bool)
        self.started = False
        self.positions = np.full((A, self.J, 3), np.nan)
        self.body_phase = np.zeros((A, 2))
        # kernels.advance's memo: key cursors, the clip costs of the last command, the
        # heading's sine and cosine (NaN: not computed yet)
        C = self.natural.shape[1]
        self.key_cursor = np.zeros((A, 2), dtype=np.int64)
        self.cost_cmd = np.full(A, np.nan)
        self.cost_tab = np.zeros((A, C))
        self.cost_key = np.zeros((A, C))
        self.trig_heading = np.full(A, np.nan)
        self.heading_trig = np.zeros((A, 2))
        self._memo = (self.key_cursor, self.cost_cmd, self.cost_tab, self.cost_key, self.trig_heading,
                      self.heading_trig)


    # ------------------------------------------------------------------ selection
    def _cost(self, v):
        """``|log(v / natural)|`` per clip ``(A, C)``; inf where the clip cannot cover ``v``."""
        with np.errstate(divide="ignore", invalid="ignore"):
            r = v[:, None] / self.natural
            c = np.abs(np.log(r))
        ok = (r >= RATE_RANGE[0] * (1 - 1e-9)) & (r <= RATE_RANGE[1] * (1 + 1e-9))
        return np.where(ok, c, np.inf), c

    def _desired(self, v):
        cost, raw = self._cost(v)
        best = np.argmin(np.where(np.isfinite(cost), cost, 1e300 + raw), axis=1)
        return best

    def covers(self, v) -> np.ndarray:
        """``(A,)`` bool: some clip covers speed ``v`` (per animal)."""
        cost, _ = self._cost(np.broadcast_to(np.asarray(v, dtype=np.float64), self.scale.shape))
        return np.isfinite(cost).any(axis=1)

    # ------------------------------------------------------------------ step
    def step(self, dt: float) -> np.ndarray:
        """Advance the herd by ``dt`` seconds and pose it.

        Parameters
        ----------
        dt : float
            Seconds (>= 0); ``step(0.0)`` poses the herd at its current time.

        Returns
        -------
        ndarray, shape (A, J, 3)
            World joint positions (metres, Y up), animals in :attr:`names` order, joints
            in each animal's skeleton order (NaN past its joint count).
        """
        dt = float(dt)
        if not (np.isfinite(dt) and dt >= 0):
            raise ValidationError(f"dt: expected seconds >= 0, got {dt!r}")
        if dt > 0:
            self.time += dt
        self._advance(dt)
        for g in self.groups:
            self._pose_group(g)
        self.started = True
        return self.positions

    def _advance(self, dt):
        """Steps 1-3 (speed, gait selection, clocks, transitions, heading, path) for every
        animal: :func:`mkmquad.animation.kernels.advance`, in place on the state arrays."""
        self._kernels.advance(*self._advance_args(dt))

    def _pose_group(self, g: _Group):
        """Pose one template's animals (steps 4-8):
        :func:`mkmquad.animation.kernels.pose_group`, one compiled loop over them."""
        self._kernels.pose_group(*self._pose_args(g))

    def _advance_args(self, dt):
        return (float(dt), self.time, self.cmd_times, self.cmd_vals, self.natural, self.period, self.leg_length,
                RATE_RANGE[0], RATE_RANGE[1], HYSTERESIS, ACCELERATION,
                self.pair_index, self.p_t0, self.p_t1, self.p_r0, self.p_r1, self.p_mk, self.p_mf,
                self.in_transition, self.clip, self.pending, self.target_clip, self.pair, self.phase, self.speed,
                self.tau, self.rho, self.v0, self.v1, self.position, self.head_times, self.head_vals, self.heading,
                self._memo)

    def _pose_args(self, g: _Group):
        sl = g.sl
        J = g.parents.size
        return (g.kernel_tables, g.kernel_skeleton,
                (self.clip[sl], self.phase[sl], self.in_transition[sl], self.target_clip[sl], self.pair[sl],
                 self.tau[sl], self.on, self.duty, self.period),
                self._plan_tables,
                (self.loco_priority[sl], self.l_parts, self.l_action[sl], self.l_start[sl], self.l_end[sl],
                 self.l_valid[sl], self.l_ptimes_p[sl], self.l_pvals_p[sl], self.delta_p, self.log_eps,
                 self.act_fps, g.n_loco, self.time),
                (self.scale[sl], self.heading_trig[sl], self.position[sl]),
                self._ground + (self.started, self.contact[sl], self.footprint[sl], self.lift_xz[sl],
                                self.lift_y[sl], self.clearance[sl]),
                (self.positions[sl, :J], self.target[sl], self.lowering[sl], self.unreachable[sl],
                 self.weights[sl], self.body_phase[sl]))

    def _warm(self):
        """Load the kernels for this herd's argument types (numba's cache; compiled on the
        first run on a machine) without running them, so that the first ``step`` costs what
        the others do."""
        import numba

        self._kernels.advance.compile(tuple(numba.typeof(a) for a in self._advance_args(0.0)))
        for g in self.groups:
            self._kernels.pose_group.compile(tuple(numba.typeof(a) for a in self._pose_args(g)))

    # ------------------------------------------------------------------ export
    def local_rotations(self, positions=None) -> np.ndarray:
        """Local joint rotations ``(A, J, 4)`` (x, y, z, w) that carry each animal's rest
        skeleton onto ``positions`` (default: the last step's), vectorized over the animals
        of each template (:func:`mkmquad.core.kinematics.local_rotations_from_positions`)."""
        from mkmquad.core.kinematics import local_rotations_from_positions
        from mkmquad.core.rotations import quat_from_matrix

        pos = self.positions if positions is None else np.asarray(positions, dtype=np.float64)
        out = np.full(pos.shape[:2] + (4,), np.nan)
        for g in self.groups:
            skel = g.tpl.morphology.skeleton
            J = skel.n_joints
            rot = local_rotations_from_positions(skel.parents, skel.offsets, pos[g.sl, :J])
            out[g.sl, :J] = quat_from_matrix(rot)
        return out

    def skeleton(self, a: int):
        """The skeleton of animal ``a`` (its template's, scaled)."""
        m = self.lib.templates[self.template[a]].morphology
        return m.scaled(self.scale[a]).skeleton
