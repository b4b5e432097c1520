"""The README's main job: continue a generated walk in Blender and compare with the truth.

    python -m motion_cli.demo [--take PATH] [--out DIR] [--model NAME] [--no-render]
        [--images DIR]

Without ``--take`` it builds the embedded defaults (no data set needed): an
H3.6M-skeleton rig with a 6 s keyframed walk cycle the project generates, saved
as ``DIR/walk.blend``, and the same rig and walk wearing a generated skinned
body (:mod:`motion_cli.body`), saved as ``DIR/walk_character.blend``. It then
runs the batch pipeline on them (or on the given .blend, .bvh or data-set
file): cut at 4 s (60 % of a given take), predict 1 s with the model, key it
into a new action, add the ghost, render the comparison, and print the error
table against zero-velocity and the world-space figures (the hips' travel, the planted
feet's speed; :mod:`motion_core.world_measures`). ``--images DIR`` copies the strips there as the
README's pictures: ``comparison_strip.png`` (the bare rig) and
``comparison_character.png`` (the body).
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from pathlib import Path

import bpy

from motion_cli import batch, body
from motion_core import runtime
from motion_core.continuation import MODEL_FAMILIES
from motion_core.protocol import HORIZONS_MS

WALK_SECONDS, CUT_SECONDS = 6.0, 4.0
PICTURES = {"walk": "comparison_strip.png", "walk_character": "comparison_character.png"}
DEMO_VIDEO_FPS = 12.5  # every other frame of the 25 fps walks: the demo shows in under a minute


def default_model(skeleton: str = "h36m") -> str:
    """The best-measured shipped angle model for the skeleton (DGCN, then CHA), else a
    baseline."""
    for family in MODEL_FAMILIES:
        if f"{family}-{skeleton}" in runtime.available():
            return family
    return "constant-velocity"


def build_walk(path: Path, with_body: bool = False) -> Path:
    """The generated walk on a generated rig (with a skinned body) saved as ``path``."""
    from sample_rigs.rigs import walking_rig

    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.fps, scene.render.fps_base = 25, 1.0
    obj = walking_rig(WALK_SECONDS)
    action = obj.animation_data.action
    if with_body:
        body.add_body(obj)
    scene.frame_start, scene.frame_end = 1, int(action.frame_range[1])
    path.parent.mkdir(parents=True, exist_ok=True)
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    return path


def error_table(errors: dict) -> str:
    """The model's and zero-velocity's error at the standard horizons the run reached."""
    horizon = [round(ms) for ms in errors["horizon_ms"]]
    shown = [ms for ms in HORIZONS_MS if ms in horizon]
    rows = [
        ("zero-velocity", errors["baselines"]["zero-velocity"]["error_mm"]),
        (errors["model"], errors["model_error_mm"]),
    ]
    lines = ["| model | " + " | ".join(f"{ms} ms" for ms in shown) + " | mean |"]
    lines.append("|---|" + "---|" * (len(shown) + 1))
    for name, values in rows:
        picked = [values[horizon.index(ms)] for ms in shown]
        finite = [v for v in values if v is not None]
        cells = ["-" if v is None else f"{v:.1f}" for v in picked]
        lines.append(f"| {name} | " + " | ".join(cells) + f" | {sum(finite) / len(finite):.1f} |")
    return "\n".join(lines)


def world_table(world: dict) -> str:
    """The world-space figures of the result, and the truth's where it has them
    (:func:`motion_cli.world.world_measures_for_result`; "-" where there is nothing to
    measure)."""

    def shown(value, scale: float = 1.0, digits: int = 2) -> str:
        return "-" if value is None else f"{scale * value:.{digits}f}"

    def of_walking_speed(skate) -> str:  # a planted foot's speed, % of the truth's travel
        travel = world["truth_travel_1s"]
        return "-" if skate is None or not travel else f"{100 * skate / travel:.1f}"

    rows = [
        ("hips' ground travel in 1 s (rig heights)",
         shown(world["model_travel_1s"]), shown(world["truth_travel_1s"])),
        ("travel error at 400 ms / 1 s (over the truth's travel)",
         f"{shown(world['model_travel_error_400ms'])} / {shown(world['model_travel_error_1s'])}",
         "-"),
        ("frames moving against the truth's heading (%)",
         shown(world["model_against_heading"], 100, 0),
         shown(world["truth_against_heading"], 100, 0)),
        ("hips' height error (% of the rig's height)",
         shown(world["model_height_error"], 100, 1), "-"),
        ("planted foot's speed (% of the truth's walking speed)",
         of_walking_speed(world["model_skate"]), of_walking_speed(world["truth_skate"])),
        ("deepest foot below the floor (% of the rig's height)",
         shown(world["model_penetration"], 100, 1), "-"),
    ]
    lines = ["| world space | result | truth |", "|---|---|---|"]
    lines += [f"| {label} | {result} | {truth} |" for label, result, truth in rows]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m motion_cli.demo", description=__doc__.split("\n")[0]
    )
    parser.add_argument(
        "--take", type=Path, help="a .blend, .bvh or H3.6M / CMU file instead of the generated walk"
    )
    parser.add_argument("--out", type=Path, default=Path("demo_out"))
    parser.add_argument("--model", help="default: the shipped DGCN (else CHA) weights")
    parser.add_argument("--no-render", action="store_true")
    parser.add_argument("--images", type=Path, help="copy the generated walks' strips here")
    args = parser.parse_args(argv)
    started = time.perf_counter()
    model = args.model or default_model()
    if args.take is None:
        sources = [build_walk(args.out / "walk.blend"),
                   build_walk(args.out / "walk_character.blend", with_body=True)]
        cut = ["--cut", str(int(CUT_SECONDS * 25) + 1)]
    else:
        sources, cut = [args.take], ["--cut-fraction", "0.6"]
    batch_args = [*map(str, sources), "--out", str(args.out), "--model", model,
                  "--horizon", "1.0", "--video-fps", str(DEMO_VIDEO_FPS), *cut]
    code = batch.main(batch_args + (["--no-render"] if args.no_render else []))
    if code:
        print((args.out / "summary.md").read_text())
        return code
    folders = [args.out / name for name in batch.output_names(sources)]
    errors = json.loads((folders[0] / "errors.json").read_text())
    print(
        f"\n{sources[0].name}: cut at frame {errors['cut_frame']}, 1 s predicted with "
        f"{errors['model']}"
    )
    print("Joint-position error (MPJPE, mm of the canonical skeleton) against the truth:\n")
    print(error_table(errors))
    print("\nIn world space, from Blender's evaluated pose against the take:\n")
    print(world_table(errors["world"]))
    if args.images is not None and args.take is None and not args.no_render:
        args.images.mkdir(parents=True, exist_ok=True)
        for folder in folders:
            shutil.copyfile(folder / "strip.png", args.images / PICTURES[folder.name])
        print(f"\nPictures in {args.images}: {', '.join(PICTURES.values())}")
    outputs = "result.blend, errors.json, errors.svg, errors.png"
    if not args.no_render:
        outputs += ", comparison.mp4, strip.png"
    print(f"\nOutputs in {', '.join(map(str, folders))}: {outputs}; {args.out / 'report.html'}"
          f"  ({time.perf_counter() - started:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
