import pytest

from motion_core.datasets import default_data_root


@pytest.fixture(scope="session")
def data_root():
    """The real data sets; tests that need them skip, saying why, where they are absent."""
    root = default_data_root()
    if root is None or not root.is_dir():
        pytest.skip(
            "../shared/data (or $MOTION_DATA) is absent: this test needs the real H3.6M/CMU files"
        )
    return root


def pytest_collection_modifyitems(items):
    """Tests in ``*_bpy.py`` modules drive the real bpy module: mark them, so the
    Blender 4.2 environment can run exactly those (``pytest -m bpy``)."""
    for item in items:
        if item.path.stem.endswith("_bpy"):
            item.add_marker(pytest.mark.bpy)
