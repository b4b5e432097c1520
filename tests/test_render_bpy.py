"""Rendered comparisons measured on their pixels, the error plot, and the batch's report."""

import json
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from blender_addon import ghost  # noqa: E402
from motion_cli import batch, body, plot, raster, render  # noqa: E402
from motion_core.root_motion import rows_to_absolute  # noqa: E402
from motion_core.sample_takes import walk_cycle  # noqa: E402
from motion_core.skeleton import H36M  # noqa: E402
from sample_rigs.bvh import write_bvh  # noqa: E402
from sample_rigs.rigs import walking_rig  # noqa: E402

FRAME = (320, 240)  # small frames: the strip's panels are 160 x 120
PANEL = (FRAME[0] // 2, FRAME[1] // 2)


def character_blend(path: Path) -> Path:
    """A .blend with a generated rig, a mesh skinned to it and a walk."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.context.scene.render.fps = 25
    obj = walking_rig(4.0)
    body.add_body(obj)
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    return path


def figure_masks(pixels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pixels (H, W, 4) -> where the prediction (orange) and the truth (cyan) show, by
    hue: the ground, the background and the labels are grey."""
    rgb = pixels[..., :3]
    high, low = rgb.max(-1), rgb.min(-1)
    saturated = (high - low > 0.3 * high) & (high > 0.15)
    r, g, b = np.moveaxis(rgb, -1, 0)
    orange = saturated & (r >= high) & (b < 0.5 * r) & (g < 0.85 * r)
    cyan = saturated & (b >= high) & (r < 0.7 * b) & (g > 0.4 * b)
    return orange, cyan


@pytest.fixture(scope="module")
def batch_out(tmp_path_factory):
    """One rendered batch: a .blend character (a skinned mesh), a bare BVH rig and an
    empty BVH that fails."""
    folder = tmp_path_factory.mktemp("render")
    character = character_blend(folder / "character.blend")
    bvh = folder / "walk.bvh"
    write_bvh(bvh, rows_to_absolute(walk_cycle(H36M, 4.0), H36M), H36M)
    empty = folder / "empty.bvh"
    empty.write_text("")
    out = folder / "out"
    code = batch.main(
        [str(character), str(bvh), str(empty), "--out", str(out), "--model", "constant-velocity",
         "--horizon", "0.4", "--size", f"{FRAME[0]}x{FRAME[1]}"]
    )
    assert code == 1  # the empty file failed, the others went on
    return out


def strip_panels(path: Path) -> list[np.ndarray]:
    """The strip's panels, cut out of the picture from the panel size."""
    strip = raster.load_png(path)
    band = strip.shape[0] - 2 * PANEL[1]
    assert band > 0 and strip.shape[1] == render.STRIP_COLUMNS * PANEL[0]
    panels = []
    for row in range(2):
        for column in range(render.STRIP_COLUMNS):
            top, left = band + row * PANEL[1], column * PANEL[0]
            panels.append(strip[top : top + PANEL[1], left : left + PANEL[0]])
    return panels


@pytest.mark.slow
@pytest.mark.parametrize("name", ["character", "walk"])
def test_strip_panels_show_both_figures_large_and_labelled(batch_out, name):
    panels = strip_panels(batch_out / name / "strip.png")
    assert len(panels) == render.STRIP_PANELS
    label_rows = slice(0, PANEL[1] // 5)
    for i, panel in enumerate(panels):
        orange, cyan = figure_masks(panel)
        assert orange.mean() > 0.005 and cyan.mean() > 0.005, f"panel {i}: a colour is missing"
        rows = np.flatnonzero((orange | cyan).any(1))
        assert rows[-1] - rows[0] + 1 >= PANEL[1] / 3, f"panel {i}: the figures are too small"
        corner = panel[label_rows, : PANEL[0] // 2, :3].mean(-1)
        dark = np.argwhere(corner < 0.3)  # the label's box over the lighter ground
        assert len(dark) > 0.2 * corner.size, f"panel {i}: no label box"
        (top, left), (bottom, right) = dark.min(0), dark.max(0) + 1
        assert (corner[top:bottom, left:right] > 0.7).mean() > 0.05, f"panel {i}: no text"
    corners = [panel[label_rows, : PANEL[0] // 2] for panel in panels]
    assert all(np.abs(a - b).max() > 0.2 for a, b in zip(corners, corners[1:], strict=False)), (
        "each panel's label names its own frame"
    )
    video = batch_out / name / "comparison.mp4"
    assert video.is_file() and video.stat().st_size > 1000


def test_the_character_is_its_own_mesh_and_the_truth_a_copy_on_the_ghost(batch_out):
    """The mesh shows, not bone shapes: the character's figures cover far more of each
    panel than the bare rig's bone shapes; the last input's scene holds the render
    set-up of the BVH rig, so the .blend's is checked on a fresh stage."""
    character = np.mean([np.mean(figure_masks(p)[0]) for p in strip_panels(
        batch_out / "character" / "strip.png")])
    bare = np.mean([np.mean(figure_masks(p)[0]) for p in strip_panels(
        batch_out / "walk" / "strip.png")])
    assert character > 1.5 * bare
    bpy.ops.wm.open_mainfile(filepath=str(batch_out / "character" / "result.blend"))
    obj = bpy.data.objects["Walker"]
    shadow = ghost.ghost_of(obj)
    assert shadow is not None
    render.stage_comparison(bpy.context.scene, obj, shadow, [60, 61], 60, size=FRAME)
    truth = bpy.data.objects["Walker_body_truth"]
    assert truth.data == bpy.data.objects["Walker_body"].data
    assert [m.object for m in truth.modifiers if m.type == "ARMATURE"] == [shadow]
    assert not [o for o in bpy.data.objects if o.name.endswith(("_bones", "_joints"))]


class _Page(HTMLParser):
    def __init__(self):
        super().__init__()
        self.images, self.links, self.headings, self._in_heading = [], [], [], False

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "img":
            self.images.append(attrs["src"])
        elif tag == "a":
            self.links.append(attrs["href"])
        self._in_heading = tag == "h2"

    def handle_data(self, data):
        if self._in_heading:
            self.headings.append(data)
            self._in_heading = False


def test_report_lists_every_input_and_links_what_exists(batch_out):
    page = _Page()
    page.feed((batch_out / "report.html").read_text())
    assert page.headings[0] == "empty.bvh: failed"  # failures first
    assert sorted(page.headings[1:]) == ["character.blend", "walk.bvh"]
    assert "the file is empty" in (batch_out / "report.html").read_text()
    assert {"character/strip.png", "walk/strip.png", "walk/errors.png"} <= set(page.images)
    for reference in page.images + page.links:
        assert "//" not in reference and (batch_out / reference).is_file(), reference
    assert "character/result.blend" in page.links and "walk/comparison.mp4" in page.links


def test_error_plot_breaks_at_missing_values_and_marks_them():
    horizon = np.arange(1, 11) * 40.0
    model = np.linspace(5, 60, 10)
    model[4:6] = np.nan
    series = [("dgcn-h36m", model), ("zero-velocity", np.linspace(4, 80, 10))]
    svg = plot.error_svg(horizon, series)
    assert "nan" not in svg.lower() and svg.count("<polyline") == 3  # the model in two runs
    image = plot.error_png(horizon, series)
    layout = plot.layout(horizon, series)
    assert len(layout.missing) == 2 and layout.x_ticks[-1] == 400 and layout.y_ticks[-1] >= 80
    left, top, right, bottom = (int(v) for v in layout.box)
    inside = image[top:bottom, left:right, :3]
    orange = (inside[..., 0] > 0.8) & (inside[..., 2] < 0.3)
    # No orange between the runs' ends (160 ms and 280 ms), orange on both sides.
    gap = slice(int(layout.x(170)) - left, int(layout.x(270)) - left)
    assert not orange[:, gap].any() and orange[:, : gap.start].any() and orange[:, gap.stop :].any()


def _polyline_at_once(image, points, color, width):
    """The polyline measured against every segment at once (memory grows with the
    points times the pixels): the reference for the chunked drawing."""
    points = np.asarray(points, dtype=np.float64)
    reach = width / 2 + 1
    low = np.floor(points.min(0) - reach).astype(int)
    high = np.ceil(points.max(0) + reach).astype(int)
    xs, ys = np.meshgrid(np.arange(low[0], high[0]) + 0.5, np.arange(low[1], high[1]) + 0.5)
    pixel = np.stack([xs, ys], axis=-1)[:, :, None]
    a, along = points[:-1], points[1:] - points[:-1]
    t = np.clip(((pixel - a) * along).sum(-1) / np.maximum((along**2).sum(-1), 1e-12), 0, 1)
    distance = np.linalg.norm(pixel - (a + t[..., None] * along), axis=-1).min(-1)
    raster.blend(image, np.clip(width / 2 + 0.5 - distance, 0, 1), int(low[0]), int(low[1]), color)


def test_a_long_polyline_is_drawn_in_chunks_as_at_once_in_bounded_memory():
    import tracemalloc

    rng = np.random.default_rng(3)
    points = np.stack([np.linspace(5, 300, 60), 20 + np.cumsum(rng.normal(0, 6, 60))], -1)
    got, want = np.ones((2, 200, 320, 4), np.float32)
    raster.draw_lines(got, points, (0.9, 0.4, 0.0), 2.2)
    _polyline_at_once(want, points, (0.9, 0.4, 0.0), 2.2)
    assert np.array_equal(got, want) and (got[..., 2] < 0.5).any()
    # A 60 s horizon at 25 rows a second across the plot: the pixels, not the points, bound it.
    long = np.stack([np.linspace(70, 700, 1500), 200 + 150 * np.sin(np.arange(1500))], -1)
    image = np.ones((420, 720, 4), np.float32)
    tracemalloc.start()
    raster.draw_lines(image, long, (0.9, 0.4, 0.0), 2.2)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 60 * 2**20, f"{peak / 2**20:.0f} MB"


def test_dots_paint_as_blending_each_in_turn_would():
    rng = np.random.default_rng(4)
    points = np.concatenate([rng.uniform(-5, 85, (300, 2)), [[40.3, 30.7]] * 3])  # overlaps
    got, want = np.full((2, 60, 80, 4), 0.5, np.float32)
    for color in [(0.9, 0.4, 0.0), (0.1, 0.2, 0.8, 0.6)]:
        raster.draw_dots(got, points, color, 5.0)
        for point in points:
            raster.draw_lines(want, [point, point], color, 5.0)
    assert np.abs(got - want).max() < 1e-5 and np.abs(got - 0.5).max() > 0.3


def test_text_is_drawn_where_asked_and_reads_wider_for_longer_strings():
    image = np.zeros((40, 200, 4), dtype=np.float32)
    width = raster.draw_text(image, "frame 112", 10, 5, 20, (1, 1, 1))
    assert raster.text_width("frame 112 and more", 20) > width > 40
    ink = np.argwhere(image[..., 0] > 0.5)
    assert ink[:, 0].min() >= 5 and ink[:, 0].max() < 25 and ink[:, 1].min() >= 10
    assert 0.05 < (image[5:25, 10 : 10 + width, 0] > 0.5).mean() < 0.6


def test_errors_json_is_strict_json(batch_out):
    text = (batch_out / "walk" / "errors.json").read_text()
    errors = json.loads(text, parse_constant=lambda name: pytest.fail(f"{name} in errors.json"))
    assert len(errors["model_error_mm"]) == len(errors["horizon_ms"]) == 10
    assert set(errors["baselines"]) == {"zero-velocity"}
