"""Which rig bone stands for which canonical joint: detection, storage on the armature, presets.

A mapping is a dict ``{canonical joint name: bone name}`` for one skeleton
(``"h36m"`` or ``"cmu"``); joints it leaves out have no bone (see
:mod:`motion_core.retarget` for how they are filled).

:func:`detect_mapping` reads an armature's bones (names, parents, rest heads and
tails in armature space, and the orientation of the object that uses the
armature) into :mod:`motion_core.humanoid`, which maps any humanoid rig from
its names and its structure together and says, per joint, how sure it is:
``names+structure``, ``structure``, ``names`` or ``guess``. A rig Rigify generated
(:func:`is_rigify`) maps its deform (``DEF-``) bones by the ``rigify`` preset:
its controls hang from mechanism bones, so its hierarchy is no skeleton.

The mapping lives on the armature data-block as custom properties, saved with
the file: ``armature["motion_mapping"][skeleton] = {joint: bone}`` and, beside
it, ``armature["motion_mapping_confidence"][skeleton] = {"joints": {joint:
level}, "notes": [...]}``. :func:`mapping_for` uses the stored mapping, or
detects and stores one, and validates it; :func:`set_joint_bone` edits one
joint (its level becomes ``set by hand``).

Presets name the bones of common conventions: ``canonical`` (the skeleton's own
joint names, which for CMU are the names of the widely used CMU BVH conversion
that Blender's BVH importer keeps), ``mixamo`` and ``rigify`` (deform bones,
``DEF-...``). :mod:`sample_rigs` names its generated rigs with them;
:func:`preset_mapping` applies one to a rig whose bones carry those names in any
spelling (:func:`motion_core.humanoid.name_key`).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, MutableMapping
from dataclasses import replace

import bpy
import numpy as np

from motion_core import humanoid
from motion_core.humanoid import NAMES, REQUIRED_JOINTS, JointMapping, NotHumanoidError, RigBones
from motion_core.skeleton import Skeleton, get_skeleton

PROPERTY = "motion_mapping"
CONFIDENCE = "motion_mapping_confidence"
USER = "set by hand"  # the level of a joint the user (or a preset) mapped


class MappingError(ValueError):
    """A bone mapping that cannot drive the conversion; the message says what to fix."""


# ---- presets ---------------------------------------------------------------------
def _both_sides(
    left: dict[str, str | None], swaps: tuple[tuple[str, str], ...]
) -> dict[str, str | None]:
    """Left-side entries -> entries for both sides, renaming joint and bone by ``swaps``."""

    def mirror(name: str | None) -> str | None:
        if name is None:
            return None
        for a, b in swaps:
            name = name.replace(a, b)
        return name

    return {**left, **{mirror(joint): mirror(bone) for joint, bone in left.items()}}


_JOINT_SWAPS = (("Left", "Right"), ("L_", "R_"), ("LThumb", "RThumb"), ("LHip", "RHip"))
_RIGIFY = _JOINT_SWAPS + ((".L", ".R"),)

_H36M_CENTRE = {
    "mixamo": {"Hips": "Hips", "Spine": "Spine", "Spine1": "Spine2", "Neck": "Neck",
               "Head": "Head", "Head_end": "HeadTop_End"},
    "rigify": {"Hips": "DEF-spine", "Spine": "DEF-spine.001", "Spine1": "DEF-spine.003",
               "Neck": "DEF-spine.004", "Head": "DEF-spine.006", "Head_end": None},
}  # fmt: skip
_H36M_LEFT = {
    "mixamo": {"LeftUpLeg": "LeftUpLeg", "LeftLeg": "LeftLeg", "LeftFoot": "LeftFoot",
               "LeftToeBase": "LeftToeBase", "LeftToeBase_end": "LeftToe_End",
               "LeftShoulder": "LeftShoulder", "LeftArm": "LeftArm", "LeftForeArm": "LeftForeArm",
               "LeftHand": "LeftHand", "LeftHandThumb": "LeftHandThumb1",
               "LeftHandThumb_end": "LeftHandThumb2", "L_Wrist_End": "LeftHandIndex1",
               "L_Wrist_End_end": "LeftHandIndex2"},
    "rigify": {"LeftUpLeg": "DEF-thigh.L", "LeftLeg": "DEF-shin.L", "LeftFoot": "DEF-foot.L",
               "LeftToeBase": "DEF-toe.L", "LeftToeBase_end": None,
               "LeftShoulder": "DEF-shoulder.L", "LeftArm": "DEF-upper_arm.L",
               "LeftForeArm": "DEF-forearm.L", "LeftHand": "DEF-hand.L",
               "LeftHandThumb": "DEF-thumb.01.L", "LeftHandThumb_end": "DEF-thumb.02.L",
               "L_Wrist_End": "DEF-f_middle.01.L", "L_Wrist_End_end": "DEF-f_middle.02.L"},
}  # fmt: skip
_CMU_CENTRE = {
    "mixamo": {"Hips": "Hips", "LowerBack": "Spine", "Spine": "Spine1", "Spine1": "Spine2",
               "Neck": None, "Neck1": "Neck", "Head": "Head", "Head_end": "HeadTop_End"},
    "rigify": {"Hips": "DEF-spine", "LowerBack": "DEF-spine.001", "Spine": "DEF-spine.002",
               "Spine1": "DEF-spine.003", "Neck": None, "Neck1": "DEF-spine.004",
               "Head": "DEF-spine.006", "Head_end": None},
}  # fmt: skip
_CMU_LEFT = {
    "mixamo": {"LHipJoint": None, "LeftUpLeg": "LeftUpLeg", "LeftLeg": "LeftLeg",
               "LeftFoot": "LeftFoot", "LeftToeBase": "LeftToeBase",
               "LeftToeBase_end": "LeftToe_End", "LeftShoulder": "LeftShoulder",
               "LeftArm": "LeftArm", "LeftForeArm": "LeftForeArm", "LeftHand": "LeftHand",
               "LeftFingerBase": None, "LeftHandIndex1": "LeftHandIndex1",
               "LeftHandIndex1_end": "LeftHandIndex2", "LThumb": "LeftHandThumb1",
               "LThumb_end": "LeftHandThumb2"},
    "rigify": {"LHipJoint": None, "LeftUpLeg": "DEF-thigh.L", "LeftLeg": "DEF-shin.L",
               "LeftFoot": "DEF-foot.L", "LeftToeBase": "DEF-toe.L", "LeftToeBase_end": None,
               "LeftShoulder": "DEF-shoulder.L", "LeftArm": "DEF-upper_arm.L",
               "LeftForeArm": "DEF-forearm.L", "LeftHand": "DEF-hand.L", "LeftFingerBase": None,
               "LeftHandIndex1": "DEF-f_index.01.L", "LeftHandIndex1_end": "DEF-f_index.02.L",
               "LThumb": "DEF-thumb.01.L", "LThumb_end": "DEF-thumb.02.L"},
}  # fmt: skip


def _presets(skeleton: Skeleton, centre: dict, left: dict) -> dict[str, dict[str, str | None]]:
    presets = {"canonical": {name: name for name in skeleton.joint_names}}
    for convention, swaps in (("mixamo", _JOINT_SWAPS), ("rigify", _RIGIFY)):
        presets[convention] = {**centre[convention], **_both_sides(left[convention], swaps)}
    for name, preset in presets.items():
        assert set(preset) == set(skeleton.joint_names), (skeleton.name, name)
    return presets


PRESETS: dict[str, dict[str, dict[str, str | None]]] = {
    "h36m": _presets(get_skeleton("h36m"), _H36M_CENTRE, _H36M_LEFT),
    "cmu": _presets(get_skeleton("cmu"), _CMU_CENTRE, _CMU_LEFT),
}

# ---- detection ---------------------------------------------------------------------
RIGIFY_HELPER_PREFIXES = ("DEF-", "ORG-", "MCH-")  # bones Rigify generates for its machinery


def is_rigify(armature: bpy.types.Armature) -> bool:
    """Whether ``armature`` is a rig Rigify generated: its ``rig_id`` and its deform,
    original and mechanism bones."""
    if "rig_id" not in armature:
        return False
    prefixes = {bone.name[:4] for bone in armature.bones}
    return all(prefix in prefixes for prefix in RIGIFY_HELPER_PREFIXES)


def _rigify_mapping(armature: bpy.types.Armature, skeleton: str) -> JointMapping:
    """A Rigify rig's deform bones, named by its generator (the ``rigify`` preset): the
    bones the mesh follows, whatever drives them."""
    joints = preset_mapping([bone.name for bone in armature.bones], skeleton, "rigify")
    note = ("a Rigify rig: its deform (DEF-) bones are read and the continuation is keyed on "
            "the controls that drive them")
    return JointMapping(skeleton, joints, dict.fromkeys(joints, NAMES), (note,))


def _owner(armature: bpy.types.Armature) -> bpy.types.Object | None:
    """The one object that uses ``armature``, if exactly one does."""
    users = [obj for obj in bpy.data.objects if obj.data == armature]
    return users[0] if len(users) == 1 else None


def rig_bones(
    armature: bpy.types.Armature, world: np.ndarray | None = None, posed: bool = False
) -> RigBones:
    """An armature's bones for :func:`motion_core.humanoid.detect_humanoid`. ``world``
    (4, 4): the object's world matrix, which gives the world's up and Blender's usual
    facing (-Y) in armature space; by default the matrix of the one object using
    ``armature`` (the identity when several or none do). ``posed``: the bones where that
    object's pose puts them now, not where they rest."""
    owner = _owner(armature)
    if world is None:
        world = np.eye(4) if owner is None else np.array(owner.matrix_world)
    bones = owner.pose.bones if posed else armature.bones
    names = tuple(bone.name for bone in bones)
    index = {name: i for i, name in enumerate(names)}
    parents = np.array([index[b.parent.name] if b.parent else -1 for b in bones], dtype=int)
    ends = {}
    for attribute in ("head", "tail") if posed else ("head_local", "tail_local"):
        buffer = np.empty(3 * len(bones), dtype=np.float32)
        bones.foreach_get(attribute, buffer)
        ends[attribute[:4]] = buffer.reshape(-1, 3).astype(np.float64)
    to_armature = np.linalg.inv(np.asarray(world, dtype=np.float64)[:3, :3])
    return RigBones(
        names, parents, ends["head"], ends["tail"],
        up=to_armature @ (0.0, 0.0, 1.0), forward=to_armature @ (0.0, -1.0, 0.0),
    )


# Detections by the bones' data: the panel redraws often and asks each time.
_DETECTED: dict[tuple, humanoid.Humanoid | NotHumanoidError] = {}


def _detected(bones: RigBones) -> humanoid.Humanoid | NotHumanoidError:
    key = (bones.names, *(a.tobytes() for a in (bones.parents, bones.heads, bones.tails,
                                                bones.up, bones.forward)))
    if key not in _DETECTED:
        if len(_DETECTED) >= 16:
            del _DETECTED[next(iter(_DETECTED))]
        try:
            _DETECTED[key] = humanoid.detect_humanoid(bones)
        except NotHumanoidError as error:
            _DETECTED[key] = error
    return _DETECTED[key]


# A pose that shows the structure once shows it for good: by bone names, parents and
# the take scanned (a rig that had no take, or another one, is scanned again).
_POSED: dict[tuple, humanoid.Humanoid | None] = {}
_SCANNED_POSES = 8


def _detected_in_poses(armature, owner) -> humanoid.Humanoid | None:
    """The structure read from the pose now, else from poses across the take (a run or
    a kick may not show legs hanging below the spine at every frame); None if none does."""
    bones = armature.bones
    action = owner.animation_data.action if owner.animation_data else None
    key = (tuple(b.name for b in bones), tuple(b.parent.name if b.parent else "" for b in bones),
           action.name if action is not None else None)
    if key in _POSED:
        return _POSED[key]
    found = _detected(rig_bones(armature, posed=True))
    if isinstance(found, NotHumanoidError) and action is not None:
        scene = bpy.context.scene
        current = scene.frame_current, scene.frame_subframe
        start, end = action.frame_range
        try:
            for frame in np.linspace(start, end, _SCANNED_POSES):
                scene.frame_set(int(round(frame)))
                found = _detected(rig_bones(armature, posed=True))
                if not isinstance(found, NotHumanoidError):
                    break
            scene.frame_set(current[0], subframe=current[1])
        except (AttributeError, RuntimeError):  # a panel's draw may not change frames
            return None
    _POSED[key] = None if isinstance(found, NotHumanoidError) else found
    return _POSED[key]


def detect_humanoid(armature: bpy.types.Armature) -> humanoid.Humanoid:
    """The humanoid roles of ``armature``'s bones; raises :class:`MappingError` (saying
    why) for a rig that is not a humanoid. Where the rest pose is no standing figure
    (BVH files whose every bone rests along one axis, the joint orients baked into the
    motion), the pose the character is in now decides the structure instead."""
    found = _detected(rig_bones(armature))
    owner = _owner(armature)
    if isinstance(found, NotHumanoidError) and owner is not None and owner.pose is not None:
        posed = _detected_in_poses(armature, owner)
        if posed is not None:
            note = (f"the rest pose is no standing figure ({found}); the structure was read "
                    "from the take's poses")
            return replace(posed, notes=(*posed.notes, note))
    if isinstance(found, NotHumanoidError):
        raise MappingError(
            f"cannot map the bones of {armature.name}: {found}. Map its joints by hand "
            "(Bone Mapping in the Motion panel)"
        )
    return found


def detect_mapping(armature: bpy.types.Armature, skeleton: str) -> JointMapping:
    """The detected mapping of ``armature`` for ``skeleton``, each joint with its level
    (nothing is stored); raises :class:`MappingError` for a rig that is not a humanoid.
    A Rigify rig maps its deform bones (the structure of its controls is no skeleton)."""
    if is_rigify(armature):
        return _rigify_mapping(armature, skeleton)
    return detect_humanoid(armature).joints(skeleton)


def skeleton_for(armature: bpy.types.Armature, preferred: str) -> str:
    """The skeleton to use for ``armature``: one with a stored, complete mapping (the
    more joints, the better), else ``preferred`` where the detected mapping has all its
    required joints, else the skeleton the detected mapping covers best (the share of
    its joints with a bone, then the number of bones used)."""
    stored = {}
    for name in sorted(PRESETS):
        joints = stored_mapping(armature, name)
        if joints is not None and not missing_required(joints, name):
            stored[name] = len(joints)
    if stored:
        return max(stored, key=stored.get)
    if not missing_required(detect_mapping(armature, preferred).joints, preferred):
        return preferred

    def coverage(name):
        joints = detect_mapping(armature, name).joints
        return len(joints) / get_skeleton(name).num_joints, len(joints)

    return max(sorted(PRESETS), key=coverage)


def preset_mapping(bone_names: Iterable[str], skeleton: str, preset: str) -> dict[str, str]:
    """The joints of ``preset`` (a name in :data:`PRESETS`) whose bones ``bone_names``
    has in any spelling; a bone whose name equals the preset's exactly wins."""
    if preset not in PRESETS[skeleton]:
        raise MappingError(
            f"no mapping preset {preset!r} for {skeleton}; use one of "
            f"{', '.join(sorted(PRESETS[skeleton]))}"
        )
    by_key: dict[tuple[str, str], list[str]] = {}
    for bone in bone_names:
        by_key.setdefault(humanoid.name_key(bone), []).append(bone)
    joints = {}
    for joint, preset_bone in PRESETS[skeleton][preset].items():
        candidates = by_key.get(humanoid.name_key(preset_bone), []) if preset_bone else []
        if candidates:
            exact = [b for b in candidates if b.split(":")[-1].split("|")[-1] == preset_bone]
            joints[joint] = (exact or candidates)[0]
    return joints


# ---- validation ---------------------------------------------------------------------
def missing_required(joints: Mapping[str, str], skeleton: str) -> list[str]:
    return [j for j in REQUIRED_JOINTS[skeleton] if not joints.get(j)]


def validate_mapping(joints: Mapping[str, str], skeleton: str, bone_names: Iterable[str]) -> None:
    """Raise :class:`MappingError` naming what is wrong: required joints without a
    bone, joints or bones that do not exist, a bone given to two joints."""
    bone_names = set(bone_names)
    known = set(get_skeleton(skeleton).joint_names)
    problems = []
    if missing := missing_required(joints, skeleton):
        problems.append(f"no bone for the required {skeleton} joints {', '.join(missing)}")
    if unknown := sorted(set(joints) - known):
        problems.append(f"{', '.join(unknown)} are not {skeleton} joints")
    if absent := sorted({b for b in joints.values() if b and b not in bone_names}):
        problems.append(f"the armature has no bones named {', '.join(absent)}")
    used: dict[str, list[str]] = {}
    for joint, bone in joints.items():
        if bone:
            used.setdefault(bone, []).append(joint)
    if shared := {b: js for b, js in used.items() if len(js) > 1}:
        problems.append(
            "; ".join(f"bone {b} is mapped to {', '.join(js)}" for b, js in shared.items())
        )
    if problems:
        raise MappingError(
            "bone mapping: " + "; ".join(problems) + ". Set the bones in the Motion panel's "
            f"Bone Mapping (stored in the armature's custom property {PROPERTY!r})."
        )


# ---- storage on the armature -----------------------------------------------------
def _stored_group(armature: Mapping, name: str) -> Mapping:
    """The custom property ``name`` of ``armature`` as the mapping of skeletons it should
    be ({} where absent); refuses another kind of value, as an FBX round trip leaves it."""
    store = armature.get(name, {})
    if not hasattr(store, "keys") or any(not hasattr(store[key], "keys") for key in store.keys()):
        raise MappingError(
            f"{getattr(armature, 'name', 'the armature')}'s custom property {name!r} is a "
            f"{type(store).__name__}, not a group of bone names per skeleton (an FBX export "
            "turns custom properties into text): delete it in the armature's Object Data > "
            "Custom Properties, then map the bones again in the Motion panel's Bone Mapping"
        )
    return store


def stored_mapping(armature: Mapping, skeleton: str) -> dict[str, str] | None:
    """The mapping saved on ``armature`` (a ``bpy.types.Armature``) for ``skeleton``, if any."""
    store = _stored_group(armature, PROPERTY)
    if skeleton not in store:
        return None
    return {joint: str(bone) for joint, bone in dict(store[skeleton]).items() if bone}


def stored_confidence(armature: Mapping, skeleton: str) -> tuple[dict[str, str], list[str]]:
    """The levels ({joint: level}) and detection notes saved beside the mapping."""
    saved = _stored_group(armature, CONFIDENCE).get(skeleton, {})
    return {j: str(level) for j, level in dict(saved.get("joints", {})).items()}, [
        str(note) for note in saved.get("notes", [])
    ]


def store_mapping(
    armature: MutableMapping,
    skeleton: str,
    joints: Mapping[str, str],
    levels: Mapping[str, str] | None = None,
    notes: Iterable[str] = (),
) -> None:
    """Save ``joints`` on ``armature`` for ``skeleton``, replacing what was there, with
    each joint's level (default :data:`USER`) and the detection's notes."""
    joints = {joint: bone for joint, bone in joints.items() if bone}
    levels = {joint: (levels or {}).get(joint, USER) for joint in joints}
    for name, value in ((PROPERTY, joints), (CONFIDENCE, {"joints": levels, "notes": list(notes)})):
        store = _stored_group(armature, name)
        store = store.to_dict() if hasattr(store, "to_dict") else dict(store)  # ID properties
        store[skeleton] = value
        armature[name] = store


def set_joint_bone(
    armature: bpy.types.Armature, skeleton: str, joint: str, bone: str | None
) -> None:
    """Edit one joint of the stored mapping (``None`` or ``""`` unmaps it); with no
    stored mapping yet, the detected one (if any) is the one edited."""
    if joint not in get_skeleton(skeleton).joint_names:
        raise MappingError(f"{joint!r} is not a {skeleton} joint")
    joints = stored_mapping(armature, skeleton)
    levels, notes = stored_confidence(armature, skeleton)
    if joints is None:
        try:
            detected = detect_mapping(armature, skeleton)
            joints, levels, notes = dict(detected.joints), dict(detected.levels), detected.notes
        except MappingError:
            joints, levels, notes = {}, {}, []
    if bone:
        joints[joint], levels[joint] = bone, USER
    else:
        joints.pop(joint, None)
    store_mapping(armature, skeleton, joints, levels, notes)


def mapping_for(armature, skeleton: str, bone_names: Iterable[str] | None = None) -> dict[str, str]:
    """The stored mapping of ``armature`` for ``skeleton``, or a detected one (then
    stored with its levels), validated against its bones. Bone names default to
    ``armature.bones``."""
    bone_names = [b.name for b in armature.bones] if bone_names is None else list(bone_names)
    joints = stored_mapping(armature, skeleton)
    if joints is None:
        detected = detect_mapping(armature, skeleton)
        validate_mapping(detected.joints, skeleton, bone_names)
        store_mapping(armature, skeleton, detected.joints, detected.levels, detected.notes)
        return dict(detected.joints)
    validate_mapping(joints, skeleton, bone_names)
    return joints
