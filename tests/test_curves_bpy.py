"""The take's curves as the animator made them: a cut between spline keys keeps the motion
before it to float precision, F-modifiers stay, edits in the result before the cut
survive Apply, and a manual frame range is no truth (cases of a hostile round)."""

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from blender_addon import actions, session  # noqa: E402
from sample_rigs.rigs import walking_rig  # noqa: E402

CUT = 76  # at 25 fps: 3 s of history, between keys 71 and 81 of a take keyed every 10
BEFORE = np.linspace(1.0, CUT, 751)  # every tenth of a frame up to the cut
_KEY = bpy.types.Keyframe.bl_rna.properties


@pytest.fixture
def walker(addon_scene):
    obj = walking_rig(5.0)
    addon_scene.frame_set(CUT)
    return obj


def continued(obj, cut=CUT):
    settings = session.ContinuationSettings(
        model="constant-velocity", cut_frame=cut, horizon_seconds=1.0
    )
    return session.continue_armature(obj, bpy.context.scene, settings)


def sparse_take(obj, interpolation: str, step: int = 10) -> None:
    """Every ``step``-th key of the take, with ``interpolation`` and automatic handles,
    as a hand-keyed take would be."""
    value = _KEY["interpolation"].enum_items[interpolation].value
    for curve in actions.fcurves_of(obj.animation_data.action, obj):
        keys = {name: v[::step].copy() for name, v in actions.read_keys(curve).items()}
        keys["interpolation"][:] = value
        keys["handle_left_type"][:] = keys["handle_right_type"][:] = (
            _KEY["handle_left_type"].enum_items["AUTO_CLAMPED"].value
        )
        actions.write_keys(curve, keys)
        curve.update()


def curve_values(action, obj, frames) -> dict:
    """Every channel's value (its modifiers included) at ``frames``. -> {channel: (F,)}"""
    return {(c.data_path, c.array_index): np.array([c.evaluate(f) for f in frames])
            for c in actions.fcurves_of(action, obj)}


def assert_same_before_the_cut(action, obj, expected, tolerance=2e-6) -> None:
    """Every channel as ``expected`` up to the cut, within ``tolerance`` of its size
    (float32 keys evaluate to about 1e-7 of it)."""
    got = curve_values(action, obj, BEFORE)
    for channel, values in expected.items():
        scale = max(1.0, float(np.abs(values).max()))
        np.testing.assert_allclose(got[channel], values, rtol=0, atol=tolerance * scale,
                                   err_msg=str(channel))


@pytest.mark.parametrize(
    ("interpolation", "tolerance"),
    # A bounce's kinks fall between the Bezier keys that stand for it (1/32 frame apart).
    [("BEZIER", 2e-6), ("LINEAR", 2e-6), ("SINE", 2e-6), ("QUAD", 2e-6), ("BACK", 2e-6),
     ("ELASTIC", 2e-6), ("BOUNCE", 1e-4)],
)
def test_a_cut_between_spline_keys_keeps_the_motion_before_it(walker, interpolation, tolerance):
    sparse_take(walker, interpolation)
    take = walker.animation_data.action
    expected = curve_values(take, walker, BEFORE)
    result = continued(walker).action
    assert_same_before_the_cut(result, walker, expected, tolerance)
    session.apply_continuation(walker)
    assert_same_before_the_cut(take, walker, expected, tolerance)


def test_f_modifiers_on_the_take_are_kept_and_end_at_the_cut(walker):
    take = walker.animation_data.action
    curves = [c for c in actions.fcurves_of(take, walker) if c.data_path.endswith("location")]
    for curve in curves[:6]:
        noise = curve.modifiers.new("NOISE")
        noise.strength, noise.scale = 0.2, 5.0
    expected = curve_values(take, walker, BEFORE)
    result = continued(walker).action
    assert_same_before_the_cut(result, walker, expected)
    session.apply_continuation(walker)
    assert_same_before_the_cut(take, walker, expected)
    for curve in curves[:6]:
        (noise,) = curve.modifiers
        assert noise.type == "NOISE" and noise.use_restricted_range and noise.frame_end == CUT


def test_edits_in_the_result_before_the_cut_are_applied(walker):
    take = walker.animation_data.action
    result = continued(walker).action
    curve = actions.fcurves_of(result, walker).find('pose.bones["Hips"].location', index=2)
    point = next(p for p in curve.keyframe_points if p.co.x == 50)
    point.co.y += 0.25
    point.handle_left.y += 0.25
    point.handle_right.y += 0.25
    curve.update()
    edited = curve.evaluate(50)
    session.apply_continuation(walker)
    applied = actions.fcurves_of(take, walker).find('pose.bones["Hips"].location', index=2)
    assert applied.evaluate(50) == pytest.approx(edited, abs=1e-6)


def test_a_manual_frame_range_past_the_last_key_is_no_truth(walker):
    take = walker.animation_data.action
    take.use_frame_range = True
    take.frame_start, take.frame_end = 1, 175  # the keys end at 125
    result = continued(walker, cut=115)
    assert len(result.error_mm) == 10  # the rows up to frame 125, not 25 up to 140
