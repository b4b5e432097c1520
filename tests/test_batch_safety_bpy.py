"""A batch never loses or misreports a file: an output over an input is refused, two
runs into one --out do not mix, Ctrl-C and a full disk leave a summary of what
finished (and a marker in an unfinished folder), bad options and paths say what is
wrong. Runs that need a signal or a file-size limit run in their own process."""

import json
import os
import resource
import signal
import subprocess
import sys
from pathlib import Path

import pytest

bpy = pytest.importorskip("bpy")

from helpers import walk_bvh  # noqa: E402

from motion_cli import batch, records, render  # noqa: E402
from motion_core.root_motion import rows_to_absolute  # noqa: E402
from motion_core.sample_takes import walk_cycle  # noqa: E402
from motion_core.skeleton import H36M  # noqa: E402
from sample_rigs.rigs import build_rig, key_take  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
FAST = ["--model", "zero-velocity", "--horizon", "0.2", "--no-render"]


def _batch_process(args: list[str], **kwargs) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "motion_cli.batch", *args], cwd=ROOT, text=True,
        stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        env={**os.environ, "OMP_NUM_THREADS": "1", "PYTHONUNBUFFERED": "1"}, **kwargs,
    )


def _wait_for_line(process: subprocess.Popen, words: str, times: int = 1) -> None:
    for line in process.stdout:
        times -= words in line
        if not times:
            return
    pytest.fail(f"the batch ended before printing {words!r}: {process.stderr.read()[-2000:]}")


def _summary(out: Path) -> list[dict]:
    return json.loads((out / "summary.json").read_text())["inputs"]


def test_an_output_over_an_input_is_refused(tmp_path, capsys):
    folder = tmp_path / "X" / "result"
    folder.mkdir(parents=True)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    obj = build_rig("h36m", name="Walker")
    key_take(obj, rows_to_absolute(walk_cycle(H36M, 4.0), H36M), action_name="walk")
    take = folder / "result.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(take))
    before = take.read_bytes()
    assert batch.main([str(take), "--out", str(tmp_path / "X"), *FAST]) == 2
    assert take.read_bytes() == before
    assert "would be overwritten; give another --out" in capsys.readouterr().err


def test_a_second_run_into_the_same_out_refuses_and_leaves_the_first_alone(tmp_path, capsys):
    first = [walk_bvh(tmp_path / f"first{i}.bvh", 4.0 + i) for i in range(4)]
    second = walk_bvh(tmp_path / "second.bvh", 3.0)
    out = tmp_path / "out"
    running = _batch_process([*map(str, first), "--out", str(out), *FAST])
    _wait_for_line(running, "[1/4] first0.bvh: mean error")
    assert batch.main([str(second), "--out", str(out), *FAST]) == 2
    assert "another batch (process" in capsys.readouterr().err
    assert running.wait(timeout=300) == 0
    assert [row["input"] for row in _summary(out)] == [str(p) for p in first]
    assert not (out / "second").exists()


def test_ctrl_c_writes_the_summary_of_what_finished_and_marks_the_rest(tmp_path):
    inputs = [walk_bvh(tmp_path / f"take{i}.bvh", 30.0) for i in range(3)]
    out = tmp_path / "out"
    running = _batch_process([*map(str, inputs), "--out", str(out), "--model", "dgcn",
                              "--no-render"])  # fmt: skip
    _wait_for_line(running, "parsing bvh", times=2)  # Blender reads the second input
    running.send_signal(signal.SIGINT)
    assert running.wait(timeout=120) == 130
    errors = running.stderr.read()
    assert "Traceback" not in errors
    assert errors.rstrip().endswith(f"the summary of what finished is in {out / 'report.html'}")
    rows = _summary(out)
    assert [row["status"] for row in rows] == ["ok", "failed", "failed"]
    assert "interrupted" in rows[1]["error"] and "not run" in rows[2]["error"]
    assert (out / "report.html").is_file() and "take0.bvh | ok" in (out / "summary.md").read_text()
    assert (out / "take1" / records.INCOMPLETE).is_file()
    assert not (out / "take1" / records.RECORD).exists()
    assert not (out / "take0" / records.INCOMPLETE).exists()


def _limit_file_size(limit: int):
    def limit_in_child() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the limit fails instead
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return limit_in_child


def test_an_output_it_cannot_write_stops_the_batch_with_status_2(tmp_path):
    """A full disk, as a file-size limit the batch's process runs under: result.blend
    does not fit (Blender says it saved it, and the file is cut short), the small
    files do."""
    inputs = [walk_bvh(tmp_path / "walk.bvh"), walk_bvh(tmp_path / "later.bvh")]
    out = tmp_path / "out"
    running = _batch_process([*map(str, inputs), "--out", str(out), *FAST],
                             preexec_fn=_limit_file_size(100_000))  # fmt: skip
    assert running.wait(timeout=120) == 2
    errors = running.stderr.read()
    assert "Traceback" not in errors and "cannot write" in errors
    rows = _summary(out)  # whole: written to a temporary name and renamed
    assert [row["status"] for row in rows] == ["failed", "failed"]
    assert rows[0]["error"].startswith(f"cannot write {out / 'walk' / 'result.blend'}: ")
    assert "not run" in rows[1]["error"]
    assert not (out / "walk" / "result.blend").exists()
    assert not list(out.rglob("*.partial"))
    assert (out / "walk" / records.INCOMPLETE).is_file()


def test_a_horizon_that_is_not_a_number_is_a_clear_error(tmp_path, capsys):
    take = walk_bvh(tmp_path / "walk.bvh")
    with pytest.raises(SystemExit) as stopped:
        batch.main([str(take), "--out", str(tmp_path / "out"), "--horizon", "nan"])
    assert stopped.value.code == 2
    printed = capsys.readouterr().err
    assert "--horizon must be a number of seconds above 0, not nan" in printed
    assert "Traceback" not in printed


def test_a_relative_path_through_a_missing_folder_names_that_folder(tmp_path, monkeypatch):
    walk_bvh(tmp_path / "walk.bvh")  # what the path would name if "gone/.." were dropped
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "out"
    assert batch.main(["gone/../walk.bvh", "--out", str(out), *FAST]) == 1
    error = _summary(out)[0]["error"]
    assert error.startswith(f"no such folder {tmp_path / 'gone'} ")
    assert f"looked for {tmp_path / 'walk.bvh'}" not in error


def test_a_video_cut_short_is_not_kept(tmp_path, monkeypatch):
    """The video is rendered beside the folder and moved in only when whole: one
    without its index (a disk that filled while Blender wrote it) stops the batch."""

    def cut_short(stage, video, strip, captions, legend, title, folder, fps):
        (folder / "comparison.mp4").write_bytes(b"\x00\x00\x00\x18ftypisom and then nothing")
        (folder / "strip.png").write_bytes(b"a strip")
        return folder / "comparison.mp4", folder / "strip.png"

    monkeypatch.setattr(render, "render_comparison", cut_short)
    out = tmp_path / "out"
    take = walk_bvh(tmp_path / "walk.bvh")
    assert batch.main([str(take), "--out", str(out), "--model", "zero-velocity", "--horizon",
                       "0.2"]) == 2  # fmt: skip
    row = _summary(out)[0]
    assert row["error"].startswith(f"cannot write the comparison video in {out / 'walk'}: ")
    assert sorted(p.name for p in (out / "walk").iterdir()) == [
        records.INCOMPLETE, "errors.json", "errors.png", "errors.svg", records.RECORD,
        "result.blend",
    ]  # fmt: skip
