"""Joining a prediction to the take at the cut: the seam's blend, and a prediction
taken part of the way from the pose at the cut (how far the model is trusted).

Rows are data-set rows (T, W); the root's columns are left to :mod:`motion_core.root_travel`.
"""

from __future__ import annotations

import numpy as np

from motion_core.baselines import constant_velocity
from motion_core.recipe import Trust
from motion_core.rotations import expmap_to_rotmat, rotmat_to_expmap


def blend_seam(observed: np.ndarray, predicted: np.ndarray, blend_rows: int) -> np.ndarray:
    """Offset the joints' predicted rotations towards the observed motion's own next
    row, fading the offset out over ``blend_rows``. (T, W), (H, W) -> (H, W)."""
    if blend_rows <= 0 or len(observed) < 2:
        return predicted
    joints = (observed.shape[-1] - 3) // 3

    def rotations(frames: np.ndarray) -> np.ndarray:  # (..., W) -> (..., J, 3, 3)
        return expmap_to_rotmat(frames[..., 3:].reshape(frames.shape[:-1] + (joints, 3)))

    expected_next = constant_velocity(observed[-2:], 1)[0]
    offset = rotmat_to_expmap(rotations(expected_next) @ rotations(predicted[0]).swapaxes(-1, -2))
    count = min(blend_rows, len(predicted))
    weights = 1.0 - np.arange(count) / blend_rows  # 1 at the seam, fading to 0
    out = predicted.copy()
    faded = expmap_to_rotmat(offset[None] * weights[:, None, None])
    out[:count, 3:] = rotmat_to_expmap(faded @ rotations(predicted[:count])).reshape(count, -1)
    out[:count, :3] += (expected_next[:3] - predicted[0, :3]) * weights[:, None]
    return out


def trust_ramp(trust: Trust, rows: int, rate_hz: float) -> np.ndarray:
    """Per predicted row, how far it is taken from the pose (:func:`toward_pose`): all
    of the model at the seam, ``trust.level`` from ``trust.ramp_seconds`` on. -> (rows,)"""
    ramp = np.minimum(1.0, np.arange(1, rows + 1) / (trust.ramp_seconds * rate_hz))
    return 1.0 - (1.0 - trust.level) * ramp


def rotations_toward_pose(predicted: np.ndarray, pose: np.ndarray, trust) -> np.ndarray:
    """Each non-root joint's predicted rotation taken ``trust`` of the way from ``pose``
    along the shortest arc (1: the prediction, 0: the pose held), as the data's rotation
    matrices (:func:`expmap_to_rotmat`'s). (..., H, W), (..., W), trust broadcast against
    (..., H) -> (..., H, J - 1, 3, 3) (the leading shape broadcast: several trusts of one
    prediction in one call)."""
    joints = (pose.shape[-1] - 3) // 3
    held = expmap_to_rotmat(pose[..., 6:].reshape(pose.shape[:-1] + (1, joints - 1, 3)))
    moved = expmap_to_rotmat(predicted[..., 6:].reshape(predicted.shape[:-1] + (joints - 1, 3)))
    step = rotmat_to_expmap(held.swapaxes(-1, -2) @ moved) * np.asarray(trust)[..., None, None]
    return held @ expmap_to_rotmat(step)


def toward_pose(predicted: np.ndarray, pose: np.ndarray, trust) -> np.ndarray:
    """:func:`rotations_toward_pose` as rows: the root's columns unchanged.
    (..., H, W), (..., W), trust broadcast against (..., H) -> (..., H, W)."""
    kept = rotmat_to_expmap(rotations_toward_pose(predicted, pose, trust))  # (..., H, J - 1, 3)
    out = np.array(np.broadcast_to(predicted, kept.shape[:-2] + predicted.shape[-1:]))
    out[..., 6:] = kept.reshape(kept.shape[:-2] + (-1,))
    return out
