"""Other plausible continuations of one cut, from the take's own history.

The models are deterministic: one history, one future. The thesis's future work
(5.2) wants several futures and scores them by the best one's error against the
truth; without a model trained for that, the take itself says what else the
person does from the pose at the cut: the earlier stretches of the history that
pass closest to the last moments (``history_match``'s match) are moments the
person was in a like state, and what followed each is a continuation they
really performed. The best distinct ones (lags at least
``TUNING.variation_gap_seconds`` apart, so a lag and its neighbour do not play the
same motion twice) are the variations' sources; each is handed over to after the
model's first ``TUNING.variation_lead_seconds``, as the default continuation hands
over to the best match (:func:`motion_core.recipe.played_from_lag`).

Measured with ``benchmarks/variations.py`` (dgcn-h36m, H3.6M S5, N = 4, 538
windows): at 2 s the variations lie 88.0 mm apart (mean pairwise MPJPE), the best
of four is 148.7 mm from the truth against the default's 165.1, and the other
three's error over 0-2 s is 113.6 mm against the default's 107.9 (3.93 variations
a window). Jittering the history within its own noise level instead gives 18.0 mm
apart and a best of 161.0: a deterministic model's answer barely moves. On every
200th row (170 windows): gaps of 0.2 / 0.4 s gave 72.4 / 93.8 mm apart but 4.0 /
3.4 variations a window (3.9 at 0.3 s); a lead of 0.4 / 0.7 s instead of 1 s
raised the others' 0-2 s error to 124.9 / 119.1 mm (115.7 at 1 s, the default's
110.3); holding matches to within 2-4 times the best one's cost lowered no error.
"""

from __future__ import annotations

import numpy as np

from motion_core.history_match import continue_history, match_lag
from motion_core.kinematics import forward_kinematics
from motion_core.motion import rows_for
from motion_core.skeleton import skeleton_for_width
from motion_core.tuning import TUNING, Tuning


def distinct_lags(observed: np.ndarray, rate_hz: float, count: int,
                  tuning: Tuning = TUNING) -> list[int]:
    """Up to ``count`` lags (rows back) at which the last ``tuning.match_seconds`` of the
    take best repeat, the best first, each at least ``tuning.variation_gap_seconds``
    from the others. (T, W) -> [lag, ...].

    Greedy: the best lag of the allowed span is taken and the span around it cut out.
    A span is searched by :func:`history_match.match_lag` on the history cut to the
    rows its lags reach back to (the match itself, the last rows, is the same)."""
    poses = forward_kinematics(observed, skeleton_for_width(observed.shape[-1]), zero_root=True)
    match_rows = rows_for(tuning.match_seconds, rate_hz)
    gap = rows_for(tuning.variation_gap_seconds, rate_hz)
    spans = [(rows_for(tuning.min_loop_seconds, rate_hz), len(poses) - match_rows)]
    chosen = []
    while len(chosen) < count:
        found = [match_lag(poses[-(high + match_rows):], match_rows, low) + (low, high)
                 for low, high in spans if low <= high]
        if not found:
            break
        lag, _, low, high = min(found, key=lambda f: f[1])
        chosen.append(lag)
        spans.remove((low, high))
        spans += [(low, lag - gap), (lag + gap, high)]
    return chosen


def continue_from_lag(observed: np.ndarray, horizon: int, rate_hz: float, lag: int) -> np.ndarray:
    """The take's own continuation played on from the stretch ``lag`` rows back
    (:func:`history_match.continue_history` held to that lag). (T, W) -> (horizon, W)."""
    return continue_history(observed, horizon, rate_hz, lag=lag)
