"""Rebuild ``corpus/`` (real public takes and rigs) from the mirrors of their repositories.

    .venv/bin/python benchmarks/corpus/build.py [--mirrors DIR] [--corpus DIR] [--takes ID...]
    .venv/bin/python benchmarks/corpus/build.py --record   # fill in a new entry's hashes

``manifest.json`` beside this script names every take: the repository
(``github:owner/name``), the commit and path of the file, its licence as the
repository states it, its frame rate, action and bone-naming family. Each file
is read with ``git show COMMIT:PATH`` from the bare mirror
``MIRRORS/owner+name/repo`` (the search tool's ``fetch`` makes these) and its
sha256 checked. BVH files are stored as they are. glTF and FBX files are
converted with Blender's bundled importers into a ``.blend`` holding the
armature, its skinned meshes and one action:

* ``gltf``: import at the clip's own key rate, keep the named animation, drop
  the others (and their NLA tracks); game clips are short cycles, so the clip
  is keyed ``repeat`` times back to back (its closing key is its opening pose).
* ``mixamo-fbx``: import the skinned Mixamo character and a "without skin"
  animation file of the same skeleton, give the animation's action to the
  character's armature and delete the animation's own armature.

Blender does not write the same bytes twice for one scene, so a converted take
is checked by ``blend_content_sha256``: a hash of its bones' rest matrices, its
action's keys and its skinned meshes' vertex counts, read back from the saved
file. The files are kept locally only (``corpus/`` is git-ignored). Mirrors
that are missing, or lack the recorded commit, are listed with the ``fetch``
source a session needs; the exit status is 1 if anything is missing or differs.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import bpy
import numpy as np

from blender_addon import actions

MANIFEST = Path(__file__).with_name("manifest.json")
ROOT = Path(__file__).resolve().parents[2]
DEFAULT_MIRRORS = Path("/work/.mirror")
DEFAULT_CORPUS = ROOT / "corpus"


def load_manifest(path: Path = MANIFEST) -> dict:
    """The manifest: ``{"about": {field: meaning}, "takes": [take, ...]}``."""
    return json.loads(path.read_text())


def mirror_git_dir(mirrors: Path, source: str) -> Path:
    """``github:owner/name`` -> the bare git directory ``fetch`` made for it."""
    owner, name = source.removeprefix("github:").split("/")
    return mirrors / f"{owner}+{name}" / "repo"


def has_commit(git_dir: Path, commit: str) -> bool:
    if not git_dir.is_dir():
        return False
    check = ["git", "--git-dir", str(git_dir), "cat-file", "-e", f"{commit}^{{commit}}"]
    return subprocess.run(check, capture_output=True).returncode == 0


def head_commit(git_dir: Path) -> str:
    command = ["git", "--git-dir", str(git_dir), "rev-parse", "HEAD"]
    return subprocess.run(command, capture_output=True, text=True, check=True).stdout.strip()


def git_blob(git_dir: Path, commit: str, path: str) -> bytes:
    command = ["git", "--git-dir", str(git_dir), "show", f"{commit}:{path}"]
    result = subprocess.run(command, capture_output=True)
    if result.returncode != 0:
        raise FileNotFoundError(f"{path} at {commit[:10]}: {result.stderr.decode().strip()}")
    return result.stdout


def sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def stored_name(take: dict) -> str:
    return f"{take['id']}.{take['format']}"


# ---- conversions (bpy) -------------------------------------------------------------
def _empty_scene(fps: int) -> bpy.types.Scene:
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.fps, scene.render.fps_base = fps, 1.0
    return scene


def _armature_with_action(objects) -> bpy.types.Object:
    found = [o for o in objects if o.type == "ARMATURE" and o.animation_data]
    if len(found) != 1:
        raise ValueError(f"expected one animated armature, found {[o.name for o in found]}")
    return found[0]


def repeat_cycle(action: bpy.types.Action, obj: bpy.types.Object, times: int) -> None:
    """Key ``times`` back-to-back copies of a cyclic clip into ``action``: each copy
    after the first drops its opening key, which the previous copy's closing key holds."""
    start, end = actions.frame_range(action)
    period = end - start
    for curve in actions.fcurves_of(action, obj):
        keys = actions.read_keys(curve)
        later = {name: values[keys["co"][:, 0] > start + 1e-4] for name, values in keys.items()}
        copies = [keys]
        for k in range(1, times):
            shifted = {name: values.copy() for name, values in later.items()}
            for name in ("co", "handle_left", "handle_right"):
                shifted[name][:, 0] += k * period
            copies.append(shifted)
        actions.write_keys(
            curve, {name: np.concatenate([c[name] for c in copies]) for name in keys}
        )


def _keep_only(obj: bpy.types.Object, action: bpy.types.Action) -> None:
    """``obj`` plays ``action`` alone: no NLA tracks, no other actions in the file."""
    animation = obj.animation_data
    for track in list(animation.nla_tracks):
        animation.nla_tracks.remove(track)
    actions.assign(obj, action)
    for other in list(bpy.data.actions):
        if other != action:
            bpy.data.actions.remove(other)


def _finish_scene(scene: bpy.types.Scene, action: bpy.types.Action, name: str) -> None:
    action.name = name
    start, end = actions.frame_range(action)
    scene.frame_start, scene.frame_end = int(start), int(np.ceil(end))
    scene.frame_set(int(start))


def convert_gltf(source: Path, conversion: dict, name: str) -> None:
    """A glTF/GLB file -> the current scene: its armature playing one (repeated) clip."""
    scene = _empty_scene(conversion["scene_fps"])
    bpy.ops.import_scene.gltf(filepath=str(source))
    obj = _armature_with_action(scene.objects)
    action = bpy.data.actions.get(conversion["animation"])
    if action is None:
        raise ValueError(
            f"{source.name} has no animation {conversion['animation']!r}: "
            f"{sorted(a.name for a in bpy.data.actions)}"
        )
    _keep_only(obj, action)
    repeat_cycle(action, obj, conversion["repeat"])
    _finish_scene(scene, action, name)


def convert_mixamo_fbx(animation: Path, character: Path, conversion: dict, name: str) -> None:
    """A skinned Mixamo character plus a "without skin" animation of its skeleton ->
    the current scene: the character's armature playing the animation. The take is
    the character's own playback (the animation's skeleton may have other proportions:
    its local rotations and the hips' keys are played on the character's bones)."""
    scene = _empty_scene(conversion["scene_fps"])
    bpy.ops.import_scene.fbx(filepath=str(character))
    rig = next(o for o in scene.objects if o.type == "ARMATURE")
    own_actions = set(bpy.data.actions)
    before = set(scene.objects)
    bpy.ops.import_scene.fbx(filepath=str(animation))
    imported = set(scene.objects) - before
    player = _armature_with_action(imported)
    action = player.animation_data.action
    unmatched = {b.name for b in rig.data.bones} ^ {b.name for b in player.data.bones}
    if unmatched:
        raise ValueError(f"{animation.name} and {character.name} differ in {sorted(unmatched)}")
    actions.assign(rig, action, slot_from=getattr(player.animation_data, "action_slot", None))
    for obj in imported:
        data = obj.data
        bpy.data.objects.remove(obj)
        if data is not None and data.users == 0:
            bpy.data.armatures.remove(data)
    for old in own_actions:
        bpy.data.actions.remove(old)
    scene.render.fps, scene.render.fps_base = conversion["scene_fps"], 1.0  # the importer sets it
    _finish_scene(scene, action, name)


def content_fingerprint(obj: bpy.types.Object) -> str:
    """sha256 of what a converted take holds: bone names and rest matrices, every key of
    the armature's action, the vertex counts of the meshes it deforms."""
    digest = hashlib.sha256()

    def add(values) -> None:
        digest.update(np.ascontiguousarray(np.round(np.asarray(values, float), 4) + 0.0).tobytes())

    for bone in obj.data.bones:
        digest.update(bone.name.encode())
        add(bone.matrix_local)
    action = obj.animation_data.action
    for curve in sorted(
        actions.fcurves_of(action, obj), key=lambda c: (c.data_path, c.array_index)
    ):
        digest.update(f"{curve.data_path}[{curve.array_index}]".encode())
        add(actions.read_keys(curve)["co"])
    skinned = sorted(
        len(o.data.vertices)
        for o in bpy.data.objects
        if o.type == "MESH" and any(m.type == "ARMATURE" and m.object == obj for m in o.modifiers)
    )
    add(skinned)
    return digest.hexdigest()


def saved_content(path: Path) -> tuple[str, float]:
    """A saved .blend -> (its content fingerprint, its take's length in seconds)."""
    bpy.ops.wm.open_mainfile(filepath=str(path), load_ui=False, use_scripts=False)
    scene = bpy.context.scene
    obj = _armature_with_action(scene.objects)
    start, end = actions.frame_range(obj.animation_data.action)
    return content_fingerprint(obj), round(
        (end - start) * scene.render.fps_base / scene.render.fps, 3
    )


def bvh_timing(data: bytes) -> tuple[float, float]:
    """A BVH file's (frame rate, length in seconds) from its MOTION header."""
    header = data[data.index(b"MOTION") :].split(b"\n", 3)
    frames = int(header[1].split(b":")[1])
    frame_time = float(header[2].split(b":")[1])
    return round(1.0 / frame_time, 3), round((frames - 1) * frame_time, 3)


# ---- one take ----------------------------------------------------------------------
def build_take(take: dict, mirrors: Path, corpus: Path, record: bool) -> list[str]:
    """Write one take into ``corpus``; -> the problems found (empty when it checks out)."""
    git_dir = mirror_git_dir(mirrors, take["source"])
    if record and "commit" not in take:
        take["commit"] = head_commit(git_dir)
    data = git_blob(git_dir, take["commit"], take["path"])
    target = corpus / stored_name(take)
    if take["format"] == "bvh":
        problems = _checked(take, "sha256", sha256(data), record)
        if record:
            take["fps"], take["seconds"] = bvh_timing(data)
        if not problems:
            target.write_bytes(data)
        return problems
    problems = _checked(take, "source_sha256", sha256(data), record)
    conversion = take["conversion"]
    with tempfile.TemporaryDirectory() as work:
        source = Path(work) / Path(take["path"]).name
        source.write_bytes(data)
        if conversion["kind"] == "gltf":
            convert_gltf(source, conversion, take["id"])
        elif conversion["kind"] == "mixamo-fbx":
            character = git_blob(git_dir, take["commit"], conversion["character"])
            problems += _checked(conversion, "character_sha256", sha256(character), record)
            character_file = Path(work) / Path(conversion["character"]).name
            character_file.write_bytes(character)
            convert_mixamo_fbx(source, character_file, conversion, take["id"])
        else:
            raise ValueError(f"{take['id']}: unknown conversion {conversion['kind']!r}")
    bpy.context.preferences.filepaths.save_version = 0  # no .blend1 backups in corpus/
    bpy.ops.wm.save_as_mainfile(filepath=str(target))
    fingerprint, seconds = saved_content(target)
    if record:
        take["seconds"] = seconds
    return problems + _checked(take, "blend_content_sha256", fingerprint, record)


def _checked(entry: dict, key: str, value: str, record: bool) -> list[str]:
    if record:
        entry[key] = value
        return []
    return [] if entry.get(key) == value else [f"{key} is {value}, manifest says {entry.get(key)}"]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--mirrors", type=Path, default=DEFAULT_MIRRORS)
    parser.add_argument("--corpus", type=Path, default=DEFAULT_CORPUS)
    parser.add_argument("--takes", nargs="+", help="only these take ids")
    parser.add_argument(
        "--record", action="store_true", help="write the hashes found into the manifest"
    )
    args = parser.parse_args(argv)
    manifest = load_manifest()
    takes = manifest["takes"]
    chosen = [t for t in takes if not args.takes or t["id"] in args.takes]
    if args.takes and len(chosen) != len(set(args.takes)):
        known = {t["id"] for t in takes}
        parser.error(f"unknown take ids {sorted(set(args.takes) - known)}")
    missing = sorted(
        {
            t["source"]
            for t in chosen
            if not has_commit(mirror_git_dir(args.mirrors, t["source"]), t.get("commit", "HEAD"))
        }
    )
    args.corpus.mkdir(parents=True, exist_ok=True)
    failed = 0
    for take in chosen:
        if take["source"] in missing:
            print(f"{take['id']:28} MISSING MIRROR {take['source']}")
            continue
        try:
            problems = build_take(take, args.mirrors, args.corpus, args.record)
        except (FileNotFoundError, ValueError) as error:  # one bad take must not stop the rest
            problems = [str(error)]
        failed += bool(problems)
        state = "; ".join(problems) if problems else "ok"
        print(f"{take['id']:28} {stored_name(take):32} {state}", flush=True)
    if args.record:
        MANIFEST.write_text(json.dumps(manifest, indent=2, ensure_ascii=False) + "\n")
    if missing:
        print(
            f"\n{len(missing)} mirror(s) missing under {args.mirrors} (or without the recorded "
            "commit); fetch them with the search tool's fetch, then run this again:"
        )
        for source in missing:
            print(f"  fetch {source}")
    built = len(chosen) - failed - sum(t["source"] in missing for t in chosen)
    print(f"{built} of {len(chosen)} takes built and verified in {args.corpus}")
    return 1 if failed or missing else 0


if __name__ == "__main__":
    sys.exit(main())
