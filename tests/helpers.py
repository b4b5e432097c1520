"""What many tests share: running the add-on's operators as a user would, comparing an
action's keys, the batch's generated inputs.

The generated walking rig every Blender test continues is
:func:`sample_rigs.rigs.walking_rig`.
"""

from pathlib import Path

import bpy
import numpy as np

from blender_addon import actions, rig
from motion_core.root_motion import rows_to_absolute
from motion_core.sample_takes import walk_cycle
from motion_core.skeleton import H36M
from sample_rigs.bvh import write_bvh
from sample_rigs.rigs import walking_rig


def snapshot(action, obj) -> dict[tuple[str, int], dict]:
    """Every channel's keys (co, handles, interpolation, ...), for checking that an
    action did not change. -> {(data_path, index): {attribute: (K, ...) array}}"""
    curves = actions.fcurves_of(action, obj)
    return {(c.data_path, c.array_index): actions.read_keys(c) for c in curves}


def walk_bvh(path: Path, seconds: float = 4.0) -> Path:
    """A generated walk of ``seconds`` at 25 fps on the H3.6M skeleton, as BVH (the
    batch's inputs)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    write_bvh(path, rows_to_absolute(walk_cycle(H36M, seconds), H36M), H36M)
    return path


def selected_walker(scene, cut: int, seconds: float = 6.0):
    """The generated walking rig, active and selected, the playhead at ``cut``."""
    obj = walking_rig(seconds)
    bpy.context.view_layer.objects.active = obj
    obj.select_set(True)
    scene.frame_set(cut)
    return obj


def run_continue(scene, model="zero-velocity", horizon=1.0):
    """Continue Motion from the panel's settings, as the button runs it; -> its result set."""
    settings = scene.motion_continuation
    settings.model, settings.horizon = model, horizon
    return bpy.ops.motion.continue_motion()


def played_walk(seconds: float = 5.0):
    """The procedural walk as a plain generated rig plays it: canonical motion read from
    Blender's evaluated pose, one row a scene frame from frame 1 (the scene's fps)."""
    plain = walking_rig(seconds, name="Walk source")
    scene = bpy.context.scene
    frames = np.arange(1, int(round(seconds * 25)) + 1)  # the walk's keys: 25 a second
    motion = rig.read_motion(plain, rig.bind(plain, H36M), frames, rig.scene_fps(scene))
    bpy.data.objects.remove(plain)
    return motion


def world_matrices(obj, names, frames) -> np.ndarray:
    """Evaluated pose-bone matrices of ``names`` in world space at scene ``frames``.
    -> (F, B, 4, 4)."""
    out = []
    for frame in frames:
        bpy.context.scene.frame_set(int(frame))
        evaluated = obj.evaluated_get(bpy.context.evaluated_depsgraph_get())
        world = np.array(evaluated.matrix_world)
        out.append([world @ np.array(evaluated.pose.bones[name].matrix) for name in names])
    return np.array(out)
