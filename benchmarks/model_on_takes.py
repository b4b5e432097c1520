"""What a model alone does on the real-take corpus, and what makes it lose (a script).

    .venv/bin/python benchmarks/model_on_takes.py [--models NAME ...] [--variants V ...]
        [--cuts N] [--out FILE]

Each corpus take (``benchmarks/corpus``) is loaded as the batch loads it, bound to the
H3.6M skeleton by the add-on and read at 25 Hz; at the same cuts as
``benchmarks/real_takes.py`` the model continues the 2 s before the cut for 1 s at the
model's edge (:mod:`motion_core.model_edge`: the take coded the data set's way, its
mirror image averaged in, the drift removed), with nothing of the recipe after it (no
check, no cycle, no seam blend). The error is the mean joint distance (mm) to the
truth over 1 s with the root zeroed as the protocols do (the add-on continues the
root's heading and path itself), divided by holding the last pose's; a take's ratio
is the mean over its cuts.

Variants of the model's input isolate a cause:

* ``as-is``: the model's input as the add-on gives it;
* ``z-clipped``: every used column clipped to the training mean +- 3 std (a column
  H3.6M barely moves, normalised, is far outside what the model saw);
* ``root-still``: the history's root columns zero (no travel, no turn), the pose kept;
* ``one-second``: only the last 1 s, its first row repeated before it (input length);
* ``raw``: no mirror image, no drift removal.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import bpy  # noqa: E402
import numpy as np  # noqa: E402
from real_takes import cut_frames  # noqa: E402  (the real-take benchmark's cuts)

from blender_addon import rig  # noqa: E402
from motion_cli.batch import load_input  # noqa: E402
from motion_core import model_edge  # noqa: E402
from motion_core.continuation import resolve_predictor  # noqa: E402
from motion_core.kinematics import forward_kinematics  # noqa: E402
from motion_core.skeleton import ROW_RATE_HZ, get_skeleton  # noqa: E402

CORPUS = ROOT / "corpus"
MANIFEST = ROOT / "benchmarks" / "corpus" / "manifest.json"
SKELETON = "h36m"
HISTORY_ROWS, FUTURE_ROWS = 50, 25  # 2 s and 1 s at 25 Hz
VARIANTS = ("as-is", "z-clipped", "root-still", "one-second", "raw")
CLIP_Z = 3.0


def take_windows(path: Path, cuts: int) -> list[np.ndarray]:
    """A corpus take -> canonical frames (absolute root) around each cut, (75, W) each."""
    obj = load_input(path)
    scene = bpy.context.scene
    fps = rig.scene_fps(scene)
    start, end = obj.animation_data.action.frame_range
    binding = rig.bind(obj, get_skeleton(SKELETON))
    rate = ROW_RATE_HZ[SKELETON]
    windows = []
    for cut in cut_frames(start, end, fps, cuts):
        instants = cut + (np.arange(-HISTORY_ROWS + 1, FUTURE_ROWS + 1) * fps / rate)
        instants = np.clip(instants, start, end)
        windows.append(rig.read_motion(obj, binding, instants, rate, scene))
    return windows


def pose_positions(frames: np.ndarray, skeleton) -> np.ndarray:
    """Frames -> joint positions, the root zeroed. (T, W) -> (T, J, 3)"""
    return forward_kinematics(frames, skeleton, zero_root=True)


def continue_window(predictor, history, variant: str) -> np.ndarray:
    """The model's 1 s after ``history`` (canonical motion) -> its rows (25, W)."""
    skeleton = history.skeleton
    edge = model_edge.model_input(history, predictor)
    rows = edge.model_rows.copy()
    if variant == "z-clipped":
        mean, std = predictor.stats
        moving = std > 1e-3
        rows[:, moving] = np.clip(rows[:, moving], (mean - CLIP_Z * std)[moving],
                                  (mean + CLIP_Z * std)[moving])
    elif variant == "root-still":
        rows[:, :6] = 0.0
    elif variant == "one-second":
        rows[:-FUTURE_ROWS] = rows[-FUTURE_ROWS]
    learned = variant != "raw"
    steps = model_edge.predict_rows(
        predictor, rows[None], edge.rows[-1:], edge.held, FUTURE_ROWS, skeleton,
        mirror=learned, remove_drift=learned,
    )
    try:
        while True:
            next(steps)
    except StopIteration as done:
        return done.value[0]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--models", nargs="+", default=["cha", "dgcn"])
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=VARIANTS)
    parser.add_argument("--cuts", type=int, default=4)
    parser.add_argument("--out", type=Path)
    args = parser.parse_args(argv)
    skeleton = get_skeleton(SKELETON)
    predictors = {name: resolve_predictor(name, SKELETON) for name in args.models}
    takes = [t for t in json.loads(MANIFEST.read_text())["takes"] if t.get("humanoid", True)]
    results = {}  # take -> model -> variant -> ratio
    for take in takes:
        windows = take_windows(CORPUS / f"{take['id']}.{take['format']}", args.cuts)
        ratios = {}
        for name, predictor in predictors.items():
            ratios[name] = {}
            for variant in args.variants:
                per_cut = []
                for motion in windows:
                    history, truth = motion[:HISTORY_ROWS], motion.frames[HISTORY_ROWS:]
                    predicted = continue_window(predictor, history, variant)
                    target = pose_positions(truth, skeleton)
                    hold = np.repeat(history.frames[-1:], FUTURE_ROWS, 0)
                    model_error = np.linalg.norm(
                        pose_positions(predicted, skeleton) - target, axis=-1).mean()
                    hold_error = np.linalg.norm(
                        pose_positions(hold, skeleton) - target, axis=-1).mean()
                    per_cut.append(model_error / max(hold_error, 1e-6))
                ratios[name][variant] = float(np.mean(per_cut))
        results[take["id"]] = ratios
        print(take["id"], " ".join(f"{m} {v}={r:.2f}" for m, by in ratios.items()
                                   for v, r in by.items()), flush=True)
    columns = [(m, v) for m in args.models for v in args.variants]
    summary = {m: {} for m in args.models}
    for m, v in columns:
        found = [r[m][v] for r in results.values()]
        summary[m][v] = {"beats_hold": int(sum(x < 1 for x in found)),
                         "mean_ratio": float(np.mean(found)), "worst": float(max(found))}
    print("\n| take | " + " | ".join(f"{m} {v}" for m, v in columns) + " |")
    print("|---|" + "---|" * len(columns))
    for take, ratios in results.items():
        print(f"| {take} | " + " | ".join(f"{ratios[m][v]:.2f}" for m, v in columns) + " |")
    for label, key, form in (("beats hold", "beats_hold", f"{{}}/{len(results)}"),
                             ("mean ratio", "mean_ratio", "{:.2f}"), ("worst", "worst", "{:.2f}")):
        print(f"| {label} | " + " | ".join(form.format(summary[m][v][key]) for m, v in columns)
              + " |")
    if args.out:
        args.out.write_text(json.dumps({"takes": results, "summary": summary}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
