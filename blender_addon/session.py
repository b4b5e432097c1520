"""The Blender side of one core call: Continue Motion on armatures, and Apply / Discard.

The operators call these; so do the batch command line and the tests. For each
armature, :func:`prepare` checks the scene, binds the armature to a canonical
skeleton, picks the predictor and reads the history at the model's own instants
(:class:`motion_core.timing.ModelClock`); :func:`predict_steps` is the core call
(:func:`motion_core.continuation.continue_motion_steps`, canonical motion in and
out, or ``continue_variations_steps`` for several variations); :func:`commit` keys
each continuation into a new action ``<take>.continued`` (then ``.continued.2``,
...: the user's keys up to the cut, the prediction after), assigns the first, shows
the ghost and measures each one's error against the take's own continuation;
:func:`show_variation` plays another, and Apply keeps the one playing.
:func:`continue_armatures` prepares every target before it commits any, so a bad
target changes nothing. The user's action is never modified.
"""

from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass, field

import bpy
import numpy as np

from motion_core.continuation import (
    CYCLE_HISTORY_SECONDS,
    DEFAULT_SKELETON,
    HISTORY_SECONDS,
    Continuation,
    ContinuationError,
    ContinuationSettings,
    continue_motion_steps,
    continue_variations_steps,
    joint_error,
    model_rate,
    preferred_skeleton,
    resolve_predictor,
    run_steps,
)
from motion_core.retarget import CanonicalMotion, RigBinding
from motion_core.skeleton import get_skeleton
from motion_core.timing import ModelClock

from . import actions, control_rig, ghost, mapping, preferences, rig

RESULT = "motion_continuation"  # custom property on the armature object
SUFFIX = ".continued"


@dataclass
class Result:
    action: bpy.types.Action  # the first variation, the one assigned
    model: str
    skeleton: str
    cut_frame: int
    frames: np.ndarray  # scene frames keyed after the cut
    method: str  # what made the motion, in words
    error_seconds: np.ndarray | None = None  # time after the cut of each error sample
    error_mm: np.ndarray | None = None  # canonical mm, per row of the model after the cut
    error_scene: np.ndarray | None = None  # the same in scene units
    warnings: list[str] = field(default_factory=list)
    variations: list[dict] = field(default_factory=list)  # as the result state records them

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
    if previous and animation.action.name in _variation_names(previous):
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
    controls: control_rig.ControlPlan | None = None  # a control rig's keyed controls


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
    if available < needed:
        warnings.append(f"history padded: only {clock.seconds(available - 1):.2f} s before the cut")
    elif available < count:
        warnings.append(f"only {clock.seconds(available - 1):.2f} s of history before the cut; "
                        f"the models are built around {HISTORY_SECONDS:g} s")
    # The take plays at the cut while the rig is bound: a rig whose rest pose is no
    # figure is bound to its pose, which must be the take's, not a previous result's.
    current = scene.frame_current, scene.frame_subframe
    try:
        with playing(obj, source):
            scene.frame_set(cut)
            binding = rig.bind(obj, get_skeleton(skeleton_name))
            controls = control_rig.plan_controls(obj, binding, source)
    except (mapping.MappingError, ValueError) as error:
        raise ContinuationError(str(error)) from None
    finally:
        scene.frame_set(current[0], subframe=current[1])
    # Up to CYCLE_HISTORY_SECONDS where the take has it; its first pose repeated only
    # as far as the model needs (so the take's own cycle is matched in real rows). The
    # take itself plays while it is read, not a previous result assigned in its place.
    read = min(max(available, needed), clock.rows_in(CYCLE_HISTORY_SECONDS))
    instants = np.maximum(clock.history_instants(cut, read), start_frame)
    with playing(obj, source):
        history = rig.read_motion(obj, binding, instants, scene)
    if not (np.all(np.isfinite(history.expmaps)) and np.all(np.isfinite(history.root_positions))):
        raise ContinuationError(
            f"{obj.name}'s pose has NaN or infinite values before the cut: fix those keys"
        )
    horizon = clock.rows_in(settings.horizon_seconds)
    warnings.extend(controls.notes if controls else ())
    return Plan(obj, scene, source, settings, predictor, binding, clock, history, horizon,
                end_frame, warnings, controls)


def predict_steps(plan: Plan):
    """The core call, pass by pass: yields the fraction done, returns the list of
    Continuations (one, or the settings' variations)."""
    options = dict(
        blend_rows=int(round(plan.settings.blend_seconds * plan.clock.rate_hz)),
        root=plan.settings.root_motion, rate_hz=plan.clock.rate_hz,
        long_method=plan.settings.long_method, remove_drift=plan.settings.remove_drift,
        self_check=plan.settings.self_check,
    )
    if plan.settings.variations == 1:
        continuation = yield from continue_motion_steps(
            plan.history, plan.predictor, plan.horizon, **options
        )
        return [continuation]
    return (yield from continue_variations_steps(
        plan.history, plan.predictor, plan.horizon, plan.settings.variations, **options
    ))


def _variation_names(state) -> list[str]:
    """The actions of a result state, the first variation first (a state saved before
    there were variations names its one action)."""
    return [variation["action"] for variation in state.get("variations", [])] or [state["action"]]


def _own_previous_results(obj: bpy.types.Object) -> list[bpy.types.Action]:
    state = obj.get(RESULT)
    found = (bpy.data.actions.get(name) for name in (_variation_names(state) if state else []))
    return [action for action in found if action is not None]


def variation_name(source: bpy.types.Action, number: int) -> str:
    """``<take>.continued`` for the first variation, ``<take>.continued.<n>`` after it."""
    return f"{source.name}{SUFFIX}" + (f".{number}" if number > 1 else "")


def _key_variation(plan: Plan, continuation: Continuation, made: list) -> bpy.types.Action:
    """A copy of the take with the continuation keyed after the cut (added to ``made``)."""
    obj, source, cut = plan.obj, plan.source, plan.settings.cut_frame
    with playing(obj, source):  # the pose at the cut is the take's
        keyed = rig.write_motion(obj, plan.binding, continuation.motion, cut,
                                 plan.clock.rate_hz, f"{source.name}{SUFFIX}.keys", plan.scene,
                                 plan.controls)
    made.append(keyed)
    continued = source.copy()
    made.append(continued)
    actions.merge_after_cut(continued, keyed, cut, obj)
    bpy.data.actions.remove(keyed)
    made.remove(keyed)
    return continued


def commit(plan: Plan, continuations: list[Continuation]) -> Result:
    """Key each continuation into ``<take>.continued`` (``.continued.2``, ...), assign the
    first, add the ghost and measure each one's error. On any failure the scene is put
    back as it was and the error re-raised."""
    obj, scene, source, clock = plan.obj, plan.scene, plan.source, plan.clock
    cut = plan.settings.cut_frame
    stale = _own_previous_results(obj)
    previous = obj.animation_data.action
    made = []
    try:
        keyed = [_key_variation(plan, continuation, made) for continuation in continuations]
        actions.assign(obj, keyed[0])
        first = continuations[0]
        keys = clock.key_frames(cut, plan.horizon)
        out = Result(keyed[0], first.model, plan.binding.skeleton.name, cut,
                     keys[keys > cut], first.method,
                     warnings=[*plan.warnings, *first.warnings, *_pace_warning(plan, first)])
        truth_rows = np.arange(1, plan.horizon + 1)
        truth_rows = truth_rows[clock.row_instants(cut, plan.horizon) <= plan.end_frame + 1e-6]
        errors = [None] * len(keyed)
        if len(truth_rows):
            # After the result is assigned and before _measure changes frames: the
            # ghost takes its untouched values from the armature now.
            out.warnings.extend(ghost.ensure_ghost(obj, source, scene)[1])
            errors = _measure(plan, keyed, truth_rows, out.warnings)
        else:
            ghost.remove_ghost(obj)
    except Exception:
        actions.assign(obj, previous)
        for action in made:
            bpy.data.actions.remove(action)
        raise
    # Past the last check: replace this armature's previous result for good.
    for action in stale:
        if action != source and action not in keyed:
            bpy.data.actions.remove(action)
    # Another armature's result of a shared take may hold a name: Blender numbers this one.
    for number, action in enumerate(keyed, start=1):
        action.name = variation_name(source, number)
        action.use_fake_user = False
    source.use_fake_user = True  # kept in the file while the result is assigned
    out.variations = [
        _variation_state(action.name, continuation.method, error)
        for action, continuation, error in zip(keyed, continuations, errors, strict=True)
    ]
    out.error_seconds, out.error_mm, out.error_scene = errors[0] or (None, None, None)
    obj[RESULT] = {
        "original": source.name, "model": out.model, "skeleton": out.skeleton,
        "cut_frame": int(cut), "variations": out.variations, **out.variations[0],
    }
    return out


def _pace_warning(plan: Plan, continuation: Continuation) -> list[str]:
    """Past about a second a model slows towards its training data's mean pose; where the
    take's own history takes over after the model's lead, it goes on at the take's pace."""
    if (
        plan.settings.horizon_seconds <= 1.0 + 1e-6
        or continuation.history_plays_on  # the take's own motion took over
        or not plan.predictor.trained  # a baseline is what it is
    ):
        return []
    return ["past about 1 s the motion slows down: the model goes on alone there (After the "
            "model's lead: History plays the take's own motion on instead)"]


def _variation_state(name: str, method: str, error) -> dict:
    """What the result state keeps of one variation (the panel reads the one playing)."""
    seconds, mm, scene = ([], [], []) if error is None else (e.tolist() for e in error)
    return {"action": name, "method": method, "error_seconds": seconds, "error_mm": mm,
            "error_scene": scene}


def _measure(plan: Plan, keyed: list[bpy.types.Action], rows: np.ndarray, warnings: list):
    """Each keyed action's error against the take at the model's ``rows`` after the cut
    (those with finite truth): per action (seconds, mm, scene units), or None where
    no instant has a finite truth; a take with NaN keys there adds a warning."""
    instants = plan.clock.row_instants(plan.settings.cut_frame, plan.horizon)[rows - 1]
    with playing(plan.obj, plan.source):
        truth = rig.read_motion(plan.obj, plan.binding, instants, plan.scene)
    joints = np.flatnonzero(plan.binding.mapped)
    errors = []
    for action in keyed:
        with playing(plan.obj, action):
            predicted = rig.read_motion(plan.obj, plan.binding, instants, plan.scene)
        errors.append(joint_error(predicted, truth, plan.binding.skeleton, joints))
    finite = np.isfinite(errors[0])
    if not finite.all():
        warnings.append(
            f"the take has NaN or infinite values at {np.count_nonzero(~finite)} of "
            f"{len(finite)} instants after the cut; they are left out of the error"
        )
    seconds = plan.clock.seconds(rows[finite].astype(float))
    out = [(seconds, error[finite], error[finite] * plan.binding.rig_scale) for error in errors]
    return out if finite.any() else [None] * len(keyed)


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


def commit_all(plans: list[Plan], continuations: list[list[Continuation]]) -> list[Result]:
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


def show_variation(obj: bpy.types.Object, number: int) -> bpy.types.Action:
    """Play the result's variation ``number`` (1 is the default continuation); the
    result state's action, method and errors become that variation's."""
    state = obj.get(RESULT)
    if not state:
        raise ContinuationError(f"{obj.name} has no continuation: run Continue Motion")
    variations = state.get("variations", [])
    if not 1 <= number <= len(variations):
        raise ContinuationError(
            f"{obj.name}'s continuation has variations 1 to {len(variations)}, not {number}"
        )
    chosen = variations[number - 1].to_dict()
    action = bpy.data.actions.get(chosen["action"])
    if action is None:
        raise ContinuationError(f"variation {number} ({chosen['action']}) is gone; run "
                                "Continue Motion again")
    actions.assign(obj, action)
    state.update(chosen)
    return action


def playing_variation(obj: bpy.types.Object) -> int:
    """The number of the result's variation playing now (0 for none)."""
    state = obj.get(RESULT)
    names = _variation_names(state) if state else []
    action = obj.animation_data.action if obj.animation_data else None
    return names.index(action.name) + 1 if action is not None and action.name in names else 0


def shown_result(obj: bpy.types.Object) -> dict:
    """What the panel reports of the result: the variation playing now (its action,
    method and errors), however it came to play (Show, or assigned by hand); the
    result state's own where none of them plays."""
    state = obj[RESULT]
    number = playing_variation(obj)
    variations = state.get("variations", [])
    return variations[number - 1].to_dict() if number and variations else state.to_dict()


def apply_continuation(obj: bpy.types.Object) -> bpy.types.Action:
    """Write the playing variation's keys after the cut into the original action, assign
    it, and remove every variation and the ghost."""
    state = obj.get(RESULT)
    if not state:
        raise ContinuationError(f"{obj.name} has no continuation to apply: run Continue Motion")
    original = bpy.data.actions.get(state["original"])
    number = playing_variation(obj)
    kept = _variation_names(state)[number - 1] if number else state["action"]
    continued = bpy.data.actions.get(kept)
    if original is None or continued is None:
        raise ContinuationError("the continuation's actions are gone; run Continue Motion again")
    actions.merge_after_cut(original, continued, state["cut_frame"], obj)
    _finish(obj, original)
    return original


def discard_continuation(obj: bpy.types.Object) -> bpy.types.Action | None:
    """Give the armature its original action back and remove the result and ghost."""
    state = obj.get(RESULT)
    if not state:
        raise ContinuationError(f"{obj.name} has no continuation to discard")
    original = bpy.data.actions.get(state["original"])
    _finish(obj, original)
    return original


def _finish(obj, original) -> None:
    """Give the armature ``original`` and remove every variation, the ghost and the state."""
    if original is not None:
        actions.assign(obj, original)
    for action in _own_previous_results(obj):
        if action != original:
            bpy.data.actions.remove(action)
    ghost.remove_ghost(obj)
    del obj[RESULT]
