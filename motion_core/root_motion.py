"""The root's six columns of a data-set row <-> an absolute root trajectory.

The two data sets store the root differently (checked on the data: integrated
this way, a walking take's stance foot stays put):

* **H3.6M** (Jain et al.'s preprocessing, kept by Martinez et al.): columns 0-2
  are the root's displacement over one 50 Hz frame, in mm, expressed in the
  previous frame's root orientation, and columns 3-5 the rotation over that
  frame: ``G_k = G_{k-1} @ L(r_k)``, ``p_k = p_{k-1} + G_{k-1} @ d_k`` (column
  form, ``L(r) = expmap_to_rotmat(r).T`` as in :mod:`motion_core.kinematics`).
  Subsampling to 25 Hz keeps every other delta, so one 25 Hz row stands for
  *half* of its 25 Hz step; :func:`rows_to_trajectory` applies it twice.
* **CMU** (Li et al.): columns 0-2 are the absolute root position in the
  ASF's units, which the skeleton's offsets scale by 70 to mm, and columns 3-5
  the absolute root orientation.

A trajectory is ``positions`` (T, 3) mm and ``rotations`` (T, 3, 3), column-form
global root rotations, in the canonical frame (Y up).
"""

from __future__ import annotations

import numpy as np

from motion_core.kinematics import forward_kinematics
from motion_core.rotations import expmap_to_rotmat, rotmat_to_expmap
from motion_core.skeleton import SUBSAMPLE, Skeleton

CMU_POSITION_SCALE = 70.0  # ASF units -> mm, the factor the CMU offsets carry
_DELTA_SKELETONS = ("h36m",)


def standing_height(skeleton: Skeleton) -> float:
    """Height (mm) of the root above the lowest joint in the zero pose: where the hips
    are when the feet stand on the ground."""
    return float(-forward_kinematics(np.zeros(skeleton.frame_width), skeleton)[:, 1].min())


def rows_to_trajectory(
    rows: np.ndarray, skeleton: Skeleton, steps_per_row: int = SUBSAMPLE,
    start_position: np.ndarray | None = None, start_rotation: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Data-set rows -> root trajectory. (T, W) -> (T, 3), (T, 3, 3).

    ``steps_per_row`` is how many source frames one row spans (2 for the 25 Hz
    rows of a 50 Hz file, 1 at the full rate); only H3.6M's deltas need it. An
    H3.6M trajectory's first frame is ``start_position`` / ``start_rotation``
    (default: standing on the ground plane at the origin, facing +Z; the rows do
    not say where the take began); row k is the step from frame k - 1 to k,
    so the first row's delta (a step from before the take) is not used.
    """
    rows = np.asarray(rows, dtype=np.float64)
    if skeleton.name not in _DELTA_SKELETONS:
        return CMU_POSITION_SCALE * rows[:, :3], expmap_to_rotmat(rows[:, 3:6]).swapaxes(-1, -2)
    step_rotations = expmap_to_rotmat(rows[:, 3:6]).swapaxes(-1, -2)
    position = (
        np.array([0.0, standing_height(skeleton), 0.0])
        if start_position is None
        else np.asarray(start_position, float)
    )
    rotation = np.eye(3) if start_rotation is None else np.asarray(start_rotation, float)
    positions, rotations = np.empty((len(rows), 3)), np.empty((len(rows), 3, 3))
    for k in range(len(rows)):  # an integral: each frame starts where the last ended
        for _ in range(steps_per_row if k else 0):
            position = position + rotation @ rows[k, :3]
            rotation = rotation @ step_rotations[k]
        positions[k], rotations[k] = position, rotation
    return positions, rotations


def trajectory_to_rows(
    positions: np.ndarray, rotations: np.ndarray, skeleton: Skeleton,
    steps_per_row: int = SUBSAMPLE,
) -> np.ndarray:
    """Root trajectory -> the six root columns of data-set rows. (T, 3), (T, 3, 3) -> (T, 6).

    For H3.6M each row's delta is 1 / ``steps_per_row`` of the step from the
    previous frame (the first row repeats the second's delta, as a model's input
    expects a moving root there too), so :func:`rows_to_trajectory` with the same
    ``steps_per_row`` and the first frame's pose as its start gives the
    trajectory back.
    """
    positions = np.asarray(positions, dtype=np.float64)
    rotations = np.asarray(rotations, dtype=np.float64)
    out = np.empty((len(positions), 6))
    if skeleton.name not in _DELTA_SKELETONS:
        out[:, :3] = positions / CMU_POSITION_SCALE
        out[:, 3:] = rotmat_to_expmap(rotations.swapaxes(-1, -2))
        return out
    if len(positions) < 2:
        out[:] = 0.0
        return out
    relative = rotations[:-1].swapaxes(-1, -2) @ rotations[1:]  # G_{k-1}^T G_k, column form
    step = rotmat_to_expmap(relative.swapaxes(-1, -2)) / steps_per_row  # one source frame
    half_turn = expmap_to_rotmat(step).swapaxes(-1, -2)
    # Over a row the body turns ``steps_per_row`` times; the displacement d, applied
    # after each partial turn, must add up to the whole step.
    turn_sum = np.zeros_like(relative)
    partial = np.broadcast_to(np.eye(3), relative.shape).copy()
    for _ in range(steps_per_row):
        turn_sum += partial
        partial = partial @ half_turn
    world_step = positions[1:] - positions[:-1]
    local_step = np.einsum("tji,tj->ti", rotations[:-1], world_step)  # G_{k-1}^T (p_k - p_{k-1})
    out[1:, :3] = np.linalg.solve(turn_sum, local_step[..., None])[..., 0]
    out[1:, 3:] = step
    out[0] = out[1]
    return out


def rows_to_absolute(
    rows: np.ndarray, skeleton: Skeleton, steps_per_row: int = SUBSAMPLE,
    start_position: np.ndarray | None = None, start_rotation: np.ndarray | None = None,
) -> np.ndarray:
    """Data-set rows -> the same rows with the root absolute: columns 0-2 its position
    (mm), 3-5 its orientation's exponential map (the data's form), as
    :class:`motion_core.retarget.CanonicalMotion` holds motion. (T, W) -> (T, W)."""
    positions, rotations = rows_to_trajectory(
        rows, skeleton, steps_per_row, start_position, start_rotation
    )
    out = np.array(rows, dtype=np.float64)
    out[:, :3] = positions
    out[:, 3:6] = rotmat_to_expmap(rotations.swapaxes(-1, -2))
    return out


def absolute_to_rows(
    frames: np.ndarray, skeleton: Skeleton, steps_per_row: int = SUBSAMPLE
) -> np.ndarray:
    """The inverse of :func:`rows_to_absolute`, starting from ``frames[0]``. (T, W) -> (T, W)."""
    frames = np.asarray(frames, dtype=np.float64)
    rotations = expmap_to_rotmat(frames[:, 3:6]).swapaxes(-1, -2)
    out = frames.copy()
    out[:, :6] = trajectory_to_rows(frames[:, :3], rotations, skeleton, steps_per_row)
    return out


def heading(rotations: np.ndarray) -> np.ndarray:
    """Yaw (rad, about +Y) of the root's forward axis (+Z). (..., 3, 3) column form -> (...)."""
    forward = rotations[..., :, 2]
    return np.arctan2(forward[..., 0], forward[..., 2])


def yaw_matrix(angle: np.ndarray) -> np.ndarray:
    """Column-form rotation about +Y. (...) -> (..., 3, 3)."""
    c, s = np.cos(angle), np.sin(angle)
    one, zero = np.ones_like(angle), np.zeros_like(angle)
    return np.stack(
        [np.stack([c, zero, s], -1), np.stack([zero, one, zero], -1), np.stack([-s, zero, c], -1)],
        -2,
    )
