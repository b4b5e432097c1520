"""Torch-free predictors behind one interface.

``predictor = load(name_or_path)``; ``future = predictor.predict(observed, horizon)``
with ``observed`` (..., T_obs, W) data-set rows at the predictor's ``rate_hz`` (W = 99
for H3.6M, 117 for CMU) and ``future`` (..., horizon, W). 3D models (``dgcn3d-*``) predict
joint positions instead: (..., horizon, J, 3) in mm, root zeroed.

Names: the baselines, and every weights file in ``motion_core/weights`` (the
shipped models) or in an extra folder given to :func:`available` / :func:`load`.
Only numpy is imported here, so Blender's Python can use it.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from motion_core.baselines import BASELINES
from motion_core.kinematics import forward_kinematics
from motion_core.runtime.cha import CHARuntime
from motion_core.runtime.dgcn import DGCNRuntime
from motion_core.runtime.weights import Weights, WeightsError, load_weights
from motion_core.skeleton import ROW_RATE_HZ, SKELETONS, get_skeleton

SHIPPED_WEIGHTS = Path(__file__).resolve().parents[1] / "weights"
_BASELINE_HISTORY = {"zero-velocity": 1, "constant-velocity": 2}
# CHA predicts recursively with its long-term feature computed once, for the
# thesis's 25 rows (1 s of H3.6M, 0.42 s of CMU) whatever horizon it trained on;
# past that, the long-term encoder is re-run on the latest rows.
CHA_CHAIN_FRAMES = 25


@dataclass(frozen=True)
class Predictor:
    """A predictor of future rows. Long horizons chain passes here, and only here:
    each pass sees the observed rows and everything predicted so far."""

    name: str
    min_history: int  # observed rows the predictor needs
    skeletons: tuple[str, ...]  # skeletons it runs on
    # One pass: (B, T, W) rows, n -> (B, n, W), n <= native_horizon (any n when None).
    _pass: Callable[[np.ndarray, int], np.ndarray]
    output: str = "expmap"  # or "positions" for 3D models
    native_horizon: int | None = None  # rows one pass predicts; longer horizons chain passes
    rate_hz: float | None = None  # real rows per second of its training data; None: any rate
    stats: tuple[np.ndarray, np.ndarray] | None = None  # training (mean, std) of each column

    @property
    def trained(self) -> bool:
        """Whether it learned from a data set (it has the data's statistics); the
        baselines did not."""
        return self.stats is not None

    def _checked(self, observed: np.ndarray, horizon: int) -> np.ndarray:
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
            seconds = f" ({self.min_history / self.rate_hz:.2f} s)" if self.rate_hz else ""
            raise ValueError(
                f"{self.name} needs {self.min_history} observed rows{seconds}, "
                f"got {observed.shape[-2]}"
            )
        if not np.all(np.isfinite(observed)):
            raise ValueError(f"{self.name}: observed frames contain NaN or infinite values")
        if horizon < 1:
            raise ValueError(f"{self.name}: horizon must be at least one frame, got {horizon}")
        return observed

    def passes(self, observed: np.ndarray, horizon: int):
        """Predict pass by pass, so a caller can report progress or stop between passes:
        yields the prediction so far after each pass, the last one ``horizon`` rows long.
        (..., T, W) -> yields (..., h, W)."""
        observed = self._checked(observed, horizon)
        lead = observed.shape[:-2]
        flat = observed.reshape((-1,) + observed.shape[-2:])
        for predicted in _chain(self._pass, flat, int(horizon), self.native_horizon):
            yield predicted.reshape(lead + predicted.shape[1:])

    def predict(self, observed: np.ndarray, horizon: int) -> np.ndarray:
        """``horizon`` rows after ``observed``. (..., T, W) -> (..., horizon, W)."""
        return deque(self.passes(observed, horizon), maxlen=1)[0]


def _chain(one_pass, observed: np.ndarray, horizon: int, native: int | None):
    """Run ``one_pass`` (B, T, D), n -> (B, n, D) until ``horizon`` frames are predicted,
    each pass on the observed frames plus those predicted so far (one pass of the whole
    horizon when ``native`` is None). Yields (B, h, D): views of one buffer whose rows
    are written once, so what was yielded stays as it was."""
    if native is None:
        yield one_pass(observed, horizon)
        return
    start = observed.shape[1]
    frames = np.empty((observed.shape[0], start + horizon) + observed.shape[2:],
                      np.result_type(observed, np.float64))
    frames[:, :start] = observed
    done = start
    while done < start + horizon:
        count = min(native, start + horizon - done)
        frames[:, done : done + count] = one_pass(frames[:, :done], count)[:, :count]
        done += count
        yield frames[:, start:done]


def _baseline(name: str) -> Predictor:
    return Predictor(name, _BASELINE_HISTORY[name], tuple(SKELETONS), BASELINES[name])


def _trained(weights: Weights, history: int, one_pass, native: int, **extra) -> Predictor:
    def finite_pass(rows: np.ndarray, count: int) -> np.ndarray:
        # Finite rows in, so a NaN out is the weights' doing (finite but extreme
        # parameters can overflow): name the file, not the take.
        predicted = one_pass(rows, count)
        if not np.all(np.isfinite(predicted)):
            raise WeightsError(
                weights.path or weights.name,
                "its model predicts NaN or infinite values from finite frames: its "
                "parameters are unusable (retrain it, or export the checkpoint again)",
            )
        return predicted

    stats = tuple(a.view() for a in (weights.mean, weights.std))
    for column_stats in stats:  # a loaded predictor is shared between callers
        column_stats.flags.writeable = False
    return Predictor(
        weights.name, history, (weights.skeleton,), finite_pass, native_horizon=native,
        rate_hz=ROW_RATE_HZ[weights.skeleton], stats=stats, **extra,
    )


def _cha_predictor(weights: Weights) -> Predictor:
    model = CHARuntime(weights.config, weights.params)
    mean, std, used = weights.mean, weights.std, weights.used_dims
    history, native = model.observed_frames, CHA_CHAIN_FRAMES

    def one_pass(rows: np.ndarray, count: int) -> np.ndarray:
        normalized = ((rows[:, -history:] - mean) / std)[..., used]
        predicted = model(normalized, native).astype(np.float64)
        out = np.repeat(rows[:, -1:], native, axis=1)  # unused columns keep their last value
        out[..., used] = predicted * std[used] + mean[used]
        return out

    return _trained(weights, history, one_pass, native)


def _dgcn_predictor(weights: Weights) -> Predictor:
    model = DGCNRuntime(weights.config, weights.params)
    skeleton = get_skeleton(weights.skeleton)
    history, native = model.input_frames, model.output_frames

    def dgcn_pass(values: np.ndarray, count: int) -> np.ndarray:
        return model(values[:, -history:])[:, history:].astype(np.float64)

    if weights.space == "3d":
        joints = skeleton.joints_3d

        def predict_positions(observed: np.ndarray, horizon: int) -> np.ndarray:
            positions = forward_kinematics(observed, skeleton, zero_root=True)  # (B, T, J, 3)
            flat = positions[:, :, joints].reshape(positions.shape[:2] + (-1,))
            future = deque(_chain(dgcn_pass, flat, horizon, native), maxlen=1)[0]
            out = np.repeat(positions[:, -1:], horizon, axis=1)  # static joints stay put
            out[:, :, joints] = future.reshape(future.shape[:2] + (len(joints), 3))
            for joint, source in skeleton.duplicate_of.items():
                out[:, :, joint] = out[:, :, source]
            return out

        return _trained(weights, history, predict_positions, None, output="positions")
    nodes = skeleton.joint_dims

    def one_pass(rows: np.ndarray, count: int) -> np.ndarray:
        out = np.repeat(rows[:, -1:], native, axis=1)  # root and unused columns keep their value
        out[..., nodes] = dgcn_pass(rows[:, -history:][..., nodes], count)  # cut, then pick
        return out

    return _trained(weights, history, one_pass, native)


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


# Loaded predictors by resolved path, with the file's identity when it was read, so
# the add-on's every call does not read and check the same weights again.
_LOADED: dict[Path, tuple[tuple[int, ...], Predictor]] = {}


def _load_file(path: Path) -> Predictor:
    """The predictor of a weights file, read again only when the file changed (its
    size, modification or status-change time, or inode)."""
    try:
        resolved, stat = path.resolve(), path.stat()
    except OSError:
        return from_weights(load_weights(path))  # let the loader name the problem
    identity = (stat.st_size, stat.st_mtime_ns, stat.st_ctime_ns, stat.st_ino)
    cached = _LOADED.get(resolved)
    if cached is None or cached[0] != identity:
        _LOADED[resolved] = cached = (identity, from_weights(load_weights(path)))
    return cached[1]


def load(name_or_path: str | Path, extra_folders: Sequence[str | Path] = ()) -> Predictor:
    """A predictor by name (see :func:`available`) or from a weights file's path; a
    file loaded before and unchanged since gives the same predictor again.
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
    return _load_file(path)


__all__ = ["Predictor", "WeightsError", "available", "from_weights", "load"]
