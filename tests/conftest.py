import os
import sys

import pytest

from motion_core.datasets import default_data_root

_EXIT_STATUS = pytest.StashKey[int]()


@pytest.fixture(scope="session")
def data_root():
    """The real data sets; tests that need them skip, saying why, where they are absent."""
    root = default_data_root()
    if root is None or not root.is_dir():
        pytest.skip(
            "../shared/data (or $MOTION_DATA) is absent: this test needs the real H3.6M/CMU files"
        )
    return root


@pytest.fixture
def scene():
    """A factory-fresh, empty Blender scene at 25 fps (bpy tests; the add-on not
    registered)."""
    import bpy

    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.fps, scene.render.fps_base = 25, 1.0
    return scene


@pytest.fixture
def addon_scene():
    """A factory-fresh Blender scene at 25 fps with the add-on registered (bpy tests)."""
    import bpy

    import blender_addon

    bpy.ops.wm.read_factory_settings(use_empty=True)
    blender_addon.register()
    scene = bpy.context.scene
    scene.render.fps, scene.render.fps_base = 25, 1.0
    yield scene
    blender_addon.unregister()


def pytest_collection_modifyitems(items):
    """Tests in ``*_bpy.py`` modules drive the real bpy module: mark them, so the
    Blender 4.2 environment can run exactly those (``pytest -m bpy``)."""
    for item in items:
        if item.path.stem.endswith("_bpy"):
            item.add_marker(pytest.mark.bpy)


def pytest_sessionfinish(session, exitstatus):
    session.config.stash[_EXIT_STATUS] = int(exitstatus)


def pytest_unconfigure(config):
    """bpy 4.2's module build can crash while the interpreter shuts down, after every
    test has run and been reported; leave straight away with pytest's own status."""
    bpy = sys.modules.get("bpy")
    if bpy is not None and bpy.app.version < (5, 0, 0) and _EXIT_STATUS in config.stash:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(config.stash[_EXIT_STATUS])
