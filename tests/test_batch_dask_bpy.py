"""The batch on a local Dask cluster: the serial batch's results, byte for byte; a
worker killed mid-run loses no input and duplicates none."""

import json
import os
import signal
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest

bpy = pytest.importorskip("bpy")
distributed = pytest.importorskip("distributed")
psutil = pytest.importorskip("psutil")  # distributed's own dependency

from helpers import walk_bvh  # noqa: E402

from motion_cli import batch, records  # noqa: E402
from motion_cli.farm import dask_batch  # noqa: E402

OPTIONS = ["--model", "constant-velocity", "--horizon", "0.4", "--no-render"]
VARYING = ("seconds", "outputs")  # per run, not results


@pytest.fixture(scope="module")
def serial_run(tmp_path_factory):
    """Five generated takes of different lengths and the serial batch's results."""
    folder = tmp_path_factory.mktemp("takes")
    inputs = [walk_bvh(folder / f"walk{i}.bvh", 3.0 + 0.5 * i) for i in range(5)]
    out = folder / "serial"
    assert batch.main([*map(str, inputs), "--out", str(out), *OPTIONS]) == 0
    return inputs, out


def _rows(out: Path) -> list[dict]:
    rows = json.loads((out / "summary.json").read_text())["inputs"]
    return [{k: v for k, v in row.items() if k not in VARYING} for row in rows]


def _assert_same_results(serial: Path, other: Path) -> None:
    assert _rows(other) == _rows(serial)
    for row in _rows(serial):
        errors = [out / row["folder"] / "errors.json" for out in (serial, other)]
        assert errors[1].read_bytes() == errors[0].read_bytes()
        assert (other / row["folder"] / "result.blend").is_file()
        assert not (other / row["folder"] / records.INCOMPLETE).exists()
    assert not list(other.rglob("*.partial"))


def test_a_local_cluster_gives_the_serial_results(serial_run, tmp_path, capsys):
    inputs, serial = serial_run
    out = tmp_path / "cluster"
    assert batch.main([*map(str, inputs), "--out", str(out), *OPTIONS, "--workers", "2"]) == 0
    _assert_same_results(serial, out)
    progress = [line for line in capsys.readouterr().out.splitlines() if "mean error" in line]
    assert sorted(line.split("] ")[1] for line in progress) == sorted(
        f"{p.name}: mean error {row['mean_error_mm']} mm"
        for p, row in zip(inputs, _rows(serial), strict=True)
    )


def _kill_once(killed: list, victims: Callable[[], list]) -> Callable:
    """A progress callback that, as the first input finishes, kills what ``victims()``
    gives (processes running another input) and notes what it killed."""
    finished = []

    def progress(done: int, total: int, row: dict) -> None:
        finished.append(row["input"])
        if not killed:
            for process in victims():
                process.kill()
                killed.append(process)

    progress.finished = finished
    return progress


def _check_the_run(inputs, names, rows, out, serial, killed, progress) -> None:
    assert killed, "nothing was running to kill"
    gone, alive = psutil.wait_procs(killed, timeout=10)
    assert not alive
    assert sorted(progress.finished) == sorted(map(str, inputs))  # each input reported once
    assert [row["input"] for row in rows] == [str(p) for p in inputs]
    records.write_summary(out, rows)
    _assert_same_results(serial, out)
    for path, name in zip(inputs, names, strict=True):
        assert records.read_record(out / name, path)["status"] == "ok"


def _blender_processes() -> list:
    """The workers' live Blender processes (one that has just exited and not yet been
    reaped, a zombie, is no longer a worker's)."""
    return [child for child in psutil.Process().children(recursive=True)
            if "motion_cli.farm.blender_worker" in " ".join(_command_line(child))]


def _command_line(process) -> list[str]:
    try:
        return process.cmdline()
    except (psutil.ZombieProcess, psutil.NoSuchProcess):
        return []


def test_a_blender_killed_mid_input_loses_no_input_and_duplicates_none(serial_run, tmp_path):
    """A local cluster's workers are threads here; what dies is a worker's Blender."""
    inputs, serial = serial_run
    out = tmp_path / "cluster"
    args = batch._arguments([*map(str, inputs), "--out", str(out), *OPTIONS, "--workers", "2"])
    names = batch.output_names(inputs)
    killed = []
    progress = _kill_once(killed, lambda: _blender_processes()[:1])
    rows = dask_batch.run_on_cluster(inputs, names, args, progress)
    _check_the_run(inputs, names, rows, out, serial, killed, progress)


def test_a_worker_process_killed_mid_run_loses_no_input_and_duplicates_none(serial_run,
                                                                           tmp_path):  # fmt: skip
    """A cluster of worker processes (--scheduler): a busy worker is killed, and its
    Blender with it; its input runs again on the other worker."""
    inputs, serial = serial_run
    out = tmp_path / "cluster"
    names = batch.output_names(inputs)
    killed = []

    def busy_worker_and_its_blender() -> list:
        client = distributed.get_client()
        busy = [address for address, keys in client.processing().items() if keys]
        if not busy:
            return []
        worker = psutil.Process(client.run(os.getpid, workers=busy[:1])[busy[0]])
        return [worker, *worker.children()]

    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:  # fmt: skip
        args = batch._arguments([*map(str, inputs), "--out", str(out), *OPTIONS,
                                 "--scheduler", cluster.scheduler_address])  # fmt: skip
        progress = _kill_once(killed, busy_worker_and_its_blender)
        rows = dask_batch.run_on_cluster(inputs, names, args, progress)
    assert len(killed) == 2  # the worker and its Blender process
    _check_the_run(inputs, names, rows, out, serial, killed, progress)


def test_ctrl_c_on_a_cluster_writes_the_summary_of_what_finished(serial_run, tmp_path):
    inputs, serial = serial_run
    many = [*inputs, *[walk_bvh(tmp_path / f"more{i}.bvh", 30.0) for i in range(6)]]
    out = tmp_path / "cluster"
    running = subprocess.Popen(
        [sys.executable, "-m", "motion_cli.batch", *map(str, many), "--out", str(out),
         *OPTIONS, "--workers", "2"],
        cwd=Path(__file__).resolve().parents[1], text=True, stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, env={**os.environ, "OMP_NUM_THREADS": "1"},
    )  # fmt: skip
    for line in running.stdout:
        if "mean error" in line:
            break
    blenders = psutil.Process(running.pid).children(recursive=True)
    running.send_signal(signal.SIGINT)
    assert running.wait(timeout=120) == 130
    assert "Traceback" not in running.stderr.read()
    rows = json.loads((out / "summary.json").read_text())["inputs"]
    assert [row["input"] for row in rows] == [str(p) for p in many]
    done = [row for row in rows if row["status"] == "ok"]
    assert done and len(done) < len(many)
    assert all("interrupted" in row["error"] for row in rows if row["status"] != "ok")
    assert not psutil.wait_procs(blenders, timeout=10)[1]  # no Blender left running
