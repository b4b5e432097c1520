"""Control rigs: the take read from the bones the mesh follows, the continuation keyed on
the controls the animator keys.

On a rig Rigify generated the mapped bones are its deform (``DEF-``) bones, which
constraints set from mechanism bones that follow the controls; keys on the deform
bones would be overridden. So:

* :func:`plan_controls` finds, with the take at the cut, which control turns each
  mapped bone as one rigid piece. Each candidate control is turned a little and
  Blender evaluates the rig: a mapped bone that turns exactly as the control does
  follows it. A joint takes, of the controls it follows, one the take keys (else,
  for the root and for a limb switched to FK, one it must key), the one that carries
  the fewest other mapped bones; a control wanted by two joints goes to the deeper.
  A limb in IK keeps its IK: its IK control is placed where the predicted foot (or
  hand) is and the knee goes where the IK puts it, its pole (or the chain's swing)
  held. Switching such a limb to FK instead (``switch_ik``: its ``IK_FK`` property
  and FK controls keyed) follows the prediction more closely on the tests' walk
  (1.5 against 2.6 mm from the plain rig's, feet sliding as there, not 1.6 times
  as much), but it keys channels the take does not key, and Blender leaves on those
  the values the result gave them wherever the take plays again (its ghost,
  Discard, the next Continue's history).
* :func:`write_controls` keys the continuation on those controls only: frame by
  frame each control is turned (the root's control also moved) until the evaluated
  mapped bones take the predicted world pose, a few evaluations a frame. Every other
  pose channel the take keys is held at its value at the cut, so nothing of the take
  after the cut plays on; ``DEF-``/``ORG-``/``MCH-`` bones are never keyed.

Mapped bones no control turns on its own (Rigify's middle spine, set between hips
and chest) follow the controls around them; the notes say which.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

import bpy
import numpy as np
from mathutils import Matrix

from motion_core import retarget
from motion_core.motion import CanonicalMotion
from motion_core.retarget import RigBinding
from motion_core.timing import ModelClock

from . import actions
from .mapping import RIGIFY_HELPER_PREFIXES, is_rigify

SWITCH = "IK_FK"  # Rigify's limb switch, a custom property of the limb's parent control
FK = 1.0  # the switch's value where the FK controls drive the limb (0 follows IK)
NUDGE = 0.02  # rad: the test turn of a candidate control, well above float noise
RIGID = 0.1  # a bone follows a control if its new direction is within 10 % of the turn
NEAR = 0.25  # of a mapped bone's length: a control whose rest head is this close is a candidate
SOLVED = 1e-5  # rad and rig-height fraction: a frame's controls are solved
MAX_SOLVE_PASSES = 12  # evaluations per frame at most: more than the control chains are deep
_BONE_PATH = re.compile(r'^pose\.bones\["((?:[^"\\]|\\.)*)"\]')


class ControlRigError(ValueError):
    """A control rig whose mapped bones the continuation cannot be written through."""


@dataclass(frozen=True)
class ControlPlan:
    """Which controls carry the continuation, found with the take at the cut."""

    controls: tuple[str, ...]  # pose-bone names of the keyed controls
    joints: np.ndarray  # (C,) the canonical joint each control turns
    offsets: np.ndarray  # (C, 4, 4) the control's matrix in its joint's bone frame
    placed: np.ndarray  # (C,) the control's position too (the root's), else its rotation
    carriers: np.ndarray  # (C,) the earlier control that carries each one (-1: none)
    switches: tuple[str, ...]  # bones whose IK_FK switch goes to FK after the cut
    notes: tuple[str, ...]


def _evaluated(obj) -> np.ndarray:
    """Every pose bone's evaluated matrix (armature space). -> (B, 4, 4)"""
    bones = obj.evaluated_get(bpy.context.evaluated_depsgraph_get()).pose.bones
    buffer = np.empty(len(bones) * 16, dtype=np.float32)
    bones.foreach_get("matrix", buffer)
    return np.swapaxes(buffer.reshape(-1, 4, 4), -1, -2).astype(np.float64)


def _unit(matrices: np.ndarray) -> np.ndarray:
    """Matrices without their scale: rotation and position. (..., 4, 4) -> (..., 4, 4)"""
    out = matrices.copy()
    out[..., :3, :3] /= np.linalg.norm(matrices[..., :3, :3], axis=-2, keepdims=True)
    return out


def _turn(matrices_before: np.ndarray, matrices_after: np.ndarray) -> np.ndarray:
    """Rotation taking each before to its after, in armature space. -> (..., 3, 3)"""
    before = _unit(matrices_before)[..., :3, :3]
    return _unit(matrices_after)[..., :3, :3] @ np.swapaxes(before, -1, -2)


def keyed_bones(obj, action: bpy.types.Action) -> set[str]:
    """Names of the pose bones ``action`` animates on ``obj``."""
    found = (_BONE_PATH.match(curve.data_path) for curve in actions.fcurves_of(action, obj))
    return {match.group(1).replace('\\"', '"').replace("\\\\", "\\") for match in found if match}


class _SavedPose:
    """Every pose bone's transform values and the switches, put back on exit."""

    _VALUES = (("location", 3), ("rotation_quaternion", 4), ("rotation_euler", 3),
               ("rotation_axis_angle", 4), ("scale", 3))

    def __init__(self, obj, switches: Sequence[str]):
        self.obj, bones = obj, obj.pose.bones
        self.values = {}
        for name, width in self._VALUES:
            self.values[name] = np.empty(len(bones) * width, dtype=np.float32)
            bones.foreach_get(name, self.values[name])
        self.switches = {name: bones[name][SWITCH] for name in switches}

    def __enter__(self):
        return self

    def __exit__(self, *_):
        bones = self.obj.pose.bones
        for name, values in self.values.items():
            bones.foreach_set(name, values)
        for name, value in self.switches.items():
            bones[name][SWITCH] = value
        self.obj.update_tag()  # drivers read custom properties set from Python only so
        bpy.context.view_layer.update()


def _limb_switches(obj) -> list[str]:
    return [pb.name for pb in obj.pose.bones if SWITCH in pb.keys()]


def _switch_to_fk(obj, mapped: np.ndarray) -> tuple[list[str], set[int], list[str]]:
    """Turn every Rigify limb in IK (its switch under FK) to FK in the pose now.
    -> (the switch bones turned, the mapped bones they move, notes naming both)."""
    turned, moved, notes = [], set(), []
    names = [pb.name for pb in obj.pose.bones]
    for bone in _limb_switches(obj):
        value = float(obj.pose.bones[bone][SWITCH])
        if value >= FK - 1e-6:
            continue
        before = _evaluated(obj)[mapped]
        obj.pose.bones[bone][SWITCH] = FK
        obj.update_tag()  # drivers read custom properties set from Python only so
        bpy.context.view_layer.update()
        limb = mapped[np.abs(_evaluated(obj)[mapped] - before).max(axis=(1, 2)) > 1e-6]
        turned.append(bone)
        moved.update(int(b) for b in limb)
        notes.append(f"the limb of {bone} was in IK at the cut ({SWITCH} {value:g}): it goes "
                     f"on in FK ({SWITCH} {FK:g} after the cut), its FK controls keyed "
                     f"({', '.join(names[b] for b in limb) or 'no mapped bones'})")
    return turned, moved, notes


def _candidates(obj, binding: RigBinding, keyed: set[str], free: set[int]) -> list[int]:
    """Controls (no Rigify helper prefix) that may turn a mapped bone: those the take keys
    and those resting near the head of a mapped bone in ``free`` (the root's, a switched
    limb's), which may be keyed where the take keys none."""
    bones = obj.data.bones
    heads = np.array([bone.head_local for bone in bones])
    index = {pb.name: i for i, pb in enumerate(obj.pose.bones)}
    near = np.zeros(len(bones), bool)
    for b in free:
        bone = bones[obj.pose.bones[b].name]
        near |= np.linalg.norm(heads - np.array(bone.head_local), axis=1) < NEAR * bone.length
    return sorted(
        index[bone.name] for i, bone in enumerate(bones)
        if not bone.name.startswith(RIGIFY_HELPER_PREFIXES) and (near[i] or bone.name in keyed)
    )


def _followers(obj, candidates: list[int], mapped: np.ndarray) -> dict[int, set[int]]:
    """For each candidate control, the mapped bones (rig indices) that turn with it when it
    is turned a little (one evaluation each): their length along the same new direction.
    Their twist about it may lag (Rigify's upper limbs and spine spread it over several
    deform bones). -> {control: bones}"""
    axis = np.array([0.6, 0.48, 0.64])  # oblique: no bone's own axis
    nudge = Matrix.Rotation(NUDGE, 4, axis.tolist())
    bones = obj.pose.bones
    before = _evaluated(obj)
    directions = _unit(before[mapped])[:, :3, 1]
    followers = {}
    for c in candidates:
        bone = bones[c]
        held = bone.matrix_basis.copy()
        bone.matrix_basis = held @ nudge
        bpy.context.view_layer.update()
        after = _evaluated(obj)
        bone.matrix_basis = held
        own = _turn(before[c], after[c])
        if np.linalg.norm(own - np.eye(3)) < 0.1 * NUDGE:  # its constraints hold it still
            continue
        turned = _unit(after[mapped])[:, :3, 1]
        rigid = np.linalg.norm(turned - directions @ own.T, axis=-1) < RIGID * NUDGE
        followers[c] = {int(b) for b in mapped[rigid & ~np.all(np.isclose(turned, directions,
                                                                         atol=1e-7), axis=-1)]}
    bpy.context.view_layer.update()
    return followers


def _depth(parents: np.ndarray, j: int) -> int:
    depth = 0
    while parents[j] >= 0:
        j, depth = int(parents[j]), depth + 1
    return depth


def _choose(obj, binding: RigBinding, followers: dict[int, set[int]], keyed: set[str],
            switched: set[int]) -> tuple[dict[int, int], list[str]]:
    """Each joint's control (see the module doc). -> ({control: joint}, joints left to
    follow)."""
    names = [pb.name for pb in obj.pose.bones]
    index = {name: i for i, name in enumerate(names)}
    parents = np.array([index[pb.parent.name] if pb.parent else -1 for pb in obj.pose.bones])
    skeleton = binding.skeleton
    chosen: dict[int, int] = {}  # control -> joint
    left = []
    for j in np.argsort([_depth(skeleton.parents, j) for j in range(skeleton.num_joints)]):
        b = int(binding.joint_bones[j])
        if b < 0:
            continue
        pool = [c for c, carried in followers.items() if b in carried]
        if j != 0:  # a control that also carries the parent joint's bone cannot turn this one
            above = _mapped_parent_bone(binding, int(j))
            pool = [c for c in pool if above not in followers[c]]
        allowed = [c for c in pool if names[c] in keyed or j == 0 or b in switched]
        if not allowed:
            if j == 0:
                raise ControlRigError(
                    f"no control of {obj.name} turns its {names[b]} with the body: key its "
                    "torso (or root) control in the take")
            left.append(skeleton.joint_names[j])
            continue
        # The root's control carries most of the body (limbs in IK stay put), any other
        # the fewest bones: its own part.
        best = min(allowed, key=lambda c: (names[c] not in keyed,
                                           (-1 if j == 0 else 1) * len(followers[c]),
                                           -_depth(parents, c)))
        if best in chosen and j != 0:
            left.append(skeleton.joint_names[chosen[best]])
        chosen[best] = int(j)
    return chosen, left


def _placed(obj, binding: RigBinding, chosen: dict[int, int]) -> dict[int, bool]:
    """Whether each chosen control is placed (moved as well as turned): the root's, and
    any the control of its joint's nearest ancestor with one does not carry (an IK foot).
    -> {control: placed}"""
    carriers = _carriers(binding, chosen)
    return {control: carriers[control] < 0 or _stays(obj, carriers[control], control)
            for control in chosen}


def _carriers(binding: RigBinding, chosen: dict[int, int]) -> dict[int, int]:
    """The control of each chosen control's joint's nearest ancestor that has one (-1:
    none). -> {control: control}"""
    by_joint = {joint: control for control, joint in chosen.items()}
    carriers = {}
    for control, joint in chosen.items():
        ancestor = int(binding.skeleton.parents[joint])
        while ancestor >= 0 and ancestor not in by_joint:
            ancestor = int(binding.skeleton.parents[ancestor])
        carriers[control] = by_joint.get(ancestor, -1)
    return carriers


def _mapped_parent_bone(binding: RigBinding, j: int) -> int:
    """The bone of joint ``j``'s nearest canonical ancestor that has one (-1: none)."""
    parents = binding.skeleton.parents
    j = int(parents[j])
    while j >= 0 and binding.joint_bones[j] < 0:
        j = int(parents[j])
    return int(binding.joint_bones[j]) if j >= 0 else -1


def _stays(obj, carrier: int, bone: int) -> bool:
    """Whether ``bone``'s head stays where it is when ``carrier`` is turned a little (an
    IK foot does when the hips turn; anything that hangs from them moves)."""
    before = _evaluated(obj)[bone, :3, 3]
    pose_bone = obj.pose.bones[carrier]
    held = pose_bone.matrix_basis.copy()
    pose_bone.matrix_basis = held @ Matrix.Rotation(NUDGE, 4, (0.6, 0.48, 0.64))
    bpy.context.view_layer.update()
    after = _evaluated(obj)[bone, :3, 3]
    pose_bone.matrix_basis = held
    bpy.context.view_layer.update()
    return bool(np.linalg.norm(after - before) < 1e-3 * NUDGE * obj.data.bones[carrier].length)


def _active_constraints(pose_bone) -> list:
    return [c for c in pose_bone.constraints if c.enabled and c.influence > 0]


def refuse_constraint_driven(obj, binding: RigBinding) -> None:
    """Raise :class:`ControlRigError` naming the mapped bones (of a rig Rigify did not make)
    whose constraints override keys on them at the pose now: each such bone is turned a
    little and must turn as its keys say."""
    names = [pb.name for pb in obj.pose.bones]
    suspects = [(j, int(b)) for j, b in enumerate(binding.joint_bones)
                if b >= 0 and _active_constraints(obj.pose.bones[int(b)])]
    if not suspects:
        return
    nudge = Matrix.Rotation(NUDGE, 4, (0.6, 0.48, 0.64))
    before = _evaluated(obj)
    overridden = []
    for j, b in suspects:
        bone = obj.pose.bones[b]
        held = bone.matrix_basis.copy()
        bone.matrix_basis = held @ nudge
        bpy.context.view_layer.update()
        after = _unit(_evaluated(obj)[b])
        bone.matrix_basis = held
        expected = _unit(before[b] @ np.array(nudge))  # what the keys alone would give
        if np.abs(after[:3, :3] - expected[:3, :3]).max() > RIGID * NUDGE:
            constraints = ", ".join(f"{c.name} ({c.type.replace('_', ' ').title()}, influence "
                                    f"{c.influence:g})" for c in _active_constraints(bone))
            overridden.append(f"{names[b]} ({binding.skeleton.joint_names[j]}) by {constraints}")
    bpy.context.view_layer.update()
    if overridden:
        raise ControlRigError(
            "the pose of mapped bones is set by their constraints, so keys written on them "
            f"would not show as predicted: {'; '.join(overridden)}. Turn those constraints "
            "off (or their influence to 0) while continuing, or map those joints to the "
            "bones that drive them (Bone Mapping)")


def plan_controls(
    obj, binding: RigBinding, action: bpy.types.Action, switch_ik: bool = False
) -> ControlPlan | None:
    """The controls to key on a Rigify rig (None for another rig, after
    :func:`refuse_constraint_driven`), with ``action`` playing at the cut;
    ``switch_ik``: limbs in IK go on in FK, else their IK controls are placed (the
    default: nothing the take does not key is keyed; see the module doc).
    Raises :class:`ControlRigError` where the root's bone follows no control."""
    if not is_rigify(obj.data):
        refuse_constraint_driven(obj, binding)
        return None
    names = [pb.name for pb in obj.pose.bones]
    mapped = binding.joint_bones[binding.joint_bones >= 0]
    keyed = keyed_bones(obj, action)
    with _SavedPose(obj, _limb_switches(obj)):
        switches, switched, notes = _switch_to_fk(obj, mapped) if switch_ik else ([], set(), [])
        free = switched | {int(binding.joint_bones[0])}
        followers = _followers(obj, _candidates(obj, binding, keyed, free), mapped)
        chosen, left = _choose(obj, binding, followers, keyed, switched)
        placed = _placed(obj, binding, chosen)
        cut_pose = _unit(_evaluated(obj))
    controls = sorted(chosen, key=lambda c: _depth(binding.skeleton.parents, chosen[c]))
    joints = np.array([chosen[c] for c in controls], dtype=int)
    carriers = _carriers(binding, chosen)
    carrier_rows = np.array([controls.index(carriers[c]) if carriers[c] >= 0 else -1
                             for c in controls], dtype=int)
    bones = binding.joint_bones[joints]
    offsets = np.linalg.inv(cut_pose[bones]) @ cut_pose[controls]
    if left:
        notes.append(f"{', '.join(sorted(set(left)))} follow the controls around them: no "
                     "control the take keys turns them on their own")
    return ControlPlan(tuple(names[c] for c in controls), joints, offsets,
                       np.array([placed[c] for c in controls], dtype=bool), carrier_rows,
                       tuple(switches), tuple(notes))


def _held_channels(obj, action, cut_frame: float, written: set[tuple[str, int]]) -> list:
    """Every pose-bone channel ``action`` keys that is not ``written``: held at its value at
    the cut, so no part of the take after the cut plays on. -> [(path, index, group, value)]"""
    held = []
    for curve in actions.fcurves_of(action, obj):
        channel = (curve.data_path, curve.array_index)
        if _BONE_PATH.match(curve.data_path) and channel not in written:
            group = curve.group.name if curve.group else None
            held.append((curve.data_path, curve.array_index, group, curve.evaluate(cut_frame)))
    return held


def _solve_frame(obj, rows: np.ndarray, targets: np.ndarray, placed: np.ndarray,
                 carriers: np.ndarray, basis: np.ndarray, height: float) -> np.ndarray:
    """Turn (and, where ``placed``, move) the controls at pose-bone ``rows`` (C,) until their
    evaluated matrices reach ``targets`` (C, 4, 4; unscaled, armature space), starting
    from their matrix_basis ``basis`` (C, 4, 4), to within :data:`SOLVED` (positions of
    the rig's ``height``). A control's matrix is what lies above it times its basis, so
    each pass corrects the basis by what is left, expecting each control to move as its
    carrier does (``carriers`` (C,): the control of its joint's nearest ancestor with one,
    listed before it; -1 for none); passes repeat while what lies above (constraints too)
    still moves it. -> the basis (C, 4, 4)"""
    bones = obj.pose.bones
    for _ in range(MAX_SOLVE_PASSES):
        current = _unit(_evaluated(obj)[rows])
        wanted = current.copy()
        wanted[:, :3, :3] = targets[:, :3, :3]
        wanted[placed, :3, 3] = targets[placed, :3, 3]
        if (np.abs(np.swapaxes(current[:, :3, :3], -1, -2) @ wanted[:, :3, :3] - np.eye(3)).max()
                < SOLVED and np.abs(wanted[:, :3, 3] - current[:, :3, 3]).max() < SOLVED * height):
            break
        moves = np.empty_like(current)  # each control's move in armature space
        for c in range(len(rows)):
            expected = current[c] if carriers[c] < 0 else moves[carriers[c]] @ current[c]
            if not placed[c]:
                wanted[c, :3, 3] = expected[:3, 3]
            moves[c] = wanted[c] @ np.linalg.inv(current[c])
            basis[c] = basis[c] @ np.linalg.inv(expected) @ wanted[c]
        for row, matrix in zip(rows, basis, strict=True):
            bones[int(row)].matrix_basis = Matrix(matrix.tolist())
        bpy.context.view_layer.update()
    return basis


def _joint_heads(obj, binding: RigBinding, turns: np.ndarray, root: np.ndarray) -> np.ndarray:
    """Where the mapped bones' heads go (armature space) when the bones take ``turns``
    (T, J, 3, 3) with the root's head at ``root`` (T, 3): each hangs from its nearest
    mapped ancestor as it rests. -> (T, J, 3); rows of unmapped joints are meaningless"""
    skeleton, bones = binding.skeleton, binding.joint_bones
    names = [pb.name for pb in obj.pose.bones]
    rest = {j: _unit(np.array(obj.data.bones[names[b]].matrix_local))
            for j, b in enumerate(bones) if b >= 0}
    heads = np.zeros((len(root), skeleton.num_joints, 3))
    heads[:, 0] = root
    for j in np.argsort([_depth(skeleton.parents, j) for j in range(skeleton.num_joints)]):
        above = int(skeleton.parents[j])
        while above >= 0 and bones[above] < 0:
            above = int(skeleton.parents[above])
        if j == 0 or bones[j] < 0 or above < 0:
            continue
        local = rest[above][:3, :3].T @ (rest[j][:3, 3] - rest[above][:3, 3])
        heads[:, j] = heads[:, above] + turns[:, above] @ local
    return heads


def write_controls(
    obj: bpy.types.Object,
    plan: ControlPlan,
    binding: RigBinding,
    motion: CanonicalMotion,
    cut_frame: float,
    action_name: str,
    scene: bpy.types.Scene,
) -> bpy.types.Action:
    """Key canonical ``motion`` (rows at its own rate, ``motion[0]`` at ``cut_frame``) on
    ``plan``'s controls at every whole frame from the cut, into a new action (returned,
    not assigned), with the take ``obj`` plays now; the pose is put back afterwards."""
    from .rig import key_channels, rotation_path, scene_fps

    clock = ModelClock(motion.rate_hz, scene_fps(scene))
    frames = clock.key_frames(cut_frame, len(motion) - 1)
    sampled = retarget.resample_motion(
        motion, np.arange(len(motion)), clock.rows_at(cut_frame, frames), clock.scene_fps
    )
    take = obj.animation_data.action
    slot = actions.slot_for(take, obj)
    current = scene.frame_current, scene.frame_subframe
    scene.frame_set(int(np.floor(cut_frame)), subframe=float(cut_frame % 1.0))
    switched_from = {bone: float(obj.pose.bones[bone][SWITCH]) for bone in plan.switches}
    index = {pb.name: i for i, pb in enumerate(obj.pose.bones)}
    rows = np.array([index[name] for name in plan.controls])
    controls = [obj.pose.bones[name] for name in plan.controls]
    modes = [pb.rotation_mode for pb in controls]
    held_rotation = [np.array(getattr(pb, rotation_path(m)))
                     for pb, m in zip(controls, modes, strict=True)]
    to_armature = np.linalg.inv(np.array(obj.matrix_world))
    rotations, root_heads = retarget.world_targets_from_canonical(binding, sampled)
    turns = _unit(np.array(obj.matrix_world))[:3, :3].T @ rotations  # armature space
    heads = _joint_heads(obj, binding, turns, root_heads @ to_armature[:3, :3].T
                         + to_armature[:3, 3])
    bone_targets = np.zeros((len(frames), len(rows), 4, 4))
    bone_targets[..., :3, :3] = turns[:, plan.joints]
    bone_targets[..., :3, 3] = heads[:, plan.joints]
    bone_targets[..., 3, 3] = 1.0
    targets = bone_targets @ plan.offsets  # the controls' matrices
    height = max(obj.dimensions) / max(obj.scale)  # armature units
    bases = np.empty((len(frames), len(rows), 4, 4))
    try:
        with _SavedPose(obj, plan.switches):
            obj.animation_data.action = None  # the pose is set by hand frame after frame
            for bone in plan.switches:
                obj.pose.bones[bone][SWITCH] = FK
            obj.update_tag()
            basis = np.array([np.array(pb.matrix_basis) for pb in controls])
            for k in range(len(frames)):  # each frame's pose needs Blender's evaluation
                basis = bases[k] = _solve_frame(obj, rows, targets[k], plan.placed,
                                                plan.carriers, basis, height)
    finally:
        actions.assign(obj, take, slot)
        scene.frame_set(current[0], subframe=current[1])
    channels, written = [], set()
    for c, (pb, mode) in enumerate(zip(controls, modes, strict=True)):
        path = f'pose.bones["{bpy.utils.escape_identifier(pb.name)}"]'
        values = [(rotation_path(mode), retarget.rotation_to_channels(
            retarget.rotation_part(bases[:, c]), mode, held_rotation[c]))]
        if plan.placed[c]:
            values.append(("location", bases[:, c, :3, 3]))
        for prop, channel in values:
            for i in range(channel.shape[1]):
                channels.append((f"{path}.{prop}", i, pb.name, channel[:, i]))
                written.add((f"{path}.{prop}", i))
    switches = []  # the take's value at the cut, FK from the next frame on
    for bone, value in switched_from.items():
        path = f'pose.bones["{bpy.utils.escape_identifier(bone)}"]["{SWITCH}"]'
        written.add((path, 0))
        switches.append((path, 0, bone, np.array([value, FK])))
    for path, i, group, value in _held_channels(obj, take, cut_frame, written):
        channels.append((path, i, group, np.full(len(frames), value)))
    action = bpy.data.actions.new(action_name)
    key_channels(action, obj, frames, channels)
    key_channels(action, obj, frames[:2], switches)
    return action
