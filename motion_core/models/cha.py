"""CHA, the Convolutional Hierarchical Autoencoder (thesis chapter 3, Table 3.1).

Shapes: a pose is the normalised vector of a skeleton's used dimensions
(``D`` = 54 for H3.6M, 70 for CMU, in ``skeleton.used_dims`` order); a
sequence is ``(B, T, D)``.

* :class:`ConvHierarchy` (the thesis's CHM) runs one Conv1D along time per node:
  H1 one node per joint link (``skeleton.links``), H2 one per body part
  (``skeleton.part_links``), H3 one per half (``HALVES``), then a fully
  connected layer to the encoder feature.
* :class:`CHA` holds a long-term encoder over the observed frames (run once), a
  short-term encoder over the ``short_window`` frames ending at the current one,
  and the decoder ``f(t+1) = D([V_l, V_s(t)]) + f(t)``, applied recursively: the
  short-term window slides over the frames already predicted.
* :func:`d_loss` is eq. 3.21.

Choices where the thesis leaves the detail open (and why):

* A node's input is the channel-wise concatenation of what it reads, time kept
  as the convolution axis: an H1 node reads the used columns of its link's
  joints (``skeleton.link_dims``; links that touch the root also read the root's
  six values, so the root's position and rotation enter the torso and both
  legs), an H2 node the outputs of its part's H1 nodes, an H3 node the outputs
  of its half's H2 nodes. Concatenating channels is the one reading of "combined
  together as a sub matrix" that keeps the time axis for the 1D convolution.
* The joint links are ``motion_core.skeleton``'s (20 for H3.6M, 22 for CMU; the
  CMU hand, finger and thumb links merge into one node per hand, see that
  module), never a list written here.
* Dropout(0.8) in Table 3.1 is TensorFlow's keep probability: ``dropout=0.2``.
* The encoder's FC 256 reads the flattened H3 outputs (2 x 320 channels x T
  frames), the size the thesis's parameter formula (eq. 3.29, M1 x C_out x F)
  assumes. Table 3.1 lists no activation after it; the decoder's hidden FC 256
  gets a LeakyReLU(0.2), since two stacked linear layers would collapse to one.
* The long- and short-term encoders have separate weights (W_l and W_s, eqs.
  3.11-3.12).
* Frame distance in the D-loss: the Euclidean norm of the normalised frame
  difference, as eq. 3.19 writes ``||f^ - f||_2``; the L2 weight decay of eq.
  3.20 is the optimiser's (``weight_decay`` in the training configuration).
* No adversarial discriminators (the thesis's AHA variant): the thesis reports
  CHA's numbers and calls the discriminators optional.

The inference path is Conv1d, LeakyReLU, Linear and additions only, so the
numpy runtime can replay it from the state dict.
"""

from __future__ import annotations

import torch
from torch import nn

from motion_core.skeleton import HALVES, Skeleton, get_skeleton

NEGATIVE_SLOPE = 0.2


class ConvNode(nn.Module):
    """One node: Conv1d along time ('same' padding), LeakyReLU(0.2), dropout.
    (B, C_in, T) -> (B, C_out, T)."""

    def __init__(self, in_channels: int, out_channels: int, kernel: int, dropout: float):
        super().__init__()
        if kernel % 2 == 0:
            raise ValueError(f"'same' padding needs an odd kernel, got {kernel}")
        self.conv = nn.Conv1d(in_channels, out_channels, kernel, padding=kernel // 2)
        self.activation = nn.LeakyReLU(NEGATIVE_SLOPE)
        self.dropout = nn.Dropout(dropout)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.dropout(self.activation(self.conv(x)))


class ConvHierarchy(nn.Module):
    """The convolutional hierarchical module: H1 links -> H2 parts -> H3 halves -> FC.

    (B, frames, D) -> (B, feature).
    """

    def __init__(
        self, skeleton: Skeleton, frames: int, filters: tuple[int, int, int] = (64, 256, 320),
        kernel: int = 5, feature: int = 256, dropout: float = 0.2,
    ):
        super().__init__()
        h1, h2, h3 = filters
        self.frames = frames
        self.part_names = list(skeleton.part_links)
        self.part_links = [list(skeleton.part_links[p]) for p in self.part_names]
        self.half_names = list(HALVES)
        self.half_parts = [[self.part_names.index(p) for p in HALVES[h]] for h in self.half_names]
        for i, indices in enumerate(skeleton.link_used_positions()):
            index = torch.as_tensor(indices, dtype=torch.long)
            self.register_buffer(f"link_input_{i}", index, persistent=False)  # from the skeleton
        self.h1 = nn.ModuleList(
            ConvNode(len(idx), h1, kernel, dropout) for idx in skeleton.link_used_positions()
        )
        self.h2 = nn.ModuleList(
            ConvNode(h1 * len(links), h2, kernel, dropout) for links in self.part_links
        )
        self.h3 = nn.ModuleList(
            ConvNode(h2 * len(parts), h3, kernel, dropout) for parts in self.half_parts
        )
        self.fc = nn.Linear(h3 * len(self.half_parts) * frames, feature)

    def link_inputs(self, x: torch.Tensor) -> list[torch.Tensor]:
        """(B, T, D) -> per H1 node (B, C_link, T)."""
        channels_first = x.transpose(1, 2)
        return [channels_first[:, getattr(self, f"link_input_{i}")] for i in range(len(self.h1))]

    def nodes(self, x: torch.Tensor) -> dict[str, list[torch.Tensor]]:
        """Every node's output: {"h1": [(B, h1, T)] per link, "h2": per part, "h3": per half}."""
        if x.shape[1] != self.frames:
            raise ValueError(f"this encoder reads {self.frames} frames, got {x.shape[1]}")
        h1 = [node(inp) for node, inp in zip(self.h1, self.link_inputs(x), strict=True)]
        h2 = [
            node(torch.cat([h1[i] for i in links], 1))
            for node, links in zip(self.h2, self.part_links, strict=True)
        ]
        h3 = [
            node(torch.cat([h2[i] for i in parts], 1))
            for node, parts in zip(self.h3, self.half_parts, strict=True)
        ]
        return {"h1": h1, "h2": h2, "h3": h3}

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        h3 = self.nodes(x)["h3"]
        return self.fc(torch.cat(h3, 1).flatten(1))


class CHA(nn.Module):
    """Long- and short-term CHM encoders and a residual decoder, predicting recursively.

    ``CHA(skeleton="h36m")`` builds Table 3.1. ``model(observed, horizon)``:
    (B, observed_frames, D) normalised poses -> (B, horizon, D).
    """

    def __init__(
        self, skeleton: str = "h36m", observed_frames: int = 50, short_window: int = 20,
        filters: tuple[int, int, int] = (64, 256, 320), kernel: int = 5, feature: int = 256,
        decoder_hidden: int = 256, dropout: float = 0.2,
    ):
        super().__init__()
        if not 0 < short_window <= observed_frames:
            raise ValueError(f"short_window must be in 1..{observed_frames}, got {short_window}")
        skel = get_skeleton(skeleton)
        self.pose_dims = len(skel.used_dims)
        self.observed_frames = observed_frames
        self.short_window = short_window
        filters = tuple(filters)
        self.long_encoder = ConvHierarchy(skel, observed_frames, filters, kernel, feature, dropout)
        self.short_encoder = ConvHierarchy(skel, short_window, filters, kernel, feature, dropout)
        self.decoder = nn.Sequential(
            nn.Linear(2 * feature, decoder_hidden),
            nn.LeakyReLU(NEGATIVE_SLOPE),
            nn.Linear(decoder_hidden, self.pose_dims),
        )

    def step(self, long_feature: torch.Tensor, window: torch.Tensor) -> torch.Tensor:
        """One frame: f(t+1) = D([V_l, E_s(window)]) + f(t). (B, F), (B, C, D) -> (B, D)."""
        feature = torch.cat([long_feature, self.short_encoder(window)], 1)
        return window[:, -1] + self.decoder(feature)

    def forward(self, observed: torch.Tensor, horizon: int) -> torch.Tensor:
        if observed.shape[1:] != (self.observed_frames, self.pose_dims):
            raise ValueError(
                f"CHA reads (B, {self.observed_frames}, {self.pose_dims}) poses, "
                f"got {tuple(observed.shape)}"
            )
        long_feature = self.long_encoder(observed)
        window = observed[:, -self.short_window :]
        predicted = []
        for _ in range(horizon):
            frame = self.step(long_feature, window)
            predicted.append(frame)
            window = torch.cat([window[:, 1:], frame[:, None]], 1)
        return torch.stack(predicted, 1)


def d_loss(predicted: torch.Tensor, target: torch.Tensor, eta: float = 0.9) -> torch.Tensor:
    """Eq. 3.21: per-frame Euclidean distance weighted by eta^k (k = 1.. for the
    k-th predicted frame), normalised by the weights' sum, averaged over the batch.
    (B, T, D) x2 -> scalar."""
    weights = eta ** torch.arange(1, predicted.shape[1] + 1, dtype=predicted.dtype)
    distance = torch.linalg.vector_norm(predicted - target, dim=-1)  # (B, T)
    return (distance @ weights / weights.sum()).mean()
