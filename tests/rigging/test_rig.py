"""Quadruped role mapping: names of every convention, topology + geometry, TOML maps, tracks.

The fixtures in tests/data/rigs are tiny standing quadrupeds (written by make_rigs.py there,
whose geometry is given in metres with the animal facing +Z, left +X).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from mkmquad.core import Skeleton
from mkmquad.core.vocabulary import FEET
from mkmquad.rigging import QuadrupedRig, load_role_map, map_quadruped, parse_joint_name
from mkmquad.errors import RigError
from mkmquad.formats import load_motion, save_motion


def fore(shoulder, elbow, wrist, phalanx, extremity):
    d = {"shoulder": shoulder, "elbow": elbow, "wrist": wrist, "phalanx": phalanx, "extremity": extremity}
    return {k: v for k, v in d.items() if v is not None}


def hind(hip, knee, ankle, phalanx, extremity):
    d = {"hip": hip, "knee": knee, "ankle": ankle, "phalanx": phalanx, "extremity": extremity}
    return {k: v for k, v in d.items() if v is not None}


def spine(pelvis, bust, neck, head, tail_tip=None):
    d = {"pelvis": pelvis, "bust": bust, "neck": neck, "head": head}
    if tail_tip:
        d["tail_tip"] = tail_tip
    return d


def mixamo_like(prefix="", fore_phalanx=False, hind_end="ToeBase_end"):
    out = {}
    for s, w in (("L", "Left"), ("R", "Right")):
        p = prefix + w
        out[s + "F"] = fore(f"{p}Arm", f"{p}ForeArm", f"{p}Hand", f"{p}Finger" if fore_phalanx else None,
                            f"{p}Finger_end" if fore_phalanx else f"{p}HandSite")
        out[s + "H"] = hind(f"{p}UpLeg", f"{p}Leg", f"{p}Foot", f"{p}ToeBase", f"{p}{hind_end}")
    return out


def unreal_legs():
    out = {}
    for s in "LR":
        x = s.lower()
        out[s + "F"] = fore(f"upperarm_{x}", f"lowerarm_{x}", f"hand_{x}", None, f"hand_{x}_end")
        out[s + "H"] = hind(f"thigh_{x}", f"calf_{x}", f"foot_{x}", f"ball_{x}", f"ball_{x}_end")
    return out


def rigify_legs():
    out = {}
    for s in "LR":
        out[s + "F"] = fore(f"upper_arm.{s}", f"forearm.{s}", f"hand.{s}", f"f_toe.{s}", f"f_toe.{s}_end")
        out[s + "H"] = hind(f"thigh.{s}", f"shin.{s}", f"foot.{s}", f"toe.{s}", f"toe.{s}_end")
    return out


def biped_legs():
    out = {}
    for s in "LR":
        b = f"Bip01 {s} " if s == "L" else f"Bip01_{s}_"
        out[s + "F"] = fore(b + "UpperArm", b + "Forearm", b + "Hand", b + "Finger0", b + "Finger0Nub")
        # thigh -> calf -> horselink -> foot -> toe: the horselink is the hock (ankle),
        # the "foot" is the fetlock (phalanx joint), the toe's nub is the hoof's tip.
        out[s + "H"] = hind(b + "Thigh", b + "Calf", b + "HorseLink", b + "Foot", b + "Toe0Nub")
    return out


def horse_legs():
    out = {}
    for s, w in (("L", "left"), ("R", "right")):
        out[s + "F"] = fore(f"front_{w}_upper_leg", f"front_{w}_lower_leg", f"front_{w}_knee",
                            f"front_{w}_fetlock", f"front_{w}_hoof_end")
        out[s + "H"] = hind(f"hind_{w}_upper_leg", f"hind_{w}_lower_leg", f"hind_{w}_hock",
                            f"hind_{w}_fetlock", f"hind_{w}_hoof_end")
    return out


def bone_legs(numbers):
    """numbers: {foot: five Bone numbers top to bottom}."""
    out = {}
    for foot, nums in numbers.items():
        names = [f"Bone.{n:03d}" for n in nums]
        out[foot] = fore(*names) if foot.endswith("F") else hind(*names)
    return out


EXPECTED = {
    "ai4a_dog.bvh": (spine("Hips", "Spine1", "Neck", "Head", "Tail1Site"), mixamo_like(), "names"),
    "mixamo_dog.bvh": (spine("mixamorig:Hips", "mixamorig:Spine2", "mixamorig:Neck", "mixamorig:Head"),
                       mixamo_like("mixamorig:", fore_phalanx=True, hind_end="Toe_End"), "names"),
    "unreal_dog.bvh": (spine("pelvis", "spine_03", "neck_01", "head", "tail_03_end"), unreal_legs(), "names"),
    # Rigify names its neck and head bones spine.004 ... spine.006: those come from topology.
    "rigify_dog.bvh": (spine("spine", "spine.003", "spine.004", "spine.006", "tail.001_end"), rigify_legs(),
                       "names"),
    "biped_horse.bvh": (spine("Bip01 Pelvis", "Bip01 Neck", "Bip01 Neck1", "Bip01 Head", "Bip01 TailNub"),
                        biped_legs(), "names"),
    "horse_zup.bvh": (spine("pelvis", "withers", "neck_1", "head", "tail_2_end"), horse_legs(), "names"),
    # Meaningless names, legs in a shuffled child order: everything from the pose.
    "bones.bvh": (spine("Bone", "Bone.010", "Bone.017", "Bone.018", "Bone.003"),
                  bone_legs({"LF": (21, 22, 23, 24, 25), "RF": (12, 13, 14, 15, 16),
                             "LH": (26, 27, 28, 29, 30), "RH": (4, 5, 6, 7, 8)}), "topology"),
    # The same animal with the hierarchy rooted at the chest: the hind legs are deeper
    # than the fore legs, so fore/hind must come from the pose, not the hierarchy.
    "bones_chest_root.bvh": (spine("Bone.008", "Bone", "Bone.022", "Bone.023", "Bone.016"),
                             bone_legs({"LF": (2, 3, 4, 5, 6), "RF": (26, 27, 28, 29, 30),
                                        "LH": (9, 10, 11, 12, 13), "RH": (17, 18, 19, 20, 21)}), "topology"),
}


def load(data_dir, name):
    return load_motion(data_dir / "rigs" / name, units="m", up="z" if "zup" in name else "y")


def assert_rig(rig, expected_spine, expected_legs):
    assert rig.spine == expected_spine
    for foot in FEET:
        assert rig.to_dict()["legs"][foot] == expected_legs[foot], foot


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_every_role_of_each_convention(data_dir, name):
    motion = load(data_dir, name)
    exp_spine, exp_legs, method = EXPECTED[name]
    rig = map_quadruped(motion.skeleton, motion.positions)
    assert_rig(rig, exp_spine, exp_legs)
    assert rig.method == method
    # The rest pose alone (no frames) says the same.
    rest = map_quadruped(motion.skeleton)
    assert rest.spine == rig.spine and rest.legs == rig.legs


def test_rig_is_usable_by_analysis(data_dir):
    motion = load(data_dir, "ai4a_dog.bvh")
    rig = map_quadruped(motion.skeleton, motion.positions)
    names = motion.names
    assert [names[j] for j in rig.leg_chain("LF")] == ["LeftArm", "LeftForeArm", "LeftHand", "LeftHandSite"]
    assert [names[j] for j in rig.leg_chain("RH")] == ["RightUpLeg", "RightLeg", "RightFoot", "RightToeBase",
                                                       "RightToeBase_end"]
    assert not rig.has_phalanx("LF") and rig.has_phalanx("LH")
    assert rig.leg_joint("LH", "root") == names.index("LeftUpLeg")
    assert rig.leg_joint("LF", "phalanx") is None
    assert rig.spine_index("bust") == names.index("Spine1")
    # Extremities are the lowest points of the standing animal.
    low = motion.positions[0, [rig.leg_joint(f, "extremity") for f in FEET], 1]
    assert np.allclose(low, 0.0, atol=1e-6)


def _turned(positions, degrees, shift=(3.0, 0.0, -2.0)):
    a = np.radians(degrees)
    r = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    return positions @ r.T + np.asarray(shift)


@pytest.mark.parametrize("degrees", [0, 90, 130, 200, 290])
def test_geometry_mapping_does_not_depend_on_heading(data_dir, degrees):
    motion = load(data_dir, "bones.bvh")
    exp_spine, exp_legs, _ = EXPECTED["bones.bvh"]
    rig = map_quadruped(motion.skeleton, _turned(motion.positions, degrees))
    assert_rig(rig, exp_spine, exp_legs)


def test_mirrored_animal_swaps_left_and_right(data_dir):
    # left = up x forward: mirroring x turns every left leg into a right one.
    motion = load(data_dir, "bones.bvh")
    mirrored = motion.positions * np.array([-1.0, 1.0, 1.0])
    rig = map_quadruped(motion.skeleton, mirrored)
    _, exp_legs, _ = EXPECTED["bones.bvh"]
    assert rig.to_dict()["legs"]["LF"] == exp_legs["RF"] and rig.to_dict()["legs"]["RF"] == exp_legs["LF"]
    assert rig.to_dict()["legs"]["LH"] == exp_legs["RH"] and rig.to_dict()["legs"]["RH"] == exp_legs["LH"]


def test_walking_frames_use_a_median_pose(data_dir):
    # A swing foot lifted in one frame of three does not change the mapping.
    motion = load(data_dir, "bones.bvh")
    pos = np.repeat(motion.positions[:1], 3, axis=0)
    pos[:, :, 2] += np.arange(3)[:, None] * 0.3          # travelling forward
    lf = [motion.names.index(f"Bone.{n:03d}") for n in (21, 22, 23, 24, 25)]
    pos[1, lf, 1] += 0.12
    rig = map_quadruped(motion.skeleton, pos)
    exp_spine, exp_legs, _ = EXPECTED["bones.bvh"]
    assert_rig(rig, exp_spine, exp_legs)


def test_grazing_head_and_dragging_tail_are_not_legs(data_dir):
    # Five chains reach the ground: the four legs are the ones that hang straight.
    motion = load(data_dir, "bones.bvh")
    pos = motion.positions.copy()
    ix = {n: i for i, n in enumerate(motion.names)}
    bust, pelvis = pos[:, ix["Bone.010"]], pos[:, ix["Bone"]]
    pos[:, ix["Bone.017"]] = bust + [0, -0.15, 0.15]
    pos[:, ix["Bone.018"]] = bust + [0, -0.40, 0.28]
    pos[:, ix["Bone.019"]] = bust + [0, -0.54, 0.36]     # nose on the grass
    pos[:, ix["Bone.003"]] = pelvis + [0, -0.50, -0.35]  # tail tip on the ground
    rig = map_quadruped(motion.skeleton, pos)
    exp_spine, exp_legs, _ = EXPECTED["bones.bvh"]
    assert_rig(rig, exp_spine, exp_legs)


# --------------------------------------------------------------------------- no phalanx

def test_rig_without_phalanx_joints(data_dir):
    motion = load(data_dir, "no_phalanx.bvh")
    rig = map_quadruped(motion.skeleton, motion.positions)
    assert rig.spine == spine("Hips", "Chest", "Neck", "Head")
    assert rig.to_dict()["legs"]["LF"] == fore("shoulder.L", "elbow.L", "wrist.L", None, "wrist.L_end")
    assert rig.to_dict()["legs"]["RH"] == hind("hip.R", "knee.R", "ankle.R", None, "ankle.R_end")
    assert not any(rig.has_phalanx(f) for f in FEET)
    assert all(len(rig.leg_chain(f)) == 4 for f in FEET)


def test_four_joints_below_the_branch_mean_no_phalanx(data_dir):
    # The same skeleton with meaningless names: the topological rule decides.
    motion = load(data_dir, "no_phalanx.bvh")
    names = [f"Bone.{i:03d}" for i in range(motion.n_joints)]
    skel = Skeleton(names, motion.skeleton.parents, motion.skeleton.offsets)
    rig = map_quadruped(skel, motion.positions)
    by_old = dict(zip(motion.names, names))
    for foot in FEET:
        assert not rig.has_phalanx(foot)
    assert rig.to_dict()["legs"]["LF"] == {k: by_old[v] for k, v in
                              fore("shoulder.L", "elbow.L", "wrist.L", None, "wrist.L_end").items()}
    assert rig.to_dict()["legs"]["RH"] == {k: by_old[v] for k, v in hind("hip.R", "knee.R", "ankle.R", None, "ankle.R_end").items()}
    assert rig.spine["pelvis"] == by_old["Hips"] and rig.spine["bust"] == by_old["Chest"]
    assert rig.spine["head"] == by_old["Head"] and rig.method == "topology"


# --------------------------------------------------------------------------- failures

def test_three_legs_say_what_was_found(data_dir):
    motion = load(data_dir, "three_legs.bvh")
    with pytest.raises(RigError) as err:
        map_quadruped(motion.skeleton, motion.positions)
    msg = str(err.value)
    assert "found 3 leg chains (LeftArm, LeftUpLeg, RightUpLeg)" in msg
    assert "expected 4" in msg and "RF" in msg


def test_no_legs_at_all():
    skel = Skeleton(["Hips", "Spine", "Head"], [-1, 0, 1], [[0, 0.5, 0], [0, 0, 0.3], [0, 0.1, 0.2]])
    with pytest.raises(RigError, match="found 0 leg chains; expected 4"):
        map_quadruped(skel)


# --------------------------------------------------------------------------- joint tracks

@pytest.mark.parametrize("name", ["ai4a_dog.bvh", "unreal_dog.bvh", "biped_horse.bvh", "horse_zup.bvh",
                                  "no_phalanx.bvh"])
def test_joint_tracks_map_by_names(data_dir, tmp_path, name):
    motion = load(data_dir, name)
    save_motion(motion, tmp_path / "tracks.csv")
    tracks = load_motion(tmp_path / "tracks.csv")
    assert tracks.skeleton.is_flat
    rig = map_quadruped(tracks.skeleton, tracks.positions)
    if name == "no_phalanx.bvh":
        expected = map_quadruped(motion.skeleton, motion.positions)
        exp_spine, exp_legs = expected.spine, expected.to_dict()["legs"]
    else:
        exp_spine, exp_legs, _ = EXPECTED[name]
    assert_rig(rig, exp_spine, exp_legs)
    assert rig.method == "names"


def test_joint_tracks_without_meaningful_names_fail_clearly(data_dir, tmp_path):
    motion = load(data_dir, "bones.bvh")
    flat = Skeleton.flat(motion.names)
    with pytest.raises(RigError) as err:
        map_quadruped(flat, motion.positions)
    msg = str(err.value)
    assert "no hierarchy" in msg and "names only" in msg and err.value.hint == "role_map"
    from mkmquad.commands import error_line
    assert error_line(err.value).endswith("; give a role map with --map")
    assert "LF: found nothing" in msg


# --------------------------------------------------------------------------- names

@pytest.mark.parametrize("name, side, limb, role", [
    ("LeftArm", "L", "fore", "root"),
    ("LeftForeArm", "L", "fore", "mid"),           # "Forearm" contains "arm": not a shoulder
    ("RightUpLeg", "R", "hind", "root"),
    ("RightLeg", "R", "hind", "mid"),              # "Leg" is in "UpLeg": not the same joint
    ("mixamorig:LeftHand", "L", "fore", "distal"),
    ("LeftHandSite", "L", "fore", "extremity"),
    ("thigh.L", "L", "hind", "root"),
    ("thigh_L", "L", "hind", "root"),
    ("thigh-L", "L", "hind", "root"),
    ("shin.l", "L", "hind", "mid"),
    ("l_calf", "L", "hind", "mid"),
    ("R_Foot", "R", "hind", "distal"),
    ("toe_r_end", "R", "hind", "extremity"),
    ("Bip01 L Thigh", "L", "hind", "root"),
    ("Bip01_R_Calf", "R", "hind", "mid"),
    ("Bip01 L HorseLink", "L", "hind", "distal"),
    ("upper_arm.R", "R", "fore", "root"),
    ("lowerarm_l", "L", "fore", "mid"),
    ("ball_r", "R", "hind", "phalanx"),
    ("front_left_upper_leg", "L", "fore", "root"),
    ("front_right_knee", "R", "fore", "distal"),    # a horse's fore knee is its carpus
    ("hind_right_hock", "R", "hind", "distal"),
    ("hind_left_hoof", "L", "hind", "extremity"),
    ("FrontLeftFetlock", "L", "fore", "phalanx"),
    ("lefthand", "L", "fore", "distal"),
])
def test_leg_names(name, side, limb, role):
    h = parse_joint_name(name)
    assert (h.side, h.limb) == (side, limb)
    weights = h.leg(limb)
    assert max(weights, key=weights.get) == role


@pytest.mark.parametrize("name, spine_role", [
    ("Hips", "pelvis"), ("pelvis", "pelvis"), ("Bip01 Pelvis", "pelvis"), ("spine_02", "spine"),
    ("Spine1", "spine"), ("neck_01", "neck"), ("Bip01 Neck1", "neck"), ("Head", "head"),
    ("Tail1", "tail"), ("tail.003", "tail"), ("Jaw", "headpart"), ("Ear.L", "headpart"),
])
def test_spine_names(name, spine_role):
    h = parse_joint_name(name)
    assert h.spine == spine_role and not h.is_leg


@pytest.mark.parametrize("name", ["Handle", "Bone", "Bone.001", "Armature", "Legend", "Armor_L"])
def test_names_that_say_nothing(name):
    h = parse_joint_name(name)
    assert not h.is_leg and h.spine is None


def test_ik_and_twist_joints():
    assert parse_joint_name("ik_foot_l").ignore
    assert parse_joint_name("upperarm_twist_01_l").leg("fore") == {"skip": 1.0}


# --------------------------------------------------------------------------- TOML role maps

def write(tmp_path, text, name="map.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_toml_overrides_some_roles(data_dir, tmp_path):
    motion = load(data_dir, "ai4a_dog.bvh")
    path = write(tmp_path, '[spine]\nbust = "Spine"   # links from the mid back\n\n'
                           '[legs.LH]\nphalanx = ""     # this leg has none\nextremity = "LeftToeBase"\n')
    rig = map_quadruped(motion.skeleton, motion.positions, load_role_map(path))
    exp_spine, exp_legs, _ = EXPECTED["ai4a_dog.bvh"]
    assert rig.spine == {**exp_spine, "bust": "Spine"}
    assert rig.to_dict()["legs"]["LH"] == hind("LeftUpLeg", "LeftLeg", "LeftFoot", None, "LeftToeBase")
    for foot in ("LF", "RF", "RH"):
        assert rig.to_dict()["legs"][foot] == exp_legs[foot]
    assert rig.method == "map+names"


def test_toml_full_map_wins_over_the_pose(data_dir, tmp_path):
    # Call the left legs right and the right legs left: a complete map is taken as given.
    motion = load(data_dir, "bones.bvh")
    _, legs, _ = EXPECTED["bones.bvh"]
    swap = {"LF": "RF", "RF": "LF", "LH": "RH", "RH": "LH"}
    text = '[spine]\npelvis = "Bone"\nbust = "Bone.010"\nneck = "Bone.017"\nhead = "Bone.018"\n'
    for foot in FEET:
        text += f"[legs.{foot}]\n" + "".join(f'{r} = "{n}"\n' for r, n in legs[swap[foot]].items())
    rig = map_quadruped(motion.skeleton, motion.positions, load_role_map(write(tmp_path, text)))
    assert all(rig.to_dict()["legs"][f] == legs[swap[f]] for f in FEET)
    # The map says nothing of the tail: found automatically.
    assert rig.spine["tail_tip"] == "Bone.003" and rig.method == "map+topology"
    # An empty optional role means "none": then everything comes from the map.
    text = text.replace('head = "Bone.018"\n', 'head = "Bone.018"\ntail_tip = ""\n')
    rig = map_quadruped(motion.skeleton, motion.positions, load_role_map(write(tmp_path, text, "full.toml")))
    assert "tail_tip" not in rig.spine and rig.method == "map"
    assert all(rig.to_dict()["legs"][f] == legs[swap[f]] for f in FEET)


def test_toml_partial_leg_carries_its_chain(data_dir, tmp_path):
    # Only LF's shoulder given, naming the joint automatic mapping puts in RF: LF takes that
    # whole chain and RF the other one, so no joint ends up in two legs.
    motion = load(data_dir, "bones.bvh")
    _, legs, _ = EXPECTED["bones.bvh"]
    path = write(tmp_path, f'[legs.LF]\nshoulder = "{legs["RF"]["shoulder"]}"\n')
    rig = map_quadruped(motion.skeleton, motion.positions, load_role_map(path))
    assert rig.to_dict()["legs"]["LF"] == legs["RF"] and rig.to_dict()["legs"]["RF"] == legs["LF"]
    assert rig.method == "map+topology"


def test_toml_unknown_role(tmp_path):
    path = write(tmp_path, '[spine]\npelvis = "Hips"\n\n[legs.LF]\nshoulder = "LeftArm"\nhip = "LeftUpLeg"\n')
    with pytest.raises(RigError) as err:
        load_role_map(path)
    msg = str(err.value)
    assert msg.startswith(f"{path}:6:")
    assert "unknown role 'hip'" in msg and "shoulder, elbow, wrist, phalanx, extremity" in msg
    assert "hind-leg role" in msg


def test_toml_unknown_section(tmp_path):
    path = write(tmp_path, '[spine]\npelvis = "Hips"\n[arms]\nleft = "LeftArm"\n')
    with pytest.raises(RigError, match=r":3: role map: unknown section \[arms\]"):
        load_role_map(path)
    path = write(tmp_path, '[legs.LB]\nhip = "x"\n', "feet.toml")
    with pytest.raises(RigError, match=r"feet.toml:1: .*unknown section \[legs.LB\]"):
        load_role_map(path)


def test_toml_bad_syntax_names_file_and_line(tmp_path):
    path = write(tmp_path, '[spine]\npelvis = "Hips"\nbust = \n')
    with pytest.raises(RigError) as err:
        load_role_map(path)
    assert str(err.value).startswith(f"{path}:3:") and "expected TOML" in str(err.value)


def test_toml_value_must_be_a_name(tmp_path):
    path = write(tmp_path, '[spine]\npelvis = 3\n')
    with pytest.raises(RigError, match=r":2: role map: \[spine\] pelvis: expected a joint name"):
        load_role_map(path)
    path = write(tmp_path, '[spine]\npelvis = ""\n', "empty.toml")
    with pytest.raises(RigError, match="only optional roles may be empty"):
        load_role_map(path)


def test_toml_unknown_joint(data_dir, tmp_path):
    motion = load(data_dir, "ai4a_dog.bvh")
    path = write(tmp_path, '[spine]\npelvis = "Hips"\n\n[legs.RF]\nwrist = "RightHnd"\n')
    with pytest.raises(RigError) as err:
        map_quadruped(motion.skeleton, motion.positions, load_role_map(path))
    msg = str(err.value)
    assert msg.startswith(f"{path}:5:") and "'RightHnd'" in msg and "expected a joint of the skeleton" in msg
    assert "did you mean 'RightHand'" in msg


def test_toml_roles_out_of_hierarchy_order(data_dir, tmp_path):
    motion = load(data_dir, "ai4a_dog.bvh")
    path = write(tmp_path, '[legs.LF]\nshoulder = "LeftForeArm"\nelbow = "LeftArm"\n')
    with pytest.raises(RigError, match="expected elbow 'LeftArm' below shoulder 'LeftForeArm'"):
        map_quadruped(motion.skeleton, motion.positions, load_role_map(path))


def test_toml_missing_file(tmp_path):
    with pytest.raises(RigError, match="cannot read the role map"):
        load_role_map(tmp_path / "nope.toml")


def test_toml_maps_what_automation_cannot(data_dir, tmp_path):
    # Joint tracks with meaningless names cannot be mapped automatically; a full map can.
    motion = load(data_dir, "bones.bvh")
    exp_spine, legs, _ = EXPECTED["bones.bvh"]
    flat = Skeleton.flat(motion.names)
    text = "[spine]\n" + "".join(f'{r} = "{n}"\n' for r, n in exp_spine.items())
    for foot in FEET:
        text += f"[legs.{foot}]\n" + "".join(f'{r} = "{n}"\n' for r, n in legs[foot].items())
    rig = map_quadruped(flat, motion.positions, load_role_map(write(tmp_path, text)))
    assert rig.method == "map"
    assert_rig(rig, exp_spine, legs)


def test_toml_map_must_be_consistent(data_dir, tmp_path):
    motion = load(data_dir, "three_legs.bvh")
    text = '[spine]\npelvis = "Hips"\nbust = "Spine1"\nneck = "Neck"\nhead = "Head"\n'
    for foot, side in (("LF", "Left"), ("RF", "Left")):  # RF given the left fore leg again
        text += (f'[legs.{foot}]\nshoulder = "{side}Arm"\nelbow = "{side}ForeArm"\nwrist = "{side}Hand"\n'
                 f'extremity = "{side}HandSite"\n')
    for foot, side in (("LH", "Left"), ("RH", "Right")):
        text += (f'[legs.{foot}]\nhip = "{side}UpLeg"\nknee = "{side}Leg"\nankle = "{side}Foot"\n'
                 f'extremity = "{side}ToeBase_end"\n')
    with pytest.raises(RigError, match="expected each joint in one leg"):
        map_quadruped(motion.skeleton, motion.positions, load_role_map(write(tmp_path, text)))
    partial = write(tmp_path, '[spine]\nbust = "Spine1"\n', "partial.toml")
    with pytest.raises(RigError, match="could not be found automatically: found 3 leg chains"):
        map_quadruped(motion.skeleton, motion.positions, load_role_map(partial))


def test_to_dict_is_plain_json(data_dir):
    motion = load(data_dir, "bones.bvh")
    rig = map_quadruped(motion.skeleton, motion.positions)
    doc = json.loads(json.dumps(rig.to_dict()))
    assert set(doc) >= {"spine", "legs", "method"} and list(doc["legs"]) == list(FEET)
    assert isinstance(rig, QuadrupedRig)


# --------------------------------------------------------------------------- CLI

def test_cli_info_json_has_the_rig(run_cli, data_dir):
    path = data_dir / "rigs" / "unreal_dog.bvh"
    res = run_cli("info", path, "--units", "m", "--up", "y", "--json")
    assert res.exit_code == 0, res.stderr
    doc = json.loads(res.stdout)
    exp_spine, exp_legs, _ = EXPECTED["unreal_dog.bvh"]
    assert doc["rig"]["spine"] == exp_spine
    assert doc["rig"]["legs"] == {f: exp_legs[f] for f in FEET}
    assert doc["rig"]["method"] == "names"


def test_cli_info_with_a_map(run_cli, data_dir, tmp_path):
    path = data_dir / "rigs" / "ai4a_dog.bvh"
    good = write(tmp_path, '[spine]\nbust = "Spine"\n')
    res = run_cli("info", path, "--units", "m", "--up", "y", "--map", good, "--json")
    assert res.exit_code == 0, res.stderr
    assert json.loads(res.stdout)["rig"]["spine"]["bust"] == "Spine"
    bad = write(tmp_path, '[spine]\nbust = "Spine9"\n', "bad.toml")
    res = run_cli("info", path, "--units", "m", "--up", "y", "--map", bad, "--json")
    assert res.exit_code == 1 and res.stdout == ""
    assert f"{bad}:2:" in res.stderr and "'Spine9'" in res.stderr


def test_cli_info_reports_a_rig_error(run_cli, data_dir):
    res = run_cli("info", data_dir / "rigs" / "three_legs.bvh", "--units", "m", "--up", "y", "--json")
    assert res.exit_code == 0
    doc = json.loads(res.stdout)
    assert doc["rig"] is None and "found 3 leg chains" in doc["rig_error"]


# --------------------------------------------------------------------------- synthetic gaits

@pytest.mark.parametrize("animal, gait", [("dog", "trot"), ("horse", "walk"), ("bear", "pace")])
@pytest.mark.parametrize("names", ["mixamo", "unreal", "generic"])
@pytest.mark.parametrize("phalanx", [True, False])
def test_synthetic_gaits_map_to_their_truth(animal, gait, names, phalanx):
    # Moving animals of every naming scheme; "generic" (Bone, Bone.001 ...) without phalanx
    # has fore chains of five joints (scapula + four) read right thanks to the hind legs.
    synth = pytest.importorskip("mkmquad.synth.generate")
    res = synth.synthesize(animal, gait, names=names, phalanx=phalanx, strides=1, fps=60)
    rig = map_quadruped(res.motion.skeleton, res.motion.positions)
    truth = res.truth["rig"]
    assert rig.spine == truth["spine"]
    assert {f: rig.to_dict()["legs"][f] for f in FEET} == truth["legs"]
    if names != "generic":
        flat = map_quadruped(Skeleton.flat(res.motion.names), res.motion.positions)
        assert flat.spine == truth["spine"] and flat.to_dict()["legs"] == truth["legs"]
