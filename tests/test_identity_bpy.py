"""Who the take and the result are, whatever they are called: the result state points at
its actions (renames, deletions, Shift+D copies and a selectable ghost are each a case a
hostile tester found), and the settings that name things (the stored mapping, the
horizon in frames) say what they mean."""

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from helpers import snapshot  # noqa: E402

from blender_addon import mapping, result_state, session  # noqa: E402
from blender_addon.ghost import ghost_of  # noqa: E402
from sample_rigs.rigs import walking_rig  # noqa: E402

CUT = 76  # at 25 fps: 3 s of history, 1 s of truth after it


@pytest.fixture
def walker(addon_scene):
    obj = walking_rig(5.0)
    for other in bpy.data.objects:
        other.select_set(other == obj)
    bpy.context.view_layer.objects.active = obj
    addon_scene.frame_set(CUT)
    return obj


def continued(obj, model="constant-velocity", horizon=1.0, variations=1):
    settings = session.ContinuationSettings(
        model=model, cut_frame=CUT, horizon_seconds=horizon, variations=variations
    )
    return session.continue_armature(obj, bpy.context.scene, settings)


def keys(action, obj):
    return {c: {a: v.tobytes() for a, v in k.items()} for c, k in snapshot(action, obj).items()}


def test_discard_after_renaming_the_take_gives_it_back(walker):
    take = walker.animation_data.action
    continued(walker)
    take.name = "walk (final)"
    assert bpy.ops.motion.discard_continuation() == {"FINISHED"}
    assert walker.animation_data.action == take and ghost_of(walker) is None


def test_discard_after_the_take_was_deleted_is_refused_and_apply_keeps_the_result(walker):
    take = walker.animation_data.action
    result = continued(walker).action
    before = keys(result, walker)
    bpy.data.actions.remove(take)
    with pytest.raises(session.ContinuationError, match="walk was deleted.*only copy"):
        session.discard_continuation(walker)
    assert walker.animation_data.action == result and keys(result, walker) == before
    with pytest.raises(session.ContinuationError, match="walk was deleted"):
        continued(walker)
    assert bpy.ops.motion.apply_continuation() == {"FINISHED"}
    assert walker.animation_data.action == result and keys(result, walker) == before
    assert not result_state.has(walker) and ghost_of(walker) is None


def test_apply_after_renaming_the_result_writes_it(walker):
    take = walker.animation_data.action
    result = continued(walker).action
    result.name = "my edit"
    expected = {c: k["co"][k["co"][:, 0] > CUT] for c, k in snapshot(result, walker).items()}
    assert bpy.ops.motion.apply_continuation() == {"FINISHED"}
    assert walker.animation_data.action == take and "my edit" not in bpy.data.actions
    applied = snapshot(take, walker)
    for channel, after in expected.items():
        got = applied[channel]["co"]
        np.testing.assert_allclose(got[got[:, 0] > CUT], after, atol=1e-6)


@pytest.mark.parametrize("duplicate_actions", [True, False])
def test_apply_on_a_shift_d_copy_leaves_the_original_its_result(walker, duplicate_actions):
    bpy.context.preferences.edit.use_duplicate_action = duplicate_actions
    result = continued(walker).action
    before = keys(result, walker)
    assert bpy.ops.object.duplicate() == {"FINISHED"}  # Shift+D of the selected walker
    copy = bpy.context.view_layer.objects.active
    assert copy != walker and result_state.has(copy)
    assert (copy.animation_data.action != result) == duplicate_actions
    session.apply_continuation(copy)
    assert walker.animation_data.action == result and keys(result, walker) == before
    assert result_state.read(walker).variations[0].action == result
    assert ghost_of(walker) is not None
    session.discard_continuation(walker)
    assert walker.animation_data.action.name == "walk"
    bpy.context.preferences.edit.use_duplicate_action = True


def test_the_ghost_made_selectable_is_refused(walker):
    take = walker.animation_data.action
    before = keys(take, walker)
    continued(walker)
    ghost = ghost_of(walker)
    ghost.hide_select = False
    with pytest.raises(session.ContinuationError, match="Walker_ghost is the ghost of Walker"):
        continued(ghost)
    assert not result_state.has(ghost) and keys(take, walker) == before


def test_a_mapping_that_came_back_as_text_says_what_to_do(walker):
    walker.data[mapping.PROPERTY] = '{"h36m": {"Hips": "Hips"}}'  # as an FBX round trip leaves it
    with pytest.raises(session.ContinuationError, match="is a str.*delete it.*map the bones"):
        continued(walker)
    assert not result_state.has(walker)


def test_the_result_state_points_at_its_actions_and_keeps_the_take_without_a_fake_user(walker):
    take = walker.animation_data.action
    take.use_fake_user = False
    result = continued(walker, "dgcn", horizon=2.0, variations=2)
    state = result_state.read(walker)
    assert state.take == take and [v.action for v in state.variations] == [
        result.action, bpy.data.actions["walk.continued.2"]
    ]
    assert not take.use_fake_user and take.users >= 1  # the state's pointer keeps it saved
    assert bpy.ops.motion.apply_continuation() == {"FINISHED"}
    assert not take.use_fake_user
    take.use_fake_user = True
    continued(walker)
    assert bpy.ops.motion.discard_continuation() == {"FINISHED"}
    assert take.use_fake_user


def test_a_horizon_in_frames_goes_past_60_frames(walker):
    props = bpy.context.scene.motion_continuation
    props.horizon_unit = "FRAMES"
    props.horizon_frames = 250  # 10 s at 25 fps
    assert props.horizon_frames == 250
    assert props.continuation_settings(bpy.context.scene).horizon_seconds == pytest.approx(10.0)
    props.horizon_frames = 25 * 61  # past 60 s: refused, saying so
    with pytest.raises(session.ContinuationError, match="at most 60 s"):
        props.continuation_settings(bpy.context.scene)


@pytest.mark.parametrize("override", [False, True])
def test_a_linked_armature_or_take_is_refused(walker, tmp_path, override):
    library = tmp_path / "character.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(library), copy=True)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.fps = 25
    with bpy.data.libraries.load(str(library), link=True) as (_, linked):
        linked.objects = ["Walker"]
    obj = linked.objects[0]
    scene.collection.objects.link(obj)
    if override:
        obj = obj.override_create(remap_local_usages=True)
    take = obj.animation_data.action
    assert take.library is not None
    scene.frame_set(CUT)
    with pytest.raises(session.ContinuationError, match="linked from .*make it local"):
        continued(obj)
    assert not result_state.has(obj) and ghost_of(obj) is None
    assert obj.animation_data.action == take


def test_a_state_saved_with_names_is_read_by_them(walker):
    """A file saved before the state kept pointers: its names are looked up once."""
    take = walker.animation_data.action
    result = continued(walker).action
    walker[result_state.KEY] = {"original": take.name, "model": "constant-velocity",
                                "skeleton": "h36m", "cut_frame": CUT, "action": result.name,
                                "method": "held", "error_mm": [1.0], "error_seconds": [0.04],
                                "error_scene": [0.001]}
    state = result_state.read(walker)
    assert state.take == take and state.variations[0].action == result
    assert session.playing_variation(walker) == 1 and state.variations[0].error_mm == (1.0,)
    name = result.name
    assert bpy.ops.motion.discard_continuation() == {"FINISHED"}
    assert walker.animation_data.action == take and name not in bpy.data.actions
