"""The sidebar panel (3D viewport > Sidebar > Motion)."""

import bpy

from . import mapping, session


def _mapping_status(layout, obj, skeleton_choice: str) -> None:
    skeleton = session.choose_skeleton(obj, skeleton_choice)
    names = [b.name for b in obj.data.bones]
    stored = mapping.stored_mapping(obj.data, skeleton)
    joints = stored if stored is not None else mapping.detect_mapping(names, skeleton).joints
    preset = "stored" if stored is not None else mapping.detect_mapping(names, skeleton).preset
    box = layout.box()
    box.label(text=f"Skeleton: {skeleton}, mapping: {preset or 'none'}", icon="ARMATURE_DATA")
    missing = mapping.missing_required(joints, skeleton)
    if missing:
        box.label(text=f"Missing: {', '.join(missing)}", icon="ERROR")
    else:
        box.label(text=f"{len(joints)} joints mapped", icon="CHECKMARK")
    box.label(text=f"Edit: armature data > Custom Properties > {mapping.PROPERTY}")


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
        row.prop(settings, "horizon")
        row.prop(settings, "horizon_unit", text="")
        layout.prop(settings, "root_motion")
        layout.prop(settings, "blend_seconds")
        layout.prop(settings, "pad_history")
        if obj is None or obj.type != "ARMATURE":
            layout.label(text="Select an armature", icon="INFO")
            return
        _mapping_status(layout, obj, settings.skeleton)
        layout.operator("motion.continue_motion", icon="PLAY")
        state = obj.get(session.RESULT)
        if state:
            row = layout.row(align=True)
            row.operator("motion.apply_continuation", icon="CHECKMARK")
            row.operator("motion.discard_continuation", icon="X")
            box = layout.box()
            box.label(text=f"{state['model']} from frame {state['cut_frame']}")
            errors = list(state.get("error_mm", []))
            if errors:
                scene_errors = list(state.get("error_scene", []))
                mean_scene = sum(scene_errors) / len(scene_errors)
                box.label(text=f"Mean error {sum(errors) / len(errors):.0f} mm "
                               f"({mean_scene:.3f} units)")
                seconds = state["error_seconds"][-1]
                box.label(text=f"At the end: {errors[-1]:.0f} mm after {seconds:.2f} s")
            else:
                box.label(text="No truth after the cut to compare with")
            box.prop(settings, "show_error_lines")


def register():
    bpy.utils.register_class(VIEW3D_PT_motion_continuation)


def unregister():
    bpy.utils.unregister_class(VIEW3D_PT_motion_continuation)
