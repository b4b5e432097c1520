"""Variations: several continuations of one cut, the first exactly the default one."""

import itertools

import numpy as np
import pytest

from motion_core import datasets, runtime
from motion_core.continuation import (
    MAX_VARIATIONS,
    ContinuationError,
    ContinuationSettings,
    continue_motion,
    continue_variations_steps,
    run_steps,
)
from motion_core.history_match import continue_history, match_lag
from motion_core.kinematics import forward_kinematics
from motion_core.motion import CanonicalMotion
from motion_core.root_motion import rows_to_absolute
from motion_core.sample_takes import walk_cycle
from motion_core.skeleton import H36M
from motion_core.tuning import TUNING
from motion_core.variations import continue_from_lag, distinct_lags

RATE = 25.0
LEAD_S, MIN_GAP_S = TUNING.variation_lead_seconds, TUNING.variation_gap_seconds


def variations(history, predictor, horizon, count, **options):
    return run_steps(continue_variations_steps(history, predictor, horizon, count, **options))


def motion_of(rows) -> CanonicalMotion:
    return CanonicalMotion.from_frames(rows_to_absolute(rows, H36M), H36M, RATE)


@pytest.fixture(scope="module")
def takes(data_root):
    """Two seconds of history of a take that repeats (walking) and of one that does not."""
    walking = datasets.load_take(datasets.h36m_take(5, "walking", 1), data_root)[100:200]
    greeting = datasets.load_take(datasets.h36m_take(5, "greeting", 1), data_root)[300:400]
    return {"walking": walking, "greeting": greeting}


@pytest.mark.parametrize("name", ["walking", "greeting"])
@pytest.mark.parametrize("long_method", ["history-if-periodic", "model"])
def test_the_first_variation_is_the_default_continuation(takes, name, long_method):
    history = motion_of(takes[name][:50])
    predictor = runtime.load("dgcn-h36m")
    default = continue_motion(history, predictor, 50, long_method=long_method)
    first = variations(history, predictor, 50, 4, long_method=long_method)[0]
    np.testing.assert_array_equal(first.motion.frames, default.motion.frames)
    assert (first.recipe, first.trust) == (default.recipe, default.trust)


@pytest.mark.parametrize("name", ["walking", "greeting"])
def test_variations_are_different_motions_that_share_the_models_lead(takes, name):
    history = motion_of(takes[name][:50])
    out = variations(history, runtime.load("dgcn-h36m"), 50, 4)
    assert len(out) == 4 and len({v.recipe for v in out}) == 4
    assert [v.recipe.lag_rows is None for v in out] == [True, False, False, False]
    poses = np.stack([forward_kinematics(v.motion.frames, H36M, zero_root=True) for v in out])
    lead = round(LEAD_S * RATE)  # the cut, then the model's own rows before the hand-over
    others = poses[1:]
    assert np.abs(others[:, :lead] - others[0, :lead]).max() < 1e-6
    assert np.abs(others[:, lead + 1] - others[0, lead + 1]).max() > 1e-3
    at_two_seconds = [np.linalg.norm(poses[a, -1] - poses[b, -1], axis=-1).mean()
                      for a, b in itertools.combinations(range(4), 2)]
    assert min(at_two_seconds) > 10.0  # mm: different motions, not the same one twice


def test_distinct_lags_are_the_best_matches_apart_from_each_other(takes):
    rows = takes["greeting"][:50]
    lags = distinct_lags(rows, RATE, 4)
    poses = forward_kinematics(rows, H36M, zero_root=True)
    match_rows = round(TUNING.match_seconds * RATE)
    shortest = round(TUNING.min_loop_seconds * RATE)
    assert lags[0] == match_lag(poses, match_rows, shortest)[0]
    assert len(lags) == 4
    gaps = np.abs(np.subtract.outer(lags, lags))[np.triu_indices(4, 1)]
    assert gaps.min() >= round(MIN_GAP_S * RATE)

    def cost(lag):
        return match_lag(poses[-(lag + match_rows):], match_rows, lag)[1]

    costs = [cost(lag) for lag in lags]
    assert costs == sorted(costs)  # the best first
    # No lag the greedy search could have taken instead matches better than the last.
    allowed = [lag for lag in range(shortest, len(rows) - match_rows + 1)
               if all(abs(lag - chosen) >= round(MIN_GAP_S * RATE) for chosen in lags[:3])]
    assert costs[3] <= min(cost(lag) for lag in allowed) + 1e-9


def test_continuing_from_the_best_lag_is_continuing_the_history():
    rows = walk_cycle(H36M, 3.0)
    lag = distinct_lags(rows, RATE, 1)[0]
    np.testing.assert_allclose(
        continue_from_lag(rows, 40, RATE, lag), continue_history(rows, 40, RATE), atol=1e-9
    )


def test_a_short_history_gives_fewer_variations_and_says_so():
    history = motion_of(walk_cycle(H36M, 1.2))  # room for matches 0.5 to 0.8 s back: two
    out = variations(history, runtime.load("dgcn-h36m"), 50, 5)
    assert 1 < len(out) < 5
    assert any(f"only {len(out)} distinct continuations of 5" in w for w in out[0].warnings)


def test_variations_that_could_not_differ_are_refused():
    with pytest.raises(ContinuationError, match="is a baseline"):
        variations(motion_of(walk_cycle(H36M, 4.0)), runtime.load("zero-velocity"), 50, 3)
    predictor = runtime.load("dgcn-h36m")
    with pytest.raises(ContinuationError, match="differ only after"):
        variations(motion_of(walk_cycle(H36M, 2.0)), predictor, round(LEAD_S * RATE), 3)
    with pytest.raises(ContinuationError, match="needs 0.88 s before the cut"):
        variations(motion_of(walk_cycle(H36M, 2.0)[:15]), predictor, 50, 3)


@pytest.mark.parametrize("count", [0, MAX_VARIATIONS + 1, 2.5, True, "4"])
def test_the_variations_setting_is_checked(count):
    with pytest.raises(ContinuationError, match="variations must be a whole number"):
        ContinuationSettings(variations=count)
    assert ContinuationSettings(variations=MAX_VARIATIONS).variations == MAX_VARIATIONS
