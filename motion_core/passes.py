"""The core call's passes: a :class:`~motion_core.recipe.Recipe` executed in order.

Each pass is mechanism only: it reads the work so far and the recipe's fields and
calls one mechanism module (:mod:`model_edge`, :mod:`history_match`,
:mod:`self_check`, :mod:`seam`, :mod:`root_travel`, :mod:`foot_lock`); which passes
run, and with what, the recipe has already decided (:func:`passes_for`).
"""

from __future__ import annotations

import types
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np

from motion_core.foot_lock import lock_planted_feet
from motion_core.history_match import hand_over_to_history
from motion_core.model_edge import ModelInput, predict_rows
from motion_core.motion import CanonicalMotion
from motion_core.recipe import FULL_TRUST, Recipe, Trust
from motion_core.root_travel import (
    continue_root,
    ground_on_planted_feet,
    recent_rows,
    root_trajectory,
)
from motion_core.rotations import rotmat_to_expmap
from motion_core.seam import blend_seam, toward_pose, trust_ramp
from motion_core.self_check import check_on_take
from motion_core.tuning import TUNING


@dataclass(frozen=True)
class Work:
    """One continuation as its passes build it."""

    take: ModelInput
    predictor: object
    recipe: Recipe
    predict_rows: int  # rows the model predicts (the recipe's, or more for variations)
    predicted: np.ndarray | None = None  # (H, W) the model's own rows (data-set coding)
    rows: np.ndarray | None = None  # (H, W) the continuation's rows, shaped so far
    trust: Trust = FULL_TRUST
    root: tuple[np.ndarray, np.ndarray] | None = None  # (H, 3) mm, (H, 3, 3) after the cut
    motion: CanonicalMotion | None = None  # the cut, then the H rows, absolute root
    feet_held: bool = False


class Pass(NamedTuple):
    name: str
    run: Callable  # Work -> Work, or a generator yielding progress and returning the Work


def predict(work: Work):
    """The model's continuation of the take (and of its mirror, drift removed), as far
    as it is used; the rows past that (the take plays on there) repeat its last."""
    take, recipe = work.take, work.recipe
    (predicted,) = yield from predict_rows(
        work.predictor, take.model_rows[None], take.rows[-1:], take.held, work.predict_rows,
        take.history.skeleton, recipe.mirror, recipe.remove_drift,
    )
    unused = recipe.horizon_rows - len(predicted)
    predicted = np.concatenate([predicted, np.repeat(predicted[-1:], unused, 0)])
    return replace(work, predicted=predicted, rows=predicted)


def play_history_on(work: Work) -> Work:
    """After the model's lead, the take's own history (its best match, or a lag)."""
    take, recipe = work.take, work.recipe
    rows = hand_over_to_history(take.rows, work.predicted, take.history.rate_hz,
                                recipe.lead_seconds, recipe.lag_rows)
    return replace(work, rows=rows)


def check(work: Work) -> Work:
    """How far the model going on alone is trusted, judged on the take."""
    return replace(work, trust=check_on_take(work.take, work.predictor, work.recipe))


def blend(work: Work) -> Work:
    """The seam blended into the take's own next row."""
    return replace(work, rows=blend_seam(work.take.rows, work.rows, work.recipe.blend_rows))


def keep_trust(work: Work) -> Work:
    """The rows taken as far from the pose at the cut as the trust says."""
    if work.trust.level >= 1.0:
        return work
    ramp = trust_ramp(work.trust, len(work.rows), work.take.history.rate_hz)
    return replace(work, rows=toward_pose(work.rows, work.take.rows[-1], ramp))


def continue_the_root(work: Work) -> Work:
    """The root after the cut: heading and ground path by the recipe's mode, height and
    tilt as at the cut."""
    history = work.take.history
    root = continue_root(root_trajectory(history), work.recipe.root, history.rate_hz,
                         len(work.rows))
    return replace(work, root=root)


def travel_on_feet(work: Work) -> Work:
    """The root's ground path moved by what the planted feet push."""
    history, (positions, rotations) = work.take.history, work.root
    recent = recent_rows(history.rate_hz)
    observed = tuple(part[recent] for part in root_trajectory(history))
    positions = positions.copy()
    positions[:, [0, 2]] = ground_on_planted_feet(
        history.skeleton, work.take.rows[recent], observed, work.rows, (positions, rotations),
        history.rate_hz,
    )
    return replace(work, root=(positions, rotations))


def assemble(work: Work) -> Work:
    """The motion: the cut's row, then the rows with the continued root."""
    history, (positions, rotations) = work.take.history, work.root
    expmaps = work.rows[:, 3:].reshape(len(work.rows), -1, 3).copy()
    expmaps[:, 0] = rotmat_to_expmap(rotations.swapaxes(-1, -2))
    motion = CanonicalMotion(
        np.concatenate([history.root_positions[-1:], positions]),
        np.concatenate([history.expmaps[-1:], expmaps]), history.skeleton, history.rate_hz,
    )
    return replace(work, motion=motion)


def lock_feet(work: Work) -> Work:
    """Every planted foot held where it landed, the floor known from the second before."""
    history, frames = work.take.history, work.motion.frames
    before = history.frames[-history.rows_for(TUNING.floor_seconds) - 1 : -1]
    locked = lock_planted_feet(np.concatenate([before, frames]), history.skeleton,
                               history.rate_hz, len(before) + 1, work.take.held)[len(before):]
    if np.array_equal(locked, frames):
        return work
    return replace(work, motion=work.motion.with_frames(locked), feet_held=True)


PREDICT = Pass("predict", predict)


def shaping_passes(recipe: Recipe) -> tuple[Pass, ...]:
    """The passes after the prediction, in order, as ``recipe`` has them."""
    chosen = [
        Pass("play the history on", play_history_on) if recipe.history_plays_on else None,
        Pass("check on the take", check) if recipe.check_on_take else None,
        Pass("blend the seam", blend),
        Pass("keep the trust", keep_trust),
        Pass("continue the root", continue_the_root),
        Pass("travel on planted feet", travel_on_feet) if recipe.travel_on_feet else None,
        Pass("assemble", assemble),
        Pass("hold planted feet", lock_feet) if recipe.lock_feet else None,
    ]
    return tuple(p for p in chosen if p is not None)


def passes_for(recipe: Recipe) -> tuple[Pass, ...]:
    """Every pass of a continuation, in order."""
    return (PREDICT, *shaping_passes(recipe))


def execute(passes, work: Work):
    """Run ``passes`` over ``work`` in order. A generator (a pass's progress); -> Work."""
    for step in passes:
        result = step.run(work)
        if isinstance(result, types.GeneratorType):
            result = yield from result
        work = result
    return work
