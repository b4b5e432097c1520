"""A batch's bookkeeping on disk, apart from running anything: every file written
under a temporary name and renamed, each input's record in its folder, the lock
on the output folder, and the merge that builds ``summary.json``, ``summary.md``
and ``report.html`` from the records.

Any scheduler (the serial batch, a Dask cluster, a Flamenco farm) runs inputs
apart, each into ``OUT/<name>/``; an input's folder holds ``record.json`` (its
summary row) once the input is done, and ``INCOMPLETE`` while it runs or when it
did not finish well. No bpy here: the merge runs in any Python.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
from collections.abc import Callable, Iterator
from pathlib import Path

from motion_cli import report

RECORD = "record.json"
INCOMPLETE = "INCOMPLETE"
LOCK = ".batch.lock"
SUMMARY_FILES = ("summary.json", "summary.md", "report.html")
INCOMPLETE_TEXT = (
    "This input's run did not finish well: the files beside this one may be partial or "
    "from an earlier run. See record.json (when there is one) and run the input again.\n"
)


class OutputError(OSError):
    """An output the batch cannot write (disk full, no permission); the batch stops."""

    def __str__(self) -> str:
        return str(self.strerror)  # the path and why; OSError would add "[Errno N]"


def write_atomic(path: Path, write: Callable[[Path], object]) -> None:
    """Have ``write(temporary_path)`` write the file, then rename it to ``path``: a
    reader sees the old file or the whole new one, never a part. Raises
    :class:`OutputError` naming ``path`` if the file cannot be written."""
    partial = path.with_name(f".{path.name}.{os.getpid()}.partial")
    try:
        write(partial)
        os.replace(partial, path)
    except OSError as error:
        with contextlib.suppress(OSError):
            partial.unlink(missing_ok=True)
        raise OutputError(
            error.errno, f"cannot write {path}: {error.strerror or error}"
        ) from error


def write_text(path: Path, text: str) -> None:
    """``path.write_text(text)``, all or nothing (:func:`write_atomic`)."""

    def write(partial: Path) -> None:
        with open(partial, "w") as file:
            file.write(text)
            file.flush()
            os.fsync(file.fileno())  # a full disk shows here, not after the rename

    write_atomic(path, write)


def write_json(path: Path, value: object) -> None:
    write_text(path, json.dumps(value, indent=2, allow_nan=False) + "\n")


# ---- one input's folder --------------------------------------------------------
def begin_input(folder: Path) -> None:
    """Mark ``folder`` as being written: the marker first, an earlier record gone, and
    the temporary files of a run that died writing (a killed Blender) with it; one run
    of an input writes its folder at a time, so none of them is still being written."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise OutputError(error.errno, f"cannot make {folder}: {error.strerror}") from error
    write_text(folder / INCOMPLETE, INCOMPLETE_TEXT)
    (folder / RECORD).unlink(missing_ok=True)
    for stale in folder.glob(".*.partial"):
        stale.unlink(missing_ok=True)


def finish_input(folder: Path, row: dict) -> None:
    """Write the input's record; the marker goes only where the input finished well."""
    write_json(folder / RECORD, row)
    if row["status"] == "ok":
        (folder / INCOMPLETE).unlink(missing_ok=True)


def read_record(folder: Path, path: Path) -> dict | None:
    """The record an input left in its folder, if it is this input's and complete."""
    try:
        row = json.loads((folder / RECORD).read_text())
    except (OSError, ValueError):
        return None
    return row if row.get("input") == str(path) else None


def missing_row(path: Path, name: str, reason: str) -> dict:
    return {"input": str(path), "status": "failed", "folder": name, "error": reason}


# ---- the whole batch -----------------------------------------------------------
def summary_markdown(rows: list[dict]) -> str:
    baselines = list(dict.fromkeys(b for r in rows for b in r.get("baseline_mean_error_mm", {})))
    head = ["input", "status", "model", "cut", "mean error (mm)"]
    head += [f"{b} (mm)" for b in baselines] + ["seconds", "folder"]
    lines = ["# Batch continuation summary", "", "| " + " | ".join(head) + " |"]
    lines.append("|" + "---|" * len(head))
    for row in rows:
        name = Path(row["input"]).name
        if row["status"] == "ok":
            means = [row["baseline_mean_error_mm"].get(b) for b in baselines]
            cells = [name, "ok", row["model"], row["cut_frame"], row["mean_error_mm"], *means]
            cells += [row["seconds"], row["folder"]]
            lines.append("| " + " | ".join("-" if c is None else str(c) for c in cells) + " |")
        else:
            lines.append(f"| {name} | failed: {row['error']} |" + " |" * (len(head) - 2))
    return "\n".join(lines) + "\n"


def write_summary(out: Path, rows: list[dict]) -> None:
    """``summary.json``, ``summary.md`` and ``report.html`` over ``rows``, in that order."""
    write_json(out / "summary.json", {"inputs": rows})
    write_text(out / "summary.md", summary_markdown(rows))
    write_text(out / "report.html", report.report_html(rows, out))


def merge(out: Path, paths: list[Path], names: list[str]) -> list[dict]:
    """Build the summary and report from the records the inputs left (in input order);
    an input without its record is listed as failed, saying so. -> the rows."""
    rows = [
        read_record(out / name, path)
        or missing_row(path, name, f"no record in {out / name}: it did not finish; run it again")
        for path, name in zip(paths, names, strict=True)
    ]
    write_summary(out, rows)
    return rows


class StoppedBatch(Exception):
    """The batch stopped early (Ctrl-C, an output it cannot write): the rows so far, the
    inputs not finished among them, saying so."""

    def __init__(self, rows: list[dict], cause: BaseException):
        super().__init__(str(cause))
        self.rows, self.cause = rows, cause


class BusyError(RuntimeError):
    """Another batch holds the output folder's lock."""


@contextlib.contextmanager
def locked(out: Path) -> Iterator[None]:
    """Hold ``OUT/.batch.lock`` while a batch writes into ``out``; a second batch into
    the same folder raises :class:`BusyError` at once. (An advisory lock: it keeps
    batches on one machine apart; farm tasks into one folder are parts of one job.)"""
    path = out / LOCK
    with open(path, "a+") as file:
        try:
            fcntl.flock(file, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            file.seek(0)
            holder = file.read().strip() or "another process"
            raise BusyError(
                f"another batch ({holder}) is writing into --out {out}; wait for it to finish "
                "or give another --out"
            ) from None
        file.seek(0)
        file.truncate()
        file.write(f"process {os.getpid()}")
        file.flush()
        try:
            yield
        finally:
            fcntl.flock(file, fcntl.LOCK_UN)
