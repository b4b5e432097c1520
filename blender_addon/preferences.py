"""Add-on preferences: default model, a folder of the user's own weights, the runtime."""

import zlib
from pathlib import Path

import bpy
import numpy as np

from motion_core.continuation import MODEL_FAMILIES

ADDON_ID = __package__  # "motion_continuation", or bl_ext.<repo>.motion_continuation


def get(context=None):
    """This add-on's preferences, or None where it runs unregistered (tests, batch)."""
    context = context or bpy.context
    addon = context.preferences.addons.get(ADDON_ID)
    return addon.preferences if addon else None


def extra_weights_folders(context=None) -> list[Path]:
    prefs = get(context)
    folder = bpy.path.abspath(prefs.weights_folder) if prefs and prefs.weights_folder else ""
    return [Path(folder)] if folder and Path(folder).is_dir() else []


# (path, mtime, size) -> why the file is left out of the menus, None where it loads
_checked: dict[tuple[str, int, int], str | None] = {}
# Blender needs dynamic enum items kept alive: one list per menu.
_items: dict[str, list[tuple[str, str, str, int]]] = {"preferences": [], "scene": []}


FAMILIES = [
    *((key, label, f"{text}, for the rig's skeleton")
      for key, (label, text) in MODEL_FAMILIES.items()),
    ("zero-velocity", "Zero velocity", "Hold the last pose (baseline)"),
    ("constant-velocity", "Constant velocity", "Keep every joint turning as it was (baseline)"),
]


def weights_in_folders(folders) -> tuple[list[Path], dict[str, str]]:
    """The weights files in ``folders`` that load (for the menus) and why each other
    ``.npz`` is left out (file name -> reason); each file version is read once."""
    from motion_core.runtime.weights import WeightsError, load_weights

    names, refused = [], {}
    for folder in folders:
        for path in sorted(folder.glob("*.npz")):
            try:
                stat = path.stat()
            except OSError as error:  # removed since the listing, or a broken link
                refused[path.name] = f"cannot be read ({error.strerror})"
                continue
            key = (str(path), stat.st_mtime_ns, stat.st_size)
            if key not in _checked:
                try:
                    load_weights(path)
                    _checked[key] = None
                except WeightsError as error:
                    _checked[key] = error.problem
            if _checked[key] is None:
                names.append(path)
            else:
                refused[path.name] = _checked[key]
    return names, refused


def user_models(context=None) -> list[Path]:
    """Weights files in the extra folder that load (a damaged or foreign .npz is left out)."""
    return weights_in_folders(extra_weights_folders(context))[0]


def _all_models(context, first: str) -> list[tuple[str, str, str, int]]:
    """Menu items with stable numbers (Blender stores the number): ``first`` gets 0,
    which is what a property that was never set reads as. A user's file is chosen by its
    path, so one named like a shipped model (``dgcn.npz``) runs itself and has its own id."""
    named = FAMILIES + [(str(path), f"{path.stem} (your file)", f"Your weights file {path}")
                        for path in user_models(context)]
    number = {name: 1 + zlib.crc32(name.encode()) % 1_000_000 for name, _, _ in named}
    number[first] = 0
    return [(name, label, text, number[name]) for name, label, text in named]


def preference_model_items(self, context):
    _items["preferences"][:] = _all_models(context, FAMILIES[0][0])
    return _items["preferences"]


def model_items(self, context):
    """The scene's model menu; a scene that never chose a model gets the preferred one."""
    prefs = get(context)
    preferred = prefs.default_model if prefs is not None and prefs.default_model else FAMILIES[0][0]
    _items["scene"][:] = _all_models(context, preferred)
    return _items["scene"]


class MotionPreferences(bpy.types.AddonPreferences):
    bl_idname = ADDON_ID

    default_model: bpy.props.EnumProperty(
        name="Default model",
        items=preference_model_items,
        description="The model a new scene starts with",
    )
    weights_folder: bpy.props.StringProperty(
        name="Extra weights folder",
        subtype="DIR_PATH",
        description="Weights files (.npz) found here are listed in the model menu once they load",
    )

    def draw(self, context):
        layout = self.layout
        layout.prop(self, "default_model")
        layout.prop(self, "weights_folder")
        for file_name, reason in weights_in_folders(extra_weights_folders(context))[1].items():
            layout.label(text=f"{file_name} is left out: {reason}", icon="ERROR")
        layout.label(text=f"Runtime: numpy {np.__version__} (torch-free)", icon="INFO")


def register():
    bpy.utils.register_class(MotionPreferences)


def unregister():
    bpy.utils.unregister_class(MotionPreferences)
