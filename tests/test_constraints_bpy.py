"""Mapped bones whose pose constraints set (issue 24): Continue refuses, naming them."""

import bpy
import numpy as np
import pytest

pytestmark = pytest.mark.bpy

from blender_addon import session  # noqa: E402
from motion_core.continuation import ContinuationError, ContinuationSettings  # noqa: E402
from motion_core.root_motion import rows_to_absolute  # noqa: E402
from motion_core.sample_takes import walk_cycle  # noqa: E402
from motion_core.skeleton import H36M  # noqa: E402
from sample_rigs.rigs import build_rig, key_take  # noqa: E402

CUT = 76


def walker():
    obj = build_rig("h36m", name="Walker")
    key_take(obj, rows_to_absolute(walk_cycle(H36M, 5.0), H36M), action_name="walk")
    return obj


def continue_take(obj, scene):
    settings = ContinuationSettings(model="zero-velocity", cut_frame=CUT, horizon_seconds=0.5)
    return session.continue_armature(obj, scene, settings)


def test_a_copy_rotation_at_half_on_a_mapped_bone_is_refused_by_name(scene):
    obj = walker()
    copy = obj.pose.bones["LeftForeArm"].constraints.new("COPY_ROTATION")
    copy.target, copy.subtarget, copy.influence = obj, "RightForeArm", 0.5
    before = set(bpy.data.actions)
    with pytest.raises(ContinuationError, match=r"LeftForeArm \(LeftForeArm\) by Copy Rotation"
                                                r" \(Copy Rotation, influence 0.5\)"):
        continue_take(obj, scene)
    assert set(bpy.data.actions) == before  # nothing written


@pytest.mark.parametrize("influence, muted", [(0.0, False), (1.0, True)])
def test_constraints_that_do_not_act_are_no_reason_to_refuse(scene, influence, muted):
    obj = walker()
    copy = obj.pose.bones["Head"].constraints.new("COPY_ROTATION")
    copy.target, copy.subtarget, copy.influence, copy.mute = obj, "Hips", influence, muted
    limit = obj.pose.bones["Spine"].constraints.new("LIMIT_ROTATION")
    limit.use_limit_x = limit.use_limit_y = limit.use_limit_z = True
    limit.min_x = limit.min_y = limit.min_z = -np.pi
    limit.max_x = limit.max_y = limit.max_z = np.pi  # the walk stays inside
    assert continue_take(obj, scene).error_mm is not None
