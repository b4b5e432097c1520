"""Humanoid mapping without bpy: bone-name synonyms, structure alone, both together, refusals.

Rigs are built here from one body (metres, Blender's frame: Z up, facing -Y, the
character's left on +X) with the hierarchy and the names of each convention.
"""

import numpy as np
import pytest

from motion_core.humanoid import (
    AGREE,
    GUESS,
    NAMES,
    REQUIRED_JOINTS,
    REQUIRED_ROLES,
    STRUCTURE,
    NotHumanoidError,
    RigBones,
    detect_humanoid,
    read_bone_name,
)
from motion_core.rotations import expmap_to_rotmat

# ---- one body, many conventions ------------------------------------------------------
HIPS, NECK_BASE, HEAD_BASE, CROWN = 1.0, 1.45, 1.57, 1.78
LEG = {  # left leg: the head of each role's bone
    "hip": (0.0, 0.0, 1.0), "upper_leg": (0.09, 0.0, 0.95), "lower_leg": (0.10, -0.01, 0.52),
    "foot": (0.10, 0.02, 0.09), "toes": (0.10, -0.11, 0.02), "toes_end": (0.10, -0.17, 0.02),
}
ARM = {  # left arm, T-pose
    "shoulder": (0.03, 0.0, 1.43), "upper_arm": (0.18, 0.01, 1.43),
    "lower_arm": (0.46, 0.02, 1.43), "hand": (0.71, 0.0, 1.43),
}
WRIST = np.array(ARM["hand"])
FINGERS = {"index": (-0.03, 0.09), "middle": (-0.01, 0.10), "ring": (0.01, 0.085),
           "pinky": (0.03, 0.07)}  # knuckles front to back across the palm, lengths
THUMB = [WRIST + (0.005, -0.005, 0), WRIST + (0.02, -0.02, -0.01), WRIST + (0.05, -0.06, -0.02),
         WRIST + (0.07, -0.09, -0.03)]  # the thumb points forward (-Y)

M = "mixamorig:"
CONVENTIONS = {
    # torso: (role, name) from the hips up; leg / arm: (role, name template), None for an
    # in-line extra; extras: (template, parent template, head, tail) on the left side.
    "mixamo": dict(
        torso=[("hips", M + "Hips"), ("spine", M + "Spine"), ("spine", M + "Spine1"),
               ("chest", M + "Spine2"), ("neck", M + "Neck"), ("head", M + "Head"),
               ("head_end", M + "HeadTop_End")],
        leg=[("upper_leg", M + "{Side}UpLeg"), ("lower_leg", M + "{Side}Leg"),
             ("foot", M + "{Side}Foot"), ("toes", M + "{Side}ToeBase"),
             ("toes_end", M + "{Side}Toe_End")],
        arm=[("shoulder", M + "{Side}Shoulder"), ("upper_arm", M + "{Side}Arm"),
             ("lower_arm", M + "{Side}ForeArm"), ("hand", M + "{Side}Hand")],
        thumb=[M + "{Side}HandThumb1", M + "{Side}HandThumb2", M + "{Side}HandThumb3"],
        fingers={d: [M + f"{{Side}}Hand{d.capitalize()}{k}" for k in (1, 2, 3)]
                 for d in FINGERS},
    ),
    "unity": dict(  # UpperLeg_L / LowerLeg_L / UpperArm_L / Chest
        torso=[("hips", "Hips"), ("spine", "Spine"), ("chest", "Chest"), ("neck", "Neck"),
               ("head", "Head")],
        leg=[("upper_leg", "UpperLeg_{S}"), ("lower_leg", "LowerLeg_{S}"), ("foot", "Foot_{S}"),
             ("toes", "Toes_{S}")],
        arm=[("shoulder", "Shoulder_{S}"), ("upper_arm", "UpperArm_{S}"),
             ("lower_arm", "LowerArm_{S}"), ("hand", "Hand_{S}")],
    ),
    "joints": dict(  # lHip / lKnee / lAnkle / pelvis_lowerback: bones named by their head joint
        torso=[("hips", "pelvis"), ("spine", "pelvis_lowerback"), ("chest", "torso"),
               ("neck", "neck"), ("head", "head")],
        leg=[("upper_leg", "{s}Hip"), ("lower_leg", "{s}Knee"), ("foot", "{s}Ankle"),
             ("toes", "{s}Toe")],
        arm=[("shoulder", "{s}Collar"), ("upper_arm", "{s}Shoulder"), ("lower_arm", "{s}Elbow"),
             ("hand", "{s}Wrist")],
    ),
    "gltf_game": dict(  # UpperLegL / LowerArmL / Torso_1, a ground root, no neck, no toes
        root=("Root", 0.0),
        torso=[("hips", "Hips"), ("spine", "Torso_1"), ("chest", "Torso_2"), ("head", "Head")],
        leg=[("upper_leg", "UpperLeg{S}"), ("lower_leg", "LowerLeg{S}"), ("foot", "Foot{S}")],
        arm=[("shoulder", "Shoulder{S}"), ("upper_arm", "UpperArm{S}"),
             ("lower_arm", "LowerArm{S}"), ("hand", "Hand{S}")],
    ),
    "spine_head": dict(  # Spine -> Head: no Spine1, no neck
        torso=[("hips", "Hips"), ("chest", "Spine"), ("head", "Head")],
        leg=[("upper_leg", "Thigh.{S}"), ("lower_leg", "Shin.{S}"), ("foot", "Foot.{S}"),
             ("toes", "Toe.{S}")],
        arm=[("upper_arm", "Arm.{S}"), ("lower_arm", "Forearm.{S}"), ("hand", "Hand.{S}")],
    ),
    "unreal": dict(
        root=("root", 0.0),
        torso=[("hips", "pelvis"), ("spine", "spine_01"), ("spine", "spine_02"),
               ("chest", "spine_03"), ("neck", "neck_01"), ("head", "head")],
        leg=[("upper_leg", "thigh_{s}"), ("lower_leg", "calf_{s}"), ("foot", "foot_{s}"),
             ("toes", "ball_{s}")],
        arm=[("shoulder", "clavicle_{s}"), ("upper_arm", "upperarm_{s}"),
             ("lower_arm", "lowerarm_{s}"), ("hand", "hand_{s}")],
        thumb=["thumb_01_{s}", "thumb_02_{s}", "thumb_03_{s}"],
        fingers={d: [f"{d}_0{k}_{{s}}" for k in (1, 2, 3)] for d in FINGERS},
        extras=[("upperarm_twist_01_{s}", "upperarm_{s}", ARM["upper_arm"], (0.32, 0.015, 1.43)),
                ("lowerarm_twist_01_{s}", "lowerarm_{s}", (0.6, 0.01, 1.43), WRIST),
                ("thigh_twist_01_{s}", "thigh_{s}", LEG["upper_leg"], (0.095, 0, 0.75)),
                ("calf_twist_01_{s}", "calf_{s}", (0.1, 0, 0.3), LEG["foot"]),
                ("ik_foot_{s}", "root", LEG["foot"], (0.1, 0.1, 0.09)),
                ("ik_hand_{s}", "root", ARM["hand"], (0.8, 0, 1.43))],
    ),
    "biped": dict(  # legs under Bip01 Spine, arms under Bip01 Neck, Finger0 is the thumb
        root=("Bip01", HIPS),
        torso=[("hips", "Bip01 Pelvis"), ("spine", "Bip01 Spine"), ("spine", "Bip01 Spine1"),
               ("chest", "Bip01 Spine2"), ("neck", "Bip01 Neck"), ("head", "Bip01 Head"),
               ("head_end", "Bip01 HeadNub")],
        legs_parent="Bip01 Spine", arms_parent="Bip01 Neck",
        leg=[("upper_leg", "Bip01 {S} Thigh"), ("lower_leg", "Bip01 {S} Calf"),
             ("foot", "Bip01 {S} Foot"), ("toes", "Bip01 {S} Toe0"),
             ("toes_end", "Bip01 {S} Toe0Nub")],
        arm=[("shoulder", "Bip01 {S} Clavicle"), ("upper_arm", "Bip01 {S} UpperArm"),
             ("lower_arm", "Bip01 {S} Forearm"), ("hand", "Bip01 {S} Hand")],
        thumb=["Bip01 {S} Finger0", "Bip01 {S} Finger01", "Bip01 {S} Finger0Nub"],
        fingers={"middle": ["Bip01 {S} Finger2", "Bip01 {S} Finger21", "Bip01 {S} Finger2Nub"],
                 "index": ["Bip01 {S} Finger1", "Bip01 {S} Finger11", "Bip01 {S} Finger1Nub"]},
    ),
    "cmu_asf": dict(
        torso=[("hips", "root"), ("spine", "lowerback"), ("spine", "upperback"),
               ("chest", "thorax"), ("neck", "lowerneck"), ("neck", "upperneck"),
               ("head", "head")],
        leg=[("hip", "{s}hipjoint"), ("upper_leg", "{s}femur"), ("lower_leg", "{s}tibia"),
             ("foot", "{s}foot"), ("toes", "{s}toes")],
        arm=[("shoulder", "{s}clavicle"), ("upper_arm", "{s}humerus"),
             ("lower_arm", "{s}radius"), ("hand", "{s}wrist")],
        thumb=["{s}thumb"],
        fingers={"middle": ["{s}hand", "{s}fingers"]},
        palm=True,
    ),
    "lafan": dict(
        torso=[("hips", "Hips"), ("spine", "Spine"), ("spine", "Spine1"), ("chest", "Spine2"),
               ("neck", "Neck"), ("head", "Head")],
        leg=[("upper_leg", "{Side}UpLeg"), ("lower_leg", "{Side}Leg"), ("foot", "{Side}Foot"),
             ("toes", "{Side}Toe")],
        arm=[("shoulder", "{Side}Shoulder"), ("upper_arm", "{Side}Arm"),
             ("lower_arm", "{Side}ForeArm"), ("hand", "{Side}Hand")],
    ),
    "gltf_sample": dict(
        torso=[("hips", "Hip"), ("spine", "Spine"), ("chest", "Chest"), ("neck", "Neck"),
               ("head", "Head")],
        leg=[("upper_leg", "Thigh.{S}"), ("lower_leg", "Shin.{S}"), ("foot", "Foot.{S}"),
             ("toes", "Toe.{S}")],
        arm=[("shoulder", "Shoulder.{S}"), ("upper_arm", "UpperArm.{S}"),
             ("lower_arm", "Forearm.{S}"), ("hand", "Hand.{S}")],
    ),
    "daz": dict(  # the legs hang off a pelvis bone under the hip; bend and twist bones in line
        torso=[("hips", "hip"), ("spine", "abdomenLower"), ("spine", "abdomenUpper"),
               ("spine", "chestLower"), ("chest", "chestUpper"), ("neck", "neckLower"),
               ("neck", "neckUpper"), ("head", "head")],
        pelvis="pelvis",
        leg=[("upper_leg", "{s}ThighBend"), (None, "{s}ThighTwist"), ("lower_leg", "{s}Shin"),
             ("foot", "{s}Foot"), ("toes", "{s}Toe")],
        arm=[("shoulder", "{s}Collar"), ("upper_arm", "{s}ShldrBend"), (None, "{s}ShldrTwist"),
             ("lower_arm", "{s}ForearmBend"), (None, "{s}ForearmTwist"), ("hand", "{s}Hand")],
        thumb=["{s}Thumb1", "{s}Thumb2", "{s}Thumb3"],
        fingers={"index": ["{s}Index1", "{s}Index2", "{s}Index3"],
                 "middle": ["{s}Mid1", "{s}Mid2", "{s}Mid3"]},
        extras=[("{s}Eye", "head", (0.03, -0.08, 1.66), (0.03, -0.1, 1.66)),
                ("{s}Pectoral", "chestUpper", (0.08, -0.1, 1.3), (0.08, -0.15, 1.3))],
    ),
    "rigify": dict(  # every torso bone is a "spine"
        torso=[("hips", "DEF-spine"), ("spine", "DEF-spine.001"), ("spine", "DEF-spine.002"),
               ("chest", "DEF-spine.003"), ("neck", "DEF-spine.004"), ("neck", "DEF-spine.005"),
               ("head", "DEF-spine.006")],
        leg=[("upper_leg", "DEF-thigh.{S}"), ("lower_leg", "DEF-shin.{S}"),
             ("foot", "DEF-foot.{S}"), ("toes", "DEF-toe.{S}")],
        arm=[("shoulder", "DEF-shoulder.{S}"), ("upper_arm", "DEF-upper_arm.{S}"),
             ("lower_arm", "DEF-forearm.{S}"), ("hand", "DEF-hand.{S}")],
        thumb=["DEF-thumb.01.{S}", "DEF-thumb.02.{S}", "DEF-thumb.03.{S}"],
        fingers={d: [f"DEF-f_{d}.0{k}.{{S}}" for k in (1, 2, 3)] for d in FINGERS},
        extras=[("DEF-pelvis.{S}", "DEF-spine", (0, 0, HIPS), (0.1, -0.05, 0.95))],
    ),
}
# Roles that only the names settle (the structure alone puts them elsewhere).
NAMED_ROLES = {"biped": {"hips", "chest", "spine", "neck"}}
# Required roles the names cannot confirm (Rigify calls every torso bone a spine).
UNCONFIRMED = {"rigify": {"hips", "head"}}


class Builder:
    def __init__(self):
        self.names, self.parents, self.heads, self.tails = [], [], [], []

    def bone(self, name, head, tail, parent=None):
        assert name not in self.names, name
        self.names.append(name)
        self.parents.append(-1 if parent is None else self.names.index(parent))
        self.heads.append(np.asarray(head, float))
        self.tails.append(np.asarray(tail, float))
        return name

    def chain(self, names, points, parent):
        """Bones from ``points[k]`` to ``points[k + 1]``. -> the last name"""
        for name, head, tail in zip(names, points[:-1], points[1:], strict=True):
            parent = self.bone(name, head, tail, parent)
        return parent

    def rig(self, names=None, **hints):
        return RigBones(tuple(names or self.names), np.array(self.parents),
                        np.array(self.heads), np.array(self.tails), **hints)


def sided(template: str, side: str) -> str:
    return template.format(Side=side.capitalize(), S=side[0].upper(), s=side[0])


def mirrored(points, side):
    return [np.array(p, float) * ((1.0, 1.0, 1.0) if side == "left" else (-1.0, 1.0, 1.0))
            for p in points]


def limb_points(roles, table, end):
    """Heads of a limb's bones by role (an in-line extra: halfway on), then the last tail."""
    points = [np.array(table[r], float) if r else None for r in roles] + [np.array(end, float)]
    for k, point in enumerate(points):
        if point is None:
            points[k] = 0.5 * (points[k - 1] + next(p for p in points[k + 1 :] if p is not None))
    return points


def torso_points(roles) -> list[float]:
    """Heights of the torso bones' heads, then the last tail: spine and chest evenly up to
    the neck base, neck bones up to the head's base, the head, an end site at the crown."""
    middle, necks = roles.count("spine") + roles.count("chest"), roles.count("neck")
    heights = [HIPS] + [HIPS + (NECK_BASE - HIPS) * (k + 1) / (middle + 1) for k in range(middle)]
    heights += [NECK_BASE + (HEAD_BASE - NECK_BASE) * k / necks for k in range(necks)]
    heights += [HEAD_BASE, CROWN] + ([CROWN + 0.05] if "head_end" in roles else [])
    return heights


def build(spec):
    """The rig of a convention and the bones each role should get (role -> names)."""
    b, expected = Builder(), {}
    parent = b.bone(spec["root"][0], (0, 0, spec["root"][1]), (0, 0.1, spec["root"][1])) if (
        "root" in spec) else None
    roles = [role for role, _ in spec["torso"]]
    heights = torso_points(roles)
    for (role, name), z, z_next in zip(spec["torso"], heights[:-1], heights[1:], strict=True):
        parent = b.bone(name, (0, 0, z), (0, 0, z_next), parent)
        expected[role] = (*expected.get(role, ()), name)
    hips, chest = expected["hips"][0], expected["chest"][0]
    if "pelvis" in spec:
        b.bone(spec["pelvis"], (0, 0, HIPS), (0, 0, HIPS - 0.1), hips)
    for side in ("left", "right"):
        for part, table, end in (("leg", LEG, None), ("arm", ARM, WRIST + (0.08, 0, 0))):
            roles = [role for role, _ in spec[part]]
            names = [sided(template, side) for _, template in spec[part]]
            if end is None:  # the toe tip, or the foot's end without toes
                end = np.add(LEG["toes_end"], (0, -0.04, 0)) if "toes_end" in roles else (
                    LEG["toes_end"] if "toes" in roles else LEG["toes"])
            parent = spec.get(f"{part}s_parent", spec.get("pelvis", hips) if part == "leg"
                              else chest)
            b.chain(names, mirrored(limb_points(roles, table, end), side), parent)
            expected |= {f"{side}.{r}": (n,) for r, n in zip(roles, names, strict=True) if r}
        hand = expected[f"{side}.hand"][0]
        for digit, templates in spec.get("fingers", {}).items():
            front, length = FINGERS[digit]
            knuckles = len(templates) - spec.get("palm", False)  # a palm bone from the wrist
            steps = [WRIST + (0.09 + length * k / knuckles, front, 0) for k in range(knuckles + 1)]
            steps = [WRIST + (0.01, front, 0)] * spec.get("palm", False) + steps
            b.chain([sided(t, side) for t in templates], mirrored(steps, side), hand)
        if "thumb" in spec:
            names = [sided(t, side) for t in spec["thumb"]]
            b.chain(names, mirrored(THUMB[: len(names) + 1], side), hand)
            expected[f"{side}.thumb"] = tuple(names)
        if "middle" in spec.get("fingers", {}):
            middle = tuple(sided(t, side) for t in spec["fingers"]["middle"])
            if spec.get("palm"):
                expected[f"{side}.finger_base"], middle = middle[:1], middle[1:]
            expected[f"{side}.finger"] = middle
        for template, parent_template, head, tail in spec.get("extras", ()):
            b.bone(sided(template, side), *mirrored([head, tail], side),
                   sided(parent_template, side))
    return b, expected


def meaningless(builder) -> list[str]:
    return [f"b{k:03d}" for k in np.random.default_rng(7).permutation(len(builder.names))]


# ---- names ------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "name, side, role",
    [
        # thigh / upleg / upperleg / femur / hip (a bone named by its head joint)
        ("mixamorig:LeftUpLeg", "left", "upper_leg"), ("thigh_l", "left", "upper_leg"),
        ("UpperLeg_L", "left", "upper_leg"), ("UpperLegR", "right", "upper_leg"),
        ("Bip01 L Thigh", "left", "upper_leg"), ("lfemur", "left", "upper_leg"),
        ("lHip", "left", "upper_leg"), ("lThighBend", "left", "upper_leg"),
        ("DEF-thigh.R", "right", "upper_leg"), ("Thigh.L", "left", "upper_leg"),
        ("leftupleg", "left", "upper_leg"), ("Left_Up_Leg", "left", "upper_leg"),
        # calf / shin / knee / lowerleg / tibia / leg
        ("calf_r", "right", "lower_leg"), ("Shin.L", "left", "lower_leg"),
        ("lKnee", "left", "lower_leg"), ("LowerLeg_L", "left", "lower_leg"),
        ("rtibia", "right", "lower_leg"), ("Armature|RightLeg", "right", "lower_leg"),
        ("Bip01 R Calf", "right", "lower_leg"), ("lShin", "left", "lower_leg"),
        # foot / ankle, toes / ball
        ("foot_l", "left", "foot"), ("lAnkle", "left", "foot"), ("FootL", "left", "foot"),
        ("ball_r", "right", "toes"), ("mixamorig1:LeftToeBase", "left", "toes"),
        ("ltoes", "left", "toes"), ("Bip01 L Toe0", "left", "toes"),
        ("LeftToe_End", "left", "toes_end"), ("Bip01 L Toe0Nub", "left", "toes_end"),
        # clavicle / collar / shoulder
        ("clavicle_l", "left", "shoulder"), ("lCollar", "left", "shoulder"),
        ("LeftShoulder", "left", "shoulder"), ("lclavicle", "left", "shoulder"),
        ("Bip01 R Clavicle", "right", "shoulder"), ("DEF-shoulder.L", "left", "shoulder"),
        # upper arm / arm / humerus / shldr
        ("upperarm_r", "right", "upper_arm"), ("UpperArm_L", "left", "upper_arm"),
        ("LeftArm", "left", "upper_arm"), ("lhumerus", "left", "upper_arm"),
        ("lShldrBend", "left", "upper_arm"), ("DEF-upper_arm.L", "left", "upper_arm"),
        ("Bip01 L UpperArm", "left", "upper_arm"), ("UpperArm.R", "right", "upper_arm"),
        # forearm / lower arm / elbow / radius
        ("lowerarm_l", "left", "lower_arm"), ("LowerArmL", "left", "lower_arm"),
        ("Forearm.L", "left", "lower_arm"), ("lradius", "left", "lower_arm"),
        ("lElbow", "left", "lower_arm"), ("lForearmBend", "left", "lower_arm"),
        ("Bip01 L Forearm", "left", "lower_arm"), ("RightForeArm", "right", "lower_arm"),
        # hand / wrist, digits
        ("hand_r", "right", "hand"), ("lwrist", "left", "hand"), ("lWrist", "left", "hand"),
        ("mixamorig:LeftHandThumb1", "left", "thumb"), ("Bip01 L Finger0", "left", "thumb"),
        ("Bip01 L Finger01", "left", "thumb"), ("lthumb", "left", "thumb"),
        ("LThumb", "left", "thumb"), ("thumb_01_l", "left", "thumb"),
        ("LeftHandIndex1", "left", "finger"), ("Bip01 L Finger2", "left", "finger"),
        ("DEF-f_middle.01.L", "left", "finger"), ("L_Wrist_End", "left", "finger"),
        ("LeftFingerBase", "left", "finger"), ("lCarpal2", "left", "finger"),
        ("LHipJoint", "left", "hip"), ("lhipjoint", "left", "hip"),
        # torso: pelvis / hips / hip / root, abdomen / chest / torso / spine / back / thorax
        ("mixamorig:Hips", "", "hips"), ("pelvis", "", "hips"), ("Hip", "", "hips"),
        ("Bip01 Pelvis", "", "hips"), ("root", "", "hips"), ("hip", "", "hips"),
        ("spine_01", "", "spine"), ("Spine1", "", "spine"), ("DEF-spine.003", "", "spine"),
        ("abdomenLower", "", "spine"), ("lowerback", "", "spine"), ("Torso_1", "", "spine"),
        ("pelvis_lowerback", "", "spine"), ("LowerBack", "", "spine"),
        ("Chest", "", "chest"), ("chestUpper", "", "chest"), ("thorax", "", "chest"),
        ("UpperChest", "", "chest"), ("neck_01", "", "neck"), ("lowerneck", "", "neck"),
        ("neckUpper", "", "neck"), ("Neck1", "", "neck"), ("head", "", "head"),
        ("Bip01 Head", "", "head"), ("mixamorig:HeadTop_End", "", "head_end"),
        ("Head_end", "", "head_end"), ("Bip01 HeadNub", "", "head_end"),
    ],
)
def test_bone_names_are_read_in_every_convention(name, side, role):
    reading = read_bone_name(name)
    assert (reading.side, reading.roles[:1]) == (side, (role,))


@pytest.mark.parametrize(
    "name", ["upperarm_twist_01_l", "lThighTwist", "ik_foot_l", "ik_hand_gun", "LeftArmRoll",
             "MCH-thigh_ik.L", "weapon_r", "LeftEye", "jaw", "Bip01", "chest_l", "b017"]
)
def test_helpers_and_unknown_bones_name_no_role(name):
    assert read_bone_name(name).roles == ()


# ---- names and structure together ------------------------------------------------------
@pytest.mark.parametrize("convention", sorted(CONVENTIONS))
def test_every_convention_maps_with_names_and_structure(convention):
    builder, expected = build(CONVENTIONS[convention])
    found = detect_humanoid(builder.rig())
    for role in expected:
        assert found.roles.get(role) == expected[role], (role, found.roles.get(role))
    assert set(REQUIRED_ROLES) <= set(found.roles)
    unconfirmed = {r for r in REQUIRED_ROLES if found.levels[r] != AGREE}
    named = NAMED_ROLES.get(convention, set())
    assert unconfirmed == UNCONFIRMED.get(convention, set()) | (named & set(REQUIRED_ROLES))
    assert all(found.levels[r] == NAMES for r in named)


@pytest.mark.parametrize("convention", sorted(CONVENTIONS))
def test_structure_alone_maps_the_same_bones(convention):
    """Meaningless names, the bones in another order, the rig in a Y-up armature space
    facing +Z: the same bones, except the roles only names can settle."""
    builder, _ = build(CONVENTIONS[convention])
    named = detect_humanoid(builder.rig())
    order = np.random.default_rng(3).permutation(len(builder.names))
    position = np.argsort(order)  # bone b moves to position[b]
    y_up = expmap_to_rotmat(np.array([-np.pi / 2, 0.0, 0.0]))  # Blender -> Y up, facing +Z
    labels = meaningless(builder)
    parents = np.array(builder.parents)[order]
    rig = RigBones(
        tuple(labels[b] for b in order),
        np.where(parents >= 0, position[parents], -1),
        np.array(builder.heads)[order] @ y_up.T,
        np.array(builder.tails)[order] @ y_up.T,
        up=y_up @ (0, 0, 1.0),
        forward=y_up @ (0, -1.0, 0),
    )
    alone = detect_humanoid(rig)
    back = dict(zip(labels, builder.names, strict=True))
    by_structure = {role: tuple(back[b] for b in bones) for role, bones in alone.roles.items()}
    skipped = NAMED_ROLES.get(convention, set())
    for role, bones in named.roles.items():
        if role not in skipped and role != "head_end":
            assert by_structure.get(role) == bones, role
    assert set(alone.levels.values()) == {STRUCTURE}
    assert "facing from the toes" in alone.notes


def test_canonical_joints_of_both_skeletons():
    builder, _ = build(CONVENTIONS["mixamo"])
    found = detect_humanoid(builder.rig())
    h36m, cmu = found.joints("h36m").joints, found.joints("cmu").joints
    assert {j: h36m[j] for j in ("Hips", "Spine", "Spine1", "Neck", "Head", "Head_end")} == {
        "Hips": M + "Hips", "Spine": M + "Spine", "Spine1": M + "Spine2", "Neck": M + "Neck",
        "Head": M + "Head", "Head_end": M + "HeadTop_End"}
    assert (h36m["L_Wrist_End"], h36m["L_Wrist_End_end"]) == (M + "LeftHandMiddle1",
                                                              M + "LeftHandMiddle2")
    assert (h36m["RightHandThumb"], h36m["RightHandThumb_end"]) == (M + "RightHandThumb1",
                                                                    M + "RightHandThumb2")
    assert {j: cmu.get(j) for j in ("LowerBack", "Spine", "Spine1", "Neck", "Neck1")} == {
        "LowerBack": M + "Spine", "Spine": M + "Spine1", "Spine1": M + "Spine2", "Neck": None,
        "Neck1": M + "Neck"}
    assert "LHipJoint" not in cmu and "LeftFingerBase" not in cmu
    assert cmu["LeftHandIndex1"] == M + "LeftHandMiddle1" and cmu["LThumb"] == M + "LeftHandThumb1"
    assert set(REQUIRED_JOINTS["h36m"]) <= set(h36m) and set(REQUIRED_JOINTS["cmu"]) <= set(cmu)
    # CMU's hip joints, two neck bones and a palm bone at the wrist (ASF names)
    asf = detect_humanoid(build(CONVENTIONS["cmu_asf"])[0].rig()).joints("cmu").joints
    assert {j: asf[j] for j in ("LHipJoint", "Neck", "Neck1", "LeftFingerBase",
                                "LeftHandIndex1", "LThumb")} == {
        "LHipJoint": "lhipjoint", "Neck": "lowerneck", "Neck1": "upperneck",
        "LeftFingerBase": "lhand", "LeftHandIndex1": "lfingers", "LThumb": "lthumb"}


def test_required_joints_are_the_hips_chest_head_and_limbs():
    assert REQUIRED_JOINTS["h36m"] == (
        "Hips", "Spine1", "Head", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftArm", "LeftForeArm",
        "LeftHand", "RightUpLeg", "RightLeg", "RightFoot", "RightArm", "RightForeArm",
        "RightHand")
    assert set(REQUIRED_JOINTS["cmu"]) == set(REQUIRED_JOINTS["h36m"])


# ---- what only names, or only the caller, can tell -----------------------------------
def arms_up(builder):
    """The same rig with both arms pointing straight up from the neck base: they coincide."""
    heads, tails = np.array(builder.heads), np.array(builder.tails)
    for k, name in enumerate(builder.names):
        if any(word in name for word in ("Shoulder", "Arm", "Hand")):
            for points in (heads, tails):
                points[k] = (0.0, 0.0, NECK_BASE + abs(points[k][0]))
    builder.heads, builder.tails = list(heads), list(tails)
    return builder


def test_coincident_arms_take_their_sides_from_names_or_are_a_guess():
    builder, expected = build(CONVENTIONS["lafan"])
    arms_up(builder)
    named = detect_humanoid(builder.rig())
    assert named.roles["left.hand"] == expected["left.hand"] and named.levels["left.hand"] == NAMES
    assert named.levels["left.upper_leg"] == AGREE
    alone = detect_humanoid(builder.rig(names=meaningless(builder)))
    assert {alone.levels[f"{s}.{r}"] for s in ("left", "right") for r in ("hand", "upper_arm")} == {
        GUESS}
    assert any("arms coincide" in note for note in alone.notes)
    sides = {alone.roles["left.hand"], alone.roles["right.hand"]}
    labels = dict(zip(builder.names, meaningless(builder), strict=True))
    assert sides == {(labels[expected["left.hand"][0]],), (labels[expected["right.hand"][0]],)}


def test_facing_falls_back_on_the_callers_forward():
    """Feet pointing straight down and straight legs tell no facing: the caller's forward
    decides which side is left, and the mapping says so."""
    builder, expected = build(CONVENTIONS["gltf_game"])
    for k, name in enumerate(builder.names):
        if name.startswith("Foot"):
            builder.tails[k] = builder.heads[k] - (0, 0, 0.08)
        if name.startswith(("UpperLeg", "LowerLeg")):
            builder.heads[k][1] = builder.tails[k][1] = 0.0
    labels = meaningless(builder)
    back = dict(zip(labels, builder.names, strict=True))
    facing = detect_humanoid(builder.rig(names=labels))
    assert back[facing.roles["left.foot"][0]] == expected["left.foot"][0]
    assert any(note.startswith("facing assumed: world -Y") for note in facing.notes)
    turned = detect_humanoid(builder.rig(names=labels, forward=(0, 1.0, 0)))
    assert back[turned.roles["left.foot"][0]] == expected["right.foot"][0]


# ---- refusals ---------------------------------------------------------------------------
def quadruped() -> RigBones:
    """Hind legs under the pelvis, a horizontal spine forward to the chest, front legs
    and a neck there, a tail behind."""
    b = Builder()
    b.bone("pelvis", (0, 0.4, 0.6), (0, 0.2, 0.6))
    b.chain(["spine1", "spine2", "chest"], [(0, 0.2 - 0.2 * k, 0.6) for k in range(4)], "pelvis")
    b.chain(["neck", "head"], [(0, -0.4, 0.6), (0, -0.55, 0.8), (0, -0.7, 0.85)], "chest")
    b.chain(["tail1", "tail2", "tail3"], [(0, 0.4 + 0.15 * k, 0.6) for k in range(4)], "pelvis")
    for x, side in ((0.1, "L"), (-0.1, "R")):
        for y, parent, part in ((0.4, "pelvis", "hind"), (-0.4, "chest", "front")):
            points = [(x, y, 0.6), (x, y - 0.05, 0.35), (x, y + 0.03, 0.12), (x, y - 0.05, 0.02),
                      (x, y - 0.1, 0.0)]
            b.chain([f"{part}_{k}.{side}" for k in range(4)], points, parent)
    return b.rig()


def chain() -> RigBones:
    b = Builder()
    b.chain([f"bone{k}" for k in range(8)], [(0, 0, 0.2 * k) for k in range(9)], None)
    return b.rig()


def one_legged() -> RigBones:
    builder, _ = build(CONVENTIONS["lafan"])
    keep = [k for k, n in enumerate(builder.names) if not n.startswith("Right") or "Leg" not in n
            and "Foot" not in n and "Toe" not in n]
    index = {old: new for new, old in enumerate(keep)}
    parents = [index.get(builder.parents[k], -1) for k in keep]
    return RigBones(tuple(builder.names[k] for k in keep), np.array(parents),
                    np.array(builder.heads)[keep], np.array(builder.tails)[keep])


@pytest.mark.parametrize(
    "rig, reason",
    [(quadruped, "do not hang down from the spine .* a quadruped"), (chain, "no pair of limbs"),
     (one_legged, "only one pair of limbs")],
    ids=["quadruped", "chain", "one leg"],
)
def test_non_humanoids_are_refused_saying_why(rig, reason):
    with pytest.raises(NotHumanoidError, match=f"not a humanoid: .*{reason}"):
        detect_humanoid(rig())


def test_bad_bone_arrays_are_refused():
    with pytest.raises(ValueError, match="one parent, head and tail per bone"):
        RigBones(("a", "b"), np.array([-1]), np.zeros((2, 3)), np.ones((2, 3)))
    with pytest.raises(ValueError, match="parent index is out of range"):
        RigBones(("a",), np.array([3]), np.zeros((1, 3)), np.ones((1, 3)))


# ---- feet (hands) the rig parents elsewhere -------------------------------------------
def game_rig_with_detached_feet(foot_offset=(0.0, 0.0, 0.0), detached_hands=False) -> Builder:
    """Built like Quaternius' characters (glTF: every bone a point): Bone (ground) -> Body ->
    Hips -> Abdomen -> Torso -> Neck -> Head, the arms under Torso (the thumb off the
    forearm), two-bone legs under Body, and the feet and pole targets children of Bone."""
    b = Builder()

    def point(name, head, parent, tail=(0, 0, 0.01)):
        return b.bone(name, head, np.add(head, tail), parent)

    parent = point("Bone", (0, 0, 0), None)
    body = point("Body", (0, -0.11, 2.12), parent)
    parent = body
    for name, head in (("Hips", (0, 0, 1.96)), ("Abdomen", (0, 0.08, 2.34)),
                       ("Torso", (0, 0.08, 3.11)), ("Neck", (0, 0.02, 3.8)),
                       ("Head", (0, 0.01, 4.12))):
        parent = point(name, head, parent)
    for side in ("left", "right"):
        s = side[0].upper()
        arm = mirrored([(0.32, 0.13, 3.49), (0.63, 0.13, 3.71), (1.64, 0.22, 3.65),
                        (2.73, 0.24, 3.7), (2.99, 0.23, 3.7), (3.15, 0.23, 3.7)], side)
        parent = "Torso"
        for name, head in zip(("Shoulder", "UpperArm", "LowerArm"), arm[:3], strict=True):
            parent = point(f"{name}.{s}", head, parent)
        hand = point(f"Hand.{s}" if detached_hands else f"Palm.{s}", arm[3],
                     "Bone" if detached_hands else parent)
        point(f"Fingers.{s}", arm[5], point(f"MiddleHand.{s}", arm[4], hand))
        thumb = mirrored([(2.52, 0.02, 3.63), (2.62, -0.12, 3.54)], side)
        # A detached hand carries its thumb, leaving the forearm childless.
        point(f"Thumb2.{s}", thumb[1],
              point(f"Thumb.{s}", thumb[0], hand if detached_hands else parent))
        leg = mirrored([(0.53, 0.07, 1.74), (0.53, -0.05, 0.8), np.add((0.53, 0.14, 0.02),
                                                                       foot_offset)], side)
        point(f"LowerLeg.{s}", leg[1], point(f"UpperLeg.{s}", leg[0], body))
        point(f"Foot.{s}", leg[2], "Bone", tail=(0, -0.01, 0))  # IK-driven, off the root
        point(f"PoleTarget.{s}", mirrored([(0.52, -1.05, 0.71)], side)[0], "Bone")
    return b


def test_feet_parented_to_the_root_end_their_two_bone_legs():
    found = detect_humanoid(game_rig_with_detached_feet().rig())
    for side, s in (("left", "L"), ("right", "R")):
        assert {role: found.roles.get(f"{side}.{role}") for role in (
            "upper_leg", "lower_leg", "foot", "shoulder", "upper_arm", "lower_arm", "hand")} == {
            "upper_leg": (f"UpperLeg.{s}",), "lower_leg": (f"LowerLeg.{s}",),
            "foot": (f"Foot.{s}",), "shoulder": (f"Shoulder.{s}",),
            "upper_arm": (f"UpperArm.{s}",), "lower_arm": (f"LowerArm.{s}",),
            "hand": (f"Palm.{s}",)}
        assert f"Foot.{s} ends LowerLeg.{s}'s limb" in " ".join(found.notes)
        assert found.levels[f"{side}.foot"] == AGREE
    assert (found.roles["hips"], found.roles["chest"], found.roles["head"]) == (
        ("Body",), ("Torso",), ("Head",))
    assert set(REQUIRED_JOINTS["h36m"]) <= set(found.joints("h36m").joints)


def test_hands_parented_to_the_root_end_their_arms():
    found = detect_humanoid(game_rig_with_detached_feet(detached_hands=True).rig())
    assert (found.roles["left.lower_arm"], found.roles["left.hand"]) == (
        ("LowerArm.L",), ("Hand.L",))
    assert found.roles["right.hand"] == ("Hand.R",)
    assert "Hand.R ends LowerArm.R's limb" in " ".join(found.notes)


def test_a_foot_away_from_the_lower_legs_end_is_not_taken():
    """A foot named so but half a leg off where the lower leg ends stays apart: the
    two-bone legs are then no limbs and the rig is refused."""
    with pytest.raises(NotHumanoidError, match="only one pair of limbs"):
        detect_humanoid(game_rig_with_detached_feet(foot_offset=(0.0, 0.5, 0.0)).rig())
