"""The root's ground path after the cut, carried by the planted feet (numpy only).

Where a foot is planted the body moves by what that foot pushes: the lowest planted
foot joint stays where it is and the root moves by its step relative to the root, so
a continuation whose legs stop does not skate on at the observed speed. Two things
keep that push true to the rig in world space (measured through Blender on the
real-take corpus, ``benchmarks/real_takes.py``):

* **the history calibrates the legs** -- the canonical skeleton's legs are not the
  rig's: the root's canonical path is the rig's over its overall scale, and a rig
  whose legs are longer for its size (Bandai's by 18 %) strides further than the
  canonical legs do; an in-place clip's feet push while its root stays put. The push
  the same rule gives over the history is compared with the root's observed path
  there, and the continuation's push scaled by that gain (:func:`leg_gain`);
* **a walk is not pushed back** -- where the body travelled over the history, a
  step of the lowest foot that would move it back against the way it is going (a
  foot still swinging forward as it lands, legs the model brings together) is
  dropped (:func:`without_backward`); where it did not travel (a dance, a kick), it
  stays where it is: its feet's shuffles pushed it back and forth on 30-40 % of the
  frames, further from the truth than standing (the corpus: dance 1.9, kick 1.1 times
  the truth's travel away, against 1.0 standing).

Axes are the canonical frame's (Y up), lengths mm.
"""

from __future__ import annotations

import numpy as np

from motion_core.kinematics import forward_kinematics
from motion_core.skeleton import Skeleton

# ---- tuned numbers (the lead moves them into motion_core/tuning.py) ----------------
# The history's push scaled onto the root's observed path: rigs' legs measure 0.98-1.18
# of the canonical legs for their size (the corpus); an in-place clip's gain is ~0.
MAX_LEG_GAIN = 2.0
# A body whose root covered at least this over the history travels: its steps go on
# its way, never back; one that did not (a dance, a kick, a hop on the spot) stays where
# it is (the corpus's walks 1.0-2.0 m/s, a kick shifts at 0.1-0.3 m/s).
TRAVELLING_MM_S = 300.0

FEET = ("LeftFoot", "RightFoot", "LeftToeBase", "RightToeBase")


def foot_offsets(rows: np.ndarray, skeleton: Skeleton, rotations: np.ndarray) -> np.ndarray:
    """The foot joints about the root, in world axes: each row's joints relative to the
    root turned by the root's rotation. (T, W), (T, 3, 3) -> (T, F, 3) mm."""
    feet = [skeleton.index(name) for name in FEET]
    local = forward_kinematics(rows, skeleton, zero_root=True)[:, feet]
    return np.einsum("tij,tfj->tfi", rotations, local)


def pushed_steps(
    offsets: np.ndarray, heights: np.ndarray, floors: np.ndarray, grounded: bool,
    contact_mm: float, way: np.ndarray,
) -> np.ndarray:
    """The root's ground step where one planted foot joint stays put: of those within
    ``contact_mm`` of their floor at both ends of the step, the one that pushes the body
    furthest along ``way`` (H, 2) (in double support the foot bearing the weight, not
    the one landing while it still swings forward); where none is and the take is
    ``grounded``, the lowest; else NaN (a flight). ``offsets`` (1 + H, F, 3) from
    :func:`foot_offsets`, ``heights`` (1 + H,) the root's, ``floors`` (F,) each foot
    joint's. -> (H, 2) x/z."""
    above = heights[:, None] + offsets[..., 1] - floors  # (1 + H, F)
    planted = (above[1:] <= contact_mm) & (above[:-1] <= contact_mm)  # (H, F)
    pushed = -np.diff(offsets[..., [0, 2]], axis=0)  # (H, F, 2) the root's move if f stays
    along = np.einsum("hfi,hi->hf", pushed, way)
    chosen = np.where(
        planted.any(-1), np.argmax(np.where(planted, along, -np.inf), axis=-1),
        np.argmin(above[1:], axis=-1),
    )
    steps = np.take_along_axis(pushed, chosen[:, None, None], axis=1)[:, 0]
    down = planted.any(-1, keepdims=True) | grounded
    return np.where(down, steps, np.nan)


def leg_gain(observed: np.ndarray, pushed: np.ndarray) -> float:
    """How far the root went for each mm the planted feet pushed over the history: the
    root's path over the steps with a foot down, projected on the feet's push over them,
    over the push's length; within [0, :data:`MAX_LEG_GAIN`] (1 where no foot was down
    or the feet did not push). (T, 2), (T, 2) -> float."""
    down = np.isfinite(pushed).all(-1)
    went, push = observed[down].sum(0), pushed[down].sum(0)
    power = float(push @ push)
    if power == 0.0:
        return 1.0
    return float(np.clip(went @ push / power, 0.0, MAX_LEG_GAIN))


def without_backward(steps: np.ndarray, way: np.ndarray) -> np.ndarray:
    """Ground steps with their part against ``way`` (the direction of travel at each
    step, unit or zero) removed. (H, 2), (H, 2) -> (H, 2)."""
    backward = np.minimum(np.einsum("hi,hi->h", steps, way), 0.0)
    return steps - backward[:, None] * way


def ground_on_planted_feet(
    skeleton: Skeleton, observed_rows: np.ndarray, observed_root, continued_rows: np.ndarray,
    continued_root, rate_hz: float, contact_mm: float,
) -> np.ndarray:
    """The root's ground path after the cut, carried by the planted feet (see the module).

    ``observed_rows`` (T, W) the history's last rows (the window the root's speed
    came from; the root columns are not read) with ``observed_root`` its root
    (positions (T, 3), rotations (T, 3, 3)); ``continued_rows`` (H, W) the
    continuation's with ``continued_root`` the root continued at the observed speed
    and turn (its ground path is kept through flights and gives the way of travel).
    Each foot joint's floor is the lowest it went over the history, and the take is
    grounded where some foot was within ``contact_mm`` of its floor all that time.
    -> (H, 2) x/z.
    """
    positions, rotations = (np.asarray(a, dtype=np.float64) for a in observed_root)
    offsets = foot_offsets(observed_rows, skeleton, rotations)
    heights_seen = positions[:, 1:2] + offsets[..., 1]  # (T, F)
    floors = heights_seen.min(0)
    grounded = bool(((heights_seen - floors).min(-1) <= contact_mm).all())
    observed_steps = np.diff(positions[:, [0, 2]], axis=0)
    duration = max(len(observed_steps), 1) / rate_hz
    travelling = np.linalg.norm(observed_steps.sum(0)) / duration >= TRAVELLING_MM_S
    if not travelling:  # a body dancing or shifting its weight on the spot stays there
        return np.repeat(positions[-1:, [0, 2]], len(continued_rows), axis=0)
    # The gain is that of the rule as it runs after the cut: backward pushes dropped too.
    observed_way = _unit(observed_steps)
    pushed = without_backward(
        pushed_steps(offsets, positions[:, 1], floors, grounded, contact_mm, observed_way),
        observed_way,
    )
    gain = leg_gain(observed_steps, pushed)
    next_positions, next_rotations = continued_root
    rows = np.concatenate([observed_rows[-1:], continued_rows])
    all_rotations = np.concatenate([rotations[-1:], next_rotations])
    all_heights = np.concatenate([positions[-1:, 1], next_positions[:, 1]])
    ground = np.concatenate([positions[-1:, [0, 2]], next_positions[:, [0, 2]]])
    along = np.diff(ground, axis=0)  # the root continued at the observed speed and turn
    way = _unit(along)
    steps = gain * pushed_steps(
        foot_offsets(rows, skeleton, all_rotations), all_heights, floors, grounded, contact_mm,
        way,
    )
    steps = without_backward(np.where(np.isfinite(steps), steps, along), way)
    return ground[0] + np.cumsum(steps, axis=0)


def _unit(vectors: np.ndarray) -> np.ndarray:
    """Each vector over its length (zero stays zero). (..., 2) -> (..., 2)."""
    length = np.linalg.norm(vectors, axis=-1, keepdims=True)
    return np.divide(vectors, length, out=np.zeros_like(vectors), where=length > 0)
