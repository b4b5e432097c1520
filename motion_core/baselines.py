"""Baseline predictors, batched over leading dimensions.

* zero-velocity repeats the last observed frame (Martinez et al. 2017).
* constant-velocity continues each joint's last angular velocity on SO(3):
  with ``D = R_t @ R_{t-1}^T`` the last frame-to-frame rotation of a joint,
  frame ``t + k`` is ``D^k @ R_t`` (``D^k`` through the exponential map), and
  the root position continues its last linear velocity. Extrapolating the raw
  exponential-map numbers instead would be wrong wherever an axis turns.
"""

from __future__ import annotations

import numpy as np

from motion_core.rotations import expmap_to_rotmat, rotmat_to_expmap


def zero_velocity(observed: np.ndarray, horizon: int) -> np.ndarray:
    """(..., T_obs, W) -> (..., horizon, W)."""
    last = observed[..., -1:, :]
    return np.repeat(last, horizon, axis=-2)


def constant_velocity(observed: np.ndarray, horizon: int) -> np.ndarray:
    """(..., T_obs >= 2, W) -> (..., horizon, W)."""
    if observed.shape[-2] < 2:
        raise ValueError("constant velocity needs at least two observed frames")
    lead = observed.shape[:-2]
    width = observed.shape[-1]
    last = expmap_to_rotmat(observed[..., -1, 3:].reshape(lead + (-1, 3)))  # (..., J, 3, 3)
    before = expmap_to_rotmat(observed[..., -2, 3:].reshape(lead + (-1, 3)))
    step = rotmat_to_expmap(last @ np.swapaxes(before, -1, -2))  # (..., J, 3)
    k = np.arange(1, horizon + 1, dtype=np.float64)
    k_shape = (1,) * len(lead) + (horizon, 1, 1)
    powers = expmap_to_rotmat(step[..., None, :, :] * k.reshape(k_shape))  # (..., H, J, 3, 3)
    rotations = rotmat_to_expmap(powers @ last[..., None, :, :, :])
    position_step = observed[..., -1, :3] - observed[..., -2, :3]
    positions = observed[..., -1, None, :3] + k[:, None] * position_step[..., None, :]
    out = np.concatenate([positions, rotations.reshape(lead + (horizon, width - 3))], -1)
    return out.astype(observed.dtype, copy=False)


BASELINES = {"zero-velocity": zero_velocity, "constant-velocity": constant_velocity}
