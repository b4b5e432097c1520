import json

import numpy as np
import pytest

from motion_core import datasets, evaluate, protocol
from motion_core.baselines import constant_velocity, zero_velocity
from motion_core.skeleton import H36M

# Martinez et al. 2017, Table 1, zero-velocity (80 / 160 / 320 / 400 ms).
PUBLISHED_ZERO_VELOCITY = {
    "walking": [0.39, 0.68, 0.99, 1.15],
    "eating": [0.27, 0.48, 0.73, 0.86],
    "smoking": [0.26, 0.48, 0.97, 0.95],
}


def test_zero_velocity_reproduces_the_published_h36m_euler_figures(data_root):
    result = protocol.evaluate(
        zero_velocity, "h36m", "euler", data_root, actions=list(PUBLISHED_ZERO_VELOCITY)
    )
    for action, published in PUBLISHED_ZERO_VELOCITY.items():
        got = [result["actions"][action][ms] for ms in ("80", "160", "320", "400")]
        np.testing.assert_allclose(got, published, atol=0.005 + 1e-9, err_msg=action)


def test_actions_without_s5_trials_are_reported_not_evaluable(data_root):
    result = protocol.evaluate(zero_velocity, "h36m", "euler", data_root)
    assert set(result["not_evaluated"]) == {"discussion", "waiting", "directions", "sittingdown"}
    assert "S5/directions_1" in result["not_evaluated"]["directions"]
    assert len(result["actions"]) == 11
    assert result["horizons_ms"] == [80, 160, 320, 400, 560, 720, 840, 1000]


def test_window_draws_follow_martinez():
    rng = np.random.RandomState(1234567890)
    expected = []
    for _ in range(4):
        expected.append((0, rng.randint(16, 1000 - 150) + 50))
        expected.append((1, rng.randint(16, 800 - 150) + 50))
    assert protocol.h36m_window_starts((1000, 800), 8) == expected
    assert len(protocol.h36m_window_starts((1000, 800), 256)) == 256


def test_windows_are_contiguous_slices_of_the_take(data_root):
    windows = protocol.standard_windows("cmu", "running", data_root, windows=8)
    take = datasets.load_take(datasets.cmu_take("test", "running", 1), data_root)
    assert windows.observed.shape == (8, 50, 117) and windows.future.shape == (8, 25, 117)
    for obs, fut, source in zip(windows.observed, windows.future, windows.sources, strict=True):
        first = int(source.split("@")[1])
        np.testing.assert_array_equal(obs, take[first - 50 : first])
        np.testing.assert_array_equal(fut, take[first : first + 25])


def test_euler_error_ignores_global_terms_and_constant_columns():
    rng = np.random.default_rng(1)
    truth = rng.normal(scale=0.3, size=(2, 25, 99))
    truth[..., 90:] = 0.0  # constant columns are not counted
    pred = truth.copy()
    pred[..., :6] += 5.0  # global translation / rotation do not count
    pred[..., 90:] += 0.5
    np.testing.assert_allclose(protocol.euler_error(pred, truth), 0.0, atol=1e-12)
    pred[:, 3, 10] += 0.1
    assert protocol.euler_error(pred, truth)[3] > 0.05


def test_mpjpe_of_a_known_offset():
    rng = np.random.default_rng(2)
    truth = np.zeros((1, 4, 99))
    truth[..., 6:] = rng.normal(scale=0.2, size=(1, 4, 93))
    pred = truth.copy()
    assert np.allclose(protocol.mpjpe(pred, truth, H36M), 0.0)
    positions = np.zeros((1, 1, 32, 3))
    shifted = positions.copy()
    shifted[..., 5, 0] = 32.0  # one joint 32 mm off -> 1 mm on average
    assert protocol.mpjpe_positions(shifted, positions)[0] == pytest.approx(1.0)


def test_cli_writes_the_documented_json(data_root, tmp_path, capsys):
    out = tmp_path / "r.json"
    code = evaluate.main([
        "--dataset", "cmu", "--model", "constant-velocity", "--metric", "mpjpe",
        "--json", str(out), "--data", str(data_root),
    ])
    assert code == 0
    result = json.loads(out.read_text())
    assert set(result) == {
        "dataset",
        "model",
        "metric",
        "windows",
        "horizons_ms",
        "actions",
        "average",
        "not_evaluated",
    }
    assert result["model"] == "constant-velocity" and result["windows"] == 8
    assert set(result["not_evaluated"]) == {"basketball_signal", "directing_traffic"}
    assert set(result["actions"]["running"]) == {str(h) for h in result["horizons_ms"]}
    printed = capsys.readouterr().out
    assert "| **average** |" in printed and "not evaluated: basketball_signal" in printed


def test_cli_refuses_unknown_models_clearly(capsys):
    assert evaluate.main(["--dataset", "h36m", "--model", "no-such-model"]) == 2
    assert "no predictor named 'no-such-model'" in capsys.readouterr().err


def test_baselines_on_real_windows_are_ordered_sensibly(data_root):
    zero = protocol.evaluate(zero_velocity, "h36m", "mpjpe", data_root, actions=["walking"])
    const = protocol.evaluate(constant_velocity, "h36m", "mpjpe", data_root, actions=["walking"])
    # Constant velocity wins at the first frame on smooth walking, loses far out.
    assert const["actions"]["walking"]["80"] < zero["actions"]["walking"]["80"]
