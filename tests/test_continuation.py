import numpy as np
import pytest

from motion_core import runtime
from motion_core.continuation import (
    blend_seam,
    continue_motion,
    continue_root,
    heading,
    yaw_matrix,
)  # fmt: skip
from motion_core.root_motion import rows_to_trajectory, trajectory_to_rows
from motion_core.rotations import expmap_to_rotmat, geodesic_angle
from motion_core.sample_takes import walk_cycle
from motion_core.skeleton import CMU, H36M


def turning_path(frames=60, turn_per_frame=0.02, speed=40.0):
    """A root walking forward (mm a frame) while turning left at a constant rate."""
    yaw = turn_per_frame * np.arange(frames)
    step = speed * np.stack([np.sin(yaw), np.zeros(frames), np.cos(yaw)], -1)
    positions = np.cumsum(step, axis=0) + [0.0, 900.0, 0.0]
    return positions, yaw_matrix(yaw)


def test_heading_of_a_yaw():
    angles = np.array([0.0, 0.5, -2.0, 3.0])
    np.testing.assert_allclose(heading(yaw_matrix(angles)), angles, atol=1e-12)


def test_root_continues_speed_and_turning_rate():
    positions, rotations = turning_path()
    observed, truth = (positions[:50], rotations[:50]), (positions[50:], rotations[50:])
    got_p, got_r = continue_root(observed, truth, "continue")
    np.testing.assert_allclose(np.unwrap(heading(got_r)), 0.02 * np.arange(50, 60), atol=1e-9)
    np.testing.assert_allclose(got_p, truth[0], atol=1e-6)


def test_root_in_place_stays_at_the_cut():
    positions, rotations = turning_path()
    got_p, got_r = continue_root(
        (positions[:50], rotations[:50]), (positions[50:], rotations[50:]), "in_place"
    )
    np.testing.assert_allclose(got_p[:, [0, 2]], np.repeat(positions[49:50, [0, 2]], 10, 0))
    np.testing.assert_allclose(heading(got_r), 0.02 * 49, atol=1e-9)
    with pytest.raises(ValueError, match="root motion must be one of"):
        continue_root((positions, rotations), (positions, rotations), "fly")


def test_blend_removes_the_pop_and_fades_out():
    take = walk_cycle(H36M, seconds=3)
    observed = take[:50]
    popped = take[50:60].copy()
    popped[:, 3:] += 0.3  # a prediction that starts away from the observed motion

    def joints(frames):
        return expmap_to_rotmat(frames[..., 3:].reshape(frames.shape[:-1] + (32, 3)))

    blended = blend_seam(observed, popped, blend_frames=4)
    seam_jump = geodesic_angle(joints(observed[-1]), joints(blended[0])).max()
    raw_jump = geodesic_angle(joints(observed[-1]), joints(popped[0])).max()
    assert seam_jump < raw_jump / 3
    np.testing.assert_allclose(blended[4:], popped[4:])


@pytest.mark.parametrize("skeleton", [H36M, CMU])
def test_a_turning_walk_keeps_walking_and_turning(skeleton):
    take = walk_cycle(skeleton, seconds=4)
    positions, rotations = turning_path(100, speed=48.0)
    take[:, :6] = trajectory_to_rows(positions, rotations, skeleton)
    start = (positions[0], rotations[0])
    result = continue_motion(
        take[:50], runtime.load("zero-velocity"), 25, blend_frames=0, start=start
    )
    assert result.frames.shape == (25, skeleton.frame_width) and result.model == "zero-velocity"
    np.testing.assert_allclose(
        result.root_positions[:, [0, 2]], positions[50:75, [0, 2]], atol=1e-6
    )
    np.testing.assert_allclose(
        np.unwrap(heading(result.root_rotations)), 0.02 * np.arange(50, 75), atol=1e-9
    )
    # The rows carry the same trajectory, decoded the data set's way.
    back = rows_to_trajectory(
        np.concatenate([take[:50], result.frames]),
        skeleton,
        start_position=start[0],
        start_rotation=start[1],
    )
    np.testing.assert_allclose(back[0][50:], result.root_positions, atol=1e-6)
