"""The batch's inputs as tasks of a Dask cluster: ``--workers N`` starts a local
cluster of N workers, ``--scheduler ADDRESS`` uses a running one.

Each task is :func:`motion_cli.batch.run_input` (one input into its folder, its
record written last), run in a Blender process the worker keeps, one per task
running at once (:class:`~motion_cli.farm.blender_worker.BlenderProcess`: ``bpy``
must run on the thread that started it, and a crash in Blender then takes only
that process). A local cluster's workers are threads of this process, and their
Blender processes start before the cluster does. When a Blender process
dies on an input, the input runs again in a fresh one (:data:`RETRIES`); when a
cluster's worker process dies (killed, its machine gone) its Blender dies with
it and the scheduler runs its input on another worker. The merge reads one
record per input, so an input run twice leaves one folder and one row.
Progress prints as inputs finish, in the order they finish.
"""

from __future__ import annotations

import argparse
import contextlib
import queue
import time
from collections.abc import Callable, Iterator
from pathlib import Path

from motion_cli import records
from motion_cli.farm.blender_worker import BlenderDied, BlenderProcess

# An input whose Blender dies runs again in a fresh one this many times (then it
# fails, saying so): a take that crashes Blender every time must not go on forever.
RETRIES = 2
POLL_SECONDS = 0.1  # how often the client looks for finished inputs and for Ctrl-C

_idle_blenders: queue.SimpleQueue[BlenderProcess] = queue.SimpleQueue()  # this process's


def start_blenders(count: int) -> None:
    """Start ``count`` Blender processes now, on this thread, to be used by the tasks
    that run here (a local cluster's workers): they load while the cluster starts."""
    for _ in range(count):
        _idle_blenders.put(BlenderProcess())


def close_blenders() -> None:
    """End this process's idle Blender processes."""
    while True:
        try:
            _idle_blenders.get_nowait().close()
        except queue.Empty:
            return


def run_input_task(path: Path, name: str, args: argparse.Namespace) -> dict:
    """On a worker: run one input in an idle Blender process of this worker's (one is
    started if none is idle: one per task running at once); -> its record. If Blender
    dies on it, the task fails and is retried with a fresh Blender."""
    try:
        blender = _idle_blenders.get_nowait()
    except queue.Empty:
        blender = BlenderProcess()
    row = blender.run(path, name, args)  # BlenderDied: this one is not put back
    _idle_blenders.put(blender)
    return row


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
    stop_requested: Callable[[], bool] = lambda: False,
) -> list[dict]:
    """Run every input as a task; ``progress(done, total, record)`` as each finishes;
    -> the records in input order. Raises :class:`~motion_cli.records.StoppedBatch`
    (with the rows so far) when ``stop_requested()`` (Ctrl-C), on KeyboardInterrupt or
    on an output a worker cannot write, after cancelling what is left."""
    from dask.distributed import Client, as_completed
    from distributed.scheduler import KilledWorker

    rows: list[dict | None] = [None] * len(paths)
    local = args.workers is not None
    if local:
        start_blenders(min(args.workers, len(paths)))
    with (
        contextlib.ExitStack() as stack,
        _cluster(args) as cluster,
        Client(cluster or args.scheduler) as client,
    ):
        if local:  # (a cluster's workers keep theirs for the next run)
            stack.callback(close_blenders)
        futures = {
            client.submit(run_input_task, path, name, args, key=f"input-{i}-{name}",
                          retries=RETRIES): i  # fmt: skip
            for i, (path, name) in enumerate(zip(paths, names, strict=True))
        }
        pending, done = as_completed(futures), 0
        try:
            while done < len(paths):
                if stop_requested():
                    raise KeyboardInterrupt
                # Polled, not waited on: a Ctrl-C must not land inside Dask's client.
                for future in pending.next_batch(block=False):
                    i, done = futures[future], done + 1
                    rows[i] = _record(future, paths[i], names[i], KilledWorker)
                    progress(done, len(paths), rows[i])
                time.sleep(POLL_SECONDS)
        except (KeyboardInterrupt, records.OutputError) as error:
            client.cancel(list(futures))
            interrupted = isinstance(error, KeyboardInterrupt)
            reason = "interrupted (Ctrl-C) before it finished" if interrupted else (
                f"not finished: the batch stopped ({error})"
            )
            raise records.StoppedBatch(
                [row or records.missing_row(p, n, reason)
                 for row, p, n in zip(rows, paths, names, strict=True)],
                error,
            ) from None
    return rows


def _record(future, path: Path, name: str, killed_worker: type) -> dict:
    """A finished task's record; where Blender or its worker died each time, a failed
    row saying so."""
    try:
        return future.result()
    except (BlenderDied, killed_worker) as error:
        return records.missing_row(
            path, name, "Blender or its worker died each time it ran it "
            f"({str(error).splitlines()[0]}); run it alone to see why",
        )
