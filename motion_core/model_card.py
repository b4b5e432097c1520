"""Write a shipped model's card from measurements, never by hand.

    python -m motion_core.model_card WEIGHTS [--curve RUN/curve.csv] [--out CARD.md]
        [--ablation OTHER.npz [--ablation-curve OTHER_RUN/curve.csv]]
        [--long-horizon benchmarks/results/long_horizon/long_horizon_DATASET.json
        [--real-takes RUN.json [--before RUN.json]] [--model-on-takes RUN.json]
        [--only-sections]

The card evaluates the weights on the standard protocol (8 windows, every
evaluable action: Euler angles, and MPJPE for H3.6M) beside zero-velocity and
the thesis's figures for the same actions, and records the data, the split
and its missing files, the configuration, the steps, wall time and machine
(from the weights file, which the exporter filled from the checkpoint), the
learning curve, and the licence. ``--ablation`` adds a table setting the
model beside another run of the same data and metric (the residual GCN against
the dense one): parameters, steps, wall time, best validation, protocol averages.
``--long-horizon`` adds the model's long continuations from a
``benchmarks/long_horizon.py`` run (the plain model, the add-on's own core call,
and zero-velocity) with issue 14's criteria for 2-4 s. With ``--only-sections`` the
sections given (long continuations, real takes, the model on real takes) alone are
rewritten in an existing card (the rest was measured when the model was made, from a
run whose curve may be gone).
``--real-takes`` adds the add-on's default path with this model on the real-take
corpus (``benchmarks/real_takes.py --out``), with ``--before`` the same run with the
weights the model replaced; ``--model-on-takes`` the model alone on the corpus under
input variants (``benchmarks/model_on_takes.py --out``), the diagnosis of what makes
it lose there. A model fine-tuned on extra public mocap (preset ``cpu-mixed``) says
what it started from and each extra set's source, commit, licence and size.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path

import numpy as np

from motion_core import baselines, datasets, models, protocol, runtime, thesis_results
from motion_core.runtime.weights import load_weights
from motion_core.tuning import TUNING

LICENCES = {
    "h36m": "Trained on Human3.6M, which its authors license for non-commercial academic "
    "research only: these weights carry that restriction.",
    "cmu": "Trained on the CMU Graphics Lab Motion Capture Database, which may be used freely "
    "(the data itself may not be resold).",
}


def _row_time(dataset: str) -> str:
    """What real time one row of the model is, and how the protocol's tables label it."""
    rate = datasets.ROW_RATE_HZ[dataset]
    text = f"a row is {1000 / rate:.1f} ms of real time ({rate:g} Hz)"
    if rate != datasets.MODEL_FPS:
        text += (f"; the protocol tables below keep the published convention of labelling a row "
                 f"{1000 // datasets.MODEL_FPS} ms, so their '1000 ms' is "
                 f"{1000 * datasets.MODEL_FPS / rate:.0f} ms of real motion")
    return text + "."


def _table(rows: dict[str, dict[str, float]], horizons: list[str], decimals: int) -> list[str]:
    lines = [
        "| | " + " | ".join(f"{h} ms" for h in horizons) + " |",
        "|---|" + "---|" * len(horizons),
    ]
    for label, values in rows.items():
        cells = [f"{values[h]:.{decimals}f}" if h in values else "–" for h in horizons]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return lines


def compare(
    model: dict, zero: dict, thesis: dict[str, dict[str, float]]
) -> dict[str, dict[str, float]]:
    """Averages over the actions both the model and the thesis report, per horizon."""
    actions = [a for a in model["actions"] if a in thesis]
    horizons = [str(h) for h in model["horizons_ms"]]
    rows = {
        "this model": {
            h: np.mean([model["actions"][a][h] for a in model["actions"]]) for h in horizons
        },
        "zero-velocity": {
            h: np.mean([zero["actions"][a][h] for a in zero["actions"]]) for h in horizons
        },
    }
    if actions:
        rows[f"this model, the thesis's {len(actions)} actions"] = {
            h: np.mean([model["actions"][a][h] for a in actions]) for h in horizons
        }
        rows["thesis, same actions"] = {
            h: np.mean([thesis[a][h] for a in actions])
            for h in horizons
            if all(h in thesis[a] for a in actions)
        }
    return rows


def primary_metric(weights) -> str:
    """The metric a model is judged on: MPJPE for 3D models, else Euler."""
    return "mpjpe" if weights.space == "3d" else "euler"


def _ablation_arm(weights) -> tuple[str, str]:
    """('dense' or 'residual', 'preset `cpu-short`, 1,562,015 parameters, best at ...')."""
    extra = weights.meta["extra"]
    details = (
        f"preset `{extra['preset']}`, {models.dgcn_parameter_count(weights.config):,} parameters,"
        f" best at step {extra['steps']} ({float(extra['wall_seconds']) / 60:.0f} min),"
        f" validation {extra['best_validation']:.4f}"
    )
    return ("dense" if weights.config["dense"] else "residual"), details


def _whole_run(curve: Path | None) -> str:
    if curve is None or not curve.is_file():
        return "run length not recorded"
    with open(curve) as handle:
        last = list(csv.DictReader(handle))[-1]
    return f"{last['step']} steps in {float(last['wall_seconds']) / 60:.0f} min"


def ablation_section(
    weights, result: dict, curve: Path | None, other_path: Path, other_curve: Path | None,
    data_root: Path,
) -> list[str]:
    """This DGCN (its protocol ``result`` on its primary metric) beside another DGCN run,
    averaged over the evaluable actions."""
    other = load_weights(other_path)
    metric = result["metric"]
    for w in (weights, other):
        if w.meta["extra"]["kind"] not in ("dgcn", "dgcn3d"):
            raise ValueError(f"{w.name}: the ablation sets DGCN runs side by side, not {w.model}")
    if (other.skeleton, primary_metric(other)) != (weights.skeleton, metric):
        raise ValueError(f"{other_path} is not a {weights.skeleton} {metric} model")
    other_result = protocol.evaluate(
        runtime.from_weights(other).predict, other.skeleton, metric, data_root,
        model_name=other.name,
    )
    rows, runs = {}, []
    for w, r, c in ((weights, result, curve), (other, other_result, other_curve)):
        arm, details = _ablation_arm(w)
        rows[f"{arm}: {details}"] = {str(h): v for h, v in r["average"].items()}
        conditions = w.meta["extra"].get("conditions", "conditions not recorded")
        runs.append(f"- {arm}: {_whole_run(c)}; {conditions}.")
    lines = [
        f"## Ablation: dense against residual GCN ({metric}, average over the evaluable actions)",
        "",
    ]
    lines += _table(rows, [str(h) for h in result["horizons_ms"]], 1 if metric == "mpjpe" else 2)
    lines += ["", "The runs (same data, steps, batch and learning-rate schedule):", "", *runs]
    if other_curve is not None:
        lines += ["", "The other run's learning curve:", ""] + curve_section(other_curve)[2:]
    return lines + [""]


DEFAULT_CONTINUATION = "{}: the add-on's default"  # how long_horizon.py names the add-on's path
# long_horizon.py's bound on playing the take's own history on (not a predictor): the
# model's lead, then whichever of the take's distinct matches comes closest to the truth.
BOUND_MATCHES = 4  # as many as the variations benchmark offers
BEST_MATCH_BOUND = "{} → the best of the take's {} matches, chosen with the truth (a bound)"
LONG_HORIZON_DATA = {"h36m": "H3.6M S5, every action with a file", "cmu": "CMU's test trials"}
CRITERIA_WINDOW = [2.0, 4.0]  # issue 14 judges long continuations 2-4 s after the cut
MAX_ERROR_OVER_ZERO = 0.85  # MPJPE at most this fraction of zero-velocity's
MIN_SPEED_OVER_TRUTH = 0.7  # joint speed at least this fraction of the truth's
MAX_SLIDING_OVER_TRUTH = 1.5  # foot sliding at most this multiple of the truth's
LONG_HORIZON_HEADING = "## Long continuations"


def _fixed(value: float | None, decimals: int) -> str:
    return "–" if value is None else f"{value:.{decimals}f}"


def _criteria_met(scores: dict, zero: dict, window: int) -> str:
    """'meets 1 of 3 (MPJPE 180.3 mm: yes; ...)' for one predictor's benchmark scores."""
    error, speed = scores["mpjpe"][window], scores["speed_ratio"][window]
    sliding, truth_sliding = scores["sliding"]
    checks = [
        (
            f"MPJPE {_fixed(error, 1)} mm",
            error is not None and error <= MAX_ERROR_OVER_ZERO * zero["mpjpe"][window],
        ),
        (f"speed {_fixed(speed, 2)}", speed is not None and speed >= MIN_SPEED_OVER_TRUTH),
        (f"sliding {sliding:.0f} mm/s", sliding <= MAX_SLIDING_OVER_TRUTH * truth_sliding),
    ]
    verdicts = "; ".join(f"{label}: {'yes' if met else 'no'}" for label, met in checks)
    return f"meets {sum(met for _, met in checks)} of 3 ({verdicts})"


def long_horizon_section(weights, results: dict, source: Path) -> list[str]:
    """The card's long continuations from a ``benchmarks/long_horizon.py`` JSON
    (``results``, read from ``source``): this model, the add-on's default and
    zero-velocity in every time window, and issue 14's criteria."""
    name, dataset = weights.name, weights.skeleton
    if results["dataset"] != dataset:
        raise ValueError(
            f"{source} measures {results['dataset']}, {name} predicts {dataset}: pass "
            f"long_horizon_{dataset}.json"
        )
    predictors = results["predictors"]
    default = DEFAULT_CONTINUATION.format(name)
    if name not in predictors or default not in predictors:
        raise ValueError(
            f"{source} has no {name}: run benchmarks/long_horizon.py --dataset {dataset} "
            f"--models {name}"
        )
    windows = [list(w) for w in results["windows_s"]]
    if CRITERIA_WINDOW not in windows:
        raise ValueError(f"{source} has no 2-4 s window: run benchmarks/long_horizon.py with "
                         "--windows including 2-4")
    window = windows.index(CRITERIA_WINDOW)
    labels = [f"{a:g}-{b:g} s" for a, b in windows]
    zero = predictors["zero-velocity"]
    horizon_s = len(zero["curves"]["mpjpe"]) / datasets.ROW_RATE_HZ[dataset]
    models = ",".join(n for n in predictors if f"{n} → history" in predictors)
    rows = {
        "this model": predictors[name],
        "the add-on's default": predictors[default],
        "zero-velocity": zero,
    }
    bound = predictors.get(BEST_MATCH_BOUND.format(name, BOUND_MATCHES))
    if bound is not None:
        rows[f"the best of the take's {BOUND_MATCHES} matches, chosen with the truth"] = bound
    header = (
        [f"MPJPE {label} (mm)" for label in labels]
        + [f"speed / truth {label}" for label in labels]
        + [f"speed / observed 0-{horizon_s:g} s", "foot sliding 0-4 s (mm/s; truth's)"]
    )
    lines = [
        LONG_HORIZON_HEADING,
        "",
        f"From `benchmarks/long_horizon.py --dataset {dataset} --models {models} --windows "
        f"{','.join(f'{a:g}-{b:g}' for a, b in windows)}` ({source.as_posix()}): "
        f"{results['settings']}; {zero['windows']} windows of {LONG_HORIZON_DATA[dataset]}. "
        "The add-on's default is its own core call (`continuation.continue_motion`): the "
        "model's continuations of the take and of its mirror image averaged, drift "
        f"removed, the model's first {TUNING.cycle_lead_seconds:g} s crossfaded over "
        f"{TUNING.handover_blend_seconds:g} s "
        "into the take's own cycle where the observed history repeats closely (lag "
        f"correlation {TUNING.period_min_correlation:g} at the period), else its first "
        f"{TUNING.late_lead_seconds:g} s into the moment of the take that best matches the "
        "cut; the "
        "root travelling on the planted feet, and feet on the ground held where they landed.",
        "",
        "| | " + " | ".join(header) + " |",
        "|---|" + "---|" * len(header),
    ]
    for label, scores in rows.items():
        sliding, truth_sliding = scores["sliding"]
        cells = (
            [_fixed(v, 1) for v in scores["mpjpe"]]
            + [_fixed(v, 2) for v in scores["speed_ratio"]]
            + [f"{scores['speed_ratio_horizon_observed']:.2f}",
               f"{sliding:.0f} ({truth_sliding:.0f})"]
        )
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return lines + [
        "",
        f"Issue 14's criteria at {labels[window]}: MPJPE <= {MAX_ERROR_OVER_ZERO:g} x "
        f"zero-velocity's ({MAX_ERROR_OVER_ZERO * zero['mpjpe'][window]:.1f} mm), speed >= "
        f"{MIN_SPEED_OVER_TRUTH:g} of the truth's, foot sliding <= {MAX_SLIDING_OVER_TRUTH:g} x "
        f"the truth's ({MAX_SLIDING_OVER_TRUTH * predictors[name]['sliding'][1]:.0f} mm/s; the "
        f"benchmark measures sliding over 0-4 s). This model "
        f"{_criteria_met(predictors[name], zero, window)}; the add-on's default "
        f"{_criteria_met(predictors[default], zero, window)}."
        + ("" if bound is None else _bound_sentence(bound, zero, window)),
        "",
    ]


def _bound_sentence(bound: dict, zero: dict, window: int) -> str:
    """What the bound says about the MPJPE criterion, as a sentence to follow the verdicts."""
    error, zero_error = bound["mpjpe"][window], zero["mpjpe"][window]
    if error is None:
        return ""
    verdict = "meets" if error <= MAX_ERROR_OVER_ZERO * zero_error else "misses"
    return (f" Even the best of the take's {BOUND_MATCHES} distinct matches after the model's "
            f"lead, chosen with the truth, is {error:.1f} mm ({error / zero_error:.2f} x "
            f"zero-velocity's): the best choice among them {verdict} the MPJPE criterion.")


def long_horizon_from(weights, path: Path) -> list[str]:
    """:func:`long_horizon_section` from a ``benchmarks/long_horizon.py`` JSON file."""
    return long_horizon_section(weights, json.loads(path.read_text()), path)


def with_section(card_text: str, section: list[str]) -> str:
    """``card_text`` with the section headed as ``section`` (to the next ``## `` heading
    or the end) replaced by it, or ``section`` added at the end."""
    lines = card_text.rstrip("\n").split("\n")
    if section[0] in lines:
        start = lines.index(section[0])
        later = [i for i in range(start + 1, len(lines)) if lines[i].startswith("## ")]
        end = later[0] if later else len(lines)
    else:
        start = end = len(lines)
        section = ["", *section]
    return "\n".join(lines[:start] + section + lines[end:]).rstrip("\n") + "\n"


def metric_section(weights, model: dict, data_root: Path) -> list[str]:
    """The card's tables for one metric, from the model's protocol result ``model``."""
    dataset, metric = weights.skeleton, model["metric"]
    kind = weights.meta["extra"].get("kind", weights.model)
    zero = protocol.evaluate(
        baselines.zero_velocity, dataset, metric, data_root, model_name="zero-velocity"
    )
    thesis = thesis_results.published(kind, dataset, metric)
    decimals = 1 if metric == "mpjpe" else 2
    horizons = [str(h) for h in model["horizons_ms"]]
    unit = "mm, MPJPE" if metric == "mpjpe" else "rad, Euler angles"
    lines = [f"### {dataset} {metric} ({unit}), 8 windows", "", "Averages:", ""]
    lines += _table(compare(model, zero, thesis), horizons, decimals)
    lines += ["", "Per action (this model / zero-velocity / thesis):", ""]
    per_action = {}
    for action, values in model["actions"].items():
        per_action[action] = values
        per_action[f"{action} zero-vel."] = zero["actions"][action]
        if action in thesis:
            per_action[f"{action} thesis"] = thesis[action]
    lines += _table(per_action, horizons, decimals)
    if model["not_evaluated"]:
        lines += [
            "",
            "Not evaluated: " + "; ".join(f"{a} ({r})" for a, r in model["not_evaluated"].items()),
        ]
    return lines + [""]


def curve_section(curve: Path | None) -> list[str]:
    if curve is None or not curve.is_file():
        return []
    with open(curve) as handle:
        reader = csv.DictReader(handle)
        rows = [r for r in reader if r["validation_error"]]
        per_set = [f for f in reader.fieldnames if f.startswith("validation_")
                   and f != "validation_error"]
    step = max(1, len(rows) // 12)
    sets = [f.removeprefix("validation_") for f in per_set]
    lines = [
        "## Learning curve (validation error on held-out training windows)",
        "",
    ]
    if sets:
        lines += [f"The validation error chosen on is the mean over the sets ({', '.join(sets)}) "
                  "of each one's error over zero-velocity's on it; each set's own error beside.",
                  ""]
    lines += [
        "| step | wall time (min) | train loss | validation error |"
        + "".join(f" {name} |" for name in sets),
        "|---|---|---|---|" + "---|" * len(sets),
    ]
    for r in rows[::step] + ([rows[-1]] if rows and (len(rows) - 1) % step else []):
        lines.append(f"| {r['step']} | {float(r['wall_seconds']) / 60:.1f} | {r['train_loss']} | "
                     f"{float(r['validation_error']):.4f} |"
                     + "".join(f" {float(r[f]):.4f} |" for f in per_set))
    return lines + [""]


def _extra_set_text(name: str, about: dict, train: dict) -> str:
    summary = about["summary"]
    return (
        f" With it, `{name}`: {summary['takes_used']} takes, {summary['rows']:,} rows at "
        f"{about['rate_hz']:g} Hz ({summary['rows'] / about['rate_hz'] / 3600:.1f} h) from "
        f"{about['source']} at {about['commit'][:10]}, read through the add-on by "
        "benchmarks/training_set.py (manifest: benchmarks/training_set.json); "
        f"{summary['held_out']} takes held out for evaluation (those numbered _001 and the "
        "corpus's), every tenth of the rest held out whole for validation; "
        f"{100 * train.get('extra_fraction', 0):.0f} % of every batch."
    )


def _corpus_counts(takes: list[dict]) -> dict:
    ok = [t for t in takes if t["status"] == "ok"]
    ratios = np.array([t["ratio_1s"] for t in ok])
    return {"takes": len(ok), "beats": int((ratios < 1).sum()), "worst": float(ratios.max()),
            "mean_400ms": float(np.mean([t["ratio_400ms"] for t in ok])),
            "mean_1s": float(ratios.mean())}


def real_takes_section(path: Path, before: Path | None,
                       before_label: str = "the weights it replaced") -> list[str]:
    """The add-on's default path with this model on the corpus, beside an earlier run
    (``before``, called ``before_label``)."""
    runs = {"this model": json.loads(path.read_text())}
    if before is not None:
        runs[before_label] = json.loads(before.read_text())
    first = runs["this model"]
    lines = [
        "## Real takes (the add-on's default path)", "",
        f"From `benchmarks/real_takes.py --model {first['model']}`: the corpus of "
        f"benchmarks/corpus, {first['cuts']} cuts a take, {first['horizon_seconds']:g} s "
        "continued and judged from the keys against the take; ratio = the result's error over "
        "holding the pose at the cut's (below 1 beats holding).", "",
        "| take | " + " | ".join(f"{label} 400 ms / 1 s" for label in runs) + " |",
        "|---|" + "---|" * len(runs),
    ]
    by_id = {label: {t["id"]: t for t in run["takes"]} for label, run in runs.items()}
    for take in first["takes"]:
        if take["status"] != "ok":
            continue
        cells = []
        for label in runs:
            other = by_id[label].get(take["id"], {})
            cells.append(f"{other['ratio_400ms']:.2f} / {other['ratio_1s']:.2f}"
                         if other.get("status") == "ok" else "–")
        lines.append(f"| {take['id']} | " + " | ".join(cells) + " |")
    counts = {label: _corpus_counts(run["takes"]) for label, run in runs.items()}
    lines.append("| **beats holding (1 s), worst, mean 400 ms / 1 s** | " + " | ".join(
        f"{c['beats']}/{c['takes']}, {c['worst']:.2f}, {c['mean_400ms']:.2f} / {c['mean_1s']:.2f}"
        for c in counts.values()) + " |")
    return lines + [""]


def model_on_takes_section(weights, path: Path) -> list[str]:
    """The model alone on the corpus, under the input variants that isolate a cause."""
    found = json.loads(path.read_text())
    kind = weights.meta["extra"].get("kind", weights.model)
    if kind not in found["summary"]:
        return []
    summary = found["summary"][kind]
    variants = list(summary)
    lines = [
        "## On real takes, the model alone: what makes it lose", "",
        "From `benchmarks/model_on_takes.py`: the model continues 2 s of each corpus cut "
        "for 1 s at the model's edge (mirror image averaged, drift removed; nothing of the "
        "recipe after it), judged on the joints with the root zeroed, over holding the "
        "last pose; each variant changes one thing of the input (see the script).", "",
        "| take | " + " | ".join(variants) + " |",
        "|---|" + "---|" * len(variants),
    ]
    for take, ratios in found["takes"].items():
        lines.append(f"| {take} | " + " | ".join(f"{ratios[kind][v]:.2f}" for v in variants)
                     + " |")
    count = len(found["takes"])
    lines += [
        "| **beats holding** | " + " | ".join(
            f"{summary[v]['beats_hold']}/{count}" for v in variants) + " |",
        "| **mean ratio** | " + " | ".join(
            f"{summary[v]['mean_ratio']:.2f}" for v in variants) + " |",
        "| **worst** | " + " | ".join(f"{summary[v]['worst']:.2f}" for v in variants) + " |",
    ]
    return lines + [""]


def card(
    weights_path: Path, curve: Path | None, data_root: Path,
    ablation: Path | None = None, ablation_curve: Path | None = None,
    long_horizon: Path | None = None, real_takes: Path | None = None,
    before: Path | None = None, model_on_takes: Path | None = None,
    before_label: str = "the weights it replaced",
) -> str:
    weights = load_weights(weights_path)
    predictor = runtime.from_weights(weights)
    extra = weights.meta["extra"]
    dataset = weights.skeleton
    missing = [
        str(t)
        for split in ("train", "test")
        for t in datasets.missing_files(data_root, dataset, split)
    ]
    train = extra.get("train", {})
    extra_sets = extra.get("extra_sets", {})
    start = extra.get("started_from")
    lines = [
        f"# Model card: {weights.name}",
        "",
        f"- Model: {extra.get('kind', weights.model)} ({extra.get('space', '')} space), preset "
        f"`{extra.get('preset')}`, {weights.meta['input_frames']} observed frames -> "
        f"{weights.meta['output_frames']} per pass; {_row_time(dataset)}",
        f"- Data: {dataset}, the standard split ("
        + ("train S1 S6 S7 S8 S9 S11, test S5" if dataset == "h36m" else "train / test folders")
        + "); the last 10 % of every training take is held out for validation. Files missing "
        f"from the data copy and therefore not used: {', '.join(missing) or 'none'}."
        + "".join(_extra_set_text(name, about, train) for name, about in extra_sets.items()),
        "- Training: "
        + (f"fine-tuned from the shipped `{start['name']}` (preset `{start['preset']}`, "
           f"{start['steps']} steps, {float(start['wall_seconds']) / 60:.0f} min), then "
           if start else "")
        + f"{extra.get('steps', '?')} steps, "
        f"{float(extra.get('wall_seconds', 0)) / 60:.0f} min wall time on "
        f"{extra.get('machine', 'an unrecorded machine')}"
        + (f" ({extra['conditions']})" if "conditions" in extra else "")
        + "; best validation "
        f"{extra.get('best_validation', float('nan')):.4f} ({extra.get('validation_metric', '')}).",
        f"- Configuration: `{json.dumps(weights.config, sort_keys=True)}`",
        f"- Optimisation: `{json.dumps(train, sort_keys=True)}`",
        f"- Licence: {LICENCES[dataset]}"
        + "".join(f" The `{name}` set: {about['licence']}" for name, about in extra_sets.items()),
        "",
        "## Results on the standard protocol",
        "",
    ]
    metrics = [primary_metric(weights)] + (
        ["mpjpe"] if weights.space != "3d" and dataset == "h36m" else []
    )
    results = {
        metric: protocol.evaluate(
            predictor.predict, dataset, metric, data_root, model_name=weights.name
        )
        for metric in metrics
    }
    for result in results.values():
        lines += metric_section(weights, result, data_root)
    lines += curve_section(curve)
    if ablation is not None:
        lines += ablation_section(
            weights, results[metrics[0]], curve, ablation, ablation_curve, data_root
        )
    for section in measured_sections(weights, long_horizon, real_takes, before,
                                     model_on_takes, before_label):
        lines += section
    return "\n".join(lines) + "\n"


def measured_sections(
    weights, long_horizon: Path | None, real_takes: Path | None, before: Path | None,
    model_on_takes: Path | None, before_label: str = "the weights it replaced",
) -> list[list[str]]:
    """The card's sections made from benchmark runs, each starting with its heading."""
    sections = []
    if long_horizon is not None:
        sections.append(long_horizon_from(weights, long_horizon))
    if real_takes is not None:
        sections.append(real_takes_section(real_takes, before, before_label))
    if model_on_takes is not None:
        sections.append(model_on_takes_section(weights, model_on_takes))
    return [s for s in sections if s]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m motion_core.model_card", description=__doc__.split("\n")[0]
    )
    parser.add_argument("weights", type=Path)
    parser.add_argument("--curve", type=Path, help="the run's curve.csv")
    parser.add_argument("--out", type=Path, help="default: beside the weights, NAME.md")
    parser.add_argument("--ablation", type=Path, help="another run's weights to set beside")
    parser.add_argument("--ablation-curve", type=Path, help="that run's curve.csv")
    parser.add_argument(
        "--long-horizon", type=Path, help="benchmarks/long_horizon.py's JSON for this data set"
    )
    parser.add_argument(
        "--only-sections", action="store_true",
        help="rewrite only the sections given (--long-horizon, --real-takes, "
             "--model-on-takes) in the existing card",
    )
    parser.add_argument("--real-takes", type=Path, help="benchmarks/real_takes.py's JSON")
    parser.add_argument("--before", type=Path, help="an earlier run of the same (default: "
                        "with the weights this model replaced)")
    parser.add_argument("--before-label", default="the weights it replaced",
                        help="what the earlier run was, for its column")
    parser.add_argument(
        "--model-on-takes", type=Path, help="benchmarks/model_on_takes.py's JSON"
    )
    parser.add_argument("--data")
    args = parser.parse_args(argv)
    out = args.out or args.weights.with_suffix(".md")
    if args.only_sections:
        sections = measured_sections(load_weights(args.weights), args.long_horizon,
                                     args.real_takes, args.before, args.model_on_takes,
                                     args.before_label)
        if not sections or not out.is_file():
            parser.error("--only-sections needs a section's results and an existing card")
        text = out.read_text()
        for section in sections:
            text = with_section(text, section)
        out.write_text(text)
        print(f"rewrote {', '.join(s[0].removeprefix('## ') for s in sections)} in {out}")
        return 0
    text = card(
        args.weights, args.curve, datasets.resolve_data_root(args.data),
        args.ablation, args.ablation_curve, args.long_horizon, args.real_takes, args.before,
        args.model_on_takes, args.before_label,
    )
    out.write_text(text)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
