"""The batch on a local Dask cluster against the serial batch: the same inputs give
the same results (every errors.json byte for byte, the same summary but for each
input's seconds and output folder), and how long each takes: wall clock of the whole
command (Python and Blender start-up included), and the CPU time of all its processes
(where other work shares the machine's cores, wall time says little).

    python benchmarks/batch_dask.py INPUT... [--workers 2] [--repeats 2] [--out DIR]

Runs alternate (serial, cluster, serial, cluster, ...) so that load from other work on
the machine falls on both alike; prints each run's time and the best of each.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
VARYING = ("seconds", "outputs")  # per run, not results
SAMPLE_SECONDS = 0.2  # how often the process tree's CPU times are read


def timed_batch(inputs: list[str], out: Path, extra: list[str]) -> tuple[float, float]:
    """-> (wall seconds, CPU seconds of the batch and every process under it, as last
    seen by sampling the process tree: processes a cluster ends are not all waited for,
    so the kernel's count of children's time would miss them)."""
    import psutil

    command = [sys.executable, "-m", "motion_cli.batch", *inputs, "--out", str(out),
               "--no-render", *extra]  # fmt: skip
    started = time.perf_counter()
    batch = psutil.Popen(command, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                         env={**os.environ, "OMP_NUM_THREADS": "1"})  # fmt: skip
    cpu = {}
    while batch.poll() is None:
        for process in [batch, *batch.children(recursive=True)]:
            try:
                times = process.cpu_times()
                cpu[process.pid] = times.user + times.system
            except psutil.Error:
                pass
        time.sleep(SAMPLE_SECONDS)
    wall = time.perf_counter() - started
    if batch.returncode != 0:
        raise SystemExit(f"{' '.join(command)} failed ({batch.returncode})")
    return wall, sum(cpu.values())


def differences(serial: Path, cluster: Path) -> list[str]:
    """What differs between two runs' results (empty: the same)."""
    rows = [json.loads((out / "summary.json").read_text())["inputs"] for out in (serial, cluster)]
    found = []
    if [{k: v for k, v in r.items() if k not in VARYING} for r in rows[0]] != [
        {k: v for k, v in r.items() if k not in VARYING} for r in rows[1]
    ]:
        found.append("summary.json rows")
    for row in rows[0]:
        files = [out / row["folder"] / "errors.json" for out in (serial, cluster)]
        if row["status"] == "ok" and files[0].read_bytes() != files[1].read_bytes():
            found.append(str(files[1]))
    return found


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("inputs", nargs="+")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    out = args.out or Path(tempfile.mkdtemp(prefix="batch_dask_"))
    times = {"serial": [], "cluster": []}
    for repeat in range(args.repeats):
        for kind, extra in (("serial", []), ("cluster", ["--workers", str(args.workers)])):
            seconds, cpu = timed_batch(args.inputs, out / f"{kind}{repeat}", extra)
            times[kind].append(seconds)
            print(f"{kind} run {repeat + 1}: {seconds:.1f} s wall, {cpu:.1f} s CPU, load "
                  f"average {os.getloadavg()[0]:.1f}", flush=True)
        found = differences(out / f"serial{repeat}", out / f"cluster{repeat}")
        print(f"results identical: {not found}" + (f" (differ: {found})" if found else ""))
    best = {kind: min(values) for kind, values in times.items()}
    print(f"{len(args.inputs)} inputs, {args.workers} workers, {os.cpu_count()} cores: serial "
          f"best {best['serial']:.1f} s, cluster best {best['cluster']:.1f} s, ratio "
          f"{best['cluster'] / best['serial']:.2f} (mean ratio "
          f"{sum(times['cluster']) / sum(times['serial']):.2f}); load average "
          f"{os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
