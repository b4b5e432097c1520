"""Long continuations on the real-take corpus: long_horizon.py's table, through the add-on.

    .venv/bin/python benchmarks/long_horizon_takes.py [--model dgcn] [--skeleton h36m]
        [--takes ID...] [--cuts 3] [--out benchmarks/results/long_horizon]

The takes are the humanoid ones of ``benchmarks/corpus/manifest.json`` (files in
``corpus/``, loaded as ``benchmarks/real_takes.py`` loads them). A cut needs the
add-on's ``TUNING.history_seconds`` of the take before it and ``MIN_TRUTH_S`` after it;
``--cuts`` cuts are spread from the first such frame to the last that leaves 10 s
of the take after it, or on a shorter take 2 s. At each cut the history is what
the add-on reads (``session.prepare``: rows at the model's rate, the last at the
cut; up to 4 s where the take has them, the table's "observed" is its last 2 s)
and the truth is the original action read the same way (``rig.read_motion``) at
the instants of the rows after the cut, up to the take's last key.

Predictors, each the add-on's own continuation (``session.predict_steps``, the
root continued as the add-on does): zero-velocity (its baseline: the last pose
held), the model alone (``long_method="model"``, no check on the take) with its
drift removed, as the add-on does, and kept, ``history-if-periodic`` (the model
alone, checked on the take, where the take does not repeat), and the add-on's
default (``history``). Each is
asked for 4 s at every cut, and for 10 s at the cuts with more than 4 s of the
take after them. long_horizon.py's functions score both horizons in canonical
forward kinematics, root zeroed, on the joints the rig maps (the add-on keys no
others). Writes ``long_horizon_corpus.md`` and ``.json``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import defaultdict
from dataclasses import dataclass, replace
from functools import partial
from pathlib import Path

import bpy
import numpy as np
from long_horizon import Scores, TakeWindows, markdown, parse_windows, score_take, summarise
from real_takes import CORPUS, chosen_takes  # (and puts the checkout first on sys.path)

from blender_addon import actions, rig, session
from motion_cli.batch import load_input
from motion_core.continuation import (
    DEFAULT_SKELETON,
    ContinuationError,
    ContinuationSettings,
    run_steps,
)
from motion_core.motion import CanonicalMotion
from motion_core.recipe import OWN_CYCLE
from motion_core.root_motion import absolute_to_rows
from motion_core.skeleton import get_skeleton
from motion_core.tuning import TUNING

SHORT_S, LONG_S = 4.0, 10.0  # the horizons
WINDOWS = {SHORT_S: "0-1,1-2,2-4", LONG_S: "0-1,1-2,2-4,4-10"}
MIN_TRUTH_S = 2.0  # the least of the take a cut leaves after it


@dataclass
class Cut:
    """One cut, every row in the data set's root coding: the last ``TUNING.history_seconds``
    of the history (T, W), the truth (H, W) padded with its last row past ``truth_rows``,
    each predictor's (H, W), the method the add-on says made each (for the record) and
    what each played on after the model's lead."""

    observed: np.ndarray
    future: np.ndarray
    truth_rows: int
    predictions: dict[str, np.ndarray]
    methods: dict[str, str]
    played_on: dict[str, str]  # recipe.Recipe.plays_on of each
    joints: np.ndarray  # the canonical joints the rig maps
    rate_hz: float
    history_s: float  # what the add-on read before the cut (it reads more where there is)

    @property
    def handed_over(self) -> bool:
        """Whether a continuation (the default's) went on with the take's own cycle."""
        return OWN_CYCLE in self.played_on.values()


def predictor_settings(model: str, skeleton: str) -> dict[str, ContinuationSettings]:
    """Label -> each predictor's add-on settings (the cut and horizon are set per run);
    ``{model}`` in a label stands for the predictor's name."""
    return {
        "zero-velocity": ContinuationSettings(
            model="zero-velocity", skeleton=skeleton, long_method="model"
        ),
        "{model}": ContinuationSettings(
            model=model, skeleton=skeleton, long_method="model", self_check=False
        ),
        "{model} (drift kept)": ContinuationSettings(
            model=model, skeleton=skeleton, long_method="model", remove_drift=False,
            self_check=False,
        ),
        "{model} → history if periodic (the default before)": ContinuationSettings(
            model=model, skeleton=skeleton, long_method="history-if-periodic"
        ),
        "{model}: the add-on's default": ContinuationSettings(model=model, skeleton=skeleton),
    }


def cut_frames(start: float, end: float, fps: float, count: int) -> np.ndarray:
    """``count`` cuts from the first frame with ``TUNING.history_seconds`` of the take before it
    to the last leaving 10 s after it, or on a shorter take ``MIN_TRUTH_S``; duplicates
    dropped. Raises ValueError for a take too short for any cut."""
    first = np.ceil(start + TUNING.history_seconds * fps)
    tails = [s for s in (LONG_S, MIN_TRUTH_S) if np.floor(end - s * fps) >= first]
    if not tails:
        raise ValueError(
            f"too short: {(end - start) / fps:.2f} s, and a cut needs {TUNING.history_seconds:g} s "
            f"before it and {MIN_TRUTH_S:g} s after"
        )
    last = np.floor(end - tails[0] * fps)
    return np.unique(np.round(np.linspace(first, last, count)).astype(int))


def rows_after(history: CanonicalMotion, following: CanonicalMotion, skeleton) -> np.ndarray:
    """Canonical motion that follows the history (both absolute root) -> its rows in the
    data set's root coding, continuing the history's. -> (len(following), W)"""
    frames = np.concatenate([history.frames, following.frames])
    return absolute_to_rows(frames, skeleton)[len(history) :]


def continue_cut(obj, scene, cut: int, horizon_s: float, settings: dict) -> Cut:
    """Every predictor's continuation of one cut and the truth, all through the add-on."""
    predictions, methods, played_on, rates = {}, {}, {}, set()
    for label, template in settings.items():
        plan = session.prepare(
            obj, scene, replace(template, cut_frame=cut, horizon_seconds=horizon_s)
        )
        (continuation,) = run_steps(session.predict_steps(plan))
        after_cut = continuation.motion[1:]
        name = label.format(model=plan.predictor.name)
        predictions[name] = rows_after(plan.history, after_cut, plan.binding.skeleton)
        methods[name] = continuation.method
        played_on[name] = continuation.recipe.plays_on
        rates.add(plan.clock.rate_hz)
    if len(rates) > 1:
        raise ValueError(f"the predictors run at different rates ({sorted(rates)} Hz)")
    instants = plan.clock.row_instants(cut, plan.horizon)
    instants = instants[instants <= plan.end_frame + 1e-6]
    with session.playing(obj, plan.source):
        truth = rig.read_motion(obj, plan.binding, instants, plan.clock.rate_hz, scene)
    future = rows_after(plan.history, truth, plan.binding.skeleton)
    observed = absolute_to_rows(plan.history.frames, plan.binding.skeleton)
    return Cut(
        observed[-plan.clock.rows_in(TUNING.history_seconds) :],
        future[np.minimum(np.arange(plan.horizon), len(future) - 1)],
        len(future),
        predictions,
        methods,
        played_on,
        np.flatnonzero(plan.binding.mapped),
        plan.clock.rate_hz,
        plan.clock.seconds(len(plan.history) - 1),
    )


def continue_take(take: dict, settings: dict, cut_count: int) -> tuple[dict, list[dict]]:
    """Load one take and continue it at its cuts -> (horizon -> its Cuts, a record of
    each cut). Raises ContinuationError, ValueError or FileNotFoundError."""
    path = CORPUS / f"{take['id']}.{take['format']}"
    if not path.is_file():
        raise FileNotFoundError(f"{path} is missing: run benchmarks/corpus/build.py")
    obj = load_input(path)
    scene = bpy.context.scene
    fps = rig.scene_fps(scene)
    start, end = actions.frame_range(obj.animation_data.action)
    cuts, records = defaultdict(list), []
    for cut in cut_frames(start, end, fps, cut_count):
        after_s = (end - cut) / fps
        record = {"cut_frame": int(cut), "cut_s": round((cut - start) / fps, 3)}
        record["take_after_cut_s"] = round(after_s, 3)
        for horizon in (SHORT_S, LONG_S):
            if horizon == LONG_S and after_s <= SHORT_S + 1e-6:
                continue
            cuts[horizon].append(continue_cut(obj, scene, int(cut), horizon, settings))
            record[f"methods_{horizon:g}s"] = cuts[horizon][-1].methods
        record["history_s"] = round(cuts[SHORT_S][-1].history_s, 3)
        record["mapped_joints"] = len(cuts[SHORT_S][-1].joints)
        records.append(record)
    return cuts, records


def take_label(take: dict) -> str:
    """The per-take table's label; it starts with the action, as long_horizon.py's gait
    test (walking, running) reads it."""
    return f"{take['action'].split(' (')[0]}: {take['id']}"


def stacked(label: str, cuts: list[Cut]) -> tuple[TakeWindows, dict[str, np.ndarray]]:
    """One take's cuts -> long_horizon.py's windows (N, ...) and predictions (N, H, W)."""
    windows = TakeWindows(
        label,
        np.stack([c.observed for c in cuts]),
        np.stack([c.future for c in cuts]),
        np.array([c.truth_rows for c in cuts]),
    )
    names = cuts[0].predictions
    return windows, {name: np.stack([c.predictions[name] for c in cuts]) for name in names}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--model", default="dgcn", help="a model the add-on knows")
    parser.add_argument(
        "--skeleton", default=DEFAULT_SKELETON, help="h36m or cmu (one table, one rate)"
    )
    parser.add_argument("--takes", nargs="+", help="only these take ids (default: all)")
    parser.add_argument("--cuts", type=int, default=3, help="cuts per take (default 3)")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/long_horizon"))
    args = parser.parse_args(argv)
    takes = chosen_takes(parser, args)
    settings = predictor_settings(args.model, args.skeleton)
    by_horizon = defaultdict(list)  # horizon -> (label, Cuts) per take
    records, not_evaluated = {}, []
    started = time.perf_counter()
    for take in takes:
        if not take["humanoid"]:
            not_evaluated.append(f"{take['id']} (not humanoid)")
            continue
        try:
            cuts, records[take["id"]] = continue_take(take, settings, args.cuts)
        except (ContinuationError, ValueError, FileNotFoundError) as error:
            message = str(error).split(". ")[0].replace("|", "/")
            not_evaluated.append(f"{take['id']} ({message})")
            print(f"{take['id']}: {message}", file=sys.stderr, flush=True)
            continue
        for horizon, horizon_cuts in cuts.items():
            by_horizon[horizon].append((take_label(take), horizon_cuts))
        elapsed = time.perf_counter() - started
        counts = ", ".join(f"{len(c)} at {h:g} s" for h, c in cuts.items())
        print(f"{take['id']}: {counts} cuts, {elapsed:.0f} s", file=sys.stderr, flush=True)
    if not by_horizon:
        raise SystemExit("no take could be continued: " + "; ".join(not_evaluated))
    skeleton = get_skeleton(args.skeleton)
    texts, results = [], {}
    for horizon in sorted(by_horizon):  # no 10 s runs where every take is short
        spans = parse_windows(WINDOWS[horizon])
        first = by_horizon[horizon][0][1][0]
        rate, horizon_rows = first.rate_hz, len(first.future)
        scores = defaultdict(partial(Scores, horizon_rows))
        for label, cuts in by_horizon[horizon]:
            windows, predictions = stacked(label, cuts)
            score_take(windows, predictions, skeleton, rate, scores, cuts[0].joints)
        summaries = {name: summarise(s, rate, spans) for name, s in scores.items()}
        all_cuts = [c for _, cuts in by_horizon[horizon] for c in cuts]
        settings_text = (
            f"{len(by_horizon[horizon])} takes, {len(all_cuts)} cuts; observed "
            f"{TUNING.history_seconds:g} s ({len(first.observed)} rows at {rate:g} Hz), predicted "
            f"{horizon:g} s ({horizon_rows} rows) by the add-on, scored on the joints each rig "
            f"maps; the default handed over to the take's own cycle at "
            f"{sum(c.handed_over for c in all_cuts)} of {len(all_cuts)} cuts"
        )
        title = f"real-take corpus, {horizon:g} s"
        texts.append(
            markdown(title, summaries, spans, settings_text, horizon, [], grouped_by="take")
        )
        results[f"{horizon:g}s"] = {
            "settings": settings_text,
            "windows_s": spans,
            "takes": [label for label, _ in by_horizon[horizon]],
            "predictors": summaries,
        }
    if not_evaluated:
        texts.append("Not evaluated: " + ", ".join(not_evaluated) + "\n")
    text = "\n".join(texts)
    args.out.mkdir(parents=True, exist_ok=True)
    stem = args.out / "long_horizon_corpus"
    stem.with_suffix(".md").write_text(text)
    output = {
        "model": args.model,
        "skeleton": args.skeleton,
        "cuts_per_take": args.cuts,
        "not_evaluated": not_evaluated,
        "takes": records,
        "horizons": results,
    }
    stem.with_suffix(".json").write_text(json.dumps(output) + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
