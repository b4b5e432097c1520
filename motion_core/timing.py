"""Model time on a scene's frames: the one place that converts between the two.

A predictor works on rows at its data set's real rate (``datasets.ROW_RATE_HZ``:
H3.6M 25 Hz, CMU 60 Hz); a Blender scene plays whole frames at ``fps``. A
:class:`ModelClock` pairs the two for one continuation: which (fractional) scene
frames the history's rows are read at, which instants the predicted rows stand
for, and which whole scene frames get keys. Row 0 is always the cut itself.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

_EPS = 1e-6  # frames: instants this close to a whole frame count as on it


@dataclass(frozen=True)
class ModelClock:
    rate_hz: float  # model rows per second
    scene_fps: float  # scene frames per second

    def __post_init__(self):
        for name in ("rate_hz", "scene_fps"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive number, not {value!r}")

    @property
    def frames_per_row(self) -> float:
        return self.scene_fps / self.rate_hz

    def rows_in(self, seconds: float) -> int:
        """Whole rows that fit in ``seconds`` (at least one for any positive time)."""
        return max(1, int(math.floor(seconds * self.rate_hz + 1e-9)))

    def seconds(self, rows: float) -> float:
        return rows / self.rate_hz

    def rows_between(self, first_frame: float, cut_frame: float) -> int:
        """Rows, the cut's included, that lie inside [first_frame, cut_frame]."""
        return int(math.floor((cut_frame - first_frame) / self.frames_per_row + 1e-9)) + 1

    def history_instants(self, cut_frame: float, count: int) -> np.ndarray:
        """Scene frames of the ``count`` rows that end at the cut. -> (count,)"""
        return cut_frame - (count - 1 - np.arange(count)) * self.frames_per_row

    def row_instants(self, cut_frame: float, count: int) -> np.ndarray:
        """Scene frames of the ``count`` rows after the cut (row 1 to ``count``). -> (count,)"""
        return cut_frame + np.arange(1, count + 1) * self.frames_per_row

    def key_frames(self, cut_frame: float, count: int) -> np.ndarray:
        """Whole scene frames from the cut to the last of ``count`` rows after it. -> (F,)"""
        last = cut_frame + count * self.frames_per_row
        return np.arange(math.ceil(cut_frame - _EPS), math.floor(last + _EPS) + 1, dtype=float)

    def rows_at(self, cut_frame: float, frames: np.ndarray) -> np.ndarray:
        """Fractional row positions (0 = the cut) of scene ``frames``. (F,) -> (F,)"""
        return (np.asarray(frames, dtype=np.float64) - cut_frame) / self.frames_per_row
