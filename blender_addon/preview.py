"""Live preview: the continuation from the playhead, drawn over the viewport.

While *Live preview* is on, each change of the playhead or of the active armature's
keys (or of the panel's settings) makes the continuation the Continue Motion button
would make with the cut at the playhead, and the viewport shows its poses a fifth of a
second apart as a fading stick figure of the canonical skeleton at the rig's size. No
key is written and no undo step is made: the core call reads the take as Continue
does (:func:`session.prepare`, :func:`session.predict_steps`) and nothing is kept but
the poses. Continue Motion at that frame writes the same continuation.

The work runs on a timer after the change (never inside a depsgraph handler, which
must not change the scene), once per change: an unchanged key (:func:`preview_key`)
reuses what was drawn. While the animation plays nothing is recomputed.
"""

from __future__ import annotations

import hashlib
import time
from dataclasses import dataclass, replace

import bpy
import numpy as np

from motion_core.continuation import ContinuationError
from motion_core.kinematics import CANONICAL_TO_BLENDER, forward_kinematics
from motion_core.steps import run_steps

from . import actions, session

POSE_SPACING_SECONDS = 0.2  # the poses drawn: one every this long after the cut
_STATE: dict = {"preview": None, "error": None, "pending": False, "busy": False, "draw": None}


@dataclass(frozen=True)
class Preview:
    """What the viewport draws: canonical joints in world space at instants after the cut."""

    key: tuple
    joints: np.ndarray  # (P, J, 3) world positions, the first pose at the cut
    parents: np.ndarray  # (J,) the canonical skeleton's parents
    seconds: np.ndarray  # (P,) time after the cut of each pose
    compute_seconds: float  # how long making it took


def take_fingerprint(obj: bpy.types.Object) -> str:
    """A digest of the assigned action's keys (every key's frame, value and handles)."""
    animation = obj.animation_data
    action = animation.action if animation else None
    digest = hashlib.sha1(str(action.as_pointer() if action else 0).encode())
    for curve in actions.fcurves_of(action, obj) if action else ():
        digest.update(f"{curve.data_path}[{curve.array_index}]".encode())
        points = curve.keyframe_points
        for attribute in ("co", "handle_left", "handle_right"):
            values = np.empty(len(points) * 2, dtype=np.float32)
            points.foreach_get(attribute, values)
            digest.update(values.tobytes())
    return digest.hexdigest()


def preview_key(obj: bpy.types.Object, scene: bpy.types.Scene, settings) -> tuple:
    """What a preview depends on: the armature, the take's keys, the cut, the settings."""
    return (obj.as_pointer(), take_fingerprint(obj), settings)


def preview_settings(scene: bpy.types.Scene):
    """The panel's settings with the cut at the playhead and one continuation."""
    settings = scene.motion_continuation.continuation_settings(scene)
    return replace(settings, cut_frame=scene.frame_current, variations=1)


def make_preview(obj: bpy.types.Object, scene: bpy.types.Scene, settings) -> Preview:
    """The continuation Continue Motion would make with ``settings``, as poses to draw.
    Raises ContinuationError as Continue would."""
    started = time.perf_counter()
    plan = session.prepare(obj, scene, settings)
    (continuation,) = run_steps(session.predict_steps(plan))
    motion = continuation.motion
    step = motion.rows_for(POSE_SPACING_SECONDS)
    rows = np.arange(0, len(motion), step)
    canonical = forward_kinematics(motion.frames[rows], motion.skeleton)  # (P, J, 3) mm
    # canonical_from_world_pose's change of frame undone: world = C p * scale
    world = canonical @ CANONICAL_TO_BLENDER.T * plan.binding.rig_scale
    return Preview(preview_key(obj, scene, settings), world, motion.skeleton.parents,
                   rows / motion.rate_hz, time.perf_counter() - started)


def current() -> Preview | None:
    """The preview drawn now, if any."""
    return _STATE["preview"]


def current_error() -> str | None:
    """Why no preview is drawn for the active armature (its Continue would refuse)."""
    return _STATE["error"]


def refresh(context=None) -> Preview | None:
    """Make the preview for the active armature if its key changed; -> what is drawn."""
    context = context or bpy.context
    scene, obj = context.scene, context.view_layer.objects.active
    if obj is None or obj.type != "ARMATURE" or not scene.motion_continuation.live_preview:
        _STATE.update(preview=None, error=None)
        return None
    try:
        settings = preview_settings(scene)
        if _STATE["preview"] is not None and _STATE["preview"].key == preview_key(
                obj, scene, settings):
            return _STATE["preview"]
        _STATE["busy"] = True  # the reads below move the playhead and back
        try:
            _STATE.update(preview=make_preview(obj, scene, settings), error=None)
        finally:
            _STATE["busy"] = False
    except ContinuationError as error:
        _STATE.update(preview=None, error=str(error))
    _redraw(context)
    return _STATE["preview"]


def _redraw(context) -> None:
    for window in getattr(context.window_manager, "windows", ()):
        for area in window.screen.areas:
            if area.type == "VIEW_3D":
                area.tag_redraw()


def _on_timer():
    _STATE["pending"] = False
    refresh()
    return None  # once


def _on_change(scene, depsgraph=None):
    """A handler: schedule one refresh after the change (not while the preview's own
    reads move the playhead, nor while the animation plays)."""
    if _STATE["busy"] or _STATE["pending"] or not scene.motion_continuation.live_preview:
        return
    screen = getattr(bpy.context, "screen", None)
    if screen is not None and screen.is_animation_playing:
        return
    _STATE["pending"] = True
    bpy.app.timers.register(_on_timer, first_interval=0.0)


def toggled(settings, context) -> None:
    """The panel toggle's update: draw at once, or drop what was drawn."""
    if settings.live_preview:
        refresh(context)
    else:
        _STATE.update(preview=None, error=None)
        _redraw(context)


def segments(preview: Preview) -> tuple[list[tuple], list[tuple]]:
    """Line segments (start, end pairs) and their colours, the later poses fainter."""
    points, colours = [], []
    count = len(preview.joints)
    for i, pose in enumerate(preview.joints):
        alpha = 1.0 - 0.7 * i / max(count - 1, 1)
        for joint, parent in enumerate(preview.parents):
            if parent >= 0:
                points += [tuple(pose[parent]), tuple(pose[joint])]
                colours += [(0.2, 0.8, 1.0, alpha)] * 2
    return points, colours


def _draw():
    import gpu
    from gpu_extras.batch import batch_for_shader

    preview = _STATE["preview"]
    if preview is None:
        return
    points, colours = segments(preview)
    shader = gpu.shader.from_builtin("SMOOTH_COLOR")
    batch = batch_for_shader(shader, "LINES", {"pos": points, "color": colours})
    gpu.state.blend_set("ALPHA")
    gpu.state.line_width_set(2.0)
    batch.draw(shader)
    gpu.state.line_width_set(1.0)
    gpu.state.blend_set("NONE")


def register():
    for handlers in (bpy.app.handlers.frame_change_post, bpy.app.handlers.depsgraph_update_post):
        if _on_change not in handlers:
            handlers.append(_on_change)
    if not bpy.app.background:
        _STATE["draw"] = bpy.types.SpaceView3D.draw_handler_add(_draw, (), "WINDOW", "POST_VIEW")


def unregister():
    for handlers in (bpy.app.handlers.frame_change_post, bpy.app.handlers.depsgraph_update_post):
        if _on_change in handlers:
            handlers.remove(_on_change)
    if _STATE["draw"] is not None:
        bpy.types.SpaceView3D.draw_handler_remove(_STATE["draw"], "WINDOW")
    _STATE.update(preview=None, error=None, pending=False, busy=False, draw=None)
