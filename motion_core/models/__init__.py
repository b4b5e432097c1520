"""The torch models and the one registry of their named configurations.

``config(kind, dataset, preset)`` returns a plain dict (numbers, strings,
booleans, lists, None), ready for a checkpoint or a weights file::

    {"kind": "cha" | "dgcn" | "dgcn3d", "dataset": "h36m" | "cmu", "preset": ...,
     "model": {...constructor keyword arguments...},
     "train": {...optimisation settings, read by motion_core.train...}}

``build_model(config)`` builds the model; :class:`TorchPredictor` turns a model
and its normalisation statistics into a predictor of data-set rows (used for
validation and as the reference the numpy runtime is checked against).

Presets:

* ``paper``: the thesis's settings. CHA (sec. 3.7): batch 16, Adam 5e-5, 50 ->
  25 frames, eta 0.9; the thesis gives no step count or weight-decay value, so
  200k steps (20 passes over H3.6M's 160k training windows at batch 16) and
  1e-5 are ours. DGCN (sec. 4.7 and LearnTrajDep): 12 blocks, width 256, 15 DCT
  coefficients for 10 -> 10, dropout 0.5, Adam 5e-4 x0.96 every 2 epochs,
  batch 16, 50 epochs, gradient-norm clip 1. An epoch is every training window
  once: about 160k windows for H3.6M (10k steps) and 14.6k for CMU (913 steps).
* ``cpu``: sized to train in about 90 minutes on two CPU cores (steps measured
  on this project's machine; see each preset's comment).
* ``cpu-short`` (dgcn, dgcn3d): the paper's short-term model (10 -> 10), sized
  to train in about 40 minutes on one core.
* ``cpu-residual``, ``cpu-short-residual`` (dgcn, dgcn3d): the same run with
  LearnTrajDep's residual GCN at about the same parameter count and the same
  number of steps, for the ablation.
* ``cpu-mixed`` (cha, dgcn, dgcn3d): the ``cpu`` model fine-tuned from the shipped
  ``cpu`` weights on H3.6M and the extra public mocap of ``benchmarks/training_set.py``
  (``extra_sets``), a share of every batch from it (DGCN half, CHA a quarter); one
  core each, beside the other.
"""

from __future__ import annotations

import copy

import numpy as np

from motion_core.kinematics import forward_kinematics
from motion_core.protocol import copy_duplicate_joints
from motion_core.skeleton import get_skeleton, skeleton_for_width

KINDS = ("cha", "dgcn", "dgcn3d")
DATASETS = ("h36m", "cmu")
STEPS_PER_EPOCH = {"h36m": 10_000, "cmu": 913}  # training windows / batch 16 (module docstring)


def _nodes(kind: str, dataset: str) -> int:
    skeleton = get_skeleton(dataset)
    return len(skeleton.joint_dims) if kind == "dgcn" else 3 * len(skeleton.joints_3d)


def _cha(dataset: str, preset: str) -> dict:
    model = {
        "skeleton": dataset, "observed_frames": 50, "short_window": 20, "filters": [64, 256, 320],
        "kernel": 5, "feature": 256, "decoder_hidden": 256, "dropout": 0.2,
    }
    train = {
        "batch_size": 16, "lr": 5e-5, "weight_decay": 1e-5, "lr_decay": 1.0, "lr_decay_every": 0,
        "grad_clip": None, "steps": 200_000, "output_frames": 25, "eta": 0.9,
        "validate_every": 2_000, "validation_windows": 256, "seed": 0,
    }
    if preset in ("cpu", "cpu-mixed"):
        # Measured on this machine's 2 cores (shared): Table 3.1 at batch 16
        # and 25 recursive frames runs 0.46 steps/s (7 k samples a minute is
        # under a tenth of an epoch in 90 minutes). Halved filters, a 10-frame
        # training horizon (eta^k leaves frames 11-25 a quarter of the D-loss
        # weight) and a 10x learning rate run 1.3 steps/s at batch 32:
        # 6.5 k steps, about 85 minutes plus validation.
        model.update(filters=[32, 128, 160])
        train.update(
            batch_size=32, lr=5e-4, lr_decay=0.5, lr_decay_every=2_200, steps=6_500,
            output_frames=10, validate_every=500, validation_windows=128,
        )
    if preset == "cpu-mixed":
        # From the shipped weights at a tenth of their peak rate, halved twice, a quarter
        # of each batch from the extra set: at 0.4x the rate and half the batch, the H3.6M
        # validation error rose 8 % in 500 steps and 15 % in 1,000 (the extra set's fell
        # 39 %). One core runs ~0.8 steps/s beside a DGCN: 3.6 k steps, about 75 minutes.
        train.update(lr=5e-5, lr_decay_every=1_200, steps=3_600,
                     **{**_MIXED, "extra_fraction": 0.25})
    return {"model": model, "train": train}


def dgcn_parameter_count(model: dict) -> int:
    """Trainable parameters of a DGCN configuration, counted from its layout
    (a test checks it against torch): each graph convolution has in x out
    weights, a nodes x nodes adjacency and out biases; each BatchNorm 2 x nodes x out."""
    nodes, coefficients, width = model["nodes"], model["dct_coefficients"], model["width"]
    step = model["growth"] if model["dense"] else width

    def layer(inputs: int, outputs: int, norm: bool = True) -> int:
        return inputs * outputs + nodes * nodes + outputs + (2 * nodes * outputs if norm else 0)

    total, features = layer(coefficients, width), width
    for _ in range(model["blocks"]):
        total += layer(features, step) + layer(step, step)
        features = features + step if model["dense"] else step
    return total + layer(features, coefficients, norm=False)


def _matching_residual_width(dense_model: dict) -> int:
    """The residual GCN width whose parameter count is nearest the dense model's."""
    target = dgcn_parameter_count(dense_model)

    def gap(width: int) -> int:
        return abs(dgcn_parameter_count({**dense_model, "dense": False, "width": width}) - target)

    return min(range(1, 1025), key=gap)


def _dgcn(kind: str, dataset: str, preset: str) -> dict:
    model = {
        "nodes": _nodes(kind, dataset), "input_frames": 10, "output_frames": 10,
        "dct_coefficients": 15, "width": 256, "growth": 100, "blocks": 12, "dense": True,
        "activation": "leaky_relu", "dropout": 0.5,
    }
    train = {
        "batch_size": 16, "lr": 5e-4, "weight_decay": 0.0, "lr_decay": 0.96,
        "lr_decay_every": 2 * STEPS_PER_EPOCH[dataset], "grad_clip": 1.0,
        "steps": 50 * STEPS_PER_EPOCH[dataset], "validate_every": STEPS_PER_EPOCH[dataset],
        "validation_windows": 256, "seed": 0,
    }
    if preset.startswith("cpu"):
        # Batch 32 and a 10x learning rate. ``cpu-short``: the paper's short-term
        # network (10 -> 10, 15 DCT coefficients), the one behind the thesis's
        # 80-400 ms tables; measured on one core beside another training, angles
        # 2.5 steps/s and 3D 2.4, so 8 k / 5.5 k steps take 54 / 38 minutes; the
        # learning rate falls tenfold (x0.8, ten times). ``cpu``: one pass predicts
        # the protocol's whole second (10 -> 25 with 35 DCT coefficients, as
        # LearnTrajDep's long-term model); on 2 cores angles run 5.2 steps/s, 27 k
        # steps in about 87 minutes (5.5 H3.6M epochs; the paper's 50 epochs would
        # take ~14 h), 3D (66 / 75 nodes) 2.7 steps/s, 14.5 k steps.
        short = preset.startswith("cpu-short")
        if not short:
            model.update(output_frames=25, dct_coefficients=35)
        steps = {(True, "dgcn"): 8_000, (True, "dgcn3d"): 5_500,
                 (False, "dgcn"): 27_000, (False, "dgcn3d"): 14_500}[short, kind]
        decay, times = (0.8, 10) if short else (0.9, 11)
        train.update(
            batch_size=32, lr=1e-3, lr_decay=decay, lr_decay_every=steps // times, steps=steps,
            validate_every=500 if short else 1_000, validation_windows=256,
        )
    if preset == "cpu-mixed":
        # From the shipped weights at a third of their peak rate, falling x0.8 six
        # times; one core runs ~2.7 steps/s beside a CHA: 12 k steps, about 75 minutes.
        train.update(lr=3e-4, lr_decay=0.8, lr_decay_every=2_000, steps=12_000,
                     validate_every=1_000, **_MIXED)
    if preset.endswith("-residual"):
        # the residual GCN's width is set to match the dense one's parameter count
        model.update(dense=False, activation="tanh", width=_matching_residual_width(model))
    return {"model": model, "train": train}


PRESETS = {
    "cha": ("paper", "cpu", "cpu-mixed"),
    "dgcn": ("paper", "cpu", "cpu-residual", "cpu-short", "cpu-short-residual", "cpu-mixed"),
}
# Fine-tuning on more than H3.6M: the extra sets (folders of benchmarks/training_set.py),
# the share of each batch drawn from them, and the weights it starts from.
_MIXED = {"extra_sets": ["bandai"], "extra_fraction": 0.5, "init": "shipped"}
PRESETS["dgcn3d"] = PRESETS["dgcn"]


def config(kind: str, dataset: str, preset: str) -> dict:
    """The named configuration as a fresh plain dict."""
    if kind not in KINDS:
        raise KeyError(f"unknown model kind {kind!r}; choose one of {KINDS}")
    if dataset not in DATASETS:
        raise KeyError(f"unknown dataset {dataset!r}; choose one of {DATASETS}")
    if preset not in PRESETS[kind]:
        raise KeyError(f"{kind} has no preset {preset!r}; choose one of {PRESETS[kind]}")
    body = _cha(dataset, preset) if kind == "cha" else _dgcn(kind, dataset, preset)
    return copy.deepcopy({"kind": kind, "dataset": dataset, "preset": preset, **body})


def space(kind: str) -> str:
    """What the model's vectors are: normalised poses, joint angles or 3D positions."""
    return {"cha": "pose", "dgcn": "angle", "dgcn3d": "3d"}[kind]


def build_model(cfg: dict):
    """A fresh model for a configuration dict (as :func:`config` returns)."""
    from motion_core.models.cha import CHA
    from motion_core.models.dgcn import DGCN

    return CHA(**cfg["model"]) if cfg["kind"] == "cha" else DGCN(**cfg["model"])


def input_frames(cfg: dict) -> int:
    """Observed 25 Hz frames the model reads."""
    model = cfg["model"]
    return model["observed_frames"] if cfg["kind"] == "cha" else model["input_frames"]


def output_frames(cfg: dict) -> int:
    """Frames one pass predicts (CHA: the training horizon; it predicts recursively)."""
    return cfg["train"]["output_frames"] if cfg["kind"] == "cha" else cfg["model"]["output_frames"]


def rows_to_vectors(kind: str, rows: np.ndarray, stats) -> np.ndarray:
    """Data-set rows -> the vectors a model of ``kind`` reads and predicts.
    (..., W) -> (..., D): CHA normalised used dimensions, DGCN the raw
    ``joint_dims`` columns, DGCN 3D the ``joints_3d`` positions (mm, root zeroed)."""
    skeleton = skeleton_for_width(rows.shape[-1])
    if kind == "cha":
        return stats.normalize(rows)
    if kind == "dgcn":
        return rows[..., skeleton.joint_dims]
    positions = forward_kinematics(rows, skeleton, zero_root=True)[..., skeleton.joints_3d, :]
    return positions.reshape(rows.shape[:-1] + (-1,))


class TorchPredictor:
    """Data-set rows in, data-set rows (or 3D positions) out, for a torch model.

    ``predict(observed (N, T >= input_frames, W), horizon) -> (N, horizon, W)``
    for the angle models (CHA, DGCN): columns a model does not predict repeat
    the last observed frame. ``predict_positions`` gives (N, horizon, J, 3) mm
    with the root zeroed, for every kind (the 3D model's only output).
    DGCN chains windows past its ``output_frames``: the last ``input_frames``
    frames, observed or predicted, seed the next pass.
    """

    def __init__(self, model, cfg: dict, stats):
        self.model = model
        self.cfg = cfg
        self.kind = cfg["kind"]
        self.skeleton = get_skeleton(cfg["dataset"])
        self.stats = stats
        self.input_frames = input_frames(cfg)

    def _torch(self, array: np.ndarray):
        import torch

        return torch.as_tensor(np.ascontiguousarray(array), dtype=torch.float32)

    def _predict_vectors(self, vectors: np.ndarray, horizon: int) -> np.ndarray:
        """Model-space sequences (N, T_in, D) -> (N, horizon, D)."""
        import torch

        was_training = self.model.training
        self.model.eval()
        try:
            with torch.no_grad():
                if self.kind == "cha":
                    return self.model(self._torch(vectors), horizon).numpy()
                sequence = self._torch(vectors)
                while sequence.shape[1] < self.input_frames + horizon:
                    trajectory = self.model.predict(sequence[:, -self.input_frames :])
                    sequence = torch.cat([sequence, trajectory[:, self.input_frames :]], 1)
                return sequence[:, self.input_frames : self.input_frames + horizon].numpy()
        finally:
            self.model.train(was_training)

    def _check(self, observed: np.ndarray) -> np.ndarray:
        observed = np.asarray(observed, dtype=np.float64)
        if observed.ndim != 3 or observed.shape[-1] != self.skeleton.frame_width:
            raise ValueError(
                f"{self.kind}-{self.skeleton.name} reads (N, T, {self.skeleton.frame_width}) rows, "
                f"got {observed.shape}"
            )
        if observed.shape[1] < self.input_frames:
            raise ValueError(f"needs {self.input_frames} observed frames, got {observed.shape[1]}")
        return observed[:, -self.input_frames :]

    def predict(self, observed: np.ndarray, horizon: int) -> np.ndarray:
        if self.kind == "dgcn3d":
            raise ValueError("dgcn3d predicts joint positions; use predict_positions")
        observed = self._check(observed)
        future = self._predict_vectors(rows_to_vectors(self.kind, observed, self.stats), horizon)
        last = observed[:, -1:]
        if self.kind == "cha":
            return self.stats.denormalize(future.astype(np.float64), last)
        rows = np.repeat(last, horizon, axis=1)
        rows[..., self.skeleton.joint_dims] = future
        return rows

    def predict_positions(self, observed: np.ndarray, horizon: int) -> np.ndarray:
        if self.kind != "dgcn3d":
            return forward_kinematics(
                self.predict(observed, horizon), self.skeleton, zero_root=True
            )
        observed = self._check(observed)
        future = self._predict_vectors(rows_to_vectors(self.kind, observed, self.stats), horizon)
        # Joints the model does not predict are fixed once the root is zeroed
        # (static) or copies of another joint (duplicates).
        still = forward_kinematics(observed[:, -1:], self.skeleton, zero_root=True)
        out = np.repeat(still, horizon, axis=1)
        out[:, :, self.skeleton.joints_3d] = future.reshape(future.shape[:2] + (-1, 3))
        return copy_duplicate_joints(out, self.skeleton)
