"""Rendered comparisons: the prediction beside the truth on a ground, labelled.

Figures. Where meshes are skinned to the armature (an Armature modifier on it, or
parented to it), the prediction is the character's own meshes and the truth a
copy of them deformed by the ghost (:mod:`blender_addon.ghost`, which plays the
take). A bare armature gets solid bone shapes and joint balls on both. The
prediction is orange, the truth cyan, in Workbench through the object colour and
in EEVEE through one material that reads it. The truth stands beside the
prediction, shifted along the camera's right (a Child Of constraint on the ghost
and on copies not parented to it), so both are seen whole in every frame, also
where they coincide (the cut).

Camera. Perspective, from the character's front right (its facing at the cut:
the root bone's turn from its rest pose, rest poses facing -Y as Blender's do),
a little above. Its distance makes the figures' tallest extent two thirds of the
frame's height, and it follows the pair's roots along the ground (smoothed over
half a second), never up and down, so the scale stays fixed.

Ground: a plane at the lowest point the figures reach, with a grid of lines
(a round spacing near a quarter of the height), and the engine's shadows as the
contact shadow. Frames are rendered one at a time and labelled in the pixels
(:mod:`motion_cli.raster`); the video is encoded from them by the sequencer and
the strip is a grid of half-size frames under a title and a legend.
"""

from __future__ import annotations

import tempfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import bpy
import numpy as np
from mathutils import Matrix, Vector

from blender_addon import mapping
from blender_addon.ghost import GHOST_COLOR
from blender_addon.rig import scene_fps
from motion_cli import body, plot, raster

PREDICTION_COLOR = (1.0, 0.42, 0.05, 1.0)
TRUTH_COLOR = GHOST_COLOR  # the truth is cyan in the viewport too
GROUND_COLOR = (0.78, 0.78, 0.76, 1.0)
GRID_COLOR = (0.55, 0.55, 0.54, 1.0)
BACKGROUND = (0.88, 0.9, 0.93)
TEXT_BOX = (0.08, 0.08, 0.1, 0.72)
ENGINES = ("workbench", "eevee")
FRAME_SIZE = (960, 720)  # the video's frames; strip panels are half that
STRIP_COLUMNS = 4
STRIP_PANELS = 8  # two rows
FILL = 0.66  # of the frame's height: the figures' tallest extent
ELEVATION = np.radians(17.0)
AZIMUTH = np.radians(55.0)  # from the character's facing towards its right
FOLLOW_SECONDS = 0.5  # the camera follows the roots averaged over this window
LIGHT_DIRECTION = (-0.35, 0.45, 0.82)  # towards the light: above, front left of the camera
RENDERED = "motion_render"  # custom property on everything the render adds


@dataclass
class Stage:
    """A scene set up for rendering the comparison."""

    scene: bpy.types.Scene
    camera: bpy.types.Object
    targets: dict[int, np.ndarray]  # scene frame -> the camera's target (3,)
    view: np.ndarray  # (3,) unit vector from the target towards the camera
    distance: float
    size: tuple[int, int]


# ---- figures -------------------------------------------------------------------
def skinned_meshes(scene: bpy.types.Scene, armature: bpy.types.Object) -> list[bpy.types.Object]:
    """The scene's rendered meshes deformed by ``armature`` (Armature modifier) or
    parented to it."""
    return [
        obj
        for obj in scene.objects
        if obj.type == "MESH"
        and not obj.hide_render
        and RENDERED not in obj
        and (
            obj.parent == armature
            or any(m.type == "ARMATURE" and m.object == armature for m in obj.modifiers)
        )
    ]


def _mark(obj: bpy.types.Object, collection: bpy.types.Collection) -> bpy.types.Object:
    obj[RENDERED] = True
    collection.objects.link(obj)
    return obj


def _figure_material() -> bpy.types.Material:
    """One material for EEVEE whose colour is the object's (Workbench reads that directly)."""
    material = bpy.data.materials.get("Comparison colour")
    if material is not None:
        return material
    material = bpy.data.materials.new("Comparison colour")
    if material.node_tree is None:  # Blender 4.2 makes node trees on request (5.0 always)
        material.use_nodes = True
    nodes = material.node_tree.nodes
    shader = nodes.get("Principled BSDF") or nodes.new("ShaderNodeBsdfPrincipled")
    shader.inputs["Roughness"].default_value = 0.55
    info = nodes.new("ShaderNodeObjectInfo")
    material.node_tree.links.new(info.outputs["Color"], shader.inputs["Base Color"])
    return material


def _paint(obj: bpy.types.Object, color) -> None:
    """Give ``obj`` ``color`` in both engines without touching its mesh's own materials."""
    obj.color = color
    if not obj.material_slots:
        obj.data.materials.append(None)
    for slot in obj.material_slots:
        slot.link = "OBJECT"
        slot.material = _figure_material()


# An octahedron along a bone: its head, a ring of four a fifth of the way, its tail.
_OCTAHEDRON = [[0, 1 + i, 1 + (i + 1) % 4] for i in range(4)] + [
    [5, 1 + (i + 1) % 4, 1 + i] for i in range(4)
]
_RING = np.array([[1.0, 0, 0], [0, 0, 1.0], [-1.0, 0, 0], [0, 0, -1.0]])


def _octahedron(bone: bpy.types.Bone, thickness: float) -> np.ndarray:
    """The shape's vertices (6, 3) in the armature's space (rest pose)."""
    head, tail = np.array(bone.head_local), np.array(bone.tail_local)
    axes = np.array(bone.matrix_local)[:3, :3]
    ring = head + 0.2 * (tail - head) + max(0.16 * bone.length, thickness) * _RING @ axes.T
    return np.concatenate([[head], ring, [tail]])


def _bone_shapes(
    armature: bpy.types.Object, thickness: float, collection
) -> tuple[bpy.types.Object, bpy.types.Object]:
    """Solid shapes following ``armature``'s pose: an octahedron along each deforming
    bone (every bone where none deforms) and a ball at each joint. -> (bones, joints)."""
    body_bones = {b.name for b in _root(armature).bone.children_recursive} | {_root(armature).name}
    shown = [b for b in armature.data.bones if b.name in body_bones and b.length > 1e-6]
    bones = [b for b in shown if b.use_deform] or shown  # not the ground or control bones
    sphere, sphere_faces = body.unit_sphere()
    ball = 0.8 * thickness * sphere
    ends = [(b, b.head_local) for b in bones] + [(b, b.tail_local) for b in bones if not b.children]
    joints = [(b.name, np.array(end) + ball, sphere_faces) for b, end in ends]
    shapes = [(b.name, _octahedron(b, thickness), _OCTAHEDRON) for b in bones]
    made = []
    for part, pieces in (("bones", shapes), ("joints", joints)):
        obj = _mark(body.rigid_mesh(armature, f"{armature.name}_{part}", pieces), collection)
        if part == "joints":
            obj.data.shade_smooth()
        made.append(obj)
    return made[0], made[1]


def _shade(color, factor: float) -> tuple:
    return (*(factor * np.asarray(color[:3])).tolist(), 1.0)


def _truth_copy(mesh: bpy.types.Object, armature, ghost, offset, collection) -> bpy.types.Object:
    """A copy of ``mesh`` (sharing its mesh data) that the ghost deforms, shifted by
    ``offset`` (the ghost's own shift where it is parented to the ghost)."""
    copy = _mark(mesh.copy(), collection)
    copy.name = f"{mesh.name}_truth"
    for modifier in copy.modifiers:
        if modifier.type == "ARMATURE" and modifier.object == armature:
            modifier.object = ghost
    if copy.parent == armature:
        copy.parent = ghost
    else:
        _shift(copy, offset)
    return copy


def _shift(obj: bpy.types.Object, offset: bpy.types.Object) -> None:
    """Move ``obj`` by ``offset``'s location in world space, after its own constraints."""
    child_of = obj.constraints.new("CHILD_OF")
    child_of.name = "Comparison offset"
    child_of.target = offset
    child_of.inverse_matrix = Matrix.Identity(4)


def _figures(scene, armature, ghost, offset, collection) -> tuple[list, list]:
    """-> (prediction objects, truth objects), painted."""
    meshes = skinned_meshes(scene, armature)
    if meshes:
        prediction = meshes
        truth = [_truth_copy(m, armature, ghost, offset, collection) for m in meshes if ghost]
        for obj in prediction:
            _paint(obj, PREDICTION_COLOR)
        for obj in truth:
            _paint(obj, TRUTH_COLOR)
        return prediction, truth
    thickness = 0.018 * _rest_extent(armature)
    figures = []
    for skeleton, color in ((armature, PREDICTION_COLOR), (ghost, TRUTH_COLOR)):
        if skeleton is None:
            figures.append([])
            continue
        bones, joints = _bone_shapes(skeleton, thickness, collection)
        _paint(bones, color)
        _paint(joints, _shade(color, 0.7))
        figures.append([bones, joints])
    return figures[0], figures[1]


def _rest_extent(armature) -> float:
    """The largest extent of the armature's rest pose in world units."""
    ends = [tuple(b.head_local) for b in armature.data.bones]
    ends += [tuple(b.tail_local) for b in armature.data.bones]
    points = np.array(ends) @ np.array(armature.matrix_world.to_3x3()).T
    return float(np.ptp(points, axis=0).max())


# ---- measuring the figures -----------------------------------------------------
def _root(armature) -> bpy.types.PoseBone:
    """The hips: the bone the stored mapping gives the skeleton's root (a rig may carry
    them under a ground or control bone that stays put while they travel), else the
    top bone with the most bones below it."""
    for skeleton in mapping.PRESETS:
        hips = (mapping.stored_mapping(armature.data, skeleton) or {}).get("Hips")
        if hips in armature.pose.bones:
            return armature.pose.bones[hips]
    tops = [b for b in armature.pose.bones if b.parent is None]
    return max(tops, key=lambda b: len(b.children_recursive))


def facing(armature) -> np.ndarray:
    """The character's facing at the current frame, on the ground: (3,) unit vector."""
    root = _root(armature)
    turn = (
        armature.matrix_world.to_3x3()
        @ root.matrix.to_3x3()
        @ root.bone.matrix_local.to_3x3().inverted()
    )
    forward = np.array(turn @ Vector((0.0, -1.0, 0.0)))
    forward[2] = 0.0
    norm = np.linalg.norm(forward)
    return forward / norm if norm > 0.2 else np.array([0.0, -1.0, 0.0])


def _bounds(objects, depsgraph) -> np.ndarray:
    """World bounds of the evaluated ``objects``: (2, 3) low, high."""
    corners = []
    for obj in objects:
        evaluated = obj.evaluated_get(depsgraph)
        box = np.array([tuple(c) for c in evaluated.bound_box])
        world = np.array(evaluated.matrix_world)
        corners.append(box @ world[:3, :3].T + world[:3, 3])
    points = np.concatenate(corners)
    return np.stack([np.nanmin(points, 0), np.nanmax(points, 0)])


def _measure(scene, armatures, objects, frames) -> tuple[np.ndarray, np.ndarray]:
    """Per frame the roots' mean position (F, 3) and the figures' bounds (F, 2, 3)."""
    roots, bounds = [], []
    for frame in frames:
        scene.frame_set(int(frame))
        depsgraph = bpy.context.evaluated_depsgraph_get()
        heads = [np.array(a.matrix_world @ _root(a).head) for a in armatures]
        roots.append(np.mean(heads, axis=0))
        bounds.append(_bounds(objects, depsgraph))
    return np.array(roots), np.array(bounds)


def _follow(frames: np.ndarray, points: np.ndarray, fps: float) -> np.ndarray:
    """Each frame's point averaged with its neighbours within FOLLOW_SECONDS / 2:
    (F,), (F, 3) -> (F, 3). Frames whose point is not finite are left out."""
    near = np.abs(frames[:, None] - frames[None, :]) <= FOLLOW_SECONDS / 2 * fps
    valid = np.all(np.isfinite(points), axis=1)
    weights = near & valid[None, :]
    weights = np.where(weights.any(1, keepdims=True), weights, valid[None, :])
    return weights @ np.nan_to_num(points) / np.maximum(weights.sum(1, keepdims=True), 1)


# ---- the stage -----------------------------------------------------------------
def _quad_mesh(name: str, quads: np.ndarray) -> bpy.types.Mesh:
    """Quads (Q, 4, 3), corners counter-clockwise seen from above -> a mesh."""
    mesh = bpy.data.meshes.new(name)
    faces = np.arange(quads.shape[0] * 4).reshape(-1, 4).tolist()
    mesh.from_pydata(quads.reshape(-1, 3).tolist(), [], faces)
    return mesh


def _ground(collection, centre: np.ndarray, height: float, reach: float, z: float) -> None:
    """A plane at height ``z`` and a grid of lines around ``centre`` (3,); ``reach``:
    how far the figures go."""
    square = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    # Far enough that its edge stays above the frame's top at the camera's elevation;
    # much larger and Blender 4.2's Workbench shadows break up.
    plane = np.append(centre[:2] + (40 * height + reach) * square, np.full((4, 1), z), axis=1)
    ground = _mark(bpy.data.objects.new("Ground", _quad_mesh("Ground", plane[None])), collection)
    _paint(ground, GROUND_COLOR)
    spacing = plot.round_step(height, 4)
    half = np.ceil((6 * height + reach) / spacing) * spacing
    offsets = np.arange(-half, half + spacing / 2, spacing)  # (L,)
    # A line along x at each offset, then the same turned a quarter about z.
    along_x = square * [half, height / 220] + np.stack([0 * offsets, offsets], -1)[:, None]
    along_y = along_x[..., ::-1] * [-1.0, 1.0]
    lines = np.concatenate([along_x, along_y]) + np.round(centre[:2] / spacing) * spacing
    lifted = np.append(lines, np.full((*lines.shape[:2], 1), z + height * 1e-3), axis=-1)
    grid = _mark(bpy.data.objects.new("Grid", _quad_mesh("Grid", lifted)), collection)
    _paint(grid, GRID_COLOR)


def _engine(scene: bpy.types.Scene, engine: str, collection) -> None:
    scene.view_settings.view_transform = "Standard"  # object colours come out as given
    scene.view_settings.look = "None"
    world = scene.world or bpy.data.worlds.new("World")
    scene.world = world
    world.color = BACKGROUND
    if engine == "workbench":
        scene.render.engine = "BLENDER_WORKBENCH"
        shading = scene.display.shading
        shading.light = "STUDIO"
        shading.studio_light = "paint.sl"  # bright and even: the colours read as given
        shading.color_type = "OBJECT"
        shading.show_shadows = True
        shading.shadow_intensity = 0.45
        shading.show_cavity = False
        scene.display.light_direction = LIGHT_DIRECTION
        scene.display.shadow_focus = 0.2
        # FXAA takes 0.43 times the time of 5 samples a frame; the strip's panels are
        # halved from the frames, so they are supersampled still.
        scene.display.render_aa = "FXAA"
        return
    names = [e.identifier for e in bpy.types.RenderSettings.bl_rna.properties["engine"].enum_items]
    scene.render.engine = "BLENDER_EEVEE_NEXT" if "BLENDER_EEVEE_NEXT" in names else "BLENDER_EEVEE"
    scene.eevee.taa_render_samples = 16
    if world.node_tree is None:
        world.use_nodes = True
    background = world.node_tree.nodes.get("Background")
    background.inputs["Color"].default_value = (*BACKGROUND, 1.0)
    # The Standard view transform shows colours as given: light that a white ground
    # takes to about 0.8, not past 1.
    background.inputs["Strength"].default_value = 0.3
    sun = bpy.data.lights.new("Comparison sun", "SUN")
    sun.energy = 0.9
    sun.angle = np.radians(6.0)
    light = _mark(bpy.data.objects.new("Comparison sun", sun), collection)
    light.rotation_euler = Vector(LIGHT_DIRECTION).to_track_quat("Z", "Y").to_euler()


def _camera(collection, size: tuple[int, int], height: float, width: float):
    """A perspective camera and the distance at which a ``height`` tall, ``width`` wide
    pair of figures fills the frame as FILL says. -> (camera, distance)."""
    data = bpy.data.cameras.new("Comparison camera")
    data.lens, data.sensor_fit, data.sensor_height = 50.0, "VERTICAL", 24.0
    vertical = 2 * np.arctan(12.0 / 50.0)
    horizontal = 2 * np.arctan(np.tan(vertical / 2) * size[0] / size[1])
    distance = max(height / FILL / (2 * np.tan(vertical / 2)),
                   width / 0.9 / (2 * np.tan(horizontal / 2)))
    data.clip_start, data.clip_end = distance / 50, distance + 100 * height
    return _mark(bpy.data.objects.new("Comparison camera", data), collection), float(distance)


def stage_comparison(
    scene: bpy.types.Scene,
    armature: bpy.types.Object,
    ghost: bpy.types.Object | None,
    frames: Sequence[int],
    cut_frame: int,
    engine: str = "workbench",
    size: tuple[int, int] = FRAME_SIZE,
) -> Stage:
    """Figures, ground, light and a following camera for rendering ``frames``."""
    if engine not in ENGINES:
        raise ValueError(f"no render engine {engine!r}; use one of {', '.join(ENGINES)}")
    collection = bpy.data.collections.new("Comparison render")
    scene.collection.children.link(collection)
    scene.frame_set(int(cut_frame))
    forward = facing(armature)
    around = np.cos(AZIMUTH) * forward + np.sin(AZIMUTH) * np.cross(forward, [0.0, 0.0, 1.0])
    view = np.append(around[:2] * np.cos(ELEVATION), np.sin(ELEVATION))
    screen_right = np.cross([0.0, 0.0, 1.0], around)
    offset = _mark(bpy.data.objects.new("Truth offset", None), collection)
    prediction, truth = _figures(scene, armature, ghost, offset, collection)
    frames = np.asarray(frames)
    armatures = [armature] + ([ghost] if ghost is not None else [])
    roots, bounds = _measure(scene, armatures, prediction + truth, frames)
    height = float(np.nanmax(bounds[:, 1, 2] - bounds[:, 0, 2]))
    ground_z = float(np.nanmin(bounds[:, 0, 2]))
    separation = 0.75 * height if ghost is not None else 0.0
    offset.location = (screen_right * separation).tolist()
    if ghost is not None:
        _shift(ghost, offset)
    # The truth stands `separation` to the right: the pair's middle is half of it.
    fps = scene_fps(scene)
    track = _follow(frames, roots + screen_right * separation / 2, fps)
    track[:, 2] = ground_z + 0.5 * height
    camera, distance = _camera(collection, size, height, separation + height)
    scene.camera = camera
    _ground(collection, track.mean(0), height, float(np.ptp(track[:, :2], axis=0).max()), ground_z)
    _engine(scene, engine, collection)
    scene.render.resolution_x, scene.render.resolution_y = size
    scene.render.resolution_percentage = 100
    scene.render.film_transparent = False
    targets = {int(f): t for f, t in zip(frames, track, strict=True)}
    return Stage(scene, camera, targets, view, distance, tuple(size))


# ---- rendering and labelling ---------------------------------------------------
def _image_format(settings, kind: str) -> None:
    if hasattr(settings, "media_type"):  # Blender 5.0 splits images from videos
        settings.media_type = "VIDEO" if kind == "FFMPEG" else "IMAGE"
    settings.file_format = kind


def render_frame(stage: Stage, frame: int, path: Path) -> np.ndarray:
    """Render scene frame ``frame`` (the camera at its target) to a PNG; -> its pixels."""
    scene = stage.scene
    scene.frame_set(int(frame))
    target = stage.targets[int(frame)]
    location = Vector((target + stage.view * stage.distance).tolist())
    stage.camera.location = location
    stage.camera.rotation_euler = (Vector(target.tolist()) - location).to_track_quat(
        "-Z", "Y"
    ).to_euler()
    _image_format(scene.render.image_settings, "PNG")
    scene.render.image_settings.color_mode = "RGBA"
    scene.render.filepath = str(path)
    bpy.ops.render.render(write_still=True, scene=scene.name)
    return raster.load_png(path)


def label(image: np.ndarray, lines: Sequence[str], text_height: int) -> None:
    """Write ``lines`` in a dark box at the image's top left."""
    pad = max(2, text_height // 3)
    width = max(raster.text_width(line, text_height) for line in lines) + 2 * pad
    raster.fill_box(image, pad, pad, width, len(lines) * text_height + 2 * pad, TEXT_BOX)
    for i, line in enumerate(lines):
        raster.draw_text(image, line, 2 * pad, 2 * pad + i * text_height, text_height, (1, 1, 1))


def draw_legend(image: np.ndarray, entries, x: int, y: int, text_height: int, color) -> None:
    """Colour swatches and their names in a row from (x, y): entries [(text, rgba)]."""
    for text, swatch in entries:
        raster.fill_box(image, x, y + text_height // 5, text_height, text_height * 3 // 5, swatch)
        x += int(1.4 * text_height)
        x += raster.draw_text(image, text, x, y, text_height, color) + text_height


def legend_entries(model: str, with_truth: bool) -> list[tuple[str, tuple]]:
    entries = [(f"prediction ({model})", PREDICTION_COLOR)]
    return entries + ([("truth", TRUTH_COLOR)] if with_truth else [])


def encode_video(images: Sequence[Path], fps: float, size: tuple[int, int], path: Path) -> Path:
    """PNG frames -> an H.264 MP4 at ``fps``, through a scratch sequencer scene."""
    scene = bpy.data.scenes.new("Comparison video")
    try:
        editor = scene.sequence_editor_create()
        strips = editor.strips if hasattr(editor, "strips") else editor.sequences  # 5.0 renamed
        strip = strips.new_image("frames", str(images[0]), channel=1, frame_start=1)
        for image in images[1:]:
            strip.elements.append(image.name)
        scene.frame_start, scene.frame_end = 1, len(images)
        scene.render.resolution_x, scene.render.resolution_y = size
        scene.render.resolution_percentage = 100
        scene.render.fps = max(1, int(round(fps)))
        scene.render.fps_base = scene.render.fps / fps
        scene.view_settings.view_transform = "Standard"  # the frames are display values already
        _image_format(scene.render.image_settings, "FFMPEG")
        scene.render.ffmpeg.format = "MPEG4"
        scene.render.ffmpeg.codec = "H264"
        scene.render.filepath = str(path)
        bpy.ops.render.render(animation=True, scene=scene.name)
    finally:
        bpy.data.scenes.remove(scene)
    return path


def compose_strip(panels: Sequence[np.ndarray], title: str, legend, columns: int) -> np.ndarray:
    """Panels (H, W, 4) in rows of ``columns`` under a band with the title and legend."""
    height, width = panels[0].shape[:2]
    rows = -(-len(panels) // columns)
    band = max(16, height // 7)
    text = int(band * 0.55)
    strip = np.ones((band + rows * height, columns * width, 4), dtype=np.float32)
    strip[..., :3] = 0.97
    x = raster.draw_text(strip, title, text // 2, (band - text) // 2, text, (0.1, 0.1, 0.1))
    draw_legend(strip, legend, x + 2 * text, (band - text) // 2, text, (0.1, 0.1, 0.1))
    for i, panel in enumerate(panels):
        row, column = divmod(i, columns)
        strip[band + row * height : band + (row + 1) * height,
              column * width : (column + 1) * width] = panel
    return strip


def render_comparison(
    stage: Stage,
    video_frames: Sequence[int],
    strip_frames: Sequence[int],
    captions: Callable[[int], list[str]],
    legend,
    title: str,
    folder: Path,
    video_fps: float,
) -> tuple[Path, Path]:
    """Render every frame once, label it, and write ``comparison.mp4`` (the video
    frames) and ``strip.png`` (the strip frames, half size). -> (video, strip)."""
    video, strip = set(map(int, video_frames)), list(map(int, strip_frames))
    frame_text = max(10, stage.size[1] // 32)
    panel_text = max(8, stage.size[1] // 2 // 22)
    panels = {}
    with tempfile.TemporaryDirectory(prefix="comparison_") as scratch:
        scratch = Path(scratch)
        images = []
        for frame in sorted(video | set(strip)):
            pixels = render_frame(stage, frame, scratch / "render.png")
            if frame in strip:
                panel = raster.downsample(pixels, 2)
                label(panel, captions(frame), panel_text)
                panels[frame] = panel
            if frame in video:
                label(pixels, captions(frame), frame_text)
                draw_legend(pixels, legend, frame_text // 2, stage.size[1] - 3 * frame_text // 2,
                            frame_text, (0.1, 0.1, 0.1))
                images.append(raster.save_png(pixels, scratch / f"frame_{frame:06d}.png"))
        strip_path = raster.save_png(
            compose_strip([panels[f] for f in strip], title, legend, STRIP_COLUMNS),
            folder / "strip.png",
        )
        video_path = encode_video(images, video_fps, stage.size, folder / "comparison.mp4")
    return video_path, strip_path
