"""Randomised scenes: key types and handles, F-modifiers, a second slot, NLA strips, object
motion and renames mixed at random. Continue, then Apply or Discard, must leave every
datablock the user made as it was, except what Apply writes: the take's channels of the
armature after the cut (and the key the cut splits, and its modifiers' range ending at
the cut). A scene Continue refuses must be left exactly as it was.

The bpy module has no window, so Blender's own undo cannot run here: the operators carry
the UNDO flag (tests/test_addon_bpy.py), and what is checked is that Discard needs no undo.
"""

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from blender_addon import actions, result_state, session  # noqa: E402
from sample_rigs.rigs import walking_rig  # noqa: E402

SEED, COUNT = 20261221, 200
LAYERED = bpy.app.version >= (4, 4, 0)
_KEY = bpy.types.Keyframe.bl_rna.properties
INTERPOLATIONS = ("BEZIER", "LINEAR", "CONSTANT", "SINE", "QUAD", "CUBIC", "BACK", "ELASTIC")
HANDLES = ("AUTO_CLAMPED", "AUTO", "VECTOR", "ALIGNED", "FREE")
MODIFIERS = ("NOISE", "STEPPED", "LIMITS")
_SKIPPED = {"rna_type", "is_valid", "active", "show_expanded", "is_override_data"}
# Tolerance per channel size before the cut: a bounce's kinks or an elastic's wiggle
# fall between the Bezier keys that stand for an easing (tests/test_curves_bpy.py).
BEFORE_CUT_TOLERANCE = 1e-4


def _plain(struct) -> dict:
    """Every plain RNA value of ``struct`` (numbers, strings, enums, vectors)."""
    out = {}
    for prop in struct.bl_rna.properties:
        if prop.identifier in _SKIPPED or prop.type in {"POINTER", "COLLECTION"}:
            continue
        value = getattr(struct, prop.identifier)
        out[prop.identifier] = tuple(value) if hasattr(value, "__len__") and not isinstance(
            value, str) else value
    return out


def _curves(action) -> dict:
    """(slot, data path, index) -> keys (bytes), extrapolation, modifiers' settings."""
    bags = []
    if LAYERED:
        from bpy_extras import anim_utils

        for slot in action.slots:
            bag = anim_utils.action_get_channelbag_for_slot(action, slot)
            bags.append((slot.identifier, bag.fcurves if bag else ()))
    else:
        bags.append(("", action.fcurves))
    return {
        (slot, c.data_path, c.array_index): {
            "keys": {k: v.tobytes() for k, v in actions.read_keys(c).items()},
            "extrapolation": c.extrapolation, "mute": c.mute,
            "modifiers": [_plain(m) for m in c.modifiers],
        }
        for slot, curves in bags for c in curves
    }


def user_data() -> dict:
    """Every action and object, by identity (``session_uid``), in full (what the actions
    make of an object's transform is checked by the take's motion instead)."""
    state = {}
    for action in bpy.data.actions:
        state[("action", action.session_uid)] = {
            "name": action.name, "fake_user": action.use_fake_user,
            "props": {k: str(action[k]) for k in action.keys()}, "curves": _curves(action),
        }
    for obj in bpy.data.objects:
        animation = obj.animation_data
        state[("object", obj.session_uid)] = {
            "name": obj.name, "parent": obj.parent.session_uid if obj.parent else None,
            "props": {k: str(obj[k]) for k in obj.keys() if k != result_state.KEY},
            "action": animation.action.session_uid if animation and animation.action else None,
            "slot": getattr(getattr(animation, "action_slot", None), "identifier", None),
            "nla": [[(_plain(s), s.action.session_uid if s.action else None)
                     for s in t.strips] + [_plain(t)] for t in animation.nla_tracks]
            if animation else None,
        }
    return state


def make_scene(rng, scene):
    """A walker whose take mixes what the generator draws. -> (walker, the take, cut,
    whether Continue must refuse)."""
    obj = walking_rig(5.0)
    take = obj.animation_data.action
    step = int(rng.choice([1, 3, 7, 10]))
    for curve in actions.fcurves_of(take, obj):
        keys = {name: v[::step].copy() for name, v in actions.read_keys(curve).items()}
        count = len(keys["co"])
        keys["interpolation"] = np.array([_KEY["interpolation"].enum_items[i].value for i in
                                          rng.choice(INTERPOLATIONS, count)], dtype=np.int32)
        for side in ("handle_left_type", "handle_right_type"):
            keys[side] = np.array([_KEY[side].enum_items[h].value
                                   for h in rng.choice(HANDLES, count)], dtype=np.int32)
        keys["easing"] = rng.integers(0, 4, count).astype(np.int32)
        actions.write_keys(curve, keys)
        curve.update()
        if rng.random() < 0.05:
            curve.modifiers.new(str(rng.choice(MODIFIERS)))
        if rng.random() < 0.05:
            curve.extrapolation = "LINEAR"
    take["note"] = "the animator's"
    if rng.random() < 0.3:  # the object walks on its own
        curve = actions.new_fcurve(actions.fcurves_of(take, obj), "location", 0, None)
        curve.keyframe_points.add(3)
        curve.keyframe_points.foreach_set("co", [1, 0, 60, float(rng.normal()), 125, 1])
        curve.update()
    if LAYERED and rng.random() < 0.3:  # a prop animated by another slot of the take
        prop = bpy.data.objects.new("Prop", None)
        scene.collection.objects.link(prop)
        from bpy_extras import anim_utils

        slot = take.slots.new(id_type="OBJECT", name="Prop")
        bag = anim_utils.action_ensure_channelbag_for_slot(take, slot)
        curve = bag.fcurves.new("location", index=2)
        curve.keyframe_points.add(2)
        curve.keyframe_points.foreach_set("co", [1, 0, 125, 3])
        curve.update()
        actions.assign(prop, take, slot)
    refused = False
    if rng.random() < 0.3:  # an NLA strip below the take, muted or not
        track = obj.animation_data.nla_tracks.new()
        track.strips.new("below", 1, take.copy())
        track.mute = bool(rng.random() < 0.5)
        refused = not track.mute
    cut = int(rng.integers(30, 121))
    scene.frame_set(cut)
    return obj, take, cut, refused


def channel_values(action, obj, frames) -> dict:
    return {(c.data_path, c.array_index): np.array([c.evaluate(f) for f in frames])
            for c in actions.fcurves_of(action, obj)}


def expected_after_apply(before: dict, after: dict, take, obj) -> None:
    """Copy into ``before`` what Apply may write: the armature's channels of the take
    (checked apart, by their motion before the cut)."""
    slot = actions.slot_for(take, obj)
    mine = slot.identifier if slot is not None else ""
    key = ("action", take.session_uid)
    for channel in set(before[key]["curves"]) | set(after[key]["curves"]):
        if channel[0] == mine:
            before[key]["curves"][channel] = after[key]["curves"].get(channel)


@pytest.mark.slow  # 200 scenes, about 3 minutes: the gate runs it, the fast lane does not
@pytest.mark.parametrize("case", range(COUNT))
def test_random_scene_seed_20261221_of_200(addon_scene, case):
    rng = np.random.default_rng([SEED, case])
    obj, take, cut, refused = make_scene(rng, addon_scene)
    before = user_data()
    settings = session.ContinuationSettings(
        model=str(rng.choice(["constant-velocity", "zero-velocity"])), cut_frame=cut,
        horizon_seconds=float(rng.choice([0.5, 1.0])),
    )
    if refused:
        with pytest.raises(session.ContinuationError):
            session.continue_armature(obj, addon_scene, settings)
        assert user_data() == before
        return
    frames = np.linspace(1.0, cut, 4 * cut)
    motion = channel_values(take, obj, frames)
    session.continue_armature(obj, addon_scene, settings)
    if rng.random() < 0.3:
        take.name = "walk (renamed)"
        before[("action", take.session_uid)]["name"] = take.name
    if rng.random() < 0.3:
        obj.animation_data.action.name = "my result"
    if rng.random() < 0.5:
        session.discard_continuation(obj)
        assert user_data() == before
        return
    session.apply_continuation(obj)
    after = user_data()
    expected_after_apply(before, after, take, obj)
    assert after == before
    applied = channel_values(take, obj, frames)
    for channel, values in motion.items():
        scale = max(1.0, float(np.abs(values).max()))
        np.testing.assert_allclose(applied[channel], values, rtol=0,
                                   atol=BEFORE_CUT_TOLERANCE * scale, err_msg=str(channel))
