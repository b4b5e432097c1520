"""Seconds per rendered comparison frame (a script, not a test).

    .venv/bin/python benchmarks/render_speed.py [--engine workbench|eevee] [--size WxH]
        [--frames N] [--bare]

A generated H3.6M rig walks (wearing the generated skinned body unless
``--bare``); the zero-velocity baseline continues it for 1 s, which gives the
scene the batch renders: the prediction and its ghost. The comparison is staged
at the size given (default the batch's) and ``--frames`` frames are rendered the
way the batch renders them: each rendered once, labelled, written as a video
frame, the strip's panels taken from them, the video encoded. Printed: the
staging time, the seconds per frame over the whole (rendering, labels, PNG
files, encoding) and the median of the render calls alone. Target: under 2 s a
frame at the default size with Workbench.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # motion_cli, from the checkout

import bpy  # noqa: E402
import gpu  # noqa: E402
import numpy as np  # noqa: E402

from blender_addon import ghost, session  # noqa: E402
from motion_cli import batch, body, render  # noqa: E402
from motion_core.continuation import ContinuationSettings  # noqa: E402
from motion_core.root_motion import rows_to_absolute  # noqa: E402
from motion_core.sample_takes import walk_cycle  # noqa: E402
from motion_core.skeleton import H36M  # noqa: E402
from sample_rigs.rigs import build_rig, key_take  # noqa: E402

CUT = 60


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--engine", choices=render.ENGINES, default="workbench")
    parser.add_argument("--size", type=batch._size, default=render.FRAME_SIZE)
    parser.add_argument("--frames", type=int, default=12)
    parser.add_argument("--bare", action="store_true", help="bone shapes instead of the body")
    args = parser.parse_args()
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.fps = 25
    obj = build_rig("h36m", name="Walker")
    key_take(obj, rows_to_absolute(walk_cycle(H36M, 4.0), H36M), action_name="walk")
    if not args.bare:
        body.add_body(obj)
    settings = ContinuationSettings(model="zero-velocity", cut_frame=CUT, horizon_seconds=1.0)
    session.continue_armature(obj, scene, settings)
    frames = CUT - 5 + np.arange(args.frames)
    started = time.perf_counter()
    stage = render.stage_comparison(
        scene, obj, ghost.ghost_of(obj), frames, CUT, args.engine, args.size
    )
    staged = time.perf_counter() - started
    with tempfile.TemporaryDirectory() as folder:
        started = time.perf_counter()
        render.render_comparison(
            stage, frames, frames[:: max(1, len(frames) // render.STRIP_PANELS)],
            lambda frame: [f"frame {frame}", "error 0 mm"], render.legend_entries("bench", True),
            "benchmark", Path(folder), 25.0,
        )
        whole = time.perf_counter() - started
        renders = []
        for frame in frames[:5]:
            started = time.perf_counter()
            render.render_frame(stage, int(frame), Path(folder) / "alone.png")
            renders.append(time.perf_counter() - started)
    figure = "bone shapes" if args.bare else "skinned body"
    print(f"{args.engine}, {args.size[0]}x{args.size[1]}, {figure}, {args.frames} frames "
          f"(Blender {bpy.app.version_string}, {gpu.platform.renderer_get()}):")
    print(f"  staging {staged:.2f} s; {whole / args.frames:.2f} s a frame in all; "
          f"render and read-back alone, median {statistics.median(renders):.2f} s")


if __name__ == "__main__":
    main()
