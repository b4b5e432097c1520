"""The root after the cut, as an absolute trajectory, and its travel on planted feet.

* :func:`continue_root` -- heading and ground-plane position either continue the speed
  and turning rate observed over the last ``root_history_seconds`` (``"continue"``) or
  stay where they were at the cut (``"in_place"``); tilt and height come from the
  prediction where the model predicts the root, kept within the heights the history
  visited plus a margin (a long prediction cannot sink the hips into the floor), else
  they stay as they were at the cut (repeating H3.6M's last per-frame root delta would
  keep the body tipping over);
* :func:`travel_on_planted_feet` -- wherever a foot is planted the root moves by what
  that foot pushed, so a prediction whose legs stop does not skate on at the observed
  speed.

Trajectories are (positions (T, 3) mm, rotations (T, 3, 3) column form); axes are the
canonical frame's (Y up, facing +Z).
"""

from __future__ import annotations

import numpy as np

from motion_core.kinematics import forward_kinematics
from motion_core.motion import CanonicalMotion, rows_for
from motion_core.recipe import ROOT_MODES
from motion_core.root_motion import heading, yaw_matrix
from motion_core.rotations import expmap_to_rotmat
from motion_core.skeleton import FOOT_JOINTS
from motion_core.tuning import TUNING, Tuning


def turn_ground(xz: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """Rotate ground-plane vectors (x, z) about +Y. (..., 2), (...) -> (..., 2)."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.stack([c * xz[..., 0] + s * xz[..., 1], -s * xz[..., 0] + c * xz[..., 1]], -1)


def recent_rows(rate_hz: float, tuning: Tuning = TUNING) -> slice:
    """The last ``tuning.root_history_seconds`` of rows (at least two)."""
    return slice(-rows_for(tuning.root_history_seconds, rate_hz, at_least=2), None)


def root_trajectory(motion: CanonicalMotion) -> tuple[np.ndarray, np.ndarray]:
    """The root trajectory of canonical motion: (T, 3) mm, (T, 3, 3) column form."""
    return motion.root_positions, expmap_to_rotmat(motion.expmaps[:, 0]).swapaxes(-1, -2)


def continue_root(
    observed: tuple[np.ndarray, np.ndarray], predicted: tuple[np.ndarray, np.ndarray] | None,
    mode: str, rate_hz: float, horizon: int | None = None, tuning: Tuning = TUNING,
) -> tuple[np.ndarray, np.ndarray]:
    """The root trajectory after the cut (see the module): ``observed`` at ``rate_hz``,
    ``predicted`` the model's (None: the root held as it was at the cut for ``horizon``
    rows). A turn goes on only while the root travels (``tuning.turn_speeds_mm_s``).
    Returns (H, 3), (H, 3, 3)."""
    if mode not in ROOT_MODES:
        raise ValueError(f"root motion must be one of {ROOT_MODES}, not {mode!r}")
    obs_positions, obs_rotations = observed
    if predicted is None:
        predicted = (np.repeat(obs_positions[-1:], horizon, 0),
                     np.repeat(obs_rotations[-1:], horizon, 0))
    pred_positions, pred_rotations = predicted
    horizon = len(pred_positions)
    steps = np.arange(1, horizon + 1, dtype=np.float64)
    yaw_last = heading(obs_rotations[-1])
    recent = recent_rows(rate_hz, tuning)
    if mode == "continue" and len(obs_positions) >= 2:
        yaws = np.unwrap(heading(obs_rotations[recent]))
        turn_rate = np.polyfit(np.arange(len(yaws)), yaws, 1)[0]  # the trend, not the sway
        # Each recent ground step seen in the heading frame it ended in, so a
        # turning walk keeps curving while its heading keeps turning.
        ground_steps = np.diff(obs_positions[recent][:, [0, 2]], axis=0)
        step_local = turn_ground(ground_steps, -yaws[1:]).mean(0)
        low, high = tuning.turn_speeds_mm_s
        travelling = np.clip((np.linalg.norm(step_local) * rate_hz - low) / (high - low), 0, 1)
        # The turn fades: where the take keeps turning that is most of the turn, and
        # where it stops (a kick, the end of a curve) it cannot spin the body round.
        fade = tuning.turn_fade_seconds * rate_hz
        yaw_path = yaw_last + travelling * turn_rate * fade * (1.0 - np.exp(-steps / fade))
        ground_steps = turn_ground(np.broadcast_to(step_local, (horizon, 2)), yaw_path)
        ground = obs_positions[-1, [0, 2]] + np.cumsum(ground_steps, axis=0)
    else:
        yaw_path = np.full(horizon, yaw_last)
        ground = np.repeat(obs_positions[-1:, [0, 2]], horizon, axis=0)
    positions = np.empty((horizon, 3))
    positions[:, [0, 2]] = ground
    heights = obs_positions[:, 1]
    margin = tuning.height_margin_mm
    positions[:, 1] = np.clip(pred_positions[:, 1], heights.min() - margin, heights.max() + margin)
    tilt = yaw_matrix(-heading(pred_rotations)) @ pred_rotations
    return positions, yaw_matrix(yaw_path) @ tilt


def travel_on_planted_feet(
    ground: np.ndarray, feet: np.ndarray, rotations: np.ndarray, heights: np.ndarray,
    floors: np.ndarray, grounded: bool, tuning: Tuning = TUNING,
) -> np.ndarray:
    """The root's ground path with every step taken where a foot is planted from the
    feet instead: the lowest planted foot joint (within ``tuning.travel_contact_mm`` of
    its floor at both ends of the step, or where ``grounded`` the lowest in any case)
    stays where it is and the root moves by what it pushed; steps with no foot down
    (a flight) keep ``ground``'s. ``ground`` (1 + H, 2) x/z from
    the cut on, ``feet`` (1 + H, F, 3) the foot joints relative to the root in its own
    frame, ``rotations`` (1 + H, 3, 3) and ``heights`` (1 + H,) the root's, ``floors``
    (F,) each foot joint's lowest height. -> (1 + H, 2)."""
    contact = tuning.travel_contact_mm
    offsets = np.einsum("tij,tfj->tfi", rotations, feet)  # the feet about the root, world axes
    above = heights[:, None] + offsets[..., 1] - floors  # (1 + H, F)
    planted = (above[1:] <= contact) & (above[:-1] <= contact)  # (H, F)
    if grounded:
        planted = np.ones_like(planted)
    lowest = np.argmin(np.where(planted, above[1:], np.inf), axis=-1)  # (H,)
    pushed = -np.diff(offsets[..., [0, 2]], axis=0)  # (H, F, 2) the root's move if f stays
    steps = np.where(
        planted.any(-1, keepdims=True),
        np.take_along_axis(pushed, lowest[:, None, None], axis=1)[:, 0],
        np.diff(ground, axis=0),
    )
    return ground[0] + np.concatenate([np.zeros((1, 2)), np.cumsum(steps, axis=0)])


def planted_ground_path(
    history: CanonicalMotion, cut_row: np.ndarray, predicted: np.ndarray,
    positions: np.ndarray, rotations: np.ndarray, tuning: Tuning = TUNING,
) -> np.ndarray:
    """:func:`travel_on_planted_feet` for a continuation: each foot joint's floor is the
    lowest it went over the last ``root_history_seconds`` of ``history`` (absolute
    root), and the take is grounded where some foot was within ``travel_contact_mm`` of
    its floor all that time. ``cut_row`` (W,) and ``predicted`` (H, W) in the data
    set's coding (only the joints are read), the continued root (H, 3), (H, 3, 3)
    -> its ground path (H, 2)."""
    skeleton = history.skeleton
    feet = [skeleton.index(name) for name in FOOT_JOINTS]
    recent = history.frames[recent_rows(history.rate_hz, tuning)]
    heights_seen = forward_kinematics(recent, skeleton)[:, feet, 1]  # (T, F)
    floors = heights_seen.min(0)
    grounded = bool(((heights_seen - floors).min(-1) <= tuning.travel_contact_mm).all())
    observed_positions, observed_rotations = root_trajectory(history)
    rows = np.concatenate([cut_row[None], predicted])
    local_feet = forward_kinematics(rows, skeleton, zero_root=True)[:, feet]
    path = travel_on_planted_feet(
        np.concatenate([observed_positions[-1:, [0, 2]], positions[:, [0, 2]]]),
        local_feet,
        np.concatenate([observed_rotations[-1:], rotations]),
        np.concatenate([observed_positions[-1:, 1], positions[:, 1]]),
        floors,
        grounded,
        tuning,
    )
    return path[1:]
