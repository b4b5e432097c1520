"""The error plot: error against time after the cut for the model and the baselines.

One layout (:func:`layout`) drawn twice: as SVG text and as PNG pixels
(:mod:`motion_cli.raster`). Values that are not finite (no truth to compare with
there) break the line and are marked with a grey cross on the time axis.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from motion_cli import raster

# The model first, then the baselines in turn; the first is the prediction's orange.
COLORS = ((0.94, 0.42, 0.0), (0.3, 0.3, 0.3), (0.16, 0.44, 0.86), (0.55, 0.25, 0.85),
          (0.1, 0.6, 0.33))
MISSING = (0.6, 0.6, 0.6)
X_LABEL, Y_LABEL = "time after the cut (ms)", "mean joint position error (mm)"


@dataclass
class Layout:
    """Where everything goes, in pixels of a ``size`` picture (x right, y down)."""

    size: tuple[int, int]
    box: tuple[float, float, float, float]  # left, top, right, bottom of the axes
    x_ticks: np.ndarray  # ms
    y_ticks: np.ndarray  # mm
    x_range: float
    y_range: float
    lines: list[tuple[str, tuple, list[np.ndarray]]]  # (label, colour, runs (n, 2) px)
    missing: np.ndarray  # x px of the frames without a finite value in some series

    def x(self, ms):
        left, _, right, _ = self.box
        return left + (right - left) * np.asarray(ms, dtype=float) / self.x_range

    def y(self, mm):
        _, top, _, bottom = self.box
        return bottom - (bottom - top) * np.asarray(mm, dtype=float) / self.y_range


def round_step(span: float, count: int = 5) -> float:
    """A round tick step (1, 2 or 5 times a power of ten) giving about ``count`` ticks."""
    raw = max(span, 1e-9) / count
    power = 10.0 ** np.floor(np.log10(raw))
    return float(next(s * power for s in (1, 2, 5, 10) if s * power >= raw))


def _runs(finite: np.ndarray) -> list[slice]:
    """The runs of True in a (T,) mask, as slices."""
    edges = np.diff(np.concatenate([[0], finite.astype(int), [0]]))
    return [slice(a, b) for a, b in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1),
                                        strict=True)]


def layout(horizon_ms, series, size=(720, 420), margins=(70, 20, 20, 50)) -> Layout:
    """``series``: [(label, (T,) values in mm, NaN where missing)] -> the layout.
    ``margins``: left, top, right, bottom in pixels."""
    horizon_ms = np.asarray(horizon_ms, dtype=float)
    values = np.array([np.asarray(v, dtype=float) for _, v in series])  # (S, T)
    finite = np.isfinite(values)
    top = float(np.max(values[finite])) if finite.any() else 1.0
    y_step = round_step(top)
    y_range = max(y_step * np.ceil(top * 1.05 / y_step), y_step)
    x_step = round_step(horizon_ms[-1])
    x_range = x_step * np.ceil(horizon_ms[-1] / x_step)
    box = (margins[0], margins[1], size[0] - margins[2], size[1] - margins[3])
    out = Layout(size, box, np.arange(0, x_range + x_step / 2, x_step),
                 np.arange(0, y_range + y_step / 2, y_step), x_range, y_range, [],
                 np.array([]))
    for i, (label, _) in enumerate(series):
        points = np.stack([out.x(horizon_ms), out.y(np.nan_to_num(values[i]))], -1)
        runs = [points[run] for run in _runs(finite[i])]
        out.lines.append((label, COLORS[i % len(COLORS)], runs))
    out.missing = out.x(horizon_ms[~finite.all(0)])
    return out


def _hex(color) -> str:
    return "#" + "".join(f"{int(round(255 * c)):02x}" for c in color)


def error_svg(horizon_ms, series, size=(560, 340)) -> str:
    """The plot as an SVG document."""
    plot = layout(horizon_ms, series, size, margins=(58, 14, 16, 42))
    left, top, right, bottom = plot.box
    width, height = size
    parts = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" '
        'font-family="sans-serif" font-size="12">',
        f'<rect width="{width}" height="{height}" fill="white"/>',
    ]
    for ms in plot.x_ticks:
        x = plot.x(ms)
        parts.append(f'<line x1="{x:.1f}" y1="{top}" x2="{x:.1f}" y2="{bottom}" stroke="#e4e4e4"/>')
        parts.append(f'<text x="{x:.1f}" y="{bottom + 15}" text-anchor="middle">{ms:.0f}</text>')
    for mm in plot.y_ticks:
        y = plot.y(mm)
        parts.append(f'<line x1="{left}" y1="{y:.1f}" x2="{right}" y2="{y:.1f}" stroke="#e4e4e4"/>')
        parts.append(f'<text x="{left - 5}" y="{y + 4:.1f}" text-anchor="end">{mm:g}</text>')
    parts += [
        f'<rect x="{left}" y="{top}" width="{right - left}" height="{bottom - top}" '
        'fill="none" stroke="black"/>',
        f'<text x="{(left + right) / 2}" y="{height - 8}" text-anchor="middle">{X_LABEL}</text>',
        f'<text x="14" y="{(top + bottom) / 2}" transform="rotate(-90 14 {(top + bottom) / 2})" '
        f'text-anchor="middle">{Y_LABEL}</text>',
    ]
    for _, color, runs in plot.lines:
        for run in runs:
            points = " ".join(f"{x:.1f},{y:.1f}" for x, y in run)
            parts.append(
                f'<polyline points="{points}" fill="none" stroke="{_hex(color)}" stroke-width="2"/>'
            )
            parts += [f'<circle cx="{x:.1f}" cy="{y:.1f}" r="2.5" fill="{_hex(color)}"/>'
                      for x, y in run]
    for x in plot.missing:
        parts.append(f'<path d="M{x - 4:.1f},{bottom - 8} l8,8 m0,-8 l-8,8" '
                     f'stroke="{_hex(MISSING)}" stroke-width="1.5"/>')
    for i, (label, color) in enumerate(_legend(plot)):
        y = top + 16 + 16 * i
        parts.append(f'<rect x="{left + 10}" y="{y - 9}" width="14" height="4" '
                     f'fill="{_hex(color)}"/>')
        parts.append(f'<text x="{left + 30}" y="{y}">{_escape(label)}</text>')
    parts.append("</svg>")
    return "\n".join(parts) + "\n"


def _legend(plot: Layout) -> list[tuple[str, tuple]]:
    entries = [(label, color) for label, color, _ in plot.lines]
    return entries + ([("not measured (no finite truth)", MISSING)] if len(plot.missing) else [])


def _escape(text: str) -> str:
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def error_png(horizon_ms, series, size=(720, 420)) -> np.ndarray:
    """The plot as RGBA pixels (H, W, 4), top row first."""
    plot = layout(horizon_ms, series, size)
    left, top, right, bottom = plot.box
    width, height = size
    text = max(11, height // 28)
    image = np.ones((height, width, 4), dtype=np.float32)
    black, grid = (0.1, 0.1, 0.1), (0.89, 0.89, 0.89)
    for ms in plot.x_ticks:
        x = float(plot.x(ms))
        raster.draw_lines(image, [[x, top], [x, bottom]], grid, 1.0)
        label = f"{ms:.0f}"
        raster.draw_text(image, label, int(x - raster.text_width(label, text) / 2),
                         int(bottom + 4), text, black)
    for mm in plot.y_ticks:
        y = float(plot.y(mm))
        raster.draw_lines(image, [[left, y], [right, y]], grid, 1.0)
        label = f"{mm:g}"
        raster.draw_text(image, label, int(left - 6 - raster.text_width(label, text)),
                         int(y - text / 2), text, black)
    corners = [[left, top], [right, top], [right, bottom], [left, bottom], [left, top]]
    raster.draw_lines(image, corners, black, 1.2)
    raster.draw_text(image, X_LABEL, int((left + right - raster.text_width(X_LABEL, text)) / 2),
                     int(height - 1.4 * text), text, black)
    turned = np.rot90(raster.text_coverage(Y_LABEL, text))
    raster.blend(image, turned, 4, int((top + bottom - turned.shape[0]) / 2), black)
    for _, color, runs in plot.lines:
        for run in runs:
            raster.draw_lines(image, run, color, 2.2)
            raster.draw_dots(image, run, color, 5.0)
    for x in plot.missing:
        raster.draw_lines(image, [[x - 4, bottom - 9], [x + 4, bottom - 1]], MISSING, 1.5)
        raster.draw_lines(image, [[x - 4, bottom - 1], [x + 4, bottom - 9]], MISSING, 1.5)
    for i, (label, color) in enumerate(_legend(plot)):
        y = int(top + 8 + 1.3 * text * i)
        raster.fill_box(image, int(left + 10), y + text // 2 - 2, text, 4, color)
        raster.draw_text(image, label, int(left + 16 + text), y, text, black)
    return image
