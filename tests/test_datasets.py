import numpy as np
import pytest

from motion_core import datasets
from motion_core.kinematics import forward_kinematics
from motion_core.periodicity import dominant_period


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


# Stride (one full gait cycle) periods people walk and run at: walking from a slow
# lab stroll (~75 steps a minute, H3.6M's walkers cover 0.6-1.0 m/s) to a brisk walk,
# running from a jog to a run.
GAIT_PERIOD_S = {"walking": (0.9, 1.7), "running": (0.6, 0.9)}
# Rates a row could be mistaken for: H3.6M's rows read as its files' 50 Hz (the
# subsampling forgotten), CMU's as the published protocol's 25 Hz.
MISTAKEN_RATE_HZ = {"h36m": float(datasets.SOURCE_FPS), "cmu": float(datasets.MODEL_FPS)}
GAIT_TAKES = {
    "h36m": [
        datasets.h36m_take(s, "walking", n)
        for s in (*datasets.H36M_TRAIN_SUBJECTS, datasets.H36M_TEST_SUBJECT)
        for n in datasets.H36M_SUBACTIONS
    ],
    "cmu": [
        datasets.cmu_take(split, action, n)
        for action in ("walking", "running")
        for split in ("train", "test")
        for n in (datasets.CMU_TRAIN_TRIALS if split == "train" else datasets.CMU_TEST_TRIALS)
    ],
}


def gait_period_rows(take, data_root) -> float | None:
    """A take's stride, measured in rows on its root-zeroed joint positions (the
    search spans 10-150 rows whatever the rate, so it does not assume one)."""
    positions = forward_kinematics(datasets.load_take(take, data_root), take.skeleton, True)
    return dominant_period(positions, 1.0, min_period_s=10, max_period_s=150)


@pytest.mark.parametrize("dataset", sorted(GAIT_TAKES))
def test_row_rates_give_human_gait_periods(dataset, data_root):
    rate = datasets.ROW_RATE_HZ[dataset]
    takes = [t for t in GAIT_TAKES[dataset] if t.path(data_root) is not None]
    assert takes, f"no {dataset} walking take under {data_root}"
    for take in takes:
        rows = gait_period_rows(take, data_root)
        assert rows is not None, f"{take}: no gait cycle found"
        low, high = GAIT_PERIOD_S[take.action]
        assert low <= rows / rate <= high, f"{take}: {rows:.1f} rows = {rows / rate:.2f} s"
        mistaken = MISTAKEN_RATE_HZ[dataset]
        assert not low <= rows / mistaken <= high, f"{take}: fits {mistaken:g} Hz too"
