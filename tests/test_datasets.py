import numpy as np
import pytest

from motion_core import datasets


def test_missing_files_are_named(data_root):
    missing = {str(t) for t in datasets.missing_files(data_root, "h36m", "test")}
    # The shared copy's README lists these as absent.
    assert {"h3.6m/dataset/S5/discussion_1", "h3.6m/dataset/S5/waiting_2"} <= missing
    cmu_missing = {str(t) for t in datasets.missing_files(data_root, "cmu", "train")}
    assert "cmu_mocap/train/washwindow/washwindow_1" in cmu_missing
    with pytest.raises(datasets.MissingDataError, match="discussion_1"):
        datasets.load_take(datasets.h36m_take(5, "discussion", 1), data_root)


def test_loading_subsamples_to_25_hz(data_root):
    take = datasets.h36m_take(5, "walking", 1)
    full = datasets.load_take(take, data_root, full_rate=True)
    half = datasets.load_take(take, data_root)
    assert full.shape[1] == 99
    np.testing.assert_array_equal(half, full[::2])
    np.testing.assert_allclose(full, np.loadtxt(take.path(data_root), delimiter=","))


def test_plain_text_files_load_too(tmp_path):
    rows = np.arange(2 * 99, dtype=float).reshape(2, 99) / 7
    path = tmp_path / "h3.6m" / "dataset" / "S1" / "walking_1.txt"
    path.parent.mkdir(parents=True)
    np.savetxt(path, rows, delimiter=",")
    loaded = datasets.load_take(datasets.h36m_take(1, "walking", 1), tmp_path, full_rate=True)
    np.testing.assert_allclose(loaded, rows)


def test_wrong_width_is_refused(tmp_path):
    path = tmp_path / "cmu_mocap" / "test" / "running" / "running_1.txt"
    path.parent.mkdir(parents=True)
    np.savetxt(path, np.zeros((3, 99)), delimiter=",")
    with pytest.raises(ValueError, match="117"):
        datasets.load_take(datasets.cmu_take("test", "running", 1), tmp_path)


def test_missing_root_says_what_to_do(tmp_path):
    with pytest.raises(datasets.MissingDataError, match="--data"):
        datasets.resolve_data_root(tmp_path / "nowhere")


def test_normalization_round_trip():
    rng = np.random.default_rng(0)
    frames = rng.normal(size=(500, 6)) * [1, 2, 0, 3, 1e-6, 4]
    stats = datasets.normalization_stats([frames[:200], frames[200:]])
    np.testing.assert_array_equal(stats.used_dims, [0, 1, 3, 5])
    normalized = stats.normalize(frames)
    np.testing.assert_allclose(normalized.std(0), 1.0, atol=1e-12)
    np.testing.assert_allclose(
        stats.denormalize(normalized, frames)[:, stats.used_dims], frames[:, stats.used_dims]
    )


def test_window_sampler_is_seeded_and_resumable():
    sequences = [np.arange(30.0)[:, None], np.arange(100.0, 112.0)[:, None]]
    sampler = datasets.WindowSampler(sequences, window=10, stride=1, seed=3)
    assert len(sampler) == 21 + 3
    state = sampler.state()
    first = sampler.sample(16)
    assert first.shape == (16, 10, 1)
    assert np.all(np.diff(first[..., 0], axis=1) == 1)  # contiguous windows, one sequence each
    sampler.load_state(state)
    np.testing.assert_array_equal(sampler.sample(16), first)
    with pytest.raises(ValueError, match="40 frames"):
        datasets.WindowSampler(sequences, window=40)


def test_validation_split_does_not_overlap():
    seq = np.arange(100.0)[:, None]
    train, val = datasets.split_for_validation(seq, 0.1)
    assert len(train) == 90 and len(val) == 10 and train[-1, 0] < val[0, 0]
