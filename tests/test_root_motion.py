import numpy as np
import pytest

from motion_core import datasets
from motion_core.kinematics import forward_kinematics
from motion_core.root_motion import CMU_POSITION_SCALE, rows_to_trajectory, trajectory_to_rows
from motion_core.rotations import expmap_to_rotmat
from motion_core.skeleton import CMU, H36M


def world_joints(rows, skeleton, steps_per_row):
    positions, rotations = rows_to_trajectory(rows, skeleton, steps_per_row)
    body = forward_kinematics(rows, skeleton, zero_root=True)
    return np.einsum("tij,tkj->tki", rotations, body) + positions[:, None]


@pytest.mark.parametrize(
    ("skeleton", "take", "full_rate"),
    [
        (H36M, datasets.h36m_take(5, "walking", 1), True),
        (H36M, datasets.h36m_take(5, "walking", 1), False),
        (CMU, datasets.cmu_take("test", "walking", 1), False),
    ],
    ids=["h36m-50hz", "h36m-25hz", "cmu"],
)
def test_integrated_root_keeps_the_stance_foot_still(data_root, skeleton, take, full_rate):
    rows = datasets.load_take(take, data_root, full_rate=full_rate)[:600]
    steps = 1 if full_rate else 2
    joints = world_joints(rows, skeleton, steps)
    foot = joints[:, skeleton.index("LeftToeBase")]
    hips = joints[:, 0]
    foot_speed = np.linalg.norm(np.diff(foot, axis=0), axis=1)
    hip_speed = np.linalg.norm(np.diff(hips, axis=0), axis=1)
    # The planted foot moves far less than the hips: the root really travels.
    assert np.percentile(foot_speed, 10) < 0.15 * np.median(hip_speed)
    assert np.median(hip_speed) * (50 if full_rate else 25) > 500  # mm/s: walking pace


@pytest.mark.parametrize("skeleton", [H36M, CMU])
@pytest.mark.parametrize("steps", [1, 2])
def test_rows_and_trajectory_round_trip(skeleton, steps):
    rng = np.random.default_rng(4)
    t = np.arange(40)
    positions = np.stack([300 * np.sin(0.05 * t), 900 + 20 * np.cos(0.3 * t), 45.0 * t], -1)
    expmaps = np.stack([0.1 * np.sin(0.2 * t), 0.04 * t, 0.05 * np.cos(0.1 * t)], -1) + rng.normal(
        scale=0.01, size=(40, 3)
    )
    rotations = expmap_to_rotmat(expmaps).swapaxes(-1, -2)
    rows = np.zeros((40, skeleton.frame_width))
    rows[:, :6] = trajectory_to_rows(positions, rotations, skeleton, steps)
    back_p, back_r = rows_to_trajectory(rows, skeleton, steps, positions[0], rotations[0])
    np.testing.assert_allclose(back_p, positions, atol=1e-8)
    np.testing.assert_allclose(back_r, rotations, atol=1e-10)
    if skeleton is CMU:
        np.testing.assert_allclose(rows[:, :3], positions / CMU_POSITION_SCALE)


@pytest.mark.parametrize("skeleton", [H36M, CMU])
def test_absolute_rows_round_trip(data_root, skeleton):
    from motion_core.root_motion import absolute_to_rows, rows_to_absolute

    take = (
        datasets.h36m_take(5, "eating", 1)
        if skeleton is H36M
        else datasets.cmu_take("test", "soccer", 1)
    )
    rows = datasets.load_take(take, data_root)[:80]
    absolute = rows_to_absolute(rows, skeleton)
    np.testing.assert_array_equal(absolute[:, 6:], rows[:, 6:])
    back = absolute_to_rows(absolute, skeleton)
    np.testing.assert_allclose(back[1:], rows[1:], atol=1e-8)  # row 0's delta precedes the take
