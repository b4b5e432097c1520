"""The batch's inputs as tasks of a Dask cluster: ``--workers N`` starts a local
cluster of N worker processes, ``--scheduler ADDRESS`` uses a running one.

Each task is :func:`motion_cli.batch.run_input` (one input into its folder, its
record written last) in a worker process of one thread, so each worker is its
own Blender (the ``bpy`` module) and runs one input at a time. A worker that
dies (Blender crashed, the machine went away) has its input run again on
another; the merge then reads one record per input, so an input run twice
leaves one folder and one row. Progress prints as inputs finish, in the order
they finish.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
import threading
from collections.abc import Callable, Iterator
from pathlib import Path

from motion_cli import records
from motion_cli.farm.blender_worker import BlenderDied, BlenderProcess

# A task is run again on another worker when its worker dies, this many times at
# most (then the input fails, saying so): a take that crashes Blender every time
# must not take the cluster down with it.
WORKER_DEATHS_PER_INPUT = 3
RETRIES = 2  # the same for a Blender that crashes on an input while its worker lives


_blender = threading.local()  # this worker thread's Blender process


def run_input_task(path: Path, name: str, args: argparse.Namespace) -> dict:
    """On a worker: run one input in this worker thread's Blender process (started on
    its first input); -> its record. If Blender dies on it, the task fails and is
    retried (:data:`RETRIES`) with a fresh Blender."""
    if getattr(_blender, "process", None) is None:
        _blender.process = BlenderProcess()
    try:
        return _blender.process.run(path, name, args)
    except BlenderDied:
        _blender.process = None
        raise


@contextlib.contextmanager
def _spawning_without_blender() -> Iterator[None]:
    """Local workers start as fresh processes (multiprocessing's spawn) that are given
    the client's ``sys.path`` and import its main module again: while they may start
    (a dead worker's nanny starts it again), keep Blender out of both. Blender puts
    its script folders first in ``sys.path``, where a worker's ``import bpy`` would
    find the folder's package instead of the module, and the main module (the batch)
    would import Blender into every worker, which only needs a Blender process of
    its own (:class:`BlenderProcess`)."""
    import bpy

    blender = [Path(bpy.utils.resource_path(kind)) for kind in ("LOCAL", "USER", "SYSTEM")]
    blender = [folder for folder in blender if folder.parts[1:]]  # "" would be every path
    kept = list(sys.path)
    main = sys.modules["__main__"]
    main_names = {key: main.__dict__.pop(key) for key in ("__spec__", "__file__") if
                  key in main.__dict__}  # fmt: skip
    main.__spec__ = None  # spawn then has no main module to import
    sys.path[:] = [p for p in kept if not any(Path(p).is_relative_to(b) for b in blender)]
    try:
        yield
    finally:
        sys.path[:] = kept
        main.__dict__.update(main_names)


@contextlib.contextmanager
def _cluster(args: argparse.Namespace) -> Iterator[object]:
    """A local cluster of ``--workers`` single-thread processes; for ``--scheduler``,
    nothing to start (None)."""
    if args.workers is None:
        yield None
        return
    import dask
    from dask.distributed import LocalCluster

    with (
        dask.config.set({"distributed.scheduler.allowed-failures": WORKER_DEATHS_PER_INPUT - 1}),
        LocalCluster(
            n_workers=args.workers, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
    ):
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
    with (
        _spawning_without_blender(),
        _cluster(args) as cluster,
        Client(cluster or args.scheduler) as client,
    ):
        futures = {
            client.submit(run_input_task, path, name, args, key=f"input-{i}-{name}",
                          retries=RETRIES): i
            for i, (path, name) in enumerate(zip(paths, names, strict=True))
        }
        try:
            for done, future in enumerate(as_completed(futures), start=1):
                i = futures[future]
                try:
                    rows[i] = future.result()
                except KilledWorker:
                    rows[i] = records.missing_row(
                        paths[i], names[i], f"its worker died each of {WORKER_DEATHS_PER_INPUT} "
                        "times it ran it (did Blender crash?); run it alone to see why",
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
