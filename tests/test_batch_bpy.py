"""Headless batch: inputs, failures, output folders, safety, and the built zip installed
into bpy. (The rendered comparison and the report: tests/test_render_bpy.py.)"""

import json
import subprocess
import sys
import zipfile
from html import escape
from pathlib import Path

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from helpers import walk_bvh  # noqa: E402

from blender_addon.actions import fcurves_of  # noqa: E402
from motion_cli import batch  # noqa: E402
from motion_core import datasets  # noqa: E402
from motion_core.root_motion import rows_to_absolute  # noqa: E402
from motion_core.runtime.weights import load_weights  # noqa: E402
from motion_core.skeleton import CMU  # noqa: E402
from sample_rigs.bvh import write_bvh  # noqa: E402
from sample_rigs.rigs import walking_rig  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def walk_blend(path: Path, text_on_load: str | None = None) -> Path:
    """A .blend holding a generated rig with a generated walk (and optionally a text
    block registered to run when the file is loaded)."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.fps = 25
    walking_rig(5.0)
    if text_on_load:
        text = bpy.data.texts.new("on_load.py")
        text.write(text_on_load)
        text.use_module = True  # Blender runs such blocks on load when auto-run is on
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    return path


def test_batch_runs_every_input_and_reports_failures(data_root, tmp_path):
    take = datasets.cmu_take("test", "walking", 1)
    bvh = tmp_path / "cmu_walk.bvh"
    write_bvh(bvh, rows_to_absolute(datasets.load_take(take, data_root)[:150], CMU), CMU)
    blend = walk_blend(tmp_path / "walker.blend")
    broken = tmp_path / "broken.txt"
    broken.write_text("1,2,3\n4,5,6\n")
    s5 = datasets.h36m_take(5, "eating", 2).path(data_root)
    out = tmp_path / "out"
    code = batch.main(
        [str(p) for p in (blend, broken, bvh, s5)]
        + ["--out", str(out), "--model", "constant-velocity", "--horizon", "0.4", "--no-render"]
    )
    assert code == 1  # one input failed; the others went on
    summary = json.loads((out / "summary.json").read_text())["inputs"]
    assert [row["status"] for row in summary] == ["ok", "failed", "ok", "ok"]
    assert "matches no skeleton" in summary[1]["error"]
    # A baseline brings no skeleton of its own: every rig maps to the default, H3.6M.
    for name in ("walker", "cmu_walk", "eating_2"):
        errors = json.loads((out / name / "errors.json").read_text())
        assert errors["skeleton"] == "h36m" and len(errors["model_error_mm"]) == 10  # 0.4 s
        zero = errors["baselines"]["zero-velocity"]
        assert len(errors["frames"]) == len(zero["error_scene"]) == 10
        assert errors["frames"][0] > errors["cut_frame"]
        for output in ("result.blend", "errors.svg", "errors.png"):
            assert (out / name / output).is_file()
        world = errors["world"]  # measured in world space, at 0.4 s only on a 0.4 s horizon
        assert world["cut_frame"] == errors["cut_frame"] and world["frames"] == 10
        assert world["model_travel_error_400ms"] >= 0 and world["model_travel_error_1s"] is None
    assert "| cmu_walk.bvh | ok |" in (out / "summary.md").read_text()
    # report.html shows each input's world-space figures, as errors.json has them.
    page = (out / "report.html").read_text()
    assert page.count("in world space (Blender's evaluated pose)") == 3
    walker = json.loads((out / "walker" / "errors.json").read_text())["world"]
    shown = f"<td>{walker['model_travel_error_400ms']:.2f}</td>"
    label = escape("travel error at 0.4 s (over the truth's travel)")
    assert f"<td>{label}</td>{shown}" in page


def test_scripts_in_a_blend_never_run(tmp_path):
    marker = tmp_path / "ran.txt"
    blend = walk_blend(tmp_path / "trap.blend", f"open({str(marker)!r}, 'w').write('ran')\n")
    assert batch.main([str(blend), "--out", str(tmp_path / "out"), "--model", "zero-velocity",
                       "--horizon", "0.2", "--no-render"]) == 0  # fmt: skip
    assert not marker.exists()
    assert not bpy.context.preferences.filepaths.use_scripts_auto_execute


@pytest.mark.slow
def test_built_zip_installs_runs_and_uninstalls(tmp_path):
    """Build the zip, install it as an extension into a fresh bpy in its own process
    (HOME in a temporary folder), enable it, continue a generated rig, remove it."""
    built = subprocess.run([sys.executable, str(ROOT / "build_addon.py"), "--out", str(tmp_path)],
                           capture_output=True, text=True, check=True)  # fmt: skip
    zip_path = next(tmp_path.glob("motion_continuation-*.zip"))
    assert "MB" in built.stdout
    packed = {Path(n).name for n in zipfile.ZipFile(zip_path).namelist() if "/weights/" in n}
    angle_models = {
        p.name
        for p in (ROOT / "motion_core" / "weights").glob("*.npz")
        if load_weights(p).space != "3d"
    }
    assert {n for n in packed if n.endswith(".npz")} == angle_models  # 3D models stay out
    assert {n for n in packed if n.endswith(".md")} == {
        n.replace(".npz", ".md") for n in angle_models
    }
    script = f"""
import sys
import zipfile
# Only the installed copy may provide motion_core: drop the checkout and its editable hook.
sys.path = [p for p in sys.path if p not in ("", {str(ROOT)!r}) and "__editable__" not in p]
sys.meta_path = [f for f in sys.meta_path if "editable" not in getattr(f, "__module__", "")]
import bpy
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.extensions.package_install_files(
    filepath={str(zip_path)!r}, repo="user_default", enable_on_install=True
)
import addon_utils
name = "bl_ext.user_default.motion_continuation"
assert addon_utils.check(name)[1], "not enabled"
import motion_core
assert "vendor" in motion_core.__file__, motion_core.__file__
sys.path.insert(0, {str(ROOT)!r})  # the sample rig generator only, for a take to continue
from sample_rigs.rigs import walking_rig
scene = bpy.context.scene
scene.render.fps = 25
obj = walking_rig(4.0)
bpy.context.view_layer.objects.active = obj
scene.frame_set(60)
scene.motion_continuation.model = "zero-velocity"
assert bpy.ops.motion.continue_motion() == {{"FINISHED"}}
assert obj.animation_data.action.name == "walk.continued"
# Preferences: the default model, and valid weights files of the extra folder in the menu.
import os, tempfile
from motion_core.runtime.weights import load_weights, save_weights
folder = tempfile.mkdtemp()
# A valid file of another name: the installed copy's own DGCN weights, saved again as "mine".
shipped = load_weights(os.path.join(os.path.dirname(motion_core.__file__), "weights",
                                    "dgcn-h36m.npz"))
meta = shipped.meta
save_weights(os.path.join(folder, "mine.npz"), name="mine", model=meta["model"],
             config=meta["config"], skeleton=meta["skeleton"], input_frames=meta["input_frames"],
             output_frames=meta["output_frames"], mean=shipped.mean, std=shipped.std,
             used_dims=shipped.used_dims, params=shipped.params, extra=meta["extra"],
             param_dtype=next(iter(shipped.params.values())).dtype)
open(os.path.join(folder, "broken.npz"), "wb").write(b"not weights")
prefs = bpy.context.preferences.addons[name].preferences
prefs.weights_folder = folder
prefs.default_model = "dgcn"
fresh = bpy.data.scenes.new("Fresh")
assert fresh.motion_continuation.model == "dgcn", fresh.motion_continuation.model
fresh.motion_continuation.model = os.path.join(folder, "mine.npz")  # a file is its path
try:
    fresh.motion_continuation.model = os.path.join(folder, "broken.npz")
    raise AssertionError("a broken weights file was offered")
except TypeError:
    pass
repos = [r.module for r in bpy.context.preferences.extensions.repos]
bpy.ops.extensions.package_uninstall(
    repo_index=repos.index("user_default"), pkg_id="motion_continuation"
)
assert not addon_utils.check(name)[1], "still enabled"
assert not hasattr(bpy.types, "MOTION_OT_continue_motion"), "operator still registered"
assert "motion_continuation" not in bpy.types.Scene.bl_rna.properties, "settings still registered"
print("INSTALL-OK")
"""
    home = tmp_path / "home"
    home.mkdir()
    env = {"HOME": str(home), "PATH": "/usr/bin:/bin"}
    result = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, env=env, timeout=300
    )
    assert "INSTALL-OK" in result.stdout, result.stdout[-3000:] + result.stderr[-3000:]


@pytest.mark.slow
def test_demo_continues_the_generated_walk(tmp_path, capsys):
    from motion_cli import demo

    assert demo.main(["--out", str(tmp_path), "--no-render"]) == 0
    printed = capsys.readouterr().out
    assert "| zero-velocity |" in printed and "1000 ms" in printed
    assert "| planted foot's speed (% of the truth's walking speed) |" in printed
    errors = json.loads((tmp_path / "walk" / "errors.json").read_text())
    assert errors["cut_frame"] == 101 and len(errors["model_error_mm"]) == 25
    assert (tmp_path / "walk.blend").is_file() and (tmp_path / "walk" / "result.blend").is_file()


def _strict_json(path: Path) -> dict:
    return json.loads(path.read_text(), parse_constant=lambda c: pytest.fail(f"{c} in {path}"))


def test_inputs_with_the_same_stem_get_their_own_folders(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    inputs = [walk_bvh(tmp_path / "a" / "walk.bvh"), walk_bvh(tmp_path / "b" / "walk.bvh", 3.0),
              walk_bvh(tmp_path / "walk.v1.bvh", 5.0)]
    out = tmp_path / "out"
    args = ["--out", str(out), "--model", "zero-velocity", "--horizon", "0.2", "--no-render"]
    assert batch.main([str(p) for p in inputs] + args) == 0
    summary = json.loads((out / "summary.json").read_text())["inputs"]
    assert [row["folder"] for row in summary] == ["a-walk", "b-walk", "walk.v1"]
    for row, path in zip(summary, inputs, strict=True):
        assert _strict_json(out / row["folder"] / "errors.json")["input"] == str(path)
    cuts = {row["cut_frame"] for row in summary}
    assert len(cuts) == 3  # three takes of different lengths, each its own result


def test_output_names_are_unique_readable_and_repeatable():
    paths = [Path("x/a/walk.bvh"), Path("y/a/walk.bvh"), Path("x/walk.blend"),
             Path("x/walk.bvh"), Path("x/walk.bvh"), Path("z/run 2.txt.gz")]
    names = batch.output_names(paths)
    assert names == batch.output_names(paths)
    assert len(set(names)) == len(names)
    assert names[:2] == ["x-a-walk", "y-a-walk"] and names[5] == "run_2"
    assert names[2] == "x-walk-blend" and names[3:5] == ["x-walk-bvh", "x-walk-bvh-2"]


def test_unreadable_inputs_fail_with_one_line_reasons(tmp_path, capsys):
    good = walk_bvh(tmp_path / "good.bvh")
    text = good.read_text()
    (tmp_path / "empty.bvh").write_text("")
    (tmp_path / "truncated.bvh").write_text(text[: len(text) * 2 // 3])
    (tmp_path / "headless.bvh").write_text(text[: text.index("MOTION")])
    (tmp_path / "notbvh.bvh").write_text("just some words\n")
    (tmp_path / "broken.blend").write_bytes(b"BLENDER-v300 and then nothing that makes sense")
    names = ["missing.bvh", "empty.bvh", "truncated.bvh", "headless.bvh", "notbvh.bvh",
             "broken.blend", "good.bvh"]
    out = tmp_path / "out"
    code = batch.main([str(tmp_path / n) for n in names]
                      + ["--out", str(out), "--model", "zero-velocity", "--no-render"])
    assert code == 1
    errors = [row.get("error") for row in json.loads((out / "summary.json").read_text())["inputs"]]
    expected = ["no such file", "empty", "truncated: the header declares 100 frames",
                "truncated: the file ends before its MOTION header", "not a BVH file",
                "Blender cannot open it", None]
    for error, words in zip(errors, expected, strict=True):
        assert (error is None) if words is None else (words in error and "\n" not in error)
    printed = capsys.readouterr()
    assert "Traceback" not in printed.err + printed.out


@pytest.mark.parametrize("kind", ["file", "inside a file", "unwritable"])
def test_an_unusable_out_folder_stops_before_any_work(tmp_path, capsys, kind):
    blocker = tmp_path / "taken"
    blocker.write_text("not a folder")
    out = {"file": blocker, "inside a file": blocker / "out",
           "unwritable": Path("/proc/motion_batch_out")}[kind]
    take = walk_bvh(tmp_path / "walk.bvh")
    assert batch.main([str(take), "--out", str(out), "--no-render"]) == 2
    printed = capsys.readouterr()
    assert "--out" in printed.err and "Traceback" not in printed.err
    assert "[1/1]" not in printed.out  # nothing was loaded or predicted
    assert blocker.read_text() == "not a folder"


def _world_pose(obj) -> np.ndarray:
    return np.array([np.array(obj.matrix_world @ b.matrix) for b in obj.pose.bones])


def test_a_long_bvh_is_read_only_around_the_cut_at_its_own_frames(tmp_path):
    long = walk_bvh(tmp_path / "long.bvh", 60.0)  # 1500 frames at 25 fps
    choice = batch.CutChoice(None, 0.5, 2.5, 1.0)
    obj, cut = batch.load_take(long, choice)
    first, last = obj.animation_data.action.frame_range
    assert cut == round(1 + 0.5 * 1499) and first >= cut - 2.5 * 25 - 3 and last <= cut + 25 + 3
    assert last - first < 100
    frames = [int(first), cut - 50, cut, cut + 25]
    trimmed = []
    for frame in frames:
        bpy.context.scene.frame_set(frame)
        trimmed.append(_world_pose(obj))
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_anim.bvh(filepath=str(long), update_scene_fps=True)
    whole = bpy.context.scene.objects["long"]
    assert whole.animation_data.action.frame_range[1] == 1500
    for frame, pose in zip(frames, trimmed, strict=True):
        bpy.context.scene.frame_set(frame)
        np.testing.assert_allclose(_world_pose(whole), pose, atol=1e-5)


def test_nan_keys_after_the_cut_give_null_errors_and_gaps(tmp_path):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.context.scene.render.fps = 25
    obj = walking_rig(5.0)
    action = obj.animation_data.action
    cut, spoilt = 75, [79, 80]  # keys at every frame from 1: key i is frame i + 1
    for curve in fcurves_of(action, obj):
        if "Hips" in curve.data_path and curve.data_path.endswith("location"):
            for frame in spoilt:
                curve.keyframe_points[frame - 1].co.y = float("nan")
            for key in curve.keyframe_points:
                key.interpolation = "LINEAR"
    bpy.ops.wm.save_as_mainfile(filepath=str(tmp_path / "spoilt.blend"))
    out = tmp_path / "out"
    args = ["--out", str(out), "--cut", str(cut), "--model", "constant-velocity", "--horizon",
            "0.4", "--no-render"]
    assert batch.main([str(tmp_path / "spoilt.blend"), *args]) == 0
    errors = _strict_json(out / "spoilt" / "errors.json")
    frames = np.array(errors["frames"])
    assert len(frames) == 10 and frames[0] == cut + 1
    missing = {int(f) for f, e in zip(frames, errors["model_error_mm"], strict=True) if e is None}
    assert missing and missing <= set(range(spoilt[0] - 1, spoilt[-1] + 2))
    zero = errors["baselines"]["zero-velocity"]["error_mm"]
    assert [e is None for e in zero] == [int(f) in missing for f in frames]
    assert "nan" not in (out / "spoilt" / "errors.svg").read_text().lower()
    row = json.loads((out / "summary.json").read_text())["inputs"][0]
    assert row["mean_error_mm"] is not None and any("NaN" in w for w in row["warnings"])


@pytest.mark.parametrize("fps", ["0", "-12.5", "nan"])
def test_a_video_rate_that_is_no_rate_is_refused_by_name(tmp_path, capsys, fps):
    with pytest.raises(SystemExit) as stopped:
        batch.main([str(tmp_path / "walk.bvh"), "--out", str(tmp_path / "out"),
                    "--video-fps", fps])
    assert stopped.value.code == 2 and "--video-fps must be a positive" in capsys.readouterr().err
