"""World-space measures of a continuation against the take it continues.

Root-relative errors miss what an animator sees first: a body whose legs walk while
it stands, slides backwards or skates its planted feet. These measures read the
hips' and the feet's world-space paths, as Blender evaluates them, of the result
and of the original take, in Blender's world axes (Z up), lengths in the scene's
units; every length is reported over the rig's height, every speed in rig heights
per second, so rigs of any size and scale compare.

A cut's paths hold the cut's frame first, then one row per scene frame after it
(``1 + H`` rows); the truth's also hold ``P`` frames of history before the cut
(``P + 1 + H`` rows), from which the floor and the velocity baseline come.
"""

from __future__ import annotations

import numpy as np

# ---- tuned numbers (the lead moves them into motion_core/tuning.py) ----------------
# A foot this near the floor (in rig heights, 5 cm on a 1.7 m rig) is on it: a planted
# heel or ball sits within 1-3 cm of the lowest the take's feet reach.
CONTACT_HEIGHTS = 0.03
# The truth travelling less than this over the horizon (rig heights) has no heading:
# a body shifting its weight on the spot.
STILL_TRAVEL_HEIGHTS = 0.05
# A step backwards slower than this (rig heights per second, 3.4 cm/s on a 1.7 m
# rig) is a sway of the pelvis, not the body moving against its heading.
BACKWARD_SPEED_HEIGHTS = 0.02
BASELINE_SECONDS = 0.5  # the velocity baseline continues the hips' last half second
EARLY_SECONDS = 0.4  # travel is judged at 0.4 s and at 1 s after the cut
LATE_SECONDS = 1.0


def ground(points: np.ndarray) -> np.ndarray:
    """World points -> their ground-plane (x, y) part. (..., 3) -> (..., 2)."""
    return np.asarray(points, dtype=np.float64)[..., :2]


def travel_error(predicted: np.ndarray, truth: np.ndarray, row: int, height: float) -> float:
    """How far the predicted hips are from the truth's on the ground at ``row`` after the
    cut, over how far the truth travelled by then. (1 + H, 3), (1 + H, 3) -> ratio (NaN
    where the truth travels less than :data:`STILL_TRAVEL_HEIGHTS`: a ratio to next to
    nothing says nothing; :func:`travel_gap` still does)."""
    truth_travel = np.linalg.norm(ground(truth[row]) - ground(truth[0]))
    if truth_travel < STILL_TRAVEL_HEIGHTS * height:
        return float("nan")
    return float(np.linalg.norm(ground(predicted[row]) - ground(truth[row])) / truth_travel)


def travel_gap(predicted: np.ndarray, truth: np.ndarray, row: int, height: float) -> float:
    """The ground gap between the predicted hips and the truth's at ``row``, in rig heights.
    (1 + H, 3), (1 + H, 3) -> float."""
    return float(np.linalg.norm(ground(predicted[row]) - ground(truth[row])) / height)


def travel(path: np.ndarray, row: int, height: float) -> float:
    """Ground distance from the cut to ``row``, in rig heights. (1 + H, 3) -> float."""
    return float(np.linalg.norm(ground(path[row]) - ground(path[0])) / height)


def against_heading_share(
    predicted: np.ndarray, truth: np.ndarray, height: float, fps: float
) -> float:
    """Share of the frames after the cut on which the predicted hips step back against
    the truth's heading (its ground displacement over the horizon) faster than
    :data:`BACKWARD_SPEED_HEIGHTS`. (1 + H, 3), (1 + H, 3) -> share in [0, 1] (NaN where
    the truth travels less than :data:`STILL_TRAVEL_HEIGHTS`)."""
    net = ground(truth[-1]) - ground(truth[0])
    distance = np.linalg.norm(net)
    if distance < STILL_TRAVEL_HEIGHTS * height:
        return float("nan")
    along = np.diff(ground(predicted), axis=0) @ (net / distance) * fps / height  # (H,)
    return float((along < -BACKWARD_SPEED_HEIGHTS).mean())


def height_error(predicted: np.ndarray, truth: np.ndarray, height: float) -> float:
    """Mean gap between the predicted hips' height and the truth's after the cut, in rig
    heights. (1 + H, 3), (1 + H, 3) -> float."""
    return float(np.abs(predicted[1:, 2] - truth[1:, 2]).mean() / height)


def floor_height(feet: np.ndarray) -> float:
    """The floor under a take: the lowest any foot joint reaches. (T, F, 3) -> float."""
    return float(np.asarray(feet)[..., 2].min())


def planted_foot_speeds(
    feet: np.ndarray, floor: float, height: float, fps: float
) -> np.ndarray:
    """The ground speed (rig heights per second) of the lowest foot joint on each frame
    it stays within :data:`CONTACT_HEIGHTS` of the floor since the frame before.
    (T, F, 3) -> (planted frames,)."""
    feet = np.asarray(feet, dtype=np.float64)
    lowest = np.argmin(feet[1:, :, 2], axis=-1)  # (T - 1,)
    rows = np.arange(len(lowest))
    now, before = feet[1:][rows, lowest], feet[:-1][rows, lowest]  # (T - 1, 3)
    contact = floor + CONTACT_HEIGHTS * height
    planted = (now[:, 2] <= contact) & (before[:, 2] <= contact)
    speeds = np.linalg.norm(ground(now) - ground(before), axis=-1) * fps / height
    return speeds[planted]


def planted_skate(feet: np.ndarray, floor: float, height: float, fps: float) -> float:
    """Median :func:`planted_foot_speeds` (NaN where no foot is planted). (T, F, 3) -> float."""
    speeds = planted_foot_speeds(feet, floor, height, fps)
    return float(np.median(speeds)) if len(speeds) else float("nan")


def penetration(feet: np.ndarray, floor: float, height: float) -> float:
    """How far the lowest foot joint sinks below the floor at worst, in rig heights
    (0 where it never does). (T, F, 3) -> float."""
    return float(max(0.0, floor - np.asarray(feet)[..., 2].min()) / height)


def still_hips(truth: np.ndarray, past: int) -> np.ndarray:
    """The no-travel baseline: the hips stay where they were at the cut.
    (P + 1 + H, 3) -> (1 + H, 3)."""
    return np.repeat(truth[past : past + 1], len(truth) - past, axis=0)


def continued_velocity(truth: np.ndarray, past: int, fps: float) -> np.ndarray:
    """The velocity baseline: the hips' ground velocity over the last
    :data:`BASELINE_SECONDS` before the cut continued, their height held.
    (P + 1 + H, 3) -> (1 + H, 3)."""
    window = max(1, min(past, int(round(BASELINE_SECONDS * fps))))
    velocity = (truth[past] - truth[past - window]) / window  # per frame
    velocity[2] = 0.0
    steps = np.arange(len(truth) - past)[:, None]
    return truth[past] + steps * velocity


def cut_measures(
    hips: np.ndarray, feet: np.ndarray, truth_hips: np.ndarray, truth_feet: np.ndarray,
    past: int, height: float, fps: float,
) -> dict:
    """Every world-space measure of one cut, and the baselines' travel: the result's
    ``hips`` (1 + H, 3) and ``feet`` (1 + H, F, 3) from the cut on against the truth's
    with ``past`` frames of history before the cut, (P + 1 + H, 3), (P + 1 + H, F, 3).
    -> a flat dict of floats (NaN where a measure has nothing to measure, or where the
    horizon ends before the instant it is taken at)."""
    truth_after, truth_feet_after = truth_hips[past:], truth_feet[past:]
    if len(hips) != len(truth_after):
        raise ValueError(f"{len(hips)} result frames against {len(truth_after)} of the truth")
    floor = floor_height(truth_feet)
    instants = {"400ms": EARLY_SECONDS, "1s": LATE_SECONDS}
    wanted = {label: int(round(seconds * fps)) for label, seconds in instants.items()}
    rows = {label: min(row, len(hips) - 1) for label, row in wanted.items()}
    out = {f"truth_travel_{label}": travel(truth_after, row, height)
           for label, row in rows.items()}
    paths = {
        "model": hips,
        "still": still_hips(truth_hips, past),
        "velocity": continued_velocity(truth_hips, past, fps),
    }
    for name, path in paths.items():
        for label, row in rows.items():
            out[f"{name}_travel_error_{label}"] = travel_error(path, truth_after, row, height)
            out[f"{name}_travel_gap_{label}"] = travel_gap(path, truth_after, row, height)
            out[f"{name}_travel_{label}"] = travel(path, row, height)
        out[f"{name}_against_heading"] = against_heading_share(path, truth_after, height, fps)
        out[f"{name}_height_error"] = height_error(path, truth_after, height)
    for label, row in wanted.items():  # no figure at an instant past the horizon
        if row >= len(hips):
            out.update({key: float("nan") for key in out if key.endswith(f"_{label}")})
    out["truth_against_heading"] = against_heading_share(truth_after, truth_after, height, fps)
    out["model_skate"] = planted_skate(feet, floor, height, fps)
    out["truth_skate"] = planted_skate(truth_feet_after, floor, height, fps)
    out["model_penetration"] = penetration(feet, floor, height)
    return out
