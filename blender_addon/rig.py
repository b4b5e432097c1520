"""Blender side of the conversion: an armature's evaluated motion <-> canonical motion.

The maths is in :mod:`motion_core.retarget`; this module turns bpy data into
arrays and back:

* :func:`bind` pairs an armature object with a canonical skeleton (the bone
  mapping of :mod:`blender_addon.mapping`, the rest pose, the object's world
  matrix at the time of binding, which should be the one the character stands
  in).
* :func:`read_motion` samples the *evaluated* pose (actions, NLA, drivers and
  constraints, the object's own animation) at any fractional scene frames;
  :class:`motion_core.timing.ModelClock` says which instants a model's rows
  are, whatever the scene's ``fps`` / ``fps_base``. Canonical data are in world
  space: moving the armature object moves the motion.
* :func:`write_motion` turns canonical motion at a model's rate (its first row at
  the cut) into keys at every whole scene frame from the cut to the end of the
  motion, in each bone's own rotation mode, continuous with the pose at the
  cut, in a new action; the user's action is not touched. Every bone gets
  location, rotation and scale keys, so the new action fully defines the pose:
  mapped bones reach their canonical targets, bones the mapping does not cover
  keep their pose at the cut, and so do the mapped bones' location (except the
  root's, which carries the root trajectory, and the location of bones the rig
  hangs elsewhere than their canonical parent, such as IK feet under the root,
  which follow the bone that should carry them) and scale. A channel that does not
  change gets one key. Keys are linear: the motion is sampled at every frame.
  The object is assumed to stand still after the cut (its world matrix at the
  cut is used), and bones to inherit rotation and scale (Blender's default);
  constraints on mapped bones still act on top of the written keys. On a control
  rig the keys go onto its controls instead (``controls``,
  :mod:`blender_addon.control_rig`).
* :func:`key_channels` writes keys in bulk (``foreach_set``) through
  :mod:`blender_addon.actions`, the one place that knows Blender 4.2's
  ``Action.fcurves`` from 4.4+/5.0's slotted, layered actions.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import bpy
import numpy as np

from motion_core import retarget
from motion_core.motion import CanonicalMotion
from motion_core.retarget import RigBinding
from motion_core.skeleton import Skeleton
from motion_core.timing import ModelClock

from . import actions, control_rig
from .control_rig import ControlPlan
from .mapping import mapping_for, validate_mapping

_ROTATION_PATHS = {"QUATERNION": "rotation_quaternion", "AXIS_ANGLE": "rotation_axis_angle"}
REST_FIT_LIMIT = 0.25  # chord between unit vectors, ~14 degrees: see bind
_LINEAR = bpy.types.Keyframe.bl_rna.properties["interpolation"].enum_items["LINEAR"].value


def scene_fps(scene: bpy.types.Scene) -> float:
    return scene.render.fps / scene.render.fps_base


def rotation_path(mode: str) -> str:
    """The pose-bone property that holds rotations in ``mode``."""
    return _ROTATION_PATHS.get(mode, "rotation_euler")


def _bulk(collection, attribute: str, width: int) -> np.ndarray:
    """``foreach_get`` of a float property of every item. -> (N, width) float64."""
    buffer = np.empty(len(collection) * width, dtype=np.float32)
    collection.foreach_get(attribute, buffer)
    return buffer.reshape(len(collection), width).astype(np.float64)


def _matrices(collection, attribute: str) -> np.ndarray:
    """A 4x4 matrix property of every item (Blender stores them by column). -> (N, 4, 4)."""
    return np.swapaxes(_bulk(collection, attribute, 16).reshape(-1, 4, 4), -1, -2)


@dataclass(frozen=True)
class RigLayout:
    """An armature's bones in pose-bone order: names, parents, rest matrices."""

    names: tuple[str, ...]
    parents: np.ndarray  # (B,) -1 for none
    rest_local: np.ndarray  # (B, 4, 4) bone.matrix_local, armature space

    @classmethod
    def of(cls, obj: bpy.types.Object) -> RigLayout:
        names = tuple(pb.name for pb in obj.pose.bones)
        index = {name: i for i, name in enumerate(names)}
        bones = obj.data.bones
        order = [index[b.name] for b in bones]
        rest = np.empty((len(names), 4, 4))
        rest[order] = _matrices(bones, "matrix_local")
        parents = np.array([index[pb.parent.name] if pb.parent else -1 for pb in obj.pose.bones])
        return cls(names, parents, rest)


def check_armature(obj) -> None:
    """Refuse what no conversion can use: not an armature, a zero, mirrored or uneven scale."""
    if obj is None or obj.type != "ARMATURE":
        raise ValueError("select an armature object (the character's skeleton)")
    world = np.array(obj.matrix_world)[:3, :3]
    scale = np.linalg.norm(world, axis=0)
    if scale.min() < 1e-8:
        raise ValueError(
            f"{obj.name} has zero scale on an axis ({', '.join(f'{s:.3g}' for s in scale)}): "
            "give the object a non-zero scale"
        )
    if np.linalg.det(world) < 0:
        raise ValueError(
            f"{obj.name} is mirrored (a negative scale): the prediction would flip its left "
            "and right; make its scale positive (and apply it) first"
        )
    if np.ptp(scale) > 1e-4 * np.max(scale):
        raise ValueError(
            f"{obj.name} is scaled unevenly ({', '.join(f'{s:.3g}' for s in scale)}); "
            "apply its scale (Object > Apply > Scale) first"
        )


def bind(
    obj: bpy.types.Object,
    skeleton: Skeleton,
    joints: Mapping[str, str] | None = None,
    fill: np.ndarray | None = None,
) -> RigBinding:
    """Bind an armature object to ``skeleton``. ``joints`` {canonical joint: bone}
    defaults to the mapping stored on the armature, or a detected one."""
    check_armature(obj)
    layout = RigLayout.of(obj)
    if joints is None:
        joints = mapping_for(obj.data, skeleton.name, layout.names)
    else:
        validate_mapping(joints, skeleton.name, layout.names)
    index = {name: i for i, name in enumerate(layout.names)}
    joint_bones = [index[joints[j]] if joints.get(j) else -1 for j in skeleton.joint_names]
    world = np.array(obj.matrix_world)
    binding = retarget.bind_rig(skeleton, joint_bones, world @ layout.rest_local, fill)
    if binding.fit_error > REST_FIT_LIMIT:
        # A rest pose that is no rigid image of a body (exporters that bake joint
        # orients into the motion rest every bone along one axis): the pose the rig
        # is in now is the reference instead, if it fits better.
        posed = retarget.bind_rig(skeleton, joint_bones, world @ _pose_matrices(obj), fill)
        if posed.fit_error < binding.fit_error:
            return posed
    return binding


def _pose_matrices(obj: bpy.types.Object) -> np.ndarray:
    """Every pose bone's matrix (armature space) now, in pose-bone order. -> (B, 4, 4)"""
    return _matrices(obj.evaluated_get(bpy.context.evaluated_depsgraph_get()).pose.bones, "matrix")


def read_motion(
    obj: bpy.types.Object,
    binding: RigBinding,
    frames: Sequence[float],
    rate_hz: float,
    scene: bpy.types.Scene | None = None,
) -> CanonicalMotion:
    """The evaluated pose at scene ``frames`` (fractional allowed, ``rate_hz`` a second)
    -> canonical motion (T, ...). The scene's current frame is restored afterwards."""
    scene = scene or bpy.context.scene
    depsgraph = bpy.context.evaluated_depsgraph_get()
    count = len(obj.pose.bones)
    buffer = np.empty(count * 16, dtype=np.float32)
    world = np.empty((len(frames), count, 4, 4))
    current = scene.frame_current, scene.frame_subframe
    try:
        for i, frame in enumerate(frames):  # each instant needs its own depsgraph evaluation
            whole = int(np.floor(frame))
            scene.frame_set(whole, subframe=float(frame - whole))
            evaluated = obj.evaluated_get(depsgraph)
            evaluated.pose.bones.foreach_get("matrix", buffer)
            pose = np.swapaxes(buffer.reshape(count, 4, 4), -1, -2)
            world[i] = np.array(evaluated.matrix_world) @ pose
    finally:
        scene.frame_set(current[0], subframe=current[1])
    return retarget.canonical_from_world_pose(binding, world, rate_hz)


@dataclass(frozen=True)
class _PoseChannels:
    """Every pose bone's channels and basis at one frame, in pose-bone order."""

    modes: list[str]
    location: np.ndarray  # (B, 3)
    rotation: list[np.ndarray]  # per bone, its mode's values (4 or 3)
    scale: np.ndarray  # (B, 3)
    basis: np.ndarray  # (B, 4, 4)
    object_world: np.ndarray  # (4, 4)


def _pose_channels_at(obj, scene, frame: float) -> _PoseChannels:
    current = scene.frame_current, scene.frame_subframe
    whole = int(np.floor(frame))
    scene.frame_set(whole, subframe=float(frame - whole))
    try:
        bones = obj.pose.bones
        modes = [pb.rotation_mode for pb in bones]
        by_path = {
            "rotation_quaternion": _bulk(bones, "rotation_quaternion", 4),
            "rotation_axis_angle": _bulk(bones, "rotation_axis_angle", 4),
            "rotation_euler": _bulk(bones, "rotation_euler", 3),
        }
        rotation = [by_path[rotation_path(mode)][b] for b, mode in enumerate(modes)]
        return _PoseChannels(
            modes,
            _bulk(bones, "location", 3),
            rotation,
            _bulk(bones, "scale", 3),
            _matrices(bones, "matrix_basis"),
            np.array(obj.matrix_world),
        )
    finally:
        scene.frame_set(current[0], subframe=current[1])


def write_motion(
    obj: bpy.types.Object,
    binding: RigBinding,
    motion: CanonicalMotion,
    cut_frame: float,
    *,
    action_name: str | None = None,
    scene: bpy.types.Scene | None = None,
    controls: ControlPlan | None = None,
) -> bpy.types.Action:
    """Key canonical ``motion`` (``motion[0]`` at ``cut_frame``, rows at its own rate) into
    a new action; on a control rig, onto ``controls``
    (:func:`blender_addon.control_rig.write_controls`).

    Returns the action, not assigned (:func:`blender_addon.actions.assign`). Keys sit at
    every whole frame from the cut to the time of the last row.
    """
    check_armature(obj)
    if len(motion) < 2:
        raise ValueError("write_motion needs the cut's frame and at least one frame after it")
    if not (np.all(np.isfinite(motion.expmaps)) and np.all(np.isfinite(motion.root_positions))):
        raise ValueError("the motion to key holds NaN or infinite values; nothing was written")
    scene = scene or bpy.context.scene
    name = action_name or f"{obj.name} continuation"
    if controls is not None:
        return control_rig.write_controls(obj, controls, binding, motion, cut_frame, name,
                                          scene)
    clock = ModelClock(motion.rate_hz, scene_fps(scene))
    frames = clock.key_frames(cut_frame, len(motion) - 1)
    sampled = retarget.resample_motion(
        motion, np.arange(len(motion)), clock.rows_at(cut_frame, frames), clock.scene_fps
    )
    layout = RigLayout.of(obj)
    held = _pose_channels_at(obj, scene, cut_frame)
    rotations, root_heads = retarget.world_targets_from_canonical(binding, sampled)
    targets = {int(b): rotations[:, j] for j, b in enumerate(binding.joint_bones) if b >= 0}
    carriers = retarget.carried_bones(binding, layout.parents)
    basis = retarget.bone_basis_from_targets(
        layout.parents, layout.rest_local, held.object_world, held.basis, targets,
        (binding.root_bone, root_heads), carriers,
    )
    channels = []
    for b, name in enumerate(layout.names):
        mode = held.modes[b]
        if b in targets:
            rotation = retarget.rotation_to_channels(
                retarget.rotation_part(basis[:, b]), mode, held.rotation[b]
            )
        else:
            rotation = np.broadcast_to(held.rotation[b], (len(frames), len(held.rotation[b])))
        location = (
            basis[:, b, :3, 3]
            if b == binding.root_bone or b in carriers
            else np.broadcast_to(held.location[b], (len(frames), 3))
        )
        scale = np.broadcast_to(held.scale[b], (len(frames), 3))
        path = f'pose.bones["{bpy.utils.escape_identifier(name)}"]'
        for prop, values in (
            ("location", location),
            (rotation_path(mode), rotation),
            ("scale", scale),
        ):
            channels.extend(
                (f"{path}.{prop}", i, name, values[:, i]) for i in range(values.shape[1])
            )
    action = bpy.data.actions.new(name)
    key_channels(action, obj, frames, channels)
    return action


# ---- keys --------------------------------------------------------------------------
def key_channels(
    action: bpy.types.Action,
    obj: bpy.types.Object,
    frames: np.ndarray,
    channels: Sequence[tuple[str, int, str, np.ndarray]],
) -> None:
    """Key ``(data_path, index, group, values (F,))`` channels of ``obj`` at ``frames``
    (F,) into ``action``, in bulk, linear; a channel whose values do not change gets a
    single key at ``frames[0]``."""
    fcurves = actions.fcurves_of(action, obj, create=True)
    frames = np.asarray(frames, dtype=np.float64)
    for data_path, index, group, values in channels:
        values = np.asarray(values, dtype=np.float64)
        count = 1 if np.all(values == values[0]) else len(frames)
        points = actions.new_fcurve(fcurves, data_path, index, group).keyframe_points
        points.add(count)
        co = np.stack([frames[:count], values[:count]], -1).ravel()
        points.foreach_set("co", co.astype(np.float32))
        points.foreach_set("interpolation", np.full(count, _LINEAR, dtype=np.int32))
    for curve in fcurves:
        curve.update()
