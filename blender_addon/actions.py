"""Actions: the one place that knows Blender 4.2's ``Action.fcurves`` from 4.4+/5.0's
slotted, layered actions, and key-level copies that leave the user's keys intact.

* :func:`fcurves_of` gives the F-curves that animate an object in an action:
  the channelbag of the object's slot (5.0 has no ``Action.fcurves``), or
  ``action.fcurves`` on 4.2.
* :func:`merge_after_cut` rewrites, in a target action, every channel the
  source action animates: the target's keys up to the cut stay exactly as they
  were (handles, even automatic ones, interpolation, easing), the source's keys
  from the cut follow (its key at the cut only where the target has none there).
"""

from __future__ import annotations

import bpy
import numpy as np

# Keyframe attributes copied verbatim, with their widths.
_KEY_FLOATS = {"co": 2, "handle_left": 2, "handle_right": 2, "back": 1, "amplitude": 1, "period": 1}
_KEY_ENUMS = ("interpolation", "handle_left_type", "handle_right_type", "easing", "type")
_LAYERED = bpy.app.version >= (4, 4, 0)  # slotted, layered actions
_SAME_FRAME = 1e-4  # keys this close to the cut are at it


def slot_for(action: bpy.types.Action, obj: bpy.types.Object, create: bool = False):
    """The slot of ``action`` that animates ``obj`` (with ``create``, made if the action
    has none); None before slotted actions existed."""
    if not _LAYERED:
        return None
    animation = obj.animation_data
    assigned = getattr(animation, "action_slot", None) if animation else None
    for slot in action.slots:
        if assigned is not None and slot.identifier == assigned.identifier:
            return slot
    if len(action.slots):
        return action.slots[0]
    return action.slots.new(id_type="OBJECT", name=obj.name) if create else None


def fcurves_of(action: bpy.types.Action, obj: bpy.types.Object, create: bool = False):
    """The F-curves of ``action`` that animate ``obj``. Read-only use never changes the
    action; with ``create`` (for actions this add-on makes) a missing slot and
    channelbag are added. Returns an empty tuple where there are none."""
    if not _LAYERED:
        return action.fcurves
    from bpy_extras import anim_utils

    slot = slot_for(action, obj, create)
    if slot is None:
        return ()
    if create:
        return anim_utils.action_ensure_channelbag_for_slot(action, slot).fcurves
    channelbag = anim_utils.action_get_channelbag_for_slot(action, slot)
    return channelbag.fcurves if channelbag is not None else ()


def new_fcurve(fcurves, data_path: str, index: int, group: str | None):
    keyword = "group_name" if _LAYERED else "action_group"
    return fcurves.new(data_path, index=index, **({keyword: group} if group else {}))


def assign(obj: bpy.types.Object, action: bpy.types.Action, slot_from=None) -> None:
    """Make ``action`` animate ``obj``, in the slot ``slot_from``'s action used."""
    animation = obj.animation_data or obj.animation_data_create()
    previous = getattr(animation, "action_slot", None)
    animation.action = action
    if _LAYERED and len(action.slots):
        wanted = getattr(slot_from, "identifier", None) or getattr(previous, "identifier", None)
        match = [s for s in action.slots if s.identifier == wanted]
        animation.action_slot = match[0] if match else action.slots[0]


def read_keys(fcurve) -> dict[str, np.ndarray]:
    """Every keyframe attribute of an F-curve, in bulk. -> {attribute: (K, width) or (K,)}."""
    points = fcurve.keyframe_points
    count = len(points)
    keys = {}
    for name, width in _KEY_FLOATS.items():
        buffer = np.empty(count * width, dtype=np.float32)
        points.foreach_get(name, buffer)
        keys[name] = buffer.reshape(count, width) if width > 1 else buffer
    for name in _KEY_ENUMS:
        buffer = np.empty(count, dtype=np.int32)
        points.foreach_get(name, buffer)
        keys[name] = buffer
    return keys


def write_keys(fcurve, keys: dict[str, np.ndarray], verbatim: int | None = None) -> None:
    """Replace an F-curve's keys with ``keys`` (as :func:`read_keys` gives them, in frame
    order). Blender recomputes automatic handles from each key's new neighbours; the
    first ``verbatim`` keys (all by default) keep the handles they came with."""
    points = fcurve.keyframe_points
    points.clear()
    count = len(keys["co"])
    points.add(count)
    for name in (*_KEY_FLOATS, *_KEY_ENUMS):
        points.foreach_set(name, np.ascontiguousarray(keys[name]).ravel())
    fcurve.update()  # sorts the keys and recomputes every automatic handle
    kept = slice(0, count if verbatim is None else verbatim)
    for name in ("handle_left", "handle_right"):
        handles = np.empty((count, 2), dtype=np.float32)
        points.foreach_get(name, handles.ravel())
        handles[kept] = keys[name][kept]
        points.foreach_set(name, handles.ravel())


def _select(keys: dict[str, np.ndarray], mask: np.ndarray) -> dict[str, np.ndarray]:
    return {name: values[mask] for name, values in keys.items()}


def _concatenate(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    return {name: np.concatenate([a[name], b[name]]) for name in a}


def merge_after_cut(target, source, cut_frame: float, obj: bpy.types.Object) -> None:
    """In ``target``, every channel ``source`` animates gets ``target``'s keys at or
    before ``cut_frame`` (handles untouched), ``source``'s key at the cut where
    ``target`` has none there (so the channel passes through the pose the source starts
    from), then ``source``'s keys after it. Such channels lose their F-curve modifiers
    (a Cycles modifier would repeat the old take over the new keys). Other channels of
    ``target`` are not touched."""
    target_curves = fcurves_of(target, obj, create=True)
    for curve in fcurves_of(source, obj):
        existing = target_curves.find(curve.data_path, index=curve.array_index)
        incoming = read_keys(curve)
        frames = incoming["co"][:, 0]
        if existing is None:
            group = curve.group.name if curve.group else None
            existing = new_fcurve(target_curves, curve.data_path, curve.array_index, group)
            own = _select(incoming, frames <= cut_frame + _SAME_FRAME)
        else:
            own = read_keys(existing)
            own = _select(own, own["co"][:, 0] <= cut_frame + _SAME_FRAME)
            while existing.modifiers:
                existing.modifiers.remove(existing.modifiers[0])
        at_cut = np.abs(frames - cut_frame) <= _SAME_FRAME
        missing_cut = not np.any(np.abs(own["co"][:, 0] - cut_frame) <= _SAME_FRAME)
        later = _select(incoming, (frames > cut_frame + _SAME_FRAME) | (at_cut & missing_cut))
        # The kept keys' handles stay the user's, even automatic ones beside the new keys.
        write_keys(existing, _concatenate(own, later), verbatim=len(own["co"]))


def frame_range(action: bpy.types.Action) -> tuple[float, float]:
    start, end = action.frame_range
    return float(start), float(end)
