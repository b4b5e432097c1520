"""Submit a batch to a Flamenco Manager as a job of the ``motion-continuation`` type.

    python -m motion_cli.farm.flamenco --manager URL --project DIR --out DIR INPUT...
        [--cut FRAME | --cut-fraction F] [--horizon SECONDS] [--model NAME]
        [--variations N] [--engine workbench|eevee] [--size WxH] [--no-render]
        [--chunk-size N] [--name NAME] [--priority P] [--worker-tag TAG] [--dry-run]

The Manager must have ``motion_cli/farm/motion-continuation.js`` in its ``scripts``
folder. Paths are sent absolute and must be the same on every worker (shared
storage); ``--project`` is this checkout as the workers see it. Options left out
are left to the job type's defaults (the batch's). The request is a
``SubmittedJob`` posted to ``/api/v3/jobs`` (Flamenco's REST API); the Manager
answers with the job, whose id is printed. No bpy: it runs in any Python.
"""

from __future__ import annotations

import argparse
import getpass
import json
import platform
import sys
import urllib.error
import urllib.request
from pathlib import Path

JOB_TYPE = "motion-continuation"
SUBMIT_PATH = "/api/v3/jobs"
# The batch options the job type takes, as (option, setting, type); None: a flag.
BATCH_OPTIONS = (
    ("--cut", "cut", int),
    ("--cut-fraction", "cut_fraction", float),
    ("--horizon", "horizon", float),
    ("--model", "model", str),
    ("--variations", "variations", int),
    ("--engine", "engine", str),
    ("--size", "size", str),
    ("--no-render", "no_render", None),
    ("--chunk-size", "chunk_size", int),
)


def _arguments(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog="python -m motion_cli.farm.flamenco", description=__doc__.split("\n")[0]
    )
    parser.add_argument("inputs", nargs="+", type=Path, help="the takes, on shared storage")
    parser.add_argument("--manager", required=True, help="the Manager's URL: http://host:8080")
    parser.add_argument("--out", type=Path, required=True, help="results folder, shared")
    parser.add_argument("--project", type=Path, required=True,
                        help="this checkout as the workers see it")  # fmt: skip
    for option, setting, kind in BATCH_OPTIONS:
        if kind is None:
            parser.add_argument(option, dest=setting, action="store_true", default=None)
        else:
            parser.add_argument(option, dest=setting, type=kind, help="as for the batch")
    parser.add_argument("--name", help="the job's name (default: the first input's and a count)")
    parser.add_argument("--priority", type=int, default=50, help="0-100 (default 50)")
    parser.add_argument("--worker-tag", help="only workers with this tag run the job")
    parser.add_argument("--dry-run", action="store_true", help="print the request, send nothing")
    return parser.parse_args(argv)


def job_request(args: argparse.Namespace) -> dict:
    """The ``SubmittedJob`` to post for ``args``."""
    settings = {
        "inputs": "\n".join(str(path.absolute()) for path in args.inputs),
        "out": str(args.out.absolute()),
        "project": str(args.project.absolute()),
    }
    settings |= {
        setting: getattr(args, setting)
        for _, setting, _ in BATCH_OPTIONS
        if getattr(args, setting) is not None
    }
    request = {
        "name": args.name or f"motion continuation: {args.inputs[0].name} and "
        f"{len(args.inputs) - 1} more",
        "type": JOB_TYPE,
        "priority": args.priority,
        "submitter_platform": platform.system().lower(),
        "settings": settings,
        "metadata": {"user.name": getpass.getuser()},
    }
    if args.worker_tag:
        request["worker_tag"] = args.worker_tag
    return request


def submit(manager: str, request: dict) -> dict:
    """Post the job; -> the Manager's answer (the job, with its id). Raises
    ``RuntimeError`` with the Manager's message when it refuses the job."""
    http = urllib.request.Request(
        manager.rstrip("/") + SUBMIT_PATH,
        data=json.dumps(request).encode(),
        headers={"Content-Type": "application/json", "Accept": "application/json"},
        method="POST",
    )
    try:
        with urllib.request.urlopen(http, timeout=60) as answer:
            return json.load(answer)
    except urllib.error.HTTPError as error:
        detail = error.read().decode(errors="replace")
        try:
            detail = json.loads(detail).get("message", detail)
        except ValueError:
            pass
        raise RuntimeError(f"the Manager refused the job ({error.code}): {detail}") from None
    except urllib.error.URLError as error:
        raise RuntimeError(f"cannot reach the Manager at {manager}: {error.reason}") from None


def main(argv: list[str] | None = None) -> int:
    args = _arguments(argv)
    request = job_request(args)
    if args.dry_run:
        print(json.dumps(request, indent=2))
        return 0
    try:
        job = submit(args.manager, request)
    except RuntimeError as error:
        print(f"error: {error}", file=sys.stderr)
        return 1
    print(f"submitted job {job.get('id')}: {len(args.inputs)} inputs, results in {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
