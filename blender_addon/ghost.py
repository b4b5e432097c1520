"""The ghost: a see-through copy of an armature that plays its original take.

This module is the one place that names the ghost and gives its colour. One
ghost per armature: an object ``<armature>_ghost`` in the ``Motion Ghosts``
collection whose custom property ``motion_ghost_of`` points at its armature (an
ID pointer, so renaming either keeps the pair), drawn in front as a wire in
:data:`GHOST_COLOR`, unselectable. It plays the original action and copies what
else decides how that action plays on the armature:

* the armature data (bones, rest pose, inherit flags, its drivers), as a copy, so
  the user's bone colours stay as they were;
* each pose bone's rotation mode, IK settings, constraints and custom properties,
  and the pose's IK solver;
* the object's custom properties and drivers, and the slot the armature plays
  its action in;
* the object's transform: where the original action animates it, the ghost takes
  the armature's parent, transform and object constraints and plays that
  animation itself (the armature's may hold still after the cut); otherwise a Copy
  Transforms constraint makes it follow the armature object wherever it is moved.

References to the armature in constraints and drivers point at the ghost instead,
so an IK target bone or a driven switch follows the original take. Transform
values the action does not animate are taken from the armature when the ghost is
made: later the armature's may hold what the prediction keyed. What the ghost
cannot reproduce comes back as warnings.
"""

from __future__ import annotations

import bpy

from . import actions

COLLECTION = "Motion Ghosts"
GHOST_OF = "motion_ghost_of"  # on the ghost: an ID pointer to its armature
SUFFIX = "_ghost"
GHOST_COLOR = (0.2, 0.85, 1.0, 1.0)  # cyan RGBA: the truth; the prediction keeps its colours
_ADDON_PREFIX = "motion_"  # custom properties of this add-on (its result, the ghost's link)

_TRANSFORM = actions.TRANSFORM  # of the object, and of each pose bone
_PARENTING = ("parent", "parent_type", "parent_bone", "matrix_parent_inverse")
# Writable pose-bone values that shape the pose besides its transform (IK limits,
# B-Bone curves), as this Blender version spells them.
_POSE_SETTINGS = tuple(
    p.identifier
    for p in bpy.types.PoseBone.bl_rna.properties
    if not p.is_readonly
    and p.type not in {"POINTER", "COLLECTION"}
    and p.identifier.startswith(("ik_", "lock_ik_", "use_ik_", "bbone_"))
)


def _ghosts(obj: bpy.types.Object) -> list[bpy.types.Object]:
    return [o for o in bpy.data.objects if o != obj and o.get(GHOST_OF) == obj]


def ghost_of(obj: bpy.types.Object) -> bpy.types.Object | None:
    """``obj``'s ghost, found by the pointer it keeps to ``obj`` (whatever either is called)."""
    found = _ghosts(obj)
    return found[0] if found else None


def _collection(scene: bpy.types.Scene) -> bpy.types.Collection:
    collection = bpy.data.collections.get(COLLECTION)
    if collection is None:
        collection = bpy.data.collections.new(COLLECTION)
    if collection.name not in scene.collection.children:
        scene.collection.children.link(collection)
    return collection


def _transform_animated(obj: bpy.types.Object, action: bpy.types.Action) -> bool:
    """Whether ``action``, or the one ``obj`` plays now, keys ``obj``'s own location,
    rotation or scale (deltas included)."""
    paths = set(actions.OBJECT_TRANSFORM)
    playing = obj.animation_data.action if obj.animation_data else None
    return any(
        curve.data_path in paths
        for take in {action, playing} - {None}
        for curve in actions.fcurves_of(take, obj)
    )


def _moves_with(other: bpy.types.Object, obj: bpy.types.Object) -> bool:
    """Whether ``other`` is parented below ``obj`` or constrained to it."""
    parent = other.parent
    while parent is not None:
        if parent == obj:
            return True
        parent = parent.parent
    return any(getattr(c, "target", None) == obj for c in other.constraints)


def _point_at_ghost(struct, swaps: dict) -> list[bpy.types.Object]:
    """Swap ``struct``'s ID pointers (those of its collections' items too) as ``swaps``
    says; -> the other objects it points at."""
    others = []
    for prop in struct.bl_rna.properties:
        if prop.identifier == "rna_type":
            continue
        if prop.type == "COLLECTION":
            for item in getattr(struct, prop.identifier):
                others += _point_at_ghost(item, swaps)
            continue
        value = getattr(struct, prop.identifier) if prop.type == "POINTER" else None
        if not isinstance(value, bpy.types.ID):
            continue
        if value in swaps and not prop.is_readonly:
            setattr(struct, prop.identifier, swaps[value])
        elif isinstance(value, bpy.types.Object) and value not in swaps.values():
            others.append(value)
    return others


def _copy_custom_properties(source, target) -> None:
    registered = type(source).bl_rna.properties  # add-ons' settings, not the user's
    for key in source.keys():
        if not key.startswith(_ADDON_PREFIX) and key not in registered:
            target[key] = source[key]


def _clear(collection) -> None:
    while collection:
        collection.remove(collection[0])


def _copy_constraints(source_constraints, target_constraints, swaps: dict) -> list:
    _clear(target_constraints)
    others = []
    for constraint in source_constraints:
        others += _point_at_ghost(target_constraints.copy(constraint), swaps)
    return others


def _drivers(block: bpy.types.ID):
    return block.animation_data.drivers if block.animation_data else ()


def _copy_settings(source, target) -> None:
    """Every writable plain value of one RNA struct onto another of its type."""
    for prop in source.bl_rna.properties:
        if not prop.is_readonly and prop.type not in {"POINTER", "COLLECTION"}:
            setattr(target, prop.identifier, getattr(source, prop.identifier))


def _copy_data(obj: bpy.types.Object, ghost: bpy.types.Object) -> None:
    """A fresh copy of the armature data (with its drivers); the pose keeps its bones."""
    stale = ghost.data
    ghost.data = obj.data.copy()
    ghost.data.name = f"{obj.data.name}{SUFFIX}"
    if stale.users == 0:
        bpy.data.armatures.remove(stale)
    bpy.context.view_layer.update()  # the pose follows the new bones


def _sync_object(obj, ghost, action, swaps: dict) -> list:
    _copy_custom_properties(obj, ghost)
    ghost.rotation_mode = obj.rotation_mode
    if _transform_animated(obj, action):
        for name in _PARENTING:
            setattr(ghost, name, getattr(obj, name))
        return _copy_constraints(obj.constraints, ghost.constraints, swaps)
    ghost.parent = None
    _clear(ghost.constraints)
    ghost.constraints.new("COPY_TRANSFORMS").target = obj
    return []


def _sync_pose(obj, ghost, swaps: dict) -> list:
    ghost.pose.ik_solver = obj.pose.ik_solver
    if obj.pose.ik_param is not None:  # iTaSC's settings
        _copy_settings(obj.pose.ik_param, ghost.pose.ik_param)
    others = []
    for bone in obj.pose.bones:
        twin = ghost.pose.bones[bone.name]
        twin.rotation_mode = bone.rotation_mode  # before any value: setting it converts them
        for name in _POSE_SETTINGS:
            setattr(twin, name, getattr(bone, name))
        _copy_custom_properties(bone, twin)
        others += _copy_constraints(bone.constraints, twin.constraints, swaps)
    return others


def _sync_drivers(obj, ghost, swaps: dict) -> list:
    drivers = (ghost.animation_data or ghost.animation_data_create()).drivers
    _clear(drivers)
    for driver in _drivers(obj):
        drivers.from_existing(src_driver=driver)
    others = []
    for driver in (*_drivers(ghost), *_drivers(ghost.data)):
        others += _point_at_ghost(driver.driver, swaps)
    return others


def _sync(obj: bpy.types.Object, ghost: bpy.types.Object, action: bpy.types.Action) -> list:
    """Everything but the transform values, afresh; -> other objects the copies point at.
    Drivers come last: removing a constraint removes the drivers of its settings."""
    _copy_data(obj, ghost)
    swaps = {obj: ghost, obj.data: ghost.data}
    others = _sync_object(obj, ghost, action, swaps) + _sync_pose(obj, ghost, swaps)
    return others + _sync_drivers(obj, ghost, swaps)


def _copy_values(obj: bpy.types.Object, ghost: bpy.types.Object) -> None:
    """The transform values of the object and of each pose bone."""
    for name in actions.OBJECT_TRANSFORM:
        setattr(ghost, name, getattr(obj, name))
    for bone in obj.pose.bones:
        twin = ghost.pose.bones[bone.name]
        for name in _TRANSFORM:
            setattr(twin, name, getattr(bone, name))


def _show(ghost: bpy.types.Object) -> None:
    ghost.data.display_type = "WIRE"
    ghost.show_in_front = True
    ghost.display_type = "WIRE"
    ghost.hide_select = True
    ghost.color = GHOST_COLOR
    for bone in ghost.pose.bones:
        bone.color.palette = "CUSTOM"
        bone.color.custom.normal = bone.color.custom.select = GHOST_COLOR[:3]
        bone.color.custom.active = GHOST_COLOR[:3]


def ensure_ghost(
    obj: bpy.types.Object, action: bpy.types.Action, scene: bpy.types.Scene
) -> tuple[bpy.types.Object, list[str]]:
    """Make or update ``obj``'s ghost so it plays ``action`` as ``obj`` would, in the slot
    of ``action`` that ``obj``'s own assigned slot names.
    -> (the ghost, warnings about what it cannot reproduce)."""
    found = _ghosts(obj)
    for extra in found[1:]:  # a duplicated ghost: one per armature
        _remove(extra)
    made = not found
    if made:
        ghost = bpy.data.objects.new(f"{obj.name}{SUFFIX}", obj.data)  # _sync copies it
        ghost[GHOST_OF] = obj
        _collection(scene).objects.link(ghost)
    else:
        ghost = found[0]
        ghost.name = f"{obj.name}{SUFFIX}"
    others = _sync(obj, ghost, action)
    if made:
        _copy_values(obj, ghost)
    _show(ghost)
    actions.assign(ghost, action, actions.slot_for(action, obj))
    warnings = []
    animation = obj.animation_data
    if animation.use_nla and any(not track.mute for track in animation.nla_tracks):
        warnings.append(
            f"{obj.name}'s NLA tracks are not on its ghost: the ghost plays {action.name} alone"
        )
    for other in sorted({o for o in others if _moves_with(o, obj)}, key=lambda o: o.name):
        warnings.append(
            f"{other.name} moves with {obj.name} and steers its ghost: what it drives on the "
            "ghost follows the prediction, not the take"
        )
    return ghost, warnings


def _remove(ghost: bpy.types.Object) -> None:
    data = ghost.data
    bpy.data.objects.remove(ghost)
    if data.users == 0:
        bpy.data.armatures.remove(data)


def remove_ghost(obj: bpy.types.Object) -> bool:
    """Delete ``obj``'s ghost and its armature data; True if there was one."""
    found = _ghosts(obj)
    for ghost in found:
        _remove(ghost)
    collection = bpy.data.collections.get(COLLECTION)
    if collection is not None and not collection.objects and not collection.children:
        bpy.data.collections.remove(collection)
    return bool(found)
