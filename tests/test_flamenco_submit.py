"""The Flamenco submit command: its request is a SubmittedJob as Flamenco's OpenAPI
schema defines it, it reaches the Manager's job endpoint, and the job type compiles
its settings into batch commands the batch itself accepts."""

import json
import shutil
import subprocess
import threading
from http.server import BaseHTTPRequestHandler, HTTPServer
from pathlib import Path

import pytest

from motion_cli.farm import flamenco

ROOT = Path(__file__).resolve().parents[1]
JOB_TYPE_SCRIPT = ROOT / "motion_cli" / "farm" / "motion-continuation.js"

# Flamenco's published schema of a submitted job: components.schemas.SubmittedJob of
# pkg/api/flamenco-openapi.yaml (OpenAPI 3.0.0, API version 1.0.0; read at commit
# cf286e718977a84158f47f1b6ee4576ebda634d4 of a mirror of Flamenco's repository),
# restated here as the fields it names and their types. JobSettings is an object of
# any values, JobMetadata an object of strings, JobStorageInfo an object with a
# string shaman_checkout_id; JobStatus is one of the enumerated strings.
SUBMITTED_JOB_REQUIRED = ("name", "type", "priority", "submitter_platform")
JOB_STATUSES = ("active", "canceled", "completed", "failed", "paused", "pause-requested",
                "queued", "cancel-requested", "requeueing", "under-construction")  # fmt: skip


def _string(value) -> bool:
    return isinstance(value, str)


SUBMITTED_JOB_FIELDS = {
    "name": _string,
    "type": _string,
    "type_etag": _string,
    "priority": lambda v: isinstance(v, int) and not isinstance(v, bool),
    "settings": lambda v: isinstance(v, dict),
    "metadata": lambda v: isinstance(v, dict) and all(map(_string, v.values())),
    "submitter_platform": _string,
    "storage": lambda v: isinstance(v, dict) and _string(v.get("shaman_checkout_id", "")),
    "worker_tag": _string,
    "initial_status": lambda v: v in JOB_STATUSES,
}


def schema_problems(request: dict) -> list[str]:
    """What makes ``request`` not a SubmittedJob (empty: it is one)."""
    problems = [f"{key} is missing" for key in SUBMITTED_JOB_REQUIRED if key not in request]
    for key, value in request.items():
        if key not in SUBMITTED_JOB_FIELDS:
            problems.append(f"{key} is not a field of SubmittedJob")
        elif not SUBMITTED_JOB_FIELDS[key](value):
            problems.append(f"{key}={value!r} has the wrong type")
    return problems


def test_the_checker_sees_what_is_not_a_submitted_job():
    assert schema_problems({"name": "x", "type": "t", "priority": "50", "extra": 1}) == [
        "submitter_platform is missing", "priority='50' has the wrong type",
        "extra is not a field of SubmittedJob",
    ]  # fmt: skip


def _request(tmp_path, *extra: str) -> dict:
    inputs = [str(tmp_path / f"take{i}.bvh") for i in range(10)]
    return flamenco.job_request(flamenco._arguments(
        [*inputs, "--manager", "http://manager:8080", "--out", str(tmp_path / "results"),
         "--project", str(ROOT), *extra]
    ))  # fmt: skip


def test_the_request_is_a_submitted_job(tmp_path):
    request = _request(tmp_path, "--horizon", "2", "--no-render", "--chunk-size", "3",
                       "--worker-tag", "blender-5")  # fmt: skip
    assert schema_problems(request) == []
    assert request["type"] == "motion-continuation" and request["priority"] == 50
    assert request["settings"]["horizon"] == 2.0 and request["settings"]["no_render"] is True
    assert "model" not in request["settings"]  # left to the job type's default
    assert request["settings"]["inputs"].splitlines()[0] == str(tmp_path / "take0.bvh")


def _in_the_job_type(expression: str):
    """``expression`` of the job type loaded in the test's stand-in of Flamenco's job
    compiler (``jobType``), evaluated by node; -> its value."""
    node = shutil.which("node")
    if node is None:
        pytest.skip("node is not installed: the job type is JavaScript")
    standin = ROOT / "tests" / "flamenco" / "job_compiler_standin.mjs"
    script = (f"import({json.dumps(str(standin))}).then(m => {{ const jobType = "
              f"m.loadJobType({json.dumps(str(JOB_TYPE_SCRIPT))}); "
              f"console.log(JSON.stringify({expression})); }})")  # fmt: skip
    run = subprocess.run([node, "-e", script], capture_output=True, text=True, check=True)
    return json.loads(run.stdout)


def test_every_setting_sent_is_one_the_job_type_declares_with_its_type(tmp_path):
    declared = {s["key"]: s["type"] for s in _in_the_job_type("jobType.JOB_TYPE.settings")}
    types = {"string": str, "int32": int, "float": (int, float), "bool": bool}
    request = _request(tmp_path, "--cut", "120", "--cut-fraction", "0.5", "--horizon", "2",
                       "--model", "cha", "--variations", "2", "--engine", "eevee", "--size",
                       "640x480", "--no-render", "--chunk-size", "3")  # fmt: skip
    assert set(request["settings"]) == set(declared)  # every setting can be sent
    for key, value in request["settings"].items():
        assert isinstance(value, types[declared[key]]), (key, value)


def test_submitting_posts_the_job_to_the_managers_jobs_endpoint(tmp_path, capsys):
    received = {}

    class Manager(BaseHTTPRequestHandler):
        def do_POST(self):  # noqa: N802 (the name http.server calls)
            received["path"] = self.path
            received["type"] = self.headers["Content-Type"]
            received["body"] = json.loads(self.rfile.read(int(self.headers["Content-Length"])))
            answer = json.dumps({**received["body"], "id": "job-1"}).encode()
            self.send_response(200)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(answer)))
            self.end_headers()
            self.wfile.write(answer)

        def log_message(self, *args):
            pass

    server = HTTPServer(("127.0.0.1", 0), Manager)
    threading.Thread(target=server.handle_request, daemon=True).start()
    manager = f"http://127.0.0.1:{server.server_port}"
    inputs = [str(tmp_path / "walk.bvh")]
    assert flamenco.main([*inputs, "--manager", manager, "--out", str(tmp_path / "r"),
                          "--project", str(ROOT)]) == 0  # fmt: skip
    server.server_close()
    assert received["path"] == "/api/v3/jobs" and received["type"] == "application/json"
    assert schema_problems(received["body"]) == []
    assert "submitted job job-1" in capsys.readouterr().out


def test_an_unreachable_manager_is_one_clear_line(tmp_path, capsys):
    server = HTTPServer(("127.0.0.1", 0), BaseHTTPRequestHandler)
    port = server.server_port
    server.server_close()  # nothing listens there now
    assert flamenco.main([str(tmp_path / "a.bvh"), "--manager", f"http://127.0.0.1:{port}",
                          "--out", str(tmp_path), "--project", str(ROOT)]) == 1  # fmt: skip
    assert "cannot reach the Manager" in capsys.readouterr().err


def test_the_compiled_commands_are_ones_the_batch_accepts(tmp_path):
    """Submit request -> the job type's tasks -> each command's batch arguments, read by
    the batch's own parser."""
    pytest.importorskip("bpy")
    from motion_cli import batch

    request = _request(tmp_path, "--horizon", "2", "--model", "cha", "--chunk-size", "4")
    tasks = _in_the_job_type(f"jobType.compile({json.dumps(request['settings'])})")
    assert [t["name"] for t in tasks] == ["continue-1-4", "continue-5-8", "continue-9-10", "merge"]
    for task in tasks:
        command = task["commands"][0]["parameters"]["args"]
        assert command[3] == str(ROOT / "motion_cli" / "batch.py")
        args = batch._arguments(command[command.index("--") + 1 :])
        assert [str(p) for p in args.inputs] == request["settings"]["inputs"].splitlines()
        assert args.out == tmp_path / "results" and args.horizon == 2.0 and args.model == "cha"
    assert batch._arguments(tasks[1]["commands"][0]["parameters"]["args"][5:]).only == slice(4, 8)
    assert batch._arguments(tasks[-1]["commands"][0]["parameters"]["args"][5:]).merge
