"""One continuation, bpy-free: canonical motion in, canonical motion out.

This is the core call behind the add-on's Continue Motion operator and the
batch command line. :func:`continue_motion_steps` takes the history as
:class:`~motion_core.retarget.CanonicalMotion` (absolute root, mm, rows at the
predictor's own rate, the last one at the cut) and returns the continuation in
the same form; the data sets' row coding of the root is done here, once each
way, and nowhere else on the add-on's path:

* **inputs the model knows**: every joint's exponential maps are made
  continuous over time (an axis flip near pi is no jump), and joints whose
  values lie far outside the model's training data (e.g. toes and finger ends,
  which the data sets barely animate) are held at the training mean for the
  model and keep the take's own pose in the result; both are reported;
* the predictor continues the rows (:meth:`motion_core.runtime.Predictor.passes`
  owns the chaining of passes), and a learned one also their mirror image: the two
  continuations are averaged, the mirrored one mirrored back (:mod:`motion_core.mirror`);
* past the model's lead the take's own history plays on (``long_method``, by default
  ``history``: the take's own cycle after 0.4 s where it repeats closely, the moment
  that best matches the cut after the model's first second where it does not);
* where the model goes on alone (the horizon within its lead, or ``model``), it is
  checked on the take itself: it continues a few earlier moments of the history, whose
  continuations are known, and its prediction is then trusted as far as that
  check says it beats holding the pose, and no further where trusting it less does
  about as well (:func:`check_on_take`);
* the seam is blended: the prediction is offset, per joint, towards the
  observed motion's own next row (its last angular velocity continued), and the
  offset fades out over ``blend_rows``;
* the root is handled apart, as an absolute trajectory: its heading and
  ground-plane position either continue the speed and turning rate observed over
  the last ``ROOT_HISTORY_SECONDS`` (``root="continue"``) or stay where they were
  at the cut (``"in_place"``). Its tilt and height come from the prediction where
  the model predicts the root (CHA), kept within the heights the history visited
  plus a margin, so a long prediction cannot sink the hips into the floor; where
  it does not (DGCN, the baselines) they stay as they were at the cut: repeating
  H3.6M's last per-frame root delta would keep the body tipping over. With
  ``"continue"`` the ground path then follows the feet: wherever a foot is planted
  the root moves by what that foot pushed (:func:`motion_core.travel.ground_on_planted_feet`,
  the push calibrated on the history, never back against the way of travel), so a
  prediction whose legs stop does not skate on at the observed speed, and then every
  foot on the ground is held where it landed, the legs bent to keep it there
  (:func:`motion_core.foot_lock.lock_planted_feet`; a model's continuations only: a
  baseline stays itself).

Axes are the canonical frame's (Y up, facing +Z).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np

from motion_core import runtime
from motion_core.baselines import BASELINES, constant_velocity
from motion_core.datasets import ROW_RATE_HZ
from motion_core.foot_lock import FLOOR_SECONDS, lock_planted_feet
from motion_core.history_match import (
    HANDOVER_S,
    hand_over_to_history,
    is_periodic,
    min_history_rows,
    rows_for,
)
from motion_core.kinematics import forward_kinematics
from motion_core.mirror import halfway_rows, mirrored_rows
from motion_core.retarget import CanonicalMotion
from motion_core.root_motion import absolute_to_rows, heading, rows_to_trajectory, yaw_matrix
from motion_core.rotations import expmap_make_continuous, expmap_to_rotmat, rotmat_to_expmap
from motion_core.skeleton import Skeleton, skeleton_for_width
from motion_core.travel import ground_on_planted_feet
from motion_core.variations import LEAD_S, distinct_lags, hand_over_to_lag

ROOT_MODES = ("continue", "in_place")
# The window the root's speed and turn rate come from: about two gait cycles, so the
# pelvis's own sway from step to step (10-20 degrees of yaw) is not taken for a turn.
ROOT_HISTORY_SECONDS = 2.0
# A walk that turns keeps turning; a body that turns on the spot or while it shifts
# its weight (a kick, a spin) is moving, not walking a curve: the turn goes on in full
# from the upper ground speed, not at all below the lower one. (On the corpus the walks
# travel at 1.0-2.0 m/s, a kick shifts at 0.1-0.3 m/s while turning at up to 4 rad/s.)
TURN_SPEEDS_MM_S = (300.0, 800.0)
TURN_FADE_SECONDS = 0.5
# A foot joint within this of the lowest it went in the history is on the ground:
# planted feet carry the body, so the root travels as they push it, and a body that
# stops moving its legs stops travelling instead of skating on. A take that never had
# every foot off the ground (a walk, a dance) keeps its lowest foot planted throughout.
CONTACT_MM = 50.0
FOOT_LOCK_MM = 20.0  # an ankle or toe this near the lowest it went in the second before stays
MAX_HORIZON_SECONDS = 60.0
MAX_BLEND_SECONDS = 1.0
MAX_VARIATIONS = 8
HISTORY_SECONDS = 2.0  # the history the models are built around (CHA reads this much)
# What the add-on reads before the cut where the take has it: the take's own cycle
# needs more than one stride of history (a 1.7 s stride is 1.15 cycles in 2 s), the
# models read their last rows.
CYCLE_HISTORY_SECONDS = 4.0
# Normalised distance from the training data (|value - mean| / std) past which a
# joint is held for the model; a real take's animated joints stay well under it
# (95 % of a CMU test take's values are under 2.8), rig conventions on toes and
# fingers reach 100-300.
HOLD_Z = 8.0
WARN_Z = 4.0
HEIGHT_MARGIN_MM = 100.0
# How continuations go on past the model's first moments (benchmarks/long_horizon.py
# measures them; motion_core.history_match has the figures behind the default).
LONG_METHODS = {
    "history": "the model first, then the moment of the take that best matches the cut "
    "played on: after 0.4 s where the take repeats, after the model's first second where not",
    "history-if-periodic": "the model first, then the take's own cycle where it repeats",
    "model": "the model alone, pass after pass",
}
# Where the take does not repeat, the model leads for its own first second (where it
# beats the take's history: H3.6M S5 72.0 mm at 0-1 s against 76.9 when handing over
# at 0.4 s), then the best match plays on so the motion stays alive (joint speed at
# 2-4 s 0.89 of the truth's against 0.49 with the model alone, for 188.2 mm against
# 185.1; benchmarks/long_horizon.py).
LATE_HANDOVER_S = 1.0
# The check on the take (check_on_take): the model's continuation made at earlier
# moments of the history, a quarter of a second apart, each compared with the second
# of the take that followed. The trust is reached over a ramp the check picks too: the
# model's first moments, where it is surest, are kept, for longer where it does well.
# Picking the ramp (against 1 s always; before the mirror average and the margin), on
# the real-take corpus (benchmarks/real_takes.py, dgcn, 1 s): a wave 1.33 / 1.06 -> 1.05
# / 1.02 of holding's error at 400 ms / 1 s, the mean 0.83 / 0.82 -> 0.82 / 0.81; on
# H3.6M's test takes, the model's own data, 36.5 -> 37.0 mm at 0-400 ms and 71.2 ->
# 71.5 at 0-1 s (benchmarks/long_horizon.py, 1 s).
CHECK_SECONDS = 1.0
CHECK_MOMENTS = 8
CHECK_STRIDE_SECONDS = 0.25
TRUST_LEVELS = np.linspace(0.0, 1.0, 5)
RAMP_CHOICES_SECONDS = (0.1, 0.25, 0.5, 1.0)
# A few earlier moments are a noisy guide to the cut: a choice within this fraction of
# the best one's error counts as good as it, and of those the one keeping least of the
# model is taken. With the 0.1 s ramp, on the corpus (with the mirror average): the
# worst take 1.15 -> 1.08 of holding's error at 1 s, a wave 1.000 -> 0.992; on H3.6M's
# test takes 36.6 -> 37.5 mm at 0-400 ms, 71.2 -> 72.1 at 0-1 s.
CHECK_MARGIN = 0.01


class Trust(NamedTuple):
    """How far the model is trusted (``level``: 1 the prediction, 0 the pose held) and
    how soon after the seam that is reached (``ramp_seconds``)."""

    level: float
    ramp_seconds: float


FULL_TRUST = Trust(1.0, RAMP_CHOICES_SECONDS[-1])


class ContinuationError(ValueError):
    """Input that cannot be continued; the message says what to do. Nothing was changed."""


# The menus' model families, best measured on real takes first: a family takes the
# weights of the rig's skeleton (``dgcn`` on an H3.6M mapping -> ``dgcn-h36m``).
MODEL_FAMILIES = {
    "dgcn": ("DGCN", "Densely connected GCN"),
    "cha": ("CHA", "Convolutional Hierarchical Autoencoder"),
}
# The skeleton whose models continue real takes best, whatever the bone names suggest:
# on the real-take corpus (benchmarks/real_takes.py) dgcn-h36m beat holding the last
# pose on 6 of 10 mapped takes at 1 s, dgcn-cmu (at its data's 60 Hz) on 3.
DEFAULT_SKELETON = "h36m"


def resolve_predictor(choice: str, skeleton: str, extra_folders=()) -> runtime.Predictor:
    """A menu choice -> predictor: a family (``cha``) takes the skeleton's weights
    (``cha-h36m``); anything else is a name or file :func:`runtime.load` knows.
    Raises :class:`ContinuationError` saying what to pick instead."""
    name = f"{choice}-{skeleton}" if choice in MODEL_FAMILIES else choice
    try:
        predictor = runtime.load(name, extra_folders)
    except KeyError:
        raise ContinuationError(
            f"no {MODEL_FAMILIES.get(choice, (choice,))[0]} weights for the {skeleton} "
            f"skeleton are installed ({name}.npz); pick another model"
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


def preferred_skeleton(choice: str, extra_folders=()) -> str:
    """The skeleton a menu choice runs best on: a named model's own, else (families and
    baselines run on either) :data:`DEFAULT_SKELETON`."""
    if choice in MODEL_FAMILIES or choice in BASELINES:
        return DEFAULT_SKELETON
    try:
        return runtime.load(choice, extra_folders).skeletons[0]
    except (KeyError, runtime.WeightsError):
        return DEFAULT_SKELETON  # resolve_predictor says what is wrong with it


def model_rate(predictor: runtime.Predictor, skeleton: str) -> float:
    """Rows per second the predictor works at: its training data's real rate, or for
    rate-free baselines the rig's skeleton's data rate."""
    return predictor.rate_hz or ROW_RATE_HZ[skeleton]


def joint_error(
    predicted: CanonicalMotion, truth: CanonicalMotion, skeleton: Skeleton, joints: np.ndarray
) -> np.ndarray:
    """Mean distance (mm) of the chosen joints, root zeroed, between two motions of the
    canonical skeleton. (T, ...) x2, joint indices (N,) -> (T,)."""
    positions = [forward_kinematics(m.frames, skeleton, zero_root=True)[:, joints]
                 for m in (predicted, truth)]
    return np.linalg.norm(positions[0] - positions[1], axis=-1).mean(-1)


def _is_finite_number(value) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)


@dataclass(frozen=True)
class ContinuationSettings:
    """What one Continue Motion run is asked to do: the one value that travels from the
    panel or the batch to the core. Checked when made; raises :class:`ContinuationError`."""

    model: str = "dgcn"  # a family (dgcn, cha), a baseline, a weights name or file
    cut_frame: int = 1  # last observed scene frame
    horizon_seconds: float = 1.0
    root_motion: str = "continue"
    blend_seconds: float = 0.12
    skeleton: str = "AUTO"  # or a skeleton name: which canonical skeleton to map to
    pad_history: bool = False  # repeat the first pose where the take is shorter than needed
    long_method: str = "history"  # one of LONG_METHODS
    remove_drift: bool = True  # see without_drift
    variations: int = 1  # continuations made of the cut (continue_variations_steps)
    self_check: bool = True  # see check_on_take

    def __post_init__(self):
        cut, horizon = self.cut_frame, self.horizon_seconds
        if not _is_finite_number(cut):
            raise ContinuationError(f"the cut must be a scene frame number, not {cut!r}")
        if cut != int(cut):
            raise ContinuationError(
                f"the cut must be a whole scene frame (keys start there), not {cut}"
            )
        object.__setattr__(self, "cut_frame", int(cut))
        if not _is_finite_number(horizon):
            raise ContinuationError(f"the horizon must be a number of seconds, not {horizon!r}")
        if not 0 < horizon <= MAX_HORIZON_SECONDS:
            raise ContinuationError(
                f"the horizon must be more than 0 and at most {MAX_HORIZON_SECONDS:.0f} s, "
                f"not {horizon:g} s"
            )
        if self.root_motion not in ROOT_MODES:
            raise ContinuationError(
                f"root motion must be one of {', '.join(ROOT_MODES)}, not {self.root_motion!r}"
            )
        if self.long_method not in LONG_METHODS:
            raise ContinuationError(
                f"the long-continuation method must be one of {', '.join(LONG_METHODS)}, "
                f"not {self.long_method!r}"
            )
        count = self.variations
        if not (isinstance(count, numbers.Integral) and not isinstance(count, bool)
                and 1 <= count <= MAX_VARIATIONS):
            raise ContinuationError(
                f"variations must be a whole number from 1 to {MAX_VARIATIONS}, not {count!r}"
            )
        blend = self.blend_seconds
        if not (_is_finite_number(blend) and 0 <= blend <= MAX_BLEND_SECONDS):
            raise ContinuationError(
                f"the seam blend must be 0 to {MAX_BLEND_SECONDS:g} s, not {blend!r}"
            )


@dataclass(frozen=True)
class Continuation:
    """The continuation of a take: ``motion`` (1 + H rows at the model's rate, absolute
    root) starts with the cut itself, then the H predicted rows."""

    motion: CanonicalMotion
    model: str
    skeleton: Skeleton
    held_joints: tuple[str, ...]  # kept at the take's pose at the cut (outside training)
    warnings: tuple[str, ...]
    method: str  # what made the motion, in words (the panel and reports show it)
    history_plays_on: bool = False  # the take's own history took over from the model


# ---- the root ------------------------------------------------------------------
def _turn_ground(xz: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """Rotate ground-plane vectors (x, z) about +Y. (..., 2), (...) -> (..., 2)."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.stack([c * xz[..., 0] + s * xz[..., 1], -s * xz[..., 0] + c * xz[..., 1]], -1)


def _root_history(rate_hz: float) -> slice:
    """The last :data:`ROOT_HISTORY_SECONDS` of rows (at least two)."""
    return slice(-max(2, int(round(ROOT_HISTORY_SECONDS * rate_hz))), None)


def continue_root(
    observed: tuple[np.ndarray, np.ndarray], predicted: tuple[np.ndarray, np.ndarray] | None,
    mode: str, rate_hz: float, horizon: int | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The root trajectory after the cut: heading and ground position by ``mode`` (from
    the last :data:`ROOT_HISTORY_SECONDS` of rows at ``rate_hz``; a turn goes on only
    while the root travels, :data:`TURN_SPEEDS_MM_S`); tilt and height from the prediction, the
    height kept within what the history visited plus :data:`HEIGHT_MARGIN_MM`, or, for
    a model that does not predict the root (``predicted`` None), as they were at the cut
    for ``horizon`` rows.

    Trajectories are (positions (T, 3) mm, rotations (T, 3, 3)); returns (H, 3), (H, 3, 3).
    """
    if mode not in ROOT_MODES:
        raise ValueError(f"root motion must be one of {ROOT_MODES}, not {mode!r}")
    obs_positions, obs_rotations = observed
    if predicted is None:
        predicted = (np.repeat(obs_positions[-1:], horizon, 0),
                     np.repeat(obs_rotations[-1:], horizon, 0))
    pred_positions, pred_rotations = predicted
    horizon = len(pred_positions)
    steps = np.arange(1, horizon + 1, dtype=np.float64)
    yaw_last = heading(obs_rotations[-1])
    recent = _root_history(rate_hz)
    if mode == "continue" and len(obs_positions) >= 2:
        yaws = np.unwrap(heading(obs_rotations[recent]))
        turn_rate = np.polyfit(np.arange(len(yaws)), yaws, 1)[0]  # the trend, not the sway
        # Each recent ground step seen in the heading frame it ended in, so a
        # turning walk keeps curving while its heading keeps turning.
        ground_steps = np.diff(obs_positions[recent][:, [0, 2]], axis=0)
        step_local = _turn_ground(ground_steps, -yaws[1:]).mean(0)
        low, high = TURN_SPEEDS_MM_S
        travelling = np.clip((np.linalg.norm(step_local) * rate_hz - low) / (high - low), 0, 1)
        # The turn fades over TURN_FADE_SECONDS: where the take keeps turning that is
        # most of the turn, and where it stops (a kick, the end of a curve) it cannot
        # spin the body round.
        fade = TURN_FADE_SECONDS * rate_hz
        yaw_path = yaw_last + travelling * turn_rate * fade * (1.0 - np.exp(-steps / fade))
        ground_steps = _turn_ground(np.broadcast_to(step_local, (horizon, 2)), yaw_path)
        ground = obs_positions[-1, [0, 2]] + np.cumsum(ground_steps, axis=0)
    else:
        yaw_path = np.full(horizon, yaw_last)
        ground = np.repeat(obs_positions[-1:, [0, 2]], horizon, axis=0)
    positions = np.empty((horizon, 3))
    positions[:, [0, 2]] = ground
    heights = obs_positions[:, 1]
    positions[:, 1] = np.clip(
        pred_positions[:, 1], heights.min() - HEIGHT_MARGIN_MM, heights.max() + HEIGHT_MARGIN_MM
    )
    tilt = yaw_matrix(-heading(pred_rotations)) @ pred_rotations
    return positions, yaw_matrix(yaw_path) @ tilt


# ---- the joints ----------------------------------------------------------------
def blend_seam(observed: np.ndarray, predicted: np.ndarray, blend_rows: int) -> np.ndarray:
    """Offset the joints' predicted rotations towards the observed motion's own next
    row, fading the offset out over ``blend_rows``. (T, W), (H, W) -> (H, W)."""
    if blend_rows <= 0 or len(observed) < 2:
        return predicted
    joints = (observed.shape[-1] - 3) // 3

    def rotations(frames: np.ndarray) -> np.ndarray:  # (..., W) -> (..., J, 3, 3)
        return expmap_to_rotmat(frames[..., 3:].reshape(frames.shape[:-1] + (joints, 3)))

    expected_next = constant_velocity(observed[-2:], 1)[0]
    offset = rotmat_to_expmap(rotations(expected_next) @ rotations(predicted[0]).swapaxes(-1, -2))
    count = min(blend_rows, len(predicted))
    weights = 1.0 - np.arange(count) / blend_rows  # 1 at the seam, fading to 0
    out = predicted.copy()
    faded = expmap_to_rotmat(offset[None] * weights[:, None, None])
    out[:count, 3:] = rotmat_to_expmap(faded @ rotations(predicted[:count])).reshape(count, -1)
    out[:count, :3] += (expected_next[:3] - predicted[0, :3]) * weights[:, None]
    return out


def joints_outside_training(
    rows: np.ndarray, stats: tuple[np.ndarray, np.ndarray] | None, skeleton: Skeleton
) -> np.ndarray:
    """Each non-root joint's largest normalised distance from the training data over
    the rows, max over its three columns (0 where there are no statistics or the
    column never moves in the data). (T, W) -> (J,)."""
    distance = np.zeros(skeleton.num_joints)
    if stats is None:
        return distance
    mean, std = stats
    animated = std > 1e-3  # constant columns are stored with std 1; they carry no signal
    z = np.where(animated, np.abs(rows - mean) / np.where(animated, std, 1.0), 0.0).max(0)
    distance[1:] = z[6:].reshape(-1, 3).max(-1)  # columns 6.. are joints 1..
    return distance


def condition_history(
    frames: np.ndarray, predictor, skeleton: Skeleton
) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]:
    """The history as the model should see it. (T, W) -> (continuous (T, W): every
    joint's exponential maps made continuous over time, for_model (T, W): the same
    with joints far outside the training data held at its mean, held joint indices,
    warnings)."""
    continuous = frames.copy()
    joints = continuous[:, 3:].reshape(len(frames), -1, 3)
    continuous[:, 6:] = expmap_make_continuous(joints[:, 1:]).reshape(len(frames), -1)
    distance = joints_outside_training(continuous, predictor.stats, skeleton)
    held = np.flatnonzero(distance > HOLD_Z)
    for_model = continuous.copy()
    warnings = []
    if len(held):
        columns = joint_columns(held)
        for_model[:, columns] = predictor.stats[0][columns]
        warnings.append(
            "far outside what the model was trained on, held at the take's pose: "
            + ", ".join(skeleton.joint_names[j] for j in held)
        )
    if len(unusual := np.flatnonzero((distance > WARN_Z) & (distance <= HOLD_Z))):
        warnings.append(
            "outside the usual range of the training data (the prediction may suffer): "
            + ", ".join(skeleton.joint_names[j] for j in unusual)
        )
    return continuous, for_model, held, warnings


def joint_columns(joints: np.ndarray) -> np.ndarray:
    """A row's columns of the given joints' exponential maps. (N,) -> (3N,)."""
    return (3 + 3 * np.asarray(joints)[:, None] + np.arange(3)).ravel()


def without_drift(predicted: np.ndarray, drifted: np.ndarray, last: np.ndarray) -> np.ndarray:
    """Take away what the predictor does with a motionless history: ``drifted``, its
    answer to the ``last`` observed row held still, is a drift of each joint that does
    not depend on the motion (a pull towards its training data's poses), undone joint by
    joint. (H, W), (H, W), (W,) -> (H, W).

    Measured on the real-take corpus (benchmarks/real_takes.py, dgcn-h36m, 14 takes,
    1 s): the mean ratio to holding the last pose went from 1.20 / 1.36 at 400 ms / 1 s
    to 0.92 / 1.00, the worst take from 5.61 (an idle) to 1.39; on the H3.6M protocol
    it costs 0-3 % (MPJPE 14.5 30.0 58.3 70.0 mm at 80-400 ms against 14.9 30.1 58.0
    69.2)."""
    joints = (last.shape[-1] - 3) // 3

    def rotations(rows: np.ndarray) -> np.ndarray:  # (..., W) -> (..., J, 3, 3)
        return expmap_to_rotmat(rows[..., 3:].reshape(rows.shape[:-1] + (joints, 3)))

    drift = rotations(drifted) @ rotations(last).swapaxes(-1, -2)
    out = predicted.copy()
    out[:, 6:] = rotmat_to_expmap(drift.swapaxes(-1, -2) @ rotations(predicted))[:, 1:].reshape(
        len(predicted), -1
    )
    return out


def _global_root(motion: CanonicalMotion) -> tuple[np.ndarray, np.ndarray]:
    """The root trajectory of canonical motion: (T, 3) mm, (T, 3, 3) column form."""
    return motion.root_positions, expmap_to_rotmat(motion.expmaps[:, 0]).swapaxes(-1, -2)


def continue_motion_steps(
    history: CanonicalMotion, predictor, horizon: int, blend_rows: int = 3,
    root: str = "continue", rate_hz: float | None = None,
    long_method: str = "history", remove_drift: bool = True,
    self_check: bool = True,
):
    """Continue ``history`` (T rows at ``rate_hz``, absolute root, the last at the cut)
    by ``horizon`` rows; past the model's first moments as ``long_method`` says. A
    generator: yields the fraction predicted after each pass of the predictor, and
    returns the :class:`Continuation`. ``rate_hz`` defaults to the predictor's own
    (:func:`model_rate`)."""
    rate_hz = rate_hz or _rate_of(history, predictor)
    model = yield from _model_rows(history, predictor, horizon, remove_drift)
    predicted, method, trust, hands_over = _default_rows(
        model, horizon, rate_hz, long_method, self_check, blend_rows
    )
    return _continuation(model, predicted, method, blend_rows, root, rate_hz, trust, hands_over)


def continue_variations_steps(
    history: CanonicalMotion, predictor, horizon: int, count: int, blend_rows: int = 3,
    root: str = "continue", rate_hz: float | None = None,
    long_method: str = "history", remove_drift: bool = True,
    self_check: bool = True,
):
    """``count`` different continuations of one cut (the same options as
    :func:`continue_motion_steps`): the first is exactly :func:`continue_motion_steps`'s;
    each other one is the model's first ``variations.LEAD_S`` handed over to the
    take's own continuation from another of its distinct matches
    (:func:`motion_core.variations.distinct_lags`), the best ones first. The model runs
    once. A generator like :func:`continue_motion_steps`; returns a list of
    :class:`Continuation`, fewer than ``count`` where the history holds fewer distinct
    matches (the first's warnings say so). Raises :class:`ContinuationError`
    where no variation can differ (a horizon within the model's lead, a history too
    short to match)."""
    rate_hz = rate_hz or _rate_of(history, predictor)
    if not predictor.trained:
        raise ContinuationError(
            f"variations follow a trained model's lead with the take's own history; "
            f"{predictor.name} is a baseline: pick DGCN or CHA, or make one continuation"
        )
    if horizon <= LEAD_S * rate_hz:
        raise ContinuationError(
            f"variations differ only after the model's first {LEAD_S:g} s: predict "
            "further than that, or make one continuation"
        )
    if len(history.frames) < min_history_rows(rate_hz):
        raise ContinuationError(
            f"variations play on from the take's own history, which needs "
            f"{min_history_rows(rate_hz) / rate_hz:.2f} s before the cut: move the cut later "
            "or make one continuation"
        )
    model = yield from _model_rows(history, predictor, horizon, remove_drift)
    first, method, trust, hands_over = _default_rows(
        model, horizon, rate_hz, long_method, self_check, blend_rows
    )
    # The default's own match (the best) is not played twice. The others are the
    # take's own motion played on: choices offered, at full strength.
    lags = distinct_lags(model.rows, rate_hz, count - 1 + hands_over)[hands_over:]
    out = [_continuation(model, first, method, blend_rows, root, rate_hz, trust, hands_over)]
    for lag in lags:
        played = hand_over_to_lag(model.rows, model.predicted, rate_hz, lag)
        text = f"{predictor.name}, then the take from {lag / rate_hz:.2f} s back"
        out.append(_continuation(model, played, text, blend_rows, root, rate_hz,
                                 history_plays_on=True))
    if len(out) < count:
        note = (f"only {len(out)} distinct continuations of {count}: the history before the "
                "cut holds no more stretches far enough apart to play on from")
        out[0] = replace(out[0], warnings=(*out[0].warnings, note))
    return out


@dataclass(frozen=True)
class _ModelRows:
    """The history in the data set's row coding and the model's continuation of it."""

    history: CanonicalMotion
    continuous: np.ndarray  # (T, W) the history's rows, expmaps continuous, absolute root
    rows: np.ndarray  # (T, W) the same, the root coded the data set's way
    model_rows: np.ndarray  # (T, W) the rows as the model sees them (held joints at its mean)
    predicted: np.ndarray  # (H, W) the model's rows, drift removed, held joints kept
    held: np.ndarray  # joint indices held at the take's pose
    warnings: tuple[str, ...]
    skeleton: Skeleton
    predictor: object
    remove_drift: bool


def _rate_of(history: CanonicalMotion, predictor) -> float:
    return model_rate(predictor, skeleton_for_width(history.frames.shape[-1]).name)


def _model_rows(history: CanonicalMotion, predictor, horizon: int, remove_drift: bool):
    """The model's continuation, pass by pass (yields the fraction done); -> _ModelRows."""
    frames = history.frames
    skeleton = skeleton_for_width(frames.shape[-1])
    if getattr(predictor, "output", "expmap") != "expmap":
        raise ValueError(f"{predictor.name} predicts joint positions: pick an angle model")
    continuous, for_model, held, warnings = condition_history(frames, predictor, skeleton)
    rows = absolute_to_rows(continuous, skeleton)  # the data set's own root coding
    model_rows = rows.copy()
    model_rows[:, 6:] = for_model[:, 6:]
    (predicted,) = yield from _predicted_rows(
        predictor, model_rows[None], rows[-1:], held, horizon, remove_drift
    )
    return _ModelRows(history, continuous, rows, model_rows, predicted, held, tuple(warnings),
                      skeleton, predictor, remove_drift)


def _predicted_rows(predictor, histories, last_rows, held, horizon, remove_drift):
    """The model's continuations of a batch of histories (B, T, W) (the model's rows),
    drift removed and held joints kept at ``last_rows`` (B, W), the take's own pose at
    each cut. Yields the fraction done after each pass; -> (B, H, W)."""
    # The histories, for the drift their last rows held still, and a learned model's
    # mirror images of both: one batch, one chain of passes, so progress and Esc cover all.
    still = np.repeat(histories[:, -1:], histories.shape[1], 1)
    batch = np.concatenate([histories, still]) if remove_drift else histories
    skeleton = skeleton_for_width(histories.shape[-1])
    if predictor.trained:
        batch = np.concatenate([batch, mirrored_rows(batch, skeleton)])
    try:
        for predicted in predictor.passes(batch, horizon):
            yield predicted.shape[1] / horizon
    except runtime.WeightsError as error:  # a model whose weights predict NaN
        raise ContinuationError(f"cannot use the weights file: {error}") from None
    predicted = np.asarray(predicted, dtype=np.float64)
    if predictor.trained:  # the two continuations averaged, the mirrored one mirrored back
        half = len(predicted) // 2
        predicted = halfway_rows(predicted[:half], mirrored_rows(predicted[half:], skeleton))
    count = len(histories)
    if remove_drift:
        predicted = np.stack([without_drift(predicted[i], predicted[count + i], histories[i, -1])
                              for i in range(count)])
    columns = joint_columns(held)
    predicted[:, :, columns] = last_rows[:, None, columns]  # the take's own pose
    return predicted


def trust_ramp(trust: Trust, rows: int, rate_hz: float) -> np.ndarray:
    """Per predicted row, how far it is taken from the pose (:func:`toward_pose`): all
    of the model at the seam, ``trust.level`` from ``trust.ramp_seconds`` on. -> (rows,)"""
    ramp = np.minimum(1.0, np.arange(1, rows + 1) / (trust.ramp_seconds * rate_hz))
    return 1.0 - (1.0 - trust.level) * ramp


def toward_pose(predicted: np.ndarray, pose: np.ndarray, trust) -> np.ndarray:
    """Each joint's predicted rotation taken ``trust`` of the way from ``pose`` along the
    shortest arc (1: the prediction, 0: the pose held); the root's columns unchanged.
    (..., H, W), (..., W), trust broadcast against (..., H) -> (..., H, W) (the leading
    shape broadcast: several trusts of one prediction in one call)."""
    joints = (pose.shape[-1] - 3) // 3
    held = expmap_to_rotmat(pose[..., 6:].reshape(pose.shape[:-1] + (1, joints - 1, 3)))
    moved = expmap_to_rotmat(predicted[..., 6:].reshape(predicted.shape[:-1] + (joints - 1, 3)))
    step = rotmat_to_expmap(held.swapaxes(-1, -2) @ moved) * np.asarray(trust)[..., None, None]
    kept = rotmat_to_expmap(held @ expmap_to_rotmat(step))  # (..., H, J - 1, 3)
    out = np.array(np.broadcast_to(predicted, kept.shape[:-2] + predicted.shape[-1:]))
    out[..., 6:] = kept.reshape(kept.shape[:-2] + (-1,))
    return out


def check_on_take(model: _ModelRows, horizon: int, rate_hz: float, blend_rows: int) -> Trust:
    """How far to trust the model on this take, judged on the take itself: the model
    continues up to :data:`CHECK_MOMENTS` earlier moments of the history, a
    :data:`CHECK_STRIDE_SECONDS` apart, each followed by :data:`CHECK_SECONDS` of known
    motion (or the horizon where shorter), seam blended as the continuation's is; of
    :data:`TRUST_LEVELS` reached over each of :data:`RAMP_CHOICES_SECONDS`, of the
    choices whose continuations, each taken that far from the pose at its moment
    (:func:`trust_ramp`), come within :data:`CHECK_MARGIN` of the closest to what the
    take did, the one keeping least of the model is kept. :data:`FULL_TRUST` where the
    history is too short to check.

    Measured (benchmarks/real_takes.py, benchmarks/long_horizon.py): on the real-take
    corpus the takes the model continues on its own come closer to holding or better
    (against no check: 14 -> 15 of 17 beat holding at 1 s, the worst 1.15 -> 1.08, a
    wave 1.12 -> 0.99, a CMU walk 0.94 -> 0.93); on H3.6M's test takes, the model's own
    data, it costs 1.6 mm at 0-400 ms and 1.8 mm at 0-1 s. Where the
    take's history plays on after the model's lead nothing is checked: damping a
    cycle was better by MPJPE there but kept a third less of the motion alive at
    2-4 s."""
    rows, predictor = model.rows, model.predictor
    length = min(horizon, int(round(CHECK_SECONDS * rate_hz)))
    stride = rows_for(CHECK_STRIDE_SECONDS, rate_hz)
    ends = [end for end in len(rows) - 1 - length - stride * np.arange(CHECK_MOMENTS)
            if end >= predictor.min_history - 1]
    if not ends:
        return FULL_TRUST
    first = predictor.min_history
    windows = np.stack([model.model_rows[end - first + 1 : end + 1] for end in ends])
    predicted = run_steps(
        _predicted_rows(predictor, windows, rows[ends], model.held, length, model.remove_drift)
    )
    blended = np.stack([blend_seam(rows[: end + 1], ahead, blend_rows)
                        for end, ahead in zip(ends, predicted, strict=True)])
    choices = [FULL_TRUST] + [Trust(level, ramp) for level in TRUST_LEVELS[:-1]
                              for ramp in RAMP_CHOICES_SECONDS]
    ramps = np.stack([trust_ramp(t, length, rate_hz) for t in choices])  # (C, length)
    candidates = toward_pose(blended, rows[ends], ramps[:, None])  # (C, moments, length, W)
    truth = np.stack([rows[end + 1 : end + 1 + length] for end in ends])
    positions, truth = (forward_kinematics(r, model.skeleton, zero_root=True)
                        for r in (candidates, truth))
    error = np.linalg.norm(positions - truth, axis=-1).mean(axis=(1, 2, 3))  # per choice
    good = np.flatnonzero(error <= error.min() * (1.0 + CHECK_MARGIN))
    return choices[good[np.argmin(ramps[good].mean(-1))]]  # the least of the model


def _default_rows(
    model: _ModelRows, horizon: int, rate_hz: float, long_method: str, self_check: bool,
    blend_rows: int,
) -> tuple[np.ndarray, str, Trust, bool]:
    """The default continuation's rows before the seam: the model's, the take's history
    played on after its lead as ``long_method`` says, else the model checked on the
    take. -> (rows (H, W), method in words, trust, whether the history plays on)."""
    predicted, method = model.predicted, model.predictor.name
    lead = _history_lead(model.rows, model.predictor, horizon, rate_hz, long_method)
    if lead is not None:
        predicted = hand_over_to_history(model.rows, predicted, rate_hz, lead)
        method += _played_on(lead)
    trust = _trust(model, self_check and lead is None, horizon, rate_hz, blend_rows)
    return predicted, method, trust, lead is not None


def _trust(model: _ModelRows, check: bool, horizon: int, rate_hz: float,
           blend_rows: int) -> Trust:
    """:func:`check_on_take` where asked for and the predictor learned (a baseline
    stays itself); else :data:`FULL_TRUST`."""
    if not (check and model.predictor.trained):
        return FULL_TRUST
    return check_on_take(model, horizon, rate_hz, blend_rows)


def _history_lead(
    rows: np.ndarray, predictor, horizon: int, rate_hz: float, long_method: str
) -> float | None:
    """How long the model leads before the take's own history plays on (seconds), or
    None where it does not: asked for (``history``: :data:`HANDOVER_S` where the take
    repeats, else :data:`LATE_HANDOVER_S`; ``history-if-periodic``: only where it
    repeats), a trained model (a baseline stays itself), a horizon reaching past the
    lead and history enough to match."""
    if long_method not in ("history", "history-if-periodic") or not predictor.trained:
        return None
    if len(rows) < min_history_rows(rate_hz):
        return None
    lead = model_lead_seconds(rows, rate_hz)
    if lead == LATE_HANDOVER_S and long_method == "history-if-periodic":
        return None
    return lead if horizon > lead * rate_hz else None


def model_lead_seconds(rows: np.ndarray, rate_hz: float) -> float:
    """How long the model leads before the take's own history plays on: :data:`HANDOVER_S`
    where the take repeats closely, else :data:`LATE_HANDOVER_S`. (T, W) -> seconds."""
    return HANDOVER_S if is_periodic(rows, rate_hz) else LATE_HANDOVER_S


def _played_on(lead: float) -> str:
    """What plays after the model's lead, in words."""
    if lead == HANDOVER_S:
        return f", then the take's own cycle from {lead:g} s"
    return f", then the best-matching moment of the take from {lead:g} s"


def _continuation(
    model: _ModelRows, predicted: np.ndarray, method: str, blend_rows: int, root: str,
    rate_hz: float, trust: Trust = FULL_TRUST, history_plays_on: bool = False,
) -> Continuation:
    """Predicted rows (H, W) -> the Continuation: the seam blended, taken ``trust.level``
    of the way from the pose at the cut (reached over ``trust.ramp_seconds``), the root
    continued (travelling on the planted feet,
    :func:`motion_core.travel.ground_on_planted_feet`)."""
    if root not in ROOT_MODES:
        raise ValueError(f"root motion must be one of {ROOT_MODES}, not {root!r}")
    history, rows, skeleton = model.history, model.rows, model.skeleton
    horizon = len(predicted)
    predicted = blend_seam(rows, predicted, blend_rows)
    if trust.level < 1.0:
        predicted = toward_pose(predicted, rows[-1], trust_ramp(trust, horizon, rate_hz))
        method += (f", {trust.level:.0%} of the way from the pose after {trust.ramp_seconds:g} s "
                   "(a check on the take)")
    observed_root = _global_root(history)
    predicted_root = None
    if model.predictor.predicts_root:  # the predicted rows continue the observed ones
        positions, rotations = rows_to_trajectory(
            np.concatenate([rows[-1:], predicted]), skeleton,
            start_position=observed_root[0][-1], start_rotation=observed_root[1][-1],
        )
        predicted_root = (positions[1:], rotations[1:])
    positions, rotations = continue_root(observed_root, predicted_root, root, rate_hz, horizon)
    if root == "continue":
        recent = _root_history(rate_hz)
        positions[:, [0, 2]] = ground_on_planted_feet(
            skeleton, model.rows[recent], (observed_root[0][recent], observed_root[1][recent]),
            predicted, (positions, rotations), rate_hz, CONTACT_MM,
        )
    expmaps = predicted[:, 3:].reshape(len(predicted), -1, 3)
    expmaps[:, 0] = rotmat_to_expmap(rotations.swapaxes(-1, -2))
    motion = CanonicalMotion(
        np.concatenate([history.root_positions[-1:], positions]),
        np.concatenate([model.continuous[-1:, 3:].reshape(1, -1, 3), expmaps]),
    )
    # In place, a walk's feet cannot stay where they stepped; a baseline stays itself.
    if root == "continue" and model.predictor.trained:
        before = model.continuous[-rows_for(FLOOR_SECONDS, rate_hz) - 1 : -1]  # the floor
        frames = motion.frames
        locked = lock_planted_feet(np.concatenate([before, frames]), skeleton,
                                   FOOT_LOCK_MM, rate_hz, len(before) + 1, model.held)
        if not np.array_equal(locked[len(before):], frames):
            motion = CanonicalMotion.from_frames(locked[len(before):])
            method += ", planted feet held"
    held_names = tuple(skeleton.joint_names[j] for j in model.held)
    return Continuation(motion, model.predictor.name, skeleton, held_names, model.warnings,
                        method, history_plays_on)


def continue_motion(history: CanonicalMotion, predictor, horizon: int, **options) -> Continuation:
    """:func:`continue_motion_steps` in one go (the same keyword options)."""
    return run_steps(continue_motion_steps(history, predictor, horizon, **options))


def run_steps(steps, progress=None):
    """Drain a step generator (calling ``progress(value)`` on each yield); -> its result."""
    while True:
        try:
            value = next(steps)
        except StopIteration as done:
            return done.value
        if progress is not None:
            progress(value)
