"""Canonical motion: rows of one canonical skeleton at one real rate.

The one value the core call takes and gives: it carries its skeleton and its rows'
rate, so neither travels beside it, and it turns seconds into rows by one rule
(:func:`rows_for`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from motion_core.skeleton import Skeleton


def rows_for(seconds: float, rate_hz: float, at_least: int = 1) -> int:
    """The rows that ``seconds`` span at ``rate_hz``, rounded to the nearest, and at
    least ``at_least``: the core's one rule from time to rows."""
    return max(at_least, int(round(seconds * rate_hz)))


@dataclass(frozen=True)
class CanonicalMotion:
    """Canonical skeleton motion with the root trajectory kept apart.

    ``root_positions`` (T, 3): the root joint's position, mm, canonical frame (absolute).
    ``expmaps`` (T, J, 3): every joint's exponential map, the root's first.
    ``skeleton``: the canonical skeleton the rows are of; ``rate_hz``: rows a second.
    """

    root_positions: np.ndarray
    expmaps: np.ndarray
    skeleton: Skeleton
    rate_hz: float

    def __post_init__(self):
        if self.expmaps.shape[-2:] != (self.skeleton.num_joints, 3):
            raise ValueError(
                f"{self.skeleton.name} motion has {self.skeleton.num_joints} joints a row, "
                f"got expmaps of shape {self.expmaps.shape}"
            )
        if not self.rate_hz > 0:
            raise ValueError(f"a motion's rate must be positive, not {self.rate_hz!r}")

    @property
    def frames(self) -> np.ndarray:
        """Data-set rows, (T, 3 + 3J): root position, then the expmaps."""
        flat = self.expmaps.reshape(len(self.expmaps), -1)
        return np.concatenate([self.root_positions, flat], axis=-1)

    @classmethod
    def from_frames(cls, frames: np.ndarray, skeleton: Skeleton, rate_hz: float) -> CanonicalMotion:
        """Rows (T, 3 + 3J), root absolute -> motion of ``skeleton`` at ``rate_hz``."""
        frames = np.asarray(frames, dtype=np.float64)
        return cls(frames[:, :3].copy(), frames[:, 3:].reshape(len(frames), -1, 3).copy(),
                   skeleton, rate_hz)

    def with_frames(self, frames: np.ndarray) -> CanonicalMotion:
        """Other rows (T', 3 + 3J) of the same skeleton at the same rate."""
        return CanonicalMotion.from_frames(frames, self.skeleton, self.rate_hz)

    def rows_for(self, seconds: float, at_least: int = 1) -> int:
        """:func:`rows_for` at this motion's rate."""
        return rows_for(seconds, self.rate_hz, at_least)

    def __getitem__(self, rows: slice) -> CanonicalMotion:
        """The motion's rows ``rows`` (a slice), the same skeleton and rate."""
        if not isinstance(rows, slice):
            raise TypeError("index a motion with a slice of rows")
        return CanonicalMotion(self.root_positions[rows], self.expmaps[rows], self.skeleton,
                               self.rate_hz)

    def __len__(self) -> int:
        return len(self.expmaps)
