from dataclasses import replace

import numpy as np
import pytest

from motion_core.history_match import (
    continue_history,
    hand_over,
    history_match,
    is_periodic,
    match_lag,
)
from motion_core.kinematics import forward_kinematics
from motion_core.periodicity import dominant_period, lag_correlation
from motion_core.root_motion import rows_to_trajectory, trajectory_to_rows, yaw_matrix
from motion_core.rotations import expmap_to_rotmat, geodesic_angle
from motion_core.skeleton import get_skeleton
from motion_core.tuning import TUNING


def blend_over(seconds: float):
    """The tuning table with the played history's seam blended over ``seconds``."""
    return replace(TUNING, history_blend_seconds=seconds)

PERIOD = 28  # rows of one cycle
RATE = 25.0


def _pitch(angle: np.ndarray) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    one, zero = np.ones_like(angle), np.zeros_like(angle)
    rows = [[one, zero, zero], [zero, c, -s], [zero, s, c]]
    return np.stack([np.stack(r, -1) for r in rows], -2)


def walking_rows(dataset: str, frames: int, seed: int = 0) -> np.ndarray:
    """A periodic walk in data-set rows: every used joint swings with the cycle,
    the root turns steadily, surges, bobs and pitches with it. (frames, W)."""
    skeleton = get_skeleton(dataset)
    rng = np.random.default_rng(seed)
    k = np.arange(frames)
    phase = 2 * np.pi * k / PERIOD
    rows = np.zeros((frames, skeleton.frame_width))
    joints = skeleton.joint_dims
    amplitude = rng.uniform(0.1, 0.5, len(joints))
    offset = rng.uniform(-2 * np.pi, 2 * np.pi, len(joints))
    rows[:, joints] = amplitude * np.sin(phase[:, None] + offset) + 0.2 * np.cos(offset)
    yaws = 0.01 * k
    speeds = 20.0 + 5.0 * np.sin(phase)  # mm a row along the heading
    steps = speeds[:, None] * np.stack([np.sin(yaws), 0 * yaws, np.cos(yaws)], -1)
    positions = np.cumsum(steps, axis=0) + [100.0, 0.0, -300.0]
    positions[:, 1] = 900.0 + 10.0 * np.sin(2 * phase)
    rotations = yaw_matrix(yaws) @ _pitch(0.05 * np.sin(phase))
    rows[:, :6] = trajectory_to_rows(positions, rotations, skeleton)
    return rows


def _joint_rotations(rows: np.ndarray) -> np.ndarray:
    return expmap_to_rotmat(rows[..., 6:].reshape(rows.shape[:-1] + (-1, 3)))


@pytest.mark.parametrize("dataset", ["h36m", "cmu"])
def test_a_periodic_take_continues_exactly_root_included(dataset):
    rows = walking_rows(dataset, 50 + 60)
    observed, truth = rows[:50], rows[50:]
    predicted = continue_history(observed, 60, RATE)  # 60 rows: longer than a cycle, it loops
    assert predicted.shape == truth.shape
    angles = geodesic_angle(_joint_rotations(predicted), _joint_rotations(truth))
    assert angles.max() < 1e-9
    skeleton = get_skeleton(dataset)
    got = rows_to_trajectory(np.concatenate([observed, predicted]), skeleton)
    want = rows_to_trajectory(rows, skeleton)
    np.testing.assert_allclose(got[0][50:], want[0][50:], atol=1e-6)  # mm
    assert geodesic_angle(got[1][50:], want[1][50:]).max() < 1e-9


def test_the_root_moves_on_from_the_cut():
    rows = walking_rows("cmu", 50)
    predicted = continue_history(rows, 200, RATE)
    positions, _ = rows_to_trajectory(np.concatenate([rows, predicted]), get_skeleton("cmu"))
    ground = positions[:, [0, 2]]
    steps = np.linalg.norm(np.diff(ground, axis=0), axis=1)
    assert steps[49] < 30.0  # no jump back to where the looped stretch began
    assert steps[50:].mean() == pytest.approx(20.0, rel=0.05)
    assert np.linalg.norm(ground[-1] - ground[49]) > 150 * 20.0 * 0.8


def test_a_horizon_longer_than_the_history_keeps_the_cycle():
    rows = walking_rows("h36m", 50)
    predicted = continue_history(rows, 250, RATE)
    skeleton = get_skeleton("h36m")
    positions = forward_kinematics(predicted, skeleton, zero_root=True)
    assert dominant_period(positions, 1.0, min_period_s=5) == pytest.approx(PERIOD, abs=0.3)


def test_the_seam_is_blended_and_the_blend_fades():
    rows = walking_rows("h36m", 80)
    truth = rows[50:]
    observed = rows[:50].copy()
    bent = 6 + 3 * 7  # a knee's exponential map
    observed[-1, bent : bent + 3] += [0.3, 0.0, 0.0]
    blended = continue_history(observed, 30, RATE, tuning=blend_over(0.2))  # 5 rows
    raw = continue_history(observed, 30, RATE, tuning=blend_over(0.0))
    last = _joint_rotations(observed[-1])
    natural_step = geodesic_angle(_joint_rotations(truth[0]), _joint_rotations(rows[49]))
    jump_blended = geodesic_angle(_joint_rotations(blended[0]), last)
    jump_raw = geodesic_angle(_joint_rotations(raw[0]), last)
    assert jump_raw.max() > natural_step.max() + 0.2  # the bend undone in one row
    assert np.all(jump_blended < natural_step + 0.01)  # one row's motion from the bent pose
    # From the fifth row the history plays as it was, up to the loop's last row
    # (the bent row itself, which closes the loop back into the blended seam).
    played = slice(5, PERIOD - 1)
    faded = geodesic_angle(_joint_rotations(blended[played]), _joint_rotations(truth[played]))
    assert faded.max() < 1e-9
    np.testing.assert_array_equal(raw, continue_history(observed, 30, RATE, tuning=blend_over(0.0)))


def test_match_lag_finds_the_repeat_and_refuses_a_short_history():
    rng = np.random.default_rng(5)
    cycle = rng.normal(size=(17, 4, 3))
    poses = np.concatenate([cycle, cycle, cycle[:9]]) + rng.normal(scale=1e-3, size=(43, 4, 3))
    lag, cost = match_lag(poses, match_rows=6, min_lag=5)
    assert lag == 17 and cost < 0.01
    with pytest.raises(ValueError, match="cannot hold"):
        match_lag(poses[:10], match_rows=6, min_lag=5)
    with pytest.raises(ValueError, match="needs at least 22 rows"):
        continue_history(walking_rows("h36m", 21), 10, RATE)


def test_a_given_lag_plays_on_from_there_and_must_fit_the_history():
    rows = walking_rows("h36m", 60)
    # Not the best match (the cycle is 28 rows): past the seam's blend (0.5 s, 12 rows)
    # the rows played are the history's from 40 rows back, exactly.
    played = continue_history(rows, 30, RATE, lag=40)
    np.testing.assert_array_equal(played[12:, 6:], rows[20 + 12 : 20 + 30, 6:])
    for lag in (11, 51):  # shorter than the shortest loop (12 rows), past the earliest match
        with pytest.raises(ValueError, match=f"lag of {lag} rows is outside the 12..50"):
            continue_history(rows, 10, RATE, lag=lag)


def test_history_match_batches_takes():
    batch = np.stack([walking_rows("h36m", 50, seed) for seed in (1, 2)])
    out = history_match(batch[None], 30, RATE)
    assert out.shape == (1, 2, 30, 99)
    np.testing.assert_allclose(out[0, 1], continue_history(batch[1], 30, RATE))


def test_hand_over_crossfades_rotations_and_positions():
    rng = np.random.default_rng(6)
    first, second = rng.normal(scale=0.4, size=(2, 3, 12, 99))
    out = hand_over(first, second, start=4, length=3)
    np.testing.assert_array_equal(out[:, :4], first[:, :4])
    np.testing.assert_array_equal(out[:, 7:], second[:, 7:])
    middle = 5  # mix 2 / 4: halfway
    halfway = 0.5 * (first[:, middle, :3] + second[:, middle, :3])
    np.testing.assert_allclose(out[:, middle, :3], halfway)
    start_rotations = _joint_rotations(first[:, middle])
    to_first = geodesic_angle(_joint_rotations(out[:, middle]), start_rotations)
    between = geodesic_angle(_joint_rotations(second[:, middle]), start_rotations)
    np.testing.assert_allclose(to_first, 0.5 * between, atol=1e-9)
    with pytest.raises(ValueError, match="differ in shape"):
        hand_over(first, second[:, :5], 4, 3)


def test_the_root_height_is_blended_at_the_seam_too():
    rows = walking_rows("cmu", 50)
    rows[-1, 1] += 50.0 / 70.0  # the last observed root 50 mm higher (CMU's ASF units)
    height = 70.0 * continue_history(rows, 10, RATE, tuning=blend_over(0.2))[:, 1]
    unblended = 70.0 * continue_history(rows, 10, RATE, tuning=blend_over(0.0))[:, 1]
    truth = 70.0 * walking_rows("cmu", 60)[50:, 1]
    assert abs(height[0] - truth[0] - 50.0) < 1.0 and abs(unblended[0] - truth[0]) < 1e-6
    np.testing.assert_allclose(height[5:9], truth[5:9], atol=1e-6)


def test_a_loosely_held_cycle_does_not_count_as_periodic():
    """A take whose last cycle matches the one before only loosely (pooled correlation at
    the period between the detector's floor and PERIOD_MIN_CORRELATION) is left to the
    model: a loose cycle played on beat holding still on no real take."""
    skeleton = get_skeleton("h36m")
    clean = walking_rows("h36m", 60)
    noisy = clean.copy()
    rng = np.random.default_rng(3)
    noisy[:, skeleton.joint_dims] += rng.normal(0.0, 0.12, (60, len(skeleton.joint_dims)))
    correlations = []
    for rows in (clean, noisy):
        poses = forward_kinematics(rows, skeleton, zero_root=True).reshape(60, -1)
        correlations.append(lag_correlation(poses)[PERIOD - 1 : PERIOD + 2].max())
    assert correlations[0] > 0.9 and 0.5 < correlations[1] < TUNING.period_min_correlation
    assert is_periodic(clean, RATE)
    assert not is_periodic(noisy, RATE)
