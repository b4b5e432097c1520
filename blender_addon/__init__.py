"""Motion Continuation: continue an armature's take with a learned predictor.

The add-on is a thin Blender layer over ``motion_core`` (see docs/ARCHITECTURE.md).
Installed from the built zip, ``motion_core``'s torch-free part sits in
``vendor/`` beside this file and is put on ``sys.path`` only when no
``motion_core`` is importable already (a development checkout).
"""

import importlib.util
import sys
from pathlib import Path

bl_info = {
    "name": "Motion Continuation",
    "author": "Motion Continuation developers",
    "version": (0, 1, 0),
    "blender": (4, 2, 0),
    "location": "3D Viewport > Sidebar > Motion",
    "description": "Continue an armature's take with a learned motion predictor",
    "category": "Animation",
}

_VENDOR = Path(__file__).resolve().parent / "vendor"
if importlib.util.find_spec("motion_core") is None and _VENDOR.is_dir():
    sys.path.insert(0, str(_VENDOR))


def _modules():
    # Imported here, not at the top: the core modules (rig, mapping, session) must
    # import without registering anything, for the batch command line and tests.
    from . import operators, overlay, panels, preferences, preview, properties

    return (preferences, properties, operators, panels, overlay, preview)


def register():
    for module in _modules():
        module.register()


def unregister():
    for module in reversed(_modules()):
        module.unregister()
