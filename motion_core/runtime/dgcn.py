"""DGCN inference in numpy, replaying :mod:`motion_core.models.dgcn` from exported weights.

BatchNorm (eval mode) is folded at load into one multiply-add per layer:
``y = (A @ x @ W) * scale + shift`` with ``scale = gamma / sqrt(var + eps)`` and
``shift = (b - mean) * scale + beta``, both (nodes, features).
"""

from __future__ import annotations

import numpy as np

from motion_core.runtime.layers import ACTIVATIONS

BATCHNORM_EPS = 1e-5  # torch.nn.BatchNorm1d's default


def dct_basis(length: int) -> np.ndarray:
    """Orthonormal DCT-II basis, rows are frequencies: ``coefficients = D @ x``,
    ``x = D.T @ coefficients`` (the torch model uses it too). -> (length, length)."""
    k = np.arange(length)[:, None]
    i = np.arange(length)[None, :]
    basis = np.cos(np.pi * (i + 0.5) * k / length) * np.sqrt(2.0 / length)
    basis[0] /= np.sqrt(2.0)
    return basis


def _folded_layer(params: dict[str, np.ndarray], prefix: str, nodes: int):
    weight, adjacency = params[f"{prefix}.conv.weight"], params[f"{prefix}.conv.adjacency"]
    bias = params[f"{prefix}.conv.bias"]
    features = weight.shape[1]
    gamma = params[f"{prefix}.norm.weight"].reshape(nodes, features)
    beta = params[f"{prefix}.norm.bias"].reshape(nodes, features)
    mean = params[f"{prefix}.norm.running_mean"].reshape(nodes, features)
    var = params[f"{prefix}.norm.running_var"].reshape(nodes, features)
    scale = (gamma / np.sqrt(var + BATCHNORM_EPS)).astype(np.float32)
    shift = ((bias - mean) * scale + beta).astype(np.float32)
    return weight, adjacency, scale, shift


class DGCNRuntime:
    """``model(observed)``: (B, input_frames, nodes) -> (B, input_frames + output_frames, nodes)."""

    def __init__(self, config: dict, params: dict[str, np.ndarray]):
        self.nodes = config["nodes"]
        self.input_frames = config["input_frames"]
        self.output_frames = config["output_frames"]
        self.dense = config["dense"]
        self.activation = ACTIVATIONS[config["activation"]]
        basis = dct_basis(self.input_frames + self.output_frames)[: config["dct_coefficients"]]
        self.basis = basis.astype(np.float32)
        self.first = _folded_layer(params, "first", self.nodes)
        self.blocks = [
            (_folded_layer(params, f"blocks.{i}.first", self.nodes),
             _folded_layer(params, f"blocks.{i}.second", self.nodes))
            for i in range(config["blocks"])
        ]
        self.last = (params["last.weight"], params["last.adjacency"], params["last.bias"])

    def _layer(self, x: np.ndarray, layer) -> np.ndarray:
        weight, adjacency, scale, shift = layer
        return self.activation((adjacency @ (x @ weight)) * scale + shift)

    def coefficients(self, coefficients: np.ndarray) -> np.ndarray:
        """(B, nodes, K) -> (B, nodes, K), the input plus the predicted residual."""
        features = [self._layer(coefficients, self.first)]
        for first, second in self.blocks:
            x = np.concatenate(features, -1) if self.dense else features[-1]
            y = self._layer(self._layer(x, first), second)
            features = [*features, y] if self.dense else [y + x]
        weight, adjacency, bias = self.last
        return coefficients + adjacency @ (np.concatenate(features, -1) @ weight) + bias

    def __call__(self, observed: np.ndarray) -> np.ndarray:
        observed = observed.astype(np.float32, copy=False)
        last = np.repeat(observed[:, -1:], self.output_frames, axis=1)
        padded = np.concatenate([observed, last], 1)  # (B, L, N)
        coefficients = np.swapaxes(self.basis @ padded, 1, 2)  # (B, N, K)
        return self.basis.T @ np.swapaxes(self.coefficients(coefficients), 1, 2)
