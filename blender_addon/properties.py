"""The scene's Continue Motion settings (what the panel and the operator share)."""

import bpy

from motion_core.continuation import (
    LONG_METHODS,
    MAX_BLEND_SECONDS,
    MAX_HORIZON_SECONDS,
    MAX_VARIATIONS,
    ContinuationSettings,
)

from . import preferences

ROOT_ITEMS = [
    ("continue", "Continue",
     "Travel as the planted feet push, turning at the observed rate; feet on the ground "
     "stay where they land"),
    ("in_place", "In place", "Keep the root where it is at the cut"),
]
HORIZON_UNITS = [("SECONDS", "Seconds", ""), ("FRAMES", "Frames", "")]
SKELETON_ITEMS = [
    ("AUTO", "By the mapping", "The skeleton the bone names map to"),
    ("h36m", "Human3.6M", "32-joint Human3.6M skeleton"),
    ("cmu", "CMU", "38-joint CMU skeleton"),
]


def _preview_toggled(settings, context) -> None:
    from . import preview  # imported when used: the preview module needs the session

    preview.toggled(settings, context)


class MotionSettings(bpy.types.PropertyGroup):
    model: bpy.props.EnumProperty(name="Model", items=preferences.model_items)
    skeleton: bpy.props.EnumProperty(name="Skeleton", items=SKELETON_ITEMS, default="AUTO")
    use_current_frame: bpy.props.BoolProperty(
        name="Cut at current frame", default=True, description="Cut where the playhead is"
    )
    cut_frame: bpy.props.IntProperty(name="Cut frame", default=1, description="Last observed frame")
    horizon: bpy.props.FloatProperty(
        name="Horizon", default=1.0, min=0.01, max=MAX_HORIZON_SECONDS, soft_max=10.0,
        description="How far to predict; past about 1 s only a take that repeats keeps its pace",
    )
    # Its own property: a bound in seconds must not clamp a count of frames.
    horizon_frames: bpy.props.IntProperty(
        name="Horizon", default=25, min=1, soft_max=250,
        description="How many scene frames to predict (at most 60 s of them)",
    )
    horizon_unit: bpy.props.EnumProperty(name="Unit", items=HORIZON_UNITS, default="SECONDS")
    root_motion: bpy.props.EnumProperty(name="Root motion", items=ROOT_ITEMS, default="continue")
    blend_seconds: bpy.props.FloatProperty(
        name="Seam blend", default=0.12, min=0.0, max=MAX_BLEND_SECONDS, unit="TIME_ABSOLUTE",
        description="How long the prediction eases in from the observed motion",
    )
    long_method: bpy.props.EnumProperty(
        name="After the model's lead", items=[(key, key.replace("-", " ").capitalize(), text)
                                for key, text in LONG_METHODS.items()],
        default="history",
        description="How a continuation goes on past the model's first moments",
    )
    remove_drift: bpy.props.BoolProperty(
        name="Remove model drift", default=True,
        description="Take away what the model would do with a motionless take (its pull "
        "towards the poses it was trained on): takes from elsewhere stay themselves",
    )
    self_check: bpy.props.BoolProperty(
        name="Check on the take", default=True,
        description="Before predicting, let the model continue a few earlier moments of "
        "the take and trust its prediction only as far, and settle there only as soon, as it "
        "beat holding the pose there (no further where trusting it less did about as well)",
    )
    variations: bpy.props.IntProperty(
        name="Variations", default=1, min=1, max=MAX_VARIATIONS,
        description="How many different continuations to make (each its own action; the "
        "first is the default one, the others play on from other moments of the take that "
        "resemble the cut, after the model's first second). Apply keeps the one playing",
    )
    pad_history: bpy.props.BoolProperty(
        name="Pad short history", default=False,
        description="When the take is shorter than the model needs, repeat its first pose (warns)",
    )
    live_preview: bpy.props.BoolProperty(
        name="Live preview", default=False, update=_preview_toggled,
        description="While on, draw the continuation from the playhead as you scrub or edit "
        "keys (nothing is keyed; Continue Motion writes what it shows)",
    )
    show_error_lines: bpy.props.BoolProperty(
        name="Error lines", default=False,
        description="Draw a line from each predicted joint to the true one in the viewport",
    )

    def cut(self, scene) -> int:
        return scene.frame_current if self.use_current_frame else self.cut_frame

    def horizon_seconds(self, scene) -> float:
        if self.horizon_unit == "SECONDS":
            return self.horizon
        return self.horizon_frames * scene.render.fps_base / scene.render.fps

    def continuation_settings(self, scene) -> ContinuationSettings:
        """The one settings value the core takes; raises ContinuationError if unusable."""
        return ContinuationSettings(
            model=self.model, cut_frame=self.cut(scene),
            horizon_seconds=self.horizon_seconds(scene), root_motion=self.root_motion,
            blend_seconds=self.blend_seconds, skeleton=self.skeleton,
            pad_history=self.pad_history, long_method=self.long_method,
            remove_drift=self.remove_drift, self_check=self.self_check,
            variations=self.variations,
        )


def register():
    bpy.utils.register_class(MotionSettings)
    bpy.types.Scene.motion_continuation = bpy.props.PointerProperty(type=MotionSettings)


def unregister():
    del bpy.types.Scene.motion_continuation
    bpy.utils.unregister_class(MotionSettings)
