"""Parity through Blender: a data-set test take keyed onto generated rigs of other rest
poses, proportions, rotation modes and frame rates, continued with Continue Motion, reads
back as the runtime's own prediction on the same rows.

Stated tolerances: the rows the add-on reads are the data set's rows to 1e-4 rad where
the rig has the data's proportions (history instants fall on the keys; a stretched rig's
bones cannot all point the canonical way, so its rows are its own); the keys read back
are the runtime's prediction on the rows the add-on read to 1e-4 rad on every mapped
joint's local rotation at every keyed scene frame of the horizon (float32 keys and
Blender's evaluation of them are all that separate the two).
"""

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from blender_addon import rig, session  # noqa: E402
from motion_core import datasets, runtime  # noqa: E402
from motion_core.continuation import continue_motion  # noqa: E402
from motion_core.motion import CanonicalMotion  # noqa: E402
from motion_core.retarget import resample_motion  # noqa: E402
from motion_core.root_motion import rows_to_absolute  # noqa: E402
from motion_core.rotations import expmap_to_rotmat, geodesic_angle  # noqa: E402
from motion_core.skeleton import get_skeleton  # noqa: E402
from motion_core.timing import ModelClock  # noqa: E402
from motion_core.tuning import TUNING  # noqa: E402
from sample_rigs.rigs import build_rig, key_take  # noqa: E402

TOLERANCE_RAD = 1e-4
CASES = [  # skeleton, model, take, scene fps, rest pose, rotation mode, vertical stretch
    ("h36m", "dgcn-h36m", datasets.h36m_take(5, "walking", 1), 24, "t", "XYZ", 1.0),
    ("h36m", "dgcn-h36m", datasets.h36m_take(5, "eating", 2), 30, "a", "QUATERNION", 1.15),
    ("h36m", "cha-h36m", datasets.h36m_take(5, "greeting", 1), 60, "zero", "ZXY", 0.9),
    ("cmu", "dgcn-cmu", datasets.cmu_take("test", "walking", 1), 24, "zero", "QUATERNION", 1.1),
    ("cmu", "dgcn-cmu", datasets.cmu_take("test", "jumping", 1), 60, "t", "AXIS_ANGLE", 1.0),
]


def stretch(obj, factor: float) -> None:
    """Other proportions: every bone's rest position scaled along the vertical."""
    bpy.context.view_layer.objects.active = obj
    bpy.ops.object.mode_set(mode="EDIT")
    for bone in obj.data.edit_bones:
        bone.head.z *= factor
        bone.tail.z *= factor
    bpy.ops.object.mode_set(mode="OBJECT")


@pytest.mark.parametrize(("skeleton", "model", "take", "fps", "rest", "mode", "factor"), CASES)
def test_continue_motion_reads_back_as_the_runtime_prediction(
    data_root, skeleton, model, take, fps, rest, mode, factor
):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.fps, scene.render.fps_base = fps, 1.0
    predictor = runtime.load(model)
    clock = ModelClock(predictor.rate_hz, fps)
    rows = datasets.load_take(take, data_root)
    frames = rows_to_absolute(rows[: 400], get_skeleton(skeleton))
    obj = build_rig(skeleton, rest=rest, rotation_mode=mode, name="Parity")
    stretch(obj, factor)
    key_take(obj, frames, start_frame=1, frame_step=clock.frames_per_row)
    count = clock.rows_in(TUNING.history_seconds)
    # The cut on a key that is also a whole frame, with a full history before it.
    cut_row = next(r for r in range(count, 300) if abs(r * clock.frames_per_row % 1) < 1e-9)
    cut = int(round(1 + cut_row * clock.frames_per_row))
    settings = session.ContinuationSettings(model=model, cut_frame=cut, horizon_seconds=1.0)
    plan = session.prepare(obj, scene, settings)
    read = plan.history
    joints = np.flatnonzero(plan.binding.mapped)[1:]  # the root's trajectory is tested apart

    def angle(a: CanonicalMotion, b: CanonicalMotion) -> np.ndarray:
        return geodesic_angle(
            expmap_to_rotmat(a.expmaps[:, joints]), expmap_to_rotmat(b.expmaps[:, joints])
        )

    if factor == 1.0:
        data_rows = read.with_frames(frames[cut_row - len(read) + 1 : cut_row + 1])
        assert angle(read, data_rows).max() < TOLERANCE_RAD
    result = session.continue_armature(obj, scene, settings)
    expected = continue_motion(
        read, predictor, clock.rows_in(1.0),
        blend_rows=read.rows_for(settings.blend_seconds, at_least=0),
    ).motion
    keyed = result.frames
    read_back = rig.read_motion(obj, plan.binding, keyed, fps, scene)
    wanted = resample_motion(expected, np.arange(len(expected)), clock.rows_at(cut, keyed), fps)
    error = angle(read_back, wanted)
    assert error.max() < TOLERANCE_RAD, (error.max(), keyed[np.argmax(error.max(-1))])
