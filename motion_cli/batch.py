"""Headless batch predictions with rendered comparisons.

    python -m motion_cli.batch INPUT... --out DIR [--cut FRAME | --cut-fraction F]
        [--horizon SECONDS] [--model NAME] [--baseline NAME]... [--variations N]
        [--mapping auto|PRESET]
        [--engine workbench|eevee] [--size WxH] [--video-fps FPS] [--no-render]
        [--only I-J | --merge | --workers N | --scheduler ADDRESS]
    blender -b -P motion_cli/batch.py -- INPUT... --out DIR ...

Inputs: ``.blend`` files (the first armature with an action is continued),
``.bvh`` files (Blender's bundled importer, at the file's own frame rate) and
data-set takes (H3.6M / CMU ``.txt`` or ``.txt.gz``, keyed at the data set's
real rate onto a generated rig). BVH files and data-set takes are read only
around the cut: the history the continuation reads, the horizon and the video's
lead-in (a BVH through a trimmed copy, so a long take costs no more than a
short one); their frame numbers stay those of the whole take.

Each input gets a folder ``DIR/<name>/``, ``<name>`` being the file's name
without its suffix, made unique within the batch by the folders above it
(``a/walk.bvh``, ``b/walk.bvh`` -> ``a-walk``, ``b-walk``), then by its suffix,
then by a count. In it: ``result.blend`` (saved before rendering: the continued
action and the ghost), ``comparison.mp4`` and ``strip.png``
(:mod:`motion_cli.render`), ``errors.json`` (per instant after the cut the
model's and each baseline's error in canonical mm and scene units; ``null``
where there is no finite truth; under ``world`` the world-space measures of
:func:`motion_cli.world.world_measures_for_result`), ``errors.svg`` and ``errors.png``. Then
``DIR/summary.json``, ``DIR/summary.md`` and ``DIR/report.html`` over all
inputs, built from each input's ``record.json`` (:mod:`motion_cli.records`:
every file is written under a temporary name and renamed; a folder holds
``INCOMPLETE`` until its input finished well). A failing input is reported in
one line and the others go on. The exit status is 1 if any failed; 2 if
``--out`` cannot be written (checked first), holds an input, is another run's
(a lock) or fills up (the summary then lists what finished); 130 on Ctrl-C,
after writing the summary of what finished.

Other schedulers run the same unit of work, one input into its folder
(:func:`run_input`): ``--only I-J`` runs some inputs and writes their records
(a farm task, ``motion_cli/farm/motion-continuation.js`` for Flamenco),
``--merge`` builds the summary from the records, ``--workers N`` and
``--scheduler ADDRESS`` run the inputs on a Dask cluster
(:mod:`motion_cli.farm.dask_batch`).

Scripts embedded in .blend files never run: files open with auto-run off.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import re
import signal
import sys
import tempfile
import threading
import time
import traceback
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

if __package__ in (None, ""):  # run as a script: blender -b -P motion_cli/batch.py
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import bpy  # noqa: E402
import numpy as np  # noqa: E402

from blender_addon import ghost, mapping, session  # noqa: E402
from blender_addon.rig import scene_fps  # noqa: E402
from motion_cli import plot, raster, records, render, world  # noqa: E402
from motion_cli.records import OutputError, StoppedBatch  # noqa: E402
from motion_core.continuation import (  # noqa: E402
    MAX_VARIATIONS,
    ContinuationError,
    ContinuationSettings,
)
from motion_core.tuning import TUNING  # noqa: E402

DATASET_SUFFIXES = (".txt.gz", ".txt")
INPUT_SUFFIXES = (".blend", ".bvh", *DATASET_SUFFIXES)
ZERO_VELOCITY = "zero-velocity"
LEAD_IN_SECONDS = 0.5  # of the take before the cut in the video
MAX_VIDEO_FPS = 30.0  # faster takes are shown every n-th frame
MARGIN_FRAMES = 2  # read past the window's ends: instants between frames need both keys


class InputError(ValueError):
    """An input or option the batch cannot use; the message says why in one line."""


def _size(text: str) -> tuple[int, int]:
    match = re.fullmatch(r"(\d+)x(\d+)", text)
    if not match or any(int(v) < 32 or int(v) % 2 for v in match.groups()):
        raise argparse.ArgumentTypeError(f"{text!r}: give WIDTHxHEIGHT, even numbers of 32 or more")
    return int(match[1]), int(match[2])


def _numbers(text: str) -> slice:
    """``3`` or ``3-5`` (1-based, inclusive) -> the slice of the input list."""
    match = re.fullmatch(r"(\d+)(?:-(\d+))?", text)
    first, last = (int(match[1]), int(match[2] or match[1])) if match else (0, 0)
    if not 1 <= first <= last:
        raise argparse.ArgumentTypeError(f"{text!r}: give I or I-J, 1 <= I <= J")
    return slice(first - 1, last)


def _arguments(argv: list[str] | None) -> argparse.Namespace:
    if argv is None:
        argv = sys.argv[sys.argv.index("--") + 1 :] if "--" in sys.argv else sys.argv[1:]
    parser = argparse.ArgumentParser(
        prog="python -m motion_cli.batch", description=__doc__.split("\n")[0]
    )
    parser.add_argument(
        "inputs", nargs="+", type=Path, help=".blend, .bvh or data-set .txt[.gz] files"
    )
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    cut = parser.add_mutually_exclusive_group()
    cut.add_argument("--cut", type=int, help="scene frame of the cut (last observed frame)")
    cut.add_argument(
        "--cut-fraction", type=float, default=0.6, help="cut at this fraction of the take"
    )
    parser.add_argument("--horizon", type=float, default=1.0, help="seconds to predict (default 1)")
    parser.add_argument(
        "--model",
        default="dgcn",
        help="cha, dgcn, zero-velocity, constant-velocity or a weights file",
    )
    parser.add_argument(
        "--baseline",
        action="append",
        default=[],
        metavar="NAME",
        help="another model to measure and plot besides zero-velocity (repeatable)",
    )
    parser.add_argument(
        "--variations", type=int, default=1, metavar="N",
        help=f"make N different continuations with the model (1-{MAX_VARIATIONS}; the first "
        "is the default one and is the one measured; result.blend holds them all)",
    )
    parser.add_argument(
        "--mapping", default="auto", help="auto, or a preset: canonical, mixamo, rigify"
    )
    parser.add_argument("--engine", choices=render.ENGINES, default="workbench")
    parser.add_argument(
        "--size",
        type=_size,
        default=render.FRAME_SIZE,
        metavar="WxH",
        help=f"video frame size (default {render.FRAME_SIZE[0]}x{render.FRAME_SIZE[1]}); "
        "the strip's panels are half of it",
    )
    parser.add_argument(
        "--video-fps", type=float, default=MAX_VIDEO_FPS, metavar="FPS",
        help=f"the video's highest frame rate: faster takes show every n-th frame "
        f"(default {MAX_VIDEO_FPS:g})",
    )
    parser.add_argument("--no-render", action="store_true", help="skip the video and the strip")
    where = parser.add_mutually_exclusive_group()
    where.add_argument(
        "--only", type=_numbers, metavar="I[-J]",
        help="run only inputs I to J (1-based, in the order given) and write their records, "
        "no summary: one task of a farm job (the inputs' folder names depend on all inputs, "
        "so give them all)",
    )
    where.add_argument(
        "--merge", action="store_true",
        help="run nothing: build summary.json, summary.md and report.html from the records "
        "the inputs left in their folders",
    )
    where.add_argument(
        "--workers", type=int, metavar="N", help="run the inputs on a local Dask cluster of N "
        "worker processes, each its own Blender",
    )
    where.add_argument(
        "--scheduler", metavar="ADDRESS", help="run the inputs on the Dask cluster whose "
        "scheduler is at ADDRESS (tcp://host:8786); workers must see --out at the same path",
    )
    args = parser.parse_args(argv)
    if not (math.isfinite(args.horizon) and args.horizon > 0):
        parser.error(f"--horizon must be a number of seconds above 0, not {args.horizon}")
    if args.workers is not None and args.workers < 1:
        parser.error(f"--workers must be 1 or more, not {args.workers}")
    if args.only is not None and args.only.stop > len(args.inputs):
        parser.error(f"--only {args.only.start + 1}-{args.only.stop}: there are "
                     f"{len(args.inputs)} inputs")
    if not 1 <= args.variations <= MAX_VARIATIONS:
        parser.error(f"--variations must be 1 to {MAX_VARIATIONS}, not {args.variations}")
    if not args.video_fps > 0:
        parser.error(f"--video-fps must be a positive frame rate, not {args.video_fps}")
    if not 0.0 <= args.cut_fraction <= 1.0:
        parser.error(f"--cut-fraction must be 0 to 1 (a share of the take): {args.cut_fraction}")
    wanted = dict.fromkeys([ZERO_VELOCITY, *args.baseline])
    args.baselines = [name for name in wanted if name != args.model]
    return args


# ---- the output folder and the inputs' folders ---------------------------------
def check_output_folder(out: Path) -> None:
    """Make sure results can be written in ``out`` before any work is done."""
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out} is a file, not a folder: give a folder for the results")
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=out, prefix=".write_check_"):
            pass
    except OSError as error:
        raise InputError(
            f"cannot write in --out {out}: {error.strerror or error}; give a folder you can "
            "write to"
        ) from None


def check_inputs_kept(paths: list[Path], names: list[str], out: Path) -> None:
    """Refuse a run whose output folders hold one of its inputs (``X/result/result.blend
    --out X``): the batch writes over what is in them."""
    folders = {(out / name).resolve(): name for name in names}
    for path in paths:
        inside = next((f for f in folders if path.resolve().is_relative_to(f)), None)
        if inside is not None:
            raise InputError(
                f"the input {path} lies in {inside}, the folder this run writes the results of "
                f"{folders[inside]!r} into, and would be overwritten; give another --out"
            )


def _missing_place(path: Path) -> str:
    """Where a path that is not a file fails, as given (not normalised: ``gone/../a``
    must name ``gone``, not an ``a`` that exists)."""
    absolute = Path(os.getcwd(), path)
    for parent in reversed(absolute.parents):
        if not parent.is_dir():
            return f"no such folder {parent} (on the way to {absolute})"
    if absolute.is_dir():
        return f"{absolute} is a folder: give a file"
    return f"no such file (looked for {absolute})"


def input_stem(path: Path) -> str:
    """The file's name without its input suffix: ``walk.v1.bvh`` -> ``walk.v1``."""
    name = path.name
    for suffix in INPUT_SUFFIXES:
        if name.lower().endswith(suffix) and len(name) > len(suffix):
            return name[: -len(suffix)]
    return name


def _readable(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", name).strip(".") or "input"


def output_names(paths: list[Path]) -> list[str]:
    """One folder name per input, unique within the batch and the same for the same
    list: the stem; where stems clash across folders, as many of the folders above it
    as tell them apart; where they clash within a folder, the suffix; then a count
    (the same file given twice)."""
    stems = [_readable(input_stem(p)) for p in paths]
    folders = [tuple(map(_readable, p.resolve().parent.parts[1:])) for p in paths]
    names = list(stems)

    def clashing(across_folders: bool) -> list[int]:
        """Inputs whose name another has (ignoring case, for file systems that do)."""
        keys = [name.lower() for name in names]
        return [
            i
            for i in range(len(names))
            if any(
                j != i and keys[j] == keys[i] and (folders[j] != folders[i] or not across_folders)
                for j in range(len(names))
            )
        ]

    for depth in range(1, max(map(len, folders), default=0) + 1):
        for i in clashing(across_folders=True):
            names[i] = "-".join([*folders[i][-depth:], stems[i]])
    for i in clashing(across_folders=False):
        suffix = paths[i].name[len(input_stem(paths[i])) :].lstrip(".")
        names[i] = f"{names[i]}-{_readable(suffix.replace('.', '-'))}"
    seen = Counter()
    for i in clashing(across_folders=False):
        seen[names[i].lower()] += 1
        if seen[names[i].lower()] > 1:
            names[i] = f"{names[i]}-{seen[names[i].lower()]}"
    return names


# ---- loading -------------------------------------------------------------------
@dataclass(frozen=True)
class CutChoice:
    """Where to cut (a scene frame, else a fraction of the take) and what to read
    around it (seconds before and after)."""

    frame: int | None
    fraction: float
    before_seconds: float
    after_seconds: float

    def frame_in(self, first: float, last: float) -> int:
        if self.frame is not None:
            return int(self.frame)
        return int(round(first + self.fraction * (last - first)))

    def rows(self, cut: int, fps: float, count: int) -> slice:
        """The rows of a take of ``count`` rows (row 0 at frame 1) to read."""
        low = cut - 1 - int(np.ceil(self.before_seconds * fps)) - MARGIN_FRAMES
        high = cut - 1 + int(np.ceil(self.after_seconds * fps)) + MARGIN_FRAMES
        return slice(min(max(low, 0), count), min(max(high + 1, 0), count))


def _window(choice: CutChoice | None, fps: float, count: int) -> tuple[int | None, slice]:
    """-> (the cut, the rows to read) of a take of ``count`` rows; all rows without a choice."""
    if choice is None:
        return None, slice(0, count)
    cut = choice.frame_in(1, count)
    if not 1 <= cut <= count:
        raise InputError(f"the cut (frame {cut}) is outside the take (frames 1-{count})")
    return cut, choice.rows(cut, fps, count)


@dataclass
class BvhFile:
    header: list[str]  # the hierarchy up to and including MOTION
    frame_time_line: str
    rows: list[str]  # the motion rows, one per frame
    channels: int

    @property
    def fps(self) -> float:
        return 1.0 / float(self.frame_time_line.split()[2])


def read_bvh(path: Path) -> BvhFile:
    """Check a BVH file's layout (not its numbers) and split it into header and rows;
    raises :class:`InputError` saying what is wrong."""
    lines = path.read_text(errors="replace").splitlines()
    if not any(line.strip() for line in lines):
        raise InputError("the file is empty")
    if lines[0].strip().upper() != "HIERARCHY":
        raise InputError("not a BVH file: it does not start with HIERARCHY")
    motion = next((i for i, line in enumerate(lines) if line.strip().upper() == "MOTION"), None)
    if motion is None or len(lines) < motion + 3:
        raise InputError("truncated: the file ends before its MOTION header is complete")
    frames, frame_time = lines[motion + 1].split(), lines[motion + 2].split()
    if len(frames) != 2 or frames[0].lower() != "frames:" or not frames[1].isdigit():
        raise InputError(f"line {motion + 2} should read 'Frames: N', not {lines[motion + 1]!r}")
    try:
        if len(frame_time) != 3 or float(frame_time[2]) <= 0:
            raise ValueError
    except ValueError:
        raise InputError(
            f"line {motion + 3} should read 'Frame Time: SECONDS', not {lines[motion + 2]!r}"
        ) from None
    hierarchy = [line.split() for line in lines[:motion]]
    channels = sum(int(w[1]) for w in hierarchy if len(w) > 1 and w[0].upper() == "CHANNELS")
    rows = [line for line in lines[motion + 3 :] if line.strip()]
    complete = len(rows) - (bool(rows) and len(rows[-1].split()) != channels)
    declared = int(frames[1])
    if complete < declared:
        raise InputError(
            f"truncated: the header declares {declared} frames and the file holds {complete} "
            f"complete ones; export it again or set 'Frames:' to {complete}"
        )
    if declared == 0:
        raise InputError("the file holds no frames")
    return BvhFile(lines[: motion + 1], lines[motion + 2], rows[:declared], channels)


def _trimmed_bvh(take: BvhFile, rows: slice, path: Path) -> Path:
    """Write ``take`` with only ``rows`` to ``path``, checking those rows' numbers."""
    kept = take.rows[rows]
    wrong = InputError(f"frames {rows.start + 1}-{rows.stop} are not {take.channels} numbers each")
    try:
        values = np.array([row.split() for row in kept], dtype=float)
    except ValueError:
        raise wrong from None
    if values.shape[1:] != (take.channels,):
        raise wrong
    lines = [*take.header, f"Frames: {len(kept)}", take.frame_time_line, *kept]
    try:
        path.write_text("\n".join(lines) + "\n")
    except OSError as error:  # the temporary folder is full: so it is for every input
        raise OutputError(error.errno, f"cannot write {path}: {error.strerror}") from error
    return path


def _operator_reason(error: RuntimeError) -> str:
    """An operator's error (a Python traceback for add-on operators) -> its last line."""
    lines = [line.strip() for line in str(error).splitlines() if line.strip()]
    return re.sub(r"^Error:\s*", "", lines[-1]) if lines else type(error).__name__


def _import_bvh(path: Path, choice: CutChoice | None) -> int | None:
    """Import the rows of a BVH file around the cut through a trimmed copy (keyed at the
    frames the whole file's import would give them); -> the cut."""
    take = read_bvh(path)
    cut, rows = _window(choice, take.fps, len(take.rows))
    with tempfile.TemporaryDirectory(prefix="motion_bvh_") as folder:
        trimmed = _trimmed_bvh(take, rows, Path(folder) / path.name)
        try:
            bpy.ops.import_anim.bvh(
                filepath=str(trimmed),
                frame_start=rows.start + 1,
                update_scene_fps=True,
                update_scene_duration=True,
            )
        except RuntimeError as error:
            raise InputError(f"Blender's BVH importer failed: {_operator_reason(error)}") from None
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = rows.start + 1, rows.stop
    return cut


def _key_dataset_take(path: Path, choice: CutChoice | None) -> int | None:
    from motion_core.datasets import ROW_RATE_HZ, SUBSAMPLE, read_text_rows
    from motion_core.root_motion import rows_to_absolute
    from motion_core.skeleton import skeleton_for_width
    from sample_rigs.rigs import build_rig, key_take

    rows = read_text_rows(path)[::SUBSAMPLE]
    skeleton = skeleton_for_width(rows.shape[1])
    fps = ROW_RATE_HZ[skeleton.name]
    scene = bpy.context.scene
    scene.render.fps, scene.render.fps_base = int(fps), 1.0
    cut, window = _window(choice, fps, len(rows))
    # The root is integrated over the whole take (its columns are relative), then cut.
    absolute = rows_to_absolute(rows, skeleton)[window]
    obj = build_rig(skeleton, name=input_stem(path))
    key_take(obj, absolute, start_frame=window.start + 1, action_name=obj.name)
    scene.frame_start, scene.frame_end = window.start + 1, window.stop
    return cut


def _safe_open(path: Path) -> None:
    """Open a .blend without running any script it carries."""
    bpy.context.preferences.filepaths.use_scripts_auto_execute = False
    try:
        bpy.ops.wm.open_mainfile(filepath=str(path), load_ui=False, use_scripts=False)
    except RuntimeError as error:
        raise InputError(f"Blender cannot open it: {_operator_reason(error)}") from None


def _armature_to_continue() -> bpy.types.Object:
    for obj in bpy.context.scene.objects:
        if (
            obj.type == "ARMATURE"
            and obj.animation_data
            and obj.animation_data.action
            and ghost.GHOST_OF not in obj
        ):
            bpy.context.view_layer.objects.active = obj
            return obj
    raise InputError("no armature with an action in it")


def load_take(path: Path, choice: CutChoice | None) -> tuple[bpy.types.Object, int | None]:
    """Open or import one input into a fresh scene, BVH and data-set takes only
    around the cut when ``choice`` is given; -> (the armature to continue, the cut).
    Raises :class:`InputError` with a one-line reason."""
    name = path.name.lower()
    if not name.endswith(INPUT_SUFFIXES):
        raise InputError("not a .blend, .bvh or data-set .txt[.gz] file")
    if not path.is_file():
        raise InputError(_missing_place(path))
    if path.stat().st_size == 0:
        raise InputError("the file is empty")
    cut = None
    if name.endswith(".blend"):
        _safe_open(path)
    else:
        bpy.ops.wm.read_factory_settings(use_empty=True)
        bpy.context.preferences.filepaths.use_scripts_auto_execute = False
        if name.endswith(".bvh"):
            cut = _import_bvh(path, choice)
        else:
            cut = _key_dataset_take(path, choice)
    obj = _armature_to_continue()
    if choice is not None and cut is None:
        cut = choice.frame_in(*(float(f) for f in obj.animation_data.action.frame_range))
    return obj, cut


def load_input(path: Path) -> bpy.types.Object:
    """Open or import the whole of one input into a fresh scene; -> the armature."""
    return load_take(path, None)[0]


# ---- the continuation ----------------------------------------------------------
@dataclass
class Measured:
    """What the batch keeps of the model's continuation and the baselines' runs."""

    model: str
    skeleton: str
    # name -> (seconds after the cut, error in canonical mm, in scene units) for each
    # sample with a finite truth; the model first, then the baselines
    errors: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]
    warnings: list[str]
    variations: list[dict]  # each variation's action, method and mean error (mm)


def _apply_mapping_preset(obj: bpy.types.Object, preset: str) -> None:
    """Store the preset's mapping for the skeleton it maps best (every required joint,
    then the most joints), so the continuation uses it; ``auto`` leaves detection to it."""
    if preset == "auto":
        return
    names = [bone.name for bone in obj.data.bones]
    found = {
        skeleton: mapping.preset_mapping(names, skeleton, preset)
        for skeleton, presets in mapping.PRESETS.items()
        if preset in presets
    }
    if not found:
        known = sorted({name for presets in mapping.PRESETS.values() for name in presets})
        raise InputError(f"no mapping preset {preset!r}; use auto or one of {', '.join(known)}")
    skeleton = max(found, key=lambda s: (not mapping.missing_required(found[s], s), len(found[s])))
    mapping.validate_mapping(found[skeleton], skeleton, names)
    mapping.store_mapping(obj.data, skeleton, found[skeleton])


def continue_take(obj, scene, args: argparse.Namespace, cut: int) -> Measured:
    """Every call into :mod:`blender_addon.session`: run each baseline and take it back,
    then continue with the model and leave that result in the scene."""
    _apply_mapping_preset(obj, args.mapping)
    runs = {}
    for name in [*args.baselines, args.model]:
        settings = ContinuationSettings(
            model=name, cut_frame=cut, horizon_seconds=args.horizon,
            variations=args.variations if name == args.model else 1,
        )
        runs[name] = session.continue_armature(obj, scene, settings)
        if name != args.model:
            session.discard_continuation(obj)
    result = runs.pop(args.model)
    errors = {
        label: (np.asarray(run.error_seconds), np.asarray(run.error_mm),
                np.asarray(run.error_scene))
        for label, run in [(result.model, result), *runs.items()]
        if run.error_mm is not None
    }
    variations = [
        {"action": v["action"], "method": v["method"],
         "mean_error_mm": _mean(np.asarray(v["error_mm"], dtype=float))}
        for v in result.variations
    ]
    return Measured(result.model, result.skeleton, errors, list(result.warnings), variations)


# ---- errors --------------------------------------------------------------------
def common_instants(seconds: list[np.ndarray]) -> np.ndarray:
    """The regular grid of instants (s after the cut) the samples lie on, gaps filled:
    instants without a finite truth are left out of a run's samples."""
    times = np.unique(np.round(np.concatenate(seconds or [np.zeros(0)]), 6))
    if not len(times):
        return times
    step = float(np.median(np.diff(times))) if len(times) > 1 else float(times[0])
    return step * np.arange(1, int(round(times[-1] / step)) + 1)


def on_grid(grid: np.ndarray, seconds: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Values at their instants -> values on ``grid`` (NaN where there is none)."""
    out = np.full(len(grid), np.nan)
    grid, seconds = np.round(grid, 6), np.round(seconds, 6)
    index = np.minimum(np.searchsorted(grid, seconds), len(grid) - 1)
    keep = (grid[index] == seconds) & np.isfinite(values)
    out[index[keep]] = values[keep]
    return out


def _listed(values: np.ndarray) -> list[float | None]:
    return [round(float(v), 4) if np.isfinite(v) else None for v in values]


def _mean(values: np.ndarray) -> float | None:
    finite = values[np.isfinite(values)]
    return round(float(finite.mean()), 3) if len(finite) else None


def errors_record(path: Path, measured: Measured, cut: int, fps: float) -> dict:
    """errors.json's content: every series on one grid of instants after the cut."""
    grid = common_instants([seconds for seconds, _, _ in measured.errors.values()])

    def column(name: str, unit: int) -> list[float | None]:
        if name not in measured.errors:
            return [None] * len(grid)
        seconds, *values = measured.errors[name]
        return _listed(on_grid(grid, seconds, values[unit]))

    baselines = [name for name in measured.errors if name != measured.model]
    return {
        "input": str(path),
        "model": measured.model,
        "skeleton": measured.skeleton,
        "cut_frame": int(cut),
        "scene_fps": fps,
        "frames": (cut + grid * fps).round(4).tolist(),
        "horizon_ms": (grid * 1000).round(3).tolist(),
        "model_error_mm": column(measured.model, 0),
        "model_error_scene": column(measured.model, 1),
        "baselines": {
            name: {"error_mm": column(name, 0), "error_scene": column(name, 1)}
            for name in baselines
        },
        "warnings": measured.warnings,
    }


def _series(errors: dict) -> list[tuple[str, np.ndarray]]:
    """(label, mm with NaN for missing) for the model then each baseline."""

    def array(values):
        return np.array([np.nan if v is None else v for v in values], dtype=float)

    return [(errors["model"], array(errors["model_error_mm"]))] + [
        (name, array(columns["error_mm"])) for name, columns in errors["baselines"].items()
    ]


def error_at(errors: dict, frame: float) -> float | None:
    """The model's error at a scene frame, interpolated between its instants (zero at the
    cut); None before the cut, past the last instant or next to a missing one."""
    frames = np.array([errors["cut_frame"], *errors["frames"]], dtype=float)
    values = np.array([0.0, *_series(errors)[0][1]])
    if frame < frames[0] or frame > frames[-1]:
        return None
    value = float(np.interp(frame, frames, values))
    return value if np.isfinite(value) else None


def captions(errors: dict, fps: float, frame: int) -> list[str]:
    """A frame's two label lines: time after the cut and scene frame; the error."""
    cut = errors["cut_frame"]
    when = "the cut" if frame == cut else f"{(frame - cut) / fps:+.2f} s"
    error = error_at(errors, frame)
    if frame < cut:
        measure = "observed"
    elif error is None:
        measure = "error: no truth"
    else:
        measure = f"error {error:.0f} mm"
    return [f"{when}  ·  frame {frame}", measure]


# ---- one input -----------------------------------------------------------------
def render_comparison(obj, scene, args, errors: dict, title: str, out: Path) -> None:
    fps = scene_fps(scene)
    cut = errors["cut_frame"]
    start = float(obj.animation_data.action.frame_range[0])
    step = max(1, int(round(fps / args.video_fps)))
    before = min(int(LEAD_IN_SECONDS * fps) // step, int((cut - start) // step))
    after = int(np.floor(args.horizon * fps / step + 1e-6))
    video = cut + step * np.arange(-before, after + 1)
    # The strip's panels are video frames, so none is rendered for the strip alone.
    strip = video[np.unique(np.linspace(before, len(video) - 1, render.STRIP_PANELS).round()
                            .astype(int))]
    shadow = ghost.ghost_of(obj)
    stage = render.stage_comparison(
        scene, obj, shadow, np.union1d(video, strip), cut, args.engine, args.size
    )
    legend = render.legend_entries(errors["model"], shadow is not None)
    # Rendered beside the folder's files and moved in once whole.
    with tempfile.TemporaryDirectory(prefix=".render-", dir=out) as folder:
        try:
            video_path, strip_path = render.render_comparison(
                stage, video, strip, lambda frame: captions(errors, fps, frame), legend, title,
                Path(folder), fps / step,
            )
            if b"moov" not in video_path.read_bytes():  # MP4's index, written last
                raise OSError(None, "the video is cut short (it has no index)")
            for rendered in (video_path, strip_path):
                os.replace(rendered, out / rendered.name)
        except OSError as error:
            raise OutputError(error.errno, f"cannot write the comparison video in {out}: "
                              f"{error.strerror or error}") from error


def _save_png(image: np.ndarray, path: Path) -> None:
    records.write_atomic(path, lambda partial: raster.save_png(image, partial))


def save_result_blend(obj, path: Path) -> None:
    """Save a copy of the open file to ``path`` under a temporary name, check that
    Blender reads it back with the continued action and the armature in it, then
    rename it; raises :class:`OutputError` where it cannot be written or read."""

    def save(partial: Path) -> None:
        try:
            bpy.ops.wm.save_as_mainfile(filepath=str(partial), copy=True)
        except RuntimeError as error:
            raise OSError(f"Blender could not save it: {_operator_reason(error)}") from None
        try:
            with bpy.data.libraries.load(str(partial)) as (saved, _):
                found = obj.animation_data.action.name in saved.actions and obj.name in (
                    saved.objects
                )
        except OSError as error:
            raise OSError(f"the saved file does not read back: {_one_line(error)}") from None
        if not found:
            raise OSError("the saved file does not hold the continued action")

    records.write_atomic(path, save)


def run_one(path: Path, name: str, args: argparse.Namespace) -> dict:
    """Continue one input into ``OUT/name/``; -> its summary row. Every file is written
    whole or not at all (:mod:`motion_cli.records`)."""
    started = time.perf_counter()
    before = max(TUNING.cycle_history_seconds, LEAD_IN_SECONDS)
    choice = CutChoice(args.cut, args.cut_fraction, before, args.horizon)
    obj, cut = load_take(path, choice)
    _stop_if_asked()
    scene = bpy.context.scene
    measured = continue_take(obj, scene, args, cut)
    _stop_if_asked()
    out = args.out / name
    fps = scene_fps(scene)
    errors = errors_record(path, measured, cut, fps)
    errors["world"] = world.world_measures_for_result(obj, scene, args.horizon)
    records.write_json(out / "errors.json", errors)
    if errors["horizon_ms"]:
        series = _series(errors)
        records.write_text(out / "errors.svg", plot.error_svg(errors["horizon_ms"], series))
        _save_png(plot.error_png(errors["horizon_ms"], series), out / "errors.png")
    save_result_blend(obj, out / "result.blend")
    _stop_if_asked()
    if not args.no_render:
        title = f"{path.name}: {measured.model} after frame {cut}"
        render_comparison(obj, scene, args, errors, title, out)
    model_series, *baseline_series = _series(errors)
    return {
        "input": str(path),
        "status": "ok",
        "folder": name,
        "model": measured.model,
        "cut_frame": int(cut),
        "mean_error_mm": _mean(model_series[1]),
        "baseline_mean_error_mm": {label: _mean(v) for label, v in baseline_series},
        "warnings": measured.warnings,
        "variations": measured.variations,
        "world": errors["world"],
        "seconds": round(time.perf_counter() - started, 2),
        "outputs": str(out),
    }


def _one_line(error: Exception) -> str:
    if isinstance(error, RuntimeError):
        return _operator_reason(error)
    text = str(error).strip()
    return text.splitlines()[0] if text else type(error).__name__


_ctrl_c = threading.Event()  # Ctrl-C was pressed: stop at the next step


def _stop_if_asked() -> None:
    if _ctrl_c.is_set():
        raise KeyboardInterrupt


@contextlib.contextmanager
def _noticing_ctrl_c() -> Iterator[None]:
    """Ctrl-C stops the batch at the end of the step under way (loading, continuing,
    saving, rendering; on a cluster, within a moment), a second one at once: a
    KeyboardInterrupt inside one of Blender's operators, or inside Dask's client,
    comes out as their error, with their traceback."""

    def interrupt(signum, frame):
        if _ctrl_c.is_set():
            raise KeyboardInterrupt
        _ctrl_c.set()
        print("stopping after this step (Ctrl-C again: at once)", file=sys.stderr, flush=True)

    previous = signal.signal(signal.SIGINT, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        _ctrl_c.clear()


def run_input(path: Path, name: str, args: argparse.Namespace) -> dict:
    """The batch's unit of work, for any scheduler: one input into ``OUT/name/``, with
    the folder marked incomplete until it is done and its record written last;
    -> the record. A failing input gives a failed record (one line, and a traceback on
    stderr where the failure is not a known kind); an output that cannot be written
    raises :class:`OutputError`, after recording it."""
    folder = args.out / name
    records.begin_input(folder)
    try:
        row = run_one(path, name, args)
    except Exception as error:
        if _ctrl_c.is_set():  # a second Ctrl-C inside an operator: its error
            raise KeyboardInterrupt from None
        row = records.missing_row(path, name, _one_line(error))
        if isinstance(error, OutputError):
            records.finish_input(folder, row)
            raise
        if not isinstance(error, InputError | ContinuationError | mapping.MappingError):
            traceback.print_exc()
    records.finish_input(folder, row)
    return row


def report_progress(done: int, total: int, row: dict) -> None:
    """One line as each input finishes: its mean error, or why it failed."""
    name = Path(row["input"]).name
    if row["status"] == "ok":
        print(f"[{done}/{total}] {name}: mean error {row['mean_error_mm']} mm", flush=True)
    else:
        print(f"[{done}/{total}] {name}: FAILED: {row['error']}", file=sys.stderr, flush=True)


def run_serially(paths: list[Path], names: list[str], args: argparse.Namespace) -> list[dict]:
    """Run the inputs one after another in this Blender; -> their records. On Ctrl-C or
    an output that cannot be written, the inputs not run get rows saying so."""
    rows = []
    for i, (path, name) in enumerate(zip(paths, names, strict=True), start=1):
        print(f"[{i}/{len(paths)}] {path} -> {name}/ ...", flush=True)
        try:
            _stop_if_asked()
            rows.append(run_input(path, name, args))
        except (KeyboardInterrupt, OutputError) as error:
            interrupted = isinstance(error, KeyboardInterrupt)
            stopped = "interrupted" if interrupted else "stopped"
            reason = "interrupted (Ctrl-C): run it again" if interrupted else str(error)
            rows.append(records.missing_row(path, name, reason))
            rows += [
                records.missing_row(p, n, f"not run: the batch was {stopped} before it")
                for p, n in zip(paths[i:], names[i:], strict=True)
            ]
            report_progress(i, len(paths), rows[i - 1])
            raise StoppedBatch(rows, error) from None
        report_progress(i, len(paths), rows[-1])
    return rows


def _scheduled(paths, names, args) -> list[dict]:
    """Where the inputs run: here one after another, or as tasks of a Dask cluster."""
    if args.workers is None and args.scheduler is None:
        return run_serially(paths, names, args)
    from motion_cli.farm import dask_batch

    return dask_batch.run_on_cluster(paths, names, args, report_progress, _ctrl_c.is_set)


def main(argv: list[str] | None = None) -> int:
    """Exit status: 0 all done, 1 some input failed, 2 a usage error or an output that
    cannot be written, 130 on Ctrl-C (the summary then lists what finished). With
    ``--only``, 0 once every input has its record, failed or not."""
    args = _arguments(argv)
    names = output_names(args.inputs)
    try:
        check_output_folder(args.out)
        check_inputs_kept(args.inputs, names, args.out)
    except InputError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    if args.only is not None:  # one farm task: records only, the merge task sums up
        rows = []
        for path, name in zip(args.inputs[args.only], names[args.only], strict=True):
            try:
                rows.append(run_input(path, name, args))
            except OutputError as error:
                print(f"error: {error}", file=sys.stderr)
                return 2
            report_progress(len(rows), len(names[args.only]), rows[-1])
        return 0  # a failed input is in its record; a farm must not rerun or stop on it
    try:
        with records.locked(args.out):
            if args.merge:
                rows = records.merge(args.out, args.inputs, names)
            else:
                try:
                    with _noticing_ctrl_c():
                        rows = _scheduled(args.inputs, names, args)
                except StoppedBatch as stopped:
                    return _stopped(args.out, stopped)
                records.write_summary(args.out, rows)
    except records.BusyError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    except OutputError as error:
        print(f"error: {error}; the summary is not written", file=sys.stderr)
        return 2
    failed = sum(row["status"] != "ok" for row in rows)
    print(f"{len(rows) - failed} done, {failed} failed; report in {args.out / 'report.html'}")
    return 1 if failed else 0


def _stopped(out: Path, stopped: StoppedBatch) -> int:
    """Write the summary and report of what finished; -> 130 (Ctrl-C) or 2."""
    interrupted = isinstance(stopped.cause, KeyboardInterrupt)
    print(f"error: {'interrupted (Ctrl-C)' if interrupted else stopped.cause}", file=sys.stderr)
    try:
        records.write_summary(out, stopped.rows)
        print(f"the summary of what finished is in {out / 'report.html'}", file=sys.stderr)
    except OutputError as error:
        print(f"error: {error}; the summary is not written", file=sys.stderr)
    return 130 if interrupted else 2


if __name__ == "__main__":
    sys.exit(main())
