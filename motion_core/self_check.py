"""The check on the take: how far to trust a model going on alone, judged on the take.

The model continues a few earlier moments of the history, whose continuations are
known; each continuation, seam blended as the real one is, is taken part of the way
from the pose at its moment (:func:`motion_core.seam.toward_pose`) for every trust of
the tuning table's levels and ramps; of the choices within ``check_margin`` of the
closest to what the take did, the one keeping least of the model is the trust.
Measured in docs/RESULTS.md, The check on the take.
"""

from __future__ import annotations

import numpy as np

from motion_core.kinematics import chain_local_rotations, forward_kinematics
from motion_core.model_edge import ModelInput, predict_rows
from motion_core.recipe import FULL_TRUST, Recipe, Trust
from motion_core.seam import blend_seam, rotations_toward_pose, trust_ramp
from motion_core.steps import run_steps
from motion_core.tuning import TUNING, Tuning


def check_on_take(take: ModelInput, predictor, recipe: Recipe,
                  tuning: Tuning = TUNING) -> Trust:
    """The trust for ``predictor`` on ``take`` (see the module); :data:`FULL_TRUST` where
    the history is too short to check. The earlier moments are continued as the
    recipe continues the cut (mirror, drift), for ``tuning.check_seconds`` or the
    horizon where shorter."""
    history, rows = take.history, take.rows
    rate_hz = history.rate_hz
    length = min(recipe.horizon_rows, history.rows_for(tuning.check_seconds))
    stride = history.rows_for(tuning.check_stride_seconds)
    ends = [end for end in len(rows) - 1 - length - stride * np.arange(tuning.check_moments)
            if end >= predictor.min_history - 1]
    if not ends:
        return FULL_TRUST
    first = predictor.min_history
    windows = np.stack([take.model_rows[end - first + 1 : end + 1] for end in ends])
    predicted = run_steps(predict_rows(
        predictor, windows, rows[ends], take.held, length, history.skeleton,
        recipe.mirror, recipe.remove_drift,
    ))
    blended = np.stack([blend_seam(rows[: end + 1], ahead, recipe.blend_rows)
                        for end, ahead in zip(ends, predicted, strict=True)])
    choices = [FULL_TRUST] + [Trust(level, ramp) for level in tuning.trust_levels[:-1]
                              for ramp in tuning.ramp_choices_seconds]
    ramps = np.stack([trust_ramp(t, length, rate_hz) for t in choices])  # (C, length)
    # Scored on the rotations themselves: the root zeroed, each choice's joints chained.
    kept = rotations_toward_pose(blended, rows[ends], ramps[:, None])  # (C, M, L, J - 1, 3, 3)
    local = np.empty(kept.shape[:-3] + (history.skeleton.num_joints, 3, 3))
    local[..., 0, :, :] = np.eye(3)
    local[..., 1:, :, :] = kept.swapaxes(-1, -2)  # column form (kinematics)
    positions = chain_local_rotations(local, history.skeleton)[0]
    truth = forward_kinematics(np.stack([rows[end + 1 : end + 1 + length] for end in ends]),
                               history.skeleton, zero_root=True)
    error = np.linalg.norm(positions - truth, axis=-1).mean(axis=(1, 2, 3))  # per choice
    good = np.flatnonzero(error <= error.min() * (1.0 + tuning.check_margin))
    return choices[good[np.argmin(ramps[good].mean(-1))]]  # the least of the model
