import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from motion_core.baselines import constant_velocity, zero_velocity
from motion_core.runtime import available, load


def test_zero_velocity_repeats_the_last_frame():
    obs = np.random.default_rng(0).normal(size=(3, 10, 99))
    out = zero_velocity(obs, 7)
    assert out.shape == (3, 7, 99)
    np.testing.assert_array_equal(out, np.repeat(obs[:, -1:], 7, axis=1))


def test_constant_velocity_continues_a_rotation_on_so3_exactly():
    # A joint turning at a constant rate about a tilted axis, starting from a rest
    # offset: its raw expmap numbers are not linear in time, the rotation is.
    axis = np.array([0.3, -0.8, 0.52])
    axis /= np.linalg.norm(axis)
    start = Rotation.from_rotvec([0.4, 1.1, -0.7])
    times = np.arange(12)
    frames = np.zeros((12, 3 + 3 * 2))
    frames[:, 0] = 5.0 * times  # root moves at 5 mm a frame
    frames[:, 6:9] = (Rotation.from_rotvec(np.outer(0.21 * times, axis)) * start).as_rotvec()
    predicted = constant_velocity(frames[:8], 4)
    np.testing.assert_allclose(predicted[:, 0], 5.0 * times[8:])
    got = Rotation.from_rotvec(predicted[:, 6:9])
    want = Rotation.from_rotvec(frames[8:, 6:9])
    np.testing.assert_allclose((got.inv() * want).magnitude(), 0.0, atol=1e-9)
    linear = frames[7, 6:9] + (frames[7, 6:9] - frames[6, 6:9]) * np.arange(1, 5)[:, None]
    assert np.abs(linear - frames[8:, 6:9]).max() > 0.01  # raw extrapolation would be wrong


def test_constant_velocity_of_a_still_pose_is_still():
    obs = np.tile(np.random.default_rng(1).normal(scale=0.3, size=(1, 99)), (5, 1))
    np.testing.assert_allclose(constant_velocity(obs, 10), np.tile(obs[-1], (10, 1)), atol=1e-12)


def test_runtime_lists_and_checks_baselines():
    assert {"zero-velocity", "constant-velocity"} <= set(available())
    predictor = load("constant-velocity")
    with pytest.raises(ValueError, match="at least one frame"):
        predictor.predict(np.zeros((5, 99)), 0)
    with pytest.raises(ValueError, match="needs 2 observed rows"):
        predictor.predict(np.zeros((1, 99)), 3)
    bad = np.zeros((5, 99))
    bad[2, 7] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        predictor.predict(bad, 3)
    assert predictor.predict(np.zeros((5, 99)), 3).shape == (3, 99)
