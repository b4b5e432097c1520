"""Variations in the add-on on the real bpy module: one action each, switching which one
plays, Apply keeping it, Discard and re-running removing them all."""

import types

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from helpers import selected_walker, snapshot  # noqa: E402

from blender_addon import panels, result_state, session  # noqa: E402
from blender_addon.ghost import ghost_of  # noqa: E402

CUT = 76  # at 25 fps: 3 s of history, 2 s of truth after it
NAMES = ["walk.continued", "walk.continued.2", "walk.continued.3"]


def settings(variations=3, model="dgcn"):
    return session.ContinuationSettings(model=model, cut_frame=CUT, horizon_seconds=2.0,
                                        variations=variations)


@pytest.fixture
def walker(addon_scene):
    return selected_walker(addon_scene, CUT)


class _Recorder:
    """Stands in for a panel's layout: keeps the labels, ignores the rest."""

    def __init__(self, labels):
        self.labels, self.enabled = labels, True

    def label(self, text="", icon="NONE"):
        self.labels.append(text)

    def operator(self, *args, **kwargs):
        return types.SimpleNamespace()

    def prop(self, *args, **kwargs):
        pass

    def row(self, align=False):
        return self

    box = column = row


def panel_labels(scene) -> list[str]:
    """The labels the add-on's main panel draws now."""
    labels = []
    active = bpy.context.view_layer.objects.active
    context = types.SimpleNamespace(scene=scene, active_object=active)
    panels.VIEW3D_PT_motion_continuation.draw(types.SimpleNamespace(layout=_Recorder(labels)),
                                              context)
    return labels


def keys_of(action, obj):
    return {channel: {k: v.tobytes() for k, v in keys.items()}
            for channel, keys in snapshot(action, obj).items()}


def continued_actions():
    return sorted(a.name for a in bpy.data.actions if ".continued" in a.name)


def test_each_variation_is_its_own_action_and_the_first_is_the_default(addon_scene, walker):
    original = walker.animation_data.action
    before = keys_of(original, walker)
    default = session.continue_armature(walker, addon_scene, settings(1))
    default_keys = keys_of(default.action, walker)
    session.discard_continuation(walker)
    result = session.continue_armature(walker, addon_scene, settings(3))
    assert continued_actions() == NAMES
    assert walker.animation_data.action == result.action == bpy.data.actions[NAMES[0]]
    assert keys_of(result.action, walker) == default_keys
    state = result_state.read(walker)
    assert [v.action.name for v in state.variations] == NAMES == [
        v["action"] for v in result.variations
    ]
    assert all(len(v.error_mm) == 50 for v in state.variations)
    means = [np.mean(v.error_mm) for v in state.variations]
    assert len(set(np.round(means, 3))) == 3  # three different motions
    assert keys_of(original, walker) == before  # the user's take is untouched
    assert session.playing_variation(walker) == 1


def test_show_variation_plays_another_and_apply_keeps_it(addon_scene, walker):
    original = walker.animation_data.action
    session.continue_armature(walker, addon_scene, settings(3))
    assert bpy.ops.motion.show_variation(number=2) == {"FINISHED"}
    second = bpy.data.actions[NAMES[1]]
    state = result_state.read(walker)
    assert walker.animation_data.action == second and session.playing_variation(walker) == 2
    assert state.shown == 2 and session.shown_result(walker) == state.variations[1]
    assert state.variations[1].method != state.variations[0].method
    with pytest.raises(session.ContinuationError, match="variations 1 to 3, not 4"):
        session.show_variation(walker, 4)
    # Assigned by hand (the action editor), the third plays: the panel reports the third.
    walker.animation_data.action = bpy.data.actions[NAMES[2]]
    shown = session.shown_result(walker)
    assert shown == state.variations[2] and shown.method != state.variations[1].method
    assert f"{shown.method} from frame {CUT}" in panel_labels(addon_scene)
    session.show_variation(walker, 2)
    expected = {c: keys for c, keys in snapshot(second, walker).items()}
    assert bpy.ops.motion.apply_continuation() == {"FINISHED"}
    assert walker.animation_data.action == original and continued_actions() == []
    assert session.RESULT not in walker and ghost_of(walker) is None
    applied = snapshot(original, walker)
    for channel, keys in expected.items():
        after = keys["co"][:, 0] > CUT
        kept = applied[channel]["co"][applied[channel]["co"][:, 0] > CUT]
        np.testing.assert_allclose(kept, keys["co"][after], atol=1e-5)


def test_discard_removes_every_variation(addon_scene, walker):
    original = walker.animation_data.action
    before = keys_of(original, walker)
    session.continue_armature(walker, addon_scene, settings(3))
    session.show_variation(walker, 3)
    assert bpy.ops.motion.discard_continuation() == {"FINISHED"}
    assert walker.animation_data.action == original and continued_actions() == []
    assert keys_of(original, walker) == before and ghost_of(walker) is None


def test_running_again_replaces_every_variation(addon_scene, walker):
    original = walker.animation_data.action
    session.continue_armature(walker, addon_scene, settings(3))
    session.show_variation(walker, 3)  # a variation playing: the take is still the source
    result = session.continue_armature(walker, addon_scene, settings(2))
    assert continued_actions() == NAMES[:2]
    assert result_state.read(walker).take == original
    assert walker.animation_data.action == result.action == bpy.data.actions[NAMES[0]]
    session.continue_armature(walker, addon_scene, settings(1))
    assert continued_actions() == NAMES[:1]


def test_the_panel_setting_reaches_the_core_and_the_operator_makes_them(addon_scene, walker):
    panel = addon_scene.motion_continuation
    panel.model, panel.horizon, panel.variations = "dgcn", 2.0, 4
    assert panel.continuation_settings(addon_scene).variations == 4
    assert bpy.ops.motion.continue_motion() == {"FINISHED"}
    assert len(result_state.read(walker).variations) == 4
