"""Export a trained model to the runtime's weights file (npz, no pickle).

    python -m motion_core.export CHECKPOINT OUT [--name NAME]

``CHECKPOINT`` is a checkpoint written by ``python -m motion_core.train``;
``OUT`` a ``.npz`` path. :func:`torch_model_from_weights` goes the other way,
so tests can run the torch model the file describes beside the numpy runtime.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from motion_core.models import build_model, input_frames, output_frames, space
from motion_core.runtime.weights import Weights, save_weights

RUNTIME_KIND = {"cha": "cha", "dgcn": "dgcn", "dgcn3d": "dgcn"}


def export_model(
    cfg: dict, state_dict: dict, stats, path: str | Path, name: str, extra: dict | None = None,
    param_dtype=np.float32,
) -> Path:
    """A model configuration (``motion_core.models.config``), its state dict and the
    normalisation statistics -> a weights file at ``path``."""
    params = {
        key: value.detach().cpu().numpy()
        for key, value in state_dict.items()
        if not key.endswith("num_batches_tracked") and value.is_floating_point()
    }
    return save_weights(
        path, name=name, model=RUNTIME_KIND[cfg["kind"]], config=cfg["model"],
        skeleton=cfg["dataset"], input_frames=input_frames(cfg), output_frames=output_frames(cfg),
        mean=stats.mean, std=stats.std, used_dims=stats.used_dims, params=params,
        extra={"kind": cfg["kind"], "space": space(cfg["kind"]), "preset": cfg["preset"],
               "train": cfg["train"], **(extra or {})},
        param_dtype=param_dtype,
    )


def config_from_weights(weights: Weights) -> dict:
    extra = weights.meta["extra"]
    return {
        "kind": extra["kind"], "dataset": weights.skeleton, "preset": extra["preset"],
        "model": weights.config, "train": extra["train"],
    }


def torch_model_from_weights(weights: Weights):
    """The torch model a weights file describes, in eval mode."""
    import torch

    model = build_model(config_from_weights(weights))
    state = model.state_dict()
    for key, value in weights.params.items():
        state[key] = torch.as_tensor(value)
    model.load_state_dict(state)
    return model.eval()


def provenance(cfg: dict, extra_root: Path | None = None) -> dict:
    """What a fine-tuning run started from and the extra sets it read, for the card: the
    shipped weights' name, steps and time (read before the new weights replace them), and
    each extra set's manifest but its per-take list."""
    from motion_core.runtime.weights import load_weights
    from motion_core.train import DEFAULT_EXTRA_ROOT, SHIPPED_WEIGHTS

    found = {}
    if cfg["train"].get("init") == "shipped":
        start = load_weights(SHIPPED_WEIGHTS / f"{cfg['kind']}-{cfg['dataset']}.npz").meta
        found["started_from"] = {
            "name": start["name"], "steps": start["extra"]["steps"],
            "wall_seconds": start["extra"]["wall_seconds"],
            "preset": start["extra"]["preset"],
        }
    sets = {}
    for name in cfg["train"].get("extra_sets", ()):
        manifest = json.loads(((extra_root or DEFAULT_EXTRA_ROOT) / name / "manifest.json")
                              .read_text())
        sets[name] = {key: value for key, value in manifest.items() if key != "takes"}
    if sets:
        found["extra_sets"] = sets
    return found


def main(argv: list[str] | None = None) -> int:
    import os
    import platform

    import torch

    from motion_core.train import load_checkpoint, stats_from_tensors

    parser = argparse.ArgumentParser(
        prog="python -m motion_core.export", description=__doc__.split("\n")[0]
    )
    parser.add_argument("checkpoint", help="a run's best.pt or last.pt")
    parser.add_argument("out", help="the .npz to write")
    parser.add_argument("--name", help="the model's name (default: OUT's file name)")
    parser.add_argument("--half", action="store_true", help="store the parameters as float16")
    parser.add_argument(
        "--conditions", help="how the run was trained, for the card (threads, what ran beside it)"
    )
    parser.add_argument(
        "--extra", help="folder of the extra training sets the run used (default training_data/)"
    )
    args = parser.parse_args(argv)
    model, checkpoint = load_checkpoint(args.checkpoint)
    out = Path(args.out)
    extra = {
        "machine": f"{platform.machine()}, {os.cpu_count()} CPU cores, torch {torch.__version__}",
        "steps": int(checkpoint["step"]),
        "wall_seconds": float(checkpoint["wall_seconds"]),
        "validation_metric": checkpoint["validation_metric"],
        "best_validation": float(checkpoint["best_validation"]),
    }
    if args.conditions:
        extra["conditions"] = args.conditions
    extra.update(provenance(checkpoint["config"], Path(args.extra) if args.extra else None))
    path = export_model(
        checkpoint["config"], model.state_dict(), stats_from_tensors(checkpoint["stats"]), out,
        args.name or out.stem, extra, np.float16 if args.half else np.float32,
    )
    print(f"wrote {path} ({path.stat().st_size / 1e6:.1f} MB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
