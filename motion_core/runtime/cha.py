"""CHA inference in numpy, replaying :mod:`motion_core.models.cha` from exported weights.

Each hierarchy level runs its nodes in groups of equal input width, so no work
is spent on padded channels: a group's inputs are gathered (nodes, B, T, C),
the time axis is unfolded at the output frames wanted (K shifted copies side by
side), and one batched matrix product does every node's Conv1d. Converting the
torch layout (C_out, C_in, K) and the encoder FC's channel-major flatten happens
once, at load.

The short-term encoder slides one frame per predicted frame. A 'same'
convolution's output at a frame whose receptive field stays inside the window
on both sides of the slide is the output one frame later in the previous window,
so :meth:`_Encoder.slide` recomputes only the frames near the window's two edges
(9 of 20 at H2, 13 of 20 at H3 with kernel 5).
"""

from __future__ import annotations

import numpy as np

from motion_core.runtime.layers import leaky_relu
from motion_core.skeleton import HALVES, get_skeleton


class _Level:
    """Every node of one level as 'same' Conv1d + LeakyReLU, nodes of equal input
    width batched together.

    ``level(padded, frames)``: (S, B, T + K - 1, C_src) source outputs with K // 2 zero
    frames on either side -> (N, B, len(frames), C_out) at ``frames``, node ``n`` reading
    the sources ``inputs[n]`` side by side along channels.
    """

    def __init__(self, weights: list[np.ndarray], biases: list[np.ndarray], inputs: list):
        self.kernel = weights[0].shape[-1]
        self.nodes, self.width = len(weights), weights[0].shape[0]
        # Per group: node indices, source index (n, slots), weights (n, K * C_in, C_out), bias.
        self.groups = []
        for slots in sorted({len(i) for i in inputs}):
            members = [n for n, i in enumerate(inputs) if len(i) == slots]
            # (C_out, C_in, K) -> (K * C_in, C_out), matching the unfolded input's k * C + c.
            matrix = np.stack([weights[n].transpose(2, 1, 0).reshape(-1, self.width)
                               for n in members])
            bias = np.stack([biases[n] for n in members])[:, None, :]
            self.groups.append((np.array(members), np.array([inputs[n] for n in members]),
                                np.ascontiguousarray(matrix, np.float32), bias))

    def __call__(self, padded: np.ndarray, frames: np.ndarray) -> np.ndarray:
        batch = padded.shape[1]
        # (S, B, frames, K, C): the K frames around each output frame (``padded`` has
        # kernel // 2 zero frames on either side, so output frame t reads t .. t + K - 1).
        windows = padded[:, :, frames[:, None] + np.arange(self.kernel)]
        out = np.empty((self.nodes, batch, len(frames), self.width), np.float32)
        for members, index, matrix, bias in self.groups:
            picked = windows[index]  # (n, slots, B, F, K, C)
            n = len(index)
            unfolded = picked.transpose(0, 2, 3, 4, 1, 5).reshape(n, batch * len(frames), -1)
            out[members] = leaky_relu(unfolded @ matrix + bias).reshape(
                n, batch, len(frames), self.width
            )
        return out


class _Encoder:
    """One convolutional hierarchical module. (B, T, D) -> (B, feature).

    :meth:`start` encodes a window and keeps every level's outputs; :meth:`slide`
    encodes the window one frame later from them.
    """

    def __init__(self, params: dict[str, np.ndarray], prefix: str, skeleton, frames: int):
        links = [list(c) for c in skeleton.link_used_positions()]
        parts = list(skeleton.part_links)
        part_links = [list(skeleton.part_links[p]) for p in parts]
        half_parts = [[parts.index(p) for p in HALVES[h]] for h in HALVES]

        def level(name: str, inputs: list) -> _Level:
            weights = [params[f"{prefix}.{name}.{i}.conv.weight"] for i in range(len(inputs))]
            biases = [params[f"{prefix}.{name}.{i}.conv.bias"] for i in range(len(inputs))]
            return _Level(weights, biases, inputs)

        self.levels = [level("h1", links), level("h2", part_links), level("h3", half_parts)]
        self.frames, self.pad = frames, self.levels[0].kernel // 2
        fc = params[f"{prefix}.fc.weight"]  # (F, C * T) over the halves' channels, channel-major
        channels = fc.shape[1] // frames
        self.fc = np.ascontiguousarray(
            fc.reshape(fc.shape[0], channels, frames)
            .transpose(2, 1, 0)
            .reshape(frames * channels, -1)
        )
        self.fc_bias = params[f"{prefix}.fc.bias"]
        # After a one-frame slide, level L's outputs at frames pad * L .. T - 2 - pad * L
        # are the previous window's one frame later; the rest are recomputed.
        self.stale = []
        for depth in range(1, len(self.levels) + 1):
            reach = self.pad * depth
            kept = np.arange(reach, frames - 1 - reach)
            self.stale.append((kept, np.setdiff1d(np.arange(frames), kept)))

    def _feature(self, top: np.ndarray) -> np.ndarray:
        inside = top[:, :, self.pad : self.pad + self.frames]
        flat = inside.transpose(1, 2, 0, 3).reshape(top.shape[1], -1)  # time-major: t * C + c
        return flat @ self.fc + self.fc_bias

    def start(self, x: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
        """(B, T, D) -> feature (B, F), and the state :meth:`slide` continues from: the
        input and every level's outputs, (nodes, B, T + 2 pad, C) with zero borders."""
        batch, frames, dims = x.shape
        columns = np.zeros((dims, batch, frames + 2 * self.pad, 1), np.float32)
        columns[:, :, self.pad : self.pad + frames, 0] = np.moveaxis(x, 2, 0)
        state = [columns]
        every = np.arange(frames)
        for lvl in self.levels:
            out = np.zeros((lvl.nodes, batch, frames + 2 * self.pad, lvl.width), np.float32)
            out[:, :, self.pad : self.pad + frames] = lvl(state[-1], every)
            state.append(out)
        return self._feature(state[-1]), state

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return self.start(x)[0]

    def slide(self, state: list[np.ndarray], frame: np.ndarray):
        """The window one frame later, ``frame`` (B, D) appended: -> feature (B, F), state."""
        first, last = self.pad, self.pad + self.frames
        columns = np.zeros_like(state[0])
        columns[:, :, first : last - 1] = state[0][:, :, first + 1 : last]
        columns[:, :, last - 1, 0] = frame.T
        new = [columns]
        for lvl, old, (kept, stale) in zip(self.levels, state[1:], self.stale, strict=True):
            out = np.zeros_like(old)
            out[:, :, first + kept] = old[:, :, first + kept + 1]
            out[:, :, first + stale] = lvl(new[-1], stale)
            new.append(out)
        return self._feature(new[-1]), new


class CHARuntime:
    """``model(observed, horizon)``: (B, observed_frames, D) normalised -> (B, horizon, D)."""

    def __init__(self, config: dict, params: dict[str, np.ndarray]):
        skeleton = get_skeleton(config["skeleton"])
        self.observed_frames = config["observed_frames"]
        self.short_window = config["short_window"]
        self.long = _Encoder(params, "long_encoder", skeleton, self.observed_frames)
        self.short = _Encoder(params, "short_encoder", skeleton, self.short_window)
        hidden = params["decoder.0.weight"].T  # (long F + short F, hidden)
        # The long feature is fixed over a prediction: its share of the hidden layer once.
        self.hidden_long = np.ascontiguousarray(hidden[: self.long.fc.shape[1]])
        self.hidden_short = np.ascontiguousarray(hidden[self.long.fc.shape[1] :])
        self.hidden_bias = params["decoder.0.bias"]
        self.out = (params["decoder.2.weight"].T.copy(), params["decoder.2.bias"])

    def __call__(self, observed: np.ndarray, horizon: int) -> np.ndarray:
        observed = observed.astype(np.float32, copy=False)
        hidden_long = self.long(observed) @ self.hidden_long + self.hidden_bias
        short, state = self.short.start(observed[:, -self.short_window :])
        frame = observed[:, -1]
        predicted = np.empty((observed.shape[0], horizon, observed.shape[2]), np.float32)
        for k in range(horizon):  # recursive by definition: each frame feeds the next window
            hidden = leaky_relu(hidden_long + short @ self.hidden_short)
            frame = frame + hidden @ self.out[0] + self.out[1]
            predicted[:, k] = frame
            if k + 1 < horizon:
                short, state = self.short.slide(state, frame)
        return predicted
