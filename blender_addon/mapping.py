"""Which rig bone stands for which canonical joint: presets, auto-detection, storage.

A mapping is a dict ``{canonical joint name: bone name}`` for one skeleton
(``"h36m"`` or ``"cmu"``); joints it leaves out have no bone (see
:mod:`motion_core.retarget` for how they are filled).

Presets name the bones of common conventions: ``canonical`` (the skeleton's
own joint names, which for CMU are the names of the widely used CMU BVH
conversion that Blender's BVH importer keeps), ``mixamo`` and ``rigify``
(deform bones, ``DEF-...``). Detection compares names through
:func:`name_key`, which drops namespaces (``mixamorig:``, ``mixamorig1:``,
``Armature|``) and a leading ``DEF`` token, ignores case and separators, and
reads the side from any of ``Left``/``Right``/``L``/``R`` as a word (``LeftArm``,
``L_Wrist``, ``LThumb``, ``thigh.L``, ``upleg_l``, ``Bip01 L Thigh``), so every
preset also matches those spellings.

The mapping lives on the armature data-block as custom properties
(``armature["motion_mapping"][skeleton] = {joint: bone}``), so it is saved
with the file and can be edited (:func:`set_joint_bone`); :func:`mapping_for`
uses the stored one, or detects and stores one, and validates it.

Only Python's standard library is used: the functions take any mapping-like
ID block (``bpy.types.Armature``) or plain dict.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping, MutableMapping
from dataclasses import dataclass

from motion_core.skeleton import Skeleton, get_skeleton

PROPERTY = "motion_mapping"
_SIDES = {"l": "left", "left": "left", "r": "right", "right": "right"}
_DROPPED_PREFIXES = {"def"}
_TOKEN = re.compile(r"[A-Z]+(?=[A-Z][a-z])|[A-Z]?[a-z]+|[A-Z]+|\d+")


class MappingError(ValueError):
    """A bone mapping that cannot drive the conversion; the message says what to fix."""


def name_key(bone_name: str) -> tuple[str, str]:
    """A bone name -> (side, core) for matching: ``"mixamorig1:LeftUpLeg"``,
    ``"upleg.L"`` and ``"Left_Up_Leg"`` all give ``("left", "upleg")``."""
    name = re.split(r"[:|]", bone_name)[-1]
    tokens = [t for chunk in re.split(r"[\s._\-]+", name) for t in _TOKEN.findall(chunk)]
    if tokens and tokens[0].lower() in _DROPPED_PREFIXES and len(tokens) > 1:
        tokens = tokens[1:]
    side = ""
    for i, token in enumerate(tokens):
        if token.lower() in _SIDES:
            side = _SIDES[token.lower()]
            del tokens[i]
            break
    else:  # all-lowercase run-together names: "leftupleg"
        first = tokens[0].lower() if tokens else ""
        for word in ("left", "right"):
            if first.startswith(word) and len(first) > len(word):
                side, tokens = word, [first[len(word) :], *tokens[1:]]
                break
    return side, "".join(t.lower() for t in tokens)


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

# Joints without which the conversion means little: the spine, head and limbs.
REQUIRED_JOINTS = {
    "h36m": ("Hips", "Spine1", "Neck", "Head", "LeftUpLeg", "LeftLeg", "LeftFoot", "RightUpLeg",
             "RightLeg", "RightFoot", "LeftArm", "LeftForeArm", "LeftHand", "RightArm",
             "RightForeArm", "RightHand"),
    "cmu": ("Hips", "Spine1", "Neck1", "Head", "LeftUpLeg", "LeftLeg", "LeftFoot", "RightUpLeg",
            "RightLeg", "RightFoot", "LeftArm", "LeftForeArm", "LeftHand", "RightArm",
            "RightForeArm", "RightHand"),
}  # fmt: skip


# ---- detection and validation ----------------------------------------------------
@dataclass(frozen=True)
class DetectedMapping:
    joints: dict[str, str]  # canonical joint -> bone
    preset: str  # the preset whose names matched best


def detect_mapping(
    bone_names: Iterable[str], skeleton: str, presets: Iterable[str] | None = None
) -> DetectedMapping:
    """The preset (of ``presets``, default all) that matches most of ``bone_names``
    (required joints first) and the mapping it gives. A bone whose name equals the
    preset's exactly wins a tie."""
    bone_names = list(bone_names)
    by_key: dict[tuple[str, str], list[str]] = {}
    for bone in bone_names:
        by_key.setdefault(name_key(bone), []).append(bone)
    best, best_score = DetectedMapping({}, ""), (-1, -1)
    for preset_name, preset in PRESETS[skeleton].items():
        if presets is not None and preset_name not in presets:
            continue
        joints = {}
        for joint, preset_bone in preset.items():
            candidates = by_key.get(name_key(preset_bone), []) if preset_bone else []
            if candidates:
                exact = [b for b in candidates if re.split(r"[:|]", b)[-1] == preset_bone]
                joints[joint] = (exact or candidates)[0]
        score = (sum(j in joints for j in REQUIRED_JOINTS[skeleton]), len(joints))
        if score > best_score:
            best, best_score = DetectedMapping(joints, preset_name), score
    return best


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
            "bone mapping: " + "; ".join(problems) + ". Set the bones in the armature's mapping "
            f"(custom property {PROPERTY!r}) or rename them."
        )


# ---- storage on the armature -----------------------------------------------------
def stored_mapping(armature: Mapping, skeleton: str) -> dict[str, str] | None:
    """The mapping saved on ``armature`` (a ``bpy.types.Armature``) for ``skeleton``, if any."""
    store = armature.get(PROPERTY)
    if store is None or skeleton not in store:
        return None
    return {joint: str(bone) for joint, bone in dict(store[skeleton]).items() if bone}


def store_mapping(armature: MutableMapping, skeleton: str, joints: Mapping[str, str]) -> None:
    """Save ``joints`` on ``armature`` for ``skeleton``, replacing what was there."""
    store = dict(armature.get(PROPERTY, {}))
    store = {name: dict(value) for name, value in store.items()}
    store[skeleton] = {joint: bone for joint, bone in joints.items() if bone}
    armature[PROPERTY] = store


def set_joint_bone(armature: MutableMapping, skeleton: str, joint: str, bone: str | None) -> None:
    """Edit one entry of the stored mapping (``None`` or ``""`` unmaps the joint)."""
    if joint not in get_skeleton(skeleton).joint_names:
        raise MappingError(f"{joint!r} is not a {skeleton} joint")
    joints = stored_mapping(armature, skeleton) or {}
    if bone:
        joints[joint] = bone
    else:
        joints.pop(joint, None)
    store_mapping(armature, skeleton, joints)


def mapping_for(armature, skeleton: str, bone_names: Iterable[str] | None = None) -> dict[str, str]:
    """The stored mapping of ``armature`` for ``skeleton``, or a detected one (then
    stored), validated against its bones. Bone names default to ``armature.bones``."""
    bone_names = [b.name for b in armature.bones] if bone_names is None else list(bone_names)
    joints = stored_mapping(armature, skeleton)
    if joints is None:
        joints = detect_mapping(bone_names, skeleton).joints
        validate_mapping(joints, skeleton, bone_names)
        store_mapping(armature, skeleton, joints)
        return joints
    validate_mapping(joints, skeleton, bone_names)
    return joints
