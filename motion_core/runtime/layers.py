"""numpy activations shared by the runtime models."""

from __future__ import annotations

import numpy as np


def leaky_relu(x: np.ndarray, slope: float = 0.2) -> np.ndarray:
    # max(x, slope * x) is x where x > 0 and slope * x elsewhere, for 0 <= slope <= 1.
    return np.maximum(x, slope * x)


ACTIVATIONS = {"leaky_relu": leaky_relu, "tanh": np.tanh}
