"""The add-on end to end on the real bpy module: Continue Motion, Apply, Discard, errors."""

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from helpers import run_continue, snapshot  # noqa: E402

from blender_addon import actions, mapping, result_state, session  # noqa: E402
from blender_addon.ghost import GHOST_OF, ghost_of  # noqa: E402
from motion_core import datasets  # noqa: E402
from motion_core.root_motion import rows_to_absolute  # noqa: E402
from motion_core.skeleton import H36M  # noqa: E402
from sample_rigs.rigs import build_rig, key_take  # noqa: E402

CUT = 76  # scene frame; at 25 fps the take's first 3 s are history


def settings(model="constant-velocity", cut=CUT, horizon=1.0, **more):
    return session.ContinuationSettings(model=model, cut_frame=cut, horizon_seconds=horizon, **more)


@pytest.fixture
def scene(addon_scene):
    return addon_scene


@pytest.fixture
def walking(data_root):
    return datasets.load_take(datasets.h36m_take(5, "walking", 1), data_root)[100:250]


def make_rig(scene, take):
    obj = build_rig("h36m", name="Walker")
    key_take(obj, rows_to_absolute(take, H36M), start_frame=1, action_name="walk")
    bpy.context.view_layer.objects.active = obj
    obj.select_set(True)
    scene.frame_set(CUT)
    return obj


def world_heads(obj, frame):
    bpy.context.scene.frame_set(frame)
    return np.array([tuple(obj.matrix_world @ b.head) for b in obj.pose.bones])


def test_continue_motion_keeps_the_original_and_adds_a_ghost(scene, walking):
    obj = make_rig(scene, walking)
    original = obj.animation_data.action
    before = snapshot(original, obj)
    assert run_continue(scene) == {"FINISHED"}
    result = obj.animation_data.action
    assert result.name == "walk.continued" and result != original
    after = snapshot(original, obj)
    assert before.keys() == after.keys()
    for channel, keys in before.items():
        for attribute, values in keys.items():
            np.testing.assert_array_equal(values, after[channel][attribute], err_msg=str(channel))
    # Keys at every scene frame of the horizon, on a mapped bone's rotation.
    curve = actions.fcurves_of(result, obj).find(
        'pose.bones["LeftUpLeg"].rotation_quaternion', index=0
    )
    frames = actions.read_keys(curve)["co"][:, 0]
    assert set(range(CUT + 1, CUT + 26)) <= set(np.round(frames).astype(int))
    ghost = ghost_of(obj)
    assert ghost is not None and ghost.name == "Walker_ghost" and ghost[GHOST_OF] == obj
    assert ghost.animation_data.action == original and ghost.hide_select
    # The ghost plays the truth: its bones are where the original action puts them.
    truth_heads = world_heads(ghost, CUT + 10)
    with session.playing(obj, original):
        np.testing.assert_allclose(world_heads(obj, CUT + 10), truth_heads, atol=1e-6)
    # Re-running replaces, it does not stack.
    assert run_continue(scene, "constant-velocity") == {"FINISHED"}
    assert len([a for a in bpy.data.actions if a.name.startswith("walk.continued")]) == 1
    assert len([o for o in bpy.data.objects if o.get(GHOST_OF) == obj]) == 1


def test_reported_error_is_the_mpjpe_of_the_two_actions(scene, walking):
    obj = make_rig(scene, walking)
    assert run_continue(scene, "constant-velocity") == {"FINISHED"}
    state = result_state.read(obj).variations[0]
    reported = np.array(state.error_scene)
    ghost = ghost_of(obj)
    root = obj.pose.bones[0].name
    independent = []
    for k in range(1, 26):
        heads = []
        for armature in (obj, ghost):
            scene.frame_set(CUT + k)
            root_matrix = np.array(armature.matrix_world @ armature.pose.bones[root].matrix)
            world = np.array(
                [(*(armature.matrix_world @ b.head), 1.0) for b in armature.pose.bones]
            )
            heads.append(
                (np.linalg.inv(root_matrix) @ world.T).T[:, :3] * np.linalg.norm(root_matrix[:3, 0])
            )
        independent.append(np.linalg.norm(heads[0] - heads[1], axis=-1).mean())
    np.testing.assert_allclose(reported, independent, rtol=1e-4, atol=1e-6)
    np.testing.assert_allclose(np.array(state.error_mm), reported / 0.001, rtol=1e-6)


def test_apply_writes_into_the_original_and_discard_restores(scene, walking):
    obj = make_rig(scene, walking)
    original = obj.animation_data.action
    before = snapshot(original, obj)
    assert run_continue(scene) == {"FINISHED"}
    assert bpy.ops.motion.discard_continuation() == {"FINISHED"}
    assert obj.animation_data.action == original and ghost_of(obj) is None
    assert "walk.continued" not in bpy.data.actions and session.RESULT not in obj
    assert run_continue(scene, "constant-velocity") == {"FINISHED"}
    predicted_heads = world_heads(obj, CUT + 20)
    assert bpy.ops.motion.apply_continuation() == {"FINISHED"}
    assert obj.animation_data.action == original
    np.testing.assert_allclose(world_heads(obj, CUT + 20), predicted_heads, atol=1e-5)
    after = snapshot(original, obj)
    for channel, keys in before.items():  # keys up to the cut are the user's, untouched
        kept = keys["co"][:, 0] <= CUT
        np.testing.assert_array_equal(after[channel]["co"][: kept.sum()], keys["co"][kept])


def scene_state(obj):
    return (
        sorted(bpy.data.actions.keys()),
        sorted(bpy.data.objects.keys()),
        obj.animation_data.action if obj.animation_data else None,
        {
            k: {a: v.tobytes() for a, v in keys.items()}  # bytes: NaN keys compare equal
            for k, keys in snapshot(obj.animation_data.action, obj).items()
        }
        if obj.animation_data and obj.animation_data.action
        else None,
    )


@pytest.mark.parametrize(
    "problem", ["short history", "no animation", "unmapped", "nan keys", "bad weights"]
)
def test_bad_input_is_refused_and_changes_nothing(scene, walking, tmp_path, problem):
    obj = make_rig(scene, walking)
    cut, model, expected = CUT, "constant-velocity", None
    if problem == "short history":
        cut, expected = 1, "history"
    elif problem == "no animation":
        obj.animation_data.action = None
        expected = "no animation"
    elif problem == "unmapped":  # the stored mapping names a bone renamed since
        mapping.mapping_for(obj.data, "h36m")
        obj.data.bones["LeftHand"].name = "Paw"
        expected = "LeftHand"
    elif problem == "nan keys":
        curve = actions.fcurves_of(obj.animation_data.action, obj)[5]
        curve.keyframe_points[40].co.y = float("nan")
        curve.update()  # as an edit in the UI would: handles follow the key
        scene.frame_set(CUT)
        expected = "NaN"
    else:
        bad = tmp_path / "broken.npz"
        bad.write_bytes(b"PK\x03\x04 not really a zip")
        model, expected = str(bad), "broken.npz"
    before = scene_state(obj)
    with pytest.raises(session.ContinuationError, match=expected):
        session.continue_armature(obj, scene, settings(model, cut))
    assert scene_state(obj) == before
    if problem != "bad weights":  # the operator reports the same refusal
        scene.frame_set(cut)
        with pytest.raises(RuntimeError, match=expected):
            run_continue(scene, "constant-velocity")
        assert scene_state(obj) == before


def test_every_operator_is_undoable_and_headless_undo_is_checked_where_it_exists(scene, walking):
    from blender_addon import operators

    for cls in operators.CLASSES:
        assert {"REGISTER", "UNDO"} <= set(cls.bl_options), cls.__name__
    if not bpy.ops.ed.undo.poll():
        pytest.skip(
            "the bpy module runs without a window, so ed.undo cannot run headless; the UNDO "
            "flags are checked above and Discard's restore is tested separately"
        )
    obj = make_rig(scene, walking)
    original = obj.animation_data.action
    run_continue(scene)
    bpy.ops.ed.undo()
    assert obj.animation_data.action == original and ghost_of(obj) is None


def test_a_cancelled_long_prediction_changes_nothing(scene, walking):
    obj = make_rig(scene, walking)
    before = scene_state(obj)
    plan = session.prepare(obj, scene, settings(horizon=3.0))
    steps = session.predict_steps(plan)
    assert 0 < next(steps) <= 1.0  # the first pass ran; Esc now abandons the rest
    del steps
    assert scene_state(obj) == before


def test_long_horizons_key_every_frame_to_the_end(scene, walking):
    obj = make_rig(scene, walking)
    result = session.continue_armature(obj, scene, settings(horizon=2.0))
    assert result.frames[-1] == CUT + 50 and len(result.error_mm) == 50
    curve = actions.fcurves_of(result.action, obj).find(
        'pose.bones["RightLeg"].rotation_quaternion', index=1
    )
    assert set(range(CUT + 1, CUT + 51)) <= set(
        np.round(actions.read_keys(curve)["co"][:, 0]).astype(int)
    )


@pytest.mark.slow
def test_the_shipped_model_beats_zero_velocity_at_400_ms_on_8_s5_windows(scene, data_root):
    from motion_core import protocol, runtime

    if "dgcn-h36m" not in runtime.available():
        pytest.skip("no shipped dgcn-h36m weights in motion_core/weights yet")
    windows = protocol.standard_windows("h36m", "walking", data_root)
    errors = {"dgcn": [], "zero-velocity": []}
    for observed, future in zip(windows.observed, windows.future, strict=True):
        take = np.concatenate([observed, future])
        for model in errors:
            bpy.ops.wm.read_factory_settings(use_empty=True)
            scene = bpy.context.scene
            scene.render.fps = 25
            obj = build_rig("h36m", name="Walker")
            key_take(obj, rows_to_absolute(take, H36M), start_frame=1, action_name="walk")
            result = session.continue_armature(obj, scene, settings(model, 50))
            errors[model].append(result.error_mm[9])  # 400 ms
    assert np.mean(errors["dgcn"]) < np.mean(errors["zero-velocity"])
