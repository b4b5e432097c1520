"""Operators: gather input, call :mod:`.session`, report. Each is undoable."""

import bpy

from . import result_state, session


def _targets(context) -> list[bpy.types.Object]:
    """The active armature and every other selected armature."""
    active = context.active_object
    chosen = [active] if active is not None and active.type == "ARMATURE" else []
    chosen += [o for o in context.selected_objects if o.type == "ARMATURE" and o not in chosen]
    return chosen


def _settings(context) -> session.ContinuationSettings:
    """The panel's settings as the one value the core takes (checked when made)."""
    return context.scene.motion_continuation.continuation_settings(context.scene)


def _report_result(operator, obj, result) -> None:
    for warning in result.warnings:
        operator.report({"WARNING"}, f"{obj.name}: {warning}")
    error = (
        f"; error vs. the take {result.mean_error_mm:.0f} mm "
        f"({result.error_scene.mean():.3f} scene units) over {len(result.error_mm)} frames"
        if result.error_mm is not None
        else ""
    )
    keyed = f"{len(result.frames)} frames predicted with {result.model}"
    more = (f"; {len(result.variations)} variations (Show Variation plays another)"
            if len(result.variations) > 1 else "")
    operator.report({"INFO"}, f"{obj.name}: {result.action.name}: {keyed}{error}{more}")


class MOTION_OT_continue_motion(bpy.types.Operator):
    """Predict how the take goes on after the cut, into a new action (the original is kept).
    Predictions past 1 s run pass by pass and stop with Esc"""

    bl_idname = "motion.continue_motion"
    bl_label = "Continue Motion"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return bool(_targets(context))

    def execute(self, context):
        targets = _targets(context)
        if not targets:
            self.report({"ERROR"}, "select an armature (the character's skeleton) to continue")
            return {"CANCELLED"}
        wm = context.window_manager
        wm.progress_begin(0.0, 1.0)

        def progress(fraction, text):
            wm.progress_update(fraction)
            _status(context, f"Continue Motion: {text}")

        try:
            results = session.continue_armatures(
                targets, context.scene, _settings(context), progress
            )
        except session.ContinuationError as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        finally:
            wm.progress_end()
            _status(context, None)
        for obj, result in zip(targets, results, strict=True):
            _report_result(self, obj, result)
        return {"FINISHED"}

    # ---- long horizons: pass by pass, Esc cancels before anything is written ----
    def invoke(self, context, event):
        if (
            context.window is None
            or context.scene.motion_continuation.horizon_seconds(context.scene) <= 1.0
        ):
            return self.execute(context)
        try:  # every target is checked and read before any prediction runs
            targets = _targets(context)
            self._plans = [session.prepare(o, context.scene, _settings(context)) for o in targets]
        except session.ContinuationError as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        self._continuations = []
        self._steps = None
        wm = context.window_manager
        self._timer = wm.event_timer_add(0.01, window=context.window)
        wm.modal_handler_add(self)
        wm.progress_begin(0.0, 1.0)
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        if event.type == "ESC":
            self._finish(context)
            self.report({"WARNING"}, "Continue Motion cancelled: nothing was changed")
            return {"CANCELLED"}
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        plan = self._plans[len(self._continuations)]
        self._steps = self._steps or session.predict_steps(plan)
        try:
            done = next(self._steps)
            context.window_manager.progress_update(done)
            _status(context, f"Continue Motion: {plan.obj.name}: {done:.0%} (Esc cancels)")
            return {"RUNNING_MODAL"}
        except StopIteration as finished:
            self._continuations.append(finished.value)
            self._steps = None
        if len(self._continuations) < len(self._plans):
            return {"RUNNING_MODAL"}
        self._finish(context)
        try:
            results = session.commit_all(self._plans, self._continuations)
        except session.ContinuationError as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        for plan, result in zip(self._plans, results, strict=True):
            _report_result(self, plan.obj, result)
        return {"FINISHED"}

    def _finish(self, context):
        wm = context.window_manager
        wm.event_timer_remove(self._timer)
        wm.progress_end()
        _status(context, None)


def _status(context, text) -> None:
    if context.workspace is not None:
        context.workspace.status_text_set(text)


class _ResultOperator:
    """Apply and Discard: act on the active armature's last result."""

    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return result_state.has(context.active_object)

    def execute(self, context):
        try:
            action = self.act(context.active_object)
        except session.ContinuationError as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        self.report({"INFO"}, self.done.format(action.name if action else "no action"))
        return {"FINISHED"}


class MOTION_OT_apply_continuation(_ResultOperator, bpy.types.Operator):
    """Write the predicted keys into the original action and remove the ghost"""

    bl_idname = "motion.apply_continuation"
    bl_label = "Apply Continuation"
    act = staticmethod(session.apply_continuation)
    done = "prediction written into {}"


class MOTION_OT_discard_continuation(_ResultOperator, bpy.types.Operator):
    """Give the armature its original action back and remove the prediction and ghost"""

    bl_idname = "motion.discard_continuation"
    bl_label = "Discard Continuation"
    act = staticmethod(session.discard_continuation)
    done = "back to {}"


class MOTION_OT_show_variation(bpy.types.Operator):
    """Play another variation of the continuation (Apply keeps the one playing)"""

    bl_idname = "motion.show_variation"
    bl_label = "Show Variation"
    bl_options = {"REGISTER", "UNDO"}

    number: bpy.props.IntProperty(name="Variation", default=1, min=1)

    @classmethod
    def poll(cls, context):
        return _ResultOperator.poll(context)

    def execute(self, context):
        try:
            action = session.show_variation(context.active_object, self.number)
        except session.ContinuationError as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        self.report({"INFO"}, f"playing variation {self.number}: {action.name}")
        return {"FINISHED"}


class MOTION_OT_set_joint_bone(bpy.types.Operator):
    """Map a canonical joint to a bone of the active armature (empty: unmap)"""

    bl_idname = "motion.set_joint_bone"
    bl_label = "Set Joint Bone"
    bl_options = {"REGISTER", "UNDO"}

    skeleton: bpy.props.StringProperty()
    joint: bpy.props.StringProperty()
    bone: bpy.props.StringProperty()

    @classmethod
    def poll(cls, context):
        return context.active_object is not None and context.active_object.type == "ARMATURE"

    def execute(self, context):
        from . import mapping

        armature = context.active_object.data
        if self.bone and self.bone not in armature.bones:
            self.report({"ERROR"}, f"{context.active_object.name} has no bone named {self.bone}")
            return {"CANCELLED"}
        try:
            mapping.set_joint_bone(armature, self.skeleton, self.joint, self.bone or None)
        except mapping.MappingError as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        return {"FINISHED"}


CLASSES = (
    MOTION_OT_continue_motion,
    MOTION_OT_apply_continuation,
    MOTION_OT_discard_continuation,
    MOTION_OT_show_variation,
    MOTION_OT_set_joint_bone,
)


def register():
    for cls in CLASSES:
        bpy.utils.register_class(cls)


def unregister():
    for cls in reversed(CLASSES):
        bpy.utils.unregister_class(cls)
