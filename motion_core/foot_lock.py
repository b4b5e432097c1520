"""Planted feet stay planted: the legs of a continuation bent so a foot on the ground
does not slide (foot-skate clean-up, as animators do it by hand), numpy only.

A continuation's legs come from the model or from the take's history played on, its
root from :func:`motion_core.travel.ground_on_planted_feet`, which keeps the
lowest planted foot joint still; every other foot on the ground (the second foot of a
stance, a foot that slides as the legs come to rest) still drifts. Here:

* **contact** -- a foot joint is planted in a frame where it is within
  ``foot_contact_mm`` of the lowest it went over the ``floor_seconds`` before (the
  take's last moments before the cut included) and moves slower than ``planted_speed_mm_s``
  over the ground (a swing passes the floor far faster). Nothing later counts, so a
  longer horizon leaves the frames before it as they were;
* **the pin** -- through a contact the joint keeps the ground position (x, z) it had
  when the contact began (at the cut at the earliest); when the contact ends the
  offset from its free path fades out over ``release_seconds``, and a contact
  that begins while an offset is still fading starts from it, so nothing jumps;
* **the ankle** (``Foot``) -- hip and knee turn to put it there
  (:func:`two_bone_ik`: the knee keeps the side it bent to); the foot keeps its
  orientation in the world;
* **the toe** (``ToeBase``) -- then the foot turns about the ankle to put the toe
  there, its height whatever the foot's length leaves (at push-off the heel lifts
  while the toe stays); where no turn of the foot reaches the pin without the toe
  going into the floor, the toe's contact ends.

Rows are absolute canonical frames (root position and rotation absolute, mm, Y up).
"""

from __future__ import annotations

import numpy as np

from motion_core.kinematics import forward_kinematics_with_rotations
from motion_core.motion import rows_for
from motion_core.periodicity import local_floor
from motion_core.rotations import expmap_to_rotmat, rotation_between, rotmat_to_expmap
from motion_core.skeleton import LEGS, Skeleton
from motion_core.tuning import TUNING, Tuning

_FORWARD = np.array([0.0, 0.0, 1.0])  # a knee bends forward: +Z of the thigh's frame
_TINY = 1e-9


def trailing_floor(points: np.ndarray, rate_hz: float, tuning: Tuning = TUNING) -> np.ndarray:
    """The ground under a foot joint's path: the lowest it went over the
    ``tuning.floor_seconds`` up to each frame. (T, 3) -> (T,) mm."""
    return local_floor(points[:, 1:2], rate_hz, tuning.floor_seconds, trailing=True)[:, 0]


def contact_frames(points: np.ndarray, rate_hz: float, tuning: Tuning = TUNING) -> np.ndarray:
    """Frames where a foot joint is planted (see the module). (T, 3) -> (T,) bool."""
    steps = np.linalg.norm(np.diff(points[:, [0, 2]], axis=0), axis=-1) * rate_hz
    speed = np.concatenate([steps[:1], steps])
    near = points[:, 1] - trailing_floor(points, rate_hz, tuning) <= tuning.foot_contact_mm
    return near & (speed <= tuning.planted_speed_mm_s)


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


def _unit(vectors: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    """Unit vectors (..., 3), ``fallback`` (broadcast) where a vector has no length."""
    length = np.linalg.norm(vectors, axis=-1, keepdims=True)
    return np.where(length > _TINY, vectors / np.maximum(length, _TINY), fallback)


def two_bone_ik(hip: np.ndarray, knee: np.ndarray, ankle: np.ndarray, target: np.ndarray,
                forward: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Turn a two-bone chain so its end reaches ``target`` (as near as the bones reach),
    the knee bending to the side it bent to before (off the hip-ankle line), or
    towards ``forward`` where the leg was straight. (..., 3) x5 -> the thigh's and the
    shin's world rotations applied on top of theirs, as exponential maps (..., 3) x2."""
    thigh = np.linalg.norm(knee - hip, axis=-1)
    shin = np.linalg.norm(ankle - knee, axis=-1)
    was = _unit(ankle - hip, np.array([0.0, -1.0, 0.0]))
    along = _unit(target - hip, was)
    side = (knee - hip) - np.sum((knee - hip) * was, -1, keepdims=True) * was
    side = np.where(np.linalg.norm(side, axis=-1, keepdims=True) > 1e-3 * thigh[..., None],
                    side, forward)
    bend = _unit(side - np.sum(side * along, -1, keepdims=True) * along, _unit(forward, was))
    distance = np.clip(np.linalg.norm(target - hip, axis=-1), np.abs(thigh - shin) + 1e-6,
                       thigh + shin - 1e-6)
    cos_hip = np.clip((thigh**2 + distance**2 - shin**2)
                      / np.maximum(2 * thigh * distance, _TINY), -1, 1)
    new_knee = hip + thigh[..., None] * (
        cos_hip[..., None] * along + np.sqrt(1 - cos_hip**2)[..., None] * bend
    )
    turn_thigh = rotation_between(_unit(knee - hip, was), _unit(new_knee - hip, along))
    shin_turned = np.einsum("...ij,...j->...i", expmap_to_rotmat(turn_thigh), ankle - knee)
    turn_shin = rotation_between(_unit(shin_turned, along),
                                 _unit(hip + distance[..., None] * along - new_knee, along))
    return turn_thigh, turn_shin


def _pins(points: np.ndarray, planted: np.ndarray, release_rows: int):
    """The frames a foot joint's path (T, 3) is moved in to hold its contacts, and the
    ground positions (x, z) it is held at. -> (N,), (N, 2)."""
    offsets = pin_offsets(points[:, [0, 2]], planted, release_rows)
    moved = np.flatnonzero(np.abs(offsets).max(-1) > 1e-6)
    return moved, points[moved][:, [0, 2]] + offsets[moved]


def _toe_targets(ankles: np.ndarray, toes: np.ndarray, ground: np.ndarray):
    """Where a toe at its foot's length from the ankle sits over the ground positions
    (x, z): (N, 3) x2, (N, 2) -> the targets (N, 3) (height on the toe's side of the
    ankle) and whether the foot reaches them (N,)."""
    length = np.linalg.norm(toes - ankles, axis=-1)
    across = np.linalg.norm(ground - ankles[:, [0, 2]], axis=-1)
    drop = np.sqrt(np.maximum(length**2 - across**2, 0.0))
    targets = np.stack([ground[:, 0], ankles[:, 1] + np.where(
        toes[:, 1] < ankles[:, 1], -drop, drop), ground[:, 1]], -1)
    return targets, across <= length * (1 + 1e-9)


def _set_local(frames: np.ndarray, joint: int, rows: np.ndarray, local: np.ndarray) -> None:
    """Write column-form local rotations (N, 3, 3) of ``joint`` into ``frames[rows]``
    (kinematics: L = expmap_to_rotmat(r).T)."""
    frames[rows, 3 + 3 * joint : 6 + 3 * joint] = rotmat_to_expmap(local.swapaxes(-1, -2))


def lock_planted_feet(frames: np.ndarray, skeleton: Skeleton, rate_hz: float,
                      fixed_rows: int = 1, held=(), tuning: Tuning = TUNING) -> np.ndarray:
    """Absolute canonical frames (T, W), the first ``fixed_rows`` observed (the last of
    them the cut; they are left as they are and only tell where the floor was), with
    every planted ankle, then every planted toe, held where its contact began (see the
    module). A leg with a joint in ``held`` (indices kept at the take's pose) is left
    alone. -> (T, W)."""
    frames = np.array(frames, dtype=np.float64)
    release = rows_for(tuning.release_seconds, rate_hz)
    legs = [tuple(skeleton.index(n) for n in names) for names in LEGS]
    legs = [leg for leg in legs if not set(leg[:3]) & set(held)]

    def planted(points):  # no contact begins before the cut: the observed rows stay
        contact = contact_frames(points, rate_hz, tuning)
        contact[: fixed_rows - 1] = False
        return contact

    positions, rotations = forward_kinematics_with_rotations(frames, skeleton)
    for hip, knee, foot, _ in legs:
        moved, ground = _pins(positions[:, foot], planted(positions[:, foot]), release)
        target = positions[moved, foot].copy()
        target[:, [0, 2]] = ground
        turn_thigh, turn_shin = (expmap_to_rotmat(t) for t in two_bone_ik(
            positions[moved, hip], positions[moved, knee], positions[moved, foot], target,
            rotations[moved, hip] @ _FORWARD,
        ))
        thigh = turn_thigh @ rotations[moved, hip]
        shin = turn_shin @ turn_thigh @ rotations[moved, knee]
        _set_local(frames, hip, moved,
                   rotations[moved, skeleton.parents[hip]].swapaxes(-1, -2) @ thigh)
        _set_local(frames, knee, moved, thigh.swapaxes(-1, -2) @ shin)
        _set_local(frames, foot, moved, shin.swapaxes(-1, -2) @ rotations[moved, foot])
    positions, rotations = forward_kinematics_with_rotations(frames, skeleton)
    for _, knee, foot, toe in legs:
        toes, ankles = positions[:, toe], positions[:, foot]
        contact = planted(toes)
        moved, ground = _pins(toes, contact, release)
        targets, reached = _toe_targets(ankles[moved], toes[moved], ground)
        floor = trailing_floor(toes, rate_hz, tuning)[moved]
        fits = reached & (targets[:, 1] >= floor - tuning.foot_contact_mm)
        if not fits.all():  # the contact ends where the foot cannot reach its pin
            contact[moved[~fits]] = False
            moved, ground = _pins(toes, contact, release)
            targets, reached = _toe_targets(ankles[moved], toes[moved], ground)
            moved, targets = moved[reached], targets[reached]
        turn = expmap_to_rotmat(rotation_between(toes[moved] - ankles[moved],
                                                 targets - ankles[moved]))
        _set_local(frames, foot, moved,
                   rotations[moved, knee].swapaxes(-1, -2) @ turn @ rotations[moved, foot])
    return frames
