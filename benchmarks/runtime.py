"""Latency of one 1 s prediction (batch 1): the numpy runtime against torch eager.

    .venv/bin/python benchmarks/runtime.py [--repeats 30] [--threads 2]

For every model configuration (the shipped weights where they exist, else the
configuration randomly initialised, which costs the same), both run on the same
50 observed frames in the same process, alternating, and the median over
``--repeats`` runs is reported with the ratio runtime / torch (<= 1 means the
runtime is at least as fast). Multiply-adds are counted as in
``benchmarks/model_size.py``; achieved GFLOP/s = 2 x MACs / latency.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
from model_size import count_macs

from motion_core import models, runtime
from motion_core.datasets import NormalizationStats
from motion_core.export import config_from_weights, export_model, torch_model_from_weights
from motion_core.runtime.weights import load_weights
from motion_core.skeleton import get_skeleton

CASES = [
    ("cha", "h36m", "cpu"), ("cha", "h36m", "paper"), ("dgcn", "h36m", "cpu"),
    ("dgcn", "h36m", "paper"), ("cha", "cmu", "cpu"), ("dgcn", "cmu", "cpu"),
]


def _stats(dataset: str) -> NormalizationStats:
    skeleton = get_skeleton(dataset)
    mean, std = np.zeros(skeleton.frame_width), np.ones(skeleton.frame_width)
    return NormalizationStats(mean, std, skeleton.used_dims)


def _time(fn, repeats: int) -> float:
    fn()  # warm
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def _models(kind: str, dataset: str, preset: str, folder: Path):
    """(label, numpy predictor, torch reference, torch model) for one case."""
    shipped = f"{kind}-{dataset}"
    if shipped in runtime.available() and preset == "cpu":
        weights = load_weights(runtime.SHIPPED_WEIGHTS / f"{shipped}.npz")
        model, cfg = torch_model_from_weights(weights), config_from_weights(weights)
        stats = NormalizationStats(weights.mean, weights.std, weights.used_dims)
        predictor, label = runtime.from_weights(weights), f"{shipped} (shipped)"
    else:
        cfg = models.config(kind, dataset, preset)
        torch.manual_seed(0)
        model, stats = models.build_model(cfg).eval(), _stats(dataset)
        path = export_model(cfg, model.state_dict(), stats, folder / f"{kind}.npz", shipped)
        predictor, label = runtime.load(path), f"{kind}-{dataset} {preset}"
    return label, predictor, models.TorchPredictor(model, cfg, stats), model


def _macs(kind: str, model, dataset: str) -> int:
    if kind == "cha":
        x = torch.zeros(1, 50, len(get_skeleton(dataset).used_dims))
        return count_macs(model, lambda: model(x, 25))
    passes = -(-25 // model.output_frames)
    x = torch.zeros(1, model.input_frames, model.nodes)
    return count_macs(model, lambda: [model.predict(x) for _ in range(passes)])


def measure(kind: str, dataset: str, preset: str, folder: Path, repeats: int) -> str:
    label, predictor, reference, model = _models(kind, dataset, preset, folder)
    observed = np.random.default_rng(0).normal(
        scale=0.1, size=(1, 50, get_skeleton(dataset).frame_width)
    )
    with torch.no_grad():
        numpy_s = _time(lambda: predictor.predict(observed, 25), repeats)
        torch_s = _time(lambda: reference.predict(observed, 25), repeats)
    macs = _macs(kind, model, dataset)
    return (
        f"{label:<22} {macs / 1e6:7.0f}M {numpy_s * 1e3:9.2f} {torch_s * 1e3:9.2f} "
        f"{numpy_s / torch_s:6.2f} {2 * macs / numpy_s / 1e9:14.1f}"
    )


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    print(f"torch {torch.__version__}, {torch.get_num_threads()} threads; numpy {np.__version__}")
    print(f"{'model':<22} {'MACs':>8} {'numpy ms':>9} {'torch ms':>9} {'ratio':>6} GFLOP/s")
    with tempfile.TemporaryDirectory() as folder:
        for case in CASES:
            print(measure(*case, Path(folder), args.repeats))


if __name__ == "__main__":
    main()
