"""Viewport error lines: from each mapped bone's head on the prediction to the ghost's."""

import bpy

from . import result_state
from .ghost import ghost_of

_handle = None


def _segments(context) -> list[tuple]:
    settings = context.scene.motion_continuation
    if not settings.show_error_lines:
        return []
    points = []
    for obj in context.visible_objects:
        ghost = ghost_of(obj) if result_state.has(obj) else None
        if ghost is None:
            continue
        for bone in obj.pose.bones:
            twin = ghost.pose.bones.get(bone.name)
            if twin is not None:
                points.append(tuple(obj.matrix_world @ bone.head))
                points.append(tuple(ghost.matrix_world @ twin.head))
    return points


def _draw():
    import gpu
    from gpu_extras.batch import batch_for_shader

    points = _segments(bpy.context)
    if not points:
        return
    shader = gpu.shader.from_builtin("UNIFORM_COLOR")
    batch = batch_for_shader(shader, "LINES", {"pos": points})
    shader.uniform_float("color", (1.0, 0.3, 0.2, 1.0))
    gpu.state.line_width_set(2.0)
    batch.draw(shader)
    gpu.state.line_width_set(1.0)


def register():
    global _handle
    if not bpy.app.background:
        _handle = bpy.types.SpaceView3D.draw_handler_add(_draw, (), "WINDOW", "POST_VIEW")


def unregister():
    global _handle
    if _handle is not None:
        bpy.types.SpaceView3D.draw_handler_remove(_handle, "WINDOW")
        _handle = None
