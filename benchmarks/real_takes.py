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
from motion_core.continuation import (  # noqa: E402
    HISTORY_SECONDS,
    ContinuationError,
    ContinuationSettings,
)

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
    first = start + HISTORY_SECONDS * fps
    last = end - FUTURE_SECONDS * fps
    if np.floor(last) < np.ceil(first):
        raise ValueError(
            f"the take is {(end - start) / fps:.2f} s long; cuts need "
            f"{HISTORY_SECONDS:.0f} s before and {FUTURE_SECONDS:.0f} s after"
        )
    wanted = start + np.linspace(FIRST_CUT, LAST_CUT, count) * (end - start)
    return np.unique(np.clip(np.round(wanted), np.ceil(first), np.floor(last)).astype(int))


def rest_height(obj: bpy.types.Object) -> float:
    """The rest pose's extent along world Z, over the bones' heads (the joints): tails
    are left out, importers make them up (the glTF importer gives Xbot 44 m leg tails)."""
    bones = obj.data.bones
    heads = np.empty((len(bones), 3), dtype=np.float32)
    bones.foreach_get("head_local", heads.ravel())
    world = np.array(obj.matrix_world)
    return float(np.ptp((heads @ world[:3, :3].T + world[:3, 3])[:, 2]))


def world_bone_matrices(objects, frames, scene: bpy.types.Scene) -> list[np.ndarray]:
    """Each object's evaluated bones in world space at whole scene ``frames``.
    -> one (T, B, 4, 4) array per object."""
    depsgraph = bpy.context.evaluated_depsgraph_get()
    out = [np.empty((len(frames), len(obj.pose.bones), 4, 4)) for obj in objects]
    for i, frame in enumerate(frames):  # each frame needs its own depsgraph evaluation
        scene.frame_set(int(frame))
        for obj, matrices in zip(objects, out, strict=True):
            evaluated = obj.evaluated_get(depsgraph)
            buffer = np.empty(len(evaluated.pose.bones) * 16, dtype=np.float32)
            evaluated.pose.bones.foreach_get("matrix", buffer)
            pose = buffer.reshape(-1, 4, 4).swapaxes(-1, -2)
            matrices[i] = np.array(evaluated.matrix_world) @ pose
    return out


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
    line = summary_line(rows)
    print(line)
    if args.out:
        results = {
            "model": args.model,
            "horizon_seconds": HORIZON_SECONDS,
            "cuts": args.cuts,
            "summary": line,
            "takes": rows,
        }
        args.out.write_text(json.dumps(results, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
