"""Continue Motion's refusals and multi-armature runs, on the real bpy module: each case a
hostile tester found, checked so that the scene is left exactly as it was or every
target gets its own result."""

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from helpers import run_continue, snapshot  # noqa: E402

from blender_addon import actions, result_state, session  # noqa: E402
from motion_core.recipe import OWN_CYCLE  # noqa: E402
from sample_rigs.rigs import build_rig, walking_rig  # noqa: E402

CUT = 76  # at 25 fps: 3 s of history, 1 s of truth after it


@pytest.fixture
def scene(addon_scene):
    addon_scene.frame_set(CUT)
    return addon_scene


def walker(name="Walker", action=None):
    if action is None:
        return walking_rig(5.0, name=name)
    obj = build_rig("h36m", name=name)
    obj.animation_data_create().action = action
    actions.assign(obj, action)
    return obj


def select(*objects):
    for obj in bpy.data.objects:
        obj.select_set(obj in objects)
    bpy.context.view_layer.objects.active = objects[0]


def settings(model="constant-velocity", cut=CUT, horizon=1.0, **more):
    return session.ContinuationSettings(model=model, cut_frame=cut, horizon_seconds=horizon, **more)


def scene_state():
    """Every action's keys (as bytes: NaN compares equal), every object and what it plays."""
    state = {"objects": sorted(bpy.data.objects.keys())}
    for obj in bpy.data.objects:
        if obj.type == "ARMATURE":
            action = obj.animation_data.action if obj.animation_data else None
            state[obj.name] = (
                action.name if action else None,
                {k: {a: v.tobytes() for a, v in keys.items()}
                 for k, keys in snapshot(action, obj).items()} if action else None,
            )
    state["actions"] = sorted(bpy.data.actions.keys())
    return state


def test_two_armatures_sharing_one_action_each_keep_their_result(scene):
    first = walker("First")
    second = walker("Second", first.animation_data.action)
    select(first, second)
    assert run_continue(scene, "constant-velocity") == {"FINISHED"}
    results = [first.animation_data.action, second.animation_data.action]
    assert None not in results and results[0] != results[1]
    assert all(a.name.startswith("walk.continued") for a in results)
    assert bpy.data.actions.get("walk") is not None  # the user's take, untouched
    for obj in (first, second):
        assert result_state.read(obj).variations[0].action == obj.animation_data.action
    # Discarding one leaves the other's result alone.
    session.discard_continuation(first)
    assert first.animation_data.action.name == "walk"
    assert second.animation_data.action == results[1] and results[1].name in bpy.data.actions


def test_one_bad_target_of_two_changes_nothing(scene):
    good = walker("Good")
    bad = build_rig("h36m", name="Unanimated")
    select(good, bad)
    before = scene_state()
    with pytest.raises(RuntimeError, match="Unanimated has no animation"):
        run_continue(scene, "constant-velocity")
    assert scene_state() == before
    assert session.RESULT not in good


@pytest.mark.parametrize(
    ("cut", "pad"), [(-20, True), (0, False), (200, False), (126, True)]
)
def test_cuts_outside_the_take_are_refused(scene, cut, pad):
    obj = walker()
    before = scene_state()
    with pytest.raises(session.ContinuationError, match="outside Walker's take"):
        session.continue_armature(obj, scene, settings(cut=cut, pad_history=pad))
    assert scene_state() == before


def test_the_last_key_is_a_valid_cut_and_has_no_truth(scene):
    obj = walker()
    last = int(actions.frame_range(obj.animation_data.action)[1])
    result = session.continue_armature(obj, scene, settings(cut=last))
    assert result.error_mm is None and result.frames[0] == last + 1


def test_an_action_without_keys_is_refused(scene):
    obj = walker("Empty", bpy.data.actions.new("empty"))
    before = scene_state()
    with pytest.raises(session.ContinuationError, match="no keys"):
        session.continue_armature(obj, scene, settings())
    assert scene_state() == before


@pytest.mark.parametrize(
    ("scale", "message"), [((-1.0, 1.0, 1.0), "mirrored"), ((0.0, 0.0, 0.0), "zero scale")]
)
def test_mirrored_or_flattened_rigs_are_refused(scene, scale, message):
    obj = walker()
    obj.scale = scale
    bpy.context.view_layer.update()
    before = scene_state()
    with pytest.raises(session.ContinuationError, match=message):
        session.continue_armature(obj, scene, settings())
    assert scene_state() == before


def test_nan_keys_after_the_cut_leave_finite_errors_and_say_so(scene):
    obj = walker()
    for curve in actions.fcurves_of(obj.animation_data.action, obj):
        points = curve.keyframe_points
        for k in range(len(points)):
            if points[k].co.x > CUT + 10:
                points[k].co.y = float("nan")
        curve.update()
    result = session.continue_armature(obj, scene, settings())
    assert result.error_mm is not None and np.all(np.isfinite(result.error_mm))
    assert len(result.error_mm) < 25 and any("NaN" in w for w in result.warnings)
    stored = result_state.read(obj).variations[0]
    assert all(np.isfinite(stored.error_mm)) and len(stored.error_seconds) == len(stored.error_mm)


def test_a_minute_keeps_the_hips_above_the_floor(scene):
    obj = walker()
    history_heights = [obj.pose.bones["Hips"].head.z]
    result = session.continue_armature(obj, scene, settings(horizon=60.0))
    assert result.frames[-1] == CUT + 60 * 25
    heights = []
    for frame in (CUT + 250, CUT + 1000, CUT + 1500):
        scene.frame_set(frame)
        heights.append((obj.matrix_world @ obj.pose.bones["Hips"].head).z)
    scene.frame_set(CUT)
    history_heights.append((obj.matrix_world @ obj.pose.bones["Hips"].head).z)
    assert min(heights) > 0.5 * max(history_heights)


def test_a_later_cut_reads_the_take_not_the_previous_result(scene):
    """Re-running at a later cut while the last result is assigned: the history and the
    pose at the cut come from the user's take, so the result is what a first run gives."""
    obj = walker()
    session.continue_armature(obj, scene, settings("zero-velocity", cut=40))
    again = session.continue_armature(obj, scene, settings("zero-velocity", cut=CUT))
    session.discard_continuation(obj)
    fresh = session.continue_armature(obj, scene, settings("zero-velocity", cut=CUT))
    np.testing.assert_allclose(again.error_mm, fresh.error_mm, rtol=1e-6)


def test_up_to_four_seconds_of_history_are_read_where_the_take_has_them(scene):
    obj = walker()  # 5 s at 25 fps: frames 1-125
    assert len(session.prepare(obj, scene, settings(cut=120)).history) == 100  # 4 s
    assert len(session.prepare(obj, scene, settings(cut=76)).history) == 76  # all 3 s there are
    short = session.prepare(obj, scene, settings(cut=26))  # 1 s: what there is
    assert len(short.history) == 26 and any("1.00 s of history" in w for w in short.warnings)
    padded = session.prepare(obj, scene, settings("cha", cut=26, pad_history=True))
    assert len(padded.history) == 50 and any("padded" in w for w in padded.warnings)  # CHA's 2 s


def test_the_slow_down_warning_comes_only_where_the_takes_cycle_does_not_take_over(scene):
    obj = walker()  # a walk cycle: it repeats
    handed = session.continue_armature(obj, scene, settings("dgcn", cut=120, horizon=2.0))
    assert handed.recipe.plays_on == OWN_CYCLE
    assert not any("slows down" in w for w in handed.warnings)
    plain = session.continue_armature(
        obj, scene, settings("dgcn", cut=120, horizon=2.0, long_method="model")
    )
    assert any("slows down" in w for w in plain.warnings)
