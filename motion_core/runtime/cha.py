"""CHA inference in numpy, replaying :mod:`motion_core.models.cha` from exported weights.

Layout is channels last, (B, T, C); the torch model's (B, C, T) tensors and its
channel-major flatten before the encoder's FC are converted once at load.
"""

from __future__ import annotations

import numpy as np

from motion_core.runtime.layers import conv1d_same, conv1d_weight_matrix, leaky_relu
from motion_core.skeleton import HALVES, get_skeleton


class _Encoder:
    """One convolutional hierarchical module. (B, T, D) -> (B, feature)."""

    def __init__(
        self, params: dict[str, np.ndarray], prefix: str, skeleton, frames: int, kernel: int
    ):
        self.frames, self.kernel = frames, kernel
        self.link_columns = skeleton.link_used_positions()
        parts = list(skeleton.part_links)
        self.part_links = [list(skeleton.part_links[p]) for p in parts]
        self.half_parts = [[parts.index(p) for p in HALVES[h]] for h in HALVES]

        def node(level: str, i: int):
            w = params[f"{prefix}.{level}.{i}.conv.weight"]
            return conv1d_weight_matrix(w), params[f"{prefix}.{level}.{i}.conv.bias"]

        self.h1 = [node("h1", i) for i in range(len(self.link_columns))]
        self.h2 = [node("h2", i) for i in range(len(self.part_links))]
        self.h3 = [node("h3", i) for i in range(len(self.half_parts))]
        fc = params[f"{prefix}.fc.weight"]  # (F, C * T), channel-major
        channels = fc.shape[1] // frames
        self.fc = np.ascontiguousarray(
            fc.reshape(fc.shape[0], channels, frames)
            .transpose(2, 1, 0)
            .reshape(frames * channels, -1)
        )
        self.fc_bias = params[f"{prefix}.fc.bias"]

    def _conv(self, x: np.ndarray, node) -> np.ndarray:
        return leaky_relu(conv1d_same(x, node[0], node[1], self.kernel))

    def __call__(self, x: np.ndarray) -> np.ndarray:
        h1 = [
            self._conv(x[..., cols], n) for cols, n in zip(self.link_columns, self.h1, strict=True)
        ]
        h2 = [
            self._conv(np.concatenate([h1[i] for i in links], -1), n)
            for links, n in zip(self.part_links, self.h2, strict=True)
        ]
        h3 = [
            self._conv(np.concatenate([h2[i] for i in parts], -1), n)
            for parts, n in zip(self.half_parts, self.h3, strict=True)
        ]
        flat = np.concatenate(h3, -1).reshape(x.shape[0], -1)  # time-major (t * C + c)
        return flat @ self.fc + self.fc_bias


class CHARuntime:
    """``model(observed, horizon)``: (B, observed_frames, D) normalised -> (B, horizon, D)."""

    def __init__(self, config: dict, params: dict[str, np.ndarray]):
        skeleton = get_skeleton(config["skeleton"])
        self.observed_frames = config["observed_frames"]
        self.short_window = config["short_window"]
        kernel = config["kernel"]
        self.long = _Encoder(params, "long_encoder", skeleton, self.observed_frames, kernel)
        self.short = _Encoder(params, "short_encoder", skeleton, self.short_window, kernel)
        self.hidden = (params["decoder.0.weight"].T.copy(), params["decoder.0.bias"])
        self.out = (params["decoder.2.weight"].T.copy(), params["decoder.2.bias"])

    def __call__(self, observed: np.ndarray, horizon: int) -> np.ndarray:
        observed = observed.astype(np.float32, copy=False)
        long_feature = self.long(observed)
        window = observed[:, -self.short_window :]
        predicted = np.empty((observed.shape[0], horizon, observed.shape[2]), np.float32)
        for k in range(horizon):  # recursive by definition: each frame feeds the next window
            feature = np.concatenate([long_feature, self.short(window)], -1)
            hidden = leaky_relu(feature @ self.hidden[0] + self.hidden[1])
            frame = window[:, -1] + hidden @ self.out[0] + self.out[1]
            predicted[:, k] = frame
            window = np.concatenate([window[:, 1:], frame[:, None]], 1)
        return predicted
