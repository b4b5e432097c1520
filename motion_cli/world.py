"""Sampling Blender's evaluated pose in world space, for the world-space measures
(:mod:`motion_core.world_measures`) of a result against the take it continues.

The batch and ``benchmarks/real_takes.py`` both call :func:`world_measures_for_result`
on an armature holding a Continue Motion result.
"""

from __future__ import annotations

import bpy
import numpy as np

from blender_addon import mapping, result_state, session
from blender_addon.rig import scene_fps
from motion_core import world_measures

FOOT_JOINTS = ("LeftFoot", "RightFoot", "LeftToeBase", "RightToeBase")
HISTORY_SECONDS = 1.0  # of the take before the cut: the floor and the velocity baseline


def rest_height(obj: bpy.types.Object) -> float:
    """The rest pose's extent along world Z, over the bones' heads (the joints): tails
    are left out, importers make them up (the glTF importer gives Xbot 44 m leg tails)."""
    bones = obj.data.bones
    heads = np.empty((len(bones), 3), dtype=np.float32)
    bones.foreach_get("head_local", heads.ravel())
    world = np.array(obj.matrix_world)
    return float(np.ptp((heads @ world[:3, :3].T + world[:3, 3])[:, 2]))


def world_bone_matrices(objects, frames, scene: bpy.types.Scene) -> list[np.ndarray]:
    """Each object's evaluated bones in world space at whole scene ``frames``.
    -> one (T, B, 4, 4) array per object."""
    depsgraph = bpy.context.evaluated_depsgraph_get()
    out = [np.empty((len(frames), len(obj.pose.bones), 4, 4)) for obj in objects]
    for i, frame in enumerate(frames):  # each frame needs its own depsgraph evaluation
        scene.frame_set(int(frame))
        for obj, matrices in zip(objects, out, strict=True):
            evaluated = obj.evaluated_get(depsgraph)
            buffer = np.empty(len(evaluated.pose.bones) * 16, dtype=np.float32)
            evaluated.pose.bones.foreach_get("matrix", buffer)
            pose = buffer.reshape(-1, 4, 4).swapaxes(-1, -2)
            matrices[i] = np.array(evaluated.matrix_world) @ pose
    return out


def hips_and_feet(obj: bpy.types.Object, skeleton: str) -> tuple[int, list[int]]:
    """The pose-bone indices of the bones the stored mapping gives the hips and the
    feet (ankles and toes, those mapped)."""
    joints = mapping.stored_mapping(obj.data, skeleton)
    if not joints or "Hips" not in joints:
        raise ValueError(f"{obj.name} has no stored {skeleton} mapping with a hips bone")
    index = {bone.name: i for i, bone in enumerate(obj.pose.bones)}
    feet = [index[joints[name]] for name in FOOT_JOINTS if joints.get(name) in index]
    if not feet:
        raise ValueError(f"{obj.name}'s {skeleton} mapping maps no foot bone")
    return index[joints["Hips"]], feet


def world_measures_for_result(
    obj: bpy.types.Object, scene: bpy.types.Scene, horizon_seconds: float,
    height: float | None = None,
) -> dict:
    """The world-space measures (:func:`motion_core.world_measures.cut_measures`) of the
    result ``obj`` plays now against its original take, from the cut over
    ``horizon_seconds`` (as far as the take goes on), with the rig's ``height``
    (default :func:`rest_height`); None where a measure has nothing to measure (JSON's
    null, as in the batch's errors.json). The frame shown is restored."""
    state = result_state.read(obj)
    if state is None:
        raise ValueError(f"{obj.name} has no continuation to measure: run Continue Motion")
    original = state.take
    if original is None:
        raise ValueError(f"{obj.name}'s original action {state.take_name!r} is gone")
    cut, fps = state.cut_frame, scene_fps(scene)
    start, end = (float(f) for f in original.frame_range)
    after = cut + np.arange(int(min(np.floor(horizon_seconds * fps + 1e-6), end - cut)) + 1)
    past = int(min(round(HISTORY_SECONDS * fps), cut - start))
    if len(after) < 2:
        raise ValueError(f"{original.name} does not go on after frame {cut}: no truth")
    hips, feet = hips_and_feet(obj, state.skeleton)
    shown = scene.frame_current
    try:
        with session.playing(obj, original):
            (truth,) = world_bone_matrices(
                [obj], np.concatenate([np.arange(cut - past, cut), after]), scene
            )
        (result,) = world_bone_matrices([obj], after, scene)
    finally:
        scene.frame_set(shown)
    heads, truth_heads = result[..., :3, 3], truth[..., :3, 3]
    measures = world_measures.cut_measures(
        heads[:, hips], heads[:, feet], truth_heads[:, hips], truth_heads[:, feet], past,
        height if height is not None else rest_height(obj), fps,
    )
    finite = {key: value if np.isfinite(value) else None for key, value in measures.items()}
    return {"cut_frame": cut, "frames": len(after) - 1, **finite}
