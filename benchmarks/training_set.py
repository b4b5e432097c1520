"""Build a training set beyond H3.6M from public mocap, through the add-on's reading path.

    .venv/bin/python benchmarks/training_set.py [--mirrors DIR] [--out DIR] [--limit N]

Every BVH take of the Bandai Namco Research motion sets (``dataset-1`` and
``dataset-2``, CC BY-NC 4.0) is read from the bare mirror the search tool's
``fetch`` makes, imported with Blender's BVH importer, bound to the H3.6M skeleton
by the humanoid mapping (:func:`blender_addon.rig.bind`), sampled from the
evaluated pose at the H3.6M row rate (25 Hz) from the take's true frame rate
(:func:`blender_addon.rig.read_motion`), and coded as the model sees a take
(:func:`motion_core.model_edge.model_input`: continuous exponential maps, the root
the data set's way). Held out, for evaluation only: the takes numbered ``_001``
and every file of ``benchmarks/corpus`` (matched by path and by sha256).

Writes ``OUT/rows.npz`` (one (T, 99) float32 array per take, keyed by its file
stem; outside git) and ``OUT/manifest.json``; the committed copy of the manifest
is ``benchmarks/training_set.json``: source, commit, licence, and per take its
path, sha256, source frames and rate, rows, or why it was left out.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks" / "corpus"))

import bpy  # noqa: E402
import build as corpus_build  # noqa: E402
import numpy as np  # noqa: E402

from blender_addon import mapping, rig  # noqa: E402
from motion_core import model_edge  # noqa: E402
from motion_core.continuation import resolve_predictor  # noqa: E402
from motion_core.skeleton import ROW_RATE_HZ, get_skeleton  # noqa: E402

SOURCE = "github:BandaiNamcoResearchInc/Bandai-Namco-Research-Motiondataset"
LICENCE = (
    "CC BY-NC 4.0 (the repository README and each set's LICENSE): non-commercial use, "
    "with attribution to Bandai Namco Research Inc."
)
SETS = (
    "dataset/Bandai-Namco-Research-Motiondataset-1/data/",
    "dataset/Bandai-Namco-Research-Motiondataset-2/data/",
)
SKELETON = "h36m"
DEFAULT_OUT = ROOT / "training_data" / "bandai"
COMMITTED_MANIFEST = Path(__file__).with_name("training_set.json")


def held_out_reason(path: str, digest: str, corpus_paths: set, corpus_hashes: set) -> str | None:
    """Why a take stays out of training (evaluation), or None."""
    if Path(path).stem.endswith("_001"):
        return "held out for evaluation: numbered _001"
    if path in corpus_paths or digest in corpus_hashes:
        return "held out for evaluation: in benchmarks/corpus"
    return None


def bvh_paths(git_dir: Path, commit: str) -> list[str]:
    listing = subprocess.run(
        ["git", "--git-dir", str(git_dir), "ls-tree", "-r", "--name-only", commit],
        capture_output=True, text=True, check=True,
    ).stdout.split("\n")
    return sorted(p for p in listing if p.endswith(".bvh") and p.startswith(SETS))


def read_take(path: Path, predictor) -> tuple[np.ndarray, float, int]:
    """One BVH file -> (its rows as the model reads them (T, W), the file's frame rate,
    its frame count), through Blender's importer and the add-on's binding."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_anim.bvh(filepath=str(path), update_scene_fps=True)
    obj = bpy.context.active_object
    scene = bpy.context.scene
    fps = rig.scene_fps(scene)
    start, end = obj.animation_data.action.frame_range
    skeleton = get_skeleton(SKELETON)
    binding = rig.bind(obj, skeleton)
    rate = ROW_RATE_HZ[SKELETON]
    instants = np.arange(start, end + 1e-6, fps / rate)
    motion = rig.read_motion(obj, binding, instants, rate, scene)
    rows = model_edge.model_input(motion, predictor).rows
    return rows.astype(np.float32), fps, int(round(end - start)) + 1


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--mirrors", type=Path, default=corpus_build.DEFAULT_MIRRORS)
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    parser.add_argument("--limit", type=int, help="read only the first N takes (a trial run)")
    args = parser.parse_args(argv)
    git_dir = corpus_build.mirror_git_dir(args.mirrors, SOURCE)
    if not git_dir.is_dir():
        print(f"error: no mirror at {git_dir}; fetch {SOURCE} first", file=sys.stderr)
        return 2
    commit = corpus_build.head_commit(git_dir)
    corpus = corpus_build.load_manifest()["takes"]
    corpus_paths = {t["path"] for t in corpus if t["source"] == SOURCE}
    corpus_hashes = {t[k] for t in corpus for k in ("sha256", "source_sha256") if k in t}
    predictor = resolve_predictor("dgcn", SKELETON)  # its statistics only: nothing is held
    paths = bvh_paths(git_dir, commit)[: args.limit]
    rows_by_stem, takes = {}, []
    started = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="training_set_") as work:
        for i, path in enumerate(paths):
            try:
                data = corpus_build.git_blob(git_dir, commit, path)
            except FileNotFoundError:  # a blob over the fetch limit
                takes.append({"path": path, "left_out": "not in the mirror"})
                continue
            digest = corpus_build.sha256(data)
            entry = {"path": path, "sha256": digest}
            reason = held_out_reason(path, digest, corpus_paths, corpus_hashes)
            if reason is None:
                local = Path(work) / Path(path).name
                local.write_bytes(data)
                try:
                    rows, fps, frames = read_take(local, predictor)
                except (mapping.MappingError, ValueError, RuntimeError) as error:
                    reason = f"not read: {error}".splitlines()[0]
                else:
                    rows_by_stem[Path(path).stem] = rows
                    entry.update(fps=round(fps, 3), frames=frames, rows=len(rows))
                local.unlink()
            if reason:
                entry["left_out"] = reason
            takes.append(entry)
            if (i + 1) % 250 == 0:
                print(f"{i + 1}/{len(paths)} takes, {time.monotonic() - started:.0f} s",
                      file=sys.stderr)
    args.out.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(args.out / "rows.npz", **rows_by_stem)
    used = [t for t in takes if "rows" in t]
    manifest = {
        "about": "Bandai Namco takes read through the add-on into H3.6M-skeleton rows at "
                 "25 Hz (benchmarks/training_set.py); rows.npz holds one array per used take",
        "source": SOURCE, "commit": commit, "licence": LICENCE, "skeleton": SKELETON,
        "rate_hz": ROW_RATE_HZ[SKELETON],
        "summary": {
            "takes_listed": len(takes), "takes_used": len(used),
            "rows": int(sum(t["rows"] for t in used)),
            "source_frames": int(sum(t["frames"] for t in used)),
            "held_out": sum("held out" in t.get("left_out", "") for t in takes),
            "not_read": sum("not read" in t.get("left_out", "") for t in takes),
            "not_in_mirror": sum(t.get("left_out") == "not in the mirror" for t in takes),
            "build_seconds": round(time.monotonic() - started),
        },
        "takes": takes,
    }
    text = json.dumps(manifest, indent=1) + "\n"
    (args.out / "manifest.json").write_text(text)
    if args.limit is None:
        COMMITTED_MANIFEST.write_text(text)
    print(json.dumps(manifest["summary"]), file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
