"""The standard exponential-map data sets: files, row rates, normalisation, windows.

Layout under the data root (``../shared/data`` in development and CI)::

    h3.6m/dataset/S{subject}/{action}_{subaction}.txt[.gz]     50 Hz, 99 values a row
    cmu_mocap/{train,test}/{action}/{action}_{trial}.txt[.gz]   117 values a row

Both are subsampled by 2 (rows 0, 2, 4, ...), as Martinez et al. and LearnTrajDep
do; :data:`ROW_RATE_HZ` gives the rows' real rate. Missing files are never skipped silently:
:func:`missing_files` lists every expected file that is absent, and loaders
raise :class:`MissingDataError` naming the file.
"""

from __future__ import annotations

import gzip
import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

# The rows' timing lives with the skeletons (the add-on's path never imports this
# reader); the data-set tools read it from here too.
from motion_core.skeleton import (  # noqa: F401
    MODEL_FPS,
    ROW_RATE_HZ,
    SOURCE_FPS,
    SUBSAMPLE,
    Skeleton,
    get_skeleton,
)

H36M_ACTIONS = (
    "walking", "eating", "smoking", "discussion", "directions", "greeting", "phoning", "posing",
    "purchases", "sitting", "sittingdown", "takingphoto", "waiting", "walkingdog",
    "walkingtogether",
)
H36M_TRAIN_SUBJECTS = (1, 6, 7, 8, 9, 11)
H36M_TEST_SUBJECT = 5
H36M_SUBACTIONS = (1, 2)
CMU_ACTIONS = (
    "basketball", "basketball_signal", "directing_traffic", "jumping", "running", "soccer",
    "walking", "washwindow",
)
CMU_TRAIN_TRIALS = (1, 2, 3, 4, 5)
CMU_TEST_TRIALS = (1,)

DATASETS = {"h36m": H36M_ACTIONS, "cmu": CMU_ACTIONS}


class MissingDataError(FileNotFoundError):
    """A data-set file the caller asked for is not under the data root."""


def default_data_root() -> Path | None:
    """``$MOTION_DATA`` if set, else ``../shared/data`` beside the repository, else None."""
    env = os.environ.get("MOTION_DATA")
    if env:
        return Path(env)
    candidate = Path(__file__).resolve().parents[2] / "shared" / "data"
    return candidate if candidate.is_dir() else None


def resolve_data_root(data_root: str | os.PathLike | None) -> Path:
    root = Path(data_root) if data_root is not None else default_data_root()
    if root is None or not root.is_dir():
        raise MissingDataError(
            f"no data root at {root}; pass --data DIR (the folder holding h3.6m/ and "
            "cmu_mocap/) or set MOTION_DATA"
        )
    return root


@dataclass(frozen=True)
class Take:
    """One file of a data set: H3.6M subject / action / subaction or CMU split / action / trial."""

    dataset: str
    action: str
    group: str  # "S5" style subject for H3.6M, "train"/"test" for CMU
    number: int  # subaction (H3.6M) or trial (CMU)

    @property
    def skeleton(self) -> Skeleton:
        return get_skeleton(self.dataset)

    def relative_stem(self) -> Path:
        if self.dataset == "h36m":
            return Path("h3.6m", "dataset", self.group, f"{self.action}_{self.number}")
        return Path("cmu_mocap", self.group, self.action, f"{self.action}_{self.number}")

    def path(self, data_root: Path) -> Path | None:
        stem = data_root / self.relative_stem()
        for suffix in (".txt.gz", ".txt"):
            candidate = stem.with_name(stem.name + suffix)
            if candidate.is_file():
                return candidate
        return None

    def __str__(self) -> str:
        return str(self.relative_stem())


def h36m_take(subject: int, action: str, subaction: int) -> Take:
    return Take("h36m", action, f"S{subject}", subaction)


def cmu_take(split: str, action: str, trial: int) -> Take:
    return Take("cmu", action, split, trial)


def expected_takes(dataset: str, split: str) -> list[Take]:
    """Every file the standard split names. ``split`` is "train" or "test"."""
    if dataset == "h36m":
        subjects = H36M_TRAIN_SUBJECTS if split == "train" else (H36M_TEST_SUBJECT,)
        return [
            h36m_take(s, a, sub) for s in subjects for a in H36M_ACTIONS for sub in H36M_SUBACTIONS
        ]
    if dataset == "cmu":
        trials = CMU_TRAIN_TRIALS if split == "train" else CMU_TEST_TRIALS
        return [cmu_take(split, a, t) for a in CMU_ACTIONS for t in trials]
    raise ValueError(f"unknown dataset {dataset!r}; use 'h36m' or 'cmu'")


def missing_files(data_root: Path, dataset: str, split: str) -> list[Take]:
    return [take for take in expected_takes(dataset, split) if take.path(data_root) is None]


def read_text_rows(path: str | os.PathLike) -> np.ndarray:
    """A comma-separated file (plain or gzip) -> (rows, columns) float64."""
    path = Path(path)
    opener = gzip.open if path.suffix == ".gz" else open
    with opener(path, "rb") as handle:
        raw = handle.read()
    first_line = raw.split(b"\n", 1)[0]
    width = first_line.count(b",") + 1
    values = np.array(raw.replace(b",", b" ").split(), dtype=np.float64)
    if values.size % width:
        raise ValueError(f"{path}: ragged rows (expected {width} values on every line)")
    return values.reshape(-1, width)


def load_take(take: Take, data_root: Path, full_rate: bool = False) -> np.ndarray:
    """A take's rows, (T, 99) or (T, 117), subsampled by 2 (:data:`ROW_RATE_HZ`) unless
    ``full_rate``."""
    path = take.path(data_root)
    if path is None:
        raise MissingDataError(f"{take} (.txt or .txt.gz) is not under {data_root}")
    frames = read_text_rows(path)
    if frames.shape[1] != take.skeleton.frame_width:
        raise ValueError(
            f"{path}: {frames.shape[1]} values a row, {take.dataset} needs "
            f"{take.skeleton.frame_width}"
        )
    return frames if full_rate else frames[::SUBSAMPLE]


def load_takes(
    takes: Iterable[Take], data_root: Path, full_rate: bool = False
) -> tuple[dict[Take, np.ndarray], list[Take]]:
    """Load what exists; return the loaded takes and the missing ones (by name)."""
    loaded, missing = {}, []
    for take in takes:
        if take.path(data_root) is None:
            missing.append(take)
        else:
            loaded[take] = load_take(take, data_root, full_rate)
    return loaded, missing


@dataclass(frozen=True)
class NormalizationStats:
    """Per-column mean and std of the training set; unused columns get std 1, mean 0."""

    mean: np.ndarray  # (W,)
    std: np.ndarray  # (W,)
    used_dims: np.ndarray  # columns with std >= 1e-4

    def normalize(self, frames: np.ndarray) -> np.ndarray:
        """(..., W) -> (..., len(used_dims)), the angle models' input."""
        return ((frames - self.mean) / self.std)[..., self.used_dims]

    def denormalize(self, values: np.ndarray, template: np.ndarray) -> np.ndarray:
        """(..., len(used_dims)) -> (..., W); unused columns come from ``template`` (..., W)."""
        out = np.array(np.broadcast_to(template, values.shape[:-1] + template.shape[-1:]))
        out[..., self.used_dims] = values * self.std[self.used_dims] + self.mean[self.used_dims]
        return out


def normalization_stats(
    sequences: Sequence[np.ndarray], threshold: float = 1e-4
) -> NormalizationStats:
    """Martinez et al.'s statistics over all training frames. [(T, W)] -> stats."""
    frames = np.concatenate(list(sequences), axis=0)
    mean, std = frames.mean(0), frames.std(0)
    used = np.flatnonzero(std >= threshold)
    mean = np.where(std >= threshold, mean, 0.0)
    std = np.where(std >= threshold, std, 1.0)
    return NormalizationStats(mean, std, used)


def training_stats(dataset: str, data_root: Path) -> tuple[NormalizationStats, list[Take]]:
    """Statistics of the standard training split: H3.6M at the files' full 50 Hz as
    Martinez et al. compute them, CMU on the subsampled rows as LearnTrajDep does. Returns the
    missing training files too."""
    loaded, missing = load_takes(
        expected_takes(dataset, "train"), data_root, full_rate=dataset == "h36m"
    )
    if not loaded:
        raise MissingDataError(f"no {dataset} training file under {data_root}")
    return normalization_stats(list(loaded.values())), missing


def window_starts(lengths: Sequence[int], window: int, stride: int = 1) -> np.ndarray:
    """Every (sequence, start) whose window of ``window`` frames fits. -> (N, 2) int."""
    pairs = [
        np.stack([np.full(len(starts), i), starts], 1)
        for i, n in enumerate(lengths)
        if len(starts := np.arange(0, n - window + 1, stride))
    ]
    return np.concatenate(pairs) if pairs else np.zeros((0, 2), dtype=int)


class WindowSampler:
    """Random training windows of fixed length from a list of sequences.

    Every start with a full window is a candidate (``stride`` apart); batches
    are drawn with a seeded generator so a run is reproducible and resumable
    (``state``/``load_state``).
    """

    def __init__(
        self, sequences: Sequence[np.ndarray], window: int, stride: int = 1, seed: int = 0
    ):
        self.sequences = [np.asarray(s, dtype=np.float32) for s in sequences]
        self.window = window
        self.starts = window_starts([len(s) for s in self.sequences], window, stride)
        if not len(self.starts):
            raise ValueError(f"no sequence is {window} frames long")
        self.rng = np.random.default_rng(seed)

    def __len__(self) -> int:
        return len(self.starts)

    def gather(self, picks: np.ndarray) -> np.ndarray:
        """Windows by index into :attr:`starts`. (B,) -> (B, window, W)."""
        offsets = np.arange(self.window)
        return np.stack([self.sequences[s][t + offsets] for s, t in self.starts[picks]])

    def sample(self, batch_size: int) -> np.ndarray:
        return self.gather(self.rng.integers(0, len(self.starts), batch_size))

    def state(self) -> dict:
        return self.rng.bit_generator.state

    def load_state(self, state: dict) -> None:
        self.rng.bit_generator.state = state


class MixedSampler:
    """Batches drawn from two window samplers in a fixed proportion: the first
    ``round(batch * (1 - fraction))`` windows from ``main``, the rest from ``extra``."""

    def __init__(self, main: WindowSampler, extra: WindowSampler, fraction: float):
        self.main, self.extra, self.fraction = main, extra, fraction

    def __len__(self) -> int:
        return len(self.main) + len(self.extra)

    def sample(self, batch_size: int) -> np.ndarray:
        from_extra = int(round(batch_size * self.fraction))
        return np.concatenate(
            [self.main.sample(batch_size - from_extra), self.extra.sample(from_extra)]
        )

    def state(self) -> dict:
        return {"main": self.main.state(), "extra": self.extra.state()}

    def load_state(self, state: dict) -> None:
        self.main.load_state(state["main"])
        self.extra.load_state(state["extra"])


def split_for_validation(
    sequence: np.ndarray, fraction: float = 0.1
) -> tuple[np.ndarray, np.ndarray]:
    """Hold out the last ``fraction`` of a training take for validation, so no
    validation window overlaps a training window. (T, W) -> (T1, W), (T2, W)."""
    cut = int(round(len(sequence) * (1.0 - fraction)))
    return sequence[:cut], sequence[cut:]
