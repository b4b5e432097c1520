"""Parameter count and multiply-adds of one 1 s prediction, CHA and DGCN.

    python benchmarks/model_size.py

Counting method: parameters are every trainable tensor's elements (BatchNorm's
scale and shift included). Multiply-adds (MACs, one multiplication plus one
addition each) are counted by forward hooks during one batch-1 prediction of
25 frames (1 s at 25 Hz): a Conv1d adds C_out x T_out x C_in x kernel, a
Linear in x out per row, a graph convolution ``A (F W)`` nodes x in x out +
nodes x nodes x out. Bias additions, activations, BatchNorm (folded into the
weights at inference) and DCT / inverse DCT (K x L x nodes each, under 0.1 M)
are not counted. CHA's 1 s prediction is one long-term encoder pass and 25
short-term encoder + decoder passes; DGCN chains passes of its native output
length (paper 10 -> 10: 3 passes; cpu 10 -> 25: 1 pass).

The thesis (sec. 3.12, eqs. 3.26 and 3.31) quotes about 11 M parameters and
302 M operations for one convolutional hierarchical module (CHM) with Table
3.1's settings; the line "one CHM pass" is that comparison.
"""

from __future__ import annotations

import math

import torch
from torch import nn

from motion_core import models
from motion_core.models.dgcn import GraphConv

THESIS_CHM = {"parameters": 11e6, "operations": 302e6}


def count_parameters(module: nn.Module) -> int:
    return sum(p.numel() for p in module.parameters())


class MacCounter:
    """Forward hooks that add up multiply-adds of Conv1d, Linear and GraphConv."""

    def __init__(self, model: nn.Module):
        self.macs = 0
        self.handles = [
            m.register_forward_hook(self.hook)
            for m in model.modules()
            if isinstance(m, nn.Conv1d | nn.Linear | GraphConv)
        ]

    def hook(self, module, inputs, output) -> None:
        x = inputs[0]
        if isinstance(module, nn.Conv1d):
            c_in = module.in_channels // module.groups
            self.macs += output.numel() * c_in * module.kernel_size[0]
        elif isinstance(module, nn.Linear):
            self.macs += output.numel() * module.in_features
        else:
            nodes, fin, fout = x.shape[-2], *module.weight.shape
            self.macs += x.shape[0] * (nodes * fin * fout + nodes * nodes * fout)

    def close(self) -> None:
        for handle in self.handles:
            handle.remove()


def count_macs(model: nn.Module, run) -> int:
    counter = MacCounter(model)
    try:
        with torch.no_grad():
            run()
    finally:
        counter.close()
    return counter.macs


def cha_report(cfg: dict) -> list[str]:
    model = models.build_model(cfg).eval()
    observed = torch.zeros(1, cfg["model"]["observed_frames"], model.pose_dims)
    prediction = count_macs(model, lambda: model(observed, 25))
    chm = count_macs(model.long_encoder, lambda: model.long_encoder(observed))
    return [
        f"{cfg['kind']}-{cfg['dataset']} {cfg['preset']}: {count_parameters(model) / 1e6:.2f} M "
        f"parameters, {prediction / 1e6:.0f} M MACs per 1 s prediction",
        f"    one CHM pass (long-term encoder, {observed.shape[1]} frames): "
        f"{count_parameters(model.long_encoder) / 1e6:.2f} M parameters, {chm / 1e6:.0f} M MACs "
        f"(= {2 * chm / 1e6:.0f} M multiplications + additions); thesis: about "
        f"{THESIS_CHM['parameters'] / 1e6:.0f} M parameters, "
        f"{THESIS_CHM['operations'] / 1e6:.0f} M operations",
        f"    short-term encoder {count_parameters(model.short_encoder) / 1e6:.2f} M, "
        f"decoder {count_parameters(model.decoder) / 1e6:.2f} M parameters",
    ]


def dgcn_report(cfg: dict) -> list[str]:
    model = models.build_model(cfg).eval()
    passes = math.ceil(25 / model.output_frames)
    observed = torch.zeros(1, model.input_frames, model.nodes)

    def run():
        for _ in range(passes):
            model.predict(observed)

    macs = count_macs(model, run)
    kind = "dense" if model.dense else "residual"
    return [
        f"{cfg['kind']}-{cfg['dataset']} {cfg['preset']} ({kind}, {len(model.blocks)} blocks, "
        f"{model.nodes} nodes, {model.input_frames} -> {model.output_frames}): "
        f"{count_parameters(model) / 1e6:.2f} M parameters, {macs / 1e6:.1f} M MACs per 1 s "
        f"prediction ({passes} pass{'es' if passes > 1 else ''})"
    ]


def main() -> None:
    print(__doc__.split("\n\n")[2].replace("\n", " "), "\n")
    for dataset in ("h36m", "cmu"):
        for preset in models.PRESETS["cha"]:
            print("\n".join(cha_report(models.config("cha", dataset, preset))))
    for kind in ("dgcn", "dgcn3d"):
        for dataset in ("h36m", "cmu"):
            for preset in models.PRESETS[kind]:
                print("\n".join(dgcn_report(models.config(kind, dataset, preset))))


if __name__ == "__main__":
    main()
