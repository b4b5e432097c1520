"""The standard test windows and metrics, and result tables.

* H3.6M (Martinez et al. 2017): subject S5, both subactions. Per action a fresh
  ``np.random.RandomState(1234567890)`` draws, alternately for subaction 1 and
  2, ``randint(16, T - 150)`` (T the 25 Hz length); each draw plus 50 is the
  first predicted frame and the 50 frames before it are observed. 4 draws per
  subaction give the standard 8 windows; 128 give the 256-window variant.
* CMU (Li et al. 2018, as LearnTrajDep reads it): ``test/<action>/<action>_1``,
  the same fresh generator draws ``randint(0, T - 75)`` for the first observed
  frame, 8 (or 256) times.
* Euler error: every joint's exponential map -> Martinez's ``rotmat2euler``;
  columns 0..5 (global translation and rotation) zeroed; the columns whose
  ground-truth std over the predicted window exceeds 1e-4 kept; the per-frame
  L2 over them, averaged over the windows.
* MPJPE (LearnTrajDep): root zeroed, forward kinematics to every joint,
  duplicated joints copied from the joint they sit on, mean L2 (mm) over all
  joints, averaged over the windows.

A window that needs a file the data root lacks makes its action *not
evaluable*; the reason names the files. Nothing is substituted.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from motion_core import datasets
from motion_core.kinematics import forward_kinematics
from motion_core.rotations import expmap_to_rotmat, rotmat_to_euler_martinez
from motion_core.skeleton import Skeleton, get_skeleton

SEED = 1234567890
OBSERVED = 50
PREDICTED = 25
FRAME_MS = 1000 // datasets.MODEL_FPS  # 40 ms a frame at 25 Hz
HORIZONS_MS = (80, 160, 320, 400, 560, 720, 840, 1000)
WINDOW_COUNTS = (8, 256)


@dataclass
class ProtocolWindows:
    """The observed and future frames of one action's test windows (N, T, W)."""

    action: str
    observed: np.ndarray
    future: np.ndarray
    sources: list[str] = field(default_factory=list)  # take and first predicted frame


def h36m_window_starts(lengths: tuple[int, int], windows: int) -> list[tuple[int, int]]:
    """(subaction index 0/1, first predicted frame) for the S5 windows of one action."""
    rng = np.random.RandomState(SEED)
    starts = []
    for _ in range(windows // 2):
        for sub in (0, 1):
            starts.append((sub, rng.randint(16, lengths[sub] - 150) + OBSERVED))
    return starts


def cmu_window_starts(length: int, windows: int) -> list[int]:
    """First predicted frame of each CMU test window."""
    rng = np.random.RandomState(SEED)
    return [rng.randint(0, length - OBSERVED - PREDICTED) + OBSERVED for _ in range(windows)]


def standard_windows(
    dataset: str, action: str, data_root: Path, windows: int = 8,
    observed: int = OBSERVED, predicted: int = PREDICTED,
) -> ProtocolWindows:
    """The standard windows of one action. Raises MissingDataError naming the files."""
    if windows not in WINDOW_COUNTS:
        raise ValueError(f"the protocols define {WINDOW_COUNTS} windows, not {windows}")
    if not 0 < observed <= OBSERVED or not 0 < predicted <= PREDICTED:
        raise ValueError(f"windows hold at most {OBSERVED} observed and {PREDICTED} future frames")
    if dataset == "h36m":
        takes = [datasets.h36m_take(datasets.H36M_TEST_SUBJECT, action, s) for s in (1, 2)]
    elif dataset == "cmu":
        takes = [datasets.cmu_take("test", action, datasets.CMU_TEST_TRIALS[0])]
    else:
        raise ValueError(f"unknown dataset {dataset!r}")
    absent = [str(t) for t in takes if t.path(data_root) is None]
    if absent:
        raise datasets.MissingDataError("missing " + ", ".join(absent))
    sequences = [datasets.load_take(t, data_root) for t in takes]
    if dataset == "h36m":
        starts = h36m_window_starts((len(sequences[0]), len(sequences[1])), windows)
    else:
        starts = [(0, s) for s in cmu_window_starts(len(sequences[0]), windows)]
    obs = np.stack([sequences[s][t - observed : t] for s, t in starts])
    fut = np.stack([sequences[s][t : t + predicted] for s, t in starts])
    sources = [f"{takes[s]}@{t}" for s, t in starts]
    return ProtocolWindows(action, obs, fut, sources)


def euler_error(predicted: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Martinez et al.'s Euler-angle error. (N, T, W) x2 -> (T,), mean over windows."""

    def to_euler(frames: np.ndarray) -> np.ndarray:
        expmaps = frames[..., 3:].reshape(frames.shape[:-1] + (-1, 3))
        euler = rotmat_to_euler_martinez(expmap_to_rotmat(expmaps))
        out = np.concatenate([frames[..., :3], euler.reshape(frames.shape[:-1] + (-1,))], -1)
        out[..., :6] = 0.0
        return out

    pred_euler, true_euler = to_euler(predicted), to_euler(truth)
    keep = np.std(true_euler, axis=1, keepdims=True) > 1e-4  # (N, 1, W), per window
    squared = np.where(keep, (pred_euler - true_euler) ** 2, 0.0)
    return np.sqrt(squared.sum(-1)).mean(0)


def copy_duplicate_joints(positions: np.ndarray, skeleton: Skeleton) -> np.ndarray:
    """Set every duplicated joint to the joint it sits on. (..., J, 3) -> (..., J, 3)."""
    out = positions.copy()
    for joint, source in skeleton.duplicate_of.items():
        out[..., joint, :] = out[..., source, :]
    return out


def mpjpe_positions(predicted: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Mean per-joint position error. (N, T, J, 3) x2 -> (T,), mean over windows and joints."""
    return np.linalg.norm(predicted - truth, axis=-1).mean(-1).mean(0)


def mpjpe(predicted: np.ndarray, truth: np.ndarray, skeleton: Skeleton) -> np.ndarray:
    """MPJPE (mm) of predicted data-set rows. (N, T, W) x2 -> (T,)."""
    pred = copy_duplicate_joints(forward_kinematics(predicted, skeleton, zero_root=True), skeleton)
    true = forward_kinematics(truth, skeleton, zero_root=True)
    return mpjpe_positions(pred, true)


METRICS: dict[str, Callable] = {
    "euler": lambda p, t, skeleton: euler_error(p, t),
    "mpjpe": mpjpe,
}


def horizon_columns(num_frames: int) -> dict[str, int]:
    """Reported horizons that fit a window: ms label -> 0-based frame."""
    return {str(ms): ms // FRAME_MS - 1 for ms in HORIZONS_MS if ms // FRAME_MS <= num_frames}


def evaluate(
    predict: Callable[[np.ndarray, int], np.ndarray], dataset: str, metric: str,
    data_root: Path, windows: int = 8, actions: Sequence[str] | None = None,
    model_name: str = "model", progress: Callable | None = None,
) -> dict:
    """Run a predictor over the protocol; the result in the shape the CLI writes.

    ``predict(observed (N, 50, W), horizon) -> (N, horizon, W)`` data-set rows, or
    (N, horizon, J, 3) joint positions (mm, root zeroed) for a 3D model.
    """
    if metric not in METRICS:
        raise ValueError(f"unknown metric {metric!r}; use one of {sorted(METRICS)}")
    skeleton = get_skeleton(dataset)
    actions = list(actions or datasets.DATASETS[dataset])
    columns = horizon_columns(PREDICTED)
    result = {
        "dataset": dataset, "model": model_name, "metric": metric, "windows": windows,
        "horizons_ms": [int(ms) for ms in columns], "actions": {}, "average": {},
        "not_evaluated": {},
    }
    iterator = progress(actions) if progress else actions
    for action in iterator:
        try:
            action_windows = standard_windows(dataset, action, data_root, windows)
        except datasets.MissingDataError as error:
            result["not_evaluated"][action] = (
                f"{error} (no {_test_set(dataset)} trial to draw from)"
            )
            continue
        prediction = predict(action_windows.observed, PREDICTED)
        if prediction.ndim == 4:  # a 3D model's joint positions (N, T, J, 3)
            if metric != "mpjpe":
                raise ValueError("a 3D model predicts joint positions: score it with mpjpe")
            truth = forward_kinematics(action_windows.future, skeleton, zero_root=True)
            errors = mpjpe_positions(prediction, truth)
        else:
            errors = METRICS[metric](prediction, action_windows.future, skeleton)
        result["actions"][action] = {ms: float(errors[f]) for ms, f in columns.items()}
    if result["actions"]:
        result["average"] = {
            ms: float(np.mean([row[ms] for row in result["actions"].values()])) for ms in columns
        }
    return result


def _test_set(dataset: str) -> str:
    return "complete S5" if dataset == "h36m" else "CMU test"


def markdown_table(result: dict, decimals: int | None = None) -> str:
    """A result dict -> a markdown table, one row per action plus the average."""
    decimals = decimals if decimals is not None else (1 if result["metric"] == "mpjpe" else 2)
    horizons = [str(h) for h in result["horizons_ms"]]
    unit = "mm" if result["metric"] == "mpjpe" else "rad"
    lines = [
        f"{result['dataset']} · {result['model']} · {result['metric']} ({unit}) · "
        f"{result['windows']} windows",
        "",
        "| action | " + " | ".join(f"{h} ms" for h in horizons) + " |",
        "|---|" + "---|" * len(horizons),
    ]
    rows = list(result["actions"].items())
    if result["average"]:
        rows.append(("**average**", result["average"]))
    for action, values in rows:
        lines.append(
            f"| {action} | " + " | ".join(f"{values[h]:.{decimals}f}" for h in horizons) + " |"
        )
    for action, reason in result["not_evaluated"].items():
        lines.append(f"\nnot evaluated: {action}: {reason}")
    return "\n".join(lines)


def write_json(result: dict, path: str | Path) -> None:
    Path(path).write_text(json.dumps(result, indent=2) + "\n")
