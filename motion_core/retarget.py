"""Any rig's bone transforms <-> the canonical skeletons' exponential maps (numpy only).

A rig is a set of bones with armature-space rest matrices (Blender's
``bone.matrix_local``) and, over time, world-space pose matrices (the object's
world matrix times ``pose_bone.matrix``). A *binding* pairs canonical joints
with rig bones and fixes, once, how each bone's frame relates to its joint's:

* **Rest alignment.** The rig's rest pose need not be the canonical zero pose
  (a T- or A-pose rig, other proportions). :func:`bind_rig` expresses the rest
  pose as canonical global rotations ``G_rest[j]``: each joint is turned so the
  canonical zero-pose vectors to its *anchors* point where the rig's rest heads
  do. A joint's anchors are its nearest mapped descendants at least
  :data:`ZERO_OFFSET_MM` away along the canonical chain (zero-length offsets,
  such as CMU's hip joints or H3.6M's 0.1 mm spine, are looked through). Two or
  more independent directions fix the rotation (Kabsch); one fixes it up to a
  twist, taken as the smallest turn from the parent's rest rotation; none keeps
  the parent's. Unmapped joints keep their parent's rest rotation.
* **Frames.** Canonical data live in the data sets' frame (Y up, facing +Z,
  millimetres); the world is Blender's (Z up, facing -Y):
  ``world = rig_scale * CANONICAL_TO_BLENDER @ canonical``, the origins shared.
  ``rig_scale`` (world units per mm) is the ratio of the rig's rest anchor
  distances to the canonical ones, so a rig of other proportions keeps its
  root trajectory in proportion.
* **Rotations.** With ``N_b`` a bone's world rotation (scale removed) and ``C``
  the change of basis, joint ``j`` of bone ``b`` has the canonical global
  rotation ``G_j = C.T @ N_b @ X_j`` where ``X_j = N_b_rest.T @ C @ G_rest[j]``
  is constant; local rotations follow the canonical hierarchy
  (:mod:`motion_core.kinematics`: ``L = expmap_to_rotmat(r).T``).
* **Joints without a bone** get the binding's ``fill`` local rotation (zeros by
  default: they follow their parent rigidly, as in the zero pose; pass e.g. the
  training mean). Writing back, their predicted rotations still move their
  mapped descendants, whose targets are canonical global rotations.
* **Root motion** is kept apart from the joint rotations
  (:class:`CanonicalMotion`): the root joint's position in canonical mm, taken
  from the head of its bone. Columns 0-2 of :attr:`CanonicalMotion.frames` hold
  that absolute position, the convention of :mod:`motion_core.kinematics`.

Writing back goes through the rig's own hierarchy
(:func:`bone_basis_from_targets`), so bones the mapping does not cover keep
their basis (their pose at the cut) and mapped bones below them still reach
their targets. Basis rotations become channel values in each bone's rotation
mode with :func:`rotation_to_channels`, continuous over time and with the
value the bone had before.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from motion_core.kinematics import CANONICAL_TO_BLENDER, forward_kinematics_with_rotations
from motion_core.motion import CanonicalMotion
from motion_core.rotations import (
    BLENDER_EULER_ORDERS,
    euler_make_continuous,
    expmap_to_quat,
    expmap_to_rotmat,
    quat_make_continuous,
    quat_slerp,
    quat_to_expmap,
    quat_to_rotmat,
    rotmat_to_euler,
    rotmat_to_expmap,
    rotmat_to_quat,
)
from motion_core.skeleton import Skeleton, ancestors

ZERO_OFFSET_MM = 1.0  # canonical offsets shorter than this give no direction
ROTATION_MODES = ("QUATERNION", "AXIS_ANGLE", *BLENDER_EULER_ORDERS)
_C = CANONICAL_TO_BLENDER


@dataclass(frozen=True)
class RigBinding:
    """How one rig's bones stand for one canonical skeleton's joints (see the module doc)."""

    skeleton: Skeleton
    joint_bones: np.ndarray  # (J,) rig bone index of each joint, -1 where none
    rest_rotations: np.ndarray  # (J, 3, 3) G_rest: the rig's rest pose, canonical globals
    bone_to_joint: np.ndarray  # (J, 3, 3) X_j, identity for unmapped joints
    rig_scale: float  # world units per canonical mm
    fill: np.ndarray  # (J, 3) local expmaps of the joints without a bone
    # Largest misfit (chord between unit vectors) of a joint whose bones fix its whole
    # rotation: 0 where the reference pose is a rigid image of the canonical skeleton's.
    fit_error: float = 0.0

    @property
    def mapped(self) -> np.ndarray:
        return self.joint_bones >= 0

    @property
    def root_bone(self) -> int:
        return int(self.joint_bones[0])


# ---- small matrix helpers ------------------------------------------------------
def rotation_part(matrices: np.ndarray) -> np.ndarray:
    """The rotation of (possibly uniformly scaled) transforms. (..., 4|3, 4|3) -> (..., 3, 3)."""
    m = np.asarray(matrices, dtype=np.float64)[..., :3, :3]
    m = m / np.linalg.norm(m, axis=-2, keepdims=True)
    return quat_to_rotmat(rotmat_to_quat(m))  # nearest proper rotation for slightly skewed input


def compose_transforms(location: np.ndarray, rotation: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """Blender's basis order T @ R @ S. (..., 3), (..., 3, 3), (..., 3) -> (..., 4, 4)."""
    lead = np.broadcast_shapes(location.shape[:-1], rotation.shape[:-2], scale.shape[:-1])
    out = np.zeros(lead + (4, 4))
    out[..., :3, :3] = rotation * scale[..., None, :]
    out[..., :3, 3] = location
    out[..., 3, 3] = 1.0
    return out


def swing_rotation(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The smallest rotation taking unit vector ``a`` to unit vector ``b``. (3,), (3,) -> (3, 3)."""
    axis = np.cross(a, b)
    sin, cos = np.linalg.norm(axis), float(np.dot(a, b))
    if sin < 1e-12:
        if cos > 0:
            return np.eye(3)
        # opposite: half a turn about any axis perpendicular to a
        helper = np.eye(3)[np.argmin(np.abs(a))]
        axis = np.cross(a, helper)
        return expmap_to_rotmat(np.pi * axis / np.linalg.norm(axis))
    return expmap_to_rotmat(axis / sin * np.arctan2(sin, cos))


def _kabsch(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The rotation R minimising sum |R u_k - v_k|^2. (K, 3), (K, 3) -> (3, 3)."""
    left, _, right = np.linalg.svd(v.T @ u)
    d = np.sign(np.linalg.det(left @ right))
    return left @ np.diag([1.0, 1.0, d]) @ right


# ---- binding ---------------------------------------------------------------------
def _anchors(skeleton: Skeleton, joint: int, mapped: np.ndarray) -> list[tuple[int, np.ndarray]]:
    """(descendant, canonical zero-pose vector from ``joint``) for ``joint``'s anchors."""
    found, stack = [], [(int(c), skeleton.offsets_mm[c]) for c in skeleton.children[joint]]
    while stack:
        k, vector = stack.pop()
        if mapped[k] and np.linalg.norm(vector) >= ZERO_OFFSET_MM:
            found.append((k, vector))
        else:
            stack.extend((int(c), vector + skeleton.offsets_mm[c]) for c in skeleton.children[k])
    return found


def bind_rig(
    skeleton: Skeleton,
    joint_bones,
    rest_world: np.ndarray,
    fill: np.ndarray | None = None,
) -> RigBinding:
    """Bind a rig to a canonical skeleton.

    ``joint_bones`` (J,): rig bone index per joint, -1 for none (the root must be
    mapped). ``rest_world`` (B, 4, 4): each bone's matrix in world space in the
    reference pose, usually the rest pose (object world matrix @ ``bone.matrix_local``);
    any pose of the rig will do, since the canonical pose that matches it is fitted.
    ``fill`` (J, 3): local expmaps for the joints without a bone (default zeros).
    """
    joint_bones = np.asarray(joint_bones, dtype=int)
    if joint_bones.shape != (skeleton.num_joints,):
        raise ValueError(
            f"joint_bones needs one entry per {skeleton.name} joint ({skeleton.num_joints})"
        )
    if joint_bones[0] < 0:
        raise ValueError(f"the {skeleton.name} root joint {skeleton.joint_names[0]!r} has no bone")
    rest_world = np.asarray(rest_world, dtype=np.float64)
    mapped = joint_bones >= 0
    heads = rest_world[:, :3, 3]
    rest = np.empty((skeleton.num_joints, 3, 3))
    rig_length = canonical_length = fit_error = 0.0
    for j in range(skeleton.num_joints):  # parents first (parents[j] < j)
        parent_rest = rest[skeleton.parents[j]] if j else np.eye(3)
        if not mapped[j]:
            rest[j] = parent_rest
            continue
        pairs = []
        for k, vector in _anchors(skeleton, j, mapped):
            rig_vector = _C.T @ (heads[joint_bones[k]] - heads[joint_bones[j]])
            if np.linalg.norm(rig_vector) > 0:
                pairs.append((vector, rig_vector))
                rig_length += np.linalg.norm(rig_vector)
                canonical_length += np.linalg.norm(vector)
        u = np.array([a / np.linalg.norm(a) for a, _ in pairs]).reshape(-1, 3)
        v = np.array([b / np.linalg.norm(b) for _, b in pairs]).reshape(-1, 3)
        if len(u) and np.linalg.matrix_rank(u, tol=1e-3) >= 2:
            rest[j] = _kabsch(u, v)
            fit_error = max(fit_error, float(np.linalg.norm(u @ rest[j].T - v, axis=-1).max()))
        elif len(u):
            rest[j] = swing_rotation(parent_rest @ u[0], v[0]) @ parent_rest
        else:
            rest[j] = parent_rest
    if canonical_length == 0:
        raise ValueError("the mapped bones give no rest-pose directions; map more bones")
    bone_rest = rotation_part(rest_world[np.where(mapped, joint_bones, 0)])
    bone_to_joint = np.where(
        mapped[:, None, None], np.swapaxes(bone_rest, -1, -2) @ _C @ rest, np.eye(3)
    )
    fill = np.zeros((skeleton.num_joints, 3)) if fill is None else np.asarray(fill, float)
    return RigBinding(
        skeleton, joint_bones, rest, bone_to_joint, rig_length / canonical_length, fill,
        fit_error,
    )


# ---- rig pose <-> canonical ------------------------------------------------------
def canonical_from_world_pose(
    binding: RigBinding, bone_world: np.ndarray, rate_hz: float
) -> CanonicalMotion:
    """World pose matrices of the rig's bones, sampled ``rate_hz`` times a second ->
    canonical motion. (T, B, 4, 4) -> (T, ...)."""
    skeleton = binding.skeleton
    bone_world = np.asarray(bone_world, dtype=np.float64)
    mapped = binding.mapped
    bone_rotations = rotation_part(bone_world[:, np.where(mapped, binding.joint_bones, 0)])
    globals_ = _C.T @ bone_rotations @ binding.bone_to_joint  # (T, J, 3, 3), valid where mapped
    fill_local = np.swapaxes(expmap_to_rotmat(binding.fill), -1, -2)
    local = np.empty_like(globals_)
    for j in range(skeleton.num_joints):  # parents first; frames batched
        parent = globals_[:, skeleton.parents[j]] if j else np.eye(3)
        if mapped[j]:
            local[:, j] = np.swapaxes(parent, -1, -2) @ globals_[:, j]
        else:
            local[:, j] = fill_local[j]
            globals_[:, j] = parent @ fill_local[j]
    expmaps = rotmat_to_expmap(np.swapaxes(local, -1, -2))
    root_heads = bone_world[:, binding.root_bone, :3, 3]
    return CanonicalMotion(root_heads @ _C / binding.rig_scale, expmaps, skeleton, rate_hz)


def world_targets_from_canonical(
    binding: RigBinding, motion: CanonicalMotion
) -> tuple[np.ndarray, np.ndarray]:
    """Canonical motion -> world rotations of the mapped joints' bones (T, J, 3, 3) (rows of
    unmapped joints are meaningless) and the root bone's world head (T, 3)."""
    _, globals_ = forward_kinematics_with_rotations(motion.frames, binding.skeleton)
    rotations = _C @ globals_ @ np.swapaxes(binding.bone_to_joint, -1, -2)
    return rotations, binding.rig_scale * motion.root_positions @ _C.T


def bone_order(parents: np.ndarray) -> list[int]:
    """Bone indices with every parent before its children. (B,) -> [B]."""
    parents = np.asarray(parents)
    order, placed = [], np.zeros(len(parents), bool)
    while len(order) < len(parents):
        ready = [
            b
            for b in range(len(parents))
            if not placed[b] and (parents[b] < 0 or placed[parents[b]])
        ]
        if not ready:
            raise ValueError("bone parents form a cycle")
        order.extend(ready)
        placed[ready] = True
    return order


def carried_bones(binding: RigBinding, parents: np.ndarray) -> dict[int, int]:
    """Mapped bones the rig does not hang from the bone of their canonical parent joint
    (game rigs' IK feet and hands, parented to the root or a control bone): bone ->
    the bone that should carry it (its nearest mapped canonical ancestor's). (B,) -> {}"""
    skeleton, bones = binding.skeleton, binding.joint_bones
    carried = {}
    for j in range(1, skeleton.num_joints):
        if bones[j] < 0:
            continue
        a = int(skeleton.parents[j])
        while a > 0 and bones[a] < 0:
            a = int(skeleton.parents[a])
        if bones[a] >= 0 and bones[a] != bones[j] and bones[a] not in ancestors(parents, bones[j]):
            carried[int(bones[j])] = int(bones[a])
    return carried


def _pose_order(parents: np.ndarray, carriers: dict[int, int]) -> list[int]:
    """Bones so that each comes after its parent and after the bone that carries it."""
    order, placed = [], set()
    pending = bone_order(parents)
    while pending:
        ready = [b for b in pending if (parents[b] < 0 or parents[b] in placed)
                 and carriers.get(b, b) in placed | {b}]
        if not ready:
            raise ValueError("bones carry each other in a loop; map them differently")
        for b in ready:
            order.append(b)
            placed.add(b)
        pending = [b for b in pending if b not in placed]
    return order


def bone_basis_from_targets(
    parents: np.ndarray,
    rest_local: np.ndarray,
    object_world: np.ndarray,
    held_basis: np.ndarray,
    target_rotations: dict[int, np.ndarray],
    root_target: tuple[int, np.ndarray] | None = None,
    carriers: dict[int, int] | None = None,
) -> np.ndarray:
    """Basis matrices that put chosen bones at world rotations through the rig's hierarchy.

    ``parents`` (B,) (-1 for none), ``rest_local`` (B, 4, 4) armature-space rest
    matrices, ``object_world`` (4, 4) the object's world matrix (held still),
    ``held_basis`` (B, 4, 4) the basis every bone keeps where not targeted (its
    location and scale are kept by targeted bones too), ``target_rotations``
    {bone: (T, 3, 3) world rotation}, ``root_target`` (bone, (T, 3) world head),
    ``carriers`` {bone: carrier}: a bone whose head keeps the place it has in its
    carrier's frame in the held pose (:func:`carried_bones`), wherever its own parent
    goes. Returns (T, B, 4, 4). Bones inherit rotation and scale fully (Blender's default).
    """
    carriers = carriers or {}
    frames = len(next(iter(target_rotations.values())))
    to_armature = np.linalg.inv(object_world)
    object_rotation = rotation_part(object_world)
    held_basis = np.asarray(held_basis, dtype=np.float64)
    held_pose = pose_from_basis(parents, rest_local, held_basis[None])[0] if carriers else None
    basis = np.broadcast_to(held_basis, (frames,) + held_basis.shape).copy()
    pose = np.empty_like(basis)
    for b in _pose_order(parents, carriers):
        p = parents[b]
        if p >= 0:
            parent_frame = pose[:, p] @ np.linalg.inv(rest_local[p]) @ rest_local[b]
        else:
            parent_frame = np.broadcast_to(rest_local[b], (frames, 4, 4))
        if b in target_rotations:
            held = held_basis[b]
            scale = np.linalg.norm(held[:3, :3], axis=0)
            rotation = (
                np.swapaxes(rotation_part(parent_frame), -1, -2)
                @ object_rotation.T
                @ target_rotations[b]
            )
            location = np.broadcast_to(held[:3, 3], (frames, 3))
            head = None
            if root_target is not None and root_target[0] == b:
                head = root_target[1] @ to_armature[:3, :3].T + to_armature[:3, 3]
            elif b in carriers:
                c = carriers[b]
                in_carrier = np.linalg.solve(held_pose[c], held_pose[b][:, 3])
                head = (pose[:, c] @ in_carrier)[:, :3]
            if head is not None:
                local_head = np.linalg.solve(
                    parent_frame, np.concatenate([head, np.ones((frames, 1))], 1)[..., None]
                )
                location = local_head[:, :3, 0]
            basis[:, b] = compose_transforms(location, rotation, scale)
        pose[:, b] = parent_frame @ basis[:, b]
    return basis


def pose_from_basis(parents: np.ndarray, rest_local: np.ndarray, basis: np.ndarray) -> np.ndarray:
    """Armature-space pose matrices of every bone from their basis matrices (Blender's
    default inheritance). (B,), (B, 4, 4), (T, B, 4, 4) -> (T, B, 4, 4)."""
    pose = np.empty_like(basis)
    for b in bone_order(parents):
        p = parents[b]
        if p < 0:
            pose[:, b] = rest_local[b] @ basis[:, b]
        else:
            pose[:, b] = pose[:, p] @ np.linalg.inv(rest_local[p]) @ rest_local[b] @ basis[:, b]
    return pose


# ---- rotation channels -----------------------------------------------------------
def rotation_to_channels(
    rotations: np.ndarray, mode: str, previous: np.ndarray | None = None
) -> np.ndarray:
    """Rotation matrices over time -> a bone's rotation channel values in ``mode``.

    (T, ..., 3, 3) -> (T, ..., 4) for QUATERNION (w, x, y, z) and AXIS_ANGLE
    (angle, x, y, z), (T, ..., 3) for the Euler orders. The result is continuous
    along axis 0 and, given ``previous`` (..., 4|3), the channels' value just
    before, continuous with it (the same quaternion hemisphere, Euler angles
    with the same turns), so keys never flip.
    """
    if mode not in ROTATION_MODES:
        raise ValueError(f"unknown rotation mode {mode!r}; use one of {ROTATION_MODES}")
    if mode in BLENDER_EULER_ORDERS:
        euler = rotmat_to_euler(rotations, mode)
        if previous is None:
            return euler_make_continuous(euler, mode)
        return euler_make_continuous(np.concatenate([previous[None], euler]), mode)[1:]
    if mode == "QUATERNION":
        quats = rotmat_to_quat(rotations)
        if previous is None:
            return quat_make_continuous(quats)
        return quat_make_continuous(np.concatenate([previous[None], quats]))[1:]
    return _axis_angle_channels(rotations, previous)


def _axis_angle_channels(rotations: np.ndarray, previous: np.ndarray | None) -> np.ndarray:
    """(angle, axis) over time with the axis kept on one side (an axis turning over
    is the same rotation with the angle negated) and the angle unwrapped by turns."""
    expmap = rotmat_to_expmap(rotations)
    angle = np.linalg.norm(expmap, axis=-1)
    safe = np.where(angle > 1e-12, angle, 1.0)[..., None]
    axis = np.where(angle[..., None] > 1e-12, expmap / safe, [0.0, 1.0, 0.0])
    if previous is not None:
        previous = np.asarray(previous, dtype=np.float64)
        angle = np.concatenate([previous[None, ..., 0], angle])
        prev_axis = previous[..., 1:] / np.linalg.norm(previous[..., 1:], axis=-1, keepdims=True)
        axis = np.concatenate([prev_axis[None], axis])
    turned = np.sum(axis[1:] * axis[:-1], axis=-1) < 0
    flips = np.cumprod(np.concatenate([np.ones_like(angle[:1]), np.where(turned, -1.0, 1.0)]), 0)
    channels = np.concatenate(
        [np.unwrap(angle * flips, axis=0)[..., None], axis * flips[..., None]], -1
    )
    return channels if previous is None else channels[1:]


def resample_motion(
    motion: CanonicalMotion, times: np.ndarray, new_times: np.ndarray, rate_hz: float
) -> CanonicalMotion:
    """Motion sampled at ``times`` (T,) -> at ``new_times`` (F,), ``rate_hz`` a second,
    held past the ends: quaternion slerp of every joint's local rotation, linear root
    position."""
    times = np.asarray(times, dtype=np.float64)
    new_times = np.clip(np.asarray(new_times, dtype=np.float64), times[0], times[-1])
    upper = np.clip(np.searchsorted(times, new_times, side="right"), 1, len(times) - 1)
    lower = upper - 1
    fraction = (new_times - times[lower]) / (times[upper] - times[lower])
    quats = quat_make_continuous(expmap_to_quat(motion.expmaps))
    blended = quat_slerp(
        quats[lower], quats[upper], np.broadcast_to(fraction[:, None], quats[lower].shape[:-1])
    )
    root = motion.root_positions
    positions = root[lower] + fraction[:, None] * (root[upper] - root[lower])
    return CanonicalMotion(positions, quat_to_expmap(blended), motion.skeleton, rate_hz)
