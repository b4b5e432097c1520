"""A Blender process that runs a batch's inputs one after another for a farm worker.

    python -m motion_cli.farm.blender_worker REPLY_FD

Blender must run on the thread that started it (``bpy`` crashes when its
operators are called from another), and a scheduler's worker runs tasks on
threads of its own; so a worker keeps one of these processes per task running
at once (:class:`BlenderProcess`) and hands it inputs. It reads pickled requests
``(path, name, args)`` on stdin, runs :func:`motion_cli.batch.run_input` for
each and writes a pickled reply on ``REPLY_FD`` (stdout is Blender's log). It
ends when stdin closes, or with the worker that started it.
"""

from __future__ import annotations

import argparse
import ctypes
import os
import pickle
import signal
import subprocess
import sys
from pathlib import Path

from motion_cli.records import OutputError

PROJECT = Path(__file__).resolve().parents[2]
PR_SET_PDEATHSIG = 1  # prctl(2): the signal a child gets when its parent thread ends


class BlenderDied(RuntimeError):
    """The Blender process ended while running an input (a crash): run it again."""


_prctl = ctypes.CDLL(None).prctl if sys.platform == "linux" else None  # found before any fork


def _die_with_parent() -> None:
    """In the child, before exec: be killed with the thread that started it, so a worker
    that dies takes its Blender with it and no orphan writes into an input's folder
    while the input runs again elsewhere."""
    _prctl(PR_SET_PDEATHSIG, signal.SIGKILL)


class BlenderProcess:
    """One Blender process kept by a worker; :meth:`run` one input in it at a time."""

    def __init__(self) -> None:
        read_end, write_end = os.pipe()
        environment = {**os.environ, "PYTHONPATH": os.pathsep.join(
            filter(None, [str(PROJECT), os.environ.get("PYTHONPATH")])
        )}
        self.process = subprocess.Popen(
            [sys.executable, "-m", "motion_cli.farm.blender_worker", str(write_end)],
            stdin=subprocess.PIPE, pass_fds=(write_end,), env=environment,
            preexec_fn=_die_with_parent if _prctl else None,
        )
        os.close(write_end)
        self.replies = os.fdopen(read_end, "rb")

    def run(self, path: Path, name: str, args: argparse.Namespace) -> dict:
        """-> the input's record; raises :class:`BlenderDied` if Blender ends on it and
        :class:`~motion_cli.records.OutputError` if it cannot write the input's files."""
        try:
            pickle.dump((path, name, args), self.process.stdin)
            self.process.stdin.flush()
            kind, value = pickle.load(self.replies)
        except (EOFError, BrokenPipeError):
            code = self.process.wait()
            raise BlenderDied(f"Blender ended (exit status {code}) running {path}") from None
        if kind == "output-error":
            raise OutputError(*value)
        return value

    def close(self) -> None:
        self.process.stdin.close()
        self.process.wait()
        self.replies.close()


def serve(reply_fd: int) -> None:
    # Ctrl-C at the terminal reaches every process of the batch: the client stops the
    # run, and this process ends with it (its stdin closes, or the thread dies).
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    from motion_cli import batch  # here, on this process's main thread: Blender's

    with os.fdopen(reply_fd, "wb") as replies:
        while True:
            try:
                path, name, args = pickle.load(sys.stdin.buffer)
            except EOFError:
                return
            try:
                reply = ("record", batch.run_input(path, name, args))
            except OutputError as error:
                reply = ("output-error", (error.errno, error.strerror))
            pickle.dump(reply, replies)
            replies.flush()


if __name__ == "__main__":
    serve(int(sys.argv[1]))
