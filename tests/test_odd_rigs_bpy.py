"""Humanoids the mapping must not refuse (issue 24), generated: a game rig whose IK
targets and poles hang from a root beside the hips (three.js RobotExpressive's kind),
and a rig whose bind pose lies along -Y and whose take stands it up (glTF BrainStem's
kind). Both map, continue, and beat holding the pose on a walk."""

import bpy
import numpy as np
import pytest

pytestmark = pytest.mark.bpy

from helpers import played_walk  # noqa: E402

from blender_addon import actions, mapping, rig, session  # noqa: E402
from motion_core.continuation import ContinuationSettings  # noqa: E402
from motion_core.skeleton import H36M  # noqa: E402
from sample_rigs.rigs import build_rig  # noqa: E402

CUT = 76
TAKE = np.arange(1, 126)



def key_motion(obj, motion, scene) -> None:
    """``motion`` keyed on any rig from frame 1, through the add-on's own writer."""
    take = rig.write_motion(obj, rig.bind(obj, H36M), motion, 1.0, action_name="take",
                            scene=scene)
    actions.assign(obj, take)


def beats_holding(obj, scene) -> tuple[float, float]:
    errors = []
    for model in ("dgcn", "zero-velocity"):
        settings = ContinuationSettings(model=model, cut_frame=CUT, horizon_seconds=1.0)
        errors.append(session.continue_armature(obj, scene, settings).mean_error_mm)
        session.discard_continuation(obj)
    return tuple(errors)


def test_a_game_rig_with_ik_targets_and_poles_beside_the_hips(scene):
    obj = build_rig("h36m", rest="t", names="mixamo", name="Robot")
    bpy.context.view_layer.objects.active = obj
    bpy.ops.object.mode_set(mode="EDIT")
    bones = obj.data.edit_bones
    root = bones.new("Root")
    root.head, root.tail = (0, 0, 0), (0, 0, 0.2)
    bones["Hips"].parent = root
    for side in ("Left", "Right"):
        for name, at, towards in (("FootIK", "Foot", (0, -0.1, 0)),
                                  ("KneePole", "Leg", (0, -0.6, 0)),
                                  ("HandIK", "Hand", (0, 0, 0.1)),
                                  ("ElbowPole", "ForeArm", (0, 0.6, 0))):
            bone = bones.new(f"{side}{name}")
            head = np.array(bones[side + at].head) + (np.array(towards) if "Pole" in name else 0)
            bone.head, bone.tail = head, head + np.array(towards) * 0.5
            bone.parent = root
    bpy.ops.object.mode_set(mode="OBJECT")
    joints = mapping.detect_mapping(obj.data, "h36m").joints
    assert joints["LeftFoot"] == "LeftFoot" and joints["RightHand"] == "RightHand"
    key_motion(obj, played_walk(), scene)
    model, hold = beats_holding(obj, scene)
    print(f"game rig: {model:.1f} mm against holding's {hold:.1f}")
    assert model < hold


def test_a_bind_pose_lying_along_minus_y_that_the_take_stands_up(scene):
    obj = build_rig("h36m", rest="t", names="mixamo", name="Lying", rotation=(np.pi / 2, 0, 0))
    bpy.context.view_layer.objects.active = obj
    obj.select_set(True)
    bpy.ops.object.transform_apply(rotation=True)
    head = np.array(obj.data.bones["Head"].head_local)
    assert head[1] < -0.5 and abs(head[2]) < 1e-6  # the rest lies along -Y
    key_motion(obj, played_walk(), scene)
    scene.frame_set(CUT)
    assert np.array(obj.pose.bones["Head"].head)[2] > 0.5  # the take stands it up
    model, hold = beats_holding(obj, scene)
    print(f"lying bind pose: {model:.1f} mm against holding's {hold:.1f}")
    assert model < hold
