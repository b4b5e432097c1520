"""Where the take plays through more than one plain action (another object's slot, the
NLA, influence and blending, layers, time remapping, bones that do not inherit, object
motion), the result either reproduces the pose before the cut or Continue refuses,
saying what to change, and nothing is written (cases of a hostile round)."""

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from helpers import snapshot  # noqa: E402

from blender_addon import actions, result_state, session  # noqa: E402
from sample_rigs.rigs import build_rig, walking_rig  # noqa: E402

CUT = 76  # at 25 fps: 3 s of history, 1 s of truth after it
LAYERED = bpy.app.version >= (4, 4, 0)


def walker(name="Walker"):
    return walking_rig(5.0, name=name, action_name=f"{name} walk")


@pytest.fixture
def scene(addon_scene):
    addon_scene.frame_set(CUT)
    return addon_scene


def settings(model="constant-velocity", **more):
    return session.ContinuationSettings(model=model, cut_frame=CUT, horizon_seconds=1.0, **more)


def every_action():
    """Every action's every slot's keys, as bytes."""
    objects = [o for o in bpy.data.objects if o.animation_data]
    return {(a.name, o.name): {c: {k: v.tobytes() for k, v in keys.items()}
                               for c, keys in snapshot(a, o).items()}
            for a in bpy.data.actions for o in objects}


def assert_refused(obj, scene, match):
    before = every_action(), sorted(bpy.data.actions.keys())
    with pytest.raises(session.ContinuationError, match=match):
        session.continue_armature(obj, scene, settings())
    assert (every_action(), sorted(bpy.data.actions.keys())) == before
    assert not result_state.has(obj)


@pytest.mark.skipif(not LAYERED, reason="slots came with Blender 4.4")
def test_another_objects_action_with_no_slot_assigned_is_refused(scene):
    first = walker("First")
    second = build_rig("h36m", name="Second")
    second.animation_data_create().action = first.animation_data.action
    second.animation_data.action_slot = None
    assert_refused(second, scene, "none of its slots.*pick Second's slot")


def test_nla_tweak_mode_is_refused_for_continue_apply_and_discard(scene):
    obj = walker()
    take = obj.animation_data.action
    session.continue_armature(obj, scene, settings())
    result = obj.animation_data.action
    track = obj.animation_data.nla_tracks.new()
    track.strips.new("strip", 1, bpy.data.actions.new("layer"))
    obj.animation_data.use_tweak_mode = True
    before = every_action()
    for act in (session.apply_continuation, session.discard_continuation,
                lambda o: session.continue_armature(o, scene, settings())):
        with pytest.raises(session.ContinuationError, match="tweak mode.*Tab"):
            act(obj)
    assert every_action() == before and result_state.read(obj).take == take
    obj.animation_data.use_tweak_mode = False
    assert obj.animation_data.action == result


def test_an_nla_strip_under_the_action_is_refused(scene):
    obj = walker()
    layer = obj.animation_data.action.copy()
    obj.animation_data.nla_tracks.new().strips.new("under", 1, layer)
    assert_refused(obj, scene, "NLA track .* mute the NLA tracks, or bake")


@pytest.mark.parametrize(("influence", "blend"), [(0.5, "REPLACE"), (1.0, "ADD")])
def test_a_partial_or_blended_action_is_refused(scene, influence, blend):
    obj = walker()
    obj.animation_data.action_influence = influence
    obj.animation_data.action_blend_type = blend
    assert_refused(obj, scene, "influence .* set the influence to 1 and the blending to Replace")


def test_time_remapping_is_refused(scene):
    obj = walker()
    scene.render.frame_map_old, scene.render.frame_map_new = 100, 200
    assert_refused(obj, scene, r"remaps time \(100 -> 200")


def test_bones_that_do_not_inherit_rotation_are_refused(scene):
    obj = walker()
    obj.data.bones["LeftForeArm"].use_inherit_rotation = False
    assert_refused(obj, scene, "LeftForeArm do not inherit rotation")


def test_an_animated_parent_moving_after_the_cut_is_refused(scene):
    obj = walker()
    parent = bpy.data.objects.new("Dolly", None)
    scene.collection.objects.link(parent)
    obj.parent = parent
    dolly = bpy.data.actions.new("dolly")
    curve = actions.new_fcurve(actions.fcurves_of(dolly, parent, create=True), "location", 0, None)
    curve.keyframe_points.add(2)
    curve.keyframe_points.foreach_set("co", [1.0, 0.0, 125.0, 2.0])
    curve.update()
    actions.assign(parent, dolly)
    assert_refused(obj, scene, "moves after the cut .*its parent Dolly")


def test_the_takes_object_keys_after_the_cut_do_not_leak_and_a_held_pose_holds(scene):
    obj = walker()
    take = obj.animation_data.action
    curves = actions.fcurves_of(take, obj)
    curve = actions.new_fcurve(curves, "location", 1, None)  # the object walks on its own
    curve.keyframe_points.add(3)
    curve.keyframe_points.foreach_set("co", [1.0, 0.0, 76.0, 1.5, 125.0, 2.5])
    curve.update()
    scene.frame_set(CUT)
    at_cut = obj.location.y
    result = session.continue_armature(
        obj, scene, settings("zero-velocity", root_motion="in_place")
    ).action
    held = actions.fcurves_of(result, obj).find("location", index=1)
    keys = actions.read_keys(held)["co"]
    assert keys[:, 0].max() <= CUT and held.extrapolation == "CONSTANT"
    heads = []
    for frame in (CUT, CUT + 10, CUT + 25):
        scene.frame_set(frame)
        assert obj.location.y == pytest.approx(at_cut, abs=1e-6)
        heads.append(np.array(obj.matrix_world @ obj.pose.bones["Hips"].head))
    np.testing.assert_allclose(heads[1:], [heads[0]] * 2, atol=1e-4)  # was 1.0 m off
    session.apply_continuation(obj)
    scene.frame_set(CUT + 25)
    assert obj.location.y == pytest.approx(at_cut, abs=1e-6)
