"""The ghost plays the truth on every rig, and leaves with its armature; Apply keeps the
user's keys before the cut exactly.

Truth = the armature itself playing the original action, read before the
continuation. Each test continues a take with the real session and compares the
ghost's evaluated bone matrices (world space) with the truth after the cut, where
the armature now plays the prediction.
"""

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from helpers import snapshot, world_matrices  # noqa: E402

from blender_addon import actions, result_state, session  # noqa: E402
from blender_addon.ghost import COLLECTION, GHOST_OF, ensure_ghost, ghost_of  # noqa: E402
from motion_core.continuation import ContinuationSettings  # noqa: E402
from motion_core.root_motion import rows_to_absolute  # noqa: E402
from motion_core.sample_takes import walk_cycle  # noqa: E402
from motion_core.skeleton import CMU  # noqa: E402
from sample_rigs.bvh import write_bvh  # noqa: E402
from sample_rigs.rigs import walking_rig  # noqa: E402

CUT = 76  # scene frame, 25 fps: 3 s of history
AFTER = np.arange(CUT + 1, CUT + 26)  # the second after the cut
EULER_ORDERS = ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX")
MODES = (*EULER_ORDERS, "QUATERNION", "AXIS_ANGLE")
LAYERED = bpy.app.version >= (4, 4, 0)  # slotted actions
_ENUMS = bpy.types.Keyframe.bl_rna.properties


def walker(rotation_mode="QUATERNION") -> bpy.types.Object:
    return walking_rig(5.0, rotation_mode=rotation_mode)


def continue_take(obj, scene, model="zero-velocity"):
    settings = ContinuationSettings(model=model, cut_frame=CUT, horizon_seconds=1.0)
    return session.continue_armature(obj, scene, settings)


def assert_ghost_plays(obj, truth, names):
    """The ghost matches ``truth`` after the cut; the armature, playing the prediction,
    does not."""
    ghost = ghost_of(obj)
    assert ghost is not None
    assert np.abs(world_matrices(obj, names, AFTER) - truth).max() > 1e-2  # a wrong ghost shows
    np.testing.assert_allclose(world_matrices(ghost, names, AFTER), truth, atol=1e-5)


def key(curves, data_path, index, frames, values):
    """Bézier keys on one channel of ``curves`` (made if missing)."""
    curve = curves.find(data_path, index=index) or actions.new_fcurve(
        curves, data_path, index, None
    )
    for frame, value in zip(frames, values, strict=True):
        curve.keyframe_points.insert(frame, value)
    return curve


# ---- rotation modes ---------------------------------------------------------------
@pytest.mark.parametrize(
    "modes", [*(m for m in MODES if m != "QUATERNION"), pytest.param(MODES, id="mixed")]
)
def test_the_ghost_plays_the_take_in_every_rotation_mode(scene, modes):
    """One mode for every bone (quaternions are test_addon_bpy's walker), or all mixed."""
    obj = walker(modes)
    names = [b.name for b in obj.pose.bones]
    truth = world_matrices(obj, names, AFTER)
    continue_take(obj, scene)
    assert_ghost_plays(obj, truth, names)


def test_the_ghost_plays_an_imported_bvh(scene, tmp_path):
    path = tmp_path / "walk.bvh"
    write_bvh(path, rows_to_absolute(walk_cycle(CMU, seconds=5.0), CMU), CMU, scale=0.1)
    bpy.ops.import_anim.bvh(filepath=str(path), global_scale=0.01, update_scene_fps=True)
    obj = bpy.context.view_layer.objects.active
    assert "QUATERNION" not in {b.rotation_mode for b in obj.pose.bones}  # Euler channels
    names = [b.name for b in obj.pose.bones]
    truth = world_matrices(obj, names, AFTER)
    continue_take(obj, scene)
    assert_ghost_plays(obj, truth, names)


# ---- what else decides how the take plays --------------------------------------------
def add_bones(obj, bones: dict[str, tuple]) -> None:
    """New bones ``name: (head, tail, parent name or None)``, in metres."""
    bpy.context.view_layer.objects.active = obj
    bpy.ops.object.mode_set(mode="EDIT")
    for name, (head, tail, parent) in bones.items():
        edit = obj.data.edit_bones.new(name)
        edit.head, edit.tail = head, tail
        edit.parent = obj.data.edit_bones[parent] if parent else None
    bpy.ops.object.mode_set(mode="OBJECT")


def add_driver(obj, data_path, index, expression, variables: dict[str, str]):
    """A scripted driver on ``obj`` reading ``obj``'s own properties."""
    driver = obj.driver_add(data_path, index).driver
    driver.expression = expression
    for name, path in variables.items():
        variable = driver.variables.new()
        variable.name = name
        variable.targets[0].id = obj
        variable.targets[0].data_path = path
    return driver


def test_the_ghost_copies_constraints_drivers_properties_and_inherit_flags(scene):
    """An IK arm (one joint locked) reaching for a keyed bone of its own rig, an IK/FK
    switch the take keys, a bone driven by keyed and static pose-bone properties and
    posed where the take leaves it alone, bones that do not inherit rotation or scale;
    continued twice. The continued take's switch is then edited, as a user might: the
    ghost keeps reading the original's."""
    obj = walker("ZXY")
    hand = obj.pose.bones["LeftHand"]
    reach = tuple(obj.matrix_world @ hand.head)
    add_bones(
        obj,
        {
            "hand_target": (reach, (reach[0], reach[1], reach[2] + 0.1), None),
            "dial": ((0.0, 0.3, 1.8), (0.0, 0.3, 1.9), "Head"),
        },
    )
    obj.data.bones["RightForeArm"].use_inherit_rotation = False
    obj.data.bones["RightLeg"].inherit_scale = "NONE"
    dial = obj.pose.bones["dial"]
    dial.rotation_mode, dial.location, dial.scale = "YZX", (0.0, 0.05, 0.0), (1.0, 1.4, 1.0)
    obj.pose.bones["LeftArm"].lock_ik_z = True
    obj["ik_fk"] = 0.0
    obj.pose.bones["Head"]["tilt"] = 0.0
    obj.pose.bones["Head"]["gain"] = 1.5  # not keyed: the ghost needs its own copy
    ik = obj.pose.bones["LeftForeArm"].constraints.new("IK")
    ik.target, ik.subtarget, ik.chain_count = obj, "hand_target", 2
    influence = 'pose.bones["LeftForeArm"].constraints["IK"].influence'
    add_driver(obj, influence, -1, "s", {"s": '["ik_fk"]'})
    head = 'pose.bones["Head"]'
    add_driver(obj, 'pose.bones["dial"].rotation_euler', 0, "t * g",
               {"t": f'{head}["tilt"]', "g": f'{head}["gain"]'})
    curves = actions.fcurves_of(obj.animation_data.action, obj)
    frames = (1, 60, 90, 120)
    # The IK is off at the cut (a mapped bone its constraint sets there is refused) and
    # reaches after it, where only the ghost plays the take.
    key(curves, '["ik_fk"]', 0, (1, CUT, 90, 120), (0.0, 0.0, 1.0, 0.6))
    key(curves, 'pose.bones["Head"]["tilt"]', 0, frames, (0.0, 0.3, -0.4, 0.2))
    for axis, travel in enumerate((0.1, -0.25, 0.3)):
        travels = (0.0, travel, -travel, 0.5 * travel)
        key(curves, 'pose.bones["hand_target"].location', axis, frames, travels)
    names = [b.name for b in obj.pose.bones]
    truth = world_matrices(obj, names, AFTER)
    # Continue Motion refuses bones that do not inherit: continued with them inheriting,
    # the ghost is then made again from the rig as the take plays on it.
    loose = obj.data.bones["RightForeArm"], obj.data.bones["RightLeg"]
    loose[0].use_inherit_rotation, loose[1].inherit_scale = True, "FULL"
    continue_take(obj, scene)
    continue_take(obj, scene, "constant-velocity")
    loose[0].use_inherit_rotation, loose[1].inherit_scale = False, "NONE"
    ensure_ghost(obj, result_state.read(obj).take, scene)
    switch = actions.fcurves_of(obj.animation_data.action, obj).find('["ik_fk"]')
    for point in switch.keyframe_points:
        point.co.y = 0.0  # the armature now plays FK; the truth still reaches by IK
    switch.update()
    assert_ghost_plays(obj, truth, names)


def take_in_second_slot(obj, mover) -> None:
    """Make ``obj``'s take a two-slot action whose first slot animates ``mover``
    (Blender 4.4+); before slots, ``mover`` gets an action of its own."""
    take = obj.animation_data.action
    if not LAYERED:
        mover.animation_data_create().action = bpy.data.actions.new("mover")
        return
    from bpy_extras import anim_utils

    first = take.slots[0]
    second = take.slots.new(id_type="OBJECT", name=obj.name)
    bag = anim_utils.action_ensure_channelbag_for_slot(take, second)
    for curve in actions.fcurves_of(take, obj):
        moved = actions.new_fcurve(bag.fcurves, curve.data_path, curve.array_index, None)
        actions.write_keys(moved, actions.read_keys(curve))
    anim_utils.action_get_channelbag_for_slot(take, first).fcurves.clear()
    actions.assign(obj, take, second)
    actions.assign(mover, take, first)


def test_the_ghost_plays_the_objects_own_motion_from_the_original(scene):
    """The take moves and turns the armature object (under an animated parent, with a
    delta offset) in its second slot; the continued action then drops the object's
    keys, so the armature stands still after the cut and the ghost must not follow."""
    obj = walker("XZY")
    mover = bpy.data.objects.new("Mover", None)
    scene.collection.objects.link(mover)
    mover.location, mover.rotation_euler = (2.0, 0.5, 0.0), (0.0, 0.0, 0.4)
    bpy.context.view_layer.update()
    obj.parent = mover
    obj.matrix_parent_inverse = mover.matrix_world.inverted()
    obj.delta_location = (0.0, 0.2, 0.05)
    obj.rotation_mode = "ZXY"
    take_in_second_slot(obj, mover)
    frames = (1, 50, 100, 125)
    mover_curves = actions.fcurves_of(mover.animation_data.action, mover)
    key(mover_curves, "location", 1, frames, (0.5, 0.8, 1.4, 1.1))
    curves = actions.fcurves_of(obj.animation_data.action, obj)
    key(curves, "location", 0, frames, (0.0, 0.4, 1.2, 1.5))
    key(curves, "rotation_euler", 0, frames, (0.1, -0.2, 0.3, 0.0))
    key(curves, "rotation_euler", 2, frames, (0.0, 0.2, 0.6, 0.5))
    names = [b.name for b in obj.pose.bones]
    truth = world_matrices(obj, names, AFTER)
    # Continue Motion refuses a parent that moves after the cut: continued with it still,
    # the ghost is then made again with the parent playing its motion.
    moving = mover.animation_data.action, getattr(mover.animation_data, "action_slot", None)
    mover.animation_data.action = None
    result = continue_take(obj, scene)
    actions.assign(mover, *moving)
    ensure_ghost(obj, result_state.read(obj).take, scene)
    continued = actions.fcurves_of(result.action, obj)
    for curve in [c for c in continued if c.data_path in {"location", "rotation_euler"}]:
        continued.remove(curve)
    assert_ghost_plays(obj, truth, names)


def test_what_the_ghost_cannot_reproduce_is_said(scene):
    obj = walker()
    other_take = obj.animation_data.action.copy()
    obj.animation_data.nla_tracks.new().strips.new("layer", 1, other_take)
    prop = bpy.data.objects.new("Prop", None)  # held in the hand, steering the head
    scene.collection.objects.link(prop)
    prop.parent, prop.parent_type, prop.parent_bone = obj, "BONE", "LeftHand"
    obj.pose.bones["Head"].constraints.new("DAMPED_TRACK").target = prop
    ghost, warnings = ensure_ghost(obj, obj.animation_data.action, scene)
    assert ghost.pose.bones["Head"].constraints[0].target == prop
    assert any("NLA" in w for w in warnings) and any("Prop" in w for w in warnings)
    obj.animation_data.nla_tracks[0].mute = True
    prop.parent = None
    assert ensure_ghost(obj, obj.animation_data.action, scene)[1] == []


# ---- lifecycle ----------------------------------------------------------------------
def ghosts():
    return [o for o in bpy.data.objects if GHOST_OF in o]


def test_a_renamed_armature_keeps_one_ghost_and_discard_removes_it(scene):
    obj = walker()
    continue_take(obj, scene)
    obj.name = "Renamed"
    continue_take(obj, scene, "constant-velocity")
    assert ghosts() == [ghost_of(obj)] and ghost_of(obj).name == "Renamed_ghost"
    obj.name = "Renamed again"
    session.discard_continuation(obj)
    assert ghosts() == [] and COLLECTION not in bpy.data.collections
    assert not [a for a in bpy.data.armatures if a != obj.data]


# ---- Apply keeps the user's keys --------------------------------------------------------
def bezier_take(obj, step: int = 6) -> None:
    """Thin the take to every ``step``-th key, Bézier, automatic handles (clamped or
    not, alternately), as a hand-keyed take would be."""
    bezier = _ENUMS["interpolation"].enum_items["BEZIER"].value
    kinds = [_ENUMS["handle_left_type"].enum_items[k].value for k in ("AUTO_CLAMPED", "AUTO")]
    for curve in actions.fcurves_of(obj.animation_data.action, obj):
        keys = actions.read_keys(curve)
        keys = {name: values[::step].copy() for name, values in keys.items()}
        count = len(keys["co"])
        keys["interpolation"][:] = bezier
        types = np.resize(np.array(kinds, dtype=np.int32), count)
        keys["handle_left_type"], keys["handle_right_type"] = types, types.copy()
        actions.write_keys(curve, keys)
        curve.update()  # Blender computes the handles


def test_apply_keeps_bezier_keys_and_handles_before_the_cut_bit_identical(scene):
    """All but the last key before the cut exactly; that one's right handle (and handle
    types) only where its segment is split at the cut (a flat one needs no split)."""
    obj = walker("YXZ")
    bezier_take(obj)
    original = obj.animation_data.action
    before = snapshot(original, obj)
    result = continue_take(obj, scene, "constant-velocity")
    results = [snapshot(result.action, obj)]
    session.apply_continuation(obj)
    assert obj.animation_data.action == original
    results.append(snapshot(original, obj))
    split = {"handle_right", "handle_left_type", "handle_right_type"}
    for after in results:  # the continued take, then the applied one
        for channel, keys in before.items():
            kept = int(np.count_nonzero(keys["co"][:, 0] <= CUT))
            flat = np.ptp(keys["co"][:, 1]) == 0
            for attribute, values in keys.items():
                same = kept if flat or attribute not in split else kept - 1
                np.testing.assert_array_equal(
                    after[channel][attribute][:same], values[:same], f"{channel} {attribute}"
                )


def test_a_sparse_bezier_take_is_continued_from_its_pose_at_the_cut(scene):
    """Keys at frames 73 and 79 around the cut at 76: the continued and the applied take
    pass through the take's own pose at the cut, where the prediction starts."""
    obj = walker("ZYX")
    bezier_take(obj)
    names = [b.name for b in obj.pose.bones]
    at_cut = world_matrices(obj, names, [CUT])
    continue_take(obj, scene)
    np.testing.assert_allclose(world_matrices(obj, names, [CUT]), at_cut, atol=1e-5)
    session.apply_continuation(obj)
    np.testing.assert_allclose(world_matrices(obj, names, [CUT]), at_cut, atol=1e-5)
