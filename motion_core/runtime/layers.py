"""numpy building blocks of the runtime models, float32, channels last."""

from __future__ import annotations

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view


def leaky_relu(x: np.ndarray, slope: float = 0.2) -> np.ndarray:
    return np.where(x > 0, x, slope * x)


ACTIVATIONS = {"leaky_relu": leaky_relu, "tanh": np.tanh}


def conv1d_weight_matrix(weight: np.ndarray) -> np.ndarray:
    """A torch Conv1d weight (C_out, C_in, K) -> the (C_in * K, C_out) matrix that
    :func:`conv1d_same` multiplies its unfolded input by."""
    return np.ascontiguousarray(weight.reshape(weight.shape[0], -1).T)


def conv1d_same(x: np.ndarray, matrix: np.ndarray, bias: np.ndarray, kernel: int) -> np.ndarray:
    """1D convolution along time with zero 'same' padding, as one matrix product.

    (B, T, C_in), (C_in * K, C_out), (C_out,) -> (B, T, C_out).
    """
    batch, frames, channels = x.shape
    pad = kernel // 2
    padded = np.pad(x, ((0, 0), (pad, pad), (0, 0)))
    windows = sliding_window_view(padded, kernel, axis=1)  # (B, T, C_in, K)
    out = windows.reshape(batch * frames, channels * kernel) @ matrix + bias
    return out.reshape(batch, frames, -1)
