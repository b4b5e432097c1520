"""Drawing into RGBA pixel arrays: text in Blender's built-in font, boxes, lines, PNG files.

Images are float arrays (H, W, 4) with the top row first and values as a PNG
stores them (sRGB, 0..1). Text is Blender's own font (``Bfont``, bundled with
every build: no font files, no network): a text curve is turned into triangles
and those are filled scanline by scanline with 4 x 4 samples a pixel, so labels
are anti-aliased at any size without a GPU drawing context.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import bpy
import numpy as np

SUPERSAMPLE = 4
# The font's line box in font units: the baseline at 0, descenders to -0.25,
# capitals and ascenders to about 0.73.
_FONT_TOP, _FONT_BOTTOM = 0.80, -0.26


def _text_triangles(text: str) -> np.ndarray:
    """A line of text -> its glyphs' triangles (T, 3, 2) in font units, baseline at y = 0."""
    curve = bpy.data.curves.new("raster text", "FONT")
    curve.body = text
    holder = bpy.data.objects.new("raster text", curve)
    mesh = bpy.data.meshes.new_from_object(holder)
    try:
        mesh.calc_loop_triangles()
        corners = np.empty(3 * len(mesh.loop_triangles), dtype=np.int64)
        mesh.loop_triangles.foreach_get("vertices", corners)
        points = np.empty(3 * len(mesh.vertices))
        mesh.vertices.foreach_get("co", points)
    finally:
        bpy.data.meshes.remove(mesh)
        bpy.data.objects.remove(holder)
        bpy.data.curves.remove(curve)
    return points.reshape(-1, 3)[corners, :2].reshape(-1, 3, 2)


def fill_triangles(triangles: np.ndarray, height: int, width: int) -> np.ndarray:
    """Coverage (height, width) in 0..1 of triangles (T, 3, 2) given in pixels (x right,
    y down): each row of samples crosses each triangle in one interval; the intervals
    are summed into a difference array and integrated along the row."""
    ss = SUPERSAMPLE
    rows = (np.arange(height * ss) + 0.5) / ss  # (R,) sample rows, pixels
    start, end = triangles, np.roll(triangles, -1, axis=1)  # (T, 3, 2) the edges
    y0, y1 = start[None, :, :, 1], end[None, :, :, 1]
    y = rows[:, None, None]
    crosses = (y0 <= y) != (y1 <= y)  # (R, T, 3): half-open, so 0 or 2 edges a row
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (y - y0) / (y1 - y0)
    x = np.where(crosses, start[None, :, :, 0] + t * (end[None, :, :, 0] - start[None, :, :, 0]),
                 np.nan)
    inside = crosses.sum(-1) == 2
    row, triangle = np.nonzero(inside)
    left = np.nanmin(x[row, triangle], -1) * ss
    right = np.nanmax(x[row, triangle], -1) * ss
    columns = width * ss
    first = np.clip(np.ceil(left - 0.5), 0, columns).astype(int)
    last = np.clip(np.ceil(right - 0.5), 0, columns).astype(int)
    steps = np.zeros((height * ss, columns + 1))
    np.add.at(steps, (row, first), 1.0)
    np.add.at(steps, (row, last), -1.0)
    samples = np.cumsum(steps[:, :-1], axis=1) > 0.5
    return samples.reshape(height, ss, width, ss).mean(axis=(1, 3))


@lru_cache(maxsize=512)
def text_coverage(text: str, height: int) -> np.ndarray:
    """One line of text whose line box is ``height`` pixels -> coverage (height, width)."""
    triangles = _text_triangles(text)
    scale = height / (_FONT_TOP - _FONT_BOTTOM)
    if not len(triangles):
        return np.zeros((height, max(1, int(round(0.3 * scale * len(text))))))
    pixels = np.stack(
        [triangles[..., 0] * scale, (_FONT_TOP - triangles[..., 1]) * scale], axis=-1
    )
    width = int(np.ceil(pixels[..., 0].max() + 0.1 * scale))
    coverage = fill_triangles(pixels, height, width)
    coverage.flags.writeable = False  # shared by the cache
    return coverage


def text_width(text: str, height: int) -> int:
    return text_coverage(text, height).shape[1]


def blend(image: np.ndarray, coverage: np.ndarray, x: int, y: int, color) -> None:
    """Paint ``color`` (RGB or RGBA, sRGB) over ``image`` at (x, y) (top-left) with
    ``coverage`` (h, w) as its opacity; whatever falls outside the image is dropped."""
    height, width = image.shape[:2]
    h, w = coverage.shape
    x0, y0, x1, y1 = max(x, 0), max(y, 0), min(x + w, width), min(y + h, height)
    if x0 >= x1 or y0 >= y1:
        return
    color = np.asarray(color, dtype=np.float32)
    alpha = coverage[y0 - y : y1 - y, x0 - x : x1 - x, None] * (color[3] if len(color) > 3 else 1)
    region = image[y0:y1, x0:x1]
    region[..., :3] = region[..., :3] * (1 - alpha) + color[:3] * alpha
    region[..., 3:] = np.maximum(region[..., 3:], alpha)


def draw_text(image: np.ndarray, text: str, x: int, y: int, height: int, color) -> int:
    """Write ``text`` with its line box's top-left at (x, y); -> its width in pixels."""
    coverage = text_coverage(text, height)
    blend(image, coverage, x, y, color)
    return coverage.shape[1]


def fill_box(image: np.ndarray, x: int, y: int, width: int, height: int, color) -> None:
    blend(image, np.ones((max(height, 0), max(width, 0))), x, y, color)


# A polyline is measured against its segments in chunks whose bounding box times
# their count stays under this many pixels (at least one segment a chunk), so its
# memory is bounded however many points it has; dots go this many at a time.
PIXELS_PER_CHUNK = 1 << 16
DOTS_PER_CHUNK = 512


def _segment_chunks(points: np.ndarray, reach: float) -> list[tuple[int, int]]:
    """Consecutive runs [first, last) of the segments of ``points`` (N, 2), each run's
    bounding box (``reach`` around its segments) times its length under
    PIXELS_PER_CHUNK, or one segment."""
    low = (np.minimum(points[:-1], points[1:]) - reach).tolist()
    high = (np.maximum(points[:-1], points[1:]) + reach).tolist()
    chunks, first = [], 0
    (x0, y0), (x1, y1) = low[0], high[0]
    for segment in range(1, len(low)):
        nx0, ny0 = min(x0, low[segment][0]), min(y0, low[segment][1])
        nx1, ny1 = max(x1, high[segment][0]), max(y1, high[segment][1])
        if (nx1 - nx0) * (ny1 - ny0) * (segment + 1 - first) > PIXELS_PER_CHUNK:
            chunks.append((first, segment))
            first = segment
            (nx0, ny0), (nx1, ny1) = low[segment], high[segment]
        x0, y0, x1, y1 = nx0, ny0, nx1, ny1
    return chunks + [(first, len(low))]


def draw_lines(image: np.ndarray, points: np.ndarray, color, width: float) -> None:
    """An anti-aliased polyline through ``points`` (N, 2) in pixels (x right, y down).

    A pixel's opacity comes from its distance to the nearest segment, so the
    polyline is blended once, joints included: each chunk of segments keeps, over
    its own bounding box, the larger opacity."""
    points = np.asarray(points, dtype=np.float64)
    if len(points) < 2:
        return
    reach = width / 2 + 1
    low = np.floor(points.min(0) - reach).astype(int)
    high = np.ceil(points.max(0) + reach).astype(int)
    coverage = np.zeros((high[1] - low[1], high[0] - low[0]))
    for first, last in _segment_chunks(points, reach):
        chunk = points[first : last + 1]
        x0, y0 = np.floor(chunk.min(0) - reach).astype(int)
        x1, y1 = np.ceil(chunk.max(0) + reach).astype(int)
        xs, ys = np.meshgrid(np.arange(x0, x1) + 0.5, np.arange(y0, y1) + 0.5)
        pixel = np.stack([xs, ys], axis=-1)[:, :, None]  # (h, w, 1, 2)
        a, b = chunk[:-1], chunk[1:]  # (S, 2) the segments
        along = b - a
        t = np.clip(((pixel - a) * along).sum(-1) / np.maximum((along**2).sum(-1), 1e-12), 0, 1)
        distance = np.linalg.norm(pixel - (a + t[..., None] * along), axis=-1).min(-1)
        block = coverage[y0 - low[1] : y1 - low[1], x0 - low[0] : x1 - low[0]]
        np.maximum(block, np.clip(width / 2 + 0.5 - distance, 0, 1), out=block)
    blend(image, coverage, int(low[0]), int(low[1]), color)


def draw_dots(image: np.ndarray, points: np.ndarray, color, width: float) -> None:
    """Anti-aliased discs ``width`` across at ``points`` (N, 2), as blending each in turn
    (a one-point :func:`draw_lines`) would paint them, within float rounding: what a
    pixel keeps of its colour is the product of what each disc leaves of it."""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if not len(points):
        return
    color = np.asarray(color, dtype=np.float32)
    opacity = color[3] if len(color) > 3 else 1.0
    reach = width / 2 + 1
    corners = np.floor(points - reach).astype(int)  # (N, 2) each disc's window, top left
    size = int(np.ceil(2 * reach)) + 1
    low, high = corners.min(0), corners.max(0) + size
    kept = np.ones((high[1] - low[1], high[0] - low[0]))
    alpha = np.zeros_like(kept)
    steps = np.arange(size)
    for first in range(0, len(points), DOTS_PER_CHUNK):
        chunk = slice(first, first + DOTS_PER_CHUNK)
        centre, corner = points[chunk], corners[chunk]
        dx = corner[:, None, 0] + steps + 0.5 - centre[:, None, 0]  # (n, size)
        dy = corner[:, None, 1] + steps + 0.5 - centre[:, None, 1]
        distance = np.sqrt(dy[:, :, None] ** 2 + dx[:, None, :] ** 2)  # (n, size, size)
        cover = np.clip(width / 2 + 0.5 - distance, 0, 1) * opacity
        rows = (corner[:, 1, None] - low[1] + steps)[:, :, None]
        columns = (corner[:, 0, None] - low[0] + steps)[:, None, :]
        np.multiply.at(kept, (rows, columns), 1 - cover)
        np.maximum.at(alpha, (rows, columns), cover)
    height, width_px = image.shape[:2]
    x0, y0 = max(low[0], 0), max(low[1], 0)
    x1, y1 = min(high[0], width_px), min(high[1], height)
    if x0 >= x1 or y0 >= y1:
        return
    inside = (slice(y0 - low[1], y1 - low[1]), slice(x0 - low[0], x1 - low[0]))
    region = image[y0:y1, x0:x1]
    region[..., :3] = color[:3] + (region[..., :3] - color[:3]) * kept[inside][..., None]
    region[..., 3] = np.maximum(region[..., 3], alpha[inside])


def downsample(image: np.ndarray, factor: int) -> np.ndarray:
    """(H, W, C) -> (H // factor, W // factor, C), each pixel the mean of its block."""
    height, width = (s // factor * factor for s in image.shape[:2])
    blocks = image[:height, :width].reshape(height // factor, factor, width // factor, factor, -1)
    return blocks.mean(axis=(1, 3))


def load_png(path: Path) -> np.ndarray:
    """A PNG file -> its RGBA pixels (H, W, 4), top row first."""
    image = bpy.data.images.load(str(path))
    try:
        width, height = image.size
        pixels = np.empty(width * height * 4, dtype=np.float32)
        image.pixels.foreach_get(pixels)
    finally:
        bpy.data.images.remove(image)
    return pixels.reshape(height, width, 4)[::-1]


def save_png(pixels: np.ndarray, path: Path) -> Path:
    """RGBA pixels (H, W, 4), top row first -> an opaque (RGB) PNG file."""
    height, width = pixels.shape[:2]
    image = bpy.data.images.new(path.stem, width, height, alpha=False)
    try:
        image.pixels.foreach_set(np.ascontiguousarray(pixels[::-1], dtype=np.float32).ravel())
        image.filepath_raw = str(path)
        image.file_format = "PNG"
        image.save()
    finally:
        bpy.data.images.remove(image)
    return path
