"""The sidebar panel (3D viewport > Sidebar > Motion) and its Bone Mapping sub-panel."""

import bpy

from motion_core.humanoid import AGREE, GUESS, NAMES, REQUIRED_JOINTS, STRUCTURE, summarize_levels
from motion_core.skeleton import get_skeleton

from . import mapping, preview, result_state, session

# How a joint's bone was decided, as an icon.
_LEVEL_ICONS = {AGREE: "CHECKMARK", STRUCTURE: "ARMATURE_DATA", NAMES: "SORTALPHA",
                GUESS: "QUESTION", mapping.USER: "HAND"}


def _panel_skeleton(obj, choice: str) -> str:
    """The skeleton the panels show: the one Continue Motion would use, else (while the
    rig maps to none) the menu's choice, Human3.6M for "By the mapping"."""
    try:
        return session.choose_skeleton(obj, choice)
    except session.ContinuationError:
        return "h36m" if choice == "AUTO" else choice


def _shown_mapping(obj, skeleton: str):
    """(joints, levels, notes, where from): the stored mapping, else the detected one
    (nothing is stored while drawing); raises MappingError, saying why, for neither."""
    stored = mapping.stored_mapping(obj.data, skeleton)
    if stored is not None:
        levels, notes = mapping.stored_confidence(obj.data, skeleton)
        unrecorded = dict.fromkeys(stored, "not recorded")  # stored before levels were kept
        return stored, unrecorded | levels, notes, "stored"
    detected = mapping.detect_mapping(obj.data, skeleton)
    return detected.joints, detected.levels, list(detected.notes), "detected"


def _mapping_status(layout, obj, skeleton_choice: str) -> None:
    box = layout.box()
    skeleton = _panel_skeleton(obj, skeleton_choice)
    try:
        joints, levels, notes, source = _shown_mapping(obj, skeleton)
    except mapping.MappingError as error:
        box.label(text="No bone mapping", icon="ERROR")
        for line in str(error).split("; "):
            box.label(text=line)
        return
    box.label(text=f"Skeleton: {skeleton}, {source} mapping", icon="ARMATURE_DATA")
    if missing := mapping.missing_required(joints, skeleton):
        box.label(text=f"Missing: {', '.join(missing)}", icon="ERROR")
    else:
        required = [levels.get(joint) for joint in REQUIRED_JOINTS[skeleton]]
        sure = all(level in (AGREE, mapping.USER) for level in required)
        icon = "QUESTION" if GUESS in required else "CHECKMARK" if sure else "INFO"
        box.label(text=summarize_levels(levels, skeleton), icon=icon)
    for note in notes:
        box.label(text=note)


class VIEW3D_PT_motion_bone_mapping(bpy.types.Panel):
    """Each joint's bone and how it was decided; the eyedropper maps the joint to the
    active bone, the cross unmaps it."""

    bl_label = "Bone Mapping"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Motion"
    bl_parent_id = "VIEW3D_PT_motion_continuation"
    bl_options = {"DEFAULT_CLOSED"}

    @classmethod
    def poll(cls, context):
        return context.active_object is not None and context.active_object.type == "ARMATURE"

    def draw(self, context):
        obj = context.active_object
        skeleton = _panel_skeleton(obj, context.scene.motion_continuation.skeleton)
        try:
            joints, levels, _, _ = _shown_mapping(obj, skeleton)
        except mapping.MappingError:
            joints, levels = {}, {}
        active = obj.data.bones.active
        layout = self.layout
        layout.label(text=f"{skeleton}: select a bone, then pick it for a joint")
        required = REQUIRED_JOINTS[skeleton]
        others = [joint for joint in get_skeleton(skeleton).joint_names if joint not in required]
        column = layout.column(align=True)
        for joint in [*required, *others]:
            row = column.row(align=True)
            row.label(text=joint + (" *" if joint in required else ""))
            icon = _LEVEL_ICONS.get(levels.get(joint), "BLANK1")
            row.label(text=joints.get(joint, "-"), icon=icon)
            pick = row.row(align=True)
            pick.enabled = active is not None
            _joint_button(pick, skeleton, joint, active.name if active else "", "EYEDROPPER")
            _joint_button(row, skeleton, joint, "", "X")
        layout.label(text="* required", icon="INFO")


def _joint_button(layout, skeleton: str, joint: str, bone: str, icon: str) -> None:
    button = layout.operator("motion.set_joint_bone", text="", icon=icon)
    button.skeleton, button.joint, button.bone = skeleton, joint, bone


class VIEW3D_PT_motion_continuation(bpy.types.Panel):
    bl_label = "Motion Continuation"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Motion"

    def draw(self, context):
        layout = self.layout
        settings = context.scene.motion_continuation
        obj = context.active_object
        layout.prop(settings, "model")
        layout.prop(settings, "skeleton")
        row = layout.row(align=True)
        row.prop(settings, "use_current_frame", text="Cut at playhead")
        sub = row.row(align=True)
        sub.enabled = not settings.use_current_frame
        sub.prop(settings, "cut_frame", text="")
        row = layout.row(align=True)
        row.prop(settings, "horizon" if settings.horizon_unit == "SECONDS" else "horizon_frames")
        row.prop(settings, "horizon_unit", text="")
        layout.prop(settings, "root_motion")
        layout.prop(settings, "blend_seconds")
        layout.prop(settings, "long_method")
        layout.prop(settings, "remove_drift")
        layout.prop(settings, "self_check")
        layout.prop(settings, "variations")
        layout.prop(settings, "pad_history")
        if obj is None or obj.type != "ARMATURE":
            layout.label(text="Select an armature", icon="INFO")
            return
        _mapping_status(layout, obj, settings.skeleton)
        _live_preview(layout, settings)
        layout.operator("motion.continue_motion", icon="PLAY")
        state = result_state.read(obj)
        if state is not None:
            row = layout.row(align=True)
            row.operator("motion.apply_continuation", icon="CHECKMARK")
            row.operator("motion.discard_continuation", icon="X")
            _variation_buttons(layout, obj, state)
            shown = session.shown_result(obj)
            box = layout.box()
            box.label(text=f"{shown.method} from frame {state.cut_frame}")
            errors = shown.error_mm
            if errors:
                mean_scene = sum(shown.error_scene) / len(shown.error_scene)
                box.label(text=f"Mean error {sum(errors) / len(errors):.0f} mm "
                               f"({mean_scene:.3f} units)")
                seconds = shown.error_seconds[-1]
                box.label(text=f"At the end: {errors[-1]:.0f} mm after {seconds:.2f} s")
            else:
                box.label(text="No truth after the cut to compare with")
            box.prop(settings, "show_error_lines")


def _live_preview(layout, settings) -> None:
    """The toggle, and what the preview shows or why it shows nothing."""
    row = layout.row(align=True)
    row.prop(settings, "live_preview", icon="HIDE_OFF" if settings.live_preview else "HIDE_ON")
    if not settings.live_preview:
        return
    shown, refused = preview.current(), preview.current_error()
    if refused:
        layout.label(text=refused, icon="ERROR")
    elif shown is not None:
        layout.label(text=f"{shown.seconds[-1]:.1f} s from the playhead, made in "
                          f"{1000 * shown.compute_seconds:.0f} ms", icon="TIME")


def _variation_buttons(layout, obj, state) -> None:
    """One button per variation, the one playing pressed, with its mean error."""
    if len(state.variations) < 2:
        return
    playing = session.playing_variation(obj)
    layout.label(text="Variations (Apply keeps the one playing):")
    row = layout.row(align=True)
    for number, variation in enumerate(state.variations, start=1):
        errors = variation.error_mm
        text = f"{number}" + (f": {sum(errors) / len(errors):.0f} mm" if errors else "")
        button = row.operator("motion.show_variation", text=text, depress=number == playing)
        button.number = number


CLASSES = (VIEW3D_PT_motion_continuation, VIEW3D_PT_motion_bone_mapping)


def register():
    for cls in CLASSES:
        bpy.utils.register_class(cls)


def unregister():
    for cls in reversed(CLASSES):
        bpy.utils.unregister_class(cls)
