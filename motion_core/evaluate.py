"""Evaluate a predictor on the standard protocols.

python -m motion_core.evaluate --dataset h36m --model zero-velocity --metric euler
"""

from __future__ import annotations

import argparse
import sys

from tqdm import tqdm

from motion_core import datasets, protocol, runtime


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m motion_core.evaluate", description=__doc__.split("\n")[1]
    )
    parser.add_argument("--dataset", choices=sorted(datasets.DATASETS), required=True)
    parser.add_argument(
        "--model", required=True, help=f"one of {runtime.available()} or a weights file"
    )
    parser.add_argument("--metric", choices=sorted(protocol.METRICS), default="euler")
    parser.add_argument("--windows", type=int, choices=protocol.WINDOW_COUNTS, default=8)
    parser.add_argument(
        "--data", help="data root holding h3.6m/ and cmu_mocap/ (default ../shared/data)"
    )
    parser.add_argument("--actions", nargs="+", help="a subset of the data set's actions")
    parser.add_argument("--json", help="write the result here")
    args = parser.parse_args(argv)
    try:  # the model first: a wrong name is said even where the data is absent
        predictor = runtime.load(args.model)
        data_root = datasets.resolve_data_root(args.data)
    except (datasets.MissingDataError, KeyError, ValueError) as error:  # WeightsError too
        print(f"error: {error}", file=sys.stderr)
        return 2
    if predictor.output == "positions" and args.metric != "mpjpe":
        print(
            f"error: {predictor.name} predicts joint positions; use --metric mpjpe", file=sys.stderr
        )
        return 2
    if args.dataset not in predictor.skeletons:
        print(
            f"error: {predictor.name} runs on {predictor.skeletons}, not {args.dataset}",
            file=sys.stderr,
        )
        return 2
    unknown = set(args.actions or []) - set(datasets.DATASETS[args.dataset])
    if unknown:
        print(f"error: {args.dataset} has no action {sorted(unknown)}", file=sys.stderr)
        return 2

    def progress(actions):
        return tqdm(
            actions,
            desc=f"{args.model} {args.dataset} {args.metric}",
            unit="action",
            file=sys.stderr,
        )

    result = protocol.evaluate(
        predictor.predict, args.dataset, args.metric, data_root, args.windows,
        args.actions, predictor.name, progress,
    )
    print(protocol.markdown_table(result))
    if args.json:
        protocol.write_json(result, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
