"""Headless batch, rendered comparisons, safety, and the built zip installed into bpy."""

import json
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from motion_cli import batch, render  # noqa: E402
from motion_core import datasets  # noqa: E402
from motion_core.root_motion import rows_to_absolute  # noqa: E402
from motion_core.runtime.weights import load_weights  # noqa: E402
from motion_core.sample_takes import walk_cycle  # noqa: E402
from motion_core.skeleton import CMU, H36M  # noqa: E402
from sample_rigs.bvh import write_bvh  # noqa: E402
from sample_rigs.rigs import build_rig, key_take  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def walk_blend(path: Path, text_on_load: str | None = None) -> Path:
    """A .blend holding a generated rig with a generated walk (and optionally a text
    block registered to run when the file is loaded)."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.fps = 25
    obj = build_rig("h36m", name="Walker")
    key_take(obj, rows_to_absolute(walk_cycle(H36M, 5.0), H36M), action_name="walk")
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
    for name, skeleton in (("walker", "h36m"), ("cmu_walk", "cmu"), ("eating_2", "h36m")):
        errors = json.loads((out / name / "errors.json").read_text())
        assert errors["skeleton"] == skeleton and len(errors["model_error_mm"]) == 10
        assert len(errors["frames"]) == len(errors["zero_velocity_error_scene"]) == 10
        assert errors["frames"][0] > errors["cut_frame"]
        assert (out / name / "result.blend").is_file() and (out / name / "errors.svg").is_file()
    assert "| cmu_walk.bvh | ok |" in (out / "summary.md").read_text()


def test_scripts_in_a_blend_never_run(tmp_path):
    marker = tmp_path / "ran.txt"
    blend = walk_blend(tmp_path / "trap.blend", f"open({str(marker)!r}, 'w').write('ran')\n")
    assert batch.main([str(blend), "--out", str(tmp_path / "out"), "--model", "zero-velocity",
                       "--horizon", "0.2", "--no-render"]) == 0  # fmt: skip
    assert not marker.exists()
    assert not bpy.context.preferences.filepaths.use_scripts_auto_execute


def test_rendered_comparison_shows_prediction_and_ghost(tmp_path):
    blend = walk_blend(tmp_path / "walker.blend")
    out = tmp_path / "out"
    assert (
        batch.main(
            [str(blend), "--out", str(out), "--model", "constant-velocity", "--horizon", "0.4"]
        )
        == 0
    )
    strip = out / "walker" / "strip.png"
    video = out / "walker" / "comparison.mp4"
    assert video.is_file() and video.stat().st_size > 1000
    image = bpy.data.images.load(str(strip))
    pixels = np.empty(image.size[0] * image.size[1] * 4, dtype=np.float32)
    image.pixels.foreach_get(pixels)
    pixels = pixels.reshape(image.size[1], image.size[0], 4)
    assert render.colour_share(pixels, render.PREDICTION_COLOR) > 0.003
    assert render.colour_share(pixels, render.GHOST_COLOR) > 0.003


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
from sample_rigs.rigs import build_rig, key_take
from motion_core.root_motion import rows_to_absolute
from motion_core.sample_takes import walk_cycle
from motion_core.skeleton import H36M
scene = bpy.context.scene
scene.render.fps = 25
obj = build_rig("h36m", name="Walker")
key_take(obj, rows_to_absolute(walk_cycle(H36M, 4.0), H36M), action_name="walk")
bpy.context.view_layer.objects.active = obj
scene.frame_set(60)
scene.motion_continuation.model = "zero-velocity"
assert bpy.ops.motion.continue_motion() == {{"FINISHED"}}
assert obj.animation_data.action.name == "walk.continued"
# Preferences: the default model, and valid weights files of the extra folder in the menu.
import os, tempfile
import numpy as np
from motion_core.runtime.weights import save_weights
folder = tempfile.mkdtemp()
save_weights(os.path.join(folder, "mine.npz"), name="mine", model="dgcn", config={{"nodes": 2}},
             skeleton="h36m", input_frames=10, output_frames=10, mean=np.zeros(99),
             std=np.ones(99), used_dims=np.arange(54), params={{"w": np.zeros((2, 2))}})
open(os.path.join(folder, "broken.npz"), "wb").write(b"not weights")
prefs = bpy.context.preferences.addons[name].preferences
prefs.weights_folder = folder
prefs.default_model = "dgcn"
fresh = bpy.data.scenes.new("Fresh")
assert fresh.motion_continuation.model == "dgcn", fresh.motion_continuation.model
fresh.motion_continuation.model = "mine"
try:
    fresh.motion_continuation.model = "broken"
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


def test_demo_continues_the_generated_walk(tmp_path, capsys):
    from motion_cli import demo

    assert demo.main(["--out", str(tmp_path), "--no-render"]) == 0
    printed = capsys.readouterr().out
    assert "| zero-velocity |" in printed and "1000 ms" in printed
    errors = json.loads((tmp_path / "walk" / "errors.json").read_text())
    assert errors["cut_frame"] == 101 and len(errors["model_error_mm"]) == 25
    assert (tmp_path / "walk.blend").is_file() and (tmp_path / "walk" / "result.blend").is_file()
