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
TRANSFORM = ("location", "rotation_quaternion", "rotation_euler", "rotation_axis_angle", "scale")
# What moves an object itself: its transform and its delta transform.
OBJECT_TRANSFORM = (*TRANSFORM, "delta_location", "delta_rotation_euler",
                    "delta_rotation_quaternion", "delta_scale")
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


def unslotted(obj: bpy.types.Object) -> bool:
    """Whether ``obj`` is given an action but none of its slots (4.4+), so that it plays
    nothing of it: the action's channels animate other objects."""
    animation = obj.animation_data
    return bool(_LAYERED and animation is not None and animation.action is not None
                and len(animation.action.slots) and animation.action_slot is None)


def layer_count(action: bpy.types.Action) -> int:
    """How many layers the action stacks (an action before layers has one)."""
    return len(action.layers) if _LAYERED else 1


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


def _select(keys: dict[str, np.ndarray], mask) -> dict[str, np.ndarray]:
    return {name: values[mask] for name, values in keys.items()}


def _concatenate(*parts: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    return {name: np.concatenate([part[name] for part in parts]) for name in parts[0]}


def _enum(prop: str, name: str) -> int:
    return bpy.types.Keyframe.bl_rna.properties[prop].enum_items[name].value


_BEZIER, _LINEAR, _CONSTANT = (_enum("interpolation", n) for n in ("BEZIER", "LINEAR", "CONSTANT"))
_FREE = _enum("handle_left_type", "FREE")
_EASING_STEP = 1.0  # frames between the Bezier keys that stand for an easing's segment
_SLOPE_STEP = 0.02  # frames: an easing's slope by differences (float32 values: not finer)
_EASING_HALVINGS = 6  # to 1/64 frame where keys miss it (elastic); Blender merges keys < 0.01 apart
_FLAT = 1e-6  # relative: a segment this level is flat to float32 precision


def _bezier_points(keys, k: int) -> np.ndarray:
    """The segment from key ``k`` to key ``k + 1`` as Blender evaluates it: its four
    points with the handles shortened where they overlap in time. -> (4, 2)"""
    p0, p3 = keys["co"][k].astype(np.float64), keys["co"][k + 1].astype(np.float64)
    p1 = keys["handle_right"][k].astype(np.float64)
    p2 = keys["handle_left"][k + 1].astype(np.float64)
    h1, h2 = p0 - p1, p3 - p2
    reach = abs(h1[0]) + abs(h2[0])
    if reach > p3[0] - p0[0] > 0:
        scale = (p3[0] - p0[0]) / reach
        p1, p2 = p0 - scale * h1, p3 - scale * h2
    return np.stack([p0, p1, p2, p3])


def _split_bezier(points: np.ndarray, frame: float) -> tuple[np.ndarray, np.ndarray]:
    """De Casteljau at the parameter whose time is ``frame`` (the segment's time rises
    monotonically, so bisection finds it to float precision). -> the first half's
    second and third points, and the point at ``frame``: ((2,), (2,), (2,))"""
    low, high = 0.0, 1.0
    for _ in range(60):
        t = 0.5 * (low + high)
        a = points[:-1] + t * (points[1:] - points[:-1])
        b = a[:-1] + t * (a[1:] - a[:-1])
        x = (b[0] + t * (b[1] - b[0]))[0]
        low, high = (t, high) if x < frame else (low, t)
    t = 0.5 * (low + high)
    a = points[:-1] + t * (points[1:] - points[:-1])
    b = a[:-1] + t * (a[1:] - a[:-1])
    return a[0], b[0], b[0] + t * (b[1] - b[0])


def _raw_value(fcurve, frame: float) -> float:
    """The curve's keys' value at ``frame``, without its modifiers."""
    muted = [m.mute for m in fcurve.modifiers]
    for modifier in fcurve.modifiers:
        modifier.mute = True
    try:
        return float(fcurve.evaluate(frame))
    finally:
        for modifier, mute in zip(fcurve.modifiers, muted, strict=True):
            modifier.mute = mute


def _free(keys, index, left=None, right=None) -> None:
    """Give key ``index`` fixed handles (``left``/``right`` where given) that no later
    handle recalculation moves."""
    keys["handle_left_type"][index] = keys["handle_right_type"][index] = _FREE
    if left is not None:
        keys["handle_left"][index] = left
    if right is not None:
        keys["handle_right"][index] = right


def _point_keys(template, k: int, frames, values, left, right, interpolation) -> dict:
    """Keys at ``frames`` (F,) with ``values``, handles and interpolation, the other
    attributes those of key ``k`` of ``template``; free handles."""
    count = len(frames)
    keys = {name: np.repeat(values_[k: k + 1], count, axis=0) for name, values_ in template.items()}
    keys["co"] = np.stack([frames, values], -1).astype(np.float32)
    keys["handle_left"], keys["handle_right"] = left.astype(np.float32), right.astype(np.float32)
    keys["interpolation"][:] = interpolation
    keys["handle_left_type"][:] = keys["handle_right_type"][:] = _FREE
    return keys


def keys_to_cut(fcurve, cut_frame: float) -> dict[str, np.ndarray]:
    """The curve's keys at or before ``cut_frame`` and, where it has none there, a key at
    the cut that ends the segment the cut falls in with that segment's shape: a Bezier
    segment is split (its first key's right handle shortened), a linear or constant one
    keeps its line, an easing's part before the cut becomes Bezier keys a frame apart
    (with its slopes), an extrapolated stretch a line; the key at the cut is linear (the
    continuation's keys follow). Value and slope are the keys' own, without modifiers."""
    keys = read_keys(fcurve)
    frames = keys["co"][:, 0].astype(np.float64)
    kept = frames <= cut_frame + _SAME_FRAME
    own = _select(keys, kept)
    if np.any(np.abs(frames - cut_frame) <= _SAME_FRAME) or not len(frames):
        return own
    value = _raw_value(fcurve, cut_frame)
    point = np.array([[cut_frame, value]])
    k = int(np.count_nonzero(kept)) - 1
    if k < 0:  # the channel starts after the cut: it holds its first key's value before
        return _point_keys(keys, 0, point[:, 0], point[:, 1], point, point, _LINEAR)
    interpolation = own["interpolation"][k]
    left = point
    # A flat segment keeps its key as it is (its handles already lie on the line).
    level = [own["handle_right"][k, 1], own["co"][k, 1]]
    flat = np.allclose(level, value, rtol=0, atol=_FLAT * max(1.0, abs(value)))
    if k + 1 == len(frames):  # past the last key the curve extrapolates a line
        if interpolation == _BEZIER and not flat:
            third = (point[0] - own["co"][k]) / 3.0
            _free(own, k, right=own["co"][k] + third)
            left = point - third
        elif interpolation not in (_BEZIER, _CONSTANT):
            own["interpolation"][k] = _LINEAR
    elif interpolation == _BEZIER and not (flat and np.allclose(
        [keys["handle_left"][k + 1, 1], keys["co"][k + 1, 1]], value, rtol=0,
        atol=_FLAT * max(1.0, abs(value)),
    )):
        right, left, at = _split_bezier(_bezier_points(keys, k), cut_frame)
        _free(own, k, right=right)
        point, left = at[None], left[None]
    elif interpolation not in (_LINEAR, _CONSTANT):
        return _concatenate(own, _easing_as_bezier(fcurve, own, k, cut_frame))
    return _concatenate(own, _point_keys(own, k, point[:, 0], point[:, 1], left, point, _LINEAR))


def _slopes(fcurve, times: np.ndarray, start: float, end: float) -> np.ndarray:
    """The keys' slope at ``times`` within [start, end]: central differences inside,
    second-order one-sided ones at the ends (an easing's slope jumps at its keys)."""
    h = _SLOPE_STEP
    value = np.vectorize(lambda t: _raw_value(fcurve, t))
    central = (value(times + h) - value(times - h)) / (2 * h)
    ahead = (-3 * value(times) + 4 * value(times + h) - value(times + 2 * h)) / (2 * h)
    behind = (3 * value(times) - 4 * value(times - h) + value(times - 2 * h)) / (2 * h)
    return np.where(times - h < start, ahead, np.where(times + h > end, behind, central))


def _hermite(values, slopes, times, fraction: float) -> np.ndarray:
    """Each piece's cubic (ends ``values``, ``slopes``) at ``fraction`` of it. -> (F - 1,)"""
    s, step = fraction, np.diff(times)
    return ((2 * s**3 - 3 * s**2 + 1) * values[:-1] + (s**3 - 2 * s**2 + s) * step * slopes[:-1]
            + (-2 * s**3 + 3 * s**2) * values[1:] + (s**3 - s**2) * step * slopes[1:])


def _easing_as_bezier(fcurve, own, k: int, cut_frame: float) -> dict[str, np.ndarray]:
    """An easing segment from key ``k`` of ``own`` to the cut as Bezier keys whose handles
    follow its slopes, a frame apart and halved where they leave it by more than float
    precision (key ``k`` becomes their first: Bezier, free handles); the key at the cut
    is linear. -> the keys after ``k``."""
    start = float(own["co"][k, 0])
    times = np.append(np.arange(start, cut_frame - _SAME_FRAME, _EASING_STEP), cut_frame)
    for halving in range(_EASING_HALVINGS + 1):
        values = np.array([_raw_value(fcurve, t) for t in times])
        slopes = _slopes(fcurve, times, start, cut_frame)
        tolerance = _FLAT * max(1.0, float(np.abs(values).max()))
        worst = np.zeros(len(times) - 1)
        for fraction in (0.25, 0.5, 0.75):
            inside = times[:-1] + fraction * np.diff(times)
            truth = np.array([_raw_value(fcurve, t) for t in inside])
            worst = np.maximum(worst, np.abs(_hermite(values, slopes, times, fraction) - truth))
        coarse = worst > tolerance
        if not coarse.any() or halving == _EASING_HALVINGS:
            break
        times = np.sort(np.append(times, (times[:-1] + 0.5 * np.diff(times))[coarse]))
    third = np.diff(times) / 3.0  # Hermite handles: a third of the step along the slope
    points = np.stack([times, values], -1)
    left = points[1:] - np.stack([third, slopes[1:] * third], -1)
    right = points[:-1] + np.stack([third, slopes[:-1] * third], -1)
    _free(own, k, right=right[0])
    own["interpolation"][k] = _BEZIER
    added = _point_keys(own, k, times[1:], values[1:], left,
                        np.concatenate([right[1:], points[-1:]]), _BEZIER)
    added["interpolation"][-1] = _LINEAR
    return added


def _restrict_modifiers(fcurve, cut_frame: float) -> None:
    """The curve's modifiers act up to the cut only: before it the take plays as it did,
    after it the continuation (made from the pose they shaped) plays alone."""
    for modifier in fcurve.modifiers:
        end = min(modifier.frame_end, cut_frame) if modifier.use_restricted_range else cut_frame
        if not modifier.use_restricted_range:
            modifier.use_restricted_range = True
            modifier.frame_start = -1048574.0  # Blender's first frame
        modifier.frame_end = end


def merge_after_cut(target, source, cut_frame: float, obj: bpy.types.Object) -> None:
    """In ``target``, every channel ``source`` animates keeps ``target``'s shape up to
    ``cut_frame`` (:func:`keys_to_cut`; other keys and handles untouched) and takes
    ``source``'s keys after it; its modifiers act up to the cut only. A channel ``target``
    lacks gets ``source``'s keys from the cut. Other channels are not touched."""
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
            own = keys_to_cut(existing, cut_frame)
            _restrict_modifiers(existing, cut_frame)
        later = _select(incoming, frames > cut_frame + _SAME_FRAME)
        # The kept keys' handles stay the user's, even automatic ones beside the new keys.
        write_keys(existing, _concatenate(own, later), verbatim=len(own["co"]))


def hold_after_cut(action, cut_frame: float, obj: bpy.types.Object, paths) -> None:
    """``obj``'s channels in ``action`` whose data path is in ``paths`` end at the cut
    (:func:`keys_to_cut`) and hold their value there: a take's later keys are its truth."""
    for curve in fcurves_of(action, obj):
        if curve.data_path in paths and len(curve.keyframe_points):
            own = keys_to_cut(curve, cut_frame)
            _restrict_modifiers(curve, cut_frame)
            curve.extrapolation = "CONSTANT"
            write_keys(curve, own)


def copy_channels(target, source, cut_frame: float, obj: bpy.types.Object) -> None:
    """Every channel ``source`` animates gets ``source``'s keys in ``target`` (made where
    ``target`` lacks it), handles as they are; ``target``'s modifiers on it act up to the
    cut only, as :func:`merge_after_cut` left them on ``source``. Other channels are not
    touched."""
    target_curves = fcurves_of(target, obj, create=True)
    for curve in fcurves_of(source, obj):
        existing = target_curves.find(curve.data_path, index=curve.array_index)
        if existing is None:
            group = curve.group.name if curve.group else None
            existing = new_fcurve(target_curves, curve.data_path, curve.array_index, group)
        _restrict_modifiers(existing, cut_frame)
        existing.extrapolation = curve.extrapolation
        write_keys(existing, read_keys(curve))


def key_range(action: bpy.types.Action, obj: bpy.types.Object) -> tuple[float, float]:
    """First and last key of ``obj``'s channels in ``action`` (a manual frame range
    is no key). -> (first, last); (0, 0) where there are none."""
    ranges = [curve.range() for curve in fcurves_of(action, obj) if len(curve.keyframe_points)]
    if not ranges:
        return 0.0, 0.0
    return float(min(r[0] for r in ranges)), float(max(r[1] for r in ranges))


def frame_range(action: bpy.types.Action) -> tuple[float, float]:
    start, end = action.frame_range
    return float(start), float(end)
