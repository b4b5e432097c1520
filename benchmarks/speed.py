"""Issue 28's figures, each as a ratio to its baseline measured in the same run (a script,
not a test).

    .venv/bin/python benchmarks/speed.py [--repeats 10] [--sections runtime,core,operator,batch]
        [--demo]

Sections:

* runtime: every shipped model's 1 s prediction (batch 1, one thread) against
  onnxruntime running the same torch graph exported to ONNX (the ``bench`` extra:
  ``pip install -e '.[bench]'``; skipped where it is not installed), and the
  runtime's achieved GFLOP/s against a large sgemm's in the same process.
* core: the core call (``continuation.continue_motion``, the add-on's default path)
  at 1, 4 and 10 s on a take that repeats (the generated walk) and on one that does
  not (4 s of H3.6M's phoning, where the data set is present: ``MOTION_DATA``),
  against the bare predictor's prediction of the same rows.
* operator: Continue Motion, warm, DGCN, 1 s on the generated 32-bone rig against the
  core call on the same rows.
* batch: ``motion_cli.batch`` on one BVH without rendering (1 s) against a fresh
  process that imports bpy and the BVH; then its time and peak memory at 10 and
  60 s horizons on a 70 s BVH (so the truth covers the horizon).
* ``--demo``: ``python -m motion_cli.demo`` against the 45 s target and against
  itself without rendering (takes a minute or more).

In-process figures are the minimum over ``--repeats`` of process CPU time (one
thread: ``OMP_NUM_THREADS=1`` is set before numpy loads), so a busy shared machine
moves them less than wall time; subprocesses report their CPU time (all their
threads) and their own peak resident memory. Compare the ratios, not the absolute
figures, across machines.
"""

from __future__ import annotations

import argparse
import io
import os
import resource
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # the checkout's packages, whichever folder runs this

import numpy as np  # noqa: E402

from motion_core import continuation, runtime  # noqa: E402
from motion_core.retarget import CanonicalMotion  # noqa: E402
from motion_core.root_motion import rows_to_absolute  # noqa: E402
from motion_core.sample_takes import walk_cycle  # noqa: E402
from motion_core.skeleton import H36M  # noqa: E402

TARGETS = {  # issue 28's "Done when", as ratios (or seconds, or MB)
    "onnxruntime": 1.2, "core": 4.0, "batch": 1.5, "cha_ms": 20.0, "operator_ms": 100.0,
    "peak_mb": 700.0, "demo_s": 45.0,
}
CORE_HORIZONS_S = (1.0, 4.0, 10.0)
PREDICTED_ROWS = 25  # the runtime figures' prediction: 1 s of H3.6M (the CMU models alike)
BATCH_HORIZONS_S = (10.0, 60.0)


def cpu_time(fn, repeats: int) -> float:
    """The least process CPU time of ``repeats`` calls after a warm one, in seconds."""
    fn()
    best = float("inf")
    for _ in range(repeats):
        start = time.process_time()
        fn()
        best = min(best, time.process_time() - start)
    return best


def paired_cpu_times(first, second, repeats: int) -> tuple[float, float]:
    """The least process CPU time of each of two functions, called in turn so that a
    change in the machine's load falls on both, in seconds."""
    first(), second()
    best = [float("inf"), float("inf")]
    for _ in range(repeats):
        for i, fn in enumerate((first, second)):
            start = time.process_time()
            fn()
            best[i] = min(best[i], time.process_time() - start)
    return best[0], best[1]


def row(figure: str, value: str, baseline: str, ratio: float | None, target: str = "") -> None:
    shown = "" if ratio is None else f"{ratio:7.2f}"
    print(f"  {figure:<44} {value:>12} {baseline:>12} {shown:>7}  {target}")


def header(title: str) -> None:
    print(f"\n{title}")
    print(f"  {'figure':<44} {'value':>12} {'baseline':>12} {'ratio':>7}  target")


# ---- runtime ------------------------------------------------------------------------
def sgemm_gflops(repeats: int) -> float:
    a = np.random.default_rng(0).random((1024, 1024), dtype=np.float32)
    return 2 * 1024**3 / cpu_time(lambda: a @ a, repeats) / 1e9


def _onnx_session(weights, model):
    """An onnxruntime session (one thread) of the torch graph the runtime replays
    for one pass, and a function running it on (B, T, W) rows; None without onnx."""
    try:
        import onnxruntime
        import torch
    except ImportError:
        return None

    class OnePass(torch.nn.Module):
        def __init__(self):
            super().__init__()
            self.model = model

        def forward(self, x):
            if weights.model == "cha":
                return self.model(x, runtime.CHA_CHAIN_FRAMES)
            return self.model.predict(x)

    if weights.model == "cha":
        example = torch.zeros(1, weights.config["observed_frames"], len(weights.used_dims))
    else:
        example = torch.zeros(1, model.input_frames, model.nodes)
    buffer = io.BytesIO()
    with warnings.catch_warnings():  # the tracer's notes on the models' shape checks
        warnings.simplefilter("ignore")
        torch.onnx.export(OnePass().eval(), (example,), buffer, dynamo=False, opset_version=17)
    options = onnxruntime.SessionOptions()
    options.intra_op_num_threads = options.inter_op_num_threads = 1
    session = onnxruntime.InferenceSession(buffer.getvalue(), options,
                                           providers=["CPUExecutionProvider"])
    name = session.get_inputs()[0].name
    return lambda x: session.run(None, {name: x})[0], example.numpy()


def runtime_section(repeats: int) -> None:
    from motion_core.runtime.weights import load_weights

    peak = sgemm_gflops(repeats)
    header(f"runtime: {PREDICTED_ROWS} rows, batch 1, one thread "
           f"(sgemm 1024^3 in this process: {peak:.0f} GFLOP/s)")
    try:
        import torch

        from motion_core.export import torch_model_from_weights
        torch.set_num_threads(1)
    except ImportError:
        torch = None
    for name in sorted(runtime.available()):
        if name in ("zero-velocity", "constant-velocity"):
            continue
        weights = load_weights(runtime.SHIPPED_WEIGHTS / f"{name}.npz")
        predictor = runtime.from_weights(weights)
        width = H36M.frame_width if weights.skeleton == "h36m" else 117
        observed = np.random.default_rng(0).normal(scale=0.1, size=(1, 50, width))
        numpy_s = cpu_time(lambda p=predictor, o=observed: p.predict(o, PREDICTED_ROWS), repeats)
        value = f"{numpy_s * 1e3:.1f} ms"
        if weights.model == "cha":
            row(f"{name} numpy runtime", value, f"{TARGETS['cha_ms']:.0f} ms",
                numpy_s * 1e3 / TARGETS["cha_ms"], "<= 1 (H3.6M, one thread)")
        if torch is None:
            row(f"{name} numpy runtime", value, "", None, "(torch absent: no reference)")
            continue
        model = torch_model_from_weights(weights).eval()
        session = _onnx_session(weights, model)
        if session is None:
            row(f"{name} numpy runtime", value, "", None, "(onnxruntime absent)")
            continue
        run_onnx, example = session
        passes = 1 if weights.model == "cha" else -(-PREDICTED_ROWS // model.output_frames)
        x = model_input(weights, observed)
        graph = predictor_graph(weights)
        graph_s, onnx_s = (passes * t for t in paired_cpu_times(
            lambda g=graph, x=x: g(x), lambda f=run_onnx, x=x: f(x), repeats))
        difference = np.abs(graph(x) - run_onnx(x)).max()  # the same graph, so float rounding
        row(f"{name} graph, numpy / onnxruntime", f"{graph_s * 1e3:.2f} ms",
            f"{onnx_s * 1e3:.2f} ms", graph_s / onnx_s,
            f"<= {TARGETS['onnxruntime']} (outputs within {difference:.0e})")
        row(f"{name} predict (checks, chaining) / graph", value, f"{graph_s * 1e3:.2f} ms",
            numpy_s / graph_s)


def model_input(weights, observed: np.ndarray) -> np.ndarray:
    """What the runtime's first pass feeds its model from ``observed`` (1, T, W) rows."""
    from motion_core.kinematics import forward_kinematics
    from motion_core.skeleton import get_skeleton

    skeleton = get_skeleton(weights.skeleton)
    if weights.model == "cha":
        history = weights.config["observed_frames"]
        rows = (observed[:, -history:] - weights.mean) / weights.std
        return rows[..., weights.used_dims].astype(np.float32)
    history = weights.config["input_frames"]
    if weights.space == "3d":
        positions = forward_kinematics(observed[:, -history:], skeleton, zero_root=True)
        joints = positions[:, :, skeleton.joints_3d]
        return joints.reshape(joints.shape[:2] + (-1,)).astype(np.float32)
    return observed[:, -history:][..., skeleton.joint_dims].astype(np.float32)


def predictor_graph(weights):
    """The numpy model the predictor runs, called as the ONNX graph is: (B, T, C) -> out."""
    from motion_core.runtime.cha import CHARuntime
    from motion_core.runtime.dgcn import DGCNRuntime

    if weights.model == "cha":
        model = CHARuntime(weights.config, weights.params)
        return lambda x: model(x, runtime.CHA_CHAIN_FRAMES)
    return DGCNRuntime(weights.config, weights.params)


# ---- the core call --------------------------------------------------------------------
def takes() -> dict[str, CanonicalMotion]:
    """A take that repeats and, with the data set, one that does not: 4 s of absolute
    H3.6M rows at 25 Hz each."""
    walk = rows_to_absolute(walk_cycle(H36M, 4.0), H36M)
    out = {"repeating (walk)": CanonicalMotion.from_frames(walk, H36M, 25.0)}
    try:
        from motion_core import datasets

        root = datasets.resolve_data_root(None)
        take = datasets.load_take(datasets.h36m_take(datasets.H36M_TEST_SUBJECT,
                                                     "phoning", 1), root)
        out["not repeating (phoning)"] = CanonicalMotion.from_frames(
            rows_to_absolute(take[200:300], H36M), H36M, 25.0)
    except datasets.MissingDataError:
        print("  (no H3.6M data set: set MOTION_DATA for the take that does not repeat)")
    return out


def core_section(repeats: int, model: str) -> None:
    predictor = continuation.resolve_predictor(model, "h36m")
    header(f"core call (continue_motion) against the bare predictor, {predictor.name}")
    for label, history in takes().items():
        for seconds in CORE_HORIZONS_S:
            horizon = int(round(seconds * 25))
            rows = history.frames[None, -predictor.min_history:]
            bare, core = paired_cpu_times(
                lambda h=horizon, r=rows: predictor.predict(r, h),
                lambda h=horizon, m=history: continuation.continue_motion(m, predictor, h),
                max(1, repeats // 2))
            row(f"{label}, {seconds:g} s", f"{core * 1e3:.1f} ms", f"{bare * 1e3:.1f} ms",
                core / bare, f"<= {TARGETS['core']}")


# ---- the operator ----------------------------------------------------------------------
OPERATOR = """
import sys, time
sys.path.insert(0, {root!r})
import bpy
import blender_addon
from motion_core import continuation
from motion_core.motion import CanonicalMotion
from motion_core.root_motion import rows_to_absolute
from motion_core.sample_takes import walk_cycle
from motion_core.skeleton import H36M
from sample_rigs.rigs import build_rig, key_take
bpy.ops.wm.read_factory_settings(use_empty=True)
blender_addon.register()
scene = bpy.context.scene
scene.render.fps = 25
obj = build_rig("h36m", name="Walker")
frames = rows_to_absolute(walk_cycle(H36M, 4.0), H36M)
key_take(obj, frames, action_name="walk")
bpy.context.view_layer.objects.active = obj
scene.motion_continuation.model, scene.motion_continuation.horizon = {model!r}, 1.0
scene.frame_set(63)
def best(fn, n):
    fn()
    out = float("inf")
    for _ in range(n):
        start = time.process_time(); fn(); out = min(out, time.process_time() - start)
    return out
operator = best(lambda: bpy.ops.motion.continue_motion(), {repeats})
predictor = continuation.resolve_predictor({model!r}, "h36m")
history = CanonicalMotion.from_frames(frames[:63], H36M, 25.0)
core = best(lambda: continuation.continue_motion(history, predictor, 25), {repeats})
print("RESULT", len(obj.pose.bones), operator, core)
"""


def operator_section(repeats: int, model: str) -> None:
    script = OPERATOR.format(root=str(ROOT), model=model, repeats=repeats)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=900)
    result = [line for line in done.stdout.splitlines() if line.startswith("RESULT")]
    header("operator, warm (Continue Motion in Blender)")
    if not result:
        print(done.stderr[-2000:])
        return
    bones, operator, core = result[0].split()[1:]
    row(f"Continue Motion, {bones} bones, {model}, 1 s", f"{float(operator) * 1e3:.1f} ms",
        f"{float(core) * 1e3:.1f} ms", float(operator) / float(core),
        f"<= {TARGETS['operator_ms']:.0f} ms (baseline: the core call)")


# ---- the batch -------------------------------------------------------------------------
# Run in the measured process: its own peak resident memory (VmHWM, which starts
# afresh at exec, unlike the rusage peak that keeps the forking parent's) to a file.
PEAK_REPORT = """
import atexit, sys
def _report_peak(path=sys.argv.pop(1)):
    status = open("/proc/self/status").read().split("VmHWM:")[1]
    open(path, "w").write(status.split()[0])
atexit.register(_report_peak)
"""


def measured_run(module_or_code: list[str]) -> tuple[float, float, int]:
    """Run ``python -m MODULE ARGS`` (``["-m", MODULE, *ARGS]``) or ``python -c CODE``
    (``["-c", CODE]``); -> (its CPU seconds, its peak resident MB, exit status)."""
    with tempfile.NamedTemporaryFile("r", suffix=".peak") as peak:
        if module_or_code[0] == "-m":
            module, *rest = module_or_code[1:]
            code = (PEAK_REPORT + "import runpy\n"
                    f"sys.argv = [{module!r}, *sys.argv[1:]]\n"
                    f"runpy.run_module({module!r}, run_name='__main__', alter_sys=True)\n")
        else:
            code, rest = PEAK_REPORT + module_or_code[1], []
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        done = subprocess.run([sys.executable, "-c", code, peak.name, *rest], cwd=ROOT,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        reported = peak.read().strip()
    cpu = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
    return cpu, int(reported) / 1024 if reported else float("nan"), done.returncode


def _write_walk_bvh(path: Path, seconds: float) -> Path:
    """The generated walk, ``seconds`` long at 25 fps, as a BVH file."""
    from sample_rigs.bvh import write_bvh

    write_bvh(path, rows_to_absolute(walk_cycle(H36M, seconds), H36M), H36M)
    return path


def batch_section(model: str, horizons: tuple[float, ...]) -> None:
    header("batch, one BVH, no render")
    with tempfile.TemporaryDirectory(prefix="speed_batch_") as folder:
        folder = Path(folder)
        short = _write_walk_bvh(folder / "walk.bvh", 6.0)
        imported = f"import bpy\nbpy.ops.import_anim.bvh(filepath={str(short)!r})\n"
        base, base_mb, _ = min(measured_run(["-c", imported]) for _ in range(2))
        batch = ["-m", "motion_cli.batch", "--model", model, "--no-render"]
        cpu, peak, code = min(measured_run(batch + [str(short), "--out", str(folder / "one"),
                                                     "--horizon", "1"]) for _ in range(2))
        row("1 s (CPU) / bpy import + BVH import", f"{cpu:.2f} s", f"{base:.2f} s",
            cpu / base, f"<= {TARGETS['batch']}" + ("" if code == 0 else f" (exit {code})"))
        row("1 s peak memory / bpy + BVH import's", f"{peak:.0f} MB", f"{base_mb:.0f} MB",
            peak / base_mb, f"< {TARGETS['peak_mb']:.0f} MB")
        long = _write_walk_bvh(folder / "long_walk.bvh", 70.0)
        for seconds in horizons:
            cpu_h, peak_h, code = measured_run(batch + [
                str(long), "--out", str(folder / f"h{seconds:g}"), "--horizon", f"{seconds:g}",
                "--cut", str(6 * 25)])
            failed = "" if code == 0 else f" (exit {code})"
            row(f"{seconds:g} s horizon (CPU) / 1 s", f"{cpu_h:.2f} s", f"{cpu:.2f} s",
                cpu_h / cpu, failed)
            row(f"{seconds:g} s horizon peak memory", f"{peak_h:.0f} MB",
                f"{TARGETS['peak_mb']:.0f} MB", peak_h / TARGETS["peak_mb"], "< 1")


def demo_section() -> None:
    header("make demo (python -m motion_cli.demo)")
    with tempfile.TemporaryDirectory(prefix="speed_demo_") as folder:
        demo = ["-m", "motion_cli.demo", "--out", folder]
        bare, _, _ = measured_run(demo + ["--no-render"])
        cpu, peak, code = measured_run(demo)
    row("demo (CPU) / 45 s", f"{cpu:.1f} s", f"{TARGETS['demo_s']:.0f} s",
        cpu / TARGETS["demo_s"], "< 1" + ("" if code == 0 else f" (exit {code})"))
    row("demo / demo without rendering", f"{cpu:.1f} s", f"{bare:.1f} s", cpu / bare)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=10)
    parser.add_argument("--sections", default="runtime,core,operator,batch")
    parser.add_argument("--model", default="dgcn")
    parser.add_argument("--demo", action="store_true")
    parser.add_argument("--batch-horizons", default=",".join(f"{s:g}" for s in BATCH_HORIZONS_S),
                        help="the batch's long horizons, seconds (default %(default)s)")
    args = parser.parse_args()
    sections = set(args.sections.split(","))
    print(f"numpy {np.__version__}, OMP_NUM_THREADS={os.environ['OMP_NUM_THREADS']}, "
          f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    if "runtime" in sections:
        runtime_section(args.repeats)
    if "core" in sections:
        core_section(args.repeats, args.model)
    if "operator" in sections:
        operator_section(args.repeats, args.model)
    if "batch" in sections:
        batch_section(args.model, tuple(map(float, args.batch_horizons.split(","))))
    if args.demo:
        demo_section()


if __name__ == "__main__":
    main()
