"""The batch as tasks: --only runs some inputs into their folders with their records,
--merge builds the same summary the serial batch writes."""

import json
from pathlib import Path

import pytest

bpy = pytest.importorskip("bpy")

from helpers import walk_bvh  # noqa: E402

from motion_cli import batch, records  # noqa: E402

OPTIONS = ["--model", "zero-velocity", "--horizon", "0.2", "--no-render"]


def _rows(out):
    rows = json.loads((out / "summary.json").read_text())["inputs"]
    return [{k: v for k, v in r.items() if k not in ("seconds", "outputs")} for r in rows]


def test_tasks_then_the_merge_give_the_serial_batch_results(tmp_path, capsys):
    (tmp_path / "a").mkdir()
    inputs = [str(walk_bvh(tmp_path / "a" / "walk.bvh", 3.0)), str(walk_bvh(tmp_path / "walk.bvh")),
              str(tmp_path / "missing.bvh")]  # fmt: skip
    serial, tasks = tmp_path / "serial", tmp_path / "tasks"
    assert batch.main([*inputs, "--out", str(serial), *OPTIONS]) == 1
    # A task whose input failed has done its work (the failure is in the record): a
    # farm must neither run it again nor hold the merge back.
    assert batch.main([*inputs, "--out", str(tasks), *OPTIONS, "--only", "2-3"]) == 0
    assert not (tasks / "summary.json").exists()  # a task writes records, not the summary
    assert batch.main([*inputs, "--out", str(tasks), *OPTIONS, "--merge"]) == 1
    assert _rows(tasks)[0]["error"].startswith("no record in")  # input 1 has not run yet
    assert batch.main([*inputs, "--out", str(tasks), *OPTIONS, "--only", "1"]) == 0
    assert batch.main([*inputs, "--out", str(tasks), *OPTIONS, "--merge"]) == 1
    assert _rows(tasks) == _rows(serial)
    assert [r["folder"] for r in _rows(tasks)] == batch.output_names(list(map(Path, inputs)))
    for row in _rows(serial)[:2]:
        assert (tasks / row["folder"] / "errors.json").read_bytes() == (
            serial / row["folder"] / "errors.json"
        ).read_bytes()
        assert not (tasks / row["folder"] / records.INCOMPLETE).exists()
    assert (tasks / "missing" / records.INCOMPLETE).exists()


def test_only_past_the_last_input_is_a_usage_error(tmp_path, capsys):
    take = str(walk_bvh(tmp_path / "walk.bvh"))
    with pytest.raises(SystemExit) as stopped:
        batch.main([take, "--out", str(tmp_path / "out"), "--only", "2-3"])
    assert stopped.value.code == 2
    assert "--only 2-3: there are 1 inputs" in capsys.readouterr().err
