"""Planted feet stay planted: the legs of a continuation bent so a foot on the ground
does not slide (foot-skate clean-up, as animators do it by hand), numpy only.

A continuation's legs come from the model or from the take's history played on, its
root from :func:`motion_core.continuation.travel_on_planted_feet`, which keeps the
lowest planted foot joint still; every other foot on the ground (the second foot of a
stance, a foot that slides as the legs come to rest) still drifts. Here:

* **contact** -- an ankle (the ``Foot`` joint) is planted in a frame where it is within
  ``contact_mm`` of the lowest it went over the second before and moves slower than
  :data:`PLANTED_SPEED_MM_S` over the ground (a swing passes the floor far faster);
* **the pin** -- through a contact the ankle keeps the ground position (x, z) it had
  when the contact began; its height stays the continuation's. When the contact ends
  the offset from the free path fades out over :data:`RELEASE_SECONDS`, and a
  contact that begins while an offset is still fading starts from it, so nothing
  jumps;
* **the leg** -- hip and knee turn to put the ankle there (:func:`two_bone_ik`: the
  knee stays in the plane of hip, target and the knee it had); the foot keeps its
  orientation in the world;
* **the toe** -- then each toe (``ToeBase``) is pinned the same way, the foot turning
  about the ankle to reach it: at push-off the heel lifts while the toe stays.

Rows are absolute canonical frames (root position and rotation absolute, mm, Y up).
"""

from __future__ import annotations

import numpy as np

from motion_core.kinematics import forward_kinematics_with_rotations
from motion_core.periodicity import local_floor
from motion_core.rotations import expmap_to_rotmat, rotation_between, rotmat_to_expmap
from motion_core.skeleton import Skeleton

PLANTED_SPEED_MM_S = 500.0  # a swinging foot passes the floor at 1-3 m/s
RELEASE_SECONDS = 0.2  # a released foot rejoins its free path over this
FLOOR_SECONDS = 1.0  # the floor under an ankle: the lowest it went over this, so far
LEGS = (("LeftUpLeg", "LeftLeg", "LeftFoot"), ("RightUpLeg", "RightLeg", "RightFoot"))


def contact_frames(ankles: np.ndarray, contact_mm: float, rate_hz: float) -> np.ndarray:
    """Frames where an ankle is planted: within ``contact_mm`` of the lowest it went
    over the second before (:func:`~motion_core.periodicity.local_floor`: a take's
    height can drift) and slower than :data:`PLANTED_SPEED_MM_S` over the ground (the
    step into the frame; the first frame takes the step out of it). Nothing later
    counts, so a longer horizon leaves the frames before it as they were.
    (T, 3) -> (T,) bool."""
    steps = np.linalg.norm(np.diff(ankles[:, [0, 2]], axis=0), axis=-1) * rate_hz
    speed = np.concatenate([steps[:1], steps])
    floor = local_floor(ankles[:, 1:2], rate_hz, FLOOR_SECONDS, trailing=True)[:, 0]
    return (ankles[:, 1] - floor <= contact_mm) & (speed <= PLANTED_SPEED_MM_S)


def pin_offsets(free: np.ndarray, planted: np.ndarray, release_rows: int) -> np.ndarray:
    """The ground offsets (x, z) that hold a foot still through each contact:
    ``free`` (T, 2) its free ground path, ``planted`` (T,) its contact frames. Within a
    contact the foot stays where the contact began (plus any offset still fading from
    the contact before); after it the offset fades out over ``release_rows``.
    -> (T, 2), zero where the foot moves freely."""
    offsets = np.zeros_like(free)
    edges = np.diff(np.concatenate([[0], planted.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)  # end: exclusive
    fade = 1.0 - np.arange(1, release_rows + 1) / (release_rows + 1)
    for start, end in zip(starts, ends, strict=True):  # a few contacts a second
        offsets[start:end] = offsets[start] + free[start] - free[start:end]
        after = slice(end, min(end + release_rows, len(free)))
        offsets[after] = offsets[end - 1] * fade[: after.stop - after.start, None]
    return offsets


def two_bone_ik(hip: np.ndarray, knee: np.ndarray, ankle: np.ndarray,
                target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Turn a two-bone chain so its end reaches ``target`` (as near as the bones reach),
    the knee staying in the plane of hip, target and the old knee. (..., 3) x4 ->
    the thigh's and the shin's world rotations applied on top of theirs, as
    exponential maps (..., 3), (..., 3)."""
    thigh = np.linalg.norm(knee - hip, axis=-1)
    shin = np.linalg.norm(ankle - knee, axis=-1)
    reach = target - hip
    distance = np.clip(np.linalg.norm(reach, axis=-1), np.abs(thigh - shin) + 1e-6,
                       thigh + shin - 1e-6)
    along = reach / np.maximum(np.linalg.norm(reach, axis=-1, keepdims=True), 1e-9)
    bend = (knee - hip) - np.sum((knee - hip) * along, -1, keepdims=True) * along
    bend /= np.maximum(np.linalg.norm(bend, axis=-1, keepdims=True), 1e-9)
    cos_hip = np.clip((thigh**2 + distance**2 - shin**2) / (2 * thigh * distance), -1, 1)
    new_knee = hip + thigh[..., None] * (
        cos_hip[..., None] * along + np.sqrt(1 - cos_hip**2)[..., None] * bend
    )
    turn_thigh = rotation_between(knee - hip, new_knee - hip)
    shin_turned = np.einsum("...ij,...j->...i", expmap_to_rotmat(turn_thigh), ankle - knee)
    turn_shin = rotation_between(shin_turned, hip + distance[..., None] * along - new_knee)
    return turn_thigh, turn_shin


def _pinned(points: np.ndarray, contact_mm: float, rate_hz: float,
            release_rows: int) -> tuple[np.ndarray, np.ndarray]:
    """Where a foot joint's path (T, 3) is moved to hold its contacts: the frames
    (never the first) and their targets. -> (N,), (N, 3)."""
    offsets = pin_offsets(points[:, [0, 2]], contact_frames(points, contact_mm, rate_hz),
                          release_rows)
    moved = np.flatnonzero(np.abs(offsets).max(-1) > 1e-6)
    target = points[moved].copy()
    target[:, [0, 2]] += offsets[moved]
    return moved, target


def _set_local(frames: np.ndarray, joint: int, rows: np.ndarray, local: np.ndarray) -> None:
    """Write column-form local rotations (N, 3, 3) of ``joint`` into ``frames[rows]``
    (kinematics: L = expmap_to_rotmat(r).T)."""
    frames[rows, 3 + 3 * joint : 6 + 3 * joint] = rotmat_to_expmap(local.swapaxes(-1, -2))


def lock_planted_feet(frames: np.ndarray, skeleton: Skeleton, contact_mm: float,
                      rate_hz: float) -> np.ndarray:
    """Absolute canonical frames (T, W), the first the cut's (left as it is), with every
    planted ankle held where its contact began, then every planted toe (the foot
    turned about the ankle to reach it: a heel lifts off a toe that stays). See the
    module. -> (T, W)."""
    frames = np.array(frames, dtype=np.float64)
    release = max(1, int(round(RELEASE_SECONDS * rate_hz)))
    positions, rotations = forward_kinematics_with_rotations(frames, skeleton)
    for names in LEGS:
        hip, knee, foot = (skeleton.index(n) for n in names)
        moved, target = _pinned(positions[:, foot], contact_mm, rate_hz, release)
        turn_thigh, turn_shin = (expmap_to_rotmat(t) for t in two_bone_ik(
            positions[moved, hip], positions[moved, knee], positions[moved, foot], target
        ))
        thigh = turn_thigh @ rotations[moved, hip]
        shin = turn_shin @ turn_thigh @ rotations[moved, knee]
        _set_local(frames, hip, moved,
                   rotations[moved, skeleton.parents[hip]].swapaxes(-1, -2) @ thigh)
        _set_local(frames, knee, moved, thigh.swapaxes(-1, -2) @ shin)
        _set_local(frames, foot, moved, shin.swapaxes(-1, -2) @ rotations[moved, foot])
    positions, rotations = forward_kinematics_with_rotations(frames, skeleton)
    for names in LEGS:
        knee, foot = (skeleton.index(n) for n in names[1:])
        toe = skeleton.index(names[2].replace("Foot", "ToeBase"))
        moved, target = _pinned(positions[:, toe], contact_mm, rate_hz, release)
        ankle = positions[moved, foot]
        turn = expmap_to_rotmat(rotation_between(positions[moved, toe] - ankle, target - ankle))
        _set_local(frames, foot, moved,
                   rotations[moved, knee].swapaxes(-1, -2) @ turn @ rotations[moved, foot])
    return frames
