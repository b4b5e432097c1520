"""The Blender side of one core call: Continue Motion on armatures, and Apply / Discard.

The operators call these; so do the batch command line and the tests. For each
armature, :func:`prepare` checks the scene, binds the armature to a canonical
skeleton, picks the predictor and reads the history at the model's own instants
(:class:`motion_core.timing.ModelClock`); :func:`predict_steps` is the core call
(:func:`motion_core.continuation.continue_motion_steps`, canonical motion in and
out); :func:`commit` keys the continuation into a new action ``<take>.continued``
(the user's keys up to the cut, the prediction after), shows the ghost and
measures the error against the take's own continuation. :func:`continue_armatures`
prepares every target before it commits any, so a bad target changes nothing.
The user's action is never modified.
"""

from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass, field

import bpy
import numpy as np

from motion_core.continuation import (
    DEFAULT_SKELETON,
    HISTORY_SECONDS,
    Continuation,
    ContinuationError,
    ContinuationSettings,
    continue_motion_steps,
    joint_error,
    model_rate,
    preferred_skeleton,
    resolve_predictor,
    run_steps,
)
from motion_core.retarget import CanonicalMotion, RigBinding
from motion_core.skeleton import get_skeleton
from motion_core.timing import ModelClock

from . import actions, ghost, mapping, preferences, rig

RESULT = "motion_continuation"  # custom property on the armature object
SUFFIX = ".continued"

@dataclass
class Result:
    action: bpy.types.Action
    model: str
    skeleton: str
    cut_frame: int
    frames: np.ndarray  # scene frames keyed after the cut
    method: str  # what made the motion, in words
    error_seconds: np.ndarray | None = None  # time after the cut of each error sample
    error_mm: np.ndarray | None = None  # canonical mm, per row of the model after the cut
    error_scene: np.ndarray | None = None  # the same in scene units
    warnings: list[str] = field(default_factory=list)

    @property
    def mean_error_mm(self) -> float | None:
        return None if self.error_mm is None else float(self.error_mm.mean())


def choose_skeleton(
    obj: bpy.types.Object, wanted: str = "AUTO", preferred: str = DEFAULT_SKELETON
) -> str:
    """The skeleton to continue the armature on (:func:`mapping.skeleton_for`: a stored,
    complete mapping wins, else ``preferred``: the chosen model's, or the skeleton whose
    models measure best on real takes)."""
    if wanted != "AUTO":
        return wanted
    try:
        return mapping.skeleton_for(obj.data, preferred=preferred)
    except mapping.MappingError as error:
        raise ContinuationError(str(error)) from None


def _source_action(obj: bpy.types.Object) -> bpy.types.Action:
    """The user's take: the original behind a previous result, else the assigned action."""
    animation = obj.animation_data
    if animation is None or animation.action is None:
        raise ContinuationError(f"{obj.name} has no animation: key a take on it first")
    previous = obj.get(RESULT)
    if previous and animation.action.name == previous.get("action"):
        original = bpy.data.actions.get(previous.get("original", ""))
        if original is not None:
            return original
    return animation.action


def _take_range(obj: bpy.types.Object, action: bpy.types.Action) -> tuple[float, float]:
    """First and last keyed frame of the take; refuses a take without keys."""
    if not any(len(curve.keyframe_points) for curve in actions.fcurves_of(action, obj)):
        raise ContinuationError(
            f"{obj.name}'s action {action.name} has no keys: key a take on it first"
        )
    return actions.frame_range(action)


@dataclass
class Plan:
    """Everything one armature's continuation needs, gathered and checked; nothing written."""

    obj: bpy.types.Object
    scene: bpy.types.Scene
    source: bpy.types.Action
    settings: ContinuationSettings
    predictor: object  # motion_core.runtime.Predictor
    binding: RigBinding
    clock: ModelClock
    history: CanonicalMotion  # rows at the model's rate, the last at the cut; absolute root
    horizon: int  # rows after the cut
    end_frame: float  # the take's last key
    warnings: list[str]


def prepare(
    obj: bpy.types.Object, scene: bpy.types.Scene, settings: ContinuationSettings
) -> Plan:
    """Check the input and read the history; raises :class:`ContinuationError`."""
    if obj is None or obj.type != "ARMATURE":
        raise ContinuationError("select an armature (the character's skeleton) to continue")
    try:
        rig.check_armature(obj)
    except ValueError as error:
        raise ContinuationError(str(error)) from None
    source = _source_action(obj)
    start_frame, end_frame = _take_range(obj, source)
    cut = settings.cut_frame
    if not start_frame <= cut <= end_frame:
        raise ContinuationError(
            f"the cut (frame {cut}) is outside {obj.name}'s take (frames {start_frame:g}-"
            f"{end_frame:g}): put the playhead or the cut frame inside the take"
        )
    folders = preferences.extra_weights_folders()
    preferred = preferred_skeleton(settings.model, folders)
    skeleton_name = choose_skeleton(obj, settings.skeleton, preferred)
    predictor = resolve_predictor(settings.model, skeleton_name, folders)
    clock = ModelClock(model_rate(predictor, skeleton_name), rig.scene_fps(scene))
    count = clock.rows_in(HISTORY_SECONDS)
    available = clock.rows_between(start_frame, cut)
    needed = max(predictor.min_history, 2)
    if available < needed and not settings.pad_history:
        raise ContinuationError(
            f"{predictor.name} needs {clock.seconds(needed):.2f} s of history before the cut and "
            f"the take has {clock.seconds(available - 1):.2f} s: move the cut later or turn on "
            "'Pad short history'"
        )
    warnings = []
    if available < count:
        warnings.append(f"history padded: only {clock.seconds(available - 1):.2f} s before the cut")
    if settings.horizon_seconds > 1.0 + 1e-6:
        warnings.append("past about 1 s, predictions lose quality")
    try:
        binding = rig.bind(obj, get_skeleton(skeleton_name))
    except (mapping.MappingError, ValueError) as error:
        raise ContinuationError(str(error)) from None
    # Sample only inside the take; repeat its first pose where history is short. The
    # take itself plays while it is read, not a previous result assigned in its place.
    instants = np.maximum(clock.history_instants(cut, count), start_frame)
    with playing(obj, source):
        history = rig.read_motion(obj, binding, instants, scene)
    if not (np.all(np.isfinite(history.expmaps)) and np.all(np.isfinite(history.root_positions))):
        raise ContinuationError(
            f"{obj.name}'s pose has NaN or infinite values before the cut: fix those keys"
        )
    horizon = clock.rows_in(settings.horizon_seconds)
    return Plan(obj, scene, source, settings, predictor, binding, clock, history, horizon,
                end_frame, warnings)


def predict_steps(plan: Plan):
    """The core call, pass by pass: yields the fraction done, returns the Continuation."""
    return continue_motion_steps(
        plan.history, plan.predictor, plan.horizon,
        blend_rows=int(round(plan.settings.blend_seconds * plan.clock.rate_hz)),
        root=plan.settings.root_motion, rate_hz=plan.clock.rate_hz,
        long_method=plan.settings.long_method, remove_drift=plan.settings.remove_drift,
    )


def _own_previous_result(obj: bpy.types.Object) -> bpy.types.Action | None:
    state = obj.get(RESULT)
    return bpy.data.actions.get(state["action"]) if state else None


def commit(plan: Plan, continuation: Continuation) -> Result:
    """Key the continuation into ``<take>.continued``, assign it, add the ghost and measure
    the error. On any failure the scene is put back as it was and the error re-raised."""
    obj, scene, source, clock = plan.obj, plan.scene, plan.source, plan.clock
    cut = plan.settings.cut_frame
    stale = _own_previous_result(obj)
    previous = obj.animation_data.action
    made = []
    try:
        with playing(obj, source):  # the pose at the cut is the take's
            keyed = rig.write_motion(obj, plan.binding, continuation.motion, cut,
                                     clock.rate_hz, f"{source.name}{SUFFIX}.keys", scene)
        made.append(keyed)
        continued = source.copy()
        made.append(continued)
        actions.merge_after_cut(continued, keyed, cut, obj)
        bpy.data.actions.remove(keyed)
        made.remove(keyed)
        actions.assign(obj, continued)
        keys = clock.key_frames(cut, plan.horizon)
        out = Result(continued, continuation.model, plan.binding.skeleton.name, cut,
                     keys[keys > cut], continuation.method,
                     warnings=[*plan.warnings, *continuation.warnings])
        truth_rows = np.arange(1, plan.horizon + 1)
        truth_rows = truth_rows[clock.row_instants(cut, plan.horizon) <= plan.end_frame + 1e-6]
        if len(truth_rows):
            # After the result is assigned and before _measure changes frames: the
            # ghost takes its untouched values from the armature now.
            out.warnings.extend(ghost.ensure_ghost(obj, source, scene)[1])
            _measure(out, plan, truth_rows)
        else:
            ghost.remove_ghost(obj)
    except Exception:
        actions.assign(obj, previous)
        for action in made:
            bpy.data.actions.remove(action)
        raise
    # Past the last check: replace this armature's previous result for good.
    if stale is not None and stale not in (source, continued):
        bpy.data.actions.remove(stale)
    # Another armature's result of a shared take may hold the name: Blender numbers this one.
    continued.name = f"{source.name}{SUFFIX}"
    continued.use_fake_user = False
    source.use_fake_user = True  # kept in the file while the result is assigned
    obj[RESULT] = {
        "action": continued.name, "original": source.name, "model": out.model,
        "method": out.method,
        "skeleton": out.skeleton, "cut_frame": int(cut),
        "error_seconds": [] if out.error_seconds is None else out.error_seconds.tolist(),
        "error_mm": [] if out.error_mm is None else out.error_mm.tolist(),
        "error_scene": [] if out.error_scene is None else out.error_scene.tolist(),
    }
    return out


def _measure(result: Result, plan: Plan, rows: np.ndarray) -> None:
    """The error of the keyed result against the take at the model's ``rows`` after the
    cut (those with finite truth); a take with NaN keys there gets a warning instead."""
    instants = plan.clock.row_instants(plan.settings.cut_frame, plan.horizon)[rows - 1]
    predicted = rig.read_motion(plan.obj, plan.binding, instants, plan.scene)
    with playing(plan.obj, plan.source):
        truth = rig.read_motion(plan.obj, plan.binding, instants, plan.scene)
    joints = np.flatnonzero(plan.binding.mapped)
    error = joint_error(predicted, truth, plan.binding.skeleton, joints)
    finite = np.isfinite(error)
    if not finite.all():
        result.warnings.append(
            f"the take has NaN or infinite values at {np.count_nonzero(~finite)} of "
            f"{len(error)} instants after the cut; they are left out of the error"
        )
    if finite.any():
        result.error_seconds = plan.clock.seconds(rows[finite].astype(float))
        result.error_mm = error[finite]
        result.error_scene = error[finite] * plan.binding.rig_scale


def continue_armature(
    obj: bpy.types.Object, scene: bpy.types.Scene, settings: ContinuationSettings,
    progress=None,
) -> Result:
    """Continue one armature's take (see :func:`continue_armatures`)."""
    return continue_armatures([obj], scene, settings, progress)[0]


def continue_armatures(
    objects, scene: bpy.types.Scene, settings: ContinuationSettings, progress=None
) -> list[Result]:
    """Continue each armature's take after the cut: every one is prepared (checked, its
    history read) before any is written, so one bad target changes nothing. Results in
    the order of ``objects``; ``progress(fraction, text)`` is called as it goes."""
    report = progress or (lambda fraction, text: None)
    report(0.05, "reading the takes")
    plans = [prepare(obj, scene, settings) for obj in objects]
    continuations = []
    for i, plan in enumerate(plans):
        seconds = plan.clock.seconds(plan.horizon)
        label = f"{plan.obj.name}: predicting {seconds:.2f} s with {plan.predictor.name}"
        start, share = 0.1 + 0.7 * i / len(plans), 0.7 / len(plans)
        continuations.append(run_steps(predict_steps(plan), _share(report, start, share, label)))
    report(0.85, "writing keys and comparing with the takes")
    return commit_all(plans, continuations)


def _share(report, start: float, share: float, label: str):
    """``report`` for one part of the work: fraction ``done`` of it -> the whole's fraction."""
    return lambda done: report(start + share * done, label)


def commit_all(plans: list[Plan], continuations: list[Continuation]) -> list[Result]:
    """Commit every plan; if one fails, the ones already committed are taken back."""
    results = []
    try:
        for plan, continuation in zip(plans, continuations, strict=True):
            results.append(commit(plan, continuation))
    except Exception:
        for plan in plans[: len(results)]:
            discard_continuation(plan.obj)
        raise
    return results


@contextmanager
def playing(obj: bpy.types.Object, action: bpy.types.Action):
    """Assign ``action`` to ``obj`` for the block, then give back what it had."""
    previous = obj.animation_data.action
    actions.assign(obj, action)
    try:
        yield
    finally:
        actions.assign(obj, previous)


def apply_continuation(obj: bpy.types.Object) -> bpy.types.Action:
    """Write the result's keys after the cut into the original action, assign it,
    and remove the result and the ghost."""
    state = obj.get(RESULT)
    if not state:
        raise ContinuationError(f"{obj.name} has no continuation to apply: run Continue Motion")
    original = bpy.data.actions.get(state["original"])
    continued = bpy.data.actions.get(state["action"])
    if original is None or continued is None:
        raise ContinuationError("the continuation's actions are gone; run Continue Motion again")
    actions.merge_after_cut(original, continued, state["cut_frame"], obj)
    _finish(obj, original, continued)
    return original


def discard_continuation(obj: bpy.types.Object) -> bpy.types.Action | None:
    """Give the armature its original action back and remove the result and ghost."""
    state = obj.get(RESULT)
    if not state:
        raise ContinuationError(f"{obj.name} has no continuation to discard")
    original = bpy.data.actions.get(state["original"])
    _finish(obj, original, bpy.data.actions.get(state["action"]))
    return original


def _finish(obj, original, continued) -> None:
    if original is not None:
        actions.assign(obj, original)
    if continued is not None and continued != original:
        bpy.data.actions.remove(continued)
    ghost.remove_ghost(obj)
    del obj[RESULT]
