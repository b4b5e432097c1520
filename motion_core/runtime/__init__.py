"""Torch-free predictors behind one interface.

``predictor = load(name_or_path)``; ``future = predictor.predict(observed, horizon)``
with ``observed`` (..., T_obs, W) data-set rows at 25 Hz (W = 99 for H3.6M, 117
for CMU) and ``future`` (..., horizon, W). 3D models (``dgcn3d-*``) predict
joint positions instead: (..., horizon, J, 3) in mm, root zeroed.

Names: the baselines, and every weights file in ``motion_core/weights`` (the
shipped models) or in an extra folder given to :func:`available` / :func:`load`.
Only numpy is imported here, so Blender's Python can use it.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from motion_core.baselines import BASELINES
from motion_core.kinematics import forward_kinematics
from motion_core.runtime.cha import CHARuntime
from motion_core.runtime.dgcn import DGCNRuntime
from motion_core.runtime.weights import Weights, WeightsError, load_weights
from motion_core.skeleton import SKELETONS, get_skeleton

SHIPPED_WEIGHTS = Path(__file__).resolve().parents[1] / "weights"
_BASELINE_HISTORY = {"zero-velocity": 1, "constant-velocity": 2}
# CHA predicts recursively with its long-term feature computed once, for the
# thesis's second (25 frames) whatever horizon it trained on; past that, the
# long-term encoder is re-run on the latest frames.
CHA_CHAIN_FRAMES = 25


@dataclass(frozen=True)
class Predictor:
    name: str
    min_history: int  # observed 25 Hz frames the predictor needs
    skeletons: tuple[str, ...]  # skeletons it runs on
    _predict: Callable[[np.ndarray, int], np.ndarray]
    output: str = "expmap"  # or "positions" for 3D models
    native_horizon: int | None = None  # frames one pass predicts; longer horizons chain passes

    def predict(self, observed: np.ndarray, horizon: int) -> np.ndarray:
        observed = np.asarray(observed)
        if observed.ndim < 2:
            raise ValueError(
                f"{self.name}: observed frames must be (..., T, W), got {observed.shape}"
            )
        widths = {SKELETONS[s].frame_width: s for s in self.skeletons}
        if observed.shape[-1] not in widths:
            raise ValueError(
                f"{self.name} runs on the {'/'.join(self.skeletons)} skeleton "
                f"({'/'.join(map(str, widths))} values a frame), got {observed.shape[-1]}"
            )
        if observed.shape[-2] < self.min_history:
            raise ValueError(
                f"{self.name} needs {self.min_history} observed frames at 25 Hz "
                f"({self.min_history / 25:.1f} s), got {observed.shape[-2]}"
            )
        if not np.all(np.isfinite(observed)):
            raise ValueError(f"{self.name}: observed frames contain NaN or infinite values")
        if horizon < 1:
            raise ValueError(f"{self.name}: horizon must be at least one frame, got {horizon}")
        return self._predict(observed, int(horizon))


def _baseline(name: str) -> Predictor:
    return Predictor(name, _BASELINE_HISTORY[name], tuple(SKELETONS), BASELINES[name])


def _batched(
    fn: Callable[[np.ndarray, int], np.ndarray],
) -> Callable[[np.ndarray, int], np.ndarray]:
    """Run ``fn`` on (B, T, W) with any leading shape flattened into B."""

    def run(observed: np.ndarray, horizon: int) -> np.ndarray:
        lead = observed.shape[:-2]
        out = fn(observed.reshape((-1,) + observed.shape[-2:]), horizon)
        return out.reshape(lead + out.shape[1:])

    return run


def _chained(step: Callable[[np.ndarray], np.ndarray], history: int, native: int):
    """Predict ``native`` frames at a time from the last ``history`` rows, appending
    each pass's frames to the history for the next pass. (B, T, W) -> (B, H, W)."""

    def run(observed: np.ndarray, horizon: int) -> np.ndarray:
        frames = observed
        while frames.shape[1] < observed.shape[1] + horizon:
            frames = np.concatenate([frames, step(frames[:, -history:])], 1)
        return frames[:, observed.shape[1] : observed.shape[1] + horizon]

    return run


def _cha_predictor(weights: Weights) -> Predictor:
    model = CHARuntime(weights.config, weights.params)
    mean, std, used = weights.mean, weights.std, weights.used_dims
    history, native = model.observed_frames, CHA_CHAIN_FRAMES

    def step(rows: np.ndarray) -> np.ndarray:
        normalized = ((rows - mean) / std)[..., used]
        predicted = model(normalized, native).astype(np.float64)
        out = np.repeat(rows[:, -1:], native, axis=1)  # unused columns keep their last value
        out[..., used] = predicted * std[used] + mean[used]
        return out

    return Predictor(
        weights.name, history, (weights.skeleton,), _batched(_chained(step, history, native)),
        native_horizon=native,
    )  # fmt: skip


def _dgcn_predictor(weights: Weights) -> Predictor:
    model = DGCNRuntime(weights.config, weights.params)
    skeleton = get_skeleton(weights.skeleton)
    history, native = model.input_frames, model.output_frames
    if weights.space == "3d":
        joints = skeleton.joints_3d

        def predict_positions(observed: np.ndarray, horizon: int) -> np.ndarray:
            positions = forward_kinematics(observed, skeleton, zero_root=True)  # (B, T, J, 3)
            flat = positions[:, :, joints].reshape(positions.shape[:2] + (-1,))

            def step(rows: np.ndarray) -> np.ndarray:
                return model(rows)[:, history:].astype(np.float64)

            future = _chained(step, history, native)(flat, horizon)
            out = np.repeat(positions[:, -1:], horizon, axis=1)  # static joints stay put
            out[:, :, joints] = future.reshape(future.shape[:2] + (len(joints), 3))
            for joint, source in skeleton.duplicate_of.items():
                out[:, :, joint] = out[:, :, source]
            return out

        return Predictor(
            weights.name, history, (weights.skeleton,), _batched(predict_positions),
            output="positions", native_horizon=native,
        )  # fmt: skip
    nodes = skeleton.joint_dims

    def step(rows: np.ndarray) -> np.ndarray:
        out = np.repeat(rows[:, -1:], native, axis=1)  # root and unused columns keep their value
        out[..., nodes] = model(rows[..., nodes])[:, history:]
        return out

    return Predictor(
        weights.name, history, (weights.skeleton,), _batched(_chained(step, history, native)),
        native_horizon=native,
    )  # fmt: skip


_BUILDERS = {"cha": _cha_predictor, "dgcn": _dgcn_predictor}


def _weights_files(extra_folders: Sequence[str | Path] = ()) -> dict[str, Path]:
    files = {}
    for folder in [SHIPPED_WEIGHTS, *map(Path, extra_folders)]:
        if folder.is_dir():
            for path in sorted(folder.glob("*.npz")):
                files.setdefault(path.stem, path)
    return files


def available(extra_folders: Sequence[str | Path] = ()) -> list[str]:
    """Names :func:`load` accepts: the baselines and the weights files found."""
    return list(BASELINES) + list(_weights_files(extra_folders))


def from_weights(weights: Weights) -> Predictor:
    return _BUILDERS[weights.model](weights)


def load(name_or_path: str | Path, extra_folders: Sequence[str | Path] = ()) -> Predictor:
    """A predictor by name (see :func:`available`) or from a weights file's path.
    Raises KeyError for an unknown name and WeightsError for an unusable file."""
    if str(name_or_path) in BASELINES:
        return _baseline(str(name_or_path))
    path = Path(name_or_path)
    if path.suffix != ".npz":
        files = _weights_files(extra_folders)
        if str(name_or_path) not in files:
            raise KeyError(
                f"no predictor named {str(name_or_path)!r}; available: "
                f"{', '.join(available(extra_folders))} (or pass a .npz weights file)"
            )
        path = files[str(name_or_path)]
    return from_weights(load_weights(path))


__all__ = ["Predictor", "WeightsError", "available", "from_weights", "load"]
