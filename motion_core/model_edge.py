"""The model's edge: the take as a model sees it, and the model's rows back.

* **the adapter** (:func:`model_input`) -- the one place on the core path where the
  take's absolute root is coded the data set's way (:func:`root_motion.absolute_to_rows`),
  with every joint's exponential maps made continuous over time and joints far outside
  the model's training data (toes and finger ends, which the data sets barely animate)
  held at the training mean for the model; they keep the take's own pose in the result;
* **the prediction** (:func:`predict_rows`) -- a batch of histories continued pass by pass
  (:meth:`motion_core.runtime.Predictor.passes` owns the chaining), optionally with their
  mirror images (averaged back, :mod:`motion_core.mirror`) and with the drift the model
  adds to a motionless history taken away (:func:`without_drift`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from motion_core import runtime
from motion_core.errors import ContinuationError
from motion_core.mirror import halfway_rows, mirrored_rows
from motion_core.motion import CanonicalMotion
from motion_core.root_motion import absolute_to_rows
from motion_core.rotations import expmap_make_continuous, expmap_to_rotmat, rotmat_to_expmap
from motion_core.skeleton import Skeleton
from motion_core.tuning import TUNING, Tuning


@dataclass(frozen=True)
class ModelInput:
    """The take at the model's edge."""

    history: CanonicalMotion  # expmaps continuous over time, absolute root
    rows: np.ndarray  # (T, W) the same, the root coded the data set's way
    model_rows: np.ndarray  # (T, W) the rows as the model sees them (held joints at its mean)
    held: np.ndarray  # joint indices held at the take's pose
    warnings: tuple[str, ...]


def model_input(history: CanonicalMotion, predictor, tuning: Tuning = TUNING) -> ModelInput:
    """The take (absolute root) -> what the model reads, coded the data set's way."""
    skeleton = history.skeleton
    continuous, for_model, held, warnings = condition_history(
        history.frames, predictor, skeleton, tuning
    )
    rows = absolute_to_rows(continuous, skeleton)
    model_rows = rows.copy()
    model_rows[:, 6:] = for_model[:, 6:]
    return ModelInput(history.with_frames(continuous), rows, model_rows, held, tuple(warnings))


def joints_outside_training(
    rows: np.ndarray, stats: tuple[np.ndarray, np.ndarray] | None, skeleton: Skeleton
) -> np.ndarray:
    """Each non-root joint's largest normalised distance from the training data over
    the rows, max over its three columns (0 where there are no statistics or the
    column never moves in the data). (T, W) -> (J,)."""
    distance = np.zeros(skeleton.num_joints)
    if stats is None:
        return distance
    mean, std = stats
    animated = std > 1e-3  # constant columns are stored with std 1; they carry no signal
    z = np.where(animated, np.abs(rows - mean) / np.where(animated, std, 1.0), 0.0).max(0)
    distance[1:] = z[6:].reshape(-1, 3).max(-1)  # columns 6.. are joints 1..
    return distance


def condition_history(
    frames: np.ndarray, predictor, skeleton: Skeleton, tuning: Tuning = TUNING
) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]:
    """The history as the model should see it. (T, W) -> (continuous (T, W): every
    joint's exponential maps made continuous over time, for_model (T, W): the same
    with joints far outside the training data held at its mean, held joint indices,
    warnings)."""
    continuous = frames.copy()
    joints = continuous[:, 3:].reshape(len(frames), -1, 3)
    continuous[:, 6:] = expmap_make_continuous(joints[:, 1:]).reshape(len(frames), -1)
    distance = joints_outside_training(continuous, predictor.stats, skeleton)
    held = np.flatnonzero(distance > tuning.hold_z)
    for_model = continuous.copy()
    warnings = []
    if len(held):
        columns = joint_columns(held)
        for_model[:, columns] = predictor.stats[0][columns]
        warnings.append(
            "far outside what the model was trained on, held at the take's pose: "
            + ", ".join(skeleton.joint_names[j] for j in held)
        )
    unusual = np.flatnonzero((distance > tuning.warn_z) & (distance <= tuning.hold_z))
    if len(unusual):
        warnings.append(
            "outside the usual range of the training data (the prediction may suffer): "
            + ", ".join(skeleton.joint_names[j] for j in unusual)
        )
    return continuous, for_model, held, warnings


def joint_columns(joints: np.ndarray) -> np.ndarray:
    """A row's columns of the given joints' exponential maps. (N,) -> (3N,)."""
    return (3 + 3 * np.asarray(joints)[:, None] + np.arange(3)).ravel()


def without_drift(predicted: np.ndarray, drifted: np.ndarray, last: np.ndarray) -> np.ndarray:
    """Take away what the predictor does with a motionless history: ``drifted``, its
    answer to the ``last`` observed row held still, is a drift of each joint that does
    not depend on the motion (a pull towards its training data's poses), undone joint by
    joint. (H, W), (H, W), (W,) -> (H, W). Measured in docs/RESULTS.md, Drift."""
    joints = (last.shape[-1] - 3) // 3

    def rotations(rows: np.ndarray) -> np.ndarray:  # (..., W) -> (..., J, 3, 3)
        return expmap_to_rotmat(rows[..., 3:].reshape(rows.shape[:-1] + (joints, 3)))

    drift = rotations(drifted) @ rotations(last).swapaxes(-1, -2)
    out = predicted.copy()
    out[:, 6:] = rotmat_to_expmap(drift.swapaxes(-1, -2) @ rotations(predicted))[:, 1:].reshape(
        len(predicted), -1
    )
    return out


def predict_rows(predictor, histories: np.ndarray, last_rows: np.ndarray, held: np.ndarray,
                 horizon: int, skeleton: Skeleton, mirror: bool, remove_drift: bool):
    """The model's continuations of a batch of histories (B, T, W) (the model's rows),
    with their mirror images averaged in (``mirror``), drift removed (``remove_drift``)
    and held joints kept at ``last_rows`` (B, W), the take's own pose at each cut.
    A generator: yields the fraction done after each pass; -> (B, H, W)."""
    # The histories, for the drift their last rows held still, and the mirror images of
    # both: one batch, one chain of passes, so progress and Esc cover all.
    still = np.repeat(histories[:, -1:], histories.shape[1], 1)
    batch = np.concatenate([histories, still]) if remove_drift else histories
    if mirror:
        batch = np.concatenate([batch, mirrored_rows(batch, skeleton)])
    try:
        for predicted in predictor.passes(batch, horizon):
            yield predicted.shape[1] / horizon
    except runtime.WeightsError as error:  # a model whose weights predict NaN
        raise ContinuationError(f"cannot use the weights file: {error}") from None
    predicted = np.asarray(predicted, dtype=np.float64)
    if mirror:  # the two continuations averaged, the mirrored one mirrored back
        half = len(predicted) // 2
        predicted = halfway_rows(predicted[:half], mirrored_rows(predicted[half:], skeleton))
    count = len(histories)
    if remove_drift:
        predicted = np.stack([without_drift(predicted[i], predicted[count + i], histories[i, -1])
                              for i in range(count)])
    columns = joint_columns(held)
    predicted[:, :, columns] = last_rows[:, None, columns]  # the take's own pose
    return predicted
