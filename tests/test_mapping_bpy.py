"""Bone mapping on the real bpy module (Blender 5.0, and 4.2 with -m bpy).

Generated rigs whose bones all get meaningless names map to the same bones as the
named rigs; a quadruped and a plain chain are refused; extra twist, IK, pole, face,
finger and prop bones leave the real limbs mapped; the mapping and its confidence
are stored on the armature and stay editable; the panel shows them.
"""

import types

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

import blender_addon  # noqa: E402
from blender_addon import mapping, panels, rig  # noqa: E402
from motion_core.humanoid import AGREE, GUESS, REQUIRED_JOINTS, STRUCTURE  # noqa: E402
from motion_core.skeleton import CMU, H36M  # noqa: E402
from sample_rigs.rigs import build_rig  # noqa: E402

M = "mixamorig:"
VARIANTS = [(H36M, names, rest) for names in ("canonical", "mixamo", "rigify")
            for rest in ("zero", "t", "a")] + [(CMU, "canonical", r) for r in ("zero", "t", "a")]
# Object rotations (Euler XYZ): upright, turned, lying on its back.
ROTATIONS = {"zero": (0.0, 0.0, 0.0), "t": (0.0, 0.0, 1.2), "a": (np.pi / 2, 0.0, 0.3)}


@pytest.fixture(autouse=True)
def scene():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    return bpy.context.scene


def preset(skeleton, names, prefix=""):
    return {j: prefix + b for j, b in mapping.PRESETS[skeleton.name][names].items() if b}


def anonymise(obj, seed=0) -> dict[str, str]:
    """Name every bone b000, b001, ... in random order. -> {new name: old name}"""
    bones = list(obj.data.bones)
    order = np.random.default_rng(seed).permutation(len(bones))
    old = [bone.name for bone in bones]
    for bone, k in zip(bones, order, strict=True):
        bone.name = f"b{k:03d}"
    return {f"b{k:03d}": name for name, k in zip(old, order, strict=True)}


def mirrored_arms(joints: dict, skeleton) -> dict:
    """The same mapping with the left and right arms' bones swapped."""
    swap = {"left_arm": "right_arm", "right_arm": "left_arm"}
    by_part = {(skeleton.part_of_joint[skeleton.index(j)], j) for j in skeleton.joint_names}
    arm_joints = {j for part, j in by_part if part in swap}

    def other_side(joint):
        for a, b in (("Left", "Right"), ("L_", "R_"), ("LThumb", "RThumb")):
            if a in joint:
                return joint.replace(a, b)
            if b in joint:
                return joint.replace(b, a)
        raise AssertionError(joint)

    return {(other_side(j) if j in arm_joints else j): bone for j, bone in joints.items()}


# ---- structure alone maps the generated rigs --------------------------------------------
@pytest.mark.parametrize("skeleton, names, rest", VARIANTS,
                         ids=[f"{s.name}-{n}-{r}" for s, n, r in VARIANTS])
def test_generated_rigs_map_to_the_same_bones_without_names(skeleton, names, rest):
    named = build_rig(skeleton, names=names, rest=rest, rotation=ROTATIONS[rest])
    expected = preset(skeleton, names)
    assert mapping.detect_mapping(named.data, skeleton.name).joints == expected
    anonymous = build_rig(skeleton, names=names, rest=rest, rotation=ROTATIONS[rest], name="anon")
    back = anonymise(anonymous)
    found = mapping.detect_mapping(anonymous.data, skeleton.name)
    joints = {joint: back[bone] for joint, bone in found.joints.items()}
    arms = [j for j in REQUIRED_JOINTS[skeleton.name] if "Arm" in j or "Hand" in j]
    if skeleton is H36M and rest == "zero":  # both arms point straight up, one on the other
        assert joints in (expected, mirrored_arms(expected, skeleton))
        assert {found.levels[j] for j in arms} == {GUESS}
        assert any("arms coincide" in note for note in found.notes)
    else:
        assert joints == expected
        assert set(found.levels.values()) == {STRUCTURE}


@pytest.mark.parametrize("skeleton", [H36M, CMU], ids=["h36m", "cmu"])
def test_the_skeleton_is_the_preferred_one_unless_a_stored_mapping_says_otherwise(skeleton):
    obj = build_rig(skeleton, rest="t")
    anonymise(obj)
    other = "cmu" if skeleton is H36M else "h36m"
    assert mapping.skeleton_for(obj.data, preferred=other) == other  # any humanoid maps both
    mapping.mapping_for(obj.data, skeleton.name)  # a stored, complete mapping wins
    assert mapping.skeleton_for(obj.data, preferred=other) == skeleton.name


# ---- refusals ------------------------------------------------------------------------
def armature_of(name, bones):
    """An armature from (name, head, tail, parent name) tuples."""
    data = bpy.data.armatures.new(name)
    obj = bpy.data.objects.new(name, data)
    bpy.context.scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = obj
    bpy.ops.object.mode_set(mode="EDIT")
    for bone, head, tail, parent in bones:
        edit = data.edit_bones.new(bone)
        edit.head, edit.tail = head, tail
        if parent:
            edit.parent = data.edit_bones[parent]
    bpy.ops.object.mode_set(mode="OBJECT")
    return obj


def quadruped():
    bones = [("pelvis", (0, 0.4, 0.6), (0, 0.2, 0.6), None),
             ("spine", (0, 0.2, 0.6), (0, -0.4, 0.6), "pelvis"),
             ("neck", (0, -0.4, 0.6), (0, -0.55, 0.8), "spine"),
             ("head", (0, -0.55, 0.8), (0, -0.7, 0.85), "neck"),
             ("tail", (0, 0.4, 0.6), (0, 0.7, 0.5), "pelvis")]
    for x, side in ((0.1, "L"), (-0.1, "R")):
        for y, parent, part in ((0.4, "pelvis", "hind"), (-0.4, "spine", "front")):
            points = [(x, y, 0.6), (x, y - 0.05, 0.35), (x, y + 0.03, 0.12), (x, y - 0.05, 0.02),
                      (x, y - 0.1, 0.0)]
            names = [f"{part}{k}.{side}" for k in range(4)]
            bones += [(name, points[k], points[k + 1], names[k - 1] if k else parent)
                      for k, name in enumerate(names)]
    return armature_of("dog", bones)


def chain():
    return armature_of("chain", [(f"bone{k}", (0, 0, 0.2 * k), (0, 0, 0.2 * k + 0.2),
                                  f"bone{k - 1}" if k else None) for k in range(8)])


@pytest.mark.parametrize("make, reason", [(quadruped, "quadruped"), (chain, "no pair of limbs")],
                         ids=["quadruped", "chain"])
def test_non_humanoids_are_refused(make, reason):
    obj = make()
    with pytest.raises(mapping.MappingError, match=f"cannot map the bones of .*{reason}"):
        mapping.detect_mapping(obj.data, "h36m")
    with pytest.raises(mapping.MappingError, match="not a humanoid"):
        rig.bind(obj, H36M)
    with pytest.raises(mapping.MappingError, match="not a humanoid"):
        mapping.skeleton_for(obj.data, preferred="h36m")
    assert mapping.PROPERTY not in obj.data


# ---- extra bones ---------------------------------------------------------------------
def add_extras(obj):
    """Twist bones on the limbs, a ground root with IK and pole targets, three more fingers
    per hand (the middle one the longest), eyes and a jaw, a sword in the right hand."""
    bpy.context.view_layer.objects.active = obj
    bpy.ops.object.mode_set(mode="EDIT")
    edit = obj.data.edit_bones

    def bone(name, head, tail, parent):
        new = edit.new(name)
        new.head, new.tail = tuple(head), tuple(tail)
        new.parent = edit[parent] if parent else None
        return new

    def ends(name):
        return np.array(edit[M + name].head), np.array(edit[M + name].tail)

    bone("Root", (0, 0, -0.95), (0, 0.3, -0.95), None)
    edit[M + "Hips"].parent = edit["Root"]
    for side, sign in (("Left", 1.0), ("Right", -1.0)):
        (arm, elbow), (_, wrist), (knee, _) = ends(side + "Arm"), ends(side + "ForeArm"), ends(
            side + "Leg")
        hip, ankle = ends(side + "UpLeg")[0], ends(side + "Foot")[0]
        bone(f"{M}{side}ArmTwist", arm, (arm + elbow) / 2, f"{M}{side}Arm")
        bone(f"{M}{side}ForeArmTwist", (elbow + wrist) / 2, wrist, f"{M}{side}ForeArm")
        bone(f"{M}{side}UpLegTwist", hip, (hip + knee) / 2, f"{M}{side}UpLeg")
        bone(f"IK_{side}Foot", ankle, ankle + (0, 0.15, 0), "Root")
        bone(f"Pole_{side}Knee", knee + (0, -0.4, 0), knee + (0, -0.5, 0), "Root")
        bone(f"IK_{side}Hand", wrist, wrist + (sign * 0.1, 0, 0), "Root")
        along = np.array((sign, 0.0, 0.0))
        for finger, back, length in (("Middle", 0.015, 0.04), ("Ring", 0.03, 0.035),
                                     ("Pinky", 0.045, 0.03)):
            parent = f"{M}{side}Hand"
            start = wrist + 0.1 * along + (0, back, 0)
            for k in range(1, 4):
                parent = bone(f"{M}{side}Hand{finger}{k}", start + length * (k - 1) * along,
                              start + length * k * along, parent).name
        eye = ends("Head")[0] + (sign * 0.03, -0.08, 0.06)
        bone(f"{M}{side}Eye", eye, eye + (0, -0.02, 0), M + "Head")
    head = ends("Head")[0]
    bone(f"{M}Jaw", head, head + (0, -0.1, -0.05), M + "Head")
    wrist = ends("RightHand")[0]
    bone("Sword", wrist, wrist + (0, -0.9, 0), M + "RightHand")
    bpy.ops.object.mode_set(mode="OBJECT")
    return obj


def test_extra_bones_leave_the_real_limbs_mapped():
    plain = build_rig(H36M, names="mixamo", prefix=M, rest="t")
    expected = mapping.detect_mapping(plain.data, "h36m").joints
    crowded = add_extras(build_rig(H36M, names="mixamo", prefix=M, rest="t", name="crowded"))
    found = mapping.detect_mapping(crowded.data, "h36m")
    longest = {"L_Wrist_End": M + "LeftHandMiddle1", "L_Wrist_End_end": M + "LeftHandMiddle2",
               "R_Wrist_End": M + "RightHandMiddle1", "R_Wrist_End_end": M + "RightHandMiddle2"}
    assert found.joints == expected | longest
    assert all(found.levels[j] == AGREE for j in REQUIRED_JOINTS["h36m"])
    back = anonymise(crowded, seed=1)
    alone = mapping.detect_mapping(crowded.data, "h36m")
    assert {j: back[b] for j, b in alone.joints.items()} == found.joints


# ---- storage, editing, the panel ---------------------------------------------------------
def test_the_mapping_and_its_confidence_are_stored_and_editable():
    obj = build_rig(H36M, names="rigify", rest="a")
    bpy.context.view_layer.objects.active = obj
    detected = mapping.detect_mapping(obj.data, "h36m")
    assert mapping.stored_mapping(obj.data, "h36m") is None  # detection alone stores nothing
    mapping.set_joint_bone(obj.data, "h36m", "LeftHandThumb", None)  # edits the detected one
    levels, notes = mapping.stored_confidence(obj.data, "h36m")
    assert mapping.stored_mapping(obj.data, "h36m") == {
        j: b for j, b in detected.joints.items() if j != "LeftHandThumb"}
    assert levels["Hips"] == STRUCTURE and levels["LeftHand"] == AGREE
    assert "facing from the toes" in notes
    blender_addon.register()
    try:
        result = bpy.ops.motion.set_joint_bone(skeleton="h36m", joint="LeftHandThumb",
                                               bone="DEF-thumb.01.L")
    finally:
        blender_addon.unregister()
    assert result == {"FINISHED"}
    assert mapping.stored_confidence(obj.data, "h36m")[0]["LeftHandThumb"] == mapping.USER
    assert mapping.mapping_for(obj.data, "h36m") == detected.joints
    obj.data.bones["DEF-hand.L"].name = "renamed"  # the stored mapping still wins
    with pytest.raises(mapping.MappingError, match="no bones named DEF-hand.L"):
        rig.bind(obj, H36M)


ICONS = set(bpy.types.UILayout.bl_rna.functions["label"].parameters["icon"].enum_items.keys())


class Layout:
    """Records what a panel draws; checks icon names against Blender's."""

    def __init__(self, drawn):
        self.drawn, self.enabled = drawn, True

    def box(self):
        return self

    def row(self, align=False):
        return Layout(self.drawn)

    column = row

    def label(self, text="", icon="NONE"):
        assert icon in ICONS, icon
        self.drawn.append(("label", text, icon))

    def operator(self, idname, text="", icon="NONE"):
        assert icon in ICONS, icon
        button = types.SimpleNamespace()
        self.drawn.append(("operator", idname, button, self.enabled))
        return button


def draw(obj) -> list:
    drawn = []
    panels._mapping_status(Layout(drawn), obj, "AUTO")
    panels.VIEW3D_PT_motion_bone_mapping.draw(types.SimpleNamespace(layout=Layout(drawn)),
                                              bpy.context)
    return drawn


def test_the_panel_shows_the_mapping_and_how_sure_it_is():
    blender_addon.register()
    try:
        obj = build_rig(H36M, names="mixamo", prefix=M, rest="t")
        bpy.context.view_layer.objects.active = obj
        obj.data.bones.active = obj.data.bones[M + "LeftHand"]
        texts = [item[1] for item in draw(obj) if item[0] == "label"]
        assert "Skeleton: h36m, detected mapping" in texts
        assert "15 required joints: 15 names+structure" in texts
        assert M + "Spine2" in texts and M + "HeadTop_End" in texts
        buttons = [item for item in draw(obj) if item[0] == "operator"]
        picks = [b for b in buttons if b[2].bone]
        assert len(picks) == len(H36M.joint_names) == len(buttons) // 2
        assert {b[2].bone for b in picks} == {M + "LeftHand"} and all(b[3] for b in picks)
        mapping.mapping_for(obj.data, "h36m")
        assert "Skeleton: h36m, stored mapping" in [i[1] for i in draw(obj) if i[0] == "label"]
        dog = quadruped()
        texts = [item[1] for item in draw(dog) if item[0] == "label"]
        assert "No bone mapping" in texts and any("quadruped" in t for t in texts)
        picks = [item for item in draw(dog) if item[0] == "operator" and item[2].bone]
        assert picks == []  # no active bone to pick
    finally:
        blender_addon.unregister()
