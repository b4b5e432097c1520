"""Variations: how different N continuations of one cut are, and how close the best gets.

    .venv/bin/python benchmarks/variations.py [--model dgcn-h36m] [--count 4]
        [--observed 2] [--horizon 2] [--stride 60] [--out benchmarks/results/variations]

Windows as ``long_horizon.py`` cuts them (H3.6M S5, every action with a file, a
cut every ``--stride`` rows with ``--observed`` s of history and ``--horizon`` s of
truth). Each window's history goes through the add-on's core call,
:func:`motion_core.continuation.continue_variations_steps` (drift removed, seam
blended, the take's own cycle after the first second where it repeats), and,
for comparison, through the default continuation of histories perturbed within
their own noise level (``noise``: each joint column plus Gaussian noise of the
column's high-frequency level, std of its second difference over sqrt(6)).

At the horizon's last row (2 s): diversity = mean pairwise MPJPE (mm, root zeroed)
between a window's variations; accuracy = the default's MPJPE against the truth
and the best variation's; plausibility = the other variations' MPJPE over 0 to the
horizon against the default's. Writes ``variations_<model>.md`` and ``.json``.
"""

from __future__ import annotations

import argparse
import itertools
import json
import time
from pathlib import Path

import numpy as np
from long_horizon import load_test_takes, take_windows

from motion_core import datasets, runtime
from motion_core.continuation import continue_motion, continue_variations_steps, run_steps
from motion_core.kinematics import forward_kinematics
from motion_core.motion import CanonicalMotion
from motion_core.protocol import copy_duplicate_joints
from motion_core.root_motion import rows_to_absolute
from motion_core.skeleton import get_skeleton


def positions(frames: np.ndarray, skeleton) -> np.ndarray:
    """Root-zeroed joint positions as the protocol scores them. (..., W) -> (..., J, 3)."""
    return copy_duplicate_joints(forward_kinematics(frames, skeleton, zero_root=True), skeleton)


def noise_level(frames: np.ndarray) -> np.ndarray:
    """Each column's high-frequency level: std of its second difference / sqrt(6), the
    std of white noise with that second difference. (T, W) -> (W,)."""
    return np.diff(frames, n=2, axis=0).std(0) / np.sqrt(6.0)


def perturbed(history: CanonicalMotion, rng: np.random.Generator) -> CanonicalMotion:
    """The history with its joints' columns jittered within their own noise level."""
    frames = history.frames
    jitter = rng.normal(size=frames.shape) * noise_level(frames)
    jitter[:, :6] = 0.0  # the root is left where it went
    return history.with_frames(frames + jitter)


def pairwise_distance(poses: np.ndarray) -> float:
    """Mean MPJPE over every pair of poses. (N, J, 3) -> mm."""
    pairs = itertools.combinations(range(len(poses)), 2)
    return float(np.mean([np.linalg.norm(poses[a] - poses[b], axis=-1).mean() for a, b in pairs]))


def score_window(motions: list[np.ndarray], truth: np.ndarray, skeleton) -> dict:
    """One window's variations' rows after the cut (N of (H, W)) against the truth (H, W)."""
    predicted = positions(np.stack(motions), skeleton)  # (N, H, J, 3)
    error = np.linalg.norm(predicted - positions(truth, skeleton), axis=-1).mean(-1)  # (N, H)
    return {
        "count": len(motions),
        "diversity": pairwise_distance(predicted[:, -1]) if len(motions) > 1 else None,
        "default_last": float(error[0, -1]),
        "best_last": float(error[:, -1].min()),
        "default_mean": float(error[0].mean()),
        "others_mean": float(error[1:].mean()) if len(motions) > 1 else None,
    }


def variations_by_matches(history, model, horizon, count, rate):
    out = run_steps(continue_variations_steps(history, model, horizon, count))
    return [c.motion.frames[1:] for c in out]


def variations_by_noise(history, model, horizon, count, rate, rng):
    histories = [history] + [perturbed(history, rng) for _ in range(count - 1)]
    return [continue_motion(h, model, horizon).motion.frames[1:]
            for h in histories]


def summary(rows: list[dict]) -> dict:
    def mean(key):
        values = [r[key] for r in rows if r[key] is not None]
        return float(np.mean(values)) if values else None

    counts = np.array([r["count"] for r in rows])
    return {
        "windows": len(rows),
        "variations_per_window": float(counts.mean()),
        "windows_with_all": int((counts == counts.max()).sum()),
        "diversity_mm": mean("diversity"),
        "default_mpjpe_last_mm": mean("default_last"),
        "best_mpjpe_last_mm": mean("best_last"),
        "default_mpjpe_mean_mm": mean("default_mean"),
        "others_mpjpe_mean_mm": mean("others_mean"),
    }


def markdown(results: dict, settings: str, seconds: float) -> str:
    lines = [
        f"# Variations · {settings}",
        "",
        f"At {seconds:g} s: diversity = mean pairwise MPJPE between a window's variations;",
        "default / best = the default continuation's and the best variation's MPJPE against",
        f"the truth. Over 0-{seconds:g} s: the default's MPJPE and the other variations'.",
        "",
        f"| source | windows | variations per window | diversity {seconds:g} s | default "
        f"{seconds:g} s | best of N {seconds:g} s | default 0-{seconds:g} s | others "
        f"0-{seconds:g} s |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, s in results.items():
        cells = [s["windows"], f"{s['variations_per_window']:.2f}"] + [
            "–" if s[k] is None else f"{s[k]:.1f}"
            for k in ("diversity_mm", "default_mpjpe_last_mm", "best_mpjpe_last_mm",
                      "default_mpjpe_mean_mm", "others_mpjpe_mean_mm")
        ]
        lines.append(f"| {name} | " + " | ".join(map(str, cells)) + " |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--model", default="dgcn-h36m")
    parser.add_argument("--count", type=int, default=4)
    parser.add_argument("--observed", type=float, default=2.0)
    parser.add_argument("--horizon", type=float, default=2.0)
    parser.add_argument("--stride", type=int, default=60)
    parser.add_argument("--out", default="benchmarks/results/variations")
    parser.add_argument("--data")
    args = parser.parse_args()
    model = runtime.load(args.model)
    dataset = model.skeletons[0]
    rate = datasets.ROW_RATE_HZ[dataset]
    observed_rows, horizon = int(round(args.observed * rate)), int(round(args.horizon * rate))
    takes, missing = load_test_takes(dataset, datasets.resolve_data_root(args.data))
    skeleton = get_skeleton(dataset)
    rng = np.random.default_rng(0)
    rows = {"matches": [], "noise": []}
    started = time.perf_counter()
    for take, take_rows in takes:
        windows = take_windows(take_rows, take.action, observed_rows, horizon, horizon,
                               args.stride)
        if windows is None:
            continue
        for observed, future in zip(windows.observed, windows.future, strict=True):
            absolute = rows_to_absolute(np.concatenate([observed, future]), skeleton)
            history = CanonicalMotion.from_frames(absolute[:observed_rows], skeleton, rate)
            truth = absolute[observed_rows:]
            rows["matches"].append(score_window(
                variations_by_matches(history, model, horizon, args.count, rate), truth, skeleton))
            rows["noise"].append(score_window(
                variations_by_noise(history, model, horizon, args.count, rate, rng), truth,
                skeleton))
        print(f"  {take}: {len(windows.observed)} windows, {time.perf_counter() - started:.0f} s",
              flush=True)
    results = {name: summary(r) for name, r in rows.items()}
    settings = (f"{args.model} on {dataset} test takes, N = {args.count}, observed "
                f"{args.observed:g} s, a window every {args.stride} rows")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    stem = out / f"variations_{args.model}"
    text = markdown(results, settings, args.horizon)
    stem.with_suffix(".md").write_text(text)
    stem.with_suffix(".json").write_text(
        json.dumps({"settings": settings, "not_evaluated": missing, "sources": results}) + "\n")
    print(text)


if __name__ == "__main__":
    main()
