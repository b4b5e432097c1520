"""The live preview: the continuation from the playhead, drawn without writing anything."""

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from helpers import selected_walker, snapshot  # noqa: E402

from blender_addon import actions, preview, rig  # noqa: E402
from motion_core.kinematics import CANONICAL_TO_BLENDER, forward_kinematics  # noqa: E402
from motion_core.skeleton import H36M  # noqa: E402

CUT = 100


@pytest.fixture
def walker(addon_scene):
    obj = selected_walker(addon_scene, CUT)
    addon_scene.motion_continuation.model = "dgcn"
    return obj


def test_the_preview_shows_what_continue_writes_and_writes_nothing(addon_scene, walker):
    take = walker.animation_data.action
    before_keys, before_actions = snapshot(take, walker), len(bpy.data.actions)
    addon_scene.motion_continuation.live_preview = True  # the toggle draws at once
    shown = preview.current()
    assert shown is not None and preview.current_error() is None
    assert shown.joints.shape == (6, H36M.num_joints, 3)  # the cut, then every 0.2 s to 1 s
    np.testing.assert_allclose(shown.seconds, [0.0, 0.2, 0.4, 0.6, 0.8, 1.0])
    # Nothing the animator made was touched: the same action, keys, frame and datablocks.
    assert walker.animation_data.action.name == "walk"
    assert len(bpy.data.actions) == before_actions and addon_scene.frame_current == CUT
    after = snapshot(take, walker)
    assert after.keys() == before_keys.keys()
    assert all(np.array_equal(after[c][a], before_keys[c][a]) for c in after for a in after[c])

    assert bpy.ops.motion.continue_motion() == {"FINISHED"}
    instants = CUT + shown.seconds * addon_scene.render.fps
    written = rig.read_motion(walker, rig.bind(walker, H36M), instants, 25.0, addon_scene)
    world = forward_kinematics(written.frames, H36M) @ CANONICAL_TO_BLENDER.T * 0.001
    assert np.abs(world - shown.joints).max() < 1e-4  # metres: what Continue keyed


def test_a_change_makes_a_new_preview_and_no_change_reuses_it(addon_scene, walker):
    addon_scene.motion_continuation.live_preview = True
    first = preview.current()
    assert preview.refresh() is first  # nothing changed
    addon_scene.frame_set(CUT + 10)
    moved = preview.refresh()
    assert moved is not first and not np.allclose(moved.joints, first.joints)
    curve = next(c for c in actions.fcurves_of(walker.animation_data.action, walker)
                 if "LeftUpLeg" in c.data_path and "rotation" in c.data_path)
    curve.keyframe_points[CUT + 8].co[1] += 0.3  # an edit just before the cut (frame 109)
    curve.update()
    edited = preview.refresh()
    assert edited is not moved and not np.allclose(edited.joints, moved.joints)


def test_a_change_schedules_one_refresh_and_the_toggle_off_clears(addon_scene, walker):
    addon_scene.motion_continuation.live_preview = True
    addon_scene.frame_set(CUT + 3)  # the frame-change handler asks for a refresh
    assert bpy.app.timers.is_registered(preview._on_timer)
    addon_scene.motion_continuation.live_preview = False
    assert preview.current() is None


def test_where_continue_would_refuse_the_preview_says_why(addon_scene, walker):
    addon_scene.frame_set(3)  # too little history before the playhead
    addon_scene.motion_continuation.live_preview = True
    assert preview.current() is None
    assert "history before the cut" in preview.current_error()


def test_the_segments_join_each_joint_to_its_parent_later_poses_fainter(addon_scene, walker):
    addon_scene.motion_continuation.live_preview = True
    shown = preview.current()
    points, colours = preview.segments(shown)
    bones = int((H36M.parents >= 0).sum())
    assert len(points) == len(colours) == 2 * bones * len(shown.joints)
    np.testing.assert_allclose(points[0], shown.joints[0, H36M.parents[1]])
    assert colours[0][3] == 1.0 and colours[-1][3] == pytest.approx(0.3)
