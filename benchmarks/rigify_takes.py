"""Real takes keyed on a Rigify rig's controls, continued there and on a plain rig (a script).

    .venv/bin/python benchmarks/rigify_takes.py [--takes ID...] [--cuts N] [--model NAME]

Each corpus take (``benchmarks/corpus/manifest.json``, rebuilt into ``corpus/``) is
loaded as the batch loads it and read on the h36m skeleton at every frame; that motion
is keyed on the controls of a Rigify rig generated from Blender's Human metarig
(:mod:`sample_rigs.rigify`: FK legs, then IK legs). The take as Rigify's deform bones
play it is keyed on a plain generated rig too, so both rigs hold the same take. Each
rig is continued at ``--cuts`` cuts (35 % .. 80 % of the take) for 1 s and judged
against its own take after the cut, at every frame: the mean distance of the joints
Rigify maps, root-relative and in world space (mm of the canonical skeleton). The
table gives both rigs' errors and the ratio Rigify / plain.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import bpy  # noqa: E402
import numpy as np  # noqa: E402

from blender_addon import rig, session  # noqa: E402
from motion_cli.batch import load_input  # noqa: E402
from motion_core.continuation import ContinuationSettings  # noqa: E402
from motion_core.kinematics import forward_kinematics  # noqa: E402
from motion_core.skeleton import H36M  # noqa: E402
from sample_rigs.rigify import generate_rigify, key_control_take  # noqa: E402
from sample_rigs.rigs import build_rig, key_take  # noqa: E402

CORPUS = ROOT / "corpus"
HORIZON_SECONDS = 1.0
FIRST_CUT, LAST_CUT = 0.35, 0.8  # fractions of the take


def _errors(obj, binding, take, frames: np.ndarray, joints: np.ndarray):
    """(root-relative, world) mean joint distance (mm) of the continuation playing now
    against ``take``'s own motion at ``frames``."""
    predicted = rig.read_motion(obj, binding, frames, rig.scene_fps(bpy.context.scene))
    with session.playing(obj, take):
        truth = rig.read_motion(obj, binding, frames, rig.scene_fps(bpy.context.scene))
    out = []
    for zero_root in (True, False):
        a, b = (forward_kinematics(m.frames, H36M, zero_root)[:, joints]
                for m in (predicted, truth))
        out.append(float(np.linalg.norm(a - b, axis=-1).mean()))
    return out


def run_take(take_id: str, cuts: int, model: str, legs_ik: bool) -> dict:
    source = load_input(CORPUS / f"{take_id}.bvh")
    scene = bpy.context.scene
    start, end = (int(round(f)) for f in source.animation_data.action.frame_range)
    frames = np.arange(start, end + 1)
    fps = rig.scene_fps(scene)
    motion = rig.read_motion(source, rig.bind(source, H36M), frames, fps)
    rigify = generate_rigify("Rigify")
    started = time.perf_counter()
    rigify_take = key_control_take(rigify, motion, legs_ik=legs_ik, start_frame=start)
    keyed_s = time.perf_counter() - started
    binding = rig.bind(rigify, H36M)
    plain = build_rig("h36m", name="Plain")
    plain_take = key_take(plain, rig.read_motion(rigify, binding, frames, fps).frames, start)
    plain_binding = rig.bind(plain, H36M)
    joints = np.flatnonzero(binding.mapped)
    after = int(round(HORIZON_SECONDS * fps))
    rows = {"rigify": [], "plain": []}
    seconds = []
    for fraction in np.linspace(FIRST_CUT, LAST_CUT, cuts):
        cut = int(round(start + fraction * (end - start)))
        frames_after = np.arange(cut + 1, min(cut + after, end) + 1)
        settings = ContinuationSettings(model=model, cut_frame=cut,
                                        horizon_seconds=HORIZON_SECONDS)
        for name, obj, b, take in (("rigify", rigify, binding, rigify_take),
                                   ("plain", plain, plain_binding, plain_take)):
            began = time.perf_counter()
            session.continue_armature(obj, scene, settings)
            if name == "rigify":
                seconds.append(time.perf_counter() - began)
            rows[name].append(_errors(obj, b, take, frames_after, joints))
            session.discard_continuation(obj)
    rigify_err, plain_err = (np.mean(rows[k], axis=0) for k in ("rigify", "plain"))
    return {"take": take_id, "legs": "IK" if legs_ik else "FK", "rigify": rigify_err,
            "plain": plain_err, "keyed_s": keyed_s, "continue_s": float(np.mean(seconds))}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--takes", nargs="+", default=["bandai_walk_happy", "bandai_dance"])
    parser.add_argument("--cuts", type=int, default=3)
    parser.add_argument("--model", default="dgcn")
    args = parser.parse_args(argv)
    print("| take | legs | root-relative Rigify / plain (mm) | ratio | world Rigify / plain "
          "(mm) | ratio | keying, continuing (s) |")
    print("|---|---|---|---|---|---|---|")
    for take_id in args.takes:
        for legs_ik in (False, True):
            r = run_take(take_id, args.cuts, args.model, legs_ik)
            (rel_r, world_r), (rel_p, world_p) = r["rigify"], r["plain"]
            print(f"| {take_id} | {r['legs']} | {rel_r:.1f} / {rel_p:.1f} | {rel_r / rel_p:.3f} "
                  f"| {world_r:.1f} / {world_p:.1f} | {world_r / world_p:.3f} | "
                  f"{r['keyed_s']:.1f}, {r['continue_s']:.1f} |", flush=True)


if __name__ == "__main__":
    main()
