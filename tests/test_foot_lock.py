import numpy as np
import pytest

from motion_core.foot_lock import (
    lock_planted_feet,
    pin_offsets,
    two_bone_ik,
)
from motion_core.kinematics import forward_kinematics
from motion_core.periodicity import local_floor
from motion_core.rotations import expmap_to_rotmat
from motion_core.skeleton import get_skeleton
from motion_core.tuning import TUNING

RATE = 25.0
LEG_JOINTS = ("UpLeg", "Leg", "Foot", "ToeBase")
FORWARD = np.array([0.0, 0.0, 1.0])


def _unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _solve(hip, knee, ankle, target, forward=FORWARD):
    turn_thigh, turn_shin = (expmap_to_rotmat(t)
                             for t in two_bone_ik(hip, knee, ankle, target, forward))
    new_knee = hip + np.einsum("...ij,...j->...i", turn_thigh, knee - hip)
    new_ankle = new_knee + np.einsum("...ij,...j->...i", turn_shin @ turn_thigh, ankle - knee)
    return new_knee, new_ankle


def test_two_bone_ik_reaches_the_target_with_the_knee_on_the_side_it_bent_to():
    rng = np.random.default_rng(0)
    hip = rng.normal(0, 100, (200, 3))
    knee = hip + 440 * _unit(rng.normal(size=(200, 3)))
    ankle = knee + 450 * _unit(rng.normal(size=(200, 3)))
    target = hip + rng.uniform(100, 850, (200, 1)) * _unit(rng.normal(size=(200, 3)))
    new_knee, new_ankle = _solve(hip, knee, ankle, target, _unit(rng.normal(size=(200, 3))))
    np.testing.assert_allclose(new_ankle, target, atol=1e-6)
    np.testing.assert_allclose(np.linalg.norm(new_knee - hip, axis=-1), 440, atol=1e-6)

    def side(k, a):  # the knee off the hip-ankle line, as a unit vector
        line = _unit(a - hip)
        off = (k - hip) - np.sum((k - hip) * line, -1, keepdims=True) * line
        return _unit(off)

    # Where the target is near the old ankle the knee keeps bending the same way.
    near = ankle + rng.normal(0, 30, (200, 3))
    near_knee, _ = _solve(hip, knee, ankle, near)
    assert np.min(np.sum(side(near_knee, near) * side(knee, ankle), -1)) > 0.5  # -1: flipped


def test_a_straight_leg_bends_its_knee_forward_and_a_far_target_stretches_it():
    hip, knee, ankle = np.zeros(3), np.array([0.0, -440, 0]), np.array([0.0, -880, 0])
    new_knee, new_ankle = _solve(hip, knee, ankle, np.array([0.0, -800, 0]))
    np.testing.assert_allclose(new_ankle, [0, -800, 0], atol=1e-6)
    assert new_knee[2] > 100  # forward, not back
    _, far = _solve(hip, knee + [0, 0, 50], ankle, np.array([0.0, -2000, 0]))
    np.testing.assert_allclose(_unit(far), [0, -1, 0], atol=1e-3)
    _, at_hip = _solve(hip, knee, ankle + [0, 0, 10], hip)  # no reach at all: no NaN
    assert np.isfinite(at_hip).all()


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


def _gliding_stance(skeleton_name: str, frames: int = 40, speed_mm_s: float = 200.0):
    """A standing pose, knees bent forward, whose root glides forward: both feet skate."""
    skeleton = get_skeleton(skeleton_name)
    rows = np.zeros((frames, skeleton.frame_width))
    for side, sign in (("Left", 1), ("Right", -1)):
        rows[:, 3 + 3 * skeleton.index(f"{side}UpLeg")] = 0.5  # thigh forward (about x)
        rows[:, 3 + 3 * skeleton.index(f"{side}Leg")] = -1.0  # the shin back
        rows[:, 5 + 3 * skeleton.index(f"{side}UpLeg")] = 0.05 * sign
    rows[:, 2] = np.arange(frames) * speed_mm_s / RATE
    rows[:, 1] = 850.0
    return skeleton, rows


def _ground_slide(positions, joint):
    return np.abs(positions[:, joint, [0, 2]] - positions[:1, joint, [0, 2]]).max()


@pytest.mark.parametrize("skeleton_name", ["h36m", "cmu"])
def test_skating_feet_are_held_still_and_nothing_else_moves(skeleton_name):
    skeleton, rows = _gliding_stance(skeleton_name)
    before = forward_kinematics(rows, skeleton)
    locked = lock_planted_feet(rows, skeleton, rate_hz=RATE)
    after = forward_kinematics(locked, skeleton)
    np.testing.assert_array_equal(locked[0], rows[0])  # the cut is the observed pose
    for side in ("Left", "Right"):
        for name in ("Foot", "ToeBase"):
            joint = skeleton.index(side + name)
            assert _ground_slide(after, joint) < 1.0 < _ground_slide(before, joint)
        hip, knee, ankle = (skeleton.index(side + n) for n in ("UpLeg", "Leg", "Foot"))
        line = after[:, ankle] - after[:, hip]
        t = np.sum((after[:, knee] - after[:, hip]) * line, -1) / np.sum(line * line, -1)
        off_line = after[:, knee] - (after[:, hip] + t[:, None] * line)
        assert np.all(off_line[:, 2] > 10.0)  # the knees still bend forward
    leg_joints = [skeleton.index(side + name) for side in ("Left", "Right") for name in LEG_JOINTS]
    leg_columns = np.concatenate([np.arange(3 + 3 * j, 6 + 3 * j) for j in leg_joints])
    others = np.setdiff1d(np.arange(skeleton.frame_width), leg_columns)
    np.testing.assert_array_equal(locked[:, others], rows[:, others])
    # A leg kept at the take's pose is not bent.
    held = lock_planted_feet(rows, skeleton, RATE, held=[skeleton.index("LeftLeg")])
    left = [3 + 3 * skeleton.index("Left" + n) + k for n in LEG_JOINTS for k in range(3)]
    np.testing.assert_array_equal(held[:, left], rows[:, left])


def test_a_toe_stays_where_it_was_while_the_foot_turns_on_it():
    skeleton, rows = _gliding_stance("h36m", frames=30, speed_mm_s=0.0)
    rows[:, 4 + 3 * skeleton.index("LeftFoot")] = np.linspace(0, 0.4, 30)  # the foot yaws
    before = forward_kinematics(rows, skeleton)
    after = forward_kinematics(lock_planted_feet(rows, skeleton, RATE), skeleton)
    toe, ankle = skeleton.index("LeftToeBase"), skeleton.index("LeftFoot")
    assert _ground_slide(after, toe) < 1.0 < 20.0 < _ground_slide(before, toe)
    np.testing.assert_allclose(after[:, ankle], before[:, ankle], atol=1e-6)
    length = np.linalg.norm(skeleton.offsets_mm[toe])
    np.testing.assert_allclose(np.linalg.norm(after[:, toe] - after[:, ankle], axis=-1), length)
    assert np.abs(after[:, toe, 1] - before[0, toe, 1]).max() < 20.0


def test_a_toe_stays_while_its_heel_lifts_and_lets_go_where_the_foot_cannot_reach():
    # The ankle rises and moves on over a toe that should stay: the free foot pitches
    # only half as far as it should, so its toe slides forward and up.
    skeleton, rows = _gliding_stance("h36m", frames=40, speed_mm_s=0.0)
    toe, ankle = skeleton.index("LeftToeBase"), skeleton.index("LeftFoot")
    length = np.linalg.norm(skeleton.offsets_mm[toe])
    start = forward_kinematics(rows[:1], skeleton)[0]
    pitch = np.linspace(0, 0.5, 40)  # the foot about the toe, radians
    ankle_path = start[toe] + length * np.stack(
        [0 * pitch, np.sin(pitch), -np.cos(pitch)], -1) - start[ankle]
    rows[:, 0:3] += ankle_path  # the whole body carried with the ankle
    leg_pitch = forward_kinematics(rows, skeleton)
    rows[:, 3 + 3 * ankle] = 0.5 * pitch  # half the pitch the toe needs: it slides
    before = forward_kinematics(rows, skeleton)
    after = forward_kinematics(lock_planted_feet(rows, skeleton, RATE), skeleton)
    np.testing.assert_allclose(leg_pitch[:, ankle], before[:, ankle])
    held = before[:, toe, 1] - before[0, toe, 1] <= 20.0  # frames the toe counts as down
    assert held[:5].all()
    slid = np.abs(after[held, toe][:, [0, 2]] - after[0, toe, [0, 2]]).max()
    assert slid < 1.0 < _ground_slide(before[held], toe)
    np.testing.assert_allclose(np.linalg.norm(after[:, toe] - after[:, ankle], axis=-1), length)
    assert after[:, toe, 1].min() >= before[0, toe, 1] - 20.0  # never into the floor


def test_a_swing_is_left_alone_and_a_longer_horizon_keeps_the_frames_before_it():
    skeleton, rows = _gliding_stance("h36m", speed_mm_s=3 * TUNING.planted_speed_mm_s)
    np.testing.assert_array_equal(lock_planted_feet(rows, skeleton, RATE), rows)
    skeleton, rows = _gliding_stance("h36m", frames=60)
    rows[30:, 1] -= np.linspace(0, 200, 30)  # later the body sinks: a lower floor later on
    rows[30:, 3 + 3 * skeleton.index("LeftUpLeg")] += np.linspace(0, -0.6, 30)  # a step
    whole = lock_planted_feet(rows, skeleton, RATE)
    np.testing.assert_allclose(lock_planted_feet(rows[:40], skeleton, RATE), whole[:40])


def test_a_foot_in_the_air_at_the_cut_is_not_planted_where_the_history_shows_the_floor():
    skeleton, rows = _gliding_stance("h36m", frames=50, speed_mm_s=100.0)
    rows[25:, 1] += 150.0  # lifted from the cut on (a jump's rise)
    future = lock_planted_feet(rows, skeleton, RATE, fixed_rows=26)
    np.testing.assert_array_equal(future, rows)  # nothing is within 2 cm of that floor
    alone = lock_planted_feet(rows[25:], skeleton, RATE)  # without the history
    assert not np.array_equal(alone, rows[25:])


def test_a_knee_that_bent_forward_does_not_snap_back_when_the_target_moves_ahead():
    # A leg tilted back 15 degrees, its knee a little forward of the hip-ankle line, and
    # the ankle's pin ahead of it: the knee must stay forward, not hyperextend.
    def direction(degrees):  # in the sagittal plane, from straight down; + is forward
        r = np.radians(degrees)
        return np.array([0.0, -np.cos(r), np.sin(r)])

    hip = np.zeros(3)
    knee = hip + 440 * direction(-10)
    ankle = knee + 450 * direction(-20)
    for ahead in (20.0, 80.0, 150.0):
        target = ankle + [0.0, 0.0, ahead]
        new_knee, new_ankle = _solve(hip, knee, ankle, target)
        np.testing.assert_allclose(new_ankle, target, atol=1e-6)
        line = _unit(target - hip)
        off = (new_knee - hip) - np.dot(new_knee - hip, line) * line
        assert off[2] > 0  # forward of the line, as it was


def test_a_toe_left_behind_lets_go_instead_of_turning_the_foot_around():
    # The body glides on while the left thigh swings forward, lifting the ankle, and the
    # foot pitches down so its toe stays at the floor: held where it was, the toe is soon
    # out of the foot's reach; the contact ends instead of the foot turning backwards.
    skeleton, rows = _gliding_stance("h36m", frames=50, speed_mm_s=150.0)
    toe, ankle = skeleton.index("LeftToeBase"), skeleton.index("LeftFoot")
    rows[:, 3 + 3 * skeleton.index("LeftUpLeg")] += np.linspace(0, 0.45, 50)
    pitches = np.linspace(-1.5, 1.5, 301)
    heights = np.empty((len(pitches), 50))
    for i, pitch in enumerate(pitches):  # the foot's pitch that keeps the toe down
        trial = rows.copy()
        trial[:, 3 + 3 * ankle] = pitch
        heights[i] = forward_kinematics(trial, skeleton)[:, toe, 1]
    floor = forward_kinematics(rows[:1], skeleton)[0, toe, 1]
    rows[:, 3 + 3 * ankle] = pitches[np.argmin(np.abs(heights - floor), axis=0)]
    before = forward_kinematics(rows, skeleton)
    assert (before[:, ankle, 1] - before[0, ankle, 1]).max() > 40.0  # the heel is up
    assert np.abs(before[:, toe, 1] - floor).max() < 5.0  # the toe is down
    after = forward_kinematics(lock_planted_feet(rows, skeleton, RATE), skeleton)
    foot_before = _unit(before[:, toe] - before[:, ankle])
    foot_after = _unit(after[:, toe] - after[:, ankle])
    turned = np.degrees(np.arccos(np.clip(np.sum(foot_before * foot_after, -1), -1, 1)))
    assert turned.max() < 60.0
    assert np.all(after[:, toe, 2] > after[:, ankle, 2])  # the toe stays ahead of the heel
