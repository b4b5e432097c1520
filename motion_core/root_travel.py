"""The root after the cut, as an absolute trajectory, and its travel on planted feet.

* :func:`continue_root` -- heading and ground-plane position either continue the speed
  and turning rate observed over the last ``root_history_seconds`` (``"continue"``) or
  stay where they were at the cut (``"in_place"``); tilt and height stay as they were
  at the cut, whatever the model: a model's own root (CHA predicts H3.6M's per-frame
  root deltas) tips and sinks the body on takes from elsewhere (the real-take corpus
  with CHA: beating holding on 9 of 17 takes with it, 13 without; worst 2.79 against
  1.11; docs/RESULTS.md, Root and feet);
* :func:`ground_on_planted_feet` -- wherever a foot is planted the root moves by what
  that foot pushed, so a prediction whose legs stop does not skate on at the observed
  speed. Two things keep that push true to the rig in world space (measured through
  Blender on the real-take corpus, ``benchmarks/real_takes.py``, docs/RESULTS.md):
  *the history calibrates the legs* -- the canonical skeleton's legs are not the rig's
  (a rig whose legs are longer for its size, Bandai's by 18 %, strides further; an
  in-place clip's feet push while its root stays put), so the push the same rule gives
  over the history is compared with the root's observed path there and the
  continuation's push scaled by that gain (:func:`leg_gain`); *a walk is not pushed
  back* -- where the body travelled over the history, a step that would move it back
  against its way (a foot still swinging forward as it lands, legs the model brings
  together) is dropped (:func:`without_backward`); where it did not travel (a dance, a
  kick), it stays where it is.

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
from motion_core.skeleton import FOOT_JOINTS, Skeleton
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
    observed: tuple[np.ndarray, np.ndarray], mode: str, rate_hz: float, horizon: int,
    tuning: Tuning = TUNING,
) -> tuple[np.ndarray, np.ndarray]:
    """The root trajectory for ``horizon`` rows after the cut (see the module):
    ``observed`` at ``rate_hz``. A turn goes on only while the root travels
    (``tuning.turn_speeds_mm_s``). Returns (H, 3), (H, 3, 3)."""
    if mode not in ROOT_MODES:
        raise ValueError(f"root motion must be one of {ROOT_MODES}, not {mode!r}")
    obs_positions, obs_rotations = observed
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
    positions[:, 1] = obs_positions[-1, 1]
    tilt = yaw_matrix(-yaw_last) @ obs_rotations[-1]
    return positions, yaw_matrix(yaw_path) @ tilt


def foot_offsets(rows: np.ndarray, skeleton: Skeleton, rotations: np.ndarray) -> np.ndarray:
    """The foot joints about the root, in world axes: each row's joints relative to the
    root turned by the root's rotation. (T, W), (T, 3, 3) -> (T, F, 3) mm."""
    feet = [skeleton.index(name) for name in FOOT_JOINTS]
    local = forward_kinematics(rows, skeleton, zero_root=True)[:, feet]
    return np.einsum("tij,tfj->tfi", rotations, local)


def pushed_steps(
    offsets: np.ndarray, heights: np.ndarray, floors: np.ndarray, grounded: bool,
    way: np.ndarray, tuning: Tuning = TUNING,
) -> np.ndarray:
    """The root's ground step where one planted foot joint stays put: of those within
    ``tuning.travel_contact_mm`` of their floor at both ends of the step, the one that
    pushes the body furthest along ``way`` (H, 2) (in double support the foot bearing
    the weight, not the one landing while it still swings forward); where none is and
    the take is ``grounded``, the lowest; else NaN (a flight). ``offsets`` (1 + H, F, 3)
    from :func:`foot_offsets`, ``heights`` (1 + H,) the root's, ``floors`` (F,) each
    foot joint's. -> (H, 2) x/z."""
    contact = tuning.travel_contact_mm
    above = heights[:, None] + offsets[..., 1] - floors  # (1 + H, F)
    planted = (above[1:] <= contact) & (above[:-1] <= contact)  # (H, F)
    pushed = -np.diff(offsets[..., [0, 2]], axis=0)  # (H, F, 2) the root's move if f stays
    along = np.einsum("hfi,hi->hf", pushed, way)
    chosen = np.where(
        planted.any(-1), np.argmax(np.where(planted, along, -np.inf), axis=-1),
        np.argmin(above[1:], axis=-1),
    )
    steps = np.take_along_axis(pushed, chosen[:, None, None], axis=1)[:, 0]
    down = planted.any(-1, keepdims=True) | grounded
    return np.where(down, steps, np.nan)


def leg_gain(observed: np.ndarray, pushed: np.ndarray, tuning: Tuning = TUNING) -> float:
    """How far the root went for each mm the planted feet pushed over the history: the
    root's path over the steps with a foot down, projected on the feet's push over them,
    over the push's length; within [0, ``tuning.max_leg_gain``] (1 where no foot was
    down or the feet did not push). (T, 2), (T, 2) -> float."""
    down = np.isfinite(pushed).all(-1)
    went, push = observed[down].sum(0), pushed[down].sum(0)
    power = float(push @ push)
    if power == 0.0:
        return 1.0
    return float(np.clip(went @ push / power, 0.0, tuning.max_leg_gain))


def without_backward(steps: np.ndarray, way: np.ndarray) -> np.ndarray:
    """Ground steps with their part against ``way`` (the direction of travel at each
    step, unit or zero) removed. (H, 2), (H, 2) -> (H, 2)."""
    backward = np.minimum(np.einsum("hi,hi->h", steps, way), 0.0)
    return steps - backward[:, None] * way


def ground_on_planted_feet(
    skeleton: Skeleton, observed_rows: np.ndarray, observed_root, continued_rows: np.ndarray,
    continued_root, rate_hz: float, tuning: Tuning = TUNING,
) -> np.ndarray:
    """The root's ground path after the cut, carried by the planted feet (see the module).

    ``observed_rows`` (T, W) the history's last rows (the window the root's speed
    came from; the root columns are not read) with ``observed_root`` its root
    (positions (T, 3), rotations (T, 3, 3)); ``continued_rows`` (H, W) the
    continuation's with ``continued_root`` the root continued at the observed speed
    and turn (its ground path is kept through flights and gives the way of travel).
    Each foot joint's floor is the lowest it went over the history, and the take is
    grounded where some foot was within ``travel_contact_mm`` of its floor all that time.
    -> (H, 2) x/z.
    """
    positions, rotations = (np.asarray(a, dtype=np.float64) for a in observed_root)
    offsets = foot_offsets(observed_rows, skeleton, rotations)
    heights_seen = positions[:, 1:2] + offsets[..., 1]  # (T, F)
    floors = heights_seen.min(0)
    grounded = bool(((heights_seen - floors).min(-1) <= tuning.travel_contact_mm).all())
    observed_steps = np.diff(positions[:, [0, 2]], axis=0)
    duration = max(len(observed_steps), 1) / rate_hz
    travelling = np.linalg.norm(observed_steps.sum(0)) / duration >= tuning.travelling_mm_s
    if not travelling:  # a body dancing or shifting its weight on the spot stays there
        return np.repeat(positions[-1:, [0, 2]], len(continued_rows), axis=0)
    # The gain is that of the rule as it runs after the cut: backward pushes dropped too.
    observed_way = _unit(observed_steps)
    pushed = without_backward(
        pushed_steps(offsets, positions[:, 1], floors, grounded, observed_way, tuning),
        observed_way,
    )
    gain = leg_gain(observed_steps, pushed, tuning)
    next_positions, next_rotations = continued_root
    rows = np.concatenate([observed_rows[-1:], continued_rows])
    all_rotations = np.concatenate([rotations[-1:], next_rotations])
    all_heights = np.concatenate([positions[-1:, 1], next_positions[:, 1]])
    ground = np.concatenate([positions[-1:, [0, 2]], next_positions[:, [0, 2]]])
    along = np.diff(ground, axis=0)  # the root continued at the observed speed and turn
    way = _unit(along)
    steps = gain * pushed_steps(foot_offsets(rows, skeleton, all_rotations), all_heights,
                                floors, grounded, way, tuning)
    steps = without_backward(np.where(np.isfinite(steps), steps, along), way)
    return ground[0] + np.cumsum(steps, axis=0)


def _unit(vectors: np.ndarray) -> np.ndarray:
    """Each vector over its length (zero stays zero). (..., 2) -> (..., 2)."""
    length = np.linalg.norm(vectors, axis=-1, keepdims=True)
    return np.divide(vectors, length, out=np.zeros_like(vectors), where=length > 0)
