"""Headless batch predictions with rendered comparisons.

    python -m motion_cli.batch INPUT... --out DIR [--cut FRAME | --cut-fraction F]
        [--horizon SECONDS] [--model NAME] [--mapping auto|PRESET] [--no-render]
    blender -b -P motion_cli/batch.py -- INPUT... --out DIR ...

Inputs: ``.blend`` files (the first armature with an action is continued),
``.bvh`` files (Blender's bundled importer, at the file's own frame rate), and
data-set takes (H3.6M / CMU ``.txt`` or ``.txt.gz``, keyed at 25 fps onto a
generated rig). For each input, under ``DIR/<input name>/``: ``result.blend``
(the continued action and the ghost), ``comparison.mp4`` and ``strip.png``
(Workbench; the prediction orange, the truth cyan), ``errors.json`` (per 25 Hz
frame of the horizon: the model's and zero-velocity's error in canonical mm and
in scene units) and ``errors.svg`` (error against horizon). Then
``DIR/summary.json`` and ``DIR/summary.md`` over all inputs. A failing input is
reported and the others go on; the exit status is 1 if any failed.

Scripts embedded in .blend files never run: files open with auto-run off.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import traceback
from pathlib import Path

if __package__ in (None, ""):  # run as a script: blender -b -P motion_cli/batch.py
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import bpy  # noqa: E402
import numpy as np  # noqa: E402

from blender_addon import ghost, mapping, session
from motion_cli import render  # noqa: E402

DATASET_SUFFIXES = (".txt", ".txt.gz")
STRIP_FRAMES = 5


def _arguments(argv: list[str] | None) -> argparse.Namespace:
    if argv is None:
        argv = sys.argv[sys.argv.index("--") + 1 :] if "--" in sys.argv else sys.argv[1:]
    parser = argparse.ArgumentParser(
        prog="python -m motion_cli.batch", description=__doc__.split("\n")[0]
    )
    parser.add_argument(
        "inputs", nargs="+", type=Path, help=".blend, .bvh or data-set .txt[.gz] files"
    )
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    cut = parser.add_mutually_exclusive_group()
    cut.add_argument("--cut", type=int, help="scene frame of the cut (last observed frame)")
    cut.add_argument(
        "--cut-fraction", type=float, default=0.6, help="cut at this fraction of the take"
    )
    parser.add_argument("--horizon", type=float, default=1.0, help="seconds to predict (default 1)")
    parser.add_argument(
        "--model",
        default="dgcn",
        help="cha, dgcn, zero-velocity, constant-velocity or a weights file",
    )
    parser.add_argument(
        "--mapping", default="auto", help="auto, or a preset: canonical, mixamo, rigify"
    )
    parser.add_argument("--no-render", action="store_true", help="skip the video and the strip")
    return parser.parse_args(argv)


def _safe_open(path: Path) -> None:
    """Open a .blend without running any script it carries."""
    bpy.context.preferences.filepaths.use_scripts_auto_execute = False
    bpy.ops.wm.open_mainfile(filepath=str(path), load_ui=False, use_scripts=False)


def load_input(path: Path) -> bpy.types.Object:
    """Open or import one input into a fresh scene; -> the armature to continue."""
    name = path.name.lower()
    if name.endswith(".blend"):
        _safe_open(path)
    else:
        bpy.ops.wm.read_factory_settings(use_empty=True)
        bpy.context.preferences.filepaths.use_scripts_auto_execute = False
        if name.endswith(".bvh"):
            bpy.ops.import_anim.bvh(
                filepath=str(path), update_scene_fps=True, update_scene_duration=True
            )
        elif name.endswith(DATASET_SUFFIXES):
            _key_dataset_take(path)
        else:
            raise session.ContinuationError(
                f"{path.name}: not a .blend, .bvh or data-set .txt[.gz] file"
            )
    for obj in bpy.context.scene.objects:
        if (
            obj.type == "ARMATURE"
            and obj.animation_data
            and obj.animation_data.action
            and ghost.GHOST_OF not in obj
        ):
            bpy.context.view_layer.objects.active = obj
            return obj
    raise session.ContinuationError(f"{path.name}: no armature with an action in it")


def _key_dataset_take(path: Path) -> None:
    from motion_core.datasets import SUBSAMPLE, read_text_rows
    from motion_core.root_motion import rows_to_absolute
    from motion_core.skeleton import skeleton_for_width
    from sample_rigs.rigs import build_rig, key_take

    rows = read_text_rows(path)[::SUBSAMPLE]
    skeleton = skeleton_for_width(rows.shape[1])
    scene = bpy.context.scene
    scene.render.fps, scene.render.fps_base = 25, 1.0
    obj = build_rig(skeleton, name=path.name.split(".")[0])
    action = key_take(obj, rows_to_absolute(rows, skeleton), start_frame=1, action_name=obj.name)
    scene.frame_start, scene.frame_end = 1, int(action.frame_range[1])


def _apply_mapping_preset(obj, preset: str, skeleton: str) -> None:
    if preset == "auto":
        return
    if preset not in mapping.PRESETS[skeleton]:
        raise session.ContinuationError(
            f"no mapping preset {preset!r} for {skeleton}; use auto or one of "
            f"{', '.join(sorted(mapping.PRESETS[skeleton]))}"
        )
    names = [b.name for b in obj.data.bones]
    detected = mapping.detect_mapping(names, skeleton, presets=[preset])
    mapping.validate_mapping(detected.joints, skeleton, names)
    mapping.store_mapping(obj.data, skeleton, detected.joints)


def run_one(path: Path, args: argparse.Namespace) -> dict:
    started = time.perf_counter()
    obj = load_input(path)
    scene = bpy.context.scene
    skeleton = session.choose_skeleton(obj)
    _apply_mapping_preset(obj, args.mapping, skeleton)
    start, end = (float(f) for f in obj.animation_data.action.frame_range)
    cut = (
        args.cut if args.cut is not None else int(round(start + args.cut_fraction * (end - start)))
    )
    baseline = session.continue_armature(obj, scene, "zero-velocity", cut, args.horizon)
    session.discard_continuation(obj)
    result = session.continue_armature(obj, scene, args.model, cut, args.horizon)
    out = args.out / path.name.split(".")[0]
    out.mkdir(parents=True, exist_ok=True)
    fps = scene.render.fps / scene.render.fps_base
    steps = np.arange(1, 0 if result.error_mm is None else len(result.error_mm) + 1)
    errors = {
        "input": str(path),
        "model": result.model,
        "skeleton": result.skeleton,
        "cut_frame": int(cut),
        "scene_fps": fps,
        "frames": (cut + steps * fps / 25.0).round(4).tolist(),
        "horizon_ms": (steps * 40).tolist(),
        "model_error_mm": _listed(result.error_mm),
        "model_error_scene": _listed(result.error_scene),
        "zero_velocity_error_mm": _listed(baseline.error_mm),
        "zero_velocity_error_scene": _listed(baseline.error_scene),
        "warnings": result.warnings,
    }
    (out / "errors.json").write_text(json.dumps(errors, indent=2) + "\n")
    if result.error_mm is not None:
        (out / "errors.svg").write_text(error_plot(errors))
    if not args.no_render:
        last = int(np.ceil(cut + args.horizon * fps))
        frames = np.arange(max(int(start), int(cut - 0.5 * fps)), last + 1)
        render.setup_scene(scene, obj, ghost.ghost_of(obj), frames)
        render.render_strip(
            scene, np.linspace(cut, last, STRIP_FRAMES).round().astype(int), out / "strip.png"
        )
        render.render_video(scene, frames, out / "comparison.mp4")
    bpy.ops.wm.save_as_mainfile(filepath=str(out / "result.blend"), copy=True)
    return {
        "input": str(path),
        "status": "ok",
        "model": result.model,
        "cut_frame": int(cut),
        "mean_error_mm": _mean(result.error_mm),
        "zero_velocity_mean_error_mm": _mean(baseline.error_mm),
        "seconds": round(time.perf_counter() - started, 2),
        "outputs": str(out),
    }


def _listed(values) -> list[float] | None:
    return None if values is None else [round(float(v), 4) for v in values]


def _mean(values) -> float | None:
    return None if values is None else round(float(np.mean(values)), 3)


def error_plot(errors: dict, width: int = 480, height: int = 300) -> str:
    """Error against horizon for the model and zero-velocity, as an SVG."""
    series = [
        ("model_error_mm", "#f07000", errors["model"]),
        ("zero_velocity_error_mm", "#555555", "zero-velocity"),
    ]
    horizon = np.asarray(errors["horizon_ms"], dtype=float)
    top = max(max(errors[k] or [0]) for k, _, _ in series) * 1.1 or 1.0
    left, bottom = 50, height - 35

    def x(ms):
        return left + (width - left - 15) * ms / horizon[-1]

    def y(mm):
        return bottom - (bottom - 15) * mm / top

    middle = height / 2
    parts = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" '
        'font-family="sans-serif" font-size="11">',
        f'<line x1="{left}" y1="{bottom}" x2="{width - 10}" y2="{bottom}" stroke="black"/>',
        f'<line x1="{left}" y1="{bottom}" x2="{left}" y2="10" stroke="black"/>',
        f'<text x="{width / 2}" y="{height - 5}" text-anchor="middle">horizon (ms)</text>',
        f'<text x="12" y="{middle}" transform="rotate(-90 12 {middle})" '
        'text-anchor="middle">MPJPE (mm)</text>',
    ]
    for ms in (horizon[0], horizon[len(horizon) // 2], horizon[-1]):
        parts.append(
            f'<text x="{x(ms):.1f}" y="{bottom + 14}" text-anchor="middle">{ms:.0f}</text>'
        )
    for value in (0, top / 2, top / 1.1):
        parts.append(
            f'<text x="{left - 4}" y="{y(value) + 4:.1f}" text-anchor="end">{value:.0f}</text>'
        )
    for i, (key, colour, label) in enumerate(series):
        points = " ".join(
            f"{x(ms):.1f},{y(mm):.1f}" for ms, mm in zip(horizon, errors[key], strict=True)
        )
        parts.append(
            f'<polyline points="{points}" fill="none" stroke="{colour}" stroke-width="2"/>'
        )
        parts.append(f'<text x="{left + 10}" y="{22 + 14 * i}" fill="{colour}">{label}</text>')
    parts.append("</svg>")
    return "\n".join(parts) + "\n"


def summary_markdown(rows: list[dict]) -> str:
    lines = ["# Batch continuation summary", "",
             "| input | status | model | cut | mean error (mm) | zero-velocity (mm) | seconds |",
             "|---|---|---|---|---|---|---|"]  # fmt: skip
    for row in rows:
        if row["status"] == "ok":
            cells = (row["model"], row["cut_frame"], row["mean_error_mm"],
                     row["zero_velocity_mean_error_mm"], row["seconds"])  # fmt: skip
            lines.append(
                f"| {Path(row['input']).name} | ok | " + " | ".join(map(str, cells)) + " |"
            )
        else:
            lines.append(f"| {Path(row['input']).name} | failed: {row['error']} | | | | | |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    args = _arguments(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    rows = []
    for i, path in enumerate(args.inputs, start=1):
        print(f"[{i}/{len(args.inputs)}] {path.name} ...", flush=True)
        try:
            rows.append(run_one(path, args))
            print(
                f"[{i}/{len(args.inputs)}] {path.name}: mean error {rows[-1]['mean_error_mm']} mm",
                flush=True,
            )
        except Exception as error:  # one bad input must not stop the batch
            message = str(error).splitlines()[0] if str(error) else type(error).__name__
            rows.append({"input": str(path), "status": "failed", "error": message})
            print(
                f"[{i}/{len(args.inputs)}] {path.name}: FAILED: {message}",
                file=sys.stderr,
                flush=True,
            )
            if not isinstance(error, session.ContinuationError):
                traceback.print_exc()
    (args.out / "summary.json").write_text(json.dumps({"inputs": rows}, indent=2) + "\n")
    (args.out / "summary.md").write_text(summary_markdown(rows))
    failed = sum(row["status"] != "ok" for row in rows)
    print(f"{len(rows) - failed} done, {failed} failed; summary in {args.out / 'summary.md'}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
