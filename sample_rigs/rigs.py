"""Armatures built from the canonical skeletons, and data-set takes keyed onto them (bpy).

:func:`build_rig` makes one bone per canonical joint, its head on the joint,
in Blender's frame (:func:`motion_core.kinematics.canonical_to_blender`, metres):

* ``rest="zero"``: the rest pose is the data sets' zero pose, so the data map
  exactly; ``"t"`` and ``"a"``: the same skeleton with its arms (and, for CMU,
  its legs) turned into a T- or A-pose rest, to test rest-pose alignment. The
  turns are those of :mod:`sample_rigs.poses`, which
  :func:`motion_core.retarget.bind_rig` recovers, so the variants map exactly too.
* ``names``: a preset of :mod:`blender_addon.mapping` (``canonical`` — for CMU
  the CMU BVH names —, ``mixamo``, ``rigify``) with an optional ``prefix``
  (``"mixamorig:"``, ``"mixamorig1:"``); joints a preset has no name for are
  leaves and get no bone.
* ``rotation_mode``: one mode for every bone, or a sequence cycled over them.
* the object's ``location``, ``rotation`` (Euler XYZ, radians) and ``scale``.

:func:`key_take` keys a take onto such a rig from what the generator knows
(each bone's joint and the rest pose), independently of
:mod:`blender_addon.rig`'s binding: tests compare the two.
"""

from __future__ import annotations

from collections.abc import Sequence

import bpy
import numpy as np
from mathutils import Matrix

from blender_addon.actions import assign
from blender_addon.mapping import PRESETS
from blender_addon.rig import key_channels, rotation_path
from motion_core.kinematics import (
    CANONICAL_TO_BLENDER,
    forward_kinematics_with_rotations,
    local_rotations,
)
from motion_core.retarget import ZERO_OFFSET_MM, rotation_part, rotation_to_channels
from motion_core.root_motion import rows_to_absolute
from motion_core.rotations import expmap_to_rotmat
from motion_core.sample_takes import walk_cycle
from motion_core.skeleton import Skeleton, get_skeleton
from sample_rigs.poses import rest_expmaps, rest_frame

SCALE = 0.001  # metres per millimetre
PROPERTY = "sample_rig"  # on the armature: skeleton and rest pose; on each bone: its joint
_C = CANONICAL_TO_BLENDER


def _subtree_sizes(skeleton: Skeleton) -> np.ndarray:
    sizes = np.ones(skeleton.num_joints, dtype=int)
    for j in range(skeleton.num_joints - 1, 0, -1):
        sizes[skeleton.parents[j]] += sizes[j]
    return sizes


def _zero_pose_tails(skeleton: Skeleton, heads: np.ndarray) -> np.ndarray:
    """Tails (mm, zero pose): towards the child leading to the head, else the biggest
    subtree, past zero-length offsets; leaves continue their own direction."""
    head_path = {skeleton.index(skeleton.head_joint)}
    j = skeleton.index(skeleton.head_joint)
    while j > 0:
        j = int(skeleton.parents[j])
        head_path.add(j)
    sizes = _subtree_sizes(skeleton)

    def main_child(j: int) -> int | None:
        children = skeleton.children[j]
        if not children:
            return None
        on_path = [c for c in children if c in head_path]
        return int(on_path[0]) if on_path else int(max(children, key=lambda c: sizes[c]))

    tails = np.empty_like(heads)
    for j in range(skeleton.num_joints):
        k = main_child(j)
        while k is not None and np.linalg.norm(heads[k] - heads[j]) < ZERO_OFFSET_MM:
            k = main_child(k)
        if k is not None:
            tails[j] = heads[k]
            continue
        own = skeleton.offsets_mm[j]
        if np.linalg.norm(own) >= ZERO_OFFSET_MM:
            direction, length = own / np.linalg.norm(own), max(0.5 * np.linalg.norm(own), 30.0)
        else:
            p = skeleton.parents[j]
            along = tails[p] - heads[p]
            direction, length = along / np.linalg.norm(along), 30.0
        tails[j] = heads[j] + length * direction
    return tails


def bone_names(skeleton: Skeleton, names: str = "canonical", prefix: str = "") -> list[str | None]:
    """Bone name per joint for a preset (None: no bone)."""
    preset = PRESETS[skeleton.name][names]
    out = []
    for j, joint in enumerate(skeleton.joint_names):
        if preset[joint] is None and skeleton.children[j]:
            raise ValueError(f"preset {names!r} names no bone for {joint}, which has children")
        out.append(None if preset[joint] is None else prefix + preset[joint])
    return out


def build_rig(
    skeleton: Skeleton | str,
    *,
    rest: str = "zero",
    names: str = "canonical",
    prefix: str = "",
    rotation_mode: str | Sequence[str] = "QUATERNION",
    location=(0.0, 0.0, 0.0),
    rotation=(0.0, 0.0, 0.0),
    scale=1.0,
    name: str | None = None,
) -> bpy.types.Object:
    """A new armature object for ``skeleton`` in the scene's collection (see the module doc)."""
    skeleton = get_skeleton(skeleton) if isinstance(skeleton, str) else skeleton
    zero_frame = np.zeros(skeleton.frame_width)
    zero_heads = forward_kinematics_with_rotations(zero_frame, skeleton)[0]
    zero_tails = _zero_pose_tails(skeleton, zero_heads)
    rest_heads, rest_globals = forward_kinematics_with_rotations(
        rest_frame(skeleton, rest), skeleton
    )
    bones = bone_names(skeleton, names, prefix)

    name = name or f"{skeleton.name}_{rest}_{names}"
    armature = bpy.data.armatures.new(name)
    obj = bpy.data.objects.new(name, armature)
    bpy.context.scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = obj
    bpy.ops.object.mode_set(mode="EDIT")
    edit_bones = {}
    for j, bone in enumerate(bones):
        if bone is None:
            continue
        edit = armature.edit_bones.new(bone)
        edit.head = SCALE * _C @ zero_heads[j]
        edit.tail = SCALE * _C @ zero_tails[j]
        if j:
            edit.parent = edit_bones[skeleton.parents[j]]
        if rest != "zero":  # turn the bone with its joint's rest rotation, about its new head
            matrix = np.array(edit.matrix)
            matrix[:3, :3] = _C @ rest_globals[j] @ _C.T @ matrix[:3, :3]
            matrix[:3, 3] = SCALE * _C @ rest_heads[j]
            edit.matrix = Matrix(matrix.tolist())
        edit_bones[j] = edit
    bpy.ops.object.mode_set(mode="OBJECT")

    armature[PROPERTY] = {"skeleton": skeleton.name, "rest": rest, "scale": SCALE}
    modes = [rotation_mode] if isinstance(rotation_mode, str) else list(rotation_mode)
    for i, j in enumerate(edit_bones):
        armature.bones[bones[j]][PROPERTY] = skeleton.joint_names[j]
        obj.pose.bones[bones[j]].rotation_mode = modes[i % len(modes)]
    obj.location = location
    obj.rotation_euler = rotation
    obj.scale = (scale,) * 3 if np.isscalar(scale) else scale
    bpy.context.view_layer.update()
    return obj


def key_take(
    obj: bpy.types.Object,
    frames: np.ndarray,
    start_frame: float = 1.0,
    frame_step: float = 1.0,
    action_name: str | None = None,
) -> bpy.types.Action:
    """Key data-set rows (T, 3 + 3J) onto a rig from :func:`build_rig`, one row every
    ``frame_step`` frames from ``start_frame``, into a new action it assigns.
    Columns 0-2 are the root's position (mm) in the rig's own space."""
    info = obj.data[PROPERTY]
    skeleton = get_skeleton(info["skeleton"])
    frames = np.asarray(frames, dtype=np.float64)
    rest_locals = np.swapaxes(expmap_to_rotmat(rest_expmaps(skeleton, info["rest"])), -1, -2)
    rest_globals = forward_kinematics_with_rotations(rest_frame(skeleton, info["rest"]), skeleton)[
        1
    ]
    local = local_rotations(frames, skeleton)  # (T, J, 3, 3)
    times = start_frame + frame_step * np.arange(len(frames))
    channels = []
    for bone in obj.data.bones:
        if PROPERTY not in bone:  # a bone added after generation: not keyed
            continue
        j = skeleton.index(bone[PROPERTY])
        rest = rotation_part(np.array(bone.matrix_local))
        parent_rest = rest_globals[skeleton.parents[j]] if j else np.eye(3)
        # basis = B.T C G_rest[parent] (L L_rest.T) G_rest[parent].T C.T B, B the bone's rest
        to_bone = rest.T @ _C @ parent_rest
        basis = to_bone @ local[:, j] @ rest_locals[j].T @ to_bone.T
        mode = obj.pose.bones[bone.name].rotation_mode
        path = f'pose.bones["{bpy.utils.escape_identifier(bone.name)}"]'
        values = rotation_to_channels(basis, mode)
        channels.extend(
            (f"{path}.{rotation_path(mode)}", i, bone.name, values[:, i])
            for i in range(values.shape[1])
        )
        if j == 0:
            head = info["scale"] * frames[:, :3] @ _C.T
            location = (head - np.array(bone.head_local)) @ rest  # rest.T @ (head - rest head)
            channels.extend((f"{path}.location", i, bone.name, location[:, i]) for i in range(3))
    action = bpy.data.actions.new(action_name or f"{obj.name} take")
    key_channels(action, obj, times, channels)
    assign(obj, action)
    return action


def walking_rig(
    seconds: float = 5.0, *, skeleton: str = "h36m", name: str = "Walker",
    action_name: str = "walk", **rig_options,
) -> bpy.types.Object:
    """A generated rig (:func:`build_rig`, ``rig_options`` passed on) keyed with
    ``seconds`` of the procedural walk (:func:`motion_core.sample_takes.walk_cycle`) at
    25 rows a second from frame 1: the tests', the demo's and the benchmarks' take."""
    canonical = get_skeleton(skeleton)
    obj = build_rig(canonical, name=name, **rig_options)
    walk = rows_to_absolute(walk_cycle(canonical, seconds), canonical)
    key_take(obj, walk, action_name=action_name)
    return obj
