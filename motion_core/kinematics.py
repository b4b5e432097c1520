"""Forward kinematics of the canonical skeletons, batched over frames.

Convention (column vectors, as Blender and the rest of this package use):

    G_root  = L(r_root)                    p_root  = offset_root + root_position
    G_child = G_parent @ L(r_child)        p_child = p_parent + G_parent @ offset_child
    L(r)    = expmap_to_rotmat(r).T        (= expmap_to_rotmat(-r))

The data sets' exponential maps are defined by Martinez et al.'s reference
forward kinematics, written with row vectors: ``p_child = offset @ G'_parent +
p_parent`` and ``G'_child = R(r_child) @ G'_parent``. Transposing it gives the
form above with ``G = G'.T``, which is why each local rotation is the transpose
of Rodrigues' matrix. ``tests/test_kinematics.py`` checks this against the
row-vector reference on real frames.

Positions are in millimetres in the data sets' frame: Y up, the character
facing +Z, its right side on -X. :func:`canonical_to_blender` is the one place
that changes to Blender's frame (Z up, facing -Y).
"""

from __future__ import annotations

import numpy as np

from motion_core.rotations import expmap_to_rotmat
from motion_core.skeleton import Skeleton

# +90 degrees about X: canonical Y (up) -> Blender Z, canonical +Z (forward) -> Blender -Y.
CANONICAL_TO_BLENDER = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


def canonical_to_blender(points: np.ndarray, scale: float = 0.001) -> np.ndarray:
    """Canonical-frame points in mm -> Blender-frame points (metres by default). (..., 3)."""
    return scale * points @ CANONICAL_TO_BLENDER.T


def local_rotations(frames: np.ndarray, skeleton: Skeleton) -> np.ndarray:
    """Column-form local rotation of every joint. (..., 3 + 3J) -> (..., J, 3, 3)."""
    expmaps = frames[..., 3:].reshape(frames.shape[:-1] + (skeleton.num_joints, 3))
    return np.swapaxes(expmap_to_rotmat(expmaps), -1, -2)


def forward_kinematics_with_rotations(
    frames: np.ndarray, skeleton: Skeleton, zero_root: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """Data-set rows -> joint positions (mm) and global rotations.

    (..., 3 + 3J) -> (..., J, 3), (..., J, 3, 3). With ``zero_root`` the root's
    position and rotation are ignored, as the protocols do; without it they are
    taken as an absolute pose, which H3.6M rows are not (they code the root as
    per-frame deltas: decode it with :mod:`motion_core.root_motion`).
    """
    frames = np.asarray(frames, dtype=np.float64)
    if frames.shape[-1] != skeleton.frame_width:
        raise ValueError(
            f"{skeleton.name} frames have {skeleton.frame_width} values, got {frames.shape[-1]}"
        )
    local = local_rotations(frames, skeleton)
    if zero_root:
        local[..., 0, :, :] = np.eye(3)
    return chain_local_rotations(local, skeleton, 0.0 if zero_root else frames[..., 0:3])


def chain_local_rotations(
    local: np.ndarray, skeleton: Skeleton, root_position: np.ndarray | float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """Column-form local rotations of every joint, the root at ``root_position`` (mm)
    -> joint positions and global rotations. (..., J, 3, 3) -> (..., J, 3), (..., J, 3, 3)."""
    lead = local.shape[:-3]
    positions = np.empty(lead + (skeleton.num_joints, 3))
    rotations = np.empty(lead + (skeleton.num_joints, 3, 3))
    rotations[..., 0, :, :] = local[..., 0, :, :]
    positions[..., 0, :] = skeleton.offsets_mm[0] + root_position
    for j in range(1, skeleton.num_joints):  # over joints, parents first; frames are batched
        p = skeleton.parents[j]
        rotations[..., j, :, :] = rotations[..., p, :, :] @ local[..., j, :, :]
        positions[..., j, :] = (
            positions[..., p, :] + rotations[..., p, :, :] @ skeleton.offsets_mm[j]
        )
    return positions, rotations


def forward_kinematics(
    frames: np.ndarray, skeleton: Skeleton, zero_root: bool = False
) -> np.ndarray:
    """Data-set rows -> joint positions in mm. (..., 3 + 3J) -> (..., J, 3)."""
    return forward_kinematics_with_rotations(frames, skeleton, zero_root)[0]
