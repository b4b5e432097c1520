"""Wall time of whole baseline evaluations, data loading included.

    .venv/bin/python benchmarks/evaluate_baselines.py [--repeats 3]

Each run starts from the files on disk (nothing cached between runs) and goes
through the same function the evaluation CLI calls. The target for the
zero-velocity H3.6M Euler evaluation is under 30 s on a 2-core machine.
"""

from __future__ import annotations

import argparse
import statistics
import time

from motion_core import datasets, protocol
from motion_core.baselines import BASELINES

CASES = [
    ("zero-velocity", "h36m", "euler", 8),
    ("zero-velocity", "h36m", "mpjpe", 8),
    ("constant-velocity", "h36m", "euler", 8),
    ("zero-velocity", "cmu", "euler", 8),
    ("zero-velocity", "h36m", "euler", 256),
]


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--data")
    args = parser.parse_args()
    root = datasets.resolve_data_root(args.data)
    print(
        f"{'model':<18} {'dataset':<7} {'metric':<6} {'windows':>7}  median s  (of {args.repeats})"
    )
    for model, dataset, metric, windows in CASES:
        times = []
        for _ in range(args.repeats):
            start = time.perf_counter()
            protocol.evaluate(BASELINES[model], dataset, metric, root, windows)
            times.append(time.perf_counter() - start)
        print(f"{model:<18} {dataset:<7} {metric:<6} {windows:>7}  {statistics.median(times):8.2f}")


if __name__ == "__main__":
    main()
