"""Gait analysis on support phases built from textbook footfall timings.

The timings below are written from the gait literature (Hildebrand 1965, 1977 gait
diagrams; Howell 1944), independent of the code under test: for each gait, the touchdown
phase of each foot relative to the left hind foot (fractions of the stride) and a duty
factor per foot.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from mkmquad.analysis import gait as G
from mkmquad.core import automaton, vocabulary
from mkmquad.core.contact import SupportPhases

FEET = ("LF", "RF", "LH", "RH")

#: gait -> (touchdown phase {foot}, duty factor {foot} or one value)
TEXTBOOK = {
    # lateral-sequence singlefoot walk: LH, LF, RH, RF a quarter stride apart (horse walk)
    "walk": ({"LH": 0.0, "LF": 0.25, "RH": 0.5, "RF": 0.75}, 0.65),
    # slow walk of a large animal: more than 3/4 of the stride on each foot
    "walk_slow": ({"LH": 0.0, "LF": 0.20, "RH": 0.5, "RF": 0.70}, 0.80),
    # diagonal-sequence walk (primates): fore foot of the opposite side follows the hind
    "walk_diagonal": ({"LH": 0.0, "RF": 0.25, "RH": 0.5, "LF": 0.75}, 0.70),
    # amble / running walk: singlefoot timing, duty factor under one half
    "amble": ({"LH": 0.0, "LF": 0.25, "RH": 0.5, "RF": 0.75}, 0.40),
    # trot: diagonal couplets, running (suspension) and walking variants
    "trot": ({"LH": 0.0, "RF": 0.0, "RH": 0.5, "LF": 0.5}, 0.40),
    "trot_walking": ({"LH": 0.0, "RF": 0.02, "RH": 0.5, "LF": 0.52}, 0.60),
    # pace: lateral couplets
    "pace": ({"LH": 0.0, "LF": 0.03, "RH": 0.5, "RF": 0.53}, 0.45),
    # canter, right lead: LH, then RH with LF (the diagonal), then RF
    "canter": ({"LH": 0.0, "RH": 0.22, "LF": 0.22, "RF": 0.42}, {"LH": 0.4, "RH": 0.4, "LF": 0.4, "RF": 0.35}),
    # transverse gallop (horse), right lead: LH RH LF RF
    "transverse_gallop": ({"LH": 0.0, "RH": 0.10, "LF": 0.32, "RF": 0.44}, 0.30),
    # rotary gallop (dog, cheetah), RH lead hind, LF lead fore: LH RH RF LF
    "rotary_gallop": ({"LH": 0.0, "RH": 0.12, "RF": 0.40, "LF": 0.52}, 0.25),
    # half-bound (rabbit): hind feet together, fore feet apart
    "half_bound": ({"LH": 0.0, "RH": 0.0, "LF": 0.45, "RF": 0.62}, 0.30),
    # bound: hind pair together, fore pair together, half a stride apart
    "bound": ({"LH": 0.0, "RH": 0.0, "LF": 0.5, "RF": 0.5}, 0.30),
    # pronk (springbok): all four together
    "pronk": ({"LH": 0.0, "RH": 0.0, "LF": 0.0, "RF": 0.0}, 0.30),
}


def cyclic_contact(phase, duty, stride=40, n_strides=6, lead_in=7, jitter=0, seed=0):
    """Contact (F, 4) of a steady gait: foot f down while ((t - lead_in)/stride - phase) mod 1 < duty."""
    if not isinstance(duty, dict):
        duty = dict.fromkeys(FEET, duty)
    n = lead_in + stride * n_strides + 5
    t = np.arange(n)
    rng = np.random.default_rng(seed)
    cols = []
    for f in FEET:
        x = np.mod((t - lead_in) / stride - phase[f], 1.0)
        col = x < duty[f] - 1e-9
        if jitter:
            # move every touchdown and lift-off by up to `jitter` frames
            edges = np.flatnonzero(np.diff(col.astype(int))) + 1
            for e in edges:
                s = int(rng.integers(-jitter, jitter + 1))
                lo, hi = sorted((e, e + s))
                col[max(lo, 0):max(hi, 0)] = col[e - 1] if s > 0 else col[e]
        cols.append(col)
    return np.stack(cols, axis=1)


def supports(contact, fps=100.0):
    return SupportPhases(contact, fps)


@pytest.mark.parametrize("name", sorted(TEXTBOOK))
def test_textbook_gaits(name):
    phase, duty = TEXTBOOK[name]
    expected = name.split("_")[0] if name.startswith(("walk", "trot")) else name
    rep = G.analyse(supports(cyclic_contact(phase, duty)))
    assert rep.gait == expected, [s.reason for s in rep.segments]
    assert len(rep.segments) == 1
    seg = rep.segments[0]
    assert seg.gait == expected
    assert seg.n_strides == 6  # LH lands at lead_in + k * stride, k = 0..6: six strides
    d = duty if isinstance(duty, dict) else dict.fromkeys(FEET, duty)
    for f in FEET:
        assert seg.duty_factor[f] == pytest.approx(d[f], abs=0.03)
        assert seg.touchdown_phase[f] == pytest.approx(phase[f], abs=0.03)


@pytest.mark.parametrize("name", ["walk", "trot", "pace", "canter", "transverse_gallop", "rotary_gallop",
                                  "half_bound", "bound", "pronk"])
def test_textbook_gaits_coarse_and_jittered(name):
    """30 fps, 20-frame strides (0.67 s), touchdowns and lift-offs moved by up to a frame."""
    phase, duty = TEXTBOOK[name]
    expected = name.split("_")[0] if name.startswith(("walk", "trot")) else name
    rep = G.analyse(supports(cyclic_contact(phase, duty, stride=20, n_strides=10, jitter=1, seed=3), 30.0))
    assert rep.gait == expected, [s.reason for s in rep.strides]


def test_mirrored_leads():
    """Left-lead gallops are the mirror images: same gait, the other lead."""
    mirror = {"LF": "RF", "RF": "LF", "LH": "RH", "RH": "LH"}
    for name in ("canter", "transverse_gallop", "rotary_gallop"):
        phase, duty = TEXTBOOK[name]
        m = {mirror[f]: p for f, p in phase.items()}
        # keep LH the reference: shift so LH lands at 0
        m = {f: (p - m["LH"]) % 1.0 for f, p in m.items()}
        rep = G.analyse(supports(cyclic_contact(m, 0.3 if name != "canter" else 0.38)))
        assert rep.gait == name
        lead = rep.segments[0].lead
        assert lead["hind"] == "LH"


def test_numbers_of_a_walk():
    phase, duty = TEXTBOOK["walk"]
    rep = G.analyse(supports(cyclic_contact(phase, duty, stride=40)))
    s = rep.strides[0]
    assert s.regular
    assert s.period == pytest.approx(0.40)
    assert s.frequency == pytest.approx(2.5)
    assert s.diagonality == pytest.approx(0.25)
    assert s.fore_lag == pytest.approx(0.5)
    assert s.hind_lag == pytest.approx(0.5)
    assert s.touchdown_phase == {"LF": 0.25, "RF": 0.75, "LH": 0.0, "RH": 0.5}
    assert s.sequence == "lateral"
    assert s.aerial == 0.0
    assert s.speed is None and s.froude is None


def test_lags_of_a_gallop():
    phase, duty = TEXTBOOK["rotary_gallop"]
    s = G.analyse(supports(cyclic_contact(phase, duty, stride=50))).strides[0]
    # fore lag: RF (0.40) to LF (0.52); hind lag: LH (0) to RH (0.12); pair: first fore RF to first hind LH
    assert s.fore_lag == pytest.approx(0.12)
    assert s.hind_lag == pytest.approx(0.12)
    assert s.pair_lag == pytest.approx(0.60)
    assert s.lead == {"fore": "LF", "hind": "RH"}
    assert s.aerial > 0


def test_speed_and_froude_from_root():
    phase, duty = TEXTBOOK["trot"]
    c = cyclic_contact(phase, duty, stride=40, n_strides=8)
    fps = 120.0
    t = np.arange(c.shape[0]) / fps
    v = 2.7
    # forward along a diagonal of the ground plane, with sway and bounce inside the stride
    root = np.stack([v * t * 0.6 + 0.02 * np.sin(2 * np.pi * t * fps / 40),
                     0.5 + 0.01 * np.cos(4 * np.pi * t * fps / 40),
                     v * t * 0.8], axis=1)
    rep = G.analyse(SupportPhases(c, fps), root, hip_height=0.55)
    seg = rep.segments[0]
    assert seg.speed == pytest.approx(v, rel=1e-3)
    assert seg.froude == pytest.approx(v * v / (9.81 * 0.55), rel=2e-3)
    assert rep.speed == pytest.approx(v, rel=1e-3)
    assert all(s.speed == pytest.approx(v, rel=1e-3) for s in rep.strides)


def test_stand_and_stand_between_walks():
    rep = G.analyse(supports(np.ones((90, 4), bool), 30.0))
    assert rep.gait == "stand" and rep.segments[0].start == 0 and rep.segments[0].end == 90
    walk = cyclic_contact(*TEXTBOOK["walk"], stride=30, n_strides=5)
    c = np.concatenate([walk, np.ones((60, 4), bool), walk])
    rep = G.analyse(supports(c, 30.0))
    gaits = [s.gait for s in rep.segments]
    assert "stand" in gaits and gaits.count("walk") == 2
    st = [s for s in rep.segments if s.gait == "stand"][0]
    assert st.end - st.start >= 60


def test_support_states_and_run_lengths():
    c = np.array([[1, 0, 1, 0], [1, 0, 1, 0], [0, 0, 0, 0], [1, 1, 1, 1]], bool)
    s = automaton.support_states(c)
    assert s.tolist() == [5, 5, 0, 15]
    seq = G.SupportSequence.from_contact(c, 10.0)
    assert seq.states.tolist() == [5, 0, 15]
    assert seq.starts.tolist() == [0, 2, 3] and seq.ends.tolist() == [2, 3, 4]
    assert seq.to_dict()[0] == {"state": 5, "feet": ["LF", "LH"], "start": 0, "end": 2, "duration": 0.2}
    assert automaton.state_label(0) == "flight" and automaton.state_label(15) == "LF+RF+LH+RH"


def test_trot_automaton_has_two_flights():
    phase, duty = TEXTBOOK["trot"]
    rep = G.analyse(supports(cyclic_contact(phase, duty, stride=40), 100.0))
    a = rep.automata["trot"]
    lh_rf = vocabulary.FOOT_BITS["LH"] | vocabulary.FOOT_BITS["RF"]
    rh_lf = vocabulary.FOOT_BITS["RH"] | vocabulary.FOOT_BITS["LF"]
    assert a.cycle == (lh_rf, 0, rh_lf, 0)
    assert a.durations == pytest.approx((0.16, 0.04, 0.16, 0.04))
    assert a.coverage == 1.0
    assert a.period == pytest.approx(0.4)
    # flight is followed by two different states: as support states the graph is not
    # deterministic, the cycle positions are
    assert not a.deterministic
    assert [e["to"] for e in a.edges] == [1, 2, 3, 0]
    d = a.to_dict()
    assert d["entry"] == lh_rf and d["states"][1]["label"] == "flight"


def test_walk_automaton_eight_states():
    rep = G.analyse(supports(cyclic_contact(*TEXTBOOK["walk"], stride=40)))
    a = rep.automata["walk"]
    assert len(a.cycle) == 8
    assert a.deterministic
    counts = [bin(s).count("1") for s in a.cycle]
    assert counts == [2, 3, 2, 3, 2, 3, 2, 3] or counts == [3, 2, 3, 2, 3, 2, 3, 2]


# ---- ambiguous inputs say unknown -----------------------------------------------------

def test_band_boundary_is_unknown():
    # diagonality 0.40: the walk / trot boundary
    phase = {"LH": 0.0, "LF": 0.40, "RH": 0.5, "RF": 0.90}
    rep = G.analyse(supports(cyclic_contact(phase, 0.7, stride=50)))
    assert rep.gait == "unknown"
    assert "boundary" in rep.segments[0].reason


def test_between_symmetrical_and_asymmetrical_is_unknown():
    phase = {"LH": 0.0, "RH": 0.37, "LF": 0.2, "RF": 0.57}
    rep = G.analyse(supports(cyclic_contact(phase, 0.5, stride=50)))
    assert rep.gait == "unknown"


def test_hind_walk_fore_bound_is_unknown():
    phase = {"LH": 0.0, "RH": 0.5, "LF": 0.25, "RF": 0.25}
    assert G.analyse(supports(cyclic_contact(phase, 0.6))).gait == "unknown"


def test_irregular_strides_are_unknown():
    # RF steps twice per LH stride
    c = cyclic_contact(TEXTBOOK["walk"][0], 0.65, stride=40)
    rf = cyclic_contact({f: 0.0 for f in FEET}, 0.3, stride=20, n_strides=12)[: c.shape[0], 1]
    c[:, 1] = rf[: c.shape[0]]
    rep = G.analyse(supports(c))
    assert rep.gait == "unknown"
    assert all(not s.regular for s in rep.strides)
    assert "irregular" in rep.segments[0].reason


def test_no_stride_is_unknown():
    c = np.zeros((50, 4), bool)
    rep = G.analyse(supports(c))
    assert rep.gait == "unknown" and rep.segments[0].reason == "no foot is ever in support"
    c = np.ones((50, 4), bool)
    c[10:20, 1] = False  # one foot lifts once, LH never
    rep = G.analyse(supports(c, 100.0))
    assert rep.gait == "unknown" and "LH lands 0" in rep.segments[0].reason
    rep = G.analyse(supports(np.zeros((0, 4), bool)))
    assert rep.gait == "unknown" and rep.segments == ()


def test_random_contacts_are_not_a_gait():
    rng = np.random.default_rng(1)
    c = rng.random((400, 4)) < 0.5
    rep = G.analyse(supports(c, 100.0))
    assert rep.gait == "unknown"


# ---- windows -----------------------------------------------------------------------

def test_window_gives_one_segment():
    walk = cyclic_contact(*TEXTBOOK["walk"], stride=40, n_strides=5)
    trot = cyclic_contact(*TEXTBOOK["trot"], stride=30, n_strides=6)
    c = np.concatenate([walk, trot])
    rep = G.analyse(supports(c))
    assert [s.gait for s in rep.segments if s.gait != "unknown"] == ["walk", "trot"]
    n = walk.shape[0]
    w = G.analyse(supports(c), frames=(n, c.shape[0]))
    assert len(w.segments) == 1
    assert w.segments[0].gait == "trot" and (w.segments[0].start, w.segments[0].end) == (n, c.shape[0])
    assert w.frames == (n, c.shape[0])
    assert all(s.start >= n for s in w.strides)
    # a window over both gaits: mixed strides say unknown
    mixed = G.analyse(supports(c), frames=(0, c.shape[0]))
    assert len(mixed.segments) == 1 and mixed.segments[0].gait == "unknown"
    # a window shorter than a stride
    short = G.analyse(supports(c), frames=(10, 30))
    assert short.segments[0].gait == "unknown" and "no complete stride" in short.segments[0].reason


def test_bad_inputs():
    from mkmquad.errors import ValidationError
    sp = supports(np.ones((10, 4), bool))
    with pytest.raises(ValidationError, match="frames"):
        G.analyse(sp, frames=(5, 50))
    with pytest.raises(ValidationError, match="root_positions"):
        G.analyse(sp, np.zeros((3, 3)))
    with pytest.raises(ValidationError, match="hip_height"):
        G.analyse(sp, hip_height=-1)
    with pytest.raises(ValidationError, match="SupportPhases"):
        G.analyse(np.ones((10, 4), bool))


def test_report_json():
    c = cyclic_contact(*TEXTBOOK["canter"], stride=40)
    root = np.zeros((c.shape[0], 3))
    root[:, 0] = np.arange(c.shape[0]) * 0.05
    d = G.analyse(supports(c), root, 0.9).to_dict()
    text = json.dumps(d)  # plain JSON types only
    d = json.loads(text)
    seg = d["segments"][0]
    for key in ("start", "end", "gait", "speed", "duty_factor", "n_strides", "period", "frequency",
                "diagonality", "fore_lag", "hind_lag", "pair_lag", "froude", "lead", "reason",
                "start_time", "end_time", "touchdown_phase"):
        assert key in seg
    assert seg["gait"] == "canter" and seg["speed"] == pytest.approx(5.0)
    assert set(seg["duty_factor"]) == set(FEET)
    assert d["automata"]["canter"]["states"][0]["state"] == vocabulary.FOOT_BITS["LH"] | vocabulary.FOOT_BITS["RF"] | \
        vocabulary.FOOT_BITS["LF"] or d["automata"]["canter"]["entry"] is not None
    assert d["strides"][0]["states"]
    assert d["bands"]["guard"] == G.DEFAULT_BANDS.guard


def test_classify_direct():
    phase, duty = TEXTBOOK["pace"]
    cl = G.classify_gait(phase, dict.fromkeys(FEET, duty))
    assert cl.gait == "pace" and cl.symmetry == "symmetrical"
    cl = G.classify_gait(TEXTBOOK["amble"][0], dict.fromkeys(FEET, 0.49))
    assert cl.gait == "unknown" and "walk / amble" in cl.reason
    assert set(vocabulary.GAITS) >= {"stand", "walk", "amble", "trot", "pace", "canter", "transverse_gallop",
                            "rotary_gallop", "half_bound", "bound", "pronk", "unknown"}


# ---- properties ----------------------------------------------------------------------

from hypothesis import given, settings, strategies as st  # noqa: E402


@settings(max_examples=40, deadline=None)
@given(name=st.sampled_from(sorted(TEXTBOOK)), stride=st.integers(30, 90), lead_in=st.integers(0, 60),
       fps=st.sampled_from([30.0, 60.0, 120.0]))
def test_gait_does_not_depend_on_start_frame_or_rate(name, stride, lead_in, fps):
    """Where the clip starts, and the frame rate, do not change the gait."""
    phase, duty = TEXTBOOK[name]
    expected = name.split("_")[0] if name.startswith(("walk", "trot")) else name
    rep = G.analyse(supports(cyclic_contact(phase, duty, stride=stride, n_strides=4, lead_in=lead_in), fps))
    assert rep.gait == expected, [s.reason for s in rep.segments]
    seg = [s for s in rep.segments if s.gait == expected][0]
    assert seg.period == pytest.approx(stride / fps)


@pytest.mark.parametrize("a,b", [("walk", "bound"), ("walk", "pronk"), ("walk", "trot"), ("amble", "half_bound"),
                                 ("amble", "bound"), ("trot", "rotary_gallop"), ("pronk", "walk")])
def test_strides_of_one_gait_stay_regular_beside_another(a, b):
    """A foot's search window follows the local gait: a clip-wide typical phase (a mix of
    both gaits' phases) threw steady walk strides' touchdowns into their neighbours."""
    first = cyclic_contact(*TEXTBOOK[a], stride=40, n_strides=5)
    second = cyclic_contact(*TEXTBOOK[b], stride=24, n_strides=6)
    n = first.shape[0]
    rep = G.analyse(supports(np.concatenate([first, second])))
    inside = [(s, a if s.end <= n else b) for s in rep.strides if s.end <= n or s.start >= n + 24]
    assert len(inside) >= 9
    for s, want in inside:
        assert s.regular and s.gait == want, (s.start, s.end, s.touchdowns, s.reason)
        # the run label too: the last stride of one gait is not averaged with the first of
        # the next into a third gait (or unknown)
        assert s.run_gait == want, (s.start, s.end, s.run_gait)


def _singlefoot_strides(duties, stride=80, lead_in=7):
    """Lateral-sequence singlefoot strides (LH 0, LF 0.25, RH 0.5, RF 0.75), stride ``k`` with
    every foot's duty factor ``duties[k]`` (its stances may run into the next stride)."""
    phase = TEXTBOOK["walk"][0]
    n = lead_in + stride * (len(duties) + 1) + 5
    c = np.zeros((n, 4), dtype=bool)
    for k, d in enumerate(list(duties) + [duties[-1]]):
        for j, f in enumerate(FEET):
            a = lead_in + int(round((k + phase[f]) * stride))
            c[a:a + int(round(d * stride)), j] = True
    return c


@pytest.mark.parametrize("duties,want", [
    ((0.46,) * 8, "amble"), ((0.54,) * 8, "walk"),
    # strides either side of 0.5 in turn (a stance running into the next stride shifts the
    # hind duty factor measured per stride: 0.47 / 0.53), walk and amble on their own, the
    # run's mean within the guard of 0.5: unknown (as walkrun_001 frames 223-444: 0.46,
    # 0.54, 0.485)
    ((0.44, 0.56) * 4, "unknown"),
    # in turn too (0.36 / 0.525), but the run's mean clear of the guard: the run decides
    ((0.34, 0.55) * 4, "amble")])
def test_walk_or_amble_is_decided_by_the_run_or_unknown(duties, want):
    rep = G.analyse(supports(_singlefoot_strides(duties), 120.0))
    # strides whose neighbours have neighbours (the first stride has no stance running in)
    inner = [s for s in rep.strides if s.regular][2:-2]
    assert len(inner) >= 4
    assert {s.run_gait for s in inner} == {want}, [(s.gait, s.run_gait, s.duty_factor["LH"]) for s in inner]
    if len(set(duties)) > 1:
        assert {s.gait for s in inner} == {"walk", "amble"}
