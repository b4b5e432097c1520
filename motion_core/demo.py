"""The main job on an embedded default: continue a generated walk and score it.

    python -m motion_core.demo [--dataset h36m|cmu] [--model NAME ...]

Makes a 6 s walk cycle on the canonical skeleton (no data set needed), cuts it
at 4 s, predicts the next second from the 2 s before the cut with each model,
and prints the per-horizon joint-position error (mm) against the real
continuation.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from motion_core import protocol, runtime
from motion_core.sample_takes import walk_cycle
from motion_core.skeleton import get_skeleton

CUT_SECONDS = 4.0


def continue_walk(model: str, dataset: str = "h36m") -> dict[str, float]:
    """Error (mm) at the reported horizons of ``model`` on the generated walk."""
    skeleton = get_skeleton(dataset)
    take = walk_cycle(skeleton, seconds=CUT_SECONDS + 2.0)
    cut = int(CUT_SECONDS * 25)
    predictor = runtime.load(model)
    observed = take[cut - protocol.OBSERVED : cut]
    future = take[cut : cut + protocol.PREDICTED]
    predicted = predictor.predict(observed, protocol.PREDICTED)
    errors = protocol.mpjpe(predicted[None], future[None], skeleton)
    return {ms: float(errors[f]) for ms, f in protocol.horizon_columns(protocol.PREDICTED).items()}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m motion_core.demo", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--dataset", choices=["h36m", "cmu"], default="h36m")
    parser.add_argument("--model", nargs="+", default=runtime.available())
    args = parser.parse_args(argv)
    rows = {model: continue_walk(model, args.dataset) for model in args.model}
    horizons = list(next(iter(rows.values())))
    print(
        f"Generated walk on the {args.dataset} skeleton, cut at {CUT_SECONDS:.0f} s, 1 s predicted"
    )
    print("MPJPE (mm) against the real continuation\n")
    print("| model | " + " | ".join(f"{h} ms" for h in horizons) + " |")
    print("|---|" + "---|" * len(horizons))
    for model, errors in rows.items():
        print(f"| {model} | " + " | ".join(f"{errors[h]:.1f}" for h in horizons) + " |")
    mean = {m: np.mean(list(e.values())) for m, e in rows.items()}
    print(f"\nbest over the horizon: {min(mean, key=mean.get)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
