"""Continue a take with its own history: find where it last passed through the
moment of the cut, and play on from there, looping.

A bpy-free predictor on data-set rows, as the models are, and a candidate
method in its own right for the long continuations the models freeze in:

* **match** -- the last ``match_s`` of the observed motion (root-zeroed joint
  positions) is compared with every earlier stretch at least ``min_loop_s``
  before it; the best one, ``lag`` rows back, says the take is ``lag`` rows
  into a cycle;
* **play on** -- the rows after that stretch are played from the cut, and the
  last ``lag`` rows repeat for horizons longer than that (``lag`` is at most the
  history less the match, so a horizon longer than the history loops);
* **the seam** -- each joint's rotation is offset from the played row towards
  the last observed one by the difference at the match, fading out over
  ``blend_s`` (at most the loop); the same offset, faded the same way, closes
  every loop;
* **the root** moves on: its heading turns and its ground position advances as
  the played rows' root did (each step taken in the heading frame and turned
  into the current one), while its height and tilt follow the played rows
  (blended at the seam like the joints). H3.6M's per-row root deltas and CMU's
  absolute root both go through :mod:`motion_core.root_motion`.

:func:`hand_over` crossfades one prediction into another, so a model's first
second can lead into a history-matched continuation.
"""

from __future__ import annotations

import operator

import numpy as np

from motion_core.kinematics import forward_kinematics
from motion_core.motion import rows_for
from motion_core.periodicity import dominant_period
from motion_core.root_motion import heading, rows_to_trajectory, trajectory_to_rows, yaw_matrix
from motion_core.rotations import (
    expmap_to_quat,
    expmap_to_rotmat,
    quat_slerp,
    quat_to_expmap,
    rotmat_to_expmap,
)
from motion_core.skeleton import skeleton_for_width
from motion_core.tuning import TUNING, Tuning


def min_history_rows(rate_hz: float, tuning: Tuning = TUNING) -> int:
    """Rows of history :func:`continue_history` needs at ``rate_hz``."""
    return rows_for(tuning.match_seconds, rate_hz) + rows_for(tuning.min_loop_seconds, rate_hz)


def match_lag(positions: np.ndarray, match_rows: int, min_lag: int) -> tuple[int, float]:
    """How far back the last ``match_rows`` poses best repeat. (T, J, 3) -> (lag, cost).

    ``cost(lag)`` is the mean joint distance between the poses ``T - m + i``
    and ``T - m + i - lag`` over the m rows; lags run from ``min_lag`` to
    ``T - m`` (the earliest stretch that fits), ties to the shorter.
    """
    frames = len(positions)
    if frames - match_rows < min_lag:
        raise ValueError(
            f"{frames} rows of history cannot hold a match of {match_rows} rows "
            f"{min_lag} or more rows back"
        )
    windows = np.lib.stride_tricks.sliding_window_view(positions, match_rows, axis=0)
    lags = np.arange(min_lag, frames - match_rows + 1)
    candidates = windows[frames - match_rows - lags]  # (L, J, 3, m)
    query = windows[frames - match_rows]  # (J, 3, m)
    cost = np.linalg.norm(candidates - query, axis=-2).mean((-2, -1))  # (L,)
    best = int(np.argmin(cost))
    return int(lags[best]), float(cost[best])


def continue_history(
    observed: np.ndarray,
    horizon: int,
    rate_hz: float,
    lag: int | None = None,
    tuning: Tuning = TUNING,
) -> np.ndarray:
    """Continue one take's rows with its own history. (T, W) -> (horizon, W).

    ``rate_hz`` is the rows' real rate (:data:`motion_core.skeleton.ROW_RATE_HZ`),
    which turns the durations of ``tuning`` (the match, the shortest loop, the seam's
    blend) into rows. ``lag`` plays on from a match already found (rows back, as
    :func:`match_lag` gives it) instead of the best one.
    """
    observed = np.asarray(observed, dtype=np.float64)
    if observed.ndim != 2:
        raise ValueError(f"one take's rows (T, W) are needed, got shape {observed.shape}")
    skeleton = skeleton_for_width(observed.shape[-1])
    needed = min_history_rows(rate_hz, tuning)
    if len(observed) < needed:
        raise ValueError(
            f"continuing from the history needs at least {needed} rows "
            f"({needed / rate_hz:.2f} s at {rate_hz:g} Hz), got {len(observed)}"
        )
    if horizon < 1:
        raise ValueError(f"horizon must be at least one row, got {horizon}")
    frames = len(observed)
    match_rows = rows_for(tuning.match_seconds, rate_hz)
    min_lag = rows_for(tuning.min_loop_seconds, rate_hz)
    if lag is None:
        poses = forward_kinematics(observed, skeleton, zero_root=True)  # (T, J, 3)
        lag, _ = match_lag(poses, match_rows, min_lag)
    elif not min_lag <= (lag := operator.index(lag)) <= frames - match_rows:
        raise ValueError(f"a lag of {lag} rows is outside the {min_lag}..{frames - match_rows} "
                         f"rows that {frames} rows of history can match")
    into_loop = np.arange(horizon) % lag
    source = frames - lag + into_loop  # the history row each output row plays
    matched = frames - 1 - lag  # the history row the cut matched
    # the loop's end is unblended
    blend_rows = min(rows_for(tuning.history_blend_seconds, rate_hz, at_least=0), lag - 1)
    weight = np.clip(1.0 - into_loop / max(blend_rows, 1), 0.0, 1.0) * (blend_rows > 0)

    out = np.empty((horizon, observed.shape[-1]))
    joints = observed[:, 6:].reshape(frames, -1, 3)
    joint_rotations = expmap_to_rotmat(joints)  # (T, J-1, 3, 3), data-set form
    played = _blend_offset(joint_rotations, joints, source, matched, weight)
    out[:, 6:] = played.reshape(horizon, -1)
    positions, rotations = rows_to_trajectory(observed, skeleton)
    out[:, :6] = _play_root(positions, rotations, source, matched, weight, skeleton)
    return out


def _blend_offset(
    rotations: np.ndarray,
    expmaps: np.ndarray,
    source: np.ndarray,
    matched: int,
    weight: np.ndarray,
) -> np.ndarray:
    """Played rotations offset by ``weight`` times the seam's difference
    ``R[-1] R[matched]^T``. (T, J, 3, 3), (T, J, 3) -> (H, J, 3); rows with no
    weight keep the history's own exponential maps."""
    offset = rotmat_to_expmap(rotations[-1] @ rotations[matched].swapaxes(-1, -2))  # (J, 3)
    out = expmaps[source].copy()
    seam = weight > 0
    faded = expmap_to_rotmat(offset * weight[seam, None, None])
    out[seam] = rotmat_to_expmap(faded @ rotations[source[seam]])
    return out


def _play_root(
    positions: np.ndarray,
    rotations: np.ndarray,
    source: np.ndarray,
    matched: int,
    weight: np.ndarray,
    skeleton,
) -> np.ndarray:
    """The root's six columns for the played rows: turn and travel as the history
    did from wherever the root is at the cut; height and tilt from the history,
    blended at the seam. (T, 3), (T, 3, 3) -> (H, 6)."""
    yaws = np.unwrap(heading(rotations))  # (T,)
    tilts = yaw_matrix(-yaws) @ rotations  # rotation less its heading
    ground_steps = np.diff(positions, axis=0, prepend=positions[:1])
    ground_steps[:, 1] = 0.0
    local_steps = (yaw_matrix(-yaws) @ ground_steps[..., None])[..., 0]  # in the heading frame
    turns = np.diff(yaws, prepend=yaws[:1])

    yaw_path = yaws[-1] + np.cumsum(turns[source])
    played_steps = (yaw_matrix(yaw_path) @ local_steps[source][..., None])[..., 0]
    out_positions = positions[-1] + np.cumsum(played_steps, axis=0)
    out_positions[:, 1] = positions[source, 1] + weight * (positions[-1, 1] - positions[matched, 1])
    tilt_offset = rotmat_to_expmap(tilts[-1] @ tilts[matched].swapaxes(-1, -2))
    out_tilts = expmap_to_rotmat(tilt_offset * weight[:, None]) @ tilts[source]
    out_rotations = yaw_matrix(yaw_path) @ out_tilts
    rows = trajectory_to_rows(
        np.concatenate([positions[-1:], out_positions]),
        np.concatenate([rotations[-1:], out_rotations]),
        skeleton,
    )
    return rows[1:]


def history_match(observed: np.ndarray, horizon: int, rate_hz: float, **options) -> np.ndarray:
    """:func:`continue_history` (the same keyword options) on every take of a batch.
    (..., T, W) -> (..., horizon, W)."""
    observed = np.asarray(observed, dtype=np.float64)
    flat = observed.reshape((-1,) + observed.shape[-2:])
    out = np.stack(
        [continue_history(take, horizon, rate_hz, **options) for take in flat]
    )
    return out.reshape(observed.shape[:-2] + out.shape[-2:])


def hand_over(first: np.ndarray, second: np.ndarray, start: int, length: int) -> np.ndarray:
    """Crossfade from one prediction to another: ``first`` before row ``start``,
    ``second`` from row ``start + length`` on, in between each joint's rotation
    slerped and the root position (columns 0-2) mixed linearly.
    (..., H, W) x2 -> (..., H, W)."""
    first, second = np.asarray(first, dtype=np.float64), np.asarray(second, dtype=np.float64)
    if first.shape != second.shape:
        raise ValueError(f"predictions to hand over differ in shape: {first.shape}, {second.shape}")
    horizon = first.shape[-2]
    mix = np.clip((np.arange(horizon) - start + 1) / (length + 1), 0.0, 1.0)  # (H,)
    lead = first.shape[:-1]
    quats = [expmap_to_quat(rows[..., 3:].reshape(lead + (-1, 3))) for rows in (first, second)]
    out = np.empty_like(first)
    out[..., 3:] = quat_to_expmap(quat_slerp(*quats, mix[:, None])).reshape(lead + (-1,))
    out[..., :3] = first[..., :3] + mix[:, None] * (second[..., :3] - first[..., :3])
    whole_first, whole_second = mix == 0.0, mix == 1.0  # outside the crossfade: the rows as given
    out[..., whole_first, :] = first[..., whole_first, :]
    out[..., whole_second, :] = second[..., whole_second, :]
    return out


# ---- the product's continuations of takes that repeat --------------------------------
# Where the history repeats, the model leads for a short while and the take's own cycle
# takes over (docs/RESULTS.md, Long continuations, has the measurements).


def is_periodic(observed: np.ndarray, rate_hz: float, tuning: Tuning = TUNING) -> bool:
    """Whether a take's rows repeat: a dominant period of its root-zeroed joint
    positions over at least ``tuning.period_min_cycles`` cycles, held as closely as
    ``tuning.period_min_correlation``. (T, W) -> bool."""
    observed = np.asarray(observed, dtype=np.float64)
    poses = forward_kinematics(observed, skeleton_for_width(observed.shape[-1]), zero_root=True)
    period = dominant_period(
        poses, rate_hz, min_cycles=tuning.period_min_cycles, min_rms=tuning.period_min_rms_mm,
        min_correlation=tuning.period_min_correlation,
    )
    return period is not None


def hand_over_after(
    predicted: np.ndarray, continuation: np.ndarray, lead_s: float, rate_hz: float,
    tuning: Tuning = TUNING,
) -> np.ndarray:
    """A model's prediction for its first ``lead_s``, crossfaded over
    ``tuning.handover_blend_seconds`` into another continuation. (H, W) x2 -> (H, W)."""
    return hand_over(predicted, continuation, rows_for(lead_s, rate_hz),
                     rows_for(tuning.handover_blend_seconds, rate_hz))


def hand_over_to_history(
    observed: np.ndarray, predicted: np.ndarray, rate_hz: float, lead_s: float,
    lag: int | None = None, tuning: Tuning = TUNING,
) -> np.ndarray:
    """A model's prediction for its first ``lead_s``, crossfaded into the take's own
    continuation (from its best match, or from ``lag`` rows back). (T, W), (H, W) -> (H, W)."""
    history = continue_history(observed, len(predicted), rate_hz, lag=lag, tuning=tuning)
    return hand_over_after(predicted, history, lead_s, rate_hz, tuning)
