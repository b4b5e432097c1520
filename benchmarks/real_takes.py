"""The add-on on real public takes and rigs (a script, not a test).

    .venv/bin/python benchmarks/real_takes.py [--model NAME] [--takes ID...] [--cuts N]
        [--out FILE]

The takes are the corpus of ``benchmarks/corpus/manifest.json``, rebuilt into
``corpus/`` by ``benchmarks/corpus/build.py``. Each take is loaded into a fresh
scene the way the batch command line loads its inputs (BVH at the file's own
frame rate, .blend files with their scripts off) and cut at ``--cuts`` points
spread over 35 % .. 80 % of the take, each kept at least 2 s after its start and
1 s before its end. At each cut the add-on continues the take for 1 s and the
result is judged from the keys it wrote: the evaluated world-space heads of
the bones the mapping maps, made relative to the hips bone's head, are
sampled at every scene frame after the cut with the continued action and with
the original action; the mean distance between them, divided by the rig's
height (its rest pose's extent along world Z), is the error. Holding the pose
at the cut (read from the original action, not through the add-on) and the
add-on's constant-velocity model are judged the same way. The ghost is checked
too: its evaluated bone matrices against the original action's after the cut
(translations over the rig's height, rotations over each bone's scale).

Per take, the errors are averaged over the frames up to 400 ms and up to 1 s
and over the cuts; the table gives them in % of the rig's height with the
ratio model / hold. A take that cannot be continued (no mapping, an error) is a
row with its message.

A second table judges the result in world space, where an animator sees it first
(:func:`motion_cli.world.world_measures_for_result`, :mod:`motion_core.world_measures`):
the hips' ground travel against the truth's at 400 ms and 1 s (and the hips'
velocity over the last 0.5 s continued, as a baseline), the share of frames moving
against the truth's heading, the hips' height, the planted foot's skate against the
truth's and how far a foot sinks below the floor.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import traceback
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# The checkout first: motion_cli is newer than some environments' editable installs.
sys.path.insert(0, str(ROOT))

import bpy  # noqa: E402
import numpy as np  # noqa: E402

from blender_addon import ghost, mapping, preferences, result_state, session  # noqa: E402
from blender_addon.rig import scene_fps  # noqa: E402
from motion_cli.batch import load_input  # noqa: E402
from motion_cli.world import (  # noqa: E402
    rest_height,
    world_bone_matrices,
    world_measures_for_result,
)
from motion_core.continuation import (  # noqa: E402
    ContinuationError,
    ContinuationSettings,
)
from motion_core.tuning import TUNING  # noqa: E402

MANIFEST = ROOT / "benchmarks" / "corpus" / "manifest.json"
CORPUS = ROOT / "corpus"
HORIZON_SECONDS = 1.0
EARLY_SECONDS = 0.4
FUTURE_SECONDS = 1.0  # the take must go on this long after a cut
FIRST_CUT, LAST_CUT = 0.35, 0.8  # fractions of the take
BASELINE = "constant-velocity"


def continue_take(
    obj: bpy.types.Object,
    scene: bpy.types.Scene,
    model: str,
    cut_frame: int,
    horizon_seconds: float,
    skeleton: str = "AUTO",
) -> session.Result:
    """The one call into the add-on: continue ``obj``'s take after ``cut_frame``; -> the
    result (its action plays the take up to the cut, the continuation after)."""
    settings = ContinuationSettings(
        model=model, cut_frame=cut_frame, horizon_seconds=horizon_seconds, skeleton=skeleton
    )
    return session.continue_armature(obj, scene, settings)


def mapped_bones(obj: bpy.types.Object) -> tuple[int, np.ndarray]:
    """The pose-bone indices of the hips bone and of every bone the stored mapping maps."""
    joints = mapping.stored_mapping(obj.data, result_state.read(obj).skeleton)
    index = {bone.name: i for i, bone in enumerate(obj.pose.bones)}
    return index[joints["Hips"]], np.array(sorted({index[b] for b in joints.values()}))


def cut_frames(start: float, end: float, fps: float, count: int) -> np.ndarray:
    """``count`` cuts from 35 % to 80 % of the take, each with the add-on's history
    before it and a second after it; duplicates (short takes) dropped."""
    first = start + TUNING.history_seconds * fps
    last = end - FUTURE_SECONDS * fps
    if np.floor(last) < np.ceil(first):
        raise ValueError(
            f"the take is {(end - start) / fps:.2f} s long; cuts need "
            f"{TUNING.history_seconds:.0f} s before and {FUTURE_SECONDS:.0f} s after"
        )
    wanted = start + np.linspace(FIRST_CUT, LAST_CUT, count) * (end - start)
    return np.unique(np.clip(np.round(wanted), np.ceil(first), np.floor(last)).astype(int))


def pose_error(
    predicted: np.ndarray, truth: np.ndarray, root: int, bones: np.ndarray, height: float
) -> np.ndarray:
    """Mean distance of the bones' heads, each relative to the root bone's head, over the
    rig's height. (T or 1, B, 4, 4), (T, B, 4, 4) -> (T,)"""

    def relative(matrices):
        heads = matrices[..., :3, 3]
        return heads[:, bones] - heads[:, [root]]

    return np.linalg.norm(relative(predicted) - relative(truth), axis=-1).mean(-1) / height


def judge_cut(
    obj, original, scene, model: str, cut: int, height: float, skeleton: str
) -> dict:
    """Continue at one cut with the model and the baseline; -> their errors and hold's."""
    fps = scene_fps(scene)
    frames = cut + np.arange(1, int(np.floor(HORIZON_SECONDS * fps + 1e-6)) + 1)
    early = (frames - cut) / fps <= EARLY_SECONDS + 1e-9
    with session.playing(obj, original):
        (truth,) = world_bone_matrices([obj], np.concatenate([[cut], frames]), scene)
    at_cut, truth = truth[:1], truth[1:]
    result = continue_take(obj, scene, model, cut, HORIZON_SECONDS, skeleton)
    root, bones = mapped_bones(obj)
    shown = ghost.ghost_of(obj)
    if shown is None:
        raise ValueError("the add-on showed no ghost for a take that goes on after the cut")
    predicted, ghost_pose = world_bone_matrices([obj, shown], frames, scene)
    world = world_measures_for_result(obj, scene, HORIZON_SECONDS, height)
    continue_take(obj, scene, BASELINE, cut, HORIZON_SECONDS, skeleton)
    (baseline,) = world_bone_matrices([obj], frames, scene)
    # Translations over the rig's height, the rotation part over each bone's scale (a
    # rig scaled by 100 has entries of 100, whose float32 steps are 1e-5).
    ghost_gap = np.abs(ghost_pose - truth)
    ghost_gap[..., :3, 3] /= height
    ghost_gap[..., :3, :3] /= np.linalg.norm(truth[..., :3, :3], axis=-2, keepdims=True)
    errors = {
        "model": pose_error(predicted, truth, root, bones, height),
        "hold": pose_error(at_cut, truth, root, bones, height),
        "constant_velocity": pose_error(baseline, truth, root, bones, height),
    }
    row = {"cut_frame": int(cut)}
    for name, error in errors.items():
        row[f"{name}_400ms"] = float(error[early].mean())
        row[f"{name}_1s"] = float(error.mean())
    row["ghost_max_deviation"] = float(ghost_gap.max())
    row["mapped_bones"] = len(bones)
    row["method"] = result.method
    row["world"] = {k: v for k, v in world.items() if k not in ("cut_frame", "frames")}
    return row


def judge_take(take: dict, model: str, cut_count: int, skeleton: str = "AUTO") -> dict:
    row = {key: take[key] for key in ("id", "family", "fps", "action", "format", "humanoid")}
    path = CORPUS / f"{take['id']}.{take['format']}"
    started = time.perf_counter()
    try:
        if not path.is_file():
            raise FileNotFoundError(f"{path} is missing: run benchmarks/corpus/build.py")
        obj = load_input(path)
        scene = bpy.context.scene
        original = obj.animation_data.action
        start, end = (float(f) for f in original.frame_range)
        fps = scene_fps(scene)
        height = rest_height(obj)
        cuts = [
            judge_cut(obj, original, scene, model, int(c), height, skeleton)
            for c in cut_frames(start, end, fps, cut_count)
        ]
    except Exception as error:  # a take that fails is a row with its message
        message = str(error).splitlines()[0] if str(error) else type(error).__name__
        if not isinstance(error, ContinuationError | ValueError | FileNotFoundError):
            traceback.print_exc()
        return {**row, "status": "failed", "error": message}
    row.update(
        status="ok",
        skeleton=session.choose_skeleton(obj),
        scene_fps=round(fps, 3),
        rig_height=round(height, 4),
        cuts=cuts,
    )
    for key in cuts[0]:
        if key.endswith(("_400ms", "_1s")):
            row[key] = float(np.mean([c[key] for c in cuts]))
    for horizon in ("400ms", "1s"):  # a take that holds still has hold's error 0
        hold = row[f"hold_{horizon}"]
        row[f"ratio_{horizon}"] = row[f"model_{horizon}"] / hold if hold else float("inf")
    row["ghost_max_deviation"] = max(c["ghost_max_deviation"] for c in cuts)
    row["world"] = world_means([c["world"] for c in cuts])
    for cut in cuts:
        cut["cut_seconds"] = round((cut["cut_frame"] - start) / fps, 3)
    row["seconds"] = round(time.perf_counter() - started, 1)
    return row


def summary_line(rows: list[dict]) -> str:
    """The humanoid takes' verdict, and how many rigs the add-on should refuse it refused."""
    humanoid = [r for r in rows if r["humanoid"]]
    judged = [r for r in humanoid if r["status"] == "ok"]
    refusals = [r for r in rows if not r["humanoid"]]
    refused = sum(r["status"] != "ok" for r in refusals)
    tail = (
        f"{len(humanoid) - len(judged)} of {len(humanoid)} humanoid takes failed; "
        f"{refused}/{len(refusals)} non-humanoid rigs refused"
    )
    if not judged:
        return f"no take could be judged ({tail})"
    ratios_1s = np.array([r["ratio_1s"] for r in judged])
    ratios_400 = np.array([r["ratio_400ms"] for r in judged])
    return (
        f"model beats hold on {int((ratios_1s < 1).sum())}/{len(judged)} takes (1 s), "
        f"worst ratio {ratios_1s.max():.2f}, mean ratio at 400 ms / 1 s "
        f"{ratios_400.mean():.2f} / {ratios_1s.mean():.2f} ({tail})"
    )


def world_means(cuts: list[dict]) -> dict:
    """A take's world-space measures: each the mean over its cuts that have it, and the
    planted-foot skate over the truth's."""
    means = {}
    for key in cuts[0]:
        values = np.array([np.nan if c[key] is None else c[key] for c in cuts], dtype=float)
        finite = values[np.isfinite(values)]
        means[key] = float(finite.mean()) if len(finite) else float("nan")
    truth = means["truth_skate"]
    means["skate_ratio"] = means["model_skate"] / truth if truth > 0 else float("nan")
    return means


TRAVELLING_HEIGHTS = 0.2  # a take travels where its truth covers this in 1 s (rig heights)


def world_summary_line(rows: list[dict]) -> str:
    """The world-space verdict over the judged takes (issue 23's targets)."""
    worlds = [r["world"] for r in rows if r["status"] == "ok" and r["humanoid"]]
    if not worlds:
        return "world space: no take judged"

    def values(key, among=worlds):
        return np.array([w[key] for w in among], dtype=float)

    travelling = [w for w in worlds if w["truth_travel_1s"] > TRAVELLING_HEIGHTS]
    model_error = values("model_travel_error_1s", travelling)
    velocity_error = values("velocity_travel_error_1s", travelling)
    against = values("model_against_heading")
    skate = values("skate_ratio")
    skate = skate[np.isfinite(skate)]
    return (
        f"world space: travel error < 0.5 at 1 s on {int((model_error < 0.5).sum())}/"
        f"{len(travelling)} travelling takes, mean {np.nanmean(model_error):.2f} "
        f"(velocity continued {np.nanmean(velocity_error):.2f}); against heading on at "
        f"most {np.nanmax(against):.1%} of frames ({int((against > 0.05).sum())} takes "
        f"over 5 %); planted-foot skate over the truth's median {np.median(skate):.2f}, "
        f"worst {skate.max():.2f} ({int((skate > 2).sum())} takes over 2)"
    )


def world_table(rows: list[dict]) -> str:
    """Per take: travel in rig heights, travel error over the truth's travel (the model
    / the hips' last 0.5 s velocity continued), share of frames against the truth's
    heading, hips height error, planted-foot skate (rig heights / s) and penetration."""
    lines = [
        "World space, mean over cuts: travel and gap (to the truth's hips, on the ground) "
        "in rig heights; travel error = gap over the truth's travel (model / the hips' "
        "velocity over the last 0.5 s continued; holding still scores 1; none where the "
        "truth travels under 0.05); back = share of frames against the truth's heading "
        "(model / velocity / the truth itself); height and penetration in % of the rig's "
        "height; skate in rig heights / s.",
        "",
        "| take | truth travel 1 s | model travel 1 s | travel err 400 ms | travel err 1 s "
        "| gap 1 s | back | height err | skate model / truth | skate ratio | penetration |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        if r["status"] != "ok":
            continue
        w = r["world"]
        cells = [
            f"{w['truth_travel_1s']:.2f}",
            f"{w['model_travel_1s']:.2f}",
            f"{w['model_travel_error_400ms']:.2f} / {w['velocity_travel_error_400ms']:.2f}",
            f"{w['model_travel_error_1s']:.2f} / {w['velocity_travel_error_1s']:.2f}",
            f"{w['model_travel_gap_1s']:.2f} / {w['velocity_travel_gap_1s']:.2f}",
            f"{w['model_against_heading']:.0%} / {w['velocity_against_heading']:.0%} / "
            f"{w['truth_against_heading']:.0%}",
            f"{100 * w['model_height_error']:.1f}",
            f"{w['model_skate']:.3f} / {w['truth_skate']:.3f}",
            f"{w['skate_ratio']:.2f}",
            f"{100 * w['model_penetration']:.1f}",
        ]
        lines.append(f"| {r['id']} | {' | '.join(cells)} |")
    return "\n".join(lines) + "\n"


TABLE_COLUMNS = (
    "model_400ms",
    "model_1s",
    "hold_400ms",
    "hold_1s",
    "constant_velocity_400ms",
    "constant_velocity_1s",
)


def markdown_table(rows: list[dict], model: str) -> str:
    lines = [
        f"Errors in % of the rig's height, mean over cuts; ratio = {model} / hold.",
        "",
        "| take | family | fps | action | cuts | model 400 ms | model 1 s | hold 400 ms "
        "| hold 1 s | CV 400 ms | CV 1 s | ratio 400 ms | ratio 1 s | ghost dev | status |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        family = r["family"].split(" (")[0]
        head = f"| {r['id']} | {family} | {r['fps']:g} | {r['action']} |"
        if r["status"] != "ok":
            verdict = "failed" if r["humanoid"] else "refused (expected)"
            error = r["error"].split(". ")[0].replace("|", "/")  # the JSON has all of it
            lines.append(f"{head} | | | | | | | | | | {verdict}: {error} |")
            continue
        verdict = "ok" if r["humanoid"] else "NOT refused"
        cells = [
            str(len(r["cuts"])),
            *(f"{100 * r[key]:.2f}" for key in TABLE_COLUMNS),
            f"{r['ratio_400ms']:.2f}",
            f"{r['ratio_1s']:.2f}",
            f"{r['ghost_max_deviation']:.1e}",
            f"{verdict} ({r['skeleton']}, {r['cuts'][0]['mapped_bones']} bones)",
        ]
        lines.append(f"{head} {' | '.join(cells)} |")
    return "\n".join(lines) + "\n"


def chosen_takes(parser: argparse.ArgumentParser, args: argparse.Namespace) -> list[dict]:
    """The manifest's takes that ``--takes`` names (all by default), after checking
    ``--cuts``; a wrong name or count ends the command line with the parser's error."""
    if args.cuts < 1:
        parser.error("--cuts needs at least 1")
    takes = json.loads(MANIFEST.read_text())["takes"]
    if args.takes:
        unknown = set(args.takes) - {t["id"] for t in takes}
        if unknown:
            parser.error(f"no takes {sorted(unknown)} in {MANIFEST}")
        takes = [t for t in takes if t["id"] in args.takes]
    return takes


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument(
        "--model", default=preferences.FAMILIES[0][0], help="a model the add-on knows"
    )
    parser.add_argument(
        "--skeleton", default="AUTO", help="AUTO (the add-on's choice), h36m or cmu"
    )
    parser.add_argument("--takes", nargs="+", help="only these take ids (default: all)")
    parser.add_argument("--cuts", type=int, default=4, help="cuts per take (default 4)")
    parser.add_argument("--out", type=Path, help="write the results as JSON here")
    args = parser.parse_args(argv)
    takes = chosen_takes(parser, args)
    rows = []
    for i, take in enumerate(takes, start=1):
        rows.append(judge_take(take, args.model, args.cuts, args.skeleton))
        state = rows[-1].get("error", f"ratio 1 s {rows[-1].get('ratio_1s', 0):.2f}")
        print(f"[{i}/{len(takes)}] {take['id']}: {state}", file=sys.stderr, flush=True)
    print(markdown_table(rows, args.model))
    print(world_table(rows))
    line = summary_line(rows)
    world_line = world_summary_line(rows)
    print(line)
    print(world_line)
    if args.out:
        results = {
            "model": args.model,
            "horizon_seconds": HORIZON_SECONDS,
            "cuts": args.cuts,
            "summary": line,
            "world_summary": world_line,
            "takes": rows,
        }
        args.out.write_text(json.dumps(results, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
