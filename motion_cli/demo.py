"""The README's main job: continue a generated walk in Blender and compare with the truth.

    python -m motion_cli.demo [--take PATH] [--out DIR] [--model NAME] [--no-render]

Without ``--take`` it builds the embedded default: an H3.6M-skeleton rig with a
6 s keyframed walk cycle the project generates (no data set needed), saved as
``DIR/walk.blend``. It then runs the batch pipeline on it (or on the given
.blend, .bvh or data-set file): cut at 4 s (60 % of a given take), predict 1 s
with the model, key it into a new action, add the ghost, render the comparison,
and print the error table against zero-velocity.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import bpy

from motion_cli import batch
from motion_core import runtime
from motion_core.continuation import MODEL_FAMILIES
from motion_core.protocol import HORIZONS_MS
from motion_core.root_motion import rows_to_absolute
from motion_core.sample_takes import walk_cycle
from motion_core.skeleton import H36M

WALK_SECONDS, CUT_SECONDS = 6.0, 4.0


def default_model(skeleton: str = "h36m") -> str:
    """The best-measured shipped angle model for the skeleton (DGCN, then CHA), else a
    baseline."""
    for family in MODEL_FAMILIES:
        if f"{family}-{skeleton}" in runtime.available():
            return family
    return "constant-velocity"


def build_walk(path: Path) -> Path:
    from sample_rigs.rigs import build_rig, key_take

    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.fps, scene.render.fps_base = 25, 1.0
    obj = build_rig("h36m", name="Walker")
    action = key_take(
        obj, rows_to_absolute(walk_cycle(H36M, WALK_SECONDS), H36M), action_name="walk"
    )
    scene.frame_start, scene.frame_end = 1, int(action.frame_range[1])
    path.parent.mkdir(parents=True, exist_ok=True)
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    return path


def error_table(errors: dict) -> str:
    horizon = errors["horizon_ms"]
    shown = [ms for ms in HORIZONS_MS if ms in horizon]
    rows = [
        ("zero-velocity", errors["zero_velocity_error_mm"]),
        (errors["model"], errors["model_error_mm"]),
    ]
    lines = ["| model | " + " | ".join(f"{ms} ms" for ms in shown) + " | mean |",
             "|---|" + "---|" * (len(shown) + 1)]  # fmt: skip
    for name, values in rows:
        picked = [values[horizon.index(ms)] for ms in shown]
        lines.append(
            f"| {name} | "
            + " | ".join(f"{v:.1f}" for v in picked)
            + f" | {sum(values) / len(values):.1f} |"
        )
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
    args = parser.parse_args(argv)
    started = time.perf_counter()
    model = args.model or default_model()
    if args.take is None:
        source = build_walk(args.out / "walk.blend")
        cut = ["--cut", str(int(CUT_SECONDS * 25) + 1)]
    else:
        source, cut = args.take, ["--cut-fraction", "0.6"]
    batch_args = [str(source), "--out", str(args.out), "--model", model, "--horizon", "1.0", *cut]
    code = batch.main(batch_args + (["--no-render"] if args.no_render else []))
    if code:
        print((args.out / "summary.md").read_text())
        return code
    result = args.out / source.name.split(".")[0]
    errors = json.loads((result / "errors.json").read_text())
    print(
        f"\n{source.name}: cut at frame {errors['cut_frame']}, 1 s predicted with {errors['model']}"
    )
    print("Joint-position error (MPJPE, mm of the canonical skeleton) against the truth:\n")
    print(error_table(errors))
    print(f"\nOutputs in {result}: result.blend, errors.json, errors.svg"
          + ("" if args.no_render else ", comparison.mp4, strip.png")
          + f"  ({time.perf_counter() - started:.0f} s)")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
