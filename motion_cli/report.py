"""``report.html``: one self-contained page over a batch's inputs.

No scripts, fonts or styles from anywhere else; pictures and files are linked by
paths relative to the page (it sits in the batch's output folder). Inputs that
failed come first with their reasons; then the others, the ones where the model
lost most to zero-velocity first, down to where it won most; inputs without a
truth to measure against come last.
"""

from __future__ import annotations

from html import escape
from pathlib import Path

STYLE = """
body { font-family: sans-serif; margin: 24px; color: #1a1a1a; background: #fafafa; }
section { background: white; border: 1px solid #ddd; border-radius: 6px; padding: 12px 16px;
          margin: 16px 0; }
h2 { font-size: 18px; margin: 4px 0 8px; }
img.strip { max-width: 100%; display: block; margin: 8px 0; }
img.plot { max-width: 560px; width: 100%; }
table { border-collapse: collapse; margin: 6px 0; }
td, th { border: 1px solid #ddd; padding: 3px 8px; text-align: right; }
th:first-child, td:first-child { text-align: left; }
.failed { border-color: #d33; }
.better { color: #17803d; } .worse { color: #c0262d; }
.warning { color: #9a5b00; }
"""


def _gain(row: dict) -> float | None:
    """How much worse than zero-velocity the model was (mm): negative where it won."""
    model, baseline = row.get("mean_error_mm"), row.get("baseline_mean_error_mm", {})
    zero = baseline.get("zero-velocity")
    return None if model is None or zero is None else model - zero


def _order(rows: list[dict]) -> list[dict]:
    failed = [r for r in rows if r["status"] != "ok"]
    measured = sorted((r for r in rows if r["status"] == "ok" and _gain(r) is not None),
                      key=lambda r: -_gain(r))
    unmeasured = [r for r in rows if r["status"] == "ok" and _gain(r) is None]
    return failed + measured + unmeasured


def _link(folder: str, name: str, text: str, out: Path) -> str:
    path = f"{folder}/{name}"
    return f'<a href="{escape(path)}">{text}</a>' if (out / path).is_file() else ""


# The world-space measures shown (motion_core.world_measures), as (label, the key's stem,
# the columns it has, the unit's scale and format): rig heights are shown in % of them.
_WORLD_ROWS = (
    ("hips' ground travel in 1 s (% of rig height)", "travel_1s",
     ("model", "truth", "velocity"), 100.0, "{:.0f}"),
    ("travel error at 0.4 s (over the truth's travel)", "travel_error_400ms",
     ("model", "still", "velocity"), 1.0, "{:.2f}"),
    ("travel error at 1 s (over the truth's travel)", "travel_error_1s",
     ("model", "still", "velocity"), 1.0, "{:.2f}"),
    ("frames moving against the truth's heading (%)", "against_heading",
     ("model", "truth", "velocity"), 100.0, "{:.0f}"),
    ("hips' height error (% of rig height)", "height_error",
     ("model", "still", "velocity"), 100.0, "{:.1f}"),
    ("planted foot's speed (% of rig height a second)", "skate", ("model", "truth"), 100.0,
     "{:.1f}"),
    ("deepest foot below the floor (% of rig height)", "penetration", ("model",), 100.0,
     "{:.1f}"),
)
_WORLD_COLUMNS = {"model": "result", "truth": "truth", "still": "holding still",
                  "velocity": "hips' velocity continued"}


def _world_table(world: dict | None) -> str:
    """The world-space measures of one input as a table ("" where there are none)."""
    if not world:
        return ""
    columns = list(_WORLD_COLUMNS)
    head = "".join(f"<th>{escape(_WORLD_COLUMNS[c])}</th>" for c in columns)
    body = []
    for label, stem, present, scale, form in _WORLD_ROWS:
        cells = []
        for column in columns:
            value = world.get(f"{column}_{stem}") if column in present else None
            shown = "-" if value is None else form.format(scale * value)
            cells.append(f"<td>{shown}</td>")
        body.append(f"<tr><td>{escape(label)}</td>{''.join(cells)}</tr>")
    return (f"<table><tr><th>in world space (Blender's evaluated pose)</th>{head}</tr>"
            f"{''.join(body)}</table>")


def _section(row: dict, out: Path) -> str:
    title = escape(Path(row["input"]).name)
    if row["status"] != "ok":
        return (f'<section class="failed"><h2>{title}: failed</h2>'
                f"<p>{escape(row['error'])}</p><p>{escape(row['input'])}</p></section>")
    folder = row["folder"]
    gain = _gain(row)
    verdict = ""
    if gain is not None:
        kind = "better" if gain < 0 else "worse"
        verdict = (f'<p class="{kind}">{abs(gain):.1f} mm {"better" if gain < 0 else "worse"} '
                   "than zero-velocity on average</p>")
    means = [(row["model"], row["mean_error_mm"]), *row.get("baseline_mean_error_mm", {}).items()]
    table = "".join(
        f"<tr><td>{escape(name)}</td><td>{'-' if value is None else f'{value:.1f}'}</td></tr>"
        for name, value in means
    )
    pictures = []
    if (out / folder / "strip.png").is_file():
        pictures.append(f'<img class="strip" src="{escape(folder)}/strip.png" alt="comparison">')
    if (out / folder / "errors.png").is_file():
        pictures.append(f'<img class="plot" src="{escape(folder)}/errors.png" alt="error plot">')
    warnings = "".join(f'<li class="warning">{escape(w)}</li>' for w in row.get("warnings", []))
    links = " · ".join(
        link
        for link in (
            _link(folder, "result.blend", "result.blend", out),
            _link(folder, "comparison.mp4", "video", out),
            _link(folder, "errors.json", "errors.json", out),
        )
        if link
    )
    return (
        f"<section><h2>{title}</h2>"
        f"<p>{escape(row['input'])}: cut at frame {row['cut_frame']}, {row['seconds']} s</p>"
        f"{verdict}{''.join(pictures)}"
        f"<table><tr><th>model</th><th>mean error (mm)</th></tr>{table}</table>"
        f"{_world_table(row.get('world'))}"
        + (f"<ul>{warnings}</ul>" if warnings else "")
        + f"<p>{links}</p></section>"
    )


def report_html(rows: list[dict], out: Path) -> str:
    """The page for a batch's summary rows (``out``: the folder the page goes in)."""
    failed = sum(r["status"] != "ok" for r in rows)
    body = "".join(_section(row, out) for row in _order(rows))
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f"<title>Motion continuation batch</title><style>{STYLE}</style></head><body>"
        f"<h1>Motion continuation batch</h1><p>{len(rows)} inputs, {failed} failed. "
        "Failures first, then by the model's mean error minus zero-velocity's, "
        'largest first; <a href="summary.md">summary.md</a>.</p>'
        f"{body}</body></html>\n"
    )
