"""Armature <-> canonical skeleton on the real bpy module (Blender 5.0, and 4.2 with -m bpy).

Rigs come from ``sample_rigs``; takes are the first 60 frames (25 Hz) of S5
walking_1 and of CMU's test walking_1.
"""

import re

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from blender_addon import actions, mapping, rig  # noqa: E402
from motion_core import retarget  # noqa: E402
from motion_core.datasets import cmu_take, h36m_take, load_take  # noqa: E402
from motion_core.kinematics import CANONICAL_TO_BLENDER as C  # noqa: E402
from motion_core.kinematics import (  # noqa: E402
    canonical_to_blender,
    forward_kinematics,
    forward_kinematics_with_rotations,
)
from motion_core.motion import CanonicalMotion  # noqa: E402
from motion_core.retarget import ROTATION_MODES, resample_motion  # noqa: E402
from motion_core.rotations import expmap_to_rotmat, geodesic_angle  # noqa: E402
from motion_core.skeleton import CMU, H36M  # noqa: E402
from motion_core.timing import ModelClock  # noqa: E402
from sample_rigs.bvh import write_bvh  # noqa: E402
from sample_rigs.rigs import build_rig, key_take  # noqa: E402

FRAMES = 60
TAKES = {"h36m": h36m_take(5, "walking", 1), "cmu": cmu_take("test", "walking", 1)}
SKELETONS = {"h36m": H36M, "cmu": CMU}
LAYERED = bpy.app.version >= (4, 4, 0)  # slotted, layered actions


@pytest.fixture(scope="module")
def takes(data_root):
    return {name: load_take(take, data_root)[:FRAMES] for name, take in TAKES.items()}


@pytest.fixture(autouse=True)
def fresh_scene(scene):
    """Every test here starts from the empty 25 fps scene (conftest's ``scene``)."""
    return scene


def max_angle(expmaps_a, expmaps_b) -> float:
    return float(geodesic_angle(expmap_to_rotmat(expmaps_a), expmap_to_rotmat(expmaps_b)).max())


def joint_heads(obj, skeleton, frames, joints=None):
    """World heads of the bones named after the joints (or mapped by ``joints``), at
    scene ``frames``. -> (T, J, 3), NaN where a joint has no bone."""
    names = [pb.name for pb in obj.pose.bones]
    joints = joints or {j: j for j in skeleton.joint_names if j in names}
    index = [names.index(joints[j]) if j in joints else -1 for j in skeleton.joint_names]
    out = np.full((len(frames), skeleton.num_joints, 3), np.nan)
    buffer = np.empty(len(names) * 3, dtype=np.float32)
    for t, frame in enumerate(frames):
        bpy.context.scene.frame_set(int(frame))
        obj.pose.bones.foreach_get("head", buffer)
        world = np.array(obj.matrix_world)
        heads = buffer.reshape(-1, 3) @ world[:3, :3].T + world[:3, 3]
        for j, b in enumerate(index):
            if b >= 0:
                out[t, j] = heads[b]
    return out


def world_fk(binding, motion):
    """The world positions a binding puts canonical motion at. -> (T, J, 3) metres."""
    return canonical_to_blender(
        forward_kinematics(motion.frames, binding.skeleton), binding.rig_scale
    )


# ---- exactness on the zero-pose rigs -------------------------------------------------
@pytest.mark.parametrize("name", ["h36m", "cmu"])
def test_zero_pose_rig_reads_back_the_data(takes, name):
    frames, skeleton = takes[name], SKELETONS[name]
    obj = build_rig(skeleton)
    key_take(obj, frames)
    read = rig.read_motion(obj, rig.bind(obj, skeleton), np.arange(1, FRAMES + 1), 25.0)
    per_joint = geodesic_angle(
        expmap_to_rotmat(read.expmaps), expmap_to_rotmat(frames[:, 3:].reshape(FRAMES, -1, 3))
    )
    assert per_joint.shape == (FRAMES, skeleton.num_joints) and per_joint.max() <= 1e-4
    np.testing.assert_allclose(read.root_positions, frames[:, :3], atol=1e-2)  # mm


@pytest.mark.parametrize("name", ["h36m", "cmu"])
def test_bone_heads_match_forward_kinematics(takes, name):
    frames, skeleton = takes[name], SKELETONS[name]
    obj = build_rig(skeleton)
    key_take(obj, frames)
    picked = np.array([1, 17, 40, 60])
    heads = joint_heads(obj, skeleton, picked)
    expected = canonical_to_blender(forward_kinematics(frames[picked - 1], skeleton))
    np.testing.assert_allclose(heads, expected, atol=1e-4)


# ---- rest-pose independence ----------------------------------------------------------
@pytest.mark.parametrize("name", ["h36m", "cmu"])
@pytest.mark.parametrize("rest", ["t", "a"])
def test_t_and_a_pose_rigs_give_the_same_motion(takes, name, rest):
    frames, skeleton = takes[name], SKELETONS[name]
    picked = np.array([1, 25, 60])
    zero = build_rig(skeleton, name="zero")
    key_take(zero, frames)
    zero_heads = joint_heads(zero, skeleton, picked)

    keyed = build_rig(skeleton, rest=rest, name="keyed")  # keyed from the known rest pose
    key_take(keyed, frames)
    np.testing.assert_allclose(joint_heads(keyed, skeleton, picked), zero_heads, atol=1e-4)
    read = rig.read_motion(keyed, rig.bind(keyed, skeleton), np.arange(1, FRAMES + 1), 25.0)
    assert max_angle(read.expmaps, frames[:, 3:].reshape(FRAMES, -1, 3)) <= 1e-4

    written = build_rig(skeleton, rest=rest, name="written")  # written through the binding
    binding = rig.bind(written, skeleton)
    actions.assign(written, rig.write_motion(written, binding, read, cut_frame=1))
    np.testing.assert_allclose(joint_heads(written, skeleton, picked), zero_heads, atol=1e-4)
    again = rig.read_motion(written, binding, np.arange(1, FRAMES + 1), 25.0)
    assert max_angle(again.expmaps, read.expmaps) <= 1e-4


# ---- round trips ---------------------------------------------------------------------
@pytest.mark.parametrize("fps, fps_base", [(24, 1.0), (25, 1.0), (30, 1.0), (30, 1.001), (60, 1.0)])
def test_round_trip_every_rotation_mode_on_a_moved_rig(takes, scene, fps, fps_base):
    """A-pose rig, bones cycling through all eight rotation modes, object moved,
    turned and scaled; the take keyed as the user's action, then its later part
    written back from the cut as a prediction."""
    scene.render.fps, scene.render.fps_base = fps, fps_base
    frames = takes["h36m"]
    obj = build_rig(
        H36M, rest="a", rotation_mode=ROTATION_MODES, location=(1.0, -2.0, 0.5),
        rotation=(0.3, -0.2, 2.5), scale=1.7,
    )
    user_action = key_take(obj, frames)
    binding = rig.bind(obj, H36M)
    cut, scene_fps = 20, fps / fps_base
    # the user's motion from the cut on, read at 25 Hz: world-frame canonical motion
    prediction = rig.read_motion(obj, binding, cut + np.arange(30) * scene_fps / 25, 25.0)
    action = rig.write_motion(obj, binding, prediction, cut)
    keys = np.arange(cut, np.floor(cut + 29 * scene_fps / 25 + 1e-9) + 1)
    expected = resample_motion(prediction, np.arange(30), (keys - cut) * 25 / scene_fps, scene_fps)

    user_at_cut = {
        fc.data_path + str(fc.array_index): fc.evaluate(cut) for fc in fcurves(user_action)
    }
    actions.assign(obj, action)
    read = rig.read_motion(obj, binding, keys, 25.0)
    assert max_angle(read.expmaps, expected.expmaps) <= 1e-4
    np.testing.assert_allclose(read.root_positions, expected.root_positions, atol=0.05)  # mm
    picked = [0, len(keys) // 2, len(keys) - 1]
    heads = joint_heads(obj, H36M, keys[picked])
    np.testing.assert_allclose(heads, world_fk(binding, expected)[picked], atol=1e-4)

    written = fcurves(action)
    modes = {pb.name: pb.rotation_mode for pb in obj.pose.bones}
    assert len(set(modes.values())) == len(ROTATION_MODES)
    for curve in written:
        values = keyframe_values(curve)
        key = curve.data_path + str(curve.array_index)
        if key in user_at_cut:  # continuous with the user's pose: same hemisphere and turns
            assert values[0] == pytest.approx(user_at_cut[key], abs=1e-4), key
        assert len(values) == 1 or np.all(np.diff(keyframe_frames(curve)) == 1)
    for bone, mode in modes.items():  # no flips from key to key
        path = f'pose.bones["{bone}"].{rig.rotation_path(mode)}'
        by_index = sorted((c for c in written if c.data_path == path), key=lambda c: c.array_index)
        values = np.stack(np.broadcast_arrays(*[keyframe_values(c) for c in by_index]), -1)
        if mode == "QUATERNION":
            assert np.all(np.sum(values[1:] * values[:-1], -1) > 0), bone
        elif mode == "AXIS_ANGLE":
            turned = np.sum(values[1:, 1:] * values[:-1, 1:], -1) < 0
            assert not np.any(turned & (np.abs(values[1:, 0]) > 0.2)), bone
        else:
            assert np.abs(np.diff(values, axis=0)).max(initial=0) < 0.5, bone


def fcurves(action):
    return list(action.layers[0].strips[0].channelbags[0].fcurves if LAYERED else action.fcurves)


def keyframe_values(curve):
    co = np.empty(len(curve.keyframe_points) * 2, dtype=np.float32)
    curve.keyframe_points.foreach_get("co", co)
    return co[1::2].astype(np.float64)


def keyframe_frames(curve):
    co = np.empty(len(curve.keyframe_points) * 2, dtype=np.float32)
    curve.keyframe_points.foreach_get("co", co)
    return co[0::2].astype(np.float64)


# ---- evaluated pose at fractional times ---------------------------------------------
def about_x(angles):
    c, s = np.cos(angles), np.sin(angles)
    one, zero = np.ones_like(angles), np.zeros_like(angles)
    return np.stack([np.stack(r, -1) for r in [[one, zero, zero], [zero, c, -s], [zero, s, c]]], -2)


def test_reading_at_fractional_times_includes_drivers_and_constraints(scene):
    """29.97 fps: one bone keyed linearly, one driven by the frame, one copying an
    empty's rotation; the 25 Hz samples land between frames."""
    scene.render.fps, scene.render.fps_base = 30, 1.001
    obj = build_rig(H36M, rotation_mode="XYZ")
    forearm, leg, head = (obj.pose.bones[n] for n in ("LeftForeArm", "RightLeg", "Head"))
    for frame, angle in ((0, 0.0), (100, 2.0)):
        forearm.rotation_euler[0] = angle
        forearm.keyframe_insert("rotation_euler", index=0, frame=frame)
    for curve in fcurves(obj.animation_data.action):
        for key in curve.keyframe_points:
            key.interpolation = "LINEAR"
    leg.driver_add("rotation_euler", 0).driver.expression = "frame * 0.01"
    target = bpy.data.objects.new("target", None)
    scene.collection.objects.link(target)
    target.rotation_euler = (0.4, -0.3, 1.2)
    head.constraints.new("COPY_ROTATION").target = target

    times = ModelClock(25.0, 30 / 1.001).history_instants(50, 30)
    assert np.any(np.abs(times - np.round(times)) > 0.1)
    read = rig.read_motion(obj, rig.bind(obj, H36M), times, 25.0)
    rest = {
        n: np.array(obj.data.bones[n].matrix_local)[:3, :3]
        for n in ("LeftForeArm", "RightLeg", "Head")
    }
    for bone, angles in (("LeftForeArm", 0.02 * times), ("RightLeg", 0.01 * times)):
        expected = C.T @ rest[bone] @ about_x(angles) @ rest[bone].T @ C  # zero-pose rig
        local = expmap_to_rotmat(read.expmaps[:, H36M.index(bone)]).swapaxes(-1, -2)
        assert geodesic_angle(local, expected).max() <= 1e-4, bone
    head_global = forward_kinematics_with_rotations(read.frames, H36M)[1][:, H36M.index("Head")]
    copied = C.T @ np.array(target.matrix_world)[:3, :3] @ rest["Head"].T @ C
    assert geodesic_angle(head_global, np.broadcast_to(copied, head_global.shape)).max() <= 1e-4


def test_feet_the_rig_hangs_from_its_root_follow_the_legs(takes, scene):
    """Game rigs parent IK feet to the root: keys written there must carry each foot
    with its shin, not leave it where it was at the cut."""
    frames = takes["h36m"]
    source = build_rig(H36M, name="Source")
    key_take(source, frames)
    truth = rig.read_motion(source, rig.bind(source, H36M), np.arange(1, 31), 25.0)
    obj = build_rig(H36M, name="IK feet")
    bpy.context.view_layer.objects.active = obj
    bpy.ops.object.mode_set(mode="EDIT")
    for side in ("Left", "Right"):
        foot = obj.data.edit_bones[f"{side}Foot"]
        foot.use_connect = False
        foot.parent = obj.data.edit_bones["Hips"].parent or obj.data.edit_bones["Hips"]
    bpy.ops.object.mode_set(mode="OBJECT")
    binding = rig.bind(obj, H36M)
    assert set(retarget.carried_bones(binding, rig.RigLayout.of(obj).parents)) == {
        [pb.name for pb in obj.pose.bones].index(f"{side}Foot") for side in ("Left", "Right")
    }
    actions.assign(obj, rig.write_motion(obj, binding, truth, cut_frame=1))
    keys = np.arange(1, 31)
    read = rig.read_motion(obj, binding, keys, 25.0)
    assert max_angle(read.expmaps, truth.expmaps) <= 1e-4
    feet = [H36M.index(f"{side}Foot") for side in ("Left", "Right")]
    np.testing.assert_allclose(  # where the shins put them, frame after frame
        joint_heads(obj, H36M, keys)[:, feet], joint_heads(source, H36M, keys)[:, feet],
        atol=1e-4,
    )


# ---- a BVH from Blender's bundled importer -------------------------------------------
def test_bvh_import_is_detected_read_and_written_back(takes, scene, tmp_path):
    frames = takes["cmu"]
    path = tmp_path / "walking.bvh"
    write_bvh(path, frames, CMU, frame_time=0.04, scale=0.1)  # centimetres
    bpy.ops.import_anim.bvh(filepath=str(path), global_scale=0.01, update_scene_fps=True)
    obj = bpy.context.view_layer.objects.active
    assert scene.render.fps / scene.render.fps_base == pytest.approx(25)
    assert {pb.rotation_mode for pb in obj.pose.bones} == {"ZYX"}
    detected = mapping.detect_mapping(obj.data, "cmu")
    assert detected.joints == {j: j for j in CMU.joint_names if not j.endswith("_end")}

    binding = rig.bind(obj, CMU)
    keys = np.arange(1, FRAMES + 1)
    read = rig.read_motion(obj, binding, keys, 25.0)
    assert max_angle(read.expmaps, frames[:, 3:].reshape(FRAMES, -1, 3)) <= 1e-3
    np.testing.assert_allclose(read.root_positions, frames[:, :3], atol=1.0)  # mm
    imported = joint_heads(obj, CMU, keys, detected.joints)
    actions.assign(obj, rig.write_motion(obj, binding, read, cut_frame=1))
    mapped = [CMU.index(j) for j in detected.joints]
    rewritten = joint_heads(obj, CMU, keys, detected.joints)
    np.testing.assert_allclose(rewritten[:, mapped], imported[:, mapped], atol=1e-3)


@pytest.mark.parametrize(("skeleton", "tolerance_mm"), [(CMU, 1.0), (H36M, 150.0)])
def test_a_bvh_resting_as_no_standing_figure_maps_from_its_pose(
    takes, scene, tmp_path, skeleton, tolerance_mm
):
    """Exporters that bake joint orients into the motion (every bone rests along +X, the
    figure only stands when it plays) map from the pose and bind to it. CMU converts
    exactly; H3.6M's zero-length spine joint turns with the pose, so its hips fit the
    pose only to ~3 degrees (the rest binding was 400 mm off)."""
    frames = takes[skeleton.name]
    path = tmp_path / "oriented.bvh"
    write_bvh(path, frames, skeleton, frame_time=0.04, scale=0.1, oriented=True)
    bpy.ops.import_anim.bvh(filepath=str(path), global_scale=0.01, update_scene_fps=True)
    obj = bpy.context.view_layer.objects.active
    scene.frame_set(1)
    detected = mapping.detect_mapping(obj.data, skeleton.name)
    assert any("the take's poses" in note for note in detected.notes)
    assert detected.joints == {j: j for j in skeleton.joint_names if not j.endswith("_end")}
    binding = rig.bind(obj, skeleton, detected.joints)
    assert binding.fit_error < rig.REST_FIT_LIMIT
    read = rig.read_motion(obj, binding, np.arange(1, FRAMES + 1), 25.0)
    mapped = [skeleton.index(j) for j in detected.joints]
    got = forward_kinematics(read.frames, skeleton, zero_root=True)[:, mapped]
    want = forward_kinematics(frames, skeleton, zero_root=True)[:, mapped]
    assert np.abs(got - want).max() < tolerance_mm


# ---- names and the stored mapping ----------------------------------------------------
@pytest.mark.parametrize(
    "names, prefix", [("mixamo", "mixamorig:"), ("mixamo", "mixamorig1:"), ("rigify", "")]
)
def test_named_rigs_are_detected_and_exact(takes, names, prefix):
    frames = takes["h36m"][:20]
    obj = build_rig(H36M, names=names, prefix=prefix, rest="t")
    detected = mapping.detect_mapping(obj.data, "h36m")
    expected = {j: prefix + b for j, b in mapping.PRESETS["h36m"][names].items() if b}
    assert detected.joints == expected
    key_take(obj, frames)
    read = rig.read_motion(obj, rig.bind(obj, H36M), np.arange(1, 21), 25.0)
    assert max_angle(read.expmaps, frames[:, 3:].reshape(20, -1, 3)) <= 1e-4


def respelled(name: str) -> str:
    """LeftArm -> arm.L, RightUpLeg -> Up_Leg_R, L_Wrist_End -> wrist_end.l"""
    side = re.match(r"^(Left|Right|L_|R_|L(?=[A-Z])|R(?=[A-Z]))", name)
    if not side:
        return name.lower()
    core = name[side.end() :]
    letter = side.group(0)[0]
    return {"L": f"{core}.L", "R": f"{re.sub(r'(?<=[a-z])(?=[A-Z])', '_', core)}_R"}[letter]


@pytest.mark.parametrize("skeleton", [H36M, CMU], ids=["h36m", "cmu"])
def test_detection_reads_other_spellings(skeleton):
    obj = build_rig(skeleton)
    names = {joint: "Armature|" + respelled(joint) for joint in skeleton.joint_names}
    for bone in obj.data.bones:
        bone.name = names[bone.name]
    assert mapping.detect_mapping(obj.data, skeleton.name).joints == names
    assert mapping.preset_mapping(names.values(), skeleton.name, "canonical") == names


def test_mapping_is_stored_on_the_armature_editable_and_validated():
    obj = build_rig(H36M, names="mixamo", prefix="mixamorig:")
    joints = mapping.mapping_for(obj.data, "h36m")
    assert mapping.stored_mapping(obj.data, "h36m") == joints
    assert obj.data[mapping.PROPERTY]["h36m"]["Spine1"] == "mixamorig:Spine2"
    mapping.set_joint_bone(obj.data, "h36m", "LeftHandThumb", None)  # an optional joint
    edited = mapping.mapping_for(obj.data, "h36m")
    assert "LeftHandThumb" not in edited and len(edited) == len(joints) - 1
    mapping.set_joint_bone(obj.data, "h36m", "Spine1", "mixamorig:Spine")
    with pytest.raises(mapping.MappingError, match="mixamorig:Spine is mapped to Spine, Spine1"):
        rig.bind(obj, H36M)
    mapping.set_joint_bone(obj.data, "h36m", "Spine1", "mixamorig:Spine2")
    mapping.set_joint_bone(obj.data, "h36m", "LeftForeArm", None)
    with pytest.raises(mapping.MappingError, match="required h36m joints LeftForeArm"):
        rig.bind(obj, H36M)
    mapping.set_joint_bone(obj.data, "h36m", "LeftForeArm", "mixamorig:Forearm")
    with pytest.raises(mapping.MappingError, match="no bones named mixamorig:Forearm"):
        rig.bind(obj, H36M)
    armless = {j: b for j, b in joints.items() if "Arm" not in b and "Hand" not in b}
    with pytest.raises(mapping.MappingError, match="LeftArm, LeftForeArm, LeftHand, RightArm"):
        mapping.validate_mapping(armless, "h36m", armless.values())


# ---- bones outside the mapping, joints without bones, the user's action ---------------
def test_unmapped_bones_keep_their_pose_and_the_users_action_is_untouched(takes, scene):
    frames = takes["h36m"]
    obj = build_rig(H36M)
    bpy.context.view_layer.objects.active = obj
    bpy.ops.object.mode_set(mode="EDIT")
    edit = obj.data.edit_bones
    root = edit.new("root")
    root.head, root.tail = (0, 0, 0), (0, 0.2, 0)
    edit["Hips"].parent = root
    prop = edit.new("prop")
    prop.head, prop.tail = edit["LeftHand"].head, edit["LeftHand"].head + edit["LeftHand"].vector
    prop.parent = edit["LeftHand"]
    bpy.ops.object.mode_set(mode="OBJECT")
    user_action = key_take(obj, frames)
    before = {c.data_path + str(c.array_index): keyframe_values(c) for c in fcurves(user_action)}
    obj.pose.bones["root"].rotation_quaternion = (0.9, 0.1, -0.2, 0.3)
    obj.pose.bones["root"].location = (0.2, 0.0, -0.1)
    obj.pose.bones["prop"].rotation_quaternion = (0.8, 0.5, 0.2, 0.1)

    binding = rig.bind(obj, H36M)
    cut = 10
    instants = ModelClock(25.0, rig.scene_fps(bpy.context.scene)).history_instants(cut, 5)
    history = rig.read_motion(obj, binding, instants, 25.0)
    prediction = CanonicalMotion.from_frames(frames[9:40], H36M, 25.0)
    prediction.expmaps[0], prediction.root_positions[0] = (
        history.expmaps[-1],
        history.root_positions[-1],
    )
    action = rig.write_motion(obj, binding, prediction, cut)
    actions.assign(obj, action)

    written = {c.data_path + str(c.array_index): keyframe_values(c) for c in fcurves(action)}
    for bone, quat in (("root", (0.9, 0.1, -0.2, 0.3)), ("prop", (0.8, 0.5, 0.2, 0.1))):
        for i in range(4):
            values = written[f'pose.bones["{bone}"].rotation_quaternion{i}']
            assert len(values) == 1 and values[0] == pytest.approx(quat[i], abs=1e-6)
    assert written['pose.bones["root"].location0'][0] == pytest.approx(0.2)
    keys = np.arange(cut, cut + 31)
    heads = joint_heads(obj, H36M, keys[[0, 15, 30]])
    np.testing.assert_allclose(heads, world_fk(binding, prediction)[[0, 15, 30]], atol=1e-4)

    after = {c.data_path + str(c.array_index): keyframe_values(c) for c in fcurves(user_action)}
    assert after.keys() == before.keys()
    assert all(np.array_equal(after[k], before[k]) for k in before)


def test_joints_without_bones_are_filled_with_their_rest(takes):
    """Unmapped joints get the fill (zeros); mapped joints keep their global rotations,
    and joints not below an animated unmapped joint keep their positions."""
    frames = takes["cmu"][:20]
    obj = build_rig(CMU)
    key_take(obj, frames)
    full = rig.read_motion(obj, rig.bind(obj, CMU), np.arange(1, 21), 25.0)
    left_out = ("LHipJoint", "RHipJoint", "Neck", "LeftFingerBase")
    joints = {j: j for j in CMU.joint_names if j not in left_out}
    binding = rig.bind(obj, CMU, joints)
    read = rig.read_motion(obj, binding, np.arange(1, 21), 25.0)
    assert np.all(read.expmaps[:, [CMU.index(j) for j in left_out]] == 0)
    mapped = [CMU.index(j) for j in joints]
    read_positions, read_globals = forward_kinematics_with_rotations(read.frames, CMU)
    full_globals = forward_kinematics_with_rotations(full.frames, CMU)[1]
    assert geodesic_angle(read_globals[:, mapped], full_globals[:, mapped]).max() <= 1e-4
    moved = {CMU.index("Neck"), CMU.index("LeftFingerBase")}  # animated in the take
    below = [j for j in mapped if not moved & set(ancestors(CMU, j))]
    heads = joint_heads(obj, CMU, np.arange(1, 21))
    np.testing.assert_allclose(world_fk(binding, read)[:, below], heads[:, below], atol=1e-4)


def ancestors(skeleton, joint):
    while joint > 0:
        joint = int(skeleton.parents[joint])
        yield joint


def test_bad_input_is_refused_with_a_clear_message(takes):
    obj = build_rig(H36M)
    binding = rig.bind(obj, H36M)
    motion = CanonicalMotion.from_frames(takes["h36m"][:10], H36M, 25.0)
    motion.expmaps[3, 5] = np.nan
    actions_before = len(bpy.data.actions)
    with pytest.raises(ValueError, match="NaN"):
        rig.write_motion(obj, binding, motion, cut_frame=1)
    assert len(bpy.data.actions) == actions_before
    obj.scale = (1.0, 2.0, 1.0)
    bpy.context.view_layer.update()
    with pytest.raises(ValueError, match="apply its scale"):
        rig.bind(obj, H36M)
