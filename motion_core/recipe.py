"""What one continuation does, decided once: the decision record and its wording.

:func:`decide` is the only place on the core path that reads the options, the
predictor's trait (learned or a baseline) and the
take's traits (whether it repeats, whether it is long enough to match). It returns a
frozen :class:`Recipe`; the core call (:mod:`motion_core.continuation`) executes it as a
list of passes (:func:`motion_core.passes.passes_for`), and :func:`describe` words it
once for the panel and the reports. Tests, warnings and benchmarks read the record's
fields, never the words.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np

from motion_core.history_match import is_periodic, min_history_rows
from motion_core.motion import CanonicalMotion, rows_for
from motion_core.tuning import TUNING, Tuning

ROOT_MODES = ("continue", "in_place")
# How continuations go on past the model's first moments (benchmarks/long_horizon.py
# measures them; docs/RESULTS.md, Long continuations, has the figures behind the default).
LONG_METHODS = {
    "history": "the model first, then the moment of the take that best matches the cut "
    "played on: after 0.4 s where the take repeats, after the model's first second where not",
    "history-if-periodic": "the model first, then the take's own cycle where it repeats",
    "model": "the model alone, pass after pass",
}
# What plays after the model's lead (Recipe.plays_on).
MODEL_ALONE, OWN_CYCLE, BEST_MATCH, FROM_LAG = "model", "own cycle", "best match", "lag"


class Trust(NamedTuple):
    """How far the model is trusted (``level``: 1 the prediction, 0 the pose held) and
    how soon after the seam that is reached (``ramp_seconds``)."""

    level: float
    ramp_seconds: float


FULL_TRUST = Trust(1.0, TUNING.ramp_choices_seconds[-1])


class Options(NamedTuple):
    """The options of one core call (the settings' share of it, in rows)."""

    horizon_rows: int
    blend_rows: int = 3
    root: str = "continue"  # one of ROOT_MODES
    long_method: str = "history"  # one of LONG_METHODS
    remove_drift: bool = True
    self_check: bool = True


@dataclass(frozen=True)
class Recipe:
    """What a continuation does, in the order its passes run."""

    predictor: str  # the predictor's name
    learned: bool  # learned from data; a baseline (zero or constant velocity) stays itself
    horizon_rows: int
    mirror: bool  # continue the take's mirror image too and average the two
    remove_drift: bool  # undo what the model does with a motionless history
    periodic: bool  # the take repeats closely (its own cycle can play on)
    lead_seconds: float | None  # the model leads this long, then the take plays on
    predicted_rows: int  # rows the model predicts: the horizon, or as far as its lead is used
    plays_on: str  # what follows the lead: MODEL_ALONE, OWN_CYCLE, BEST_MATCH, FROM_LAG
    lag_rows: int | None  # FROM_LAG: the take played on from this many rows back
    check_on_take: bool  # the model, going on alone, is checked on the take's history
    blend_rows: int  # the seam's offset fades out over these rows
    root: str  # one of ROOT_MODES
    travel_on_feet: bool  # the root's ground path follows the planted feet
    lock_feet: bool  # planted feet held where they landed (two-bone IK)

    @property
    def history_plays_on(self) -> bool:
        """The take's own history takes over from the model after its lead."""
        return self.plays_on != MODEL_ALONE


def model_lead_seconds(rows: np.ndarray, rate_hz: float, tuning: Tuning = TUNING) -> float:
    """How long the model leads before the take's own history plays on: the short lead
    where the take repeats closely, else the model's own first second. (T, W) rows at
    ``rate_hz`` (the root is not read) -> seconds."""
    if is_periodic(rows, rate_hz, tuning):
        return tuning.cycle_lead_seconds
    return tuning.late_lead_seconds


def lead_rows(lead_seconds: float, horizon: int, rate_hz: float, tuning: Tuning = TUNING) -> int:
    """The rows of a model's prediction a hand-over after ``lead_seconds`` uses: its lead
    and the crossfade into what plays on (:func:`history_match.hand_over_after`)."""
    used = rows_for(lead_seconds, rate_hz) + rows_for(tuning.handover_blend_seconds, rate_hz)
    return min(horizon, used)


def decide(options: Options, predictor, history: CanonicalMotion,
           tuning: Tuning = TUNING) -> Recipe:
    """The decision record for continuing ``history`` (its expmaps made continuous) with
    ``predictor`` as ``options`` ask: a baseline stays itself (no mirror, no history
    played on, no check, no foot lock); a learned model's lead hands over to the take's
    history where asked and the history is long enough, else the model is checked on
    the take."""
    learned = predictor.trained
    horizon = options.horizon_rows
    periodic = is_periodic(history.frames, history.rate_hz, tuning)
    lead, plays_on = None, MODEL_ALONE
    wants_history = options.long_method in ("history", "history-if-periodic")
    if learned and wants_history and len(history) >= min_history_rows(history.rate_hz, tuning):
        if periodic:
            lead, plays_on = tuning.cycle_lead_seconds, OWN_CYCLE
        elif options.long_method == "history":
            lead, plays_on = tuning.late_lead_seconds, BEST_MATCH
        if lead is not None and not horizon > lead * history.rate_hz:
            lead, plays_on = None, MODEL_ALONE  # the horizon ends within the lead
    travel = options.root == "continue"
    return Recipe(
        predictor=predictor.name,
        learned=learned,
        horizon_rows=horizon,
        mirror=learned,
        remove_drift=options.remove_drift,
        periodic=periodic,
        lead_seconds=lead,
        predicted_rows=horizon if lead is None else lead_rows(lead, horizon, history.rate_hz),
        plays_on=plays_on,
        lag_rows=None,
        check_on_take=options.self_check and learned and lead is None,
        blend_rows=options.blend_rows,
        root=options.root,
        travel_on_feet=travel,
        lock_feet=travel and learned,  # in place a walk's feet cannot stay where they stepped
    )


def played_from_lag(recipe: Recipe, lag_rows: int, rate_hz: float,
                    tuning: Tuning = TUNING) -> Recipe:
    """A variation of ``recipe``: the model's longer lead, then the take's own motion from
    ``lag_rows`` back, unchecked (a choice offered at full strength)."""
    lead = tuning.variation_lead_seconds
    return replace(recipe, lead_seconds=lead, plays_on=FROM_LAG, lag_rows=lag_rows,
                   check_on_take=False,
                   predicted_rows=lead_rows(lead, recipe.horizon_rows, rate_hz, tuning))


def describe(recipe: Recipe, trust: Trust, feet_held: bool, rate_hz: float) -> str:
    """What made a continuation, in words, from its record and what its passes found."""
    if recipe.plays_on == FROM_LAG:
        text = f"{recipe.predictor}, then the take from {recipe.lag_rows / rate_hz:.2f} s back"
    else:
        text = recipe.predictor
    if recipe.plays_on == OWN_CYCLE:
        text += f", then the take's own cycle from {recipe.lead_seconds:g} s"
    elif recipe.plays_on == BEST_MATCH:
        text += f", then the best-matching moment of the take from {recipe.lead_seconds:g} s"
    if trust.level < 1.0:
        text += (f", {trust.level:.0%} of the way from the pose after {trust.ramp_seconds:g} s "
                 "(a check on the take)")
    if feet_held:
        text += ", planted feet held"
    return text
