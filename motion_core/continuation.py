"""One continuation, bpy-free: canonical motion in, canonical motion out.

The core call behind the add-on's Continue Motion operator and the batch command
line. :func:`continue_motion_steps` takes the history as
:class:`~motion_core.motion.CanonicalMotion` (absolute root, mm, rows at the
predictor's own rate, the last one at the cut; the motion carries its skeleton and
rate) and returns a :class:`Continuation` of the same form. It runs in three steps:

1. **the model's edge** (:func:`motion_core.model_edge.model_input`): the take coded the
   data set's way, expmaps continuous, joints far outside the training data held;
2. **the decision** (:func:`motion_core.recipe.decide`): one pure function reads the
   options, the predictor's traits and the take's into a frozen
   :class:`~motion_core.recipe.Recipe` (mirror, drift removal, the model's lead and what
   plays on after it, the check on the take, the root mode, travel on feet, the foot
   lock);
3. **the passes** (:func:`motion_core.passes.passes_for`): the recipe executed as an
   ordered list of named mechanism passes (predict, play the history on, check on the
   take, blend the seam, keep the trust, continue the root, travel on planted feet,
   assemble, hold planted feet).

The result carries the recipe and what the passes found (the trust, whether feet were
held); its ``method`` is the recipe in words (:func:`motion_core.recipe.describe`).
Every tuned number is in :mod:`motion_core.tuning`. Axes are the canonical frame's
(Y up, facing +Z).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, replace

import numpy as np

from motion_core import runtime
from motion_core.baselines import BASELINES
from motion_core.errors import ContinuationError
from motion_core.history_match import min_history_rows
from motion_core.kinematics import forward_kinematics
from motion_core.model_edge import model_input
from motion_core.motion import CanonicalMotion
from motion_core.passes import PREDICT, Work, execute, passes_for, shaping_passes
from motion_core.recipe import (
    LONG_METHODS,
    ROOT_MODES,
    Options,
    Recipe,
    Trust,
    decide,
    describe,
    lead_rows,
    played_from_lag,
)
from motion_core.skeleton import ROW_RATE_HZ, Skeleton
from motion_core.steps import run_steps
from motion_core.tuning import TUNING
from motion_core.variations import distinct_lags

__all__ = ["ContinuationError", "run_steps"]  # defined elsewhere, part of the core call's face

# Limits of what one run may ask for (not tuning: what the panel and the batch accept).
MAX_HORIZON_SECONDS = 60.0
MAX_BLEND_SECONDS = 1.0
MAX_VARIATIONS = 8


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
    root) starts with the cut itself, then the H predicted rows; ``recipe`` is what made
    it, ``trust`` and ``feet_held`` what its passes found."""

    motion: CanonicalMotion
    recipe: Recipe
    trust: Trust
    feet_held: bool  # the foot lock moved a planted foot
    held_joints: tuple[str, ...]  # kept at the take's pose at the cut (outside training)
    warnings: tuple[str, ...]

    @property
    def model(self) -> str:
        return self.recipe.predictor

    @property
    def skeleton(self) -> Skeleton:
        return self.motion.skeleton

    @property
    def history_plays_on(self) -> bool:
        """The take's own history took over from the model."""
        return self.recipe.history_plays_on

    @property
    def method(self) -> str:
        """What made the motion, in words (the panel and reports show it)."""
        return describe(self.recipe, self.trust, self.feet_held, self.motion.rate_hz)


def _continuation(work: Work) -> Continuation:
    take = work.take
    held = tuple(take.history.skeleton.joint_names[j] for j in take.held)
    return Continuation(work.motion, work.recipe, work.trust, work.feet_held, held,
                        take.warnings)


def _prepared(history: CanonicalMotion, predictor, horizon: int, options: dict) -> Work:
    """The take at the model's edge and the decision on it."""
    if getattr(predictor, "output", "expmap") != "expmap":
        raise ValueError(f"{predictor.name} predicts joint positions: pick an angle model")
    take = model_input(history, predictor)
    recipe = decide(Options(horizon, **options), predictor, take.history)
    return Work(take, predictor, recipe, recipe.predicted_rows)


def continue_motion_steps(history: CanonicalMotion, predictor, horizon: int, **options):
    """Continue ``history`` (the last row at the cut) by ``horizon`` rows at its own
    rate; ``options`` are :class:`~motion_core.recipe.Options`' (``blend_rows``,
    ``root``, ``long_method``, ``remove_drift``, ``self_check``). A generator: yields
    the fraction predicted after each pass of the predictor, and returns the
    :class:`Continuation`."""
    work = _prepared(history, predictor, horizon, options)
    work = yield from execute(passes_for(work.recipe), work)
    return _continuation(work)


def continue_variations_steps(history: CanonicalMotion, predictor, horizon: int, count: int,
                              **options):
    """``count`` different continuations of one cut (the same options as
    :func:`continue_motion_steps`): the first is exactly :func:`continue_motion_steps`'s;
    each other one is the model's longer lead handed over to the take's own
    continuation from another of its distinct matches
    (:func:`motion_core.variations.distinct_lags`, :func:`motion_core.recipe.played_from_lag`),
    the best ones first. The model runs once. A generator like
    :func:`continue_motion_steps`; returns a list of :class:`Continuation`, fewer than
    ``count`` where the history holds fewer distinct matches (the first's warnings say
    so). Raises :class:`ContinuationError` where no variation can differ (a baseline,
    a horizon within the model's lead, a history too short to match)."""
    rate_hz, lead = history.rate_hz, TUNING.variation_lead_seconds
    work = _prepared(history, predictor, horizon, options)
    if not work.recipe.learned:
        raise ContinuationError(
            f"variations follow a trained model's lead with the take's own history; "
            f"{predictor.name} is a baseline: pick DGCN or CHA, or make one continuation"
        )
    if horizon <= lead * rate_hz:
        raise ContinuationError(
            f"variations differ only after the model's first {lead:g} s: predict "
            "further than that, or make one continuation"
        )
    if len(history) < min_history_rows(rate_hz):
        raise ContinuationError(
            f"variations play on from the take's own history, which needs "
            f"{min_history_rows(rate_hz) / rate_hz:.2f} s before the cut: move the cut later "
            "or make one continuation"
        )
    # The model predicts once, as far as the default or a variation uses its rows.
    variation_rows = lead_rows(lead, horizon, rate_hz)
    work = replace(work, predict_rows=max(work.predict_rows, variation_rows))
    predicted = yield from execute((PREDICT,), work)
    first = yield from execute(shaping_passes(work.recipe), predicted)
    # The default's own match (the best) is not played twice. The others are the
    # take's own motion played on: choices offered, at full strength.
    skip = int(work.recipe.history_plays_on)
    lags = distinct_lags(work.take.rows, rate_hz, count - 1 + skip)[skip:]
    out = [_continuation(first)]
    for lag in lags:
        variation = replace(predicted, recipe=played_from_lag(work.recipe, lag, rate_hz))
        done = yield from execute(shaping_passes(variation.recipe), variation)
        out.append(_continuation(done))
    if len(out) < count:
        note = (f"only {len(out)} distinct continuations of {count}: the history before the "
                "cut holds no more stretches far enough apart to play on from")
        out[0] = replace(out[0], warnings=(*out[0].warnings, note))
    return out


def continue_motion(history: CanonicalMotion, predictor, horizon: int, **options) -> Continuation:
    """:func:`continue_motion_steps` in one go (the same keyword options)."""
    return run_steps(continue_motion_steps(history, predictor, horizon, **options))
