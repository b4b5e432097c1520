"""The model card's long-continuation section against the benchmark's JSON it is made from."""

import copy
import json
from pathlib import Path

import pytest

from motion_core import model_card
from motion_core.runtime.weights import load_weights

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results" / "long_horizon"
ANGLE_MODELS = ("dgcn-h36m", "cha-h36m", "dgcn-cmu", "cha-cmu")


def shipped(name):
    return load_weights(ROOT / "motion_core" / "weights" / f"{name}.npz")


def benchmark_results(dataset):
    return json.loads((RESULTS / f"long_horizon_{dataset}.json").read_text())


def table_row(lines, label):
    """The cells after the label of the section's table row ``label``."""
    row = next(line for line in lines if line.startswith(f"| {label} |"))
    return [cell.strip() for cell in row.split("|")[2:-1]]


@pytest.mark.parametrize("name", ANGLE_MODELS)
def test_long_horizon_section_shows_the_benchmarks_numbers(name):
    weights = shipped(name)
    results = benchmark_results(weights.skeleton)
    lines = model_card.long_horizon_section(weights, results, Path("results.json"))
    rows = {
        "this model": name,
        "the add-on's default": f"{name}: the add-on's default",
        "zero-velocity": "zero-velocity",
        "the best of the take's 4 matches, chosen with the truth":
            f"{name} → the best of the take's 4 matches, chosen with the truth (a bound)",
    }
    for label, predictor in rows.items():
        scores = results["predictors"][predictor]
        cells = table_row(lines, label)
        windows = len(results["windows_s"])
        assert len(cells) == 2 * windows + 2
        assert [float(c) for c in cells[:windows]] == pytest.approx(scores["mpjpe"], abs=0.05)
        speeds = [None if c == "–" else float(c) for c in cells[windows : 2 * windows]]
        for shown, measured in zip(speeds, scores["speed_ratio"], strict=True):
            assert shown == (None if measured is None else pytest.approx(measured, abs=0.005))
        assert float(cells[-2]) == pytest.approx(scores["speed_ratio_horizon_observed"], abs=0.005)
        sliding, truth = cells[-1].rstrip(")").split(" (")
        assert [float(sliding), float(truth)] == pytest.approx(scores["sliding"], abs=0.5)
    criteria = lines[-2]
    zero = results["predictors"]["zero-velocity"]
    assert f"({0.85 * zero['mpjpe'][2]:.1f} mm)" in criteria
    assert f"({1.5 * results['predictors'][name]['sliding'][1]:.0f} mm/s;" in criteria
    bound = results["predictors"][rows["the best of the take's 4 matches, chosen with the truth"]]
    assert f"chosen with the truth, is {bound['mpjpe'][2]:.1f} mm" in criteria


def test_the_criteria_verdicts_follow_the_numbers():
    weights = shipped("dgcn-h36m")
    results = benchmark_results("h36m")
    meets = copy.deepcopy(results)
    scores = meets["predictors"]["dgcn-h36m"]
    scores["mpjpe"][2] = 0.84 * meets["predictors"]["zero-velocity"]["mpjpe"][2]
    scores["speed_ratio"][2] = 0.71
    scores["sliding"][0] = 1.4 * scores["sliding"][1]
    text = model_card.long_horizon_section(weights, meets, Path("r.json"))[-2]
    assert "This model meets 3 of 3 (MPJPE" in text
    misses = copy.deepcopy(meets)
    scores = misses["predictors"]["dgcn-h36m"]
    scores["mpjpe"][2] = 0.86 * misses["predictors"]["zero-velocity"]["mpjpe"][2]
    scores["speed_ratio"][2] = None  # no truth that far: the speed cannot count as met
    scores["sliding"][0] = 1.6 * scores["sliding"][1]
    text = model_card.long_horizon_section(weights, misses, Path("r.json"))[-2]
    assert "This model meets 0 of 3 (MPJPE" in text
    assert "speed –: no" in text
    bound = "dgcn-h36m → the best of the take's 4 matches, chosen with the truth (a bound)"
    zero = results["predictors"]["zero-velocity"]["mpjpe"][2]
    for fraction, verdict in ((0.84, "meets"), (0.86, "misses")):
        misses["predictors"][bound]["mpjpe"][2] = fraction * zero
        text = model_card.long_horizon_section(weights, misses, Path("r.json"))[-2]
        assert f"({fraction:.2f} x zero-velocity's): the best choice" in text
        assert f"among them {verdict} the MPJPE criterion" in text
    del misses["predictors"][bound]  # results from before the bound: no sentence
    assert "chosen with the truth" not in model_card.long_horizon_section(
        weights, misses, Path("r.json"))[-2]


def test_long_horizon_results_of_another_data_set_or_model_are_refused():
    with pytest.raises(ValueError, match="long_horizon_h36m.json"):
        model_card.long_horizon_section(shipped("dgcn-h36m"), benchmark_results("cmu"), Path("x"))
    results = benchmark_results("h36m")
    del results["predictors"]["cha-h36m: the add-on's default"]
    with pytest.raises(ValueError, match="--models cha-h36m"):
        model_card.long_horizon_section(shipped("cha-h36m"), results, Path("x"))
    results = benchmark_results("h36m")
    results["windows_s"] = [[0.0, 1.0], [1.0, 3.0], [3.0, 4.0], [4.0, 10.0]]
    with pytest.raises(ValueError, match="2-4"):
        model_card.long_horizon_section(shipped("dgcn-h36m"), results, Path("x"))


def test_the_command_line_ends_the_card_with_the_section(tmp_path, data_root):
    out = tmp_path / "card.md"
    results = RESULTS / "long_horizon_cmu.json"
    weights = ROOT / "motion_core" / "weights" / "cha-cmu.npz"
    arguments = ["--out", out, "--long-horizon", results, "--data", data_root]
    model_card.main([str(a) for a in [weights, *arguments]])
    text = out.read_text()
    section = model_card.long_horizon_section(
        shipped("cha-cmu"), json.loads(results.read_text()), results
    )
    assert text.index("## Results on the standard protocol") < text.index("## Long continuations")
    assert text.endswith("\n".join(section) + "\n")


def test_only_the_long_horizon_section_is_rewritten_in_an_existing_card(tmp_path):
    shipped_card = (ROOT / "motion_core" / "weights" / "dgcn-h36m.md").read_text()
    before, after = "# a card\n\n## Results\n\nmeasured once\n", "## Licence notes\n\nkept\n"
    out = tmp_path / "card.md"
    out.write_text(before + "\n## Long continuations\n\nan old table\n\n" + after)
    results = RESULTS / "long_horizon_h36m.json"
    weights = ROOT / "motion_core" / "weights" / "dgcn-h36m.npz"
    model_card.main([str(weights), "--out", str(out), "--long-horizon", str(results),
                     "--only-sections"])
    section = model_card.long_horizon_section(
        shipped("dgcn-h36m"), json.loads(results.read_text()), results
    )
    assert out.read_text() == before + "\n" + "\n".join(section) + "\n" + after
    assert "## Long continuations" in shipped_card  # the shipped cards have the section
    bare = tmp_path / "bare.md"
    bare.write_text(before)
    model_card.main([str(weights), "--out", str(bare), "--long-horizon", str(results),
                     "--only-sections"])
    assert bare.read_text() == before + "\n" + "\n".join(section).rstrip("\n") + "\n"


def corpus_run(ratios):
    """A real_takes.py result with these (400 ms, 1 s) ratios, one failed take after them."""
    takes = [{"id": f"take{i}", "status": "ok", "ratio_400ms": a, "ratio_1s": b}
             for i, (a, b) in enumerate(ratios)]
    takes.append({"id": "broken", "status": "failed", "error": "no mapping"})
    return {"model": "dgcn", "cuts": 4, "horizon_seconds": 1.0, "takes": takes}


def test_the_real_take_section_counts_from_the_takes(tmp_path):
    after, before = tmp_path / "after.json", tmp_path / "before.json"
    after.write_text(json.dumps(corpus_run([(0.5, 0.6), (0.9, 1.2), (0.7, 0.9)])))
    before.write_text(json.dumps(corpus_run([(0.8, 0.9), (1.1, 1.3), (0.9, 1.0)])))
    lines = model_card.real_takes_section(after, before)
    assert table_row(lines, "take1") == ["0.90 / 1.20", "1.10 / 1.30"]
    assert not any(line.startswith("| broken |") for line in lines)
    assert table_row(lines, "**beats holding (1 s), worst, mean 400 ms / 1 s**") == [
        "2/3, 1.20, 0.70 / 0.90", "1/3, 1.30, 0.93 / 1.07"]


def test_a_mixed_run_curve_shows_each_set(tmp_path):
    curve = tmp_path / "curve.csv"
    curve.write_text("step,wall_seconds,train_loss,validation_error,validation_h36m,"
                     "validation_bandai\n0,0.0,nan,0.9,1.0,1.2\n500,60.0,1.5,0.8,0.95,1.0\n")
    lines = model_card.curve_section(curve)
    assert "| step | wall time (min) | train loss | validation error | h36m | bandai |" in lines
    assert "| 500 | 1.0 | 1.5 | 0.8000 | 0.9500 | 1.0000 |" in lines
