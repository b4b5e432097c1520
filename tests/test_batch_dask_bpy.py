"""The batch on a local Dask cluster: the serial batch's results, byte for byte; a
worker killed mid-run loses no input and duplicates none."""

import json
import os
from pathlib import Path

import pytest

bpy = pytest.importorskip("bpy")
distributed = pytest.importorskip("distributed")
psutil = pytest.importorskip("psutil")  # distributed's own dependency

from batch_inputs import walk_bvh  # noqa: E402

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


def test_a_worker_killed_mid_run_loses_no_input_and_duplicates_none(serial_run, tmp_path):
    inputs, serial = serial_run
    out = tmp_path / "cluster"
    args = batch._arguments([*map(str, inputs), "--out", str(out), *OPTIONS, "--workers", "2"])
    names = batch.output_names(inputs)
    finished, killed, blender = [], [], []

    def kill_a_busy_worker_once(done: int, total: int, row: dict) -> None:
        finished.append(row["input"])
        if killed:
            return
        client = distributed.get_client()
        busy = [address for address, keys in client.processing().items() if keys]
        if busy:
            running = client.processing()[busy[0]]
            worker = psutil.Process(client.run(os.getpid, workers=busy[:1])[busy[0]])
            blender.extend(worker.children())
            worker.kill()
            killed.append(running)

    rows = dask_batch.run_on_cluster(inputs, names, args, kill_a_busy_worker_once)
    assert killed, "no worker was busy to kill"
    assert blender, "the killed worker had no Blender process"
    gone, alive = psutil.wait_procs(blender, timeout=10)
    assert not alive, "the killed worker's Blender lives on"  # it would write on its own
    assert sorted(finished) == sorted(map(str, inputs))  # each input reported once
    assert [row["input"] for row in rows] == [str(p) for p in inputs]
    records.write_summary(out, rows)
    _assert_same_results(serial, out)
    for path, name in zip(inputs, names, strict=True):
        assert records.read_record(out / name, path)["status"] == "ok"
