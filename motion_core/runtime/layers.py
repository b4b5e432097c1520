"""numpy activations shared by the runtime models."""

from __future__ import annotations

import numpy as np


def leaky_relu(x: np.ndarray, slope: float = 0.2) -> np.ndarray:
    return np.where(x > 0, x, slope * x)


ACTIVATIONS = {"leaky_relu": leaky_relu, "tanh": np.tanh}
