import numpy as np
import pytest

from motion_core.foot_lock import (
    PLANTED_SPEED_MM_S,
    lock_planted_feet,
    pin_offsets,
    two_bone_ik,
)
from motion_core.kinematics import forward_kinematics
from motion_core.periodicity import local_floor
from motion_core.rotations import expmap_to_rotmat
from motion_core.skeleton import get_skeleton

RATE = 25.0
LEG_JOINTS = ("UpLeg", "Leg", "Foot", "ToeBase")


def test_two_bone_ik_reaches_the_target_keeping_the_bones_and_the_knees_plane():
    rng = np.random.default_rng(0)
    hip = rng.normal(0, 100, (200, 3))
    knee = hip + 440 * _unit(rng.normal(size=(200, 3)))
    ankle = knee + 450 * _unit(rng.normal(size=(200, 3)))
    target = hip + rng.uniform(100, 850, (200, 1)) * _unit(rng.normal(size=(200, 3)))
    turn_thigh, turn_shin = (expmap_to_rotmat(t) for t in two_bone_ik(hip, knee, ankle, target))
    new_knee = hip + np.einsum("nij,nj->ni", turn_thigh, knee - hip)
    new_ankle = new_knee + np.einsum("nij,nj->ni", turn_shin @ turn_thigh, ankle - knee)
    np.testing.assert_allclose(new_ankle, target, atol=1e-6)
    np.testing.assert_allclose(np.linalg.norm(new_knee - hip, axis=-1), 440, atol=1e-6)
    normal = np.cross(target - hip, knee - hip)  # the plane of hip, target and old knee
    assert np.abs(np.sum(normal * (new_knee - hip), -1)).max() < 1e-6 * np.abs(normal).max()


def test_two_bone_ik_stretches_towards_a_target_out_of_reach():
    hip, knee, ankle = np.zeros(3), np.array([0.0, -440, 50]), np.array([0.0, -880, 0])
    target = np.array([0.0, -2000, 0])
    turn_thigh, turn_shin = (expmap_to_rotmat(t) for t in two_bone_ik(hip, knee, ankle, target))
    new_ankle = turn_thigh @ (knee - hip) + turn_shin @ turn_thigh @ (ankle - knee)
    np.testing.assert_allclose(new_ankle / np.linalg.norm(new_ankle), [0, -1, 0], atol=1e-3)


def test_a_planted_foot_stays_where_the_contact_began_and_is_released_smoothly():
    free = np.stack([np.arange(40) * 8.0, np.zeros(40)], -1)  # sliding 8 mm a frame
    planted = np.zeros(40, bool)
    planted[5:15] = planted[18:30] = True
    offsets = pin_offsets(free, planted, release_rows=5)
    held = free + offsets
    np.testing.assert_allclose(held[5:15], held[5:6].repeat(10, 0))
    assert np.all(offsets[:5] == 0) and np.all(offsets[35:] == 0)
    # The second contact begins while the first's offset still fades: no jump at either,
    # a released foot catches up at most a sixth of its offset (5 release rows) a frame.
    steps = np.linalg.norm(np.diff(held, axis=0), axis=-1)
    assert steps.max() <= 8.0 + np.abs(offsets).max() / 6 + 1e-9
    np.testing.assert_allclose(held[18:30], held[18:19].repeat(12, 0))


def test_the_trailing_floor_knows_only_the_past():
    heights = np.sin(np.arange(60) / 4.0)[:, None] * 100
    floor = local_floor(heights, RATE, 1.0, trailing=True)
    for t in (10, 30, 59):
        assert floor[t, 0] == heights[max(0, t - 24) : t + 1, 0].min()
    centred = local_floor(heights, RATE, 1.0)
    assert centred[30, 0] == heights[18:43, 0].min()


def _unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _gliding_stance(skeleton_name: str, frames: int = 40, speed_mm_s: float = 200.0):
    """A standing pose, knees a little bent, whose root glides forward: both feet skate."""
    skeleton = get_skeleton(skeleton_name)
    rows = np.zeros((frames, skeleton.frame_width))
    for side, sign in (("Left", 1), ("Right", -1)):
        rows[:, 3 + 3 * skeleton.index(f"{side}UpLeg")] = -0.5  # thigh forward (about x)
        rows[:, 3 + 3 * skeleton.index(f"{side}Leg")] = 1.0  # knee bent back
        rows[:, 5 + 3 * skeleton.index(f"{side}UpLeg")] = 0.05 * sign
    rows[:, 2] = np.arange(frames) * speed_mm_s / RATE
    rows[:, 1] = 850.0
    return skeleton, rows


@pytest.mark.parametrize("skeleton_name", ["h36m", "cmu"])
def test_skating_feet_are_held_still_and_nothing_else_moves(skeleton_name):
    skeleton, rows = _gliding_stance(skeleton_name)
    before = forward_kinematics(rows, skeleton)
    locked = lock_planted_feet(rows, skeleton, contact_mm=20.0, rate_hz=RATE)
    after = forward_kinematics(locked, skeleton)
    np.testing.assert_array_equal(locked[0], rows[0])  # the cut is the observed pose
    leg_joints = [skeleton.index(side + name) for side in ("Left", "Right") for name in LEG_JOINTS]
    for side in ("Left", "Right"):
        for name in ("Foot", "ToeBase"):
            joint = skeleton.index(side + name)
            slid = np.abs(after[:, joint, [0, 2]] - after[:1, joint, [0, 2]]).max()
            assert slid < 1.0 < np.abs(before[:, joint, [0, 2]] - before[:1, joint, [0, 2]]).max()
    leg_columns = np.concatenate([np.arange(3 + 3 * j, 6 + 3 * j) for j in leg_joints])
    others = np.setdiff1d(np.arange(skeleton.frame_width), leg_columns)
    np.testing.assert_array_equal(locked[:, others], rows[:, others])
    # The legs keep their lengths (only rotations were changed) and reach no further.
    for side in ("Left", "Right"):
        hip, knee, ankle = (skeleton.index(side + n) for n in ("UpLeg", "Leg", "Foot"))
        for a, b in ((hip, knee), (knee, ankle)):
            np.testing.assert_allclose(np.linalg.norm(after[:, b] - after[:, a], axis=-1),
                                       np.linalg.norm(skeleton.offsets_mm[b]))
        reach = sum(np.linalg.norm(skeleton.offsets_mm[j]) for j in (knee, ankle))
        assert np.linalg.norm(after[:, ankle] - after[:, hip], axis=-1).max() < reach


def test_a_swing_is_left_alone_and_a_longer_horizon_keeps_the_frames_before_it():
    skeleton, rows = _gliding_stance("h36m", speed_mm_s=3 * PLANTED_SPEED_MM_S)
    np.testing.assert_array_equal(lock_planted_feet(rows, skeleton, 20.0, RATE), rows)
    skeleton, rows = _gliding_stance("h36m", frames=60)
    rows[30:, 3 + 3 * skeleton.index("LeftUpLeg")] += np.linspace(0, -0.6, 30)  # a step
    whole = lock_planted_feet(rows, skeleton, 20.0, RATE)
    np.testing.assert_allclose(lock_planted_feet(rows[:40], skeleton, 20.0, RATE), whole[:40])
