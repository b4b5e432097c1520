"""Train CHA or DGCN on one data set (all its actions, one model).

    python -m motion_core.train --model cha|dgcn|dgcn3d --dataset h36m|cmu --config paper|cpu
        [--resume] [--out DIR] [--max-minutes M] [--data DIR] [--threads N]

Data: the standard training split (H3.6M S1 S6 S7 S8 S9 S11, CMU train
trials), every take cut by :func:`motion_core.datasets.split_for_validation`:
the first 90 % trains, the last 10 % gives the validation windows (50 observed
+ 25 future frames), so validation never touches S5 or the CMU test trials and
never overlaps a training window. The normalisation statistics are the
standard ones over the complete training takes (:func:`training_stats`).

Validation error: the protocol's Euler error (``dgcn3d``: MPJPE in mm) over
the 25 future frames of the held-out windows, averaged over frames; the best
checkpoint is chosen on it alone.

Presets with ``extra_sets`` (``cpu-mixed``) also train on the rows that
``benchmarks/training_set.py`` builds (``--extra DIR``, default
``training_data/``): every tenth take of a set (in name order) is held out whole
for validation, with windows of the model's input + 25 frames, and a share of each
batch (``extra_fraction``) is drawn from the extra sets. The checkpoint is then
chosen on the mean over the sets of each one's error over zero-velocity's on it,
among the checkpoints whose error on the data set's own windows is at most
``MAIN_SET_TOLERANCE`` above the starting weights' (the protocols must not
regress); the curve keeps each set's error, and every validated checkpoint's
weights are kept in ``steps/`` so another choice can be made afterwards.
``init: shipped`` starts from the weights shipped now for the same model
(``motion_core/weights/<kind>-<dataset>.npz``; once a fine-tuned model ships, a
rerun starts from it) and keeps their normalisation statistics.

Run folder (default ``runs/<kind>-<dataset>-<preset>``): ``last.pt`` (resume
from it with ``--resume``), ``best.pt``, ``curve.csv`` (step, wall seconds,
mean training loss since the previous row, validation error). A checkpoint is a
``torch.save`` dict readable with ``torch.load(weights_only=True)``::

    format, kind, config, state_dict, stats {mean, std, used_dims}, skeleton,
    input_frames, output_frames, step, wall_seconds, validation_metric,
    best_validation, best_step, optimizer, torch_rng, sampler_rng

``load_checkpoint(path)`` gives the model (eval mode) and the checkpoint;
``predictor_from_checkpoint(path)`` a :class:`motion_core.models.TorchPredictor`.
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from motion_core import baselines, datasets, models, protocol
from motion_core.kinematics import forward_kinematics
from motion_core.models.cha import d_loss
from motion_core.models.dgcn import trajectory_loss
from motion_core.skeleton import get_skeleton, skeleton_for_width

CHECKPOINT_FORMAT = "motion_core.train/1"
VALIDATION_OBSERVED = protocol.OBSERVED
VALIDATION_FUTURE = protocol.PREDICTED
VALIDATION_STRIDE = 5  # frames between candidate validation windows
EXTRA_HELD_OUT_EVERY = 10  # every tenth take of an extra set validates, whole
# Fine-tuning on extra sets may cost the data set's own validation at most this share:
# the protocol tables may be at most 3 % worse than the weights it started from.
MAIN_SET_TOLERANCE = 0.03
CURVE_FIELDS = ("step", "wall_seconds", "train_loss", "validation_error")
DEFAULT_EXTRA_ROOT = Path(__file__).resolve().parents[1] / "training_data"
SHIPPED_WEIGHTS = Path(__file__).resolve().parent / "weights"


@dataclass
class TrainingData:
    sampler: datasets.WindowSampler | datasets.MixedSampler  # model-space training windows
    # name -> (N, observed + 25, W) held-out data-set rows; the data set's own first
    validation: dict[str, np.ndarray]
    stats: datasets.NormalizationStats
    missing: list[datasets.Take]


def validation_windows(
    parts: list[np.ndarray], count: int, seed: int,
    length: int = VALIDATION_OBSERVED + VALIDATION_FUTURE,
) -> np.ndarray:
    """A fixed draw of held-out windows. [(T, W)] -> (count or fewer, length, W)."""
    starts = datasets.window_starts([len(p) for p in parts], length, VALIDATION_STRIDE)
    if not len(starts):
        raise ValueError(f"no held-out segment is {length} frames long")
    picks = np.random.RandomState(seed).permutation(len(starts))[:count]
    return np.stack([parts[s][t : t + length] for s, t in starts[np.sort(picks)]])


def load_extra_set(extra_root: Path, name: str) -> dict[str, np.ndarray]:
    """An extra training set's rows by take name (``benchmarks/training_set.py``)."""
    path = extra_root / name / "rows.npz"
    if not path.is_file():
        raise datasets.MissingDataError(
            f"no extra training set at {path}: build it with benchmarks/training_set.py"
        )
    with np.load(path, allow_pickle=False) as rows:
        return {take: rows[take] for take in sorted(rows.files)}


def shipped_start(cfg: dict) -> tuple[dict, datasets.NormalizationStats]:
    """The shipped weights a fine-tuning run starts from -> (state dict, their stats)."""
    from motion_core.export import config_from_weights, torch_model_from_weights
    from motion_core.runtime.weights import load_weights

    weights = load_weights(SHIPPED_WEIGHTS / f"{cfg['kind']}-{cfg['dataset']}.npz")
    if config_from_weights(weights)["model"] != cfg["model"]:
        raise ValueError(f"the shipped {weights.name} is another model than {cfg['preset']}'s")
    stats = datasets.NormalizationStats(weights.mean, weights.std, weights.used_dims)
    return torch_model_from_weights(weights).state_dict(), stats


def prepare_data(cfg: dict, data_root: Path, extra_root: Path = DEFAULT_EXTRA_ROOT) -> TrainingData:
    dataset, kind, train_cfg = cfg["dataset"], cfg["kind"], cfg["train"]
    skeleton = get_skeleton(dataset)
    loaded, missing = datasets.load_takes(datasets.expected_takes(dataset, "train"), data_root)
    if not loaded:
        raise datasets.MissingDataError(f"no {dataset} training file under {data_root}")
    if train_cfg.get("init") == "shipped":
        stats = shipped_start(cfg)[1]
    else:
        stats, _ = datasets.training_stats(dataset, data_root)
    if not np.array_equal(stats.used_dims, skeleton.used_dims):
        raise ValueError(
            f"the training data's used dimensions ({len(stats.used_dims)}) differ from the "
            f"{dataset} skeleton's ({len(skeleton.used_dims)}); the data root may hold other files"
        )
    splits = [datasets.split_for_validation(rows) for rows in loaded.values()]
    window = models.input_frames(cfg) + models.output_frames(cfg)
    train = [models.rows_to_vectors(kind, part, stats) for part, _ in splits if len(part) >= window]
    sampler = datasets.WindowSampler(train, window, seed=train_cfg["seed"])
    held_out = [part for _, part in splits]
    validation = {dataset: validation_windows(
        held_out, train_cfg["validation_windows"], train_cfg["seed"]
    )}
    extra_train = []
    for name in train_cfg.get("extra_sets", ()):
        takes = list(load_extra_set(extra_root, name).values())
        held = set(range(0, len(takes), EXTRA_HELD_OUT_EVERY))
        extra_train += [
            models.rows_to_vectors(kind, rows, stats)
            for i, rows in enumerate(takes) if i not in held and len(rows) >= window
        ]
        validation[name] = validation_windows(
            [takes[i] for i in sorted(held)], train_cfg["validation_windows"], train_cfg["seed"],
            length=models.input_frames(cfg) + VALIDATION_FUTURE,
        )
    if extra_train:
        extra = datasets.WindowSampler(extra_train, window, seed=train_cfg["seed"] + 1)
        sampler = datasets.MixedSampler(sampler, extra, train_cfg["extra_fraction"])
    return TrainingData(sampler, validation, stats, missing)


def batch_loss(model, cfg: dict, batch: torch.Tensor) -> torch.Tensor:
    """Training loss of one batch of model-space windows (B, window, D)."""
    if cfg["kind"] == "cha":
        observed = cfg["model"]["observed_frames"]
        future = batch[:, observed:]
        return d_loss(model(batch[:, :observed], future.shape[1]), future, cfg["train"]["eta"])
    space = models.space(cfg["kind"])
    return trajectory_loss(model.predict(batch[:, : cfg["model"]["input_frames"]]), batch, space)


def validation_metric(kind: str) -> str:
    return "mpjpe_mm" if kind == "dgcn3d" else "euler"


def validation_error(
    predictor: models.TorchPredictor, windows: np.ndarray, chunk: int = 64
) -> float:
    """Mean over the last 25 frames of the protocol error on held-out windows, from
    the frames before them."""
    observed, future = windows[:, :-VALIDATION_FUTURE], windows[:, -VALIDATION_FUTURE:]
    skeleton = predictor.skeleton
    errors = []
    for lo in range(0, len(windows), chunk):
        obs, fut = observed[lo : lo + chunk], future[lo : lo + chunk]
        if predictor.kind == "dgcn3d":
            truth = forward_kinematics(fut, skeleton, zero_root=True)
            per_frame = protocol.mpjpe_positions(
                predictor.predict_positions(obs, fut.shape[1]), truth
            )
        else:
            per_frame = protocol.euler_error(predictor.predict(obs, fut.shape[1]), fut)
        errors.append(per_frame.mean() * len(obs))
    return float(np.sum(errors) / len(windows))


def zero_velocity_validation_error(kind: str, windows: np.ndarray) -> float:
    """The same error for repeating the last observed frame, for scale."""
    observed, future = windows[:, :-VALIDATION_FUTURE], windows[:, -VALIDATION_FUTURE:]
    repeated = baselines.zero_velocity(observed, future.shape[1])
    if kind == "dgcn3d":
        skeleton = skeleton_for_width(windows.shape[-1])
        predicted = forward_kinematics(repeated, skeleton, zero_root=True)
        truth = forward_kinematics(future, skeleton, zero_root=True)
        return float(protocol.mpjpe_positions(predicted, truth).mean())
    return float(protocol.euler_error(repeated, future).mean())


def stats_to_tensors(stats: datasets.NormalizationStats) -> dict:
    return {
        "mean": torch.as_tensor(stats.mean), "std": torch.as_tensor(stats.std),
        "used_dims": torch.as_tensor(stats.used_dims),
    }


def stats_from_tensors(saved: dict) -> datasets.NormalizationStats:
    return datasets.NormalizationStats(
        saved["mean"].numpy(), saved["std"].numpy(), saved["used_dims"].numpy()
    )


def load_checkpoint(path: str | Path) -> tuple[torch.nn.Module, dict]:
    """A checkpoint's model (eval mode) and the checkpoint dict."""
    checkpoint = torch.load(path, map_location="cpu", weights_only=True)
    if checkpoint.get("format") != CHECKPOINT_FORMAT:
        raise ValueError(f"{path}: not a {CHECKPOINT_FORMAT} checkpoint")
    model = models.build_model(checkpoint["config"])
    model.load_state_dict(checkpoint["state_dict"])
    return model.eval(), checkpoint


def predictor_from_checkpoint(path: str | Path) -> models.TorchPredictor:
    model, checkpoint = load_checkpoint(path)
    return models.TorchPredictor(
        model, checkpoint["config"], stats_from_tensors(checkpoint["stats"])
    )


class Trainer:
    """One run: model, optimiser, sampler, run folder; resumable from ``last.pt``."""

    def __init__(self, cfg: dict, data: TrainingData, out: Path):
        self.cfg, self.data, self.out = cfg, data, out
        self.train_cfg = cfg["train"]
        torch.manual_seed(self.train_cfg["seed"])
        self.model = models.build_model(cfg)
        if self.train_cfg.get("init") == "shipped":
            self.model.load_state_dict(shipped_start(cfg)[0])
        self.optimizer = torch.optim.Adam(
            self.model.parameters(),
            lr=self.train_cfg["lr"],
            weight_decay=self.train_cfg["weight_decay"],
        )
        self.predictor = models.TorchPredictor(self.model, cfg, data.stats)
        self.step = 0
        self.wall_seconds = 0.0
        self.best_validation = float("inf")
        self.best_step = -1
        # a set's error over zero-velocity's is what the sets are compared by
        self.zero_velocity = {
            name: zero_velocity_validation_error(cfg["kind"], windows)
            for name, windows in data.validation.items()
        } if len(data.validation) > 1 else {}
        # the starting weights' error on the data set's own windows (before any resume)
        self.main_start = (
            validation_error(self.predictor, next(iter(data.validation.values())))
            if self.zero_velocity else None
        )

    @property
    def curve_fields(self) -> tuple[str, ...]:
        return CURVE_FIELDS + tuple(f"validation_{name}" for name in self.zero_velocity)

    def validation_errors(self) -> tuple[float, list[float]]:
        """(the selection score, each set's error when there are several)."""
        errors = [validation_error(self.predictor, w) for w in self.data.validation.values()]
        if not self.zero_velocity:
            return errors[0], []
        ratios = [e / z for e, z in zip(errors, self.zero_velocity.values(), strict=False)]
        return float(np.mean(ratios)), errors

    # ---- checkpoints ---------------------------------------------------------
    def checkpoint(self) -> dict:
        return {
            "format": CHECKPOINT_FORMAT, "kind": self.cfg["kind"], "config": self.cfg,
            "state_dict": self.model.state_dict(), "stats": stats_to_tensors(self.data.stats),
            "skeleton": self.cfg["dataset"], "input_frames": models.input_frames(self.cfg),
            "output_frames": models.output_frames(self.cfg), "step": self.step,
            "wall_seconds": self.wall_seconds,
            "validation_metric": validation_metric(self.cfg["kind"]),
            "best_validation": self.best_validation, "best_step": self.best_step,
            "optimizer": self.optimizer.state_dict(), "torch_rng": torch.get_rng_state(),
            "sampler_rng": self.data.sampler.state(),
        }

    def save(self, name: str) -> None:
        tmp = self.out / f"{name}.tmp"
        torch.save(self.checkpoint(), tmp)
        tmp.replace(self.out / name)  # never leave a half-written checkpoint

    def resume(self) -> None:
        checkpoint = torch.load(self.out / "last.pt", map_location="cpu", weights_only=True)
        if checkpoint["config"] != self.cfg:
            raise ValueError(
                f"{self.out / 'last.pt'} was trained with another configuration; "
                "use a fresh --out folder for this one"
            )
        self.model.load_state_dict(checkpoint["state_dict"])
        self.optimizer.load_state_dict(checkpoint["optimizer"])
        torch.set_rng_state(checkpoint["torch_rng"])
        self.data.sampler.load_state(checkpoint["sampler_rng"])
        self.step = checkpoint["step"]
        self.wall_seconds = checkpoint["wall_seconds"]
        self.best_validation = checkpoint["best_validation"]
        self.best_step = checkpoint["best_step"]

    # ---- loop ----------------------------------------------------------------
    def learning_rate(self) -> float:
        every = self.train_cfg["lr_decay_every"]
        decays = self.step // every if every else 0
        return self.train_cfg["lr"] * self.train_cfg["lr_decay"] ** decays

    def train_step(self) -> float:
        self.model.train()
        for group in self.optimizer.param_groups:
            group["lr"] = self.learning_rate()
        batch = torch.as_tensor(self.data.sampler.sample(self.train_cfg["batch_size"]))
        loss = batch_loss(self.model, self.cfg, batch)
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        if self.train_cfg["grad_clip"]:
            torch.nn.utils.clip_grad_norm_(self.model.parameters(), self.train_cfg["grad_clip"])
        self.optimizer.step()
        self.step += 1
        return loss.item()

    def eligible(self, per_set: list[float]) -> bool:
        """Whether a checkpoint keeps the data set's own error within the tolerance."""
        return not per_set or per_set[0] <= (1.0 + MAIN_SET_TOLERANCE) * self.main_start

    def validate_and_save(self, train_loss: float) -> float:
        error, per_set = self.validation_errors()
        if error < self.best_validation and self.eligible(per_set):
            self.best_validation, self.best_step = error, self.step
            self.save("best.pt")
        self.save("last.pt")
        if per_set:  # a fine-tuning run keeps every validated checkpoint's weights
            (self.out / "steps").mkdir(exist_ok=True)
            snapshot = {k: v for k, v in self.checkpoint().items() if k != "optimizer"}
            torch.save(snapshot, self.out / "steps" / f"step-{self.step:06d}.pt")
        curve = self.out / "curve.csv"
        new = not curve.exists()
        with curve.open("a", newline="") as handle:
            writer = csv.writer(handle)
            if new:
                writer.writerow(self.curve_fields)
            writer.writerow(
                [self.step, f"{self.wall_seconds:.1f}", f"{train_loss:.6g}", f"{error:.6g}"]
                + [f"{e:.6g}" for e in per_set]
            )
        return error

    def run(self, max_minutes: float | None) -> None:
        total = self.train_cfg["steps"]
        deadline = time.monotonic() + 60.0 * max_minutes if max_minutes else None
        metric = validation_metric(self.cfg["kind"])
        losses: list[float] = []
        if self.step == 0:
            self.validate_and_save(float("nan"))
        bar = tqdm(
            total=total, initial=self.step, desc=self.out.name, unit="step", file=sys.stderr,
            mininterval=1.0 if sys.stderr.isatty() else 60.0,  # a log file gets a line a minute
        )
        last_error = self.best_validation
        tick = time.monotonic()
        while self.step < total:
            losses.append(self.train_step())
            now = time.monotonic()
            self.wall_seconds += now - tick
            tick = now
            bar.update(1)
            bar.set_postfix(
                loss=f"{np.mean(losses[-50:]):.4f}", val=f"{last_error:.4f}", refresh=False
            )
            out_of_time = deadline is not None and now >= deadline
            if (
                self.step % self.train_cfg["validate_every"] == 0
                or self.step == total
                or out_of_time
            ):
                last_error = self.validate_and_save(float(np.mean(losses)))
                tqdm.write(
                    f"step {self.step} wall {self.wall_seconds:.0f}s loss {np.mean(losses):.4f} "
                    f"val {metric} {last_error:.4f} "
                    f"(best {self.best_validation:.4f} @ {self.best_step})",
                    file=sys.stderr,
                )
                losses = []
                tick = time.monotonic()  # validation time is not training time
                if out_of_time and self.step < total:
                    tqdm.write(
                        f"stopped after {max_minutes} minutes; continue with --resume",
                        file=sys.stderr,
                    )
                    break
        bar.close()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m motion_core.train", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--model", choices=models.KINDS, required=True)
    parser.add_argument("--dataset", choices=models.DATASETS, required=True)
    parser.add_argument(
        "--config",
        default="cpu",
        help="preset: paper, cpu (dgcn, dgcn3d also cpu-short, cpu-residual, cpu-short-residual)",
    )
    parser.add_argument("--resume", action="store_true", help="continue from OUT/last.pt")
    parser.add_argument("--out", help="run folder (default runs/<model>-<dataset>-<config>)")
    parser.add_argument(
        "--max-minutes", type=float, help="stop (resumably) after this much wall time"
    )
    parser.add_argument(
        "--data", help="data root holding h3.6m/ and cmu_mocap/ (default ../shared/data)"
    )
    parser.add_argument(
        "--extra", help="folder of the extra training sets (default training_data/)"
    )
    parser.add_argument("--threads", type=int, default=2, help="torch CPU threads (default 2)")
    args = parser.parse_args(argv)
    try:
        cfg = models.config(args.model, args.dataset, args.config)
        data_root = datasets.resolve_data_root(args.data)
    except (KeyError, datasets.MissingDataError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    out = Path(args.out or Path("runs") / f"{args.model}-{args.dataset}-{args.config}")
    if (out / "last.pt").exists() and not args.resume:
        print(
            f"error: {out} already holds a run; pass --resume to continue it "
            "or choose another --out",
            file=sys.stderr,
        )
        return 2
    if args.resume and not (out / "last.pt").exists():
        print(f"error: nothing to resume in {out} (no last.pt)", file=sys.stderr)
        return 2
    out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(args.threads)

    try:
        data = prepare_data(cfg, data_root, Path(args.extra) if args.extra else DEFAULT_EXTRA_ROOT)
    except datasets.MissingDataError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    for take in data.missing:
        print(f"note: training file absent, not used: {take}", file=sys.stderr)
    trainer = Trainer(cfg, data, out)
    if args.resume:
        trainer.resume()
    zero_velocity = ", ".join(
        f"{name} {len(windows)} windows, zero-velocity "
        f"{zero_velocity_validation_error(args.model, windows):.4f}"
        for name, windows in data.validation.items()
    )
    print(
        f"{args.model} {args.dataset} {args.config}: "
        f"{sum(p.numel() for p in trainer.model.parameters()):,} parameters, "
        f"{len(data.sampler):,} training windows, step {trainer.step}/{cfg['train']['steps']}; "
        f"validation ({validation_metric(args.model)}): {zero_velocity}",
        file=sys.stderr,
    )
    trainer.run(args.max_minutes)
    print(
        f"best {validation_metric(args.model)} {trainer.best_validation:.4f} "
        f"at step {trainer.best_step}; {out / 'best.pt'}",
        file=sys.stderr,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
