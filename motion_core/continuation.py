"""One continuation, bpy-free: observed canonical frames in, predicted frames out.

This is the core call behind the add-on's Continue Motion operator and the
batch command line:

* the predictor continues the observed 25 Hz frames;
* the seam is blended: the prediction is offset, per joint, towards the
  observed motion's own next frame (its last angular velocity continued), and
  the offset fades out over ``blend_frames``, so the first predicted key does
  not pop;
* the root is handled apart, as an absolute trajectory
  (:mod:`motion_core.root_motion` decodes the data sets' root columns): its
  tilt comes from the prediction, while its heading and ground-plane position
  either continue the speed and turning rate observed over the last
  ``ROOT_HISTORY`` frames (``root="continue"``) or stay where they were at the
  cut (``root="in_place"``). Height follows the prediction.

Axes are the canonical frame's (Y up, facing +Z).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from motion_core.baselines import constant_velocity
from motion_core.root_motion import rows_to_trajectory, trajectory_to_rows
from motion_core.rotations import expmap_to_rotmat, rotmat_to_expmap
from motion_core.skeleton import Skeleton, skeleton_for_width

ROOT_MODES = ("continue", "in_place")
ROOT_HISTORY = 12  # ~0.5 s at 25 Hz: the window the root's speed and turn rate come from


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


def _turn_ground(xz: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """Rotate ground-plane vectors (x, z) about +Y. (..., 2), (...) -> (..., 2)."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.stack([c * xz[..., 0] + s * xz[..., 1], -s * xz[..., 0] + c * xz[..., 1]], -1)


def continue_root(
    observed: tuple[np.ndarray, np.ndarray], predicted: tuple[np.ndarray, np.ndarray], mode: str
) -> tuple[np.ndarray, np.ndarray]:
    """The root trajectory after the cut: heading and ground position by ``mode``,
    tilt and height from the prediction.

    Trajectories are (positions (T, 3) mm, rotations (T, 3, 3)); returns (H, 3), (H, 3, 3).
    """
    if mode not in ROOT_MODES:
        raise ValueError(f"root motion must be one of {ROOT_MODES}, not {mode!r}")
    obs_positions, obs_rotations = observed
    pred_positions, pred_rotations = predicted
    horizon = len(pred_positions)
    steps = np.arange(1, horizon + 1, dtype=np.float64)
    yaw_last = heading(obs_rotations[-1])
    recent = slice(-ROOT_HISTORY, None)
    if mode == "continue" and len(obs_positions) >= 2:
        yaws = np.unwrap(heading(obs_rotations[recent]))
        turn_rate = (yaws[-1] - yaws[0]) / (len(yaws) - 1)
        # Each recent ground step seen in the heading frame it ended in, so a
        # turning walk keeps curving while its heading keeps turning.
        ground_steps = np.diff(obs_positions[recent][:, [0, 2]], axis=0)
        step_local = _turn_ground(ground_steps, -yaws[1:]).mean(0)
        yaw_path = yaw_last + turn_rate * steps
        ground_steps = _turn_ground(np.broadcast_to(step_local, (horizon, 2)), yaw_path)
        ground = obs_positions[-1, [0, 2]] + np.cumsum(ground_steps, axis=0)
    else:
        yaw_path = np.full(horizon, yaw_last)
        ground = np.repeat(obs_positions[-1:, [0, 2]], horizon, axis=0)
    positions = np.empty((horizon, 3))
    positions[:, [0, 2]] = ground
    positions[:, 1] = pred_positions[:, 1]
    tilt = yaw_matrix(-heading(pred_rotations)) @ pred_rotations
    return positions, yaw_matrix(yaw_path) @ tilt


def blend_seam(observed: np.ndarray, predicted: np.ndarray, blend_frames: int) -> np.ndarray:
    """Offset the joints' predicted rotations towards the observed motion's own next
    frame, fading the offset out over ``blend_frames``. (T, W), (H, W) -> (H, W)."""
    if blend_frames <= 0 or len(observed) < 2:
        return predicted
    joints = (observed.shape[-1] - 3) // 3

    def rotations(frames: np.ndarray) -> np.ndarray:  # (..., W) -> (..., J, 3, 3)
        return expmap_to_rotmat(frames[..., 3:].reshape(frames.shape[:-1] + (joints, 3)))

    expected_next = constant_velocity(observed[-2:], 1)[0]
    offset = rotmat_to_expmap(rotations(expected_next) @ rotations(predicted[0]).swapaxes(-1, -2))
    count = min(blend_frames, len(predicted))
    weights = 1.0 - np.arange(count) / blend_frames  # 1 at the seam, fading to 0
    out = predicted.copy()
    faded = expmap_to_rotmat(offset[None] * weights[:, None, None])
    out[:count, 3:] = rotmat_to_expmap(faded @ rotations(predicted[:count])).reshape(count, -1)
    out[:count, :3] += (expected_next[:3] - predicted[0, :3]) * weights[:, None]
    return out


@dataclass(frozen=True)
class Continuation:
    """Predicted 25 Hz frames after the cut, with the absolute root trajectory."""

    frames: np.ndarray  # (H, W) data-set rows (the root in the data set's own form)
    root_positions: np.ndarray  # (H, 3) mm, canonical frame
    root_rotations: np.ndarray  # (H, 3, 3) column-form global root rotations
    model: str
    skeleton: Skeleton


def predict_in_chunks(predictor, observed: np.ndarray, horizon: int):
    """Yield the prediction as it grows, one native pass (or 1 s) at a time, so a
    caller can report progress or stop between passes; the frames are the same as
    one ``predictor.predict(observed, horizon)`` call. (T, W) -> yields (h, W)."""
    chunk = predictor.native_horizon or horizon
    frames = observed
    while len(frames) < len(observed) + horizon:
        step = min(chunk, len(observed) + horizon - len(frames))
        frames = np.concatenate([frames, predictor.predict(frames, step)])
        yield frames[len(observed) :]


def continue_motion_steps(
    observed: np.ndarray, predictor, horizon: int, blend_frames: int = 3, root: str = "continue",
    start: tuple[np.ndarray, np.ndarray] | None = None,
):  # fmt: skip
    """:func:`continue_motion` as a generator: yields the fraction of the horizon
    predicted after each pass, and returns the :class:`Continuation`."""
    observed = np.asarray(observed, dtype=np.float64)
    skeleton = skeleton_for_width(observed.shape[-1])
    if getattr(predictor, "output", "expmap") != "expmap":
        raise ValueError(f"{predictor.name} predicts joint positions: pick an angle model")
    for predicted in predict_in_chunks(predictor, observed, horizon):
        yield len(predicted) / horizon
    predicted = blend_seam(observed, np.asarray(predicted, dtype=np.float64), blend_frames)
    start_position, start_rotation = start if start is not None else (None, None)
    obs_trajectory = rows_to_trajectory(observed, skeleton, start_position=start_position,
                                        start_rotation=start_rotation)  # fmt: skip
    # The predicted rows continue the observed ones: integrate them from the cut.
    pred_trajectory = rows_to_trajectory(
        np.concatenate([observed[-1:], predicted]), skeleton,
        start_position=obs_trajectory[0][-1], start_rotation=obs_trajectory[1][-1],
    )  # fmt: skip
    positions, rotations = continue_root(
        obs_trajectory, (pred_trajectory[0][1:], pred_trajectory[1][1:]), root
    )
    both = trajectory_to_rows(
        np.concatenate([obs_trajectory[0][-1:], positions]),
        np.concatenate([obs_trajectory[1][-1:], rotations]), skeleton,
    )  # fmt: skip
    predicted[:, :6] = both[1:]
    return Continuation(predicted, positions, rotations, predictor.name, skeleton)


def continue_motion(
    observed: np.ndarray, predictor, horizon: int, blend_frames: int = 3, root: str = "continue",
    start: tuple[np.ndarray, np.ndarray] | None = None,
) -> Continuation:  # fmt: skip
    """Predict ``horizon`` 25 Hz frames after ``observed`` (T, W) data-set rows.

    ``start`` is the observed take's first root pose (position mm, rotation), which
    H3.6M's delta-coded rows need to be placed in the world (default: origin).
    """
    return run_steps(continue_motion_steps(observed, predictor, horizon, blend_frames, root, start))


def run_steps(steps, progress=None):
    """Drain a step generator (calling ``progress(value)`` on each yield); -> its result."""
    while True:
        try:
            value = next(steps)
        except StopIteration as done:
            return done.value
        if progress is not None:
            progress(value)
