"""The ghost: a see-through copy of an armature that plays its original take.

One ghost per armature: object ``<armature>_ghost`` with the custom property
``motion_ghost_of`` naming its armature, in the ``Motion Ghosts`` collection,
drawn in front as a wire in its own colour, unselectable. It shares nothing
editable with the armature: its armature data is a copy, so the user's bone
colours stay as they were. A Copy Transforms constraint makes it follow the
armature object; its action is the user's original one.
"""

import bpy

COLLECTION = "Motion Ghosts"
GHOST_OF = "motion_ghost_of"
GHOST_COLOR = (0.2, 0.85, 1.0)  # cyan: the truth; the prediction keeps the rig's own colours


def ghost_of(obj: bpy.types.Object) -> bpy.types.Object | None:
    for candidate in bpy.data.objects:
        if candidate.get(GHOST_OF) == obj.name:
            return candidate
    return None


def _collection(scene: bpy.types.Scene) -> bpy.types.Collection:
    collection = bpy.data.collections.get(COLLECTION)
    if collection is None:
        collection = bpy.data.collections.new(COLLECTION)
    if collection.name not in scene.collection.children:
        scene.collection.children.link(collection)
    return collection


def _play(ghost: bpy.types.Object, action: bpy.types.Action, slot_from: bpy.types.Object) -> None:
    animation = ghost.animation_data or ghost.animation_data_create()
    animation.action = action
    source = slot_from.animation_data
    if hasattr(animation, "action_slot") and source is not None:
        slot = getattr(source, "action_slot", None)
        if slot is not None and slot.handle in {s.handle for s in action.slots}:
            animation.action_slot = action.slots[
                [s.handle for s in action.slots].index(slot.handle)
            ]
        elif len(action.slots):
            animation.action_slot = action.slots[0]


def ensure_ghost(
    obj: bpy.types.Object, action: bpy.types.Action, scene: bpy.types.Scene, slot_from=None
) -> bpy.types.Object:
    """Create or update ``obj``'s ghost so it plays ``action`` (slot as on ``slot_from``)."""
    ghost = ghost_of(obj)
    if ghost is None:
        data = obj.data.copy()
        data.name = f"{obj.data.name}_ghost"
        ghost = bpy.data.objects.new(f"{obj.name}_ghost", data)
        ghost[GHOST_OF] = obj.name
        _collection(scene).objects.link(ghost)
        follow = ghost.constraints.new("COPY_TRANSFORMS")
        follow.target = obj
        bpy.context.view_layer.update()  # gives the new object its pose
    ghost.data.display_type = "WIRE"
    ghost.show_in_front = True
    ghost.display_type = "WIRE"
    ghost.hide_select = True
    ghost.color = (*GHOST_COLOR, 1.0)
    for bone in ghost.pose.bones:
        bone.color.palette = "CUSTOM"
        bone.color.custom.normal = GHOST_COLOR
        bone.color.custom.select = GHOST_COLOR
        bone.color.custom.active = GHOST_COLOR
    _play(ghost, action, slot_from or obj)
    return ghost


def remove_ghost(obj: bpy.types.Object) -> bool:
    """Delete ``obj``'s ghost and its armature data; True if there was one."""
    ghost = ghost_of(obj)
    if ghost is None:
        return False
    data = ghost.data
    bpy.data.objects.remove(ghost)
    if data.users == 0:
        bpy.data.armatures.remove(data)
    collection = bpy.data.collections.get(COLLECTION)
    if collection is not None and not collection.objects and not collection.children:
        bpy.data.collections.remove(collection)
    return True
