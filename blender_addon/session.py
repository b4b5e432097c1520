"""One Continue Motion run on one armature, and its Apply / Discard, in bpy terms.

The operators call these; so do the batch command line and the tests. The
flow: bind the armature to the skeleton its bone names map to, sample its
evaluated pose at the 25 Hz instants up to the cut, code the root the data
set's way, call :func:`motion_core.continuation.continue_motion`, key the
prediction into a new action ``<take>.continued`` (the user's keys up to the
cut, the prediction after), show the ghost, and measure the error against the
take's own continuation. The user's action is never modified, and nothing in
the scene changes before every check has passed.
"""

from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass, field

import bpy
import numpy as np

from motion_core import runtime
from motion_core.continuation import continue_motion_steps, run_steps
from motion_core.kinematics import forward_kinematics
from motion_core.retarget import CanonicalMotion
from motion_core.root_motion import absolute_to_rows
from motion_core.rotations import expmap_to_rotmat, rotmat_to_expmap
from motion_core.skeleton import SKELETONS, get_skeleton

from . import actions, ghost, mapping, preferences, rig

RESULT = "motion_continuation"  # custom property on the armature object
SUFFIX = ".continued"
HISTORY_SECONDS = 2.0  # what CHA reads; the root's speed needs ~0.5 s of it
MODEL_FAMILIES = {"dgcn": "DGCN", "cha": "CHA"}  # best-measured first


class ContinuationError(ValueError):
    """Input that cannot be continued; the message says what to do. Nothing was changed."""


@dataclass
class Result:
    action: bpy.types.Action
    model: str
    skeleton: str
    cut_frame: int
    frames: np.ndarray  # scene frames keyed after the cut
    error_mm: np.ndarray | None = None  # per 25 Hz frame, canonical mm
    error_scene: np.ndarray | None = None  # the same in scene units
    warnings: list[str] = field(default_factory=list)

    @property
    def mean_error_mm(self) -> float | None:
        return None if self.error_mm is None else float(self.error_mm.mean())


def choose_skeleton(obj: bpy.types.Object, wanted: str = "AUTO") -> str:
    """The skeleton the armature's bones map to: a stored mapping wins, then the
    skeleton whose required joints all match, with the most bones matched."""
    if wanted != "AUTO":
        return wanted
    names = [b.name for b in obj.data.bones]
    best, best_score = None, (-1, -1)
    for name in SKELETONS:
        stored = mapping.stored_mapping(obj.data, name)
        joints = stored if stored is not None else mapping.detect_mapping(names, name).joints
        complete = not mapping.missing_required(joints, name)
        score = (2 * (stored is not None) + complete, len(joints))
        if score > best_score:
            best, best_score = name, score
    return best


def resolve_model(choice: str, skeleton: str, extra_folders=()) -> runtime.Predictor:
    """A menu choice -> predictor: a family (``cha``) takes the skeleton's weights
    (``cha-h36m``); anything else is a name or file :func:`runtime.load` knows."""
    name = f"{choice}-{skeleton}" if choice in MODEL_FAMILIES else choice
    try:
        predictor = runtime.load(name, extra_folders)
    except KeyError:
        raise ContinuationError(
            f"no {MODEL_FAMILIES.get(choice, choice)} weights for the {skeleton} skeleton are "
            f"installed ({name}.npz); pick another model"
        ) from None
    except runtime.WeightsError as error:
        raise ContinuationError(f"cannot use the weights file: {error}") from None
    if skeleton not in predictor.skeletons:
        raise ContinuationError(
            f"{predictor.name} is for the {'/'.join(predictor.skeletons)} skeleton and this rig "
            f"maps to {skeleton}: pick a {skeleton} model"
        )
    if predictor.output != "expmap":
        raise ContinuationError(f"{predictor.name} predicts joint positions; pick an angle model")
    return predictor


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


def motion_to_rows(motion: CanonicalMotion, skeleton_name: str) -> tuple[np.ndarray, tuple]:
    """Canonical motion with an absolute root -> data-set rows (the root coded the
    data set's way) and the first frame's root pose (position mm, rotation)."""
    rows = absolute_to_rows(motion.frames, get_skeleton(skeleton_name))
    start_rotation = expmap_to_rotmat(motion.expmaps[0, 0]).T  # column form
    return rows, (motion.root_positions[0], start_rotation)


def rows_to_motion(
    frames: np.ndarray, positions: np.ndarray, rotations: np.ndarray
) -> CanonicalMotion:
    """Predicted rows plus their absolute root trajectory -> canonical motion."""
    expmaps = frames[:, 3:].reshape(len(frames), -1, 3).copy()
    expmaps[:, 0] = rotmat_to_expmap(rotations.swapaxes(-1, -2))
    return CanonicalMotion(positions.copy(), expmaps)


def _check_finite(obj, motion: CanonicalMotion) -> None:
    if not (np.all(np.isfinite(motion.expmaps)) and np.all(np.isfinite(motion.root_positions))):
        raise ContinuationError(
            f"{obj.name}'s pose has NaN or infinite values before the cut: fix those keys"
        )


@dataclass
class Plan:
    """Everything a continuation needs, gathered and checked; nothing written yet."""

    obj: bpy.types.Object
    scene: bpy.types.Scene
    source: bpy.types.Action
    predictor: runtime.Predictor
    binding: object
    motion: CanonicalMotion  # the 25 Hz history, absolute root
    rows: np.ndarray  # the same as data-set rows
    start: tuple  # the history's first root pose
    cut_frame: int
    horizon: int  # 25 Hz frames
    root_motion: str
    blend_frames: int
    warnings: list[str]


def prepare(
    obj: bpy.types.Object, scene: bpy.types.Scene, model: str, cut_frame: int,
    horizon_seconds: float, root_motion: str = "continue", blend_frames: int = 3,
    skeleton: str = "AUTO", pad_history: bool = False,
) -> Plan:  # fmt: skip
    """Check the input and read the history; raises :class:`ContinuationError`."""
    if obj is None or obj.type != "ARMATURE":
        raise ContinuationError("select an armature (the character's skeleton) to continue")
    source = _source_action(obj)
    skeleton_name = choose_skeleton(obj, skeleton)
    predictor = resolve_model(model, skeleton_name, preferences.extra_weights_folders())
    fps = rig.scene_fps(scene)
    start_frame = actions.frame_range(source)[0]
    history_count = int(round(HISTORY_SECONDS * 25))
    warnings = []
    available = int(np.floor((cut_frame - start_frame) * 25 / fps)) + 1
    needed = max(predictor.min_history, 2)
    if available < needed and not pad_history:
        raise ContinuationError(
            f"{predictor.name} needs {needed / 25:.1f} s of history before the cut and the take "
            f"has {max(available, 0) / 25:.2f} s: move the cut later or turn on 'Pad short history'"
        )
    if available < history_count:
        warnings.append(f"history padded: only {max(available, 0) / 25:.2f} s before the cut")
    if horizon_seconds > 1.0 + 1e-6:
        warnings.append("past about 1 s, predictions lose quality")
    try:
        binding = rig.bind(obj, get_skeleton(skeleton_name))
    except (mapping.MappingError, ValueError) as error:
        raise ContinuationError(str(error)) from None
    # Sample only inside the take; repeat its first pose where history is short.
    instants = cut_frame - (np.arange(history_count)[::-1] * fps / 25.0)
    motion = rig.read_motion(obj, binding, np.maximum(instants, start_frame), scene)
    _check_finite(obj, motion)
    rows, start = motion_to_rows(motion, skeleton_name)
    horizon = max(1, int(round(horizon_seconds * 25)))
    return Plan(obj, scene, source, predictor, binding, motion, rows, start, int(cut_frame),
                horizon, root_motion, blend_frames, warnings)  # fmt: skip


def predict_steps(plan: Plan):
    """Predict pass by pass: yields the fraction done, returns the Continuation."""
    return continue_motion_steps(
        plan.rows, plan.predictor, plan.horizon, plan.blend_frames, plan.root_motion, plan.start
    )


def commit(plan: Plan, result) -> Result:
    """Key the prediction into ``<take>.continued``, assign it, add the ghost and measure
    the error. On any failure the scene is put back as it was and the error re-raised."""
    obj, scene, source, cut_frame = plan.obj, plan.scene, plan.source, plan.cut_frame
    observed_root_rotations = expmap_to_rotmat(plan.motion.expmaps[-1:, 0]).swapaxes(-1, -2)
    predicted = rows_to_motion(
        np.concatenate([plan.rows[-1:], result.frames]),
        np.concatenate([plan.motion.root_positions[-1:], result.root_positions]),
        np.concatenate([observed_root_rotations, result.root_rotations]),
    )  # fmt: skip
    name = f"{source.name}{SUFFIX}"
    stale = bpy.data.actions.get(name)
    previous = obj.animation_data.action
    made = []
    try:
        keyed = rig.write_motion(obj, plan.binding, predicted, cut_frame, f"{name}.keys", scene)
        made.append(keyed)
        continued = source.copy()
        made.append(continued)
        actions.merge_after_cut(continued, keyed, cut_frame, obj)
        bpy.data.actions.remove(keyed)
        made.remove(keyed)
        actions.assign(obj, continued)
        fps = rig.scene_fps(scene)
        end_frame = actions.frame_range(source)[1]
        last_key = int(np.floor(cut_frame + plan.horizon * fps / 25 + 1e-6))
        out = Result(continued, plan.predictor.name, plan.binding.skeleton.name, cut_frame,
                     np.arange(cut_frame + 1, last_key + 1), warnings=plan.warnings)  # fmt: skip
        truth_instants = cut_frame + np.arange(1, plan.horizon + 1) * fps / 25.0
        truth_instants = truth_instants[truth_instants <= end_frame + 1e-6]
        if len(truth_instants):
            ghost.ensure_ghost(obj, source, scene)
            out.error_mm, out.error_scene = measure_error(
                obj, plan.binding, truth_instants, source, scene
            )
        else:
            ghost.remove_ghost(obj)
    except Exception:
        actions.assign(obj, previous)
        for action in made:
            bpy.data.actions.remove(action)
        raise
    # Past the last check: replace the previous result for good.
    if stale is not None and stale not in (source, continued):
        bpy.data.actions.remove(stale)
    continued.name = name
    continued.use_fake_user = False
    source.use_fake_user = True  # kept in the file while the result is assigned
    obj[RESULT] = {
        "action": continued.name, "original": source.name, "model": out.model,
        "skeleton": out.skeleton, "cut_frame": int(cut_frame),
        "error_mm": [] if out.error_mm is None else [float(e) for e in out.error_mm],
        "error_scene": [] if out.error_scene is None else [float(e) for e in out.error_scene],
    }  # fmt: skip
    return out


def continue_armature(
    obj: bpy.types.Object, scene: bpy.types.Scene, model: str, cut_frame: int,
    horizon_seconds: float, root_motion: str = "continue", blend_frames: int = 3,
    skeleton: str = "AUTO", pad_history: bool = False, progress=None,
) -> Result:  # fmt: skip
    """Continue ``obj``'s take after ``cut_frame`` in one go (see the module docstring);
    ``progress(fraction, text)`` is called as it goes."""
    report = progress or (lambda fraction, text: None)
    report(0.05, "reading the take")
    plan = prepare(obj, scene, model, cut_frame, horizon_seconds, root_motion, blend_frames,
                   skeleton, pad_history)  # fmt: skip
    label = f"predicting {plan.horizon / 25:.2f} s with {plan.predictor.name}"
    result = run_steps(predict_steps(plan), lambda done: report(0.2 + 0.5 * done, label))
    report(0.8, "writing keys and comparing with the take")
    return commit(plan, result)


def measure_error(
    obj, binding, instants: np.ndarray, truth_action, scene
) -> tuple[np.ndarray, np.ndarray]:
    """Per-frame MPJPE between the action ``obj`` plays now and ``truth_action``, both
    sampled at the scene ``instants``: the mapped joints of the canonical skeleton,
    root zeroed, in canonical mm and in scene units. -> (T,), (T,)."""
    predicted = rig.read_motion(obj, binding, instants, scene)
    with playing(obj, truth_action):
        truth = rig.read_motion(obj, binding, instants, scene)
    skeleton = binding.skeleton
    joints = np.flatnonzero(binding.mapped)
    error = np.linalg.norm(
        forward_kinematics(predicted.frames, skeleton, zero_root=True)[:, joints]
        - forward_kinematics(truth.frames, skeleton, zero_root=True)[:, joints],
        axis=-1,
    ).mean(-1)
    return error, error * binding.rig_scale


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
