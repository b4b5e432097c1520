"""CHA inference in numpy, replaying :mod:`motion_core.models.cha` from exported weights.

The nodes of one hierarchy level run together: their inputs are stacked
(nodes, B, T, C) with channels zero-padded to the level's widest node, the
time axis is unfolded once (K shifted copies side by side), and one batched
matrix product per level does every node's Conv1d. The padded weight rows are
zero, so the result is each node's own convolution. Converting the torch
layout (C_out, C_in, K) and the encoder FC's channel-major flatten happens once,
at load.
"""

from __future__ import annotations

import numpy as np

from motion_core.runtime.layers import leaky_relu
from motion_core.skeleton import HALVES, get_skeleton


def _padded_index(groups: list[list[int]], pad: int) -> np.ndarray:
    """Ragged index lists -> (len(groups), longest) int array, short rows filled with ``pad``."""
    width = max(len(g) for g in groups)
    return np.array([list(g) + [pad] * (width - len(g)) for g in groups])


class _Level:
    """Every node of one level as one batched 'same' Conv1d + LeakyReLU.

    (nodes, B, T, C_pad) -> (nodes, B, T, C_out).
    """

    def __init__(
        self,
        weights: list[np.ndarray],
        biases: list[np.ndarray],
        slot_width: int,
        slots: np.ndarray,
    ):
        self.kernel = weights[0].shape[-1]
        c_out = weights[0].shape[0]
        c_pad = slots.shape[1] * slot_width
        stacked = np.zeros((len(weights), self.kernel, c_pad, c_out), np.float32)
        for n, w in enumerate(weights):  # (C_out, C_in, K) -> (K, C_in, C_out), padded rows stay 0
            stacked[n, :, : w.shape[1]] = w.transpose(2, 1, 0)
        self.matrix = stacked.reshape(len(weights), self.kernel * c_pad, c_out)
        self.bias = np.stack(biases)[:, None, :]

    def __call__(self, x: np.ndarray) -> np.ndarray:
        nodes, batch, frames, channels = x.shape
        pad = self.kernel // 2
        padded = np.zeros((nodes, batch, frames + 2 * pad, channels), np.float32)
        padded[:, :, pad : pad + frames] = x
        unfolded = np.concatenate([padded[:, :, k : k + frames] for k in range(self.kernel)], -1)
        out = unfolded.reshape(nodes, batch * frames, -1) @ self.matrix + self.bias
        return leaky_relu(out).reshape(nodes, batch, frames, -1)


class _Encoder:
    """One convolutional hierarchical module. (B, T, D) -> (B, feature)."""

    def __init__(self, params: dict[str, np.ndarray], prefix: str, skeleton, frames: int):
        links = skeleton.link_used_positions()
        parts = list(skeleton.part_links)
        part_links = [list(skeleton.part_links[p]) for p in parts]
        half_parts = [[parts.index(p) for p in HALVES[h]] for h in HALVES]
        dims = len(skeleton.used_dims)
        # Gather indices; the value one past the end points at an appended zero slot.
        self.h1_index = _padded_index([list(c) for c in links], dims)
        self.h2_index = _padded_index(part_links, len(links))
        self.h3_index = _padded_index(half_parts, len(part_links))

        def level(name: str, count: int, slot_width: int, index: np.ndarray) -> _Level:
            weights = [params[f"{prefix}.{name}.{i}.conv.weight"] for i in range(count)]
            biases = [params[f"{prefix}.{name}.{i}.conv.bias"] for i in range(count)]
            return _Level(weights, biases, slot_width, index)

        h1_width = params[f"{prefix}.h1.0.conv.weight"].shape[0]
        h2_width = params[f"{prefix}.h2.0.conv.weight"].shape[0]
        self.h1 = level("h1", len(links), 1, self.h1_index)
        self.h2 = level("h2", len(part_links), h1_width, self.h2_index)
        self.h3 = level("h3", len(half_parts), h2_width, self.h3_index)
        fc = params[f"{prefix}.fc.weight"]  # (F, C * T) over the halves' channels, channel-major
        channels = fc.shape[1] // frames
        self.fc = np.ascontiguousarray(
            fc.reshape(fc.shape[0], channels, frames)
            .transpose(2, 1, 0)
            .reshape(frames * channels, -1)
        )
        self.fc_bias = params[f"{prefix}.fc.bias"]

    @staticmethod
    def _gather(nodes: np.ndarray, index: np.ndarray) -> np.ndarray:
        """(N, B, T, C) node outputs -> (M, B, T, slots * C): each row of ``index``'s
        nodes side by side along channels (index N reads zeros)."""
        with_zero = np.concatenate([nodes, np.zeros_like(nodes[:1])])
        picked = with_zero[index]  # (M, slots, B, T, C)
        m, slots, b, t, c = picked.shape
        return picked.transpose(0, 2, 3, 1, 4).reshape(m, b, t, slots * c)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        columns = np.concatenate([x, np.zeros_like(x[..., :1])], -1)  # (B, T, D + 1)
        h1 = self.h1(np.moveaxis(columns[..., self.h1_index], 2, 0))  # (links, B, T, 64)
        h2 = self.h2(self._gather(h1, self.h2_index))
        h3 = self.h3(self._gather(h2, self.h3_index))  # (2, B, T, 320)
        flat = h3.transpose(1, 2, 0, 3).reshape(x.shape[0], -1)  # time-major: t * C + c
        return flat @ self.fc + self.fc_bias


class CHARuntime:
    """``model(observed, horizon)``: (B, observed_frames, D) normalised -> (B, horizon, D)."""

    def __init__(self, config: dict, params: dict[str, np.ndarray]):
        skeleton = get_skeleton(config["skeleton"])
        self.observed_frames = config["observed_frames"]
        self.short_window = config["short_window"]
        self.long = _Encoder(params, "long_encoder", skeleton, self.observed_frames)
        self.short = _Encoder(params, "short_encoder", skeleton, self.short_window)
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
