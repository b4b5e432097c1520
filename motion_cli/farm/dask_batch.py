"""The batch's inputs as tasks of a Dask cluster: ``--workers N`` starts a local
cluster of N workers, ``--scheduler ADDRESS`` uses a running one.

Each task is :func:`motion_cli.batch.run_input` (one input into its folder, its
record written last), run in a Blender process that the worker thread keeps
(:class:`~motion_cli.farm.blender_worker.BlenderProcess`: ``bpy`` must run on the
thread that started it, and a crash in Blender then takes only that process).
A local cluster's workers are threads of this process, each with its Blender
process, so nothing but Blender is started per worker. When a Blender process
dies on an input, the input runs again in a fresh one (:data:`RETRIES`); when a
cluster's worker process dies (killed, its machine gone) its Blender dies with
it and the scheduler runs its input on another worker. The merge reads one
record per input, so an input run twice leaves one folder and one row.
Progress prints as inputs finish, in the order they finish.
"""

from __future__ import annotations

import argparse
import contextlib
import threading
from collections.abc import Callable, Iterator
from pathlib import Path

from motion_cli import records
from motion_cli.farm.blender_worker import BlenderDied, BlenderProcess

# An input whose Blender dies runs again in a fresh one this many times (then it
# fails, saying so): a take that crashes Blender every time must not go on forever.
RETRIES = 2

_blender = threading.local()  # this worker thread's Blender process


def run_input_task(path: Path, name: str, args: argparse.Namespace) -> dict:
    """On a worker: run one input in this worker thread's Blender process (started on
    its first input); -> its record. If Blender dies on it, the task fails and is
    retried with a fresh Blender."""
    if getattr(_blender, "process", None) is None:
        _blender.process = BlenderProcess()
    try:
        return _blender.process.run(path, name, args)
    except BlenderDied:
        _blender.process = None
        raise


@contextlib.contextmanager
def _cluster(args: argparse.Namespace) -> Iterator[object]:
    """A local cluster of ``--workers`` single-thread workers in this process; for
    ``--scheduler``, nothing to start (None)."""
    if args.workers is None:
        yield None
        return
    from dask.distributed import LocalCluster

    with LocalCluster(
        n_workers=args.workers, threads_per_worker=1, processes=False, dashboard_address=None
    ) as cluster:
        yield cluster


def run_on_cluster(
    paths: list[Path],
    names: list[str],
    args: argparse.Namespace,
    progress: Callable[[int, int, dict], None],
) -> list[dict]:
    """Run every input as a task; ``progress(done, total, record)`` as each finishes;
    -> the records in input order. Raises ``StoppedBatch`` (with the rows so far) on
    Ctrl-C or an output a worker cannot write, after cancelling what is left."""
    from dask.distributed import Client, as_completed
    from distributed.scheduler import KilledWorker

    from motion_cli.batch import StoppedBatch

    rows: list[dict | None] = [None] * len(paths)
    with _cluster(args) as cluster, Client(cluster or args.scheduler) as client:
        futures = {
            client.submit(run_input_task, path, name, args, key=f"input-{i}-{name}",
                          retries=RETRIES): i  # fmt: skip
            for i, (path, name) in enumerate(zip(paths, names, strict=True))
        }
        try:
            for done, future in enumerate(as_completed(futures), start=1):
                i = futures[future]
                try:
                    rows[i] = future.result()
                except (BlenderDied, KilledWorker) as error:
                    rows[i] = records.missing_row(
                        paths[i], names[i], "Blender or its worker died each time it ran it "
                        f"({str(error).splitlines()[0]}); run it alone to see why",
                    )
                progress(done, len(paths), rows[i])
        except (KeyboardInterrupt, records.OutputError) as error:
            client.cancel(list(futures))
            interrupted = isinstance(error, KeyboardInterrupt)
            reason = "interrupted (Ctrl-C) before it finished" if interrupted else (
                f"not finished: the batch stopped ({error})"
            )
            raise StoppedBatch(
                [row or records.missing_row(p, n, reason)
                 for row, p, n in zip(rows, paths, names, strict=True)],
                error,
            ) from None
    return rows
