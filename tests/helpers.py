"""What many tests share: running the add-on's operators as a user would.

The generated walking rig every Blender test continues is
:func:`sample_rigs.rigs.walking_rig`.
"""

import bpy

from sample_rigs.rigs import walking_rig


def selected_walker(scene, cut: int, seconds: float = 6.0):
    """The generated walking rig, active and selected, the playhead at ``cut``."""
    obj = walking_rig(seconds)
    bpy.context.view_layer.objects.active = obj
    obj.select_set(True)
    scene.frame_set(cut)
    return obj


def run_continue(scene, model="zero-velocity", horizon=1.0):
    """Continue Motion from the panel's settings, as the button runs it; -> its result set."""
    settings = scene.motion_continuation
    settings.model, settings.horizon = model, horizon
    return bpy.ops.motion.continue_motion()
