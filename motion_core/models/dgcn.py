"""DGCN, the densely connected graph convolutional network on DCT trajectories
(thesis chapter 4, after LearnTrajDep, Mao et al. 2019).

Every coordinate's trajectory is one graph node. The ``input_frames`` observed
frames are padded with the last observed frame to ``input_frames +
output_frames``; the node feature is the first ``dct_coefficients`` DCT
coefficients of that padded trajectory. The network predicts a residual on the
coefficients; the inverse DCT gives the whole sequence, observed part included,
and the loss covers all of it.

* Angle space: nodes are ``skeleton.joint_dims`` (48 for H3.6M, 64 for CMU),
  the raw exponential-map columns (LearnTrajDep does not normalise them).
* 3D space: nodes are the x, y, z of ``skeleton.joints_3d`` (66 / 75) in mm,
  from forward kinematics with the root zeroed.

Layers: :class:`GraphConv` is ``F' = A F W + b`` with a learnable node x node
adjacency ``A``; :class:`GraphLayer` adds BatchNorm (over node x feature, as
LearnTrajDep), the activation and dropout. A block is two graph layers.

* ``dense=True`` (DGCN): the first layer maps the coefficients to ``width``
  features; block ``l`` reads the concatenation of that and every earlier
  block's output (width + l * growth features) and outputs ``growth``; the
  blocks have no residual; LeakyReLU(0.2).
* ``dense=False`` (LearnTrajDep's residual GCN, the ablation baseline): every
  block maps ``width`` to ``width`` with a residual; ``growth`` is unused; tanh.

Choices where the thesis leaves the detail open (and why):

* Inside a dense block the first layer maps the concatenated input to
  ``growth`` and the second ``growth`` to ``growth`` (the authors' public code
  grows by 100 features a block from a first layer of 256): the block's cost
  grows linearly with depth, and 12 blocks of width 256 / growth 100 sit at
  LearnTrajDep's parameter budget, the comparison the thesis draws.
* The LeakyReLU slope is 0.2, as in CHA; the thesis gives none.
* The activation is a config value (``activation``) so the ablation can vary
  the connection pattern alone.
* No random node-dropping augmentation (the authors' code zeroes one node's
  input half the time; the thesis does not describe it).
* Loss (:func:`trajectory_loss`, LearnTrajDep's): angles, the L1 norm over
  nodes averaged over frames and batch; 3D, the mean per-joint L2 distance (mm).

Inference is matrix products, BatchNorm (foldable), activations and additions
only, so the numpy runtime can replay it from the state dict and
:func:`motion_core.runtime.dgcn.dct_basis` (numpy, shared with the runtime).
"""

from __future__ import annotations

import math

import torch
from torch import nn

from motion_core.runtime.dgcn import dct_basis

ACTIVATIONS = {"leaky_relu": lambda: nn.LeakyReLU(0.2), "tanh": nn.Tanh}


def pad_with_last(observed: torch.Tensor, output_frames: int) -> torch.Tensor:
    """(B, T_in, N) -> (B, T_in + output_frames, N), the last frame repeated."""
    last = observed[:, -1:].expand(-1, output_frames, -1)
    return torch.cat([observed, last], 1)


class GraphConv(nn.Module):
    """F' = A F W + b, A learnable (nodes x nodes). (B, nodes, in) -> (B, nodes, out)."""

    def __init__(self, in_features: int, out_features: int, nodes: int):
        super().__init__()
        bound = 1.0 / math.sqrt(out_features)  # LearnTrajDep's initialisation
        self.weight = nn.Parameter(torch.empty(in_features, out_features).uniform_(-bound, bound))
        self.adjacency = nn.Parameter(torch.empty(nodes, nodes).uniform_(-bound, bound))
        self.bias = nn.Parameter(torch.empty(out_features).uniform_(-bound, bound))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.adjacency @ (x @ self.weight) + self.bias


class GraphLayer(nn.Module):
    """GraphConv, BatchNorm over node x feature, activation, dropout."""

    def __init__(
        self, in_features: int, out_features: int, nodes: int, activation: str, dropout: float
    ):
        super().__init__()
        self.conv = GraphConv(in_features, out_features, nodes)
        self.norm = nn.BatchNorm1d(nodes * out_features)
        self.activation = ACTIVATIONS[activation]()
        self.dropout = nn.Dropout(dropout)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = self.conv(x)
        y = self.norm(y.flatten(1)).view_as(y)
        return self.dropout(self.activation(y))


class GraphBlock(nn.Module):
    """Two graph layers; ``residual`` adds the block's input to its output."""

    def __init__(
        self, in_features: int, out_features: int, nodes: int, activation: str, dropout: float,
        residual: bool,
    ):
        super().__init__()
        if residual and in_features != out_features:
            raise ValueError("a residual block needs equal input and output widths")
        self.first = GraphLayer(in_features, out_features, nodes, activation, dropout)
        self.second = GraphLayer(out_features, out_features, nodes, activation, dropout)
        self.residual = residual

    @property
    def in_features(self) -> int:
        return self.first.conv.weight.shape[0]

    @property
    def out_features(self) -> int:
        return self.second.conv.weight.shape[1]

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = self.second(self.first(x))
        return y + x if self.residual else y


class DGCN(nn.Module):
    """DCT-coefficient GCN, dense (DGCN) or residual (LearnTrajDep).

    ``model(coefficients)``: (B, nodes, K) -> (B, nodes, K), the input plus the
    predicted residual. ``model.predict(observed)``: (B, input_frames, nodes) ->
    (B, input_frames + output_frames, nodes), the reconstructed and predicted
    trajectory.
    """

    def __init__(
        self, nodes: int, input_frames: int = 10, output_frames: int = 10,
        dct_coefficients: int = 15, width: int = 256, growth: int = 100, blocks: int = 12,
        dense: bool = True, activation: str = "leaky_relu", dropout: float = 0.5,
    ):
        super().__init__()
        length = input_frames + output_frames
        if not 0 < dct_coefficients <= length:
            raise ValueError(f"dct_coefficients must be in 1..{length}, got {dct_coefficients}")
        self.nodes = nodes
        self.input_frames = input_frames
        self.output_frames = output_frames
        self.dense = dense
        basis = torch.as_tensor(dct_basis(length)[:dct_coefficients], dtype=torch.float32)
        self.register_buffer("dct_basis", basis, persistent=False)  # (K, L), from the config
        self.first = GraphLayer(dct_coefficients, width, nodes, activation, dropout)
        block_widths = [growth] * blocks if dense else [width] * blocks
        self.blocks = nn.ModuleList()
        features = width
        for out in block_widths:
            self.blocks.append(
                GraphBlock(features, out, nodes, activation, dropout, residual=not dense)
            )
            features = features + out if dense else out
        self.last = GraphConv(features, dct_coefficients, nodes)

    def forward(self, coefficients: torch.Tensor) -> torch.Tensor:
        features = [self.first(coefficients)]
        for block in self.blocks:
            if self.dense:
                features.append(block(torch.cat(features, -1)))
            else:
                features = [block(features[-1])]
        return coefficients + self.last(torch.cat(features, -1))

    def predict(self, observed: torch.Tensor) -> torch.Tensor:
        if observed.shape[1:] != (self.input_frames, self.nodes):
            raise ValueError(
                f"DGCN reads (B, {self.input_frames}, {self.nodes}) trajectories, "
                f"got {tuple(observed.shape)}"
            )
        padded = pad_with_last(observed, self.output_frames)  # (B, L, N)
        coefficients = (self.dct_basis @ padded).transpose(1, 2)  # (B, N, K)
        return self.dct_basis.T @ self(coefficients).transpose(1, 2)  # (B, L, N)


def trajectory_loss(predicted: torch.Tensor, target: torch.Tensor, space: str) -> torch.Tensor:
    """LearnTrajDep's losses over every frame. (B, L, N) x2 -> scalar.
    "angle": L1 over nodes; "3d": mean per-joint L2, nodes grouped as x, y, z."""
    error = predicted - target
    if space == "angle":
        return error.abs().sum(-1).mean()
    if space == "3d":
        return torch.linalg.vector_norm(error.unflatten(-1, (-1, 3)), dim=-1).mean()
    raise ValueError(f"unknown space {space!r}; use 'angle' or '3d'")
