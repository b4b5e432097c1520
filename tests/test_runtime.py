"""The numpy runtime against the torch models, the weights format, and isolation from torch."""

import functools
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from motion_core import runtime
from motion_core.runtime.weights import load_weights

torch = pytest.importorskip("torch")

from motion_core.export import export_model, torch_model_from_weights  # noqa: E402
from motion_core.models import TorchPredictor, build_model, config  # noqa: E402
from motion_core.protocol import standard_windows  # noqa: E402

SMALL = {
    "cha": {"filters": [8, 16, 24], "feature": 32, "decoder_hidden": 32},
    "dgcn": {"blocks": 3, "width": 32, "growth": 16},
    "dgcn3d": {"blocks": 2, "width": 32, "growth": 16},
}


@functools.cache
def cached_stats(dataset, data_root):
    from motion_core.datasets import training_stats

    return training_stats(dataset, data_root)[0]


def random_weights(tmp_path, kind, dataset, data_root, preset="cpu", **overrides):
    """A randomly initialised model with the data set's real statistics, exported."""
    cfg = config(kind, dataset, preset)
    cfg["model"].update(SMALL[kind] | overrides)
    torch.manual_seed(0)
    model = build_model(cfg)
    for module in model.modules():  # non-trivial BatchNorm statistics, so folding is tested
        if isinstance(module, torch.nn.BatchNorm1d):
            module.running_mean.uniform_(-0.5, 0.5)
            module.running_var.uniform_(0.5, 2.0)
            module.weight.data.uniform_(0.5, 1.5)
            module.bias.data.uniform_(-0.2, 0.2)
    stats = cached_stats(dataset, data_root)
    path = export_model(
        cfg, model.state_dict(), stats, tmp_path / f"{kind}-{dataset}.npz", f"{kind}-{dataset}"
    )
    return path, cfg, model.eval(), stats


@pytest.mark.slow
@pytest.mark.parametrize(
    ("kind", "dataset"), [("cha", "h36m"), ("cha", "cmu"), ("dgcn", "h36m"), ("dgcn", "cmu")]
)
def test_runtime_matches_torch_on_real_windows(tmp_path, data_root, kind, dataset):
    path, cfg, model, stats = random_weights(tmp_path, kind, dataset, data_root)
    action = "walking"
    observed = standard_windows(dataset, action, data_root).observed
    reference = TorchPredictor(model, cfg, stats)
    predictor = runtime.load(path)
    got, want = predictor.predict(observed, 25), reference.predict(observed, 25)
    assert got.shape == want.shape == (8, 25, observed.shape[-1])
    # Compare in the model's own space (normalised for CHA, radians for DGCN).
    scale = stats.std if kind == "cha" else np.ones_like(stats.std)
    assert np.abs((got - want) / scale).max() < 1e-5


def test_3d_runtime_matches_torch(tmp_path, data_root):
    path, cfg, model, stats = random_weights(tmp_path, "dgcn3d", "h36m", data_root)
    observed = standard_windows("h36m", "eating", data_root).observed
    got = runtime.load(path).predict(observed, 25)
    want = TorchPredictor(model, cfg, stats).predict_positions(observed, 25)
    assert got.shape == want.shape == (8, 25, 32, 3)
    assert np.abs(got - want).max() < 1e-5 * max(1.0, np.abs(want).max())


def test_weights_round_trip_to_torch(tmp_path, data_root):
    path, cfg, model, _ = random_weights(tmp_path, "dgcn", "cmu", data_root)
    rebuilt = torch_model_from_weights(load_weights(path))
    for key, value in model.state_dict().items():
        assert torch.equal(rebuilt.state_dict()[key], value), key


def test_long_horizons_chain_windows(tmp_path, data_root):
    path, *_ = random_weights(tmp_path, "dgcn", "h36m", data_root)
    predictor = runtime.load(path)
    observed = standard_windows("h36m", "walking", data_root).observed[:2]
    long = predictor.predict(observed, 60)
    assert long.shape == (2, 60, 99) and np.all(np.isfinite(long))
    np.testing.assert_allclose(long[:, :25], predictor.predict(observed, 25), atol=1e-6)
    # Pass by pass (as the add-on does, to report progress and stop on Esc): the same frames.
    chunks = list(predictor.passes(observed[0], 60))
    assert [len(c) for c in chunks] == [25, 50, 60]
    np.testing.assert_allclose(chunks[-1], long[0], atol=1e-6)
    np.testing.assert_array_equal(chunks[0], chunks[-1][:25])  # what was yielded stays


def test_runtime_needs_only_numpy(tmp_path, data_root):
    path, *_ = random_weights(tmp_path, "cha", "h36m", data_root)
    script = textwrap.dedent(f"""
        import builtins, sys
        real_import = builtins.__import__
        def guarded(name, *args, **kwargs):
            if name.split(".")[0] in ("torch", "scipy"):
                raise ImportError("torch is not available in Blender's Python")
            return real_import(name, *args, **kwargs)
        builtins.__import__ = guarded
        import numpy as np
        from motion_core import runtime
        predictor = runtime.load({str(path)!r})
        out = predictor.predict(np.zeros((50, 99)), 25)
        assert out.shape == (25, 99), out.shape
        assert "torch" not in sys.modules
        print("isolated ok")
    """)
    result = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 0, result.stderr
    assert "isolated ok" in result.stdout


def test_wrong_skeleton_input_is_refused(tmp_path, data_root):
    path, *_ = random_weights(tmp_path, "dgcn", "h36m", data_root)
    with pytest.raises(ValueError, match="h36m skeleton"):
        runtime.load(path).predict(np.zeros((10, 117)), 5)


def test_unknown_names_list_what_is_available():
    with pytest.raises(KeyError, match="zero-velocity"):
        runtime.load("no-such-model")


SHIPPED = [
    name for name in runtime.available() if name not in ("zero-velocity", "constant-velocity")
]


@pytest.mark.parametrize(
    "name", SHIPPED or [pytest.param(None, marks=pytest.mark.skip(reason="no shipped weights yet"))]
)
def test_every_shipped_model_matches_its_torch_model(data_root, name):
    from motion_core.export import config_from_weights

    weights = load_weights(runtime.SHIPPED_WEIGHTS / f"{name}.npz")
    cfg = config_from_weights(weights)
    from motion_core.datasets import NormalizationStats

    stats = NormalizationStats(weights.mean, weights.std, weights.used_dims)
    reference = TorchPredictor(torch_model_from_weights(weights), cfg, stats)
    observed = standard_windows(weights.skeleton, "walking", data_root).observed
    predictor = runtime.from_weights(weights)
    if weights.space == "3d":
        got, want = predictor.predict(observed, 25), reference.predict_positions(observed, 25)
        assert np.abs(got - want).max() < 1e-5 * max(1.0, np.abs(want).max())
        return
    got, want = predictor.predict(observed, 25), reference.predict(observed, 25)
    scale = stats.std if weights.model == "cha" else np.ones_like(stats.std)
    assert np.abs((got - want) / scale).max() < 1e-5


def test_half_precision_files_run_the_same_rounded_weights(tmp_path, data_root):
    from motion_core.export import export_model

    path, cfg, model, stats = random_weights(tmp_path, "cha", "h36m", data_root)
    half = export_model(
        cfg, model.state_dict(), stats, tmp_path / "half.npz", "half", param_dtype=np.float16
    )
    assert half.stat().st_size < 0.6 * path.stat().st_size
    weights = load_weights(half)
    assert all(v.dtype == np.float32 for v in weights.params.values())
    observed = standard_windows("h36m", "walking", data_root).observed[:2]
    reference = TorchPredictor(torch_model_from_weights(weights), cfg, stats)
    got, want = runtime.from_weights(weights).predict(observed, 25), reference.predict(observed, 25)
    assert np.abs((got - want) / stats.std).max() < 1e-5


def test_model_card_sets_the_residual_run_beside_the_dense_one(tmp_path, data_root):
    from motion_core import model_card, protocol

    paths, parameters = {}, {}
    for preset in ("cpu-short", "cpu-short-residual"):
        path, cfg, model, stats = random_weights(tmp_path, "dgcn", "cmu", data_root, preset)
        parameters[preset] = sum(p.numel() for p in model.parameters())
        paths[preset] = export_model(
            cfg, model.state_dict(), stats, path.with_name(f"{preset}.npz"), preset,
            extra={"steps": 10, "wall_seconds": 60.0, "best_validation": 0.5},
        )  # fmt: skip
    curves = {}
    for preset, seconds in (("cpu-short", 600.0), ("cpu-short-residual", 660.0)):
        curves[preset] = tmp_path / f"{preset}.csv"
        curves[preset].write_text(
            f"step,wall_seconds,train_loss,validation_error\n0,0.0,nan,1.0\n20,{seconds},0.9,0.6\n"
        )
    text = model_card.card(
        paths["cpu-short"], curves["cpu-short"], data_root,
        ablation=paths["cpu-short-residual"], ablation_curve=curves["cpu-short-residual"],
    )  # fmt: skip
    section = text[text.index("## Ablation") :]
    assert "- dense: 20 steps in 10 min;" in section
    assert "- residual: 20 steps in 11 min;" in section
    for preset, label in (("cpu-short", "dense"), ("cpu-short-residual", "residual")):
        row = next(line for line in section.splitlines() if line.startswith(f"| {label}:"))
        assert f"{parameters[preset]:,} parameters" in row
        predictor = runtime.from_weights(load_weights(paths[preset]))
        result = protocol.evaluate(predictor.predict, "cmu", "euler", data_root)
        averages = [np.mean([v[h] for v in result["actions"].values()]) for h in ("80", "1000")]
        cells = row.split("|")
        assert [float(cells[2]), float(cells[-2])] == pytest.approx(averages, abs=0.005)


@pytest.mark.parametrize("name", [n for n in SHIPPED if n.startswith("cha-")])
def test_cha_short_encoder_slides_as_it_encodes(name):
    """The incremental slide (only frames near the window's edges recomputed) gives what
    encoding the slid window afresh gives, over many steps and a batch."""
    from motion_core.runtime.cha import CHARuntime

    weights = load_weights(runtime.SHIPPED_WEIGHTS / f"{name}.npz")
    encoder = CHARuntime(weights.config, weights.params).short
    frames = np.random.default_rng(0).normal(size=(3, encoder.frames + 12, len(weights.used_dims)))
    frames = frames.astype(np.float32)
    feature, state = encoder.start(frames[:, : encoder.frames])
    for step in range(1, 13):
        feature, state = encoder.slide(state, frames[:, encoder.frames + step - 1])
        fresh, fresh_state = encoder.start(frames[:, step : step + encoder.frames])
        np.testing.assert_allclose(feature, fresh, rtol=0, atol=2e-5)
        for slid, encoded in zip(state, fresh_state, strict=True):
            np.testing.assert_allclose(slid, encoded, rtol=0, atol=2e-5)


def test_a_loaded_file_is_read_again_only_when_it_changes(tmp_path):
    import os
    import shutil

    from motion_core.runtime.weights import WeightsError

    path = tmp_path / "dgcn-h36m.npz"
    shutil.copy(runtime.SHIPPED_WEIGHTS / "dgcn-h36m.npz", path)
    first = runtime.load(path)
    assert runtime.load(path) is first
    assert runtime.load(tmp_path / "." / "dgcn-h36m.npz") is first  # the same file
    with pytest.raises(ValueError, match="read-only"):
        first.stats[0][0] = 1.0  # shared between callers, so not to be changed
    stat = path.stat()
    os.utime(path, ns=(stat.st_atime_ns, stat.st_mtime_ns + 1_000_000_000))
    second = runtime.load(path)
    assert second is not first
    np.testing.assert_array_equal(second.predict(np.zeros((10, 99)), 5),
                                  first.predict(np.zeros((10, 99)), 5))
    path.write_bytes(b"not a weights file")
    with pytest.raises(WeightsError):
        runtime.load(path)
