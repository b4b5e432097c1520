"""Takes the project makes itself (no data set needed): a procedural walk cycle.

The walk is built from bone directions in the canonical frame (Y up, facing
+Z, left +X): thighs and upper arms swing about the X axis in opposition, knees
and elbows bend, collarbones point sideways so the arms hang (the zero pose has
them pointing up). Each joint's local rotation is the shortest arc that turns
its bone (the offset of a named child) onto the wanted direction, so the same
description drives the H3.6M and the CMU skeleton.
"""

from __future__ import annotations

import numpy as np

from motion_core.root_motion import trajectory_to_rows
from motion_core.rotations import expmap_to_rotmat, rotation_between, rotmat_to_expmap
from motion_core.skeleton import MODEL_FPS, SOURCE_FPS, Skeleton


def _walk_directions(phase: np.ndarray) -> dict[str, tuple[str, np.ndarray]]:
    """Joint name -> (child whose offset is the bone, wanted world direction (T, 3))."""

    def sagittal(angle):  # straight down, swung forward (+Z) by ``angle``
        return np.stack([np.zeros_like(angle), -np.cos(angle), np.sin(angle)], -1)

    directions = {}
    for side, sign, x in (("Left", 1.0, 1.0), ("Right", -1.0, -1.0)):
        swing = sign * np.sin(phase)
        thigh = 0.42 * swing
        knee = 0.15 + 0.55 * np.clip(np.sin(phase * sign + np.pi / 2 + 0.6), 0, None) ** 2
        arm = -0.35 * swing
        directions[f"{side}UpLeg"] = (f"{side}Leg", sagittal(thigh))
        directions[f"{side}Leg"] = (f"{side}Foot", sagittal(thigh - knee))
        directions[f"{side}Foot"] = (
            f"{side}ToeBase",
            np.broadcast_to([0.0, -0.45, 1.0], phase.shape + (3,)),
        )
        directions[f"{side}Shoulder"] = (
            f"{side}Arm",
            np.broadcast_to([x, 0.15, 0.0], phase.shape + (3,)),
        )
        directions[f"{side}Arm"] = (f"{side}ForeArm", sagittal(arm) + [0.12 * x, 0.0, 0.0])
        directions[f"{side}ForeArm"] = (f"{side}Hand", sagittal(arm + 0.35 + 0.15 * swing))
    return directions


def walk_cycle(
    skeleton: Skeleton, seconds: float = 6.0, fps: float = MODEL_FPS,
    stride_hz: float = 0.9, speed_mm_s: float = 1200.0,
) -> np.ndarray:
    """A walk in data-set rows (the root in the data set's own coding, see
    :mod:`motion_core.root_motion`; the hips start 918 mm above the origin,
    facing +Z).
    -> (round(seconds * fps), skeleton.frame_width)."""
    t = np.arange(int(round(seconds * fps))) / fps
    fps_ratio = max(1, int(round(SOURCE_FPS / fps)))  # source frames per row, as the data's
    phase = 2 * np.pi * stride_hz * t
    frames = np.zeros((len(t), skeleton.frame_width))
    root_positions = np.stack(
        [25.0 * np.sin(phase), 900.0 + 18.0 * np.cos(2 * phase), speed_mm_s * t], -1
    )  # side sway, a bob at twice the stride, forward along +Z
    root_rotations = expmap_to_rotmat(np.outer(0.08 * np.sin(phase), [0.0, 1.0, 0.0]))  # yaw
    frames[:, :6] = trajectory_to_rows(root_positions, root_rotations, skeleton, fps_ratio)
    wanted = _walk_directions(phase)
    global_rot = np.empty((len(t), skeleton.num_joints, 3, 3))
    for j in range(skeleton.num_joints):  # parents first; frames are batched
        parent_rot = np.eye(3) if j == 0 else global_rot[:, skeleton.parents[j]]
        local = root_rotations if j == 0 else np.eye(3)
        name = skeleton.joint_names[j]
        if name in wanted:
            child, direction = wanted[name]
            bone = skeleton.offsets_mm[skeleton.index(child)]
            in_parent = np.einsum(
                "tji,tj->ti", np.broadcast_to(parent_rot, (len(t), 3, 3)), direction
            )
            local = expmap_to_rotmat(
                rotation_between(np.broadcast_to(bone, in_parent.shape), in_parent)
            )
            # Data expmaps hold the transpose of the column-form local rotation.
            frames[:, skeleton.expmap_columns(j)] = rotmat_to_expmap(local.swapaxes(-1, -2))
        global_rot[:, j] = parent_rot @ local
    return frames
