"""CHA and DGCN: shapes, wiring, transforms, trainability and resumable training."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

torch = pytest.importorskip("torch")  # the Blender 4.2 environment has no torch

from motion_core import datasets, models, train  # noqa: E402
from motion_core.models.cha import CHA, d_loss  # noqa: E402
from motion_core.models.dgcn import DGCN, trajectory_loss  # noqa: E402
from motion_core.rotations import expmap_to_rotmat  # noqa: E402
from motion_core.runtime.dgcn import dct_basis  # noqa: E402
from motion_core.skeleton import CMU, H36M, get_skeleton  # noqa: E402

torch.set_num_threads(1)  # tiny models: one thread is as fast and immune to a busy machine

TINY_CHA = {"filters": [8, 16, 16], "feature": 32, "decoder_hidden": 32, "dropout": 0.0}
TINY_DGCN = {"width": 32, "growth": 16, "blocks": 3, "dropout": 0.0}


def smooth_sequences(count: int, frames: int, dims: int, seed: int = 0) -> np.ndarray:
    """Slow sinusoids with random phases, like joint-angle curves. -> (count, frames, dims)."""
    rng = np.random.default_rng(seed)
    t = np.arange(frames)[None, :, None]
    freq = rng.uniform(0.02, 0.08, (count, 1, dims))
    phase = rng.uniform(0, 2 * np.pi, (count, 1, dims))
    return (np.sin(2 * np.pi * freq * t + phase) + 0.3 * np.cos(np.pi * freq * t)).astype(
        np.float32
    )


def synthetic_rows(skeleton, count: int, frames: int, seed: int = 0) -> np.ndarray:
    """Data-set rows whose used columns move smoothly (radians), others zero."""
    rows = np.zeros((count, frames, skeleton.frame_width))
    rows[..., skeleton.used_dims] = 0.4 * smooth_sequences(
        count, frames, len(skeleton.used_dims), seed
    )
    return rows


def identity_stats(skeleton) -> datasets.NormalizationStats:
    width = skeleton.frame_width
    return datasets.NormalizationStats(np.zeros(width), np.ones(width), skeleton.used_dims)


def tiny_config(kind: str, dataset: str = "h36m") -> dict:
    cfg = models.config(kind, dataset, "paper")
    cfg["model"].update(TINY_CHA if kind == "cha" else TINY_DGCN)
    return cfg


def overfit(model, loss_fn, steps: int, lr: float) -> tuple[float, float]:
    optimizer = torch.optim.Adam(model.parameters(), lr=lr)
    first = None
    for _ in range(steps):
        loss = loss_fn()
        first = float(loss.detach()) if first is None else first
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    with torch.no_grad():
        return first, float(loss_fn())


# ---- CHA -----------------------------------------------------------------------
@pytest.mark.parametrize("dataset", ["h36m", "cmu"])
def test_cha_table_3_1_shapes(dataset):
    model = models.build_model(models.config("cha", dataset, "paper")).eval()
    dims = len(get_skeleton(dataset).used_dims)
    assert dims == {"h36m": 54, "cmu": 70}[dataset]
    assert len(model.long_encoder.h1) == {"h36m": 20, "cmu": 22}[dataset]
    assert [len(model.long_encoder.h2), len(model.long_encoder.h3)] == [5, 2]
    nodes = model.long_encoder.nodes(torch.zeros(2, 50, dims))
    assert {n.shape[1] for n in nodes["h1"]} == {64}
    assert {n.shape[1] for n in nodes["h2"]} == {256}
    assert {n.shape for n in nodes["h3"]} == {torch.Size([2, 320, 50])}
    with torch.no_grad():
        assert model(torch.randn(2, 50, dims), 7).shape == (2, 7, dims)
    with pytest.raises(ValueError, match="reads"):
        model(torch.zeros(2, 40, dims), 3)


def test_cha_recursive_prediction_equals_step_by_step():
    torch.manual_seed(0)
    model = models.build_model(tiny_config("cha")).eval()
    observed = torch.randn(3, 50, 54)
    with torch.no_grad():
        recursive = model(observed, 6)
        long_feature = model.long_encoder(observed)
        sequence = observed
        for k in range(6):
            frame = model.step(long_feature, sequence[:, -20:])
            torch.testing.assert_close(frame, recursive[:, k])
            sequence = torch.cat([sequence, frame[:, None]], 1)
        torch.testing.assert_close(model(observed, 3), recursive[:, :3])


def changed_nodes(before: list, after: list) -> list[int]:
    return [i for i, (a, b) in enumerate(zip(before, after, strict=True)) if not torch.equal(a, b)]


def test_cha_hierarchy_is_wired_as_the_skeleton_declares():
    skeleton = H36M
    torch.manual_seed(0)
    encoder = models.build_model(tiny_config("cha")).eval().long_encoder
    indices = skeleton.link_used_positions()
    parts = list(skeleton.part_links)
    # A left-arm dimension that no other part's link reads: the left forearm's.
    arm_links = set(skeleton.part_links["left_arm"])
    readers = {d: {i for i, idx in enumerate(indices) if d in idx} for d in range(54)}
    dim = next(d for d, links in readers.items() if links and links <= arm_links)
    assert skeleton.used_dims[dim] in skeleton.link_dims(skeleton.links[min(readers[dim])])

    x = torch.randn(1, 50, 54)
    moved = x.clone()
    moved[0, 10:20, dim] += 1.0
    with torch.no_grad():
        before, after = encoder.nodes(x), encoder.nodes(moved)
    changed_h1 = set(changed_nodes(before["h1"], after["h1"]))
    changed_h2 = {parts[i] for i in changed_nodes(before["h2"], after["h2"])}
    changed_h3 = set(changed_nodes(before["h3"], after["h3"]))
    assert changed_h1 == readers[dim] and changed_h1 <= arm_links
    assert changed_h2 == {"left_arm"}
    assert changed_h3 == {encoder.half_names.index("upper")}


def test_cha_links_read_exactly_the_skeleton_columns():
    for skeleton in (H36M, CMU):
        for link, idx in zip(skeleton.links, skeleton.link_used_positions(), strict=True):
            np.testing.assert_array_equal(skeleton.used_dims[idx], skeleton.link_dims(link))


def test_d_loss_is_eq_3_21():
    rng = np.random.default_rng(1)
    pred, target = rng.normal(size=(2, 2, 5, 4))
    eta = 0.8
    weights = eta ** np.arange(1, 6)
    expected = np.mean(np.linalg.norm(pred - target, axis=-1) @ weights / weights.sum())
    got = d_loss(torch.as_tensor(pred), torch.as_tensor(target), eta)
    assert float(got) == pytest.approx(expected)


@pytest.mark.slow
def test_cha_overfits_one_batch():
    torch.manual_seed(0)
    model = CHA("h36m", **TINY_CHA)
    batch = torch.as_tensor(smooth_sequences(8, 60, 54))
    first, last = overfit(model, lambda: d_loss(model(batch[:, :50], 10), batch[:, 50:]), 150, 3e-3)
    assert last < first / 10


# ---- DGCN ----------------------------------------------------------------------
@pytest.mark.parametrize(
    ("kind", "dataset", "nodes"),
    [("dgcn", "h36m", 48), ("dgcn", "cmu", 64), ("dgcn3d", "h36m", 66), ("dgcn3d", "cmu", 75)],
)
def test_dgcn_shapes(kind, dataset, nodes):
    cfg = models.config(kind, dataset, "paper")
    assert cfg["model"]["nodes"] == nodes
    model = models.build_model(cfg).eval()
    with torch.no_grad():
        assert model(torch.zeros(4, nodes, 15)).shape == (4, nodes, 15)
        assert model.predict(torch.zeros(4, 10, nodes)).shape == (4, 20, nodes)


def test_dct_then_inverse_dct_is_the_identity_on_the_full_basis():
    basis = dct_basis(20)
    np.testing.assert_allclose(basis @ basis.T, np.eye(20), atol=1e-12)
    x = np.random.default_rng(0).normal(size=(20, 7))
    np.testing.assert_allclose(basis.T @ (basis @ x), x, atol=1e-12)
    # The model's own path: all 20 coefficients and a zero residual give back the padded input.
    model = DGCN(7, input_frames=12, output_frames=8, dct_coefficients=20, **TINY_DGCN).eval()
    with torch.no_grad():
        model.last.weight.zero_()
        model.last.bias.zero_()
        observed = torch.as_tensor(x[:12], dtype=torch.float32)[None]
        expected = torch.cat([observed, observed[:, -1:].expand(1, 8, 7)], 1)
        torch.testing.assert_close(model.predict(observed), expected, atol=1e-5, rtol=0)


def test_dense_block_inputs_are_the_sum_of_all_earlier_widths():
    model = DGCN(48, width=40, growth=12, blocks=5)
    widths = [model.first.conv.weight.shape[1]]
    for block in model.blocks:
        assert block.in_features == sum(widths)
        widths.append(block.out_features)
    assert model.last.weight.shape[0] == sum(widths) == 40 + 5 * 12
    residual = DGCN(48, width=40, blocks=5, dense=False, activation="tanh")
    assert {(b.in_features, b.out_features, b.residual) for b in residual.blocks} == {
        (40, 40, True)
    }


@pytest.mark.parametrize("kind", ["dgcn", "dgcn3d"])
@pytest.mark.parametrize("dataset", ["h36m", "cmu"])
@pytest.mark.parametrize("base", ["cpu", "cpu-short"])
def test_residual_ablation_presets_match_the_dense_run_but_for_the_blocks(kind, dataset, base):
    dense = models.config(kind, dataset, base)
    residual = models.config(kind, dataset, base + "-residual")
    assert residual["train"] == dense["train"]
    assert dense["model"]["dense"] and not residual["model"]["dense"]
    differing = {k for k in dense["model"] if dense["model"][k] != residual["model"][k]}
    assert differing == {"dense", "activation", "width"}

    def parameters(cfg):
        counted = sum(p.numel() for p in models.build_model(cfg).parameters())
        assert models.dgcn_parameter_count(cfg["model"]) == counted
        return counted

    assert parameters(residual) == pytest.approx(parameters(dense), rel=0.02)


@pytest.mark.parametrize("kind", ["dgcn", "dgcn3d"])
def test_dgcn_overfits_one_batch(kind):
    torch.manual_seed(0)
    nodes = 48 if kind == "dgcn" else 66
    model = DGCN(nodes, **TINY_DGCN)
    batch = torch.as_tensor(smooth_sequences(16, 20, nodes))
    space = models.space(kind)
    first, last = overfit(
        model, lambda: trajectory_loss(model.predict(batch[:, :10]), batch, space), 300, 3e-3
    )
    assert last < first / 10


@pytest.mark.parametrize("skeleton", [H36M, CMU])
def test_angle_dgcn_output_is_a_valid_rotation_for_every_joint(skeleton):
    torch.manual_seed(0)
    cfg = tiny_config("dgcn", skeleton.name)
    predictor = models.TorchPredictor(models.build_model(cfg), cfg, identity_stats(skeleton))
    observed = synthetic_rows(skeleton, 3, 10)
    rows = predictor.predict(observed, 25)
    assert rows.shape == (3, 25, skeleton.frame_width) and np.all(np.isfinite(rows))
    # the model wrote every joint angle it owns, and only those
    untouched = np.setdiff1d(np.arange(skeleton.frame_width), skeleton.joint_dims)
    np.testing.assert_array_equal(
        rows[..., untouched], np.repeat(observed[:, -1:, untouched], 25, 1)
    )
    assert not np.allclose(rows[..., skeleton.joint_dims], observed[:, -1:, skeleton.joint_dims])
    expmaps = rows[..., 3:].reshape(-1, 3)
    rotations = expmap_to_rotmat(expmaps)
    np.testing.assert_allclose(rotations, Rotation.from_rotvec(expmaps).as_matrix(), atol=1e-9)
    np.testing.assert_allclose(
        rotations @ np.swapaxes(rotations, -1, -2),
        np.broadcast_to(np.eye(3), rotations.shape),
        atol=1e-9,
    )
    np.testing.assert_allclose(np.linalg.det(rotations), 1.0, atol=1e-9)


def test_dgcn_chains_windows_past_its_output_length():
    torch.manual_seed(0)
    cfg = tiny_config("dgcn")
    model = models.build_model(cfg).eval()
    predictor = models.TorchPredictor(model, cfg, identity_stats(H36M))
    observed = synthetic_rows(H36M, 2, 30)
    long = predictor.predict(observed, 25)
    np.testing.assert_allclose(long[:, :10], predictor.predict(observed, 10), atol=1e-6)
    with torch.no_grad():  # the second window starts from the last 10 predicted frames
        seed = torch.as_tensor(long[:, :10][..., H36M.joint_dims], dtype=torch.float32)
        second = model.predict(seed)[:, 10:].numpy()
    np.testing.assert_allclose(long[:, 10:20][..., H36M.joint_dims], second, atol=1e-5)


def test_3d_predictor_returns_every_joint_with_duplicates_copied():
    torch.manual_seed(0)
    cfg = tiny_config("dgcn3d")
    predictor = models.TorchPredictor(models.build_model(cfg), cfg, identity_stats(H36M))
    positions = predictor.predict_positions(synthetic_rows(H36M, 2, 10), 12)
    assert positions.shape == (2, 12, 32, 3) and np.all(np.isfinite(positions))
    for joint, source in H36M.duplicate_of.items():
        np.testing.assert_array_equal(positions[..., joint, :], positions[..., source, :])


# ---- training ------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("kind", ["cha", "dgcn"])
def test_training_resumes_exactly(kind, tmp_path):
    cfg = tiny_config(kind)
    cfg["model"]["dropout"] = 0.2  # the RNG state must be restored too
    cfg["train"].update(batch_size=4, steps=4, validate_every=2, validation_windows=3)

    def data() -> train.TrainingData:
        rows = synthetic_rows(H36M, 4, 120)
        stats = identity_stats(H36M)
        vectors = [models.rows_to_vectors(kind, r, stats) for r in rows]
        window = models.input_frames(cfg) + models.output_frames(cfg)
        sampler = datasets.WindowSampler(vectors, window, seed=0)
        return train.TrainingData(sampler, {"h36m": rows[:3, :75]}, stats, [])

    straight = train.Trainer(cfg, data(), tmp_path / "straight")
    (tmp_path / "straight").mkdir()
    straight.run(None)

    (tmp_path / "split").mkdir()
    first = train.Trainer(cfg, data(), tmp_path / "split")
    first.run(max_minutes=1e-9)  # stops after one step, resumably
    assert first.step == 1
    resumed = train.Trainer(cfg, data(), tmp_path / "split")
    resumed.resume()
    resumed.run(None)
    assert resumed.step == straight.step == 4
    for key, value in straight.model.state_dict().items():
        torch.testing.assert_close(resumed.model.state_dict()[key], value, rtol=0, atol=0)

    model, checkpoint = train.load_checkpoint(tmp_path / "split" / "last.pt")
    assert checkpoint["kind"] == kind and checkpoint["config"] == cfg and checkpoint["step"] == 4
    assert {"mean", "std", "used_dims"} <= set(checkpoint["stats"])
    curve = (tmp_path / "split" / "curve.csv").read_text().splitlines()
    assert curve[0] == ",".join(train.CURVE_FIELDS) and len(curve) == 1 + 4  # steps 0, 1, 2, 4


def test_mixed_sampler_draws_its_share_from_each_and_resumes():
    main = datasets.WindowSampler([np.zeros((40, 2))], 10, seed=0)
    extra = datasets.WindowSampler([np.ones((40, 2))], 10, seed=1)
    mixed = datasets.MixedSampler(main, extra, 0.25)
    batch = mixed.sample(8)
    assert batch.shape == (8, 10, 2)
    assert np.all(batch[:6] == 0) and np.all(batch[6:] == 1)
    state = mixed.state()
    after = mixed.sample(8)
    mixed.load_state(state)
    np.testing.assert_array_equal(mixed.sample(8), after)


@pytest.mark.parametrize("kind", ["cha", "dgcn"])
def test_fine_tuning_starts_from_the_shipped_weights(kind):
    from motion_core import runtime

    cfg = models.config(kind, "h36m", "cpu-mixed")
    assert cfg["train"]["init"] == "shipped" and cfg["train"]["extra_sets"]
    assert cfg["model"] == models.config(kind, "h36m", "cpu")["model"]
    state, stats = train.shipped_start(cfg)
    model = models.build_model(cfg)
    model.load_state_dict(state)
    history = synthetic_rows(H36M, 1, 60)
    ours = models.TorchPredictor(model.eval(), cfg, stats).predict(history, 10)
    shipped = runtime.load(train.SHIPPED_WEIGHTS / f"{kind}-h36m.npz")
    np.testing.assert_allclose(ours, shipped.predict(history, 10), atol=1e-3)


def test_an_extra_set_holds_out_whole_takes_for_validation(tmp_path, monkeypatch):
    cfg = models.config("dgcn", "h36m", "cpu-mixed")
    cfg["train"]["extra_sets"] = ["toy"]
    takes = {f"take_{i:02d}": synthetic_rows(H36M, 1, 80, seed=i)[0] for i in range(20)}
    (tmp_path / "toy").mkdir()
    np.savez(tmp_path / "toy" / "rows.npz", **takes)
    h36m = {"take": synthetic_rows(H36M, 1, 1000, seed=99)[0]}
    monkeypatch.setattr(datasets, "load_takes", lambda takes, root: (h36m, []))
    data = train.prepare_data(cfg, tmp_path, extra_root=tmp_path)
    assert set(data.validation) == {"h36m", "toy"}
    held = [takes["take_00"], takes["take_10"]]  # every tenth take, in name order
    for window in data.validation["toy"]:
        assert window.shape[0] == 10 + 25
        assert any(np.all(np.isin(window, take)) for take in held)
    assert len(data.sampler.extra.sequences) == 18


def test_fine_tuning_never_chooses_a_checkpoint_that_costs_the_data_set(tmp_path):
    cfg = tiny_config("dgcn")
    cfg["train"].update(batch_size=4, steps=2, validate_every=1, validation_windows=3)
    rows = synthetic_rows(H36M, 4, 120)
    stats = identity_stats(H36M)
    vectors = [models.rows_to_vectors("dgcn", r, stats) for r in rows]
    sampler = datasets.WindowSampler(vectors, 20, seed=0)
    validation = {"h36m": rows[:3, :75], "extra": rows[3:, :35]}
    trainer = train.Trainer(cfg, train.TrainingData(sampler, validation, stats, []), tmp_path)
    assert trainer.main_start == pytest.approx(train.validation_error(
        trainer.predictor, validation["h36m"]))
    trainer.main_start *= 1e-3  # every checkpoint now costs the data set far more than 3 %
    trainer.run(None)
    assert trainer.best_step == -1 and not (tmp_path / "best.pt").exists()
    assert sorted(p.name for p in (tmp_path / "steps").iterdir()) == [
        "step-000000.pt", "step-000001.pt", "step-000002.pt"]
    header = (tmp_path / "curve.csv").read_text().splitlines()[0]
    assert header.endswith("validation_h36m,validation_extra")
