"""Takes the project makes itself (no data set needed): a procedural walk cycle.

The walk is built from bone directions in the canonical frame (Y up, facing
+Z, left +X): thighs and upper arms swing about the X axis in opposition, knees
and elbows bend, collarbones point sideways so the arms hang (the zero pose has
them pointing up). Each joint's local rotation is the shortest arc that turns
its bone (the offset of a named child) onto the wanted direction, so the same
description drives the H3.6M and the CMU skeleton.

Each foot is planted while its thigh swings back and lifted (the knee bent) while it
swings forward; the root's ground path is what the planted foot pushes
(as :mod:`motion_core.travel` has it), so a planted foot stays where it landed
and the walking speed is whatever the stride gives (about 1.2 m/s).
"""

from __future__ import annotations

import numpy as np

from motion_core.root_motion import trajectory_to_rows
from motion_core.root_travel import foot_offsets
from motion_core.rotations import expmap_to_rotmat, rotation_between, rotmat_to_expmap
from motion_core.skeleton import MODEL_FPS, SOURCE_FPS, Skeleton


def _walk_directions(phase: np.ndarray) -> dict[str, tuple[str, np.ndarray]]:
    """Joint name -> (child whose offset is the bone, wanted world direction (T, 3))."""

    def sagittal(angle):  # straight down, swung forward (+Z) by ``angle``
        return np.stack([np.zeros_like(angle), -np.cos(angle), np.sin(angle)], -1)

    directions = {}
    for side, sign, x in (("Left", 1.0, 1.0), ("Right", -1.0, -1.0)):
        side_phase = phase if sign > 0 else phase + np.pi  # the right leg half a cycle on
        swing = np.sin(side_phase)
        thigh = 0.42 * swing
        # The knee bends through the forward swing (the foot lifted), most as the thigh
        # passes under the hip, and is done bending before the thigh is furthest forward,
        # where the foot lands.
        knee = 0.15 + 0.7 * np.clip(np.cos(side_phase + 0.3), 0, None) ** 2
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
    skeleton: Skeleton, seconds: float = 6.0, fps: float = MODEL_FPS, stride_hz: float = 0.9
) -> np.ndarray:
    """A walk in data-set rows (the root in the data set's own coding, see
    :mod:`motion_core.root_motion`; the hips start 918 mm above the origin,
    facing +Z).
    -> (round(seconds * fps), skeleton.frame_width)."""
    t = np.arange(int(round(seconds * fps))) / fps
    fps_ratio = max(1, int(round(SOURCE_FPS / fps)))  # source frames per row, as the data's
    phase = 2 * np.pi * stride_hz * t
    frames = np.zeros((len(t), skeleton.frame_width))
    root_rotations = expmap_to_rotmat(np.outer(0.08 * np.sin(phase), [0.0, 1.0, 0.0]))  # yaw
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
    root_positions = np.zeros((len(t), 3))
    root_positions[:, 1] = 900.0 + 18.0 * np.cos(2 * phase)  # a bob at twice the stride
    root_positions[1:, [0, 2]] = np.cumsum(_stance_steps(frames, skeleton, root_rotations,
                                                         phase), axis=0)
    frames[:, :6] = trajectory_to_rows(root_positions, root_rotations, skeleton, fps_ratio)
    return frames


def _stance_steps(
    frames: np.ndarray, skeleton: Skeleton, root_rotations: np.ndarray, phase: np.ndarray
) -> np.ndarray:
    """The root's ground steps that keep the planted ankle still: the left one while
    its thigh swings back (the phase's cosine below zero), else the right.
    (T, W), (T, 3, 3), (T,) -> (T - 1, 2) x/z mm."""
    offsets = foot_offsets(frames, skeleton, root_rotations)[:, :2]  # LeftFoot, RightFoot
    left_planted = np.cos((phase[1:] + phase[:-1]) / 2) < 0
    lowest = np.where(left_planted, 0, 1)
    pushed = -np.diff(offsets[..., [0, 2]], axis=0)  # (T - 1, 2 feet, 2)
    return pushed[np.arange(len(lowest)), lowest]
