"""Torch-free predictors behind one interface.

``predictor = load(name_or_path)``; ``future = predictor.predict(observed, horizon)``
with ``observed`` (..., T_obs, W) data-set rows at 25 Hz and ``future``
(..., horizon, W). Only numpy is imported here, so Blender's Python can use it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from motion_core.baselines import BASELINES


@dataclass(frozen=True)
class Predictor:
    name: str
    min_history: int  # observed 25 Hz frames the predictor needs
    skeletons: tuple[str, ...]  # skeletons it runs on
    _predict: Callable[[np.ndarray, int], np.ndarray]

    def predict(self, observed: np.ndarray, horizon: int) -> np.ndarray:
        observed = np.asarray(observed)
        if observed.ndim < 2:
            raise ValueError(
                f"{self.name}: observed frames must be (..., T, W), got {observed.shape}"
            )
        if observed.shape[-2] < self.min_history:
            raise ValueError(
                f"{self.name} needs {self.min_history} observed frames at 25 Hz, "
                f"got {observed.shape[-2]}"
            )
        if not np.all(np.isfinite(observed)):
            raise ValueError(f"{self.name}: observed frames contain NaN or infinite values")
        if horizon < 1:
            raise ValueError(f"{self.name}: horizon must be at least one frame, got {horizon}")
        return self._predict(observed, int(horizon))


_BASELINE_HISTORY = {"zero-velocity": 1, "constant-velocity": 2}


def available() -> list[str]:
    """Names :func:`load` accepts without a path."""
    return list(BASELINES)


def load(name_or_path: str) -> Predictor:
    if name_or_path in BASELINES:
        return Predictor(
            name_or_path, _BASELINE_HISTORY[name_or_path], ("h36m", "cmu"), BASELINES[name_or_path]
        )
    raise KeyError(f"no predictor named {name_or_path!r}; available: {', '.join(available())}")
