"""Rendered comparisons: the prediction and the ghost side by side in Workbench.

Armatures do not render, so each gets a *proxy*: one mesh of thin octahedral
bones skinned to it (an Armature modifier, a vertex group per bone), in a flat
object colour — the prediction orange, the ghost (the truth) cyan. A camera
looks at the character from its right side, framing where it goes over the
rendered frames. Outputs: a video (H.264 in MP4) and a PNG strip of key frames.
"""

from __future__ import annotations

from pathlib import Path

import bmesh
import bpy
import numpy as np
from mathutils import Matrix, Vector

PREDICTION_COLOR = (1.0, 0.45, 0.05, 1.0)
GHOST_COLOR = (0.2, 0.85, 1.0, 1.0)
PROXY = "motion_render_proxy"  # custom property: the armature a proxy follows
RESOLUTION = (320, 240)


def add_proxy(armature: bpy.types.Object, color, name: str | None = None) -> bpy.types.Object:
    """A mesh that follows ``armature``'s pose, one octahedron per bone, in ``color``."""
    mesh = bpy.data.meshes.new(name or f"{armature.name}_proxy")
    bm = bmesh.new()
    groups = []
    for bone in armature.data.bones:
        head, tail = Vector(bone.head_local), Vector(bone.tail_local)
        length = (tail - head).length
        if length < 1e-6:
            continue
        axis = bone.matrix_local.to_3x3()
        width = max(0.12 * length, 0.015)
        ring = [head + (tail - head) * 0.2 + axis @ Vector(v) * width
                for v in ((1, 0, 0), (0, 0, 1), (-1, 0, 0), (0, 0, -1))]  # fmt: skip
        verts = [bm.verts.new(head), *(bm.verts.new(p) for p in ring), bm.verts.new(tail)]
        for i in range(4):
            bm.faces.new((verts[0], verts[1 + i], verts[1 + (i + 1) % 4]))
            bm.faces.new((verts[5], verts[1 + (i + 1) % 4], verts[1 + i]))
        groups.append(bone.name)
    bm.to_mesh(mesh)
    bm.free()
    proxy = bpy.data.objects.new(mesh.name, mesh)
    for collection in armature.users_collection:
        collection.objects.link(proxy)
    for i, bone_name in enumerate(groups):  # six vertices a bone, in order
        proxy.vertex_groups.new(name=bone_name).add(list(range(6 * i, 6 * i + 6)), 1.0, "REPLACE")
    proxy.parent = armature
    proxy.matrix_parent_inverse = Matrix.Identity(4)
    modifier = proxy.modifiers.new("Armature", "ARMATURE")
    modifier.object = armature
    proxy.color = color
    proxy.hide_select = True
    proxy[PROXY] = armature.name
    return proxy


def _camera(scene: bpy.types.Scene, points: np.ndarray) -> bpy.types.Object:
    """An orthographic camera on the characters' right (+X), framing ``points`` (N, 3)."""
    low, high = points.min(0), points.max(0)
    centre = (low + high) / 2
    size = max(high[1] - low[1], (high[2] - low[2]) * RESOLUTION[0] / RESOLUTION[1]) * 1.25 + 0.2
    data = bpy.data.cameras.new("Comparison camera")
    data.type = "ORTHO"
    data.ortho_scale = float(size)
    camera = bpy.data.objects.new("Comparison camera", data)
    scene.collection.objects.link(camera)
    camera.location = (float(high[0] + 10.0), float(centre[1]), float(centre[2]))
    camera.rotation_euler = (np.pi / 2, 0.0, np.pi / 2)  # looking along -X, Z up
    data.clip_end = 100.0
    scene.camera = camera
    return camera


def _joint_cloud(objects, frames) -> np.ndarray:
    scene = bpy.context.scene
    points = []
    for frame in frames:
        scene.frame_set(int(frame))
        for obj in objects:
            points.extend(tuple(obj.matrix_world @ b.head) for b in obj.pose.bones)
    return np.array(points)


def setup_scene(scene: bpy.types.Scene, armature, shadow, frames) -> None:
    """Proxies, camera and Workbench settings for rendering ``frames``."""
    add_proxy(armature, PREDICTION_COLOR)
    if shadow is not None:
        add_proxy(shadow, GHOST_COLOR)
    cloud = _joint_cloud(
        [o for o in (armature, shadow) if o is not None], frames[:: max(1, len(frames) // 8)]
    )
    _camera(scene, cloud)
    scene.render.engine = "BLENDER_WORKBENCH"
    scene.display.shading.light = "FLAT"
    scene.display.shading.color_type = "OBJECT"
    scene.display.shading.background_type = "VIEWPORT"
    scene.display.shading.background_color = (1.0, 1.0, 1.0)
    scene.render.resolution_x, scene.render.resolution_y = RESOLUTION
    scene.render.resolution_percentage = 100
    scene.render.film_transparent = False
    scene.view_settings.view_transform = "Standard"  # object colours come out as given
    world = scene.world or bpy.data.worlds.new("World")
    scene.world = world
    world.color = (1.0, 1.0, 1.0)
    for obj in (armature, shadow):
        if obj is not None:
            obj.hide_render = True


def _image_format(settings, kind: str) -> None:
    if hasattr(settings, "media_type"):  # Blender 5.0 splits images from videos
        settings.media_type = "VIDEO" if kind == "FFMPEG" else "IMAGE"
    settings.file_format = kind


def render_video(scene: bpy.types.Scene, frames, path: Path) -> Path:
    scene.frame_start, scene.frame_end = int(frames[0]), int(frames[-1])
    _image_format(scene.render.image_settings, "FFMPEG")
    scene.render.ffmpeg.format = "MPEG4"
    scene.render.ffmpeg.codec = "H264"
    scene.render.filepath = str(path)
    bpy.ops.render.render(animation=True)
    return path


def render_frame(scene: bpy.types.Scene, frame: int, path: Path) -> np.ndarray:
    """Render one frame to a PNG; -> its RGBA pixels (H, W, 4), top row first."""
    _image_format(scene.render.image_settings, "PNG")
    scene.render.image_settings.color_mode = "RGBA"
    scene.frame_set(int(frame))
    scene.render.filepath = str(path)
    bpy.ops.render.render(write_still=True)
    image = bpy.data.images.load(str(path))
    width, height = image.size
    pixels = np.empty(width * height * 4, dtype=np.float32)
    image.pixels.foreach_get(pixels)
    bpy.data.images.remove(image)
    return pixels.reshape(height, width, 4)[::-1]


def save_png(pixels: np.ndarray, path: Path) -> Path:
    """(H, W, 4) RGBA floats, top row first -> a PNG file."""
    height, width = pixels.shape[:2]
    image = bpy.data.images.new(path.stem, width, height, alpha=True)
    image.pixels.foreach_set(np.ascontiguousarray(pixels[::-1]).ravel())
    image.filepath_raw = str(path)
    image.file_format = "PNG"
    image.save()
    bpy.data.images.remove(image)
    return path


def render_strip(scene: bpy.types.Scene, frames, path: Path) -> np.ndarray:
    """Render ``frames`` and lay them side by side in one PNG. -> the strip's pixels."""
    tiles = [
        render_frame(scene, f, path.with_name(f"{path.stem}_{int(f):04d}.png")) for f in frames
    ]
    strip = np.concatenate(tiles, axis=1)
    save_png(strip, path)
    for f in frames:
        path.with_name(f"{path.stem}_{int(f):04d}.png").unlink()
    return strip


def srgb(linear) -> np.ndarray:
    """Linear RGB -> the sRGB values a PNG stores."""
    linear = np.asarray(linear, dtype=np.float64)
    return np.where(linear <= 0.0031308, 12.92 * linear, 1.055 * linear ** (1 / 2.4) - 0.055)


def colour_share(pixels: np.ndarray, color, tolerance: float = 0.08) -> float:
    """Share of a PNG's pixels within ``tolerance`` of the linear ``color``. (H, W, 4) -> float."""
    distance = np.abs(pixels[..., :3] - srgb(color[:3]).astype(np.float32)).max(-1)
    return float(np.mean(distance < tolerance))
