"""World space through Blender: the hips' path the add-on writes is the core's
continuation's, and the world-space measures of a result read Blender's evaluated pose."""

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from blender_addon import session  # noqa: E402
from motion_cli.world import (  # noqa: E402
    rest_height,
    world_bone_matrices,
    world_measures_for_result,
)
from motion_core.continuation import ContinuationSettings, run_steps  # noqa: E402
from motion_core.retarget import world_targets_from_canonical  # noqa: E402
from motion_core.root_motion import rows_to_absolute  # noqa: E402
from motion_core.sample_takes import walk_cycle  # noqa: E402
from motion_core.skeleton import H36M  # noqa: E402
from sample_rigs.rigs import build_rig, key_take  # noqa: E402

pytestmark = pytest.mark.bpy
FPS, CUT = 25, 101  # the demo's: 4 s of the generated walk, a key on every frame


def walker(rest: str = "zero", fps: int = FPS) -> tuple:
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.fps, scene.render.fps_base = fps, 1.0
    obj = build_rig("h36m", rest=rest, rotation_mode="XYZ", name="Walker")
    key_take(obj, rows_to_absolute(walk_cycle(H36M, 6.0), H36M), frame_step=fps / 25,
             action_name="walk")
    return obj, scene


@pytest.mark.parametrize(("rest", "fps"), [("zero", 25), ("t", 30)])
def test_the_hips_world_path_written_is_the_cores_continuation(rest, fps):
    obj, scene = walker(rest, fps)
    cut = int(round(1 + 4.0 * fps))
    settings = ContinuationSettings(model="dgcn", cut_frame=cut, horizon_seconds=1.0)
    plan = session.prepare(obj, scene, settings)
    (expected,) = run_steps(session.predict_steps(plan))
    assert expected.recipe.travel_on_feet and expected.feet_held  # the root travelled on the feet
    result = session.continue_armature(obj, scene, settings)
    _, hips = world_targets_from_canonical(plan.binding, expected.motion)  # (rows, 3)
    rows = plan.clock.rows_at(cut, result.frames)  # between rows the keys play linearly
    wanted = np.stack([np.interp(rows, np.arange(len(hips)), hips[:, i]) for i in range(3)], -1)
    (written,) = world_bone_matrices([obj], result.frames, scene)
    got = written[:, plan.binding.root_bone, :3, 3]
    assert np.abs(got - wanted).max() < 1e-3  # 1 mm on a rig in metres
    travelled = np.linalg.norm(got[-1, :2] - got[0, :2])
    assert travelled > 0.5  # it walks on (about 1.3 m/s), it does not stand


def test_world_measures_of_the_demo_walk_find_its_feet_planted():
    obj, scene = walker()
    session.continue_armature(
        obj, scene, ContinuationSettings(model="dgcn", cut_frame=CUT, horizon_seconds=1.0)
    )
    world = world_measures_for_result(obj, scene, 1.0)
    assert world["cut_frame"] == CUT and world["frames"] == FPS
    assert scene.frame_current == 1  # the frame shown is given back
    walking = world["truth_travel_1s"]  # rig heights in 1 s
    assert walking > 0.5
    assert world["truth_skate"] < 0.05 * walking  # the generated take plants its feet
    assert world["model_travel_error_1s"] < 0.5
    assert world["model_against_heading"] <= 0.05
    assert world["still_travel_error_1s"] == pytest.approx(1.0)
    assert rest_height(obj) > 1.5
