import numpy as np
import pytest

from motion_core import datasets
from motion_core.kinematics import (
    CANONICAL_TO_BLENDER,
    canonical_to_blender,
    forward_kinematics,
    forward_kinematics_with_rotations,
)
from motion_core.rotations import expmap_to_rotmat
from motion_core.skeleton import CMU, H36M


def row_vector_reference(frame, skeleton):
    """Martinez et al.'s reference form, one frame, row vectors, written out plainly."""
    positions, rotations = [], []
    for j in range(skeleton.num_joints):
        r = expmap_to_rotmat(frame[3 + 3 * j : 6 + 3 * j])
        if skeleton.parents[j] < 0:
            positions.append(skeleton.offsets_mm[j] + frame[:3])
            rotations.append(r)
        else:
            p = skeleton.parents[j]
            positions.append(skeleton.offsets_mm[j] @ rotations[p] + positions[p])
            rotations.append(r @ rotations[p])
    return np.array(positions)


@pytest.fixture(scope="module")
def real_frames(data_root):
    h36m = datasets.load_take(datasets.h36m_take(5, "walking", 1), data_root)[::40]
    cmu = datasets.load_take(datasets.cmu_take("test", "basketball", 1), data_root)[::40]
    return {"h36m": h36m, "cmu": cmu}


@pytest.mark.parametrize("skeleton", [H36M, CMU], ids=["h36m", "cmu"])
def test_matches_the_row_vector_reference_on_real_frames(real_frames, skeleton):
    frames = real_frames[skeleton.name]
    expected = np.stack([row_vector_reference(f, skeleton) for f in frames])
    np.testing.assert_allclose(forward_kinematics(frames, skeleton), expected, atol=1e-8)


@pytest.mark.parametrize("skeleton", [H36M, CMU], ids=["h36m", "cmu"])
def test_bone_lengths_equal_offset_norms(real_frames, skeleton):
    positions = forward_kinematics(real_frames[skeleton.name], skeleton)
    bones = positions[:, 1:] - positions[:, skeleton.parents[1:]]
    np.testing.assert_allclose(
        np.linalg.norm(bones, axis=-1),
        np.broadcast_to(np.linalg.norm(skeleton.offsets_mm[1:], axis=-1), bones.shape[:2]),
        atol=1e-8,
    )


def test_root_zeroed_s5_stands_upright_facing_plus_z(data_root):
    frames = datasets.load_take(datasets.h36m_take(5, "walking", 1), data_root)
    p = forward_kinematics(frames, H36M, zero_root=True)
    head, hips = p[:, H36M.index("Head")], p[:, 0]
    feet = p[:, [H36M.index("LeftFoot"), H36M.index("RightFoot")]]
    assert np.all(head[:, 1] > hips[:, 1] + 400)  # Y up
    assert np.all(feet[..., 1] < hips[:, None, 1] - 600)
    toes = p[:, H36M.index("RightToeBase")] - p[:, H36M.index("RightFoot")]
    assert np.median(toes[:, 2]) > 0  # the feet point +Z: the character faces +Z
    right_hip = p[:, H36M.index("RightUpLeg")]
    assert np.all(right_hip[:, 0] < 0)  # right side on -X


def test_global_rotations_are_consistent_with_positions(real_frames):
    positions, rotations = forward_kinematics_with_rotations(real_frames["h36m"], H36M)
    for j in range(1, H36M.num_joints):
        p = H36M.parents[j]
        np.testing.assert_allclose(
            positions[:, j], positions[:, p] + rotations[:, p] @ H36M.offsets_mm[j], atol=1e-9
        )


def test_wrong_width_is_refused():
    with pytest.raises(ValueError, match="99 values"):
        forward_kinematics(np.zeros((2, 117)), H36M)


def test_change_of_basis_to_blender():
    # canonical up (Y) -> Blender up (Z); canonical forward (+Z) -> Blender forward (-Y)
    np.testing.assert_allclose(canonical_to_blender(np.array([0, 1000.0, 0])), [0, 0, 1])
    np.testing.assert_allclose(canonical_to_blender(np.array([0, 0, 1000.0])), [0, -1, 0])
    np.testing.assert_allclose(CANONICAL_TO_BLENDER @ CANONICAL_TO_BLENDER.T, np.eye(3))
    assert np.isclose(np.linalg.det(CANONICAL_TO_BLENDER), 1.0)
