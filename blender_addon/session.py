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
from dataclasses import dataclass, field, replace

import bpy
import numpy as np

from motion_core.continuation import (
    DEFAULT_SKELETON,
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
from motion_core.motion import CanonicalMotion
from motion_core.recipe import Recipe
from motion_core.retarget import RigBinding
from motion_core.skeleton import get_skeleton
from motion_core.timing import ModelClock
from motion_core.tuning import TUNING

from . import actions, control_rig, ghost, mapping, preferences, result_state, rig
from .result_state import ResultState, Variation

RESULT = result_state.KEY  # the custom property that holds the result state
_MOTION_SAMPLES = 50  # instants after the cut at which the object must hold still
_HELD_STILL = 1e-5  # scene units (and matrix entries): float noise, not motion
SUFFIX = ".continued"


@dataclass
class Result:
    action: bpy.types.Action  # the first variation, the one assigned
    model: str
    skeleton: str
    cut_frame: int
    frames: np.ndarray  # scene frames keyed after the cut
    method: str  # what made the motion, in words
    recipe: Recipe  # what made it, as the core decided it (the words are from this)
    error_seconds: np.ndarray | None = None  # time after the cut of each error sample
    error_mm: np.ndarray | None = None  # canonical mm, per row of the model after the cut
    error_scene: np.ndarray | None = None  # the same in scene units
    warnings: list[str] = field(default_factory=list)
    variations: list[dict] = field(default_factory=list)  # action name, method, errors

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
    state = result_state.read(obj)
    if state is not None and state.number_of(animation.action):
        return _take_of(obj, state)
    return animation.action


def _take_of(obj: bpy.types.Object, state: ResultState) -> bpy.types.Action:
    """The take behind ``obj``'s result; refuses where it was deleted (the result is then
    the only copy of the user's keys left)."""
    if state.take is None:
        raise ContinuationError(
            f"{obj.name}'s take {state.take_name} was deleted and its continuation is the only "
            "copy of its keys left: undo the deletion (Ctrl+Z), or Apply to keep the "
            "continuation as the armature's action"
        )
    return state.take


def _take_range(obj: bpy.types.Object, action: bpy.types.Action) -> tuple[float, float]:
    """First and last key of the take (not a manual frame range: past its keys there is
    no truth); refuses a take without keys."""
    if not any(len(curve.keyframe_points) for curve in actions.fcurves_of(action, obj)):
        raise ContinuationError(
            f"{obj.name}'s action {action.name} has no keys: key a take on it first"
        )
    return actions.key_range(action, obj)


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
    _refuse_ghost(obj)
    try:
        rig.check_armature(obj)
    except ValueError as error:
        raise ContinuationError(str(error)) from None
    _refuse_tweak_mode(obj)
    source = _source_action(obj)
    _refuse_linked(obj, source)
    _refuse_what_a_plain_action_cannot_play(obj, source, scene)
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
    count = clock.rows_in(TUNING.history_seconds)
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
                        f"the models are built around {TUNING.history_seconds:g} s")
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
    # Up to TUNING.cycle_history_seconds where the take has it; its first pose repeated only
    # as far as the model needs (so the take's own cycle is matched in real rows). The
    # take itself plays while it is read, not a previous result assigned in its place.
    read = min(max(available, needed), clock.rows_in(TUNING.cycle_history_seconds))
    instants = np.maximum(clock.history_instants(cut, read), start_frame)
    with playing(obj, source):
        history = rig.read_motion(obj, binding, instants, clock.rate_hz, scene)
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
        blend_rows=plan.history.rows_for(plan.settings.blend_seconds, at_least=0),
        root=plan.settings.root_motion,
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


def _refuse_ghost(obj: bpy.types.Object) -> None:
    """A ghost plays the user's take: continuing or applying on it would write into it."""
    owner = obj.get(ghost.GHOST_OF)
    if owner is not None:
        raise ContinuationError(
            f"{obj.name} is the ghost of {getattr(owner, 'name', 'a deleted armature')} (it "
            "shows the take): select the armature itself"
        )


def _refuse_tweak_mode(obj: bpy.types.Object) -> None:
    animation = obj.animation_data
    if animation is not None and animation.use_tweak_mode:
        raise ContinuationError(
            f"{obj.name}'s NLA is in tweak mode (a strip's action is being edited): leave it "
            "(Tab in the NLA editor) first; nothing was changed"
        )


def _refuse_linked(obj: bpy.types.Object, source: bpy.types.Action) -> None:
    """A linked armature cannot keep a result, and a linked take cannot take Apply's keys
    (they would be lost on reload)."""
    for block, what in ((obj, obj.name), (source, f"{obj.name}'s take {source.name}")):
        if block.library is not None:
            raise ContinuationError(
                f"{what} is linked from {block.library.filepath} and cannot be changed here: "
                "make it local (Object > Relations > Make Local, or the Action editor's "
                "Make Local for the action) or continue it in its own file"
            )


def _refuse_what_a_plain_action_cannot_play(obj, source, scene) -> None:
    """The history is the evaluated pose; the result plays as one plain action in the
    take's place. Where that could not reproduce the pose before the cut (or would move
    where it should hold), refuse, saying what to change."""
    animation = obj.animation_data
    if actions.unslotted(obj):
        raise ContinuationError(
            f"{obj.name} is given {source.name} but none of its slots, so it plays nothing of "
            f"it: pick {obj.name}'s slot in the Action editor, or give it its own action"
        )
    tracks = [t for t in animation.nla_tracks if not t.mute and len(t.strips)]
    if animation.use_nla and tracks:
        raise ContinuationError(
            f"{obj.name}'s NLA track {tracks[0].name} plays with its action and the "
            "continuation plays as one action alone: mute the NLA tracks, or bake them into "
            "one action (Object > Animation > Bake Action) first"
        )
    if animation.action_influence != 1.0 or animation.action_blend_type != "REPLACE":
        raise ContinuationError(
            f"{obj.name}'s action plays at influence {animation.action_influence:g}, blend "
            f"{animation.action_blend_type.title()}, and the continuation would replace the "
            "pose: set the influence to 1 and the blending to Replace (NLA editor), or bake"
        )
    if actions.layer_count(source) > 1:
        raise ContinuationError(
            f"{source.name} has {actions.layer_count(source)} layers: bake them into one first"
        )
    render = scene.render
    if render.frame_map_old != render.frame_map_new:
        raise ContinuationError(
            f"the scene remaps time ({render.frame_map_old} -> {render.frame_map_new}, Output "
            "> Time Stretching) and the continuation is keyed in the take's frames: set both "
            "to the same value while continuing"
        )
    loose = [b.name for b in obj.data.bones if b.parent and not b.use_inherit_rotation]
    if loose:
        raise ContinuationError(
            f"{obj.name}'s bones {', '.join(loose[:4])} do not inherit rotation and the "
            "continuation is keyed as if they did: turn Inherit Rotation on for them (Bone > "
            "Relations), or bake the take onto a rig that inherits"
        )


def _remove_results(obj: bpy.types.Object, found: list, keep=()) -> None:
    """Delete ``obj``'s result actions ``found``, but none in ``keep`` and none another
    object plays or keeps in its result (a Shift+D copy may share them)."""
    for action in found:
        if action not in keep and not result_state.referenced_elsewhere(action, obj):
            bpy.data.actions.remove(action)


def variation_name(source: bpy.types.Action, number: int) -> str:
    """``<take>.continued`` for the first variation, ``<take>.continued.<n>`` after it."""
    return f"{source.name}{SUFFIX}" + (f".{number}" if number > 1 else "")


def _key_variation(plan: Plan, continuation: Continuation, made: list) -> bpy.types.Action:
    """A copy of the take with the continuation keyed after the cut (added to ``made``)."""
    obj, source, cut = plan.obj, plan.source, plan.settings.cut_frame
    with playing(obj, source):  # the pose at the cut is the take's
        keyed = rig.write_motion(obj, plan.binding, continuation.motion, cut,
                                 action_name=f"{source.name}{SUFFIX}.keys", scene=plan.scene,
                                 controls=plan.controls)
    made.append(keyed)
    continued = source.copy()
    made.append(continued)
    actions.merge_after_cut(continued, keyed, cut, obj)
    # The keys are for the object where it stands at the cut: it holds there.
    actions.hold_after_cut(continued, cut, obj, actions.OBJECT_TRANSFORM)
    bpy.data.actions.remove(keyed)
    made.remove(keyed)
    return continued


def commit(plan: Plan, continuations: list[Continuation]) -> Result:
    """Key each continuation into ``<take>.continued`` (``.continued.2``, ...), assign the
    first, add the ghost and measure each one's error. On any failure the scene is put
    back as it was and the error re-raised."""
    obj, scene, source, clock = plan.obj, plan.scene, plan.source, plan.clock
    cut = plan.settings.cut_frame
    previous_state = result_state.read(obj)
    stale = previous_state.actions() if previous_state else []
    previous = obj.animation_data.action
    made = []
    try:
        keyed = [_key_variation(plan, continuation, made) for continuation in continuations]
        actions.assign(obj, keyed[0])
        _refuse_outside_motion(plan)
        first = continuations[0]
        keys = clock.key_frames(cut, plan.horizon)
        out = Result(keyed[0], first.model, plan.binding.skeleton.name, cut,
                     keys[keys > cut], first.method, first.recipe,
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
    _remove_results(obj, stale, keep=(source, *keyed))
    # Another armature's result of a shared take may hold a name: Blender numbers this one.
    for number, action in enumerate(keyed, start=1):
        action.name = variation_name(source, number)
        action.use_fake_user = False  # the copy of the take took the take's
    variations = tuple(
        _variation_state(action, continuation.method, error)
        for action, continuation, error in zip(keyed, continuations, errors, strict=True)
    )
    out.variations = [
        {"action": v.action.name, "method": v.method, "error_seconds": list(v.error_seconds),
         "error_mm": list(v.error_mm), "error_scene": list(v.error_scene)}
        for v in variations
    ]
    out.error_seconds, out.error_mm, out.error_scene = errors[0] or (None, None, None)
    # The state's pointer to the take keeps it in the file while the result plays.
    result_state.write(obj, ResultState(source, source.name, out.model, out.skeleton,
                                        int(cut), variations))
    return out


def _refuse_outside_motion(plan: Plan) -> None:
    """The keys are for the object standing where it is at the cut; refuses where
    something its action does not key (an animated parent, a constraint, a driver) moves
    it after the cut, as the result plays."""
    obj, cut = plan.obj, plan.settings.cut_frame
    frames = np.unique(np.linspace(cut, cut + plan.clock.frames_per_row * plan.horizon,
                                   _MOTION_SAMPLES).round())
    current = plan.scene.frame_current, plan.scene.frame_subframe
    try:
        worlds = []
        for frame in frames:
            plan.scene.frame_set(int(frame))
            worlds.append(np.array(obj.matrix_world))
    finally:
        plan.scene.frame_set(current[0], subframe=current[1])
    moved = np.abs(np.array(worlds) - worlds[0]).max()
    if moved > _HELD_STILL:
        cause = f"its parent {obj.parent.name}" if obj.parent else "a constraint or driver"
        raise ContinuationError(
            f"{obj.name} moves after the cut by what its action does not key ({cause}) and "
            "the continuation is keyed for it standing where it is at the cut: hold that "
            "still after the cut, or bake the object's motion into its action first"
        )


def _pace_warning(plan: Plan, continuation: Continuation) -> list[str]:
    """Past about a second a model slows towards its training data's mean pose; where the
    take's own history takes over after the model's lead, it goes on at the take's pace."""
    if (
        plan.settings.horizon_seconds <= 1.0 + 1e-6
        or continuation.history_plays_on  # the take's own motion took over
        or not continuation.recipe.learned  # a baseline is what it is
    ):
        return []
    return ["past about 1 s the motion slows down: the model goes on alone there (After the "
            "model's lead: History plays the take's own motion on instead)"]


def _variation_state(action: bpy.types.Action, method: str, error) -> Variation:
    """What the result state keeps of one variation (the panel reads the one playing)."""
    errors = ((), (), ()) if error is None else (tuple(e.tolist()) for e in error)
    return Variation(action, method, *errors)


def _measure(plan: Plan, keyed: list[bpy.types.Action], rows: np.ndarray, warnings: list):
    """Each keyed action's error against the take at the model's ``rows`` after the cut
    (those with finite truth): per action (seconds, mm, scene units), or None where
    no instant has a finite truth; a take with NaN keys there adds a warning."""
    instants = plan.clock.row_instants(plan.settings.cut_frame, plan.horizon)[rows - 1]
    with playing(plan.obj, plan.source):
        truth = rig.read_motion(plan.obj, plan.binding, instants, plan.clock.rate_hz, plan.scene)
    joints = np.flatnonzero(plan.binding.mapped)
    errors = []
    for action in keyed:
        with playing(plan.obj, action):
            predicted = rig.read_motion(plan.obj, plan.binding, instants, plan.clock.rate_hz,
                                        plan.scene)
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


def _state(obj: bpy.types.Object, doing: str) -> ResultState:
    if doing:  # an operation, not the panel's report
        _refuse_tweak_mode(obj)
    state = result_state.read(obj)
    if state is None:
        raise ContinuationError(f"{obj.name} has no continuation{doing}: run Continue Motion")
    return state


def show_variation(obj: bpy.types.Object, number: int) -> bpy.types.Action:
    """Play the result's variation ``number`` (1 is the default continuation); the panel
    reports that variation from now on."""
    state = _state(obj, " to show")
    if not 1 <= number <= len(state.variations):
        raise ContinuationError(
            f"{obj.name}'s continuation has variations 1 to {len(state.variations)}, not {number}"
        )
    action = state.variations[number - 1].action
    if action is None:
        raise ContinuationError(f"variation {number} was deleted; run Continue Motion again")
    actions.assign(obj, action)
    result_state.write(obj, replace(state, shown=number))
    return action


def playing_variation(obj: bpy.types.Object) -> int:
    """The number of the result's variation playing now (0 for none)."""
    state = result_state.read(obj)
    action = obj.animation_data.action if obj.animation_data else None
    return state.number_of(action) if state is not None else 0


def shown_result(obj: bpy.types.Object) -> Variation:
    """What the panel reports of the result: the variation playing now, however it came
    to play (Show, or assigned by hand); the one shown last where none of them plays."""
    state = _state(obj, "")
    return state.variations[(playing_variation(obj) or state.shown) - 1]


def apply_continuation(obj: bpy.types.Object) -> bpy.types.Action:
    """Write the playing variation's channels into the take (the continuation after the
    cut, and the keys before it as the variation holds them, split at the cut and with
    any edit made there), assign it, and remove every variation and the ghost. Where the
    take was deleted, the variation (the user's keys up to the cut, the prediction after)
    stays as the armature's action."""
    state = _state(obj, " to apply")
    kept = state.variations[(playing_variation(obj) or state.shown) - 1].action
    if kept is None:
        raise ContinuationError("the continuation's action was deleted; run Continue Motion again")
    if state.take is None:
        actions.assign(obj, kept)
        _finish(obj, state, kept)
        return kept
    # The variation's keys, those at or before the cut too: edits made there are kept.
    actions.copy_channels(state.take, kept, state.cut_frame, obj)
    _finish(obj, state, state.take)
    return state.take


def discard_continuation(obj: bpy.types.Object) -> bpy.types.Action:
    """Give the armature its take back and remove the result and ghost; refuses where the
    take was deleted (the result is the only copy of its keys left)."""
    state = _state(obj, " to discard")
    take = _take_of(obj, state)
    _finish(obj, state, take)
    return take


def _finish(obj, state: ResultState, kept: bpy.types.Action) -> None:
    """Give the armature ``kept`` and remove every other variation, the ghost and the state."""
    actions.assign(obj, kept)
    _remove_results(obj, state.actions(), keep=(kept,))
    ghost.remove_ghost(obj)
    result_state.clear(obj)
