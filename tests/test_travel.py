import numpy as np
import pytest

from motion_core import root_travel as travel
from motion_core.root_motion import rows_to_absolute, rows_to_trajectory
from motion_core.rotations import expmap_to_rotmat
from motion_core.sample_takes import walk_cycle
from motion_core.skeleton import H36M
from motion_core.tuning import TUNING

HISTORY, HORIZON = 50, 25  # 2 s and 1 s at 25 Hz


def test_the_gain_scales_the_feet_push_onto_the_roots_path():
    pushed = np.array([[0.0, 10.0], [1.0, 12.0], [np.nan, np.nan], [0.0, 0.0]])
    observed = np.array([[0.0, 12.5], [1.25, 15.0], [0.0, 99.0], [0.0, 0.0]])
    assert travel.leg_gain(observed, pushed) == pytest.approx(1.25)  # the flight not counted
    observed[3, 1] = 5.5  # a step the feet did not push (a back push dropped) counts too
    assert travel.leg_gain(observed, pushed) == pytest.approx((1.25 * 1 + 33 * 22) / 485)
    assert travel.leg_gain(np.zeros((4, 2)), pushed) == 0.0  # feet push, the root stays put
    assert travel.leg_gain(observed, np.full((4, 2), np.nan)) == 1.0  # no foot was down
    assert travel.leg_gain(100 * observed, pushed) == TUNING.max_leg_gain


def test_steps_back_against_the_way_of_travel_are_dropped():
    steps = np.array([[1.0, 2.0], [1.0, -2.0], [-3.0, 0.0]])
    way = np.array([[0.0, 1.0], [0.0, 1.0], [0.0, 0.0]])
    np.testing.assert_allclose(travel.without_backward(steps, way),
                               [[1.0, 2.0], [1.0, 0.0], [-3.0, 0.0]])


def test_the_planted_foot_pushing_on_pushes_and_a_flight_has_no_push():
    offsets = np.zeros((4, 3, 3))
    offsets[:, 0, 2] = [0.0, -10.0, -20.0, -30.0]  # foot 0 on the floor, going back
    offsets[:, 1, 2] = [0.0, 5.0, 10.0, 15.0]  # foot 1 landing, still swinging forward
    offsets[:, 1, 1] = [0.0, -1.0, -2.0, 300.0]  # and lower than foot 0
    offsets[:, 2, 1] = 300.0  # foot 2 in the air
    offsets[3, 0, 1] = 300.0  # foot 0 lifts for the last step: none is on the floor
    way = np.tile([0.0, 1.0], (3, 1))
    steps = travel.pushed_steps(offsets, np.zeros(4), np.full(3, -2.0), False, way)
    np.testing.assert_allclose(steps[:2], [[0.0, 10.0], [0.0, 10.0]])  # foot 0, not the lowest
    assert np.isnan(steps[2]).all()
    grounded = travel.pushed_steps(offsets, np.zeros(4), np.full(3, -2.0), True, way)
    np.testing.assert_allclose(grounded[2], [0.0, 10.0])  # the lowest (foot 0) when grounded


def _walk(scale: float = 1.0, in_place: bool = False):
    """The generated walk's rows and root, its ground path scaled by ``scale`` (a rig
    whose legs are longer for its size) or held (an in-place clip)."""
    rows = walk_cycle(H36M, (HISTORY + HORIZON) / 25)
    positions, rotations = rows_to_trajectory(rows, H36M)
    positions[:, [0, 2]] *= 0.0 if in_place else scale
    return rows, positions, rotations


def _carried(scale: float = 1.0, in_place: bool = False):
    """The walk's ground path after its first 2 s as its feet carry it, and the truth's."""
    rows, positions, rotations = _walk(scale, in_place)
    past = slice(0, HISTORY)
    path = travel.ground_on_planted_feet(
        H36M, rows[past], (positions[past], rotations[past]), rows[HISTORY:],
        (positions[HISTORY:], rotations[HISTORY:]), 25.0,
    )
    return path, positions[HISTORY - 1 :, [0, 2]]


def test_a_walks_path_is_carried_by_its_feet_as_far_as_its_history_went():
    path, truth = _carried()
    went = np.linalg.norm(truth[-1] - truth[0])
    # Within a stride's unevenness (the walk's landing foot still swings forward).
    assert np.linalg.norm(path[-1] - truth[-1]) < 0.2 * went
    assert np.all(np.diff(path[:, 1]) > -1e-3)  # never back along +Z (to float error)
    # A rig whose legs are longer for its size strides further: its history says so.
    longer, longer_truth = _carried(1.2)
    ratio = np.linalg.norm(longer[-1] - longer_truth[0]) / np.linalg.norm(path[-1] - truth[0])
    assert ratio == pytest.approx(1.2, rel=0.02)


def test_an_in_place_clip_stays_in_place_whatever_its_feet_do():
    path, _ = _carried(in_place=True)
    np.testing.assert_allclose(path, 0.0, atol=1e-6)


def test_the_sample_walks_planted_ankle_stays_where_it_landed():
    frames = rows_to_absolute(walk_cycle(H36M, 4.0), H36M)
    rotations = expmap_to_rotmat(frames[:, 3:6]).swapaxes(-1, -2)
    ankles = travel.foot_offsets(frames, H36M, rotations)[:, :2] + frames[:, None, :3]
    lower = np.argmin(ankles[..., 1], axis=-1)
    speed = np.linalg.norm(np.diff(ankles[..., [0, 2]], axis=0), axis=-1) * 25.0  # (T-1, 2)
    planted = speed[np.arange(len(speed)), lower[1:]]
    walking = np.linalg.norm(frames[-1, [0, 2]] - frames[0, [0, 2]]) / 4.0
    assert np.median(planted) < 0.05 * walking
