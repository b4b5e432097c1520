"""A Rigify rig generated from Blender's Human metarig, and takes keyed on its controls (bpy).

:func:`generate_rigify` runs Rigify (shipped with Blender, enabled here) on the
Human metarig: 706 bones, its limbs in IK as generated. :func:`key_control_take`
keys canonical motion onto the controls an animator keys (torso, chest, neck,
head, shoulders and each limb's FK or IK controls) through
:mod:`blender_addon.control_rig`, so the deform bones Blender evaluates play it.
"""

from __future__ import annotations

import addon_utils
import bpy

from blender_addon import actions, control_rig, rig
from motion_core.motion import CanonicalMotion
from motion_core.skeleton import get_skeleton

BODY = ("torso", "chest", "neck", "head", "shoulder.L", "shoulder.R")
ARMS_FK = ("upper_arm_fk", "forearm_fk", "hand_fk")
LEGS_FK = ("thigh_fk", "shin_fk", "foot_fk", "toe_fk")
LEGS_IK = ("foot_ik",)  # the IK target; the knee goes where the IK (no pole) puts it


def generate_rigify(name: str = "rig") -> bpy.types.Object:
    """Rigify's rig of the Human metarig in the scene (the metarig removed), in Object mode."""
    addon_utils.enable("rigify", default_set=True)
    bpy.ops.object.armature_human_metarig_add()
    metarig = bpy.context.object
    bpy.ops.pose.rigify_generate()
    generated = bpy.context.object
    bpy.ops.object.mode_set(mode="OBJECT")
    bpy.data.objects.remove(metarig)
    generated.name = name
    return generated


def _limb_switches(obj, legs_ik: bool) -> None:
    for side in ("L", "R"):
        obj.pose.bones[f"upper_arm_parent.{side}"][control_rig.SWITCH] = control_rig.FK
        obj.pose.bones[f"thigh_parent.{side}"][control_rig.SWITCH] = 0.0 if legs_ik else 1.0


def control_names(legs_ik: bool = False) -> list[str]:
    """The controls a take keys: body, FK arms, FK or IK legs, both sides."""
    limbs = ARMS_FK + (LEGS_IK if legs_ik else LEGS_FK)
    return [*BODY, *(f"{bone}.{side}" for bone in limbs for side in ("L", "R"))]


def key_control_take(
    obj: bpy.types.Object,
    motion: CanonicalMotion,
    legs_ik: bool = False,
    skeleton: str = "h36m",
    start_frame: int = 1,
    scene: bpy.types.Scene | None = None,
) -> bpy.types.Action:
    """Key canonical ``motion`` of ``skeleton`` (one row a frame from ``start_frame``:
    rows at the scene's fps) on :func:`control_names`' controls of a
    :func:`generate_rigify` rig, into a new action it assigns. Legs in IK keep their
    knees where the IK puts them."""
    scene = scene or bpy.context.scene
    _limb_switches(obj, legs_ik)
    seed = bpy.data.actions.new(f"{obj.name} take")
    actions.assign(obj, seed)
    curves = actions.fcurves_of(seed, obj, create=True)
    for name in control_names(legs_ik):  # one key each: the controls the take keys
        pose_bone = obj.pose.bones[name]
        path = f'pose.bones["{name}"].{rig.rotation_path(pose_bone.rotation_mode)}'
        values = getattr(pose_bone, rig.rotation_path(pose_bone.rotation_mode))
        for i, value in enumerate(values):
            actions.new_fcurve(curves, path, i, name).keyframe_points.insert(start_frame, value)
        if name == "torso" or name.startswith("foot_ik"):
            for i in range(3):
                curve = actions.new_fcurve(curves, f'pose.bones["{name}"].location', i, name)
                curve.keyframe_points.insert(start_frame, 0.0)
    scene.frame_set(start_frame)
    binding = rig.bind(obj, get_skeleton(skeleton))
    plan = control_rig.plan_controls(obj, binding, seed, switch_ik=False)
    take = control_rig.write_controls(obj, plan, binding, motion, start_frame,
                                      f"{obj.name} take", scene)
    actions.assign(obj, take)
    bpy.data.actions.remove(seed)
    return take

