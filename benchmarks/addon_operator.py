"""Wall time of the whole Continue Motion operator on one rig (a script, not a test).

    .venv/bin/python benchmarks/addon_operator.py [--model dgcn] [--repeats 5]

A generated H3.6M rig carries a 4 s walk keyed at 30 fps; the operator reads 2 s
of history before the cut, predicts 1 s, keys it, makes the ghost and measures
the error. The first run is the warm-up (weights load, caches); the median of
the following runs is the figure. Target: under 0.5 s.
"""

from __future__ import annotations

import argparse
import statistics
import time

import bpy

import blender_addon
from motion_core import runtime
from motion_core.motion import CanonicalMotion
from motion_core.retarget import resample_motion
from motion_core.root_motion import rows_to_absolute
from motion_core.sample_takes import walk_cycle
from motion_core.skeleton import H36M
from sample_rigs.rigs import build_rig, key_take


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument(
        "--model", default="dgcn" if "dgcn-h36m" in runtime.available() else "constant-velocity"
    )
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    bpy.ops.wm.read_factory_settings(use_empty=True)
    blender_addon.register()
    scene = bpy.context.scene
    scene.render.fps = 30
    obj = build_rig("h36m", name="Walker")
    walk = CanonicalMotion.from_frames(
        rows_to_absolute(walk_cycle(H36M, 4.0), H36M), H36M, 25.0
    )
    times = [t * 25 / 30 for t in range(120)]  # 4 s of 30 fps frames, in 25 Hz steps
    key_take(obj, resample_motion(walk, range(len(walk)), times, 30.0).frames, action_name="walk")
    bpy.context.view_layer.objects.active = obj
    settings = scene.motion_continuation
    settings.model, settings.horizon = args.model, 1.0
    scene.frame_set(75)  # 2.5 s in: 2 s of history before the cut, truth after it
    runs = []
    for _ in range(args.repeats + 1):
        start = time.perf_counter()
        assert bpy.ops.motion.continue_motion() == {"FINISHED"}
        runs.append(time.perf_counter() - start)
    bones = len(obj.pose.bones)
    print(f"Continue Motion, {bones} bones, 30 fps, 2 s history -> 1 s with {args.model}")
    warm = statistics.median(runs[1:])
    print(f"first run {runs[0]:.3f} s; warm median {warm:.3f} s over {args.repeats}")


if __name__ == "__main__":
    main()
