"""Long continuations: error, speed, foot sliding and rhythm of 4 s and 10 s predictions.

    .venv/bin/python benchmarks/long_horizon.py [--dataset h36m cmu]
        [--models dgcn-h36m,cha-h36m,dgcn-cmu,cha-cmu] [--windows 0-1,1-2,2-4,4-10]
        [--observed 2] [--horizon 10] [--stride 60] [--out benchmarks/results/long_horizon]

Test takes: H3.6M S5, every action with a file; CMU's test trials. A window is
cut every ``--stride`` rows wherever ``--observed`` seconds of history and at
least ``--min-truth`` seconds of truth fit; the truth is whatever follows, up to
the horizon (CMU's test takes are short: most windows have less than 4 s).
Every time is real time: rows at ``datasets.ROW_RATE_HZ`` (H3.6M 25 Hz, CMU
60 Hz), so a CMU model observes 120 rows and predicts 600 for 10 s.

For every predictor, in the time windows of ``--windows``:

* MPJPE (mm): ``protocol.mpjpe``'s definition, root zeroed, over the windows
  whose truth reaches that far;
* speed: mean joint speed (root zeroed) of the prediction over the truth's;
  over the whole horizon also over the observed history's (the truth may be
  shorter than 10 s);
* foot sliding (mm/s): horizontal speed of the feet while within 2 cm of their
  lowest height (``periodicity.foot_sliding``), over the first 4 s or the truth,
  with the root as the predictor moved it (models that hold the root skate);
* for walking and running takes, the dominant period of the prediction (0-4 s,
  0-10 s) against the observed history's.

Predictors: the models named, zero-velocity, ``history_match`` (the take's own
history played on), and per model two hand-overs (the model's first second,
crossfaded over 0.5 s into the history-matched continuation): always, and only
where the observed history is periodic; and what the add-on's core call
(``continuation.continue_motion``: the model's continuations of the take and of its
mirror image averaged, drift removed, the take's own history played
on after the model's lead, the check on the take where the model goes on alone,
the seam, the root on the planted feet) makes of the window, with and without
its check on the take. And, per model, a bound rather than a predictor: the
model's lead handed over to whichever of the take's four distinct matches (the
default's and the variations') comes closest to the truth over the horizon,
chosen with the truth, which says how well a better choice among them could do.
Writes ``long_horizon_<dataset>.md``, ``.json`` and, where matplotlib is installed,
``.png``.
"""

from __future__ import annotations

import argparse
import json
import time
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from motion_core import datasets, runtime
from motion_core.baselines import zero_velocity
from motion_core.continuation import continue_motion
from motion_core.history_match import (
    hand_over,
    hand_over_after,
    history_match,
    is_periodic,
    min_history_rows,
)
from motion_core.kinematics import forward_kinematics
from motion_core.model_card import BEST_MATCH_BOUND, BOUND_MATCHES
from motion_core.motion import CanonicalMotion, rows_for
from motion_core.periodicity import dominant_period, foot_sliding, joint_speed
from motion_core.protocol import copy_duplicate_joints
from motion_core.recipe import model_lead_seconds
from motion_core.root_motion import absolute_to_rows, rows_to_absolute, rows_to_trajectory
from motion_core.skeleton import FOOT_JOINTS, get_skeleton
from motion_core.tuning import TUNING
from motion_core.variations import continue_from_lag, distinct_lags

DEFAULT_MODELS = ("dgcn-h36m", "cha-h36m", "dgcn-cmu", "cha-cmu")
DEFAULT_WINDOWS = "0-1,1-2,2-4,4-10"
SHORT_S = 4.0  # the shorter horizon reported
SPEED_SUMMARIES = (
    "speed_ratio_short",
    "speed_ratio_horizon_truth",
    "speed_ratio_horizon_observed",
    "speed_ratio_last_window_observed",
)
GAIT_ACTIONS = ("walking", "running")  # periods are measured on takes whose action starts so


@dataclass
class TakeWindows:
    """The test windows of one take. The future is padded with its last row past
    ``truth_rows``."""

    action: str
    observed: np.ndarray  # (N, T, W)
    future: np.ndarray  # (N, H, W)
    truth_rows: np.ndarray  # (N,) rows of real future in each window


def take_windows(rows, action, observed_rows, horizon_rows, min_truth_rows, stride):
    """Windows cut every ``stride`` rows of one take's (T, W) rows, or None."""
    cuts = np.arange(observed_rows, len(rows) - min_truth_rows + 1, stride)
    if not len(cuts):
        return None
    future_index = np.minimum(cuts[:, None] + np.arange(horizon_rows), len(rows) - 1)
    return TakeWindows(
        action,
        rows[cuts[:, None] + np.arange(-observed_rows, 0)],
        rows[future_index],
        np.minimum(len(rows) - cuts, horizon_rows),
    )


def load_test_takes(dataset, data_root):
    """(take, rows) for every test take present, and the missing ones' names."""
    takes = datasets.expected_takes(dataset, "test")
    present = [t for t in takes if t.path(data_root) is not None]
    missing = [f"{t} (no file)" for t in takes if t.path(data_root) is None]
    return [(t, datasets.load_take(t, data_root)) for t in present], missing


def parse_windows(text: str) -> list[tuple[float, float]]:
    try:
        windows = [tuple(float(x) for x in part.split("-")) for part in text.split(",")]
    except ValueError:
        windows = []
    if not windows or any(len(w) != 2 or not 0 <= w[0] < w[1] for w in windows):
        raise SystemExit(f"--windows: expected 'a-b,c-d' seconds (e.g. {DEFAULT_WINDOWS})")
    return windows


def world_positions(rows, zeroed, skeleton):
    """Joint positions with the root's motion decoded from the rows.
    (T, W), (T, J, 3) root-zeroed -> (T, J, 3) mm."""
    positions, rotations = rows_to_trajectory(rows, skeleton)
    return np.einsum("tij,tkj->tki", rotations, zeroed) + positions[:, None, :]


@dataclass
class Scores:
    """Running sums of one predictor's per-frame measures over every window, (H,) each."""

    horizon: int
    windows: int = 0
    observed_speed: float = 0.0  # summed over windows
    sliding: list = field(default_factory=list)  # (prediction, truth) mm/s per window
    periods: list = field(default_factory=list)  # (observed, 0-4 s, 0-H, truth 0-4 s) s

    def __post_init__(self):
        zeros = lambda: np.zeros(self.horizon)  # noqa: E731
        self.error, self.truth_count = zeros(), zeros()  # MPJPE summed where there is truth
        self.speed, self.truth_speed = zeros(), zeros()  # joint speeds, where there is truth
        self.speed_all = zeros()  # the prediction's speed in every window
        self.action_error = defaultdict(lambda: (zeros(), zeros()))  # action -> sums, counts

    def add(self, action, error, speed, truth_speed, mask, observed_speed):
        """(N, H) per-frame MPJPE and speeds, (N, H) truth mask, (N,) observed speed."""
        masked_error = np.where(mask, error, 0.0).sum(0)
        self.error += masked_error
        self.truth_count += mask.sum(0)
        self.speed += np.where(mask, speed, 0.0).sum(0)
        self.truth_speed += np.where(mask, truth_speed, 0.0).sum(0)
        self.speed_all += speed.sum(0)
        self.windows += len(error)
        self.observed_speed += float(observed_speed.sum())
        total, count = self.action_error[action]
        total += masked_error
        count += mask.sum(0)


def score_take(windows, predictions, skeleton, rate, scores, joints=None):
    """Add one take's windows to every predictor's scores. Error, speed and periods are
    measured on ``joints`` (indices; default all: a rig's unmapped joints are not keyed)."""

    def measured(positions):  # (..., J, 3) -> (..., len(joints), 3)
        return positions if joints is None else positions[..., joints, :]

    horizon = windows.future.shape[1]
    mask = np.arange(horizon) < windows.truth_rows[:, None]
    observed_zeroed = forward_kinematics(windows.observed, skeleton, zero_root=True)
    truth_zeroed = forward_kinematics(windows.future, skeleton, zero_root=True)
    last = measured(observed_zeroed[:, -1:])
    truth_speed = joint_speed(np.concatenate([last, measured(truth_zeroed)], 1), rate)
    observed_speed = joint_speed(measured(observed_zeroed), rate).mean(1)
    feet = [skeleton.index(name) for name in FOOT_JOINTS]
    observed_rows = windows.observed.shape[1]
    short = min(int(round(SHORT_S * rate)), horizon)
    gait = windows.action.startswith(GAIT_ACTIONS)

    def period(positions, min_cycles=1.5):
        return dominant_period(positions, rate, min_cycles=min_cycles,
                               min_rms=TUNING.period_min_rms_mm)

    observed_and_truth = np.concatenate([windows.observed, windows.future], 1)
    zeroed_and_truth = np.concatenate([observed_zeroed, truth_zeroed], 1)
    truth_rows = np.minimum(short, windows.truth_rows)  # the span foot sliding is measured on
    truth_sliding = []
    for rows, zeroed, n in zip(observed_and_truth, zeroed_and_truth, truth_rows, strict=True):
        world = world_positions(rows, zeroed, skeleton)[observed_rows : observed_rows + n]
        truth_sliding.append(np.nanmean(foot_sliding(world, feet, rate)))
    observed_periods = (
        [period(o, TUNING.period_min_cycles) for o in measured(observed_zeroed)] if gait else []
    )
    for name, predicted in predictions.items():
        zeroed = copy_duplicate_joints(forward_kinematics(predicted, skeleton, True), skeleton)
        error = np.linalg.norm(measured(zeroed - truth_zeroed), axis=-1).mean(-1)  # (N, H)
        speed = joint_speed(np.concatenate([last, measured(zeroed)], 1), rate)
        scores[name].add(windows.action, error, speed, truth_speed, mask, observed_speed)
        for i, rows in enumerate(predicted):
            span = slice(observed_rows, observed_rows + truth_rows[i])
            world = world_positions(
                np.concatenate([windows.observed[i], rows]),
                np.concatenate([observed_zeroed[i], zeroed[i]]),
                skeleton,
            )
            sliding = np.nanmean(foot_sliding(world[span], feet, rate))
            scores[name].sliding.append((sliding, truth_sliding[i]))
            if gait:
                truth = measured(truth_zeroed[i, : truth_rows[i]])
                truth_period = period(truth) if len(truth) >= 8 else None
                predicted_periods = period(measured(zeroed[i, :short])), period(measured(zeroed[i]))
                scores[name].periods.append((observed_periods[i], *predicted_periods, truth_period))


def observed_is_periodic(observed, rate):
    """Whether each window's observed history repeats (the add-on's test). (N, T, W) -> (N,)."""
    return np.array([is_periodic(window, rate) for window in observed])


def addon_path(observed, horizon, model, skeleton, rate, **options):
    """What the add-on's core call (``continuation.continue_motion``, its defaults
    unless ``options`` say otherwise) makes of each window. (N, T, W) -> (N, H, W)."""
    out = []
    for rows in observed:
        absolute = rows_to_absolute(rows, skeleton)
        continued = continue_motion(
            CanonicalMotion.from_frames(absolute, skeleton, rate), model, horizon, **options
        )
        both = np.concatenate([absolute, continued.motion.frames[1:]])
        out.append(absolute_to_rows(both, skeleton)[len(rows):])
    return np.stack(out)


def best_match_with_truth(windows, predicted, skeleton, rate):
    """A bound on continuing a take from its own history, not a predictor: per window, the
    model's prediction ``predicted`` (N, H, W) for the add-on's lead (0.4 s where the
    history repeats, else 1 s) handed over to whichever of the take's
    :data:`BOUND_MATCHES` distinct matches (``variations.distinct_lags``: the default's own
    and the variations') plays closest to the truth over the horizon. -> (N, H, W)."""
    horizon = predicted.shape[1]
    truth = forward_kinematics(windows.future, skeleton, zero_root=True)
    out = []
    for observed, rows, real, count in zip(windows.observed, predicted, truth,
                                           windows.truth_rows, strict=True):
        lead = model_lead_seconds(observed, rate)
        candidates = np.stack([
            hand_over_after(rows, continue_from_lag(observed, horizon, rate, lag), lead, rate)
            for lag in distinct_lags(observed, rate, BOUND_MATCHES)
        ])
        played = forward_kinematics(candidates[:, :count], skeleton, zero_root=True)
        error = np.linalg.norm(played - real[:count], axis=-1).mean((-2, -1))
        out.append(candidates[np.argmin(error)])
    return np.stack(out)


def predict_all(windows, horizon, models, skeleton, rate):
    """Every predictor's (N, H, W) rows for one take's windows (the truth is read by the
    bound only)."""
    observed = windows.observed
    history = history_match(observed, horizon, rate)
    predictions = {"zero-velocity": zero_velocity(observed, horizon), "history match": history}
    periodic = observed_is_periodic(observed, rate)
    handover = rows_for(TUNING.cycle_lead_seconds, rate)
    blend = rows_for(TUNING.handover_blend_seconds, rate)
    for name, model in models.items():
        predicted = model.predict(observed, horizon)
        handed = hand_over(predicted, history, handover, blend)
        predictions[name] = predicted
        predictions[f"{name} → history"] = handed
        predictions[f"{name} → history if periodic"] = np.where(
            periodic[:, None, None], handed, predicted
        )
        predictions[f"{name}: the add-on's default"] = addon_path(
            observed, horizon, model, skeleton, rate
        )
        predictions[f"{name}: the add-on, no check"] = addon_path(
            observed, horizon, model, skeleton, rate, self_check=False
        )
        predictions[BEST_MATCH_BOUND.format(name, BOUND_MATCHES)] = best_match_with_truth(
            windows, predicted, skeleton, rate
        )
    return predictions


def windows_of(curve_sum, count, rate, spans):
    """Mean of a per-frame sum over each time window; None where nothing counts."""
    out = []
    for low, high in spans:
        frames = slice(int(round(low * rate)), int(round(high * rate)))
        total, n = curve_sum[frames].sum(), count[frames].sum()
        out.append(float(total / n) if n else None)
    return out


def summarise(scores: Scores, rate, spans):
    horizon = scores.horizon
    short = min(int(round(SHORT_S * rate)), horizon)
    ones = np.full(horizon, float(scores.windows))
    mpjpe = windows_of(scores.error, scores.truth_count, rate, spans)
    pred = windows_of(scores.speed, scores.truth_count, rate, spans)
    true = windows_of(scores.truth_speed, scores.truth_count, rate, spans)
    speed_ratio = [p / t if p is not None and t else None for p, t in zip(pred, true, strict=True)]
    observed_speed = scores.observed_speed / max(scores.windows, 1)
    summary = {
        "windows": scores.windows,
        "frames_with_truth": [int(n) for n in windows_count(scores.truth_count, rate, spans)],
        "mpjpe": mpjpe,
        "speed_ratio": speed_ratio,
        "speed_ratio_short": float(scores.speed[:short].sum() / scores.truth_speed[:short].sum()),
        "speed_ratio_horizon_truth": float(scores.speed.sum() / scores.truth_speed.sum()),
        "speed_ratio_horizon_observed": float(
            scores.speed_all.sum() / ones.sum() / observed_speed
        ),
        "speed_ratio_last_window_observed": (
            windows_of(scores.speed_all, ones, rate, spans[-1:])[0] / observed_speed
        ),
        "sliding": [float(np.nanmean(column)) for column in zip(*scores.sliding, strict=True)],
        "actions_mpjpe": {
            action: windows_of(total, count, rate, spans)
            for action, (total, count) in scores.action_error.items()
        },
        "curves": {
            "mpjpe": _curve(scores.error, scores.truth_count, 1),
            "speed_ratio": _curve(scores.speed, scores.truth_speed, 3),
            "speed_over_observed": _curve(scores.speed_all, ones * observed_speed, 3),
        },
    }
    if scores.periods:
        summary["periods"] = period_summary(scores.periods)
    return summary


def windows_count(count, rate, spans):
    return [count[int(round(a * rate)) : int(round(b * rate))].sum() for a, b in spans]


def _curve(numerator, denominator, decimals):
    """Per-frame ratios, rounded for the JSON; None where the denominator is 0."""
    pairs = zip(numerator, denominator, strict=True)
    return [round(float(n / d), decimals) if d else None for n, d in pairs]


def period_summary(periods):
    """Per gait window (observed, 0-4 s, 0-10 s, truth 0-4 s) periods -> medians and
    how often each was found."""
    columns = list(zip(*periods, strict=True))
    observed = np.array([np.nan if p is None else p for p in columns[0]])
    out = {
        "windows": len(periods),
        "observed_found": int(np.isfinite(observed).sum()),
        "observed_median_s": _median(observed),
    }
    for label, column in zip(("short", "horizon", "truth"), columns[1:], strict=True):
        values = np.array([np.nan if p is None else p for p in column])
        out[f"{label}_found"] = int(np.isfinite(values).sum())
        out[f"{label}_median_s"] = _median(values)
        out[f"{label}_over_observed"] = _median(values / observed)
    return out


def _median(values):
    finite = values[np.isfinite(values)]
    return float(np.median(finite)) if len(finite) else None


def _number(value, decimals=1):
    return "–" if value is None or not np.isfinite(value) else f"{value:.{decimals}f}"


def markdown(dataset, summaries, spans, settings, horizon_s, missing, grouped_by="action"):
    labels = [f"{a:g}-{b:g} s" for a, b in spans]
    whole = f"0-{horizon_s:g} s"
    first = next(iter(summaries.values()))
    counts = first["frames_with_truth"]
    truth_frames = ", ".join(f"{a} {n}" for a, n in zip(labels, counts, strict=True))
    # A horizon of SHORT_S has one span for both summaries: it is shown once.
    beyond_short = horizon_s > SHORT_S
    speed_keys = [k for k in SPEED_SUMMARIES if beyond_short or k != "speed_ratio_horizon_truth"]
    header = (
        ["predictor"]
        + [f"MPJPE {label}" for label in labels]
        + [f"speed / truth {label}" for label in labels]
        + [f"speed / truth 0-{SHORT_S:g} s"] + [f"speed / truth {whole}"] * beyond_short
        + [f"speed / observed {whole}", f"speed / observed {labels[-1]}"]
        + [f"foot sliding 0-{SHORT_S:g} s mm/s (truth)"]
    )
    lines = [
        f"# Long continuations · {dataset}",
        "",
        f"{settings}. Windows: {first['windows']}; frames with truth: {truth_frames}.",
        "Speed: the prediction's mean joint speed (root zeroed) over the truth's in the same",
        "frames, or over the observed history's. Foot sliding: the feet's horizontal speed while",
        "within 2 cm of their lowest height nearby, over the first 4 s or what truth there is.",
        "",
        "| " + " | ".join(header) + " |",
        "|---|" + "---|" * (len(header) - 1),
    ]
    for name, s in summaries.items():
        prediction_sliding, truth_sliding = s["sliding"]
        cells = (
            [name]
            + [_number(v) for v in s["mpjpe"]]
            + [_number(v, 2) for v in s["speed_ratio"]]
            + [_number(s[key], 2) for key in speed_keys]
            + [f"{_number(prediction_sliding, 0)} ({_number(truth_sliding, 0)})"]
        )
        lines.append("| " + " | ".join(cells) + " |")
    gait = {name: s["periods"] for name, s in summaries.items() if "periods" in s}
    if gait:
        p = next(iter(gait.values()))
        lines += [
            "",
            f"Walking/running windows: {p['windows']}; a period found in the observed history in "
            f"{p['observed_found']} (median {_number(p['observed_median_s'], 2)} s), in the "
            f"truth's first {SHORT_S:g} s in {p['truth_found']} "
            f"(median {_number(p['truth_median_s'], 2)} s).",
            "",
            f"| predictor | periodic 0-{SHORT_S:g} s | period / observed"
            + (f" | periodic {whole} | period / observed |" if beyond_short else " |"),
            "|---|---|---|" + "---|---|" * beyond_short,
        ]
        for name, q in gait.items():
            cells = [f"{q['short_found']}/{q['windows']}", _number(q["short_over_observed"], 2)]
            if beyond_short:
                cells += [f"{q['horizon_found']}/{q['windows']}",
                          _number(q["horizon_over_observed"], 2)]
            lines.append(f"| {name} | " + " | ".join(cells) + " |")
    actions = sorted(first["actions_mpjpe"])
    columns = sorted({0, labels.index("2-4 s") if "2-4 s" in labels else len(labels) - 1})
    for column in columns:
        lines += [
            "",
            f"MPJPE (mm) per {grouped_by}, {labels[column]}:",
            "",
            f"| {grouped_by} | " + " | ".join(summaries) + " |",
            "|---|" + "---|" * len(summaries),
        ]
        for action in actions:
            values = [s["actions_mpjpe"][action][column] for s in summaries.values()]
            lines.append(f"| {action} | " + " | ".join(map(_number, values)) + " |")
    if missing:
        lines += ["", "Not evaluated: " + ", ".join(missing)]
    return "\n".join(lines) + "\n"


def plot(path, dataset, summaries, rate):
    """Error and speed against time, or a message saying why there is no plot."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return "matplotlib is not installed in this environment: no plot (the JSON has the curves)"
    figure, (top, bottom) = plt.subplots(2, 1, figsize=(9, 7), sharex=True)
    for name, s in summaries.items():
        curves = s["curves"]
        times = (np.arange(len(curves["mpjpe"])) + 1) / rate
        mpjpe = np.array([np.nan if v is None else v for v in curves["mpjpe"]])
        top.plot(times, mpjpe, label=name)
        bottom.plot(times, curves["speed_over_observed"], label=name)
    top.set_ylabel("MPJPE (mm)")
    top.set_title(f"{dataset}: long continuations")
    bottom.set_ylabel("joint speed / observed history's")
    bottom.set_xlabel("time after the cut (s)")
    bottom.axhline(1.0, color="grey", linewidth=0.5)
    top.legend(fontsize=7)
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)
    return f"wrote {path}"


def run_dataset(dataset, model_names, args, spans, data_root):
    rate = datasets.ROW_RATE_HZ[dataset]
    models = {name: runtime.load(name) for name in model_names}
    observed_rows = int(round(args.observed * rate))
    horizon_rows = int(round(args.horizon * rate))
    needed = {name: model.min_history for name, model in models.items()}
    needed["history match"] = min_history_rows(rate)
    for name, rows in needed.items():
        if observed_rows < rows:
            raise SystemExit(f"{name} needs {rows} rows, --observed gives {observed_rows}")
    skeleton = get_skeleton(dataset)
    takes, missing = load_test_takes(dataset, data_root)
    min_truth_rows = int(round(args.min_truth * rate))
    scores = defaultdict(lambda: Scores(horizon_rows))
    too_short = []
    start = time.perf_counter()
    for take, rows in takes:
        windows = take_windows(
            rows, take.action, observed_rows, horizon_rows, min_truth_rows, args.stride
        )
        if windows is None:
            too_short.append(f"{take} ({len(rows)} rows: too short for a window)")
            continue
        predictions = predict_all(windows, horizon_rows, models, skeleton, rate)
        score_take(windows, predictions, skeleton, rate, scores)
        print(f"  {take}: {len(windows.observed)} windows, {time.perf_counter() - start:.0f} s")
    summaries = {name: summarise(s, rate, spans) for name, s in scores.items()}
    settings = (
        f"Observed {args.observed:g} s ({observed_rows} rows at {rate:g} Hz), predicted "
        f"{args.horizon:g} s ({horizon_rows} rows), a window every {args.stride} rows with at "
        f"least {args.min_truth:g} s of truth"
    )
    return summaries, settings, missing + too_short


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--dataset", nargs="+", choices=sorted(datasets.DATASETS), default=["h36m", "cmu"]
    )
    parser.add_argument(
        "--models",
        default=",".join(DEFAULT_MODELS),
        help="comma-separated model names; each runs on its own skeleton's data set",
    )
    parser.add_argument("--windows", default=DEFAULT_WINDOWS, help="time windows, seconds")
    parser.add_argument("--observed", type=float, default=2.0, help="seconds of history")
    parser.add_argument("--horizon", type=float, default=10.0, help="seconds predicted")
    parser.add_argument("--stride", type=int, default=60, help="rows between windows")
    parser.add_argument(
        "--min-truth", type=float, default=1.0, help="seconds of truth a window needs"
    )
    parser.add_argument("--out", default="benchmarks/results/long_horizon")
    parser.add_argument("--data")
    args = parser.parse_args()
    spans = parse_windows(args.windows)
    data_root = datasets.resolve_data_root(args.data)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    names = [n for n in args.models.split(",") if n]
    for dataset in args.dataset:
        model_names = [n for n in names if runtime.load(n).skeletons == (dataset,)]
        print(f"{dataset}: {', '.join(model_names) or 'baselines only'}")
        summaries, settings, missing = run_dataset(dataset, model_names, args, spans, data_root)
        rate = datasets.ROW_RATE_HZ[dataset]
        stem = out / f"long_horizon_{dataset}"
        text = markdown(dataset, summaries, spans, settings, args.horizon, missing)
        stem.with_suffix(".md").write_text(text)
        result = {
            "dataset": dataset,
            "settings": settings,
            "windows_s": spans,
            "not_evaluated": missing,
            "predictors": summaries,
        }
        stem.with_suffix(".json").write_text(json.dumps(result) + "\n")
        print(text)
        print(plot(stem.with_suffix(".png"), dataset, summaries, rate))


if __name__ == "__main__":
    main()
