"""Wall time of one rig round: read 2 s of history, write 5 s of predicted keys.

    .venv/bin/python benchmarks/rig_io.py [--repeats 5]

A 60-bone armature (the generated CMU rig's 38 bones and 22 finger bones the
mapping does not cover), bones in quaternion and Euler modes, a 30 fps scene
holding a keyed take. One round is what the Continue operator does with the
rig: bind it, read 50 samples at 25 Hz ending at the cut (fractional frames,
the depsgraph evaluated at each), and write 125 predicted samples as keys at
every scene frame from the cut (151 frames x 60 bones x 10 channels) into a
new action. Target: under 0.3 s.
"""

from __future__ import annotations

import argparse
import statistics
import time

import bpy
import numpy as np

from blender_addon import rig
from blender_addon.actions import fcurves_of
from motion_core.motion import CanonicalMotion
from motion_core.skeleton import CMU
from motion_core.timing import ModelClock
from sample_rigs.rigs import build_rig, key_take

FINGERS_PER_HAND = 11  # 22 extra bones: 60 in all


def sixty_bone_rig() -> bpy.types.Object:
    obj = build_rig(CMU, rotation_mode=("QUATERNION", "XYZ", "ZYX"), name="bench")
    bpy.context.view_layer.objects.active = obj
    bpy.ops.object.mode_set(mode="EDIT")
    for side in ("Left", "Right"):
        hand = obj.data.edit_bones[f"{side}Hand"]
        for i in range(FINGERS_PER_HAND):
            finger = obj.data.edit_bones.new(f"{side}Finger{i}")
            finger.head = hand.tail
            finger.tail = hand.tail + hand.vector * 0.5 + hand.z_axis * 0.01 * (i - 5)
            finger.parent = hand
    bpy.ops.object.mode_set(mode="OBJECT")
    assert len(obj.pose.bones) == 60
    return obj


def synthetic_take(frames: int) -> np.ndarray:
    """A smooth, swinging motion in data-set rows (no data set needed)."""
    t = np.arange(frames)[:, None] / 25.0
    phases = np.random.default_rng(0).uniform(0, 2 * np.pi, (1, 3 * CMU.num_joints))
    rows = np.zeros((frames, CMU.frame_width))
    rows[:, 3:] = 0.4 * np.sin(2 * np.pi * 0.8 * t + phases)
    rows[:, 2] = 1000.0 * t[:, 0]  # walking forward, mm
    return rows


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.fps, scene.render.fps_base = 30, 1.0
    obj = sixty_bone_rig()
    key_take(obj, synthetic_take(250), frame_step=30 / 25)  # 10 s of user animation
    cut = 90
    clock = ModelClock(25.0, rig.scene_fps(scene))
    prediction = CanonicalMotion.from_frames(synthetic_take(126), CMU, 25.0)
    timings, reads = [], []
    for _ in range(args.repeats):
        start = time.perf_counter()
        binding = rig.bind(obj, CMU)
        history = rig.read_motion(obj, binding, clock.history_instants(cut, 50), clock.rate_hz)
        read = time.perf_counter()
        action = rig.write_motion(obj, binding, prediction, cut)
        timings.append(time.perf_counter() - start)
        reads.append(read - start)
        keys = sum(len(c.keyframe_points) for c in fcurves_of(action, obj))
        bpy.data.actions.remove(action)
    assert len(history) == 50
    print(
        f"60-bone rig at 30 fps, Blender {bpy.app.version_string}: bind + read 2 s (50 samples) "
        f"+ write 5 s ({keys} keys): median {statistics.median(timings):.3f} s "
        f"(of which bind + read {statistics.median(reads):.3f} s), min {min(timings):.3f} s "
        f"over {args.repeats} runs (target < 0.3 s)"
    )


if __name__ == "__main__":
    main()
