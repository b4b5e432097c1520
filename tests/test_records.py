"""The batch's bookkeeping (no Blender): files written whole or not at all, the lock
on --out, the merge of the inputs' records."""

import json
from pathlib import Path

import pytest

from motion_cli import records


def test_a_write_that_fails_leaves_the_old_file_and_no_partial(tmp_path):
    path = tmp_path / "summary.json"
    path.write_text("the old summary\n")

    def fill_the_disk(partial: Path) -> None:
        partial.write_text("the new sum")
        raise OSError(28, "No space left on device")

    with pytest.raises(records.OutputError) as failed:
        records.write_atomic(path, fill_the_disk)
    assert str(failed.value) == f"cannot write {path}: No space left on device"
    assert path.read_text() == "the old summary\n"
    assert [p.name for p in tmp_path.iterdir()] == ["summary.json"]


def test_a_second_lock_on_one_folder_is_refused_until_the_first_is_let_go(tmp_path):
    with records.locked(tmp_path):
        with pytest.raises(records.BusyError, match="another batch .* --out"):
            with records.locked(tmp_path):
                pass
    with records.locked(tmp_path):
        pass


def test_the_merge_lists_inputs_in_order_and_those_without_a_record_as_failed(tmp_path):
    paths = [Path("a.bvh"), Path("b.bvh"), Path("c.bvh")]
    names = ["a", "b", "c"]
    for path, name, status in [(paths[0], "a", "ok"), (paths[2], "c", "failed")]:
        records.begin_input(tmp_path / name)
        row = {"input": str(path), "status": status, "folder": name, "error": "bad",
               "model": "m", "cut_frame": 1, "mean_error_mm": 1.0, "seconds": 1.0,
               "baseline_mean_error_mm": {}}  # fmt: skip
        records.finish_input(tmp_path / name, row)
    records.begin_input(tmp_path / "b")  # begun, never finished
    rows = records.merge(tmp_path, paths, names)
    assert [row["status"] for row in rows] == ["ok", "failed", "failed"]
    assert rows[1]["error"].startswith(f"no record in {tmp_path / 'b'}: it did not finish")
    assert json.loads((tmp_path / "summary.json").read_text())["inputs"] == rows
    assert (tmp_path / "report.html").is_file() and (tmp_path / "summary.md").is_file()
    assert not (tmp_path / "a" / records.INCOMPLETE).exists()
    assert (tmp_path / "b" / records.INCOMPLETE).exists()
    assert (tmp_path / "c" / records.INCOMPLETE).exists()  # failed: its files are not whole


def test_a_record_left_by_another_input_is_not_taken(tmp_path):
    records.begin_input(tmp_path / "walk")
    records.finish_input(tmp_path / "walk", {"input": "x/walk.bvh", "status": "ok"})
    assert records.read_record(tmp_path / "walk", Path("y/walk.bvh")) is None
    assert records.read_record(tmp_path / "walk", Path("x/walk.bvh"))["status"] == "ok"


def test_an_input_begun_again_drops_what_a_killed_run_was_writing(tmp_path):
    folder = tmp_path / "walk"
    folder.mkdir()
    stale = folder / ".errors.png.4242.partial"  # a Blender killed mid-write left it
    stale.write_bytes(b"half a png")
    kept = folder / "errors.png"
    kept.write_bytes(b"an earlier run's")
    records.begin_input(folder)
    assert not stale.exists() and kept.exists()
    assert (folder / records.INCOMPLETE).is_file()
