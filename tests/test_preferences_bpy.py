"""The add-on's extra weights folder: files that do not load are left out of the model
menus, with the reason shown in the preferences, and the menus keep working."""

import shutil
from dataclasses import replace
from types import SimpleNamespace

import pytest

bpy = pytest.importorskip("bpy")

import addon_utils  # noqa: E402

from blender_addon import preferences, session  # noqa: E402
from motion_core import runtime  # noqa: E402
from motion_core.root_motion import rows_to_absolute  # noqa: E402
from motion_core.sample_takes import walk_cycle  # noqa: E402
from motion_core.skeleton import H36M  # noqa: E402
from sample_rigs.rigs import build_rig, key_take  # noqa: E402


class _RecordingLayout:
    """Stands in for a panel's layout: keeps what draw() shows."""

    def __init__(self):
        self.labels = []

    def prop(self, *args, **kwargs):
        pass

    def label(self, text="", icon="NONE"):
        self.labels.append((text, icon))


@pytest.fixture
def extra_folder(tmp_path):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    addon_utils.enable(preferences.ADDON_ID, default_set=True)
    prefs = preferences.get()
    prefs.weights_folder = str(tmp_path)
    yield tmp_path
    addon_utils.disable(preferences.ADDON_ID, default_set=True)


def test_bad_files_in_the_extra_folder_are_left_out_with_their_reasons(extra_folder):
    shipped = runtime.SHIPPED_WEIGHTS / "dgcn-h36m.npz"
    if not shipped.is_file():
        pytest.skip("no shipped dgcn-h36m weights in motion_core/weights yet")
    good = extra_folder / "mine.npz"
    shutil.copy(shipped, good)
    (extra_folder / "truncated.npz").write_bytes(good.read_bytes()[:5000])
    (extra_folder / "garbage.npz").write_bytes(b"PK\x03\x04 not really a zip")
    (extra_folder / "folder.npz").mkdir()
    (extra_folder / "dangling.npz").symlink_to(extra_folder / "gone.npz")

    names = [item[0] for item in preferences.model_items(None, bpy.context)]
    assert str(good) in names
    assert not {"truncated", "garbage", "folder", "dangling"} & set(names)
    assert names[: len(preferences.FAMILIES)] == [f[0] for f in preferences.FAMILIES]

    loadable, refused = preferences.weights_in_folders(preferences.extra_weights_folders())
    assert loadable == [good]
    assert set(refused) == {"truncated.npz", "garbage.npz", "folder.npz", "dangling.npz"}
    assert "end record" in refused["truncated.npz"]
    assert "no such file" in refused["folder.npz"]

    layout = _RecordingLayout()
    preferences.MotionPreferences.draw(SimpleNamespace(layout=layout), bpy.context)
    shown = [text for text, icon in layout.labels if icon == "ERROR"]
    assert len(shown) == 4
    assert any(text.startswith("garbage.npz is left out: ") for text in shown)


def test_user_weights_named_like_shipped_models_run_themselves(extra_folder):
    shipped = runtime.SHIPPED_WEIGHTS / "cha-h36m.npz"
    if not shipped.is_file():
        pytest.skip("no shipped cha-h36m weights in motion_core/weights yet")
    # The user's "dgcn-h36m" and "dgcn" are really a CHA model: that must run, not DGCN.
    for name in ("dgcn-h36m.npz", "dgcn.npz"):
        shutil.copy(shipped, extra_folder / name)
    items = preferences.model_items(None, bpy.context)
    ids, numbers = [item[0] for item in items], [item[3] for item in items]
    assert len(set(ids)) == len(ids) and len(set(numbers)) == len(numbers)
    mine = next(item for item in items if item[0] == str(extra_folder / "dgcn.npz"))
    assert mine[1] == "dgcn (your file)"
    bpy.context.scene.motion_continuation.model = mine[0]
    obj = build_rig("h36m", name="Walker")
    key_take(obj, rows_to_absolute(walk_cycle(H36M, 5.0), H36M), action_name="walk")
    settings = bpy.context.scene.motion_continuation.continuation_settings(bpy.context.scene)
    plan = session.prepare(obj, bpy.context.scene, replace(settings, cut_frame=76))
    assert plan.predictor.name == runtime.load(shipped).name != runtime.load("dgcn-h36m").name
