import numpy as np
import pytest

from motion_core.periodicity import (
    dominant_period,
    foot_sliding,
    joint_speed,
    lag_correlation,
)
from motion_core.tuning import TUNING


def _gait_like(
    period_s: float, rate_hz: float, seconds: float, step_amplitude: float = 0.6, seed: int = 0
) -> np.ndarray:
    """Channels with a fundamental and a second harmonic (a step inside a stride),
    random phases, a drift and a little noise. -> (T, 12)."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(seconds * rate_hz)) / rate_hz
    phase = rng.uniform(0, 2 * np.pi, size=(2, 12))
    wave = np.sin(2 * np.pi * t[:, None] / period_s + phase[0])
    step = step_amplitude * np.sin(4 * np.pi * t[:, None] / period_s + phase[1])
    drift = 0.3 * t[:, None] * rng.normal(size=12)
    return wave + step + drift + rng.normal(scale=0.05, size=wave.shape)


@pytest.mark.parametrize("period_s, rate_hz", [(1.1, 25.0), (0.68, 60.0), (1.45, 60.0)])
def test_dominant_period_of_gait_like_signals(period_s, rate_hz):
    signal = _gait_like(period_s, rate_hz, seconds=6.0)
    assert dominant_period(signal, rate_hz) == pytest.approx(period_s, rel=0.02)


def test_dominant_period_finds_the_stride_not_a_strong_step():
    # The step (second harmonic) is strong enough that half the stride correlates
    # well above min_correlation; the stride still correlates better.
    signal = _gait_like(1.2, 25.0, seconds=8.0, step_amplitude=2.5)
    half = lag_correlation(signal)[15]
    assert 0.5 < half < 0.85
    assert dominant_period(signal, 25.0) == pytest.approx(1.2, rel=0.02)


def test_a_period_off_the_row_grid_is_refined_between_rows():
    rate = 25.0
    t = np.arange(200) / rate
    signal = np.stack([np.sin(2 * np.pi * t / 1.13), np.cos(2 * np.pi * t / 1.13)], -1)
    assert abs(dominant_period(signal, rate) - 1.13) < 0.25 / rate  # a quarter of a row


def test_periods_in_rows_with_unit_rate_and_multichannel_positions():
    rows = np.arange(300)
    positions = np.zeros((300, 4, 3))
    positions[..., 0] = np.sin(2 * np.pi * rows / 37.0)[:, None] * np.arange(1, 5)
    assert dominant_period(positions, 1.0, min_period_s=5) == pytest.approx(37.0, abs=0.3)


def test_noise_drift_and_stillness_are_not_periodic():
    rng = np.random.default_rng(3)
    assert dominant_period(rng.normal(size=(300, 8)), 25.0) is None
    t = np.arange(300)[:, None] / 25.0
    assert dominant_period(np.exp(-t) * rng.normal(size=8) + 2.0 * t, 25.0) is None
    assert dominant_period(np.ones((300, 8)), 25.0) is None


def test_a_tiny_wobble_is_not_periodic_under_min_rms():
    t = np.arange(250)[:, None] / 25.0
    wobble = 0.2 * np.sin(2 * np.pi * t / 1.0) + 500.0
    assert dominant_period(wobble, 25.0) == pytest.approx(1.0, rel=0.02)
    assert dominant_period(wobble, 25.0, min_rms=1.0) is None


def test_a_period_needs_enough_cycles():
    t = np.arange(100)[:, None] / 25.0  # 4 s of a 3 s cycle: too little to tell
    assert dominant_period(np.sin(2 * np.pi * t / 3.0), 25.0) is None
    assert dominant_period(np.sin(2 * np.pi * t / 3.0), 25.0, min_cycles=1.2) == pytest.approx(
        3.0, rel=0.03
    )


def test_lag_correlation_is_one_at_lag_zero_and_at_an_exact_period():
    signal = np.tile(np.random.default_rng(4).normal(size=(20, 3)), (5, 1))
    correlation = lag_correlation(signal - signal.mean(0))
    assert correlation[0] == pytest.approx(1.0)
    # The linear trend removed over 100 rows is not exactly periodic: close to 1, not 1.
    assert correlation[20] > 0.97
    assert correlation[20] > correlation[19] and correlation[20] > correlation[21]


def test_joint_speed_of_joints_moving_at_known_speeds():
    rate = 50.0
    t = np.arange(11) / rate
    positions = np.zeros((11, 2, 3))
    positions[:, 0, 0] = 300.0 * t  # 300 mm/s along x
    positions[:, 1] = np.stack([0 * t, 400.0 * t, 300.0 * t], -1)  # 500 mm/s diagonally
    speed = joint_speed(positions[None], rate)
    assert speed.shape == (1, 10)
    np.testing.assert_allclose(speed, 400.0)
    assert np.all(joint_speed(np.ones((5, 3, 3)), rate) == 0.0)


def _two_feet(rate: float) -> np.ndarray:
    """Foot 0 is planted for the first half then swings high and fast; foot 1
    skates along the ground at 200 mm/s the whole time. -> (T, 3, 3)."""
    t = np.arange(40) / rate
    positions = np.zeros((40, 3, 3))
    positions[:, 0, 1] = np.where(t < 0.4, 0.0, 150.0)
    positions[:, 0, 0] = np.where(t < 0.4, 0.0, 2000.0 * (t - 0.4))
    positions[:, 1, 2] = 200.0 * t
    positions[:, 1, 1] = 40.0
    positions[:, 2, 1] = 900.0  # a hip, not a foot
    return positions


def test_foot_sliding_measures_only_planted_steps():
    rate = 50.0
    sliding = foot_sliding(_two_feet(rate), [0, 1], rate)
    np.testing.assert_allclose(sliding, [0.0, 200.0])


def test_foot_sliding_threshold_and_batching():
    rate = 50.0
    positions = _two_feet(rate)
    lifted = positions.copy()
    lifted[20:, 1, 1] += TUNING.foot_contact_mm + 5.0  # the skating foot lifts off half way
    batch = np.stack([positions, lifted])
    sliding = foot_sliding(batch, [1], rate)
    assert sliding.shape == (2, 1)
    np.testing.assert_allclose(sliding, 200.0)  # still the speed of its planted steps
    never = foot_sliding(positions, [0], rate, threshold_mm=-1.0)
    assert np.isnan(never).all()


def test_foot_sliding_follows_a_drifting_ground():
    # Four strides of 0.5 s planted, 0.5 s swinging 100 mm up; the whole take
    # sinks 60 mm a second (an integrated root's drift). The first two stances
    # stay put, the last two skate at 200 mm/s: every stance must count.
    rate = 50.0
    t = np.arange(200) / rate
    planted = (t % 1.0) < 0.5
    late = t >= 2.0
    step = np.where(planted, np.where(late, 200.0, 0.0), 1000.0) / rate
    positions = np.zeros((200, 1, 3))
    positions[:, 0, 0] = np.cumsum(step)
    positions[:, 0, 1] = -60.0 * t + np.where(planted, 0.0, 100.0)
    sliding = foot_sliding(positions, [0], rate)
    inside = planted[1:] & planted[:-1]
    expected = (np.diff(positions[:, 0, 0]) * rate)[inside].mean()
    assert 80.0 < expected < 120.0
    np.testing.assert_allclose(sliding, [expected])
