"""Every shipped model on the standard protocols: the thesis's 8 windows and 256, side by side.

    .venv/bin/python benchmarks/protocol_tables.py [--models NAME ...] [--weights DIR]
        [--out DIR] [--against DIR] [--data DIR]

For each model (default: every weights file in ``--weights``, ``motion_core/weights``
unless given: an earlier commit's weights can be measured from a folder) and each
metric it is judged on (Euler angles and MPJPE for the angle models, MPJPE for the 3D
ones), :func:`motion_core.protocol.evaluate` -- the evaluation CLI's own call -- runs
over every action of the model's data set with 8 and with 256 windows. Each model's
results go to ``OUT/<model>.json`` (default ``benchmarks/results/protocol``); the
tables print per action, ``8 / 256`` in each cell. Actions whose test files are
missing from the data copy are listed as not evaluated, with the files.

``--against DIR`` compares with results stored there (an earlier run): for each model,
metric and window count, the largest change of the action average at any horizon, in
per cent (positive: worse), so a protocol regression is visible.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from motion_core import datasets, protocol, runtime  # noqa: E402

WEIGHTS = ROOT / "motion_core" / "weights"
DEFAULT_OUT = ROOT / "benchmarks" / "results" / "protocol"


def metrics_for(predictor) -> tuple[str, ...]:
    return ("mpjpe",) if predictor.output == "positions" else ("euler", "mpjpe")


def evaluate_model(path: Path, data_root: Path) -> dict:
    """{metric: {windows: result}} for one weights file on its data set."""
    predictor = runtime.load(path)
    name = path.stem
    (dataset,) = predictor.skeletons
    return {
        metric: {
            str(windows): protocol.evaluate(
                predictor.predict, dataset, metric, data_root, windows, model_name=name
            )
            for windows in protocol.WINDOW_COUNTS
        }
        for metric in metrics_for(predictor)
    }


def side_by_side(name: str, results: dict) -> str:
    """One model's tables: per action and the average, ``8 / 256`` in each cell."""
    out = []
    for metric, by_windows in results.items():
        few, many = by_windows["8"], by_windows["256"]
        decimals = 1 if metric == "mpjpe" else 2
        horizons = [str(h) for h in few["horizons_ms"]]
        out += [
            f"#### {name} · {few['dataset']} · {metric} · 8 / 256 windows", "",
            "| action | " + " | ".join(f"{h} ms" for h in horizons) + " |",
            "|---|" + "---|" * len(horizons),
        ]
        rows = [(a, few["actions"][a], many["actions"][a]) for a in few["actions"]]
        rows.append(("**average**", few["average"], many["average"]))
        for action, a, b in rows:
            out.append(f"| {action} | " + " | ".join(
                f"{a[h]:.{decimals}f} / {b[h]:.{decimals}f}" for h in horizons) + " |")
        if few["not_evaluated"]:
            out += ["", "Not evaluated: " + "; ".join(
                f"{a} ({why})" for a, why in few["not_evaluated"].items())]
        out.append("")
    return "\n".join(out)


def largest_changes(results: dict, earlier: dict) -> dict[str, float]:
    """'metric/windows' -> the largest change (%) of the action average at any horizon."""
    changes = {}
    for metric, by_windows in results.items():
        for windows, result in by_windows.items():
            before = earlier.get(metric, {}).get(windows)
            if before is None:
                continue
            changes[f"{metric}/{windows}"] = max(
                100.0 * (result["average"][h] / before["average"][h] - 1.0)
                for h in result["average"]
            )
    return changes


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--models", nargs="+", help="weights names (default: all in --weights)")
    parser.add_argument("--weights", type=Path, default=WEIGHTS)
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    parser.add_argument("--against", type=Path, help="a folder of earlier results")
    parser.add_argument("--data", help="data root (default ../shared/data)")
    args = parser.parse_args(argv)
    try:
        data_root = datasets.resolve_data_root(args.data)
    except datasets.MissingDataError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    for name in args.models or sorted(p.stem for p in args.weights.glob("*.npz")):
        results = evaluate_model(args.weights / f"{name}.npz", data_root)
        (args.out / f"{name}.json").write_text(json.dumps(results, indent=1) + "\n")
        print(side_by_side(name, results), flush=True)
        earlier_path = args.against / f"{name}.json" if args.against else None
        if earlier_path and earlier_path.is_file():
            changes = largest_changes(results, json.loads(earlier_path.read_text()))
            print(f"{name}: largest change of the average at any horizon against "
                  f"{earlier_path}: " + ", ".join(f"{k} {v:+.1f} %" for k, v in changes.items())
                  + "\n", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
