"""How a motion repeats and how it moves: dominant period, joint speed, foot sliding.

Measures for long continuations (does a prediction keep walking, at the take's
own rhythm, without skating?), numpy only:

* :func:`dominant_period` -- the lag at which a multi-channel signal best
  matches itself: a correlation pooled over all channels, normalised per lag so
  a periodic signal scores 1 at its period whatever the overlap; the shortest
  strong peak is taken, so multiples of the period are not.
* :func:`joint_speed` -- mean speed of the joints, mm/s, frame to frame.
* :func:`foot_sliding` -- horizontal speed of a foot while it is within
  ``threshold_mm`` (default 20 mm) of its lowest height nearby in time (within
  0.5 s), i.e. while it should be planted.

Positions are (..., T, J, 3) in mm in the canonical frame (Y up). Rates are in
rows per second: pass ``rate_hz=1`` to get periods in rows.
"""

from __future__ import annotations

import numpy as np

from motion_core.tuning import TUNING


def detrend(signal: np.ndarray) -> np.ndarray:
    """Each channel less its least-squares line over time. (T, C) -> (T, C)."""
    signal = np.asarray(signal, dtype=np.float64)
    times = np.arange(len(signal), dtype=np.float64)
    intercept, slope = np.polynomial.polynomial.polyfit(times, signal, 1)  # (C,) each
    return signal - (intercept + times[:, None] * slope)


def lag_correlation(signal: np.ndarray) -> np.ndarray:
    """Pooled normalised correlation of a signal with itself shifted by each lag.

    (T, C) -> (T,): entry L is sum_c,t x[t] x[t+L] / sqrt(sum x[t]^2 sum x[t+L]^2)
    over the overlapping rows, after :func:`detrend` (drift is not repetition).
    Lag 0 is 1; a signal with period P gives 1 at P.
    """
    detrended = detrend(signal)
    frames = len(detrended)
    size = 1 << int(np.ceil(np.log2(2 * frames)))  # zero padding: no circular wrap
    spectrum = np.fft.rfft(detrended, size, axis=0)
    products = np.fft.irfft(np.abs(spectrum) ** 2, size, axis=0)[:frames].sum(-1)
    energy = np.concatenate([[0.0], np.cumsum((detrended**2).sum(-1))])
    lags = np.arange(frames)
    head = energy[frames - lags]  # rows 0 .. T-L-1
    tail = energy[frames] - energy[lags]  # rows L .. T-1
    denominator = np.sqrt(head * tail)
    return np.divide(products, denominator, out=np.zeros(frames), where=denominator > 1e-12)


def dominant_period(
    signal: np.ndarray,
    rate_hz: float,
    min_period_s: float = 0.25,
    max_period_s: float | None = None,
    min_cycles: float = 1.5,
    min_correlation: float = 0.5,
    min_rms: float = 0.0,
) -> float | None:
    """The period (s) of a multi-channel motion, or None when it does not repeat.

    ``signal`` is (T, ...) -- e.g. joint positions (T, J, 3) or angles (T, C) --
    sampled at ``rate_hz`` rows a second. Candidates are the local maxima of
    :func:`lag_correlation` between ``min_period_s`` and ``max_period_s`` that
    the signal holds at least ``min_cycles`` times and that reach
    ``min_correlation``; the shortest one within 90 % of the best is the period
    (a signal that repeats every P also repeats every 2P), refined between rows
    by a parabola through the peak. A signal whose detrended channels have a
    root-mean-square amplitude below ``min_rms`` (the signal's units) is not
    periodic: a frozen pose's last millimetre of wobble has no rhythm to report.
    """
    signal = np.asarray(signal, dtype=np.float64)
    if signal.ndim < 1 or len(signal) < 4:
        raise ValueError(f"a period needs at least 4 rows of signal, got shape {signal.shape}")
    if rate_hz <= 0:
        raise ValueError(f"rate_hz must be positive, got {rate_hz}")
    flat = signal.reshape(len(signal), -1)
    if min_rms > 0 and np.sqrt(np.mean(detrend(flat) ** 2)) < min_rms:
        return None
    correlation = lag_correlation(flat)
    lowest = max(1, int(np.ceil(min_period_s * rate_hz)))
    highest = int(np.floor(len(flat) / min_cycles))
    if max_period_s is not None:
        highest = min(highest, int(np.floor(max_period_s * rate_hz)))
    highest = min(highest, len(flat) - 2)
    if highest <= lowest:
        return None
    lags = np.arange(lowest, highest + 1)
    value = correlation[lags]
    is_peak = (value > correlation[lags - 1]) & (value >= correlation[lags + 1])
    peaks = lags[is_peak & (value >= min_correlation)]
    if not len(peaks):
        return None
    best = correlation[peaks].max()
    lag = int(peaks[np.argmax(correlation[peaks] >= 0.9 * best)])
    before, at, after = correlation[lag - 1 : lag + 2]
    curvature = before - 2 * at + after
    shift = 0.5 * (before - after) / curvature if curvature < 0 else 0.0
    return (lag + shift) / rate_hz


def joint_speed(positions: np.ndarray, rate_hz: float) -> np.ndarray:
    """Mean speed of the joints between consecutive frames, mm/s.

    (..., T, J, 3) -> (..., T - 1). Pass forward-kinematics positions with the
    root zeroed (``forward_kinematics(rows, skeleton, zero_root=True)``) to
    measure the body's own motion, not its travel.
    """
    positions = np.asarray(positions, dtype=np.float64)
    steps = np.linalg.norm(np.diff(positions, axis=-3), axis=-1)  # (..., T-1, J)
    return steps.mean(-1) * rate_hz


def local_floor(heights: np.ndarray, rate_hz: float, window_s: float = TUNING.floor_seconds,
                trailing: bool = False) -> np.ndarray:
    """The ground under a foot: its lowest height within ``window_s`` around each frame,
    or, ``trailing``, over the ``window_s`` up to it (what was known by then). A take's
    height can drift, so the lowest over the whole take is no floor.
    (..., T, F) -> (..., T, F)."""
    reach = max(0, int(round(window_s * rate_hz / 2)))
    before, after = (2 * reach, 0) if trailing else (reach, reach)
    edges = [(0, 0)] * (heights.ndim - 2) + [(before, after), (0, 0)]
    padded = np.pad(heights, edges, mode="edge")
    return np.lib.stride_tricks.sliding_window_view(padded, 2 * reach + 1, axis=-2).min(-1)


def foot_sliding(
    positions: np.ndarray,
    feet: np.ndarray | list[int],
    rate_hz: float,
    threshold_mm: float = TUNING.foot_contact_mm,
    floor_window_s: float = TUNING.floor_seconds,
) -> np.ndarray:
    """Mean horizontal speed (mm/s) of each foot while it is planted.

    ``positions`` (..., T, J, 3) are world positions (root motion included,
    Y up), ``feet`` the joint indices to measure. A foot is planted in a frame
    when it is within ``threshold_mm`` of its lowest height within
    ``floor_window_s`` around that frame (the contact rule of the foot lock,
    :mod:`motion_core.foot_lock`, which can only look back) (the ground there: a take's height
    drifts, H3.6M's integrated root by centimetres a second, so the lowest
    height over a long take is no floor; a foot held up longer than the window
    counts as planted). A step between two planted frames counts. -> (..., F);
    NaN for a foot that is never planted for a whole step.
    """
    positions = np.asarray(positions, dtype=np.float64)
    feet_positions = positions[..., np.asarray(feet), :]  # (..., T, F, 3)
    height = feet_positions[..., 1]
    low = height <= local_floor(height, rate_hz, floor_window_s) + threshold_mm
    planted = low[..., 1:, :] & low[..., :-1, :]  # (..., T-1, F)
    ground_steps = np.diff(feet_positions[..., [0, 2]], axis=-3)
    speed = np.linalg.norm(ground_steps, axis=-1) * rate_hz
    count = planted.sum(-2)
    total = np.where(planted, speed, 0.0).sum(-2)
    return np.divide(total, count, out=np.full(count.shape, np.nan), where=count > 0)
