import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from motion_core import datasets, runtime
from motion_core.continuation import continue_motion
from motion_core.kinematics import forward_kinematics
from motion_core.mirror import counterpart_name, counterparts, halfway_rows, mirrored_rows
from motion_core.motion import CanonicalMotion
from motion_core.root_motion import rows_to_absolute
from motion_core.skeleton import CMU, H36M

MIRROR = np.diag([-1.0, 1.0, 1.0])


@pytest.mark.parametrize(
    "name, other",
    [("LeftArm", "RightArm"), ("RightToeBase_end", "LeftToeBase_end"), ("LThumb", "RThumb"),
     ("R_Wrist_End", "L_Wrist_End"), ("LHipJoint", "RHipJoint"), ("Spine1", "Spine1"),
     ("LowerBack", "LowerBack"), ("Head", "Head")],
)
def test_counterpart_names(name, other):
    assert counterpart_name(name) == other


@pytest.mark.parametrize("skeleton, midline", [(H36M, 6), (CMU, 8)])
def test_every_joint_pairs_with_one_on_the_other_side(skeleton, midline):
    partners = counterparts(skeleton)
    np.testing.assert_array_equal(partners[partners], np.arange(skeleton.num_joints))
    assert (partners == np.arange(skeleton.num_joints)).sum() == midline
    for joint, partner in enumerate(partners):
        assert skeleton.joint_names[partner] == counterpart_name(skeleton.joint_names[joint])


@pytest.mark.parametrize("skeleton", [H36M, CMU])
def test_a_mirrored_rotation_is_the_rotation_seen_in_a_mirror(skeleton):
    rng = np.random.default_rng(0)
    rows = rng.normal(0, 1.0, (4, skeleton.frame_width))
    mirrored = mirrored_rows(rows, skeleton)
    np.testing.assert_array_equal(mirrored_rows(mirrored, skeleton), rows)
    partners = counterparts(skeleton)
    for joint in range(skeleton.num_joints):
        seen = MIRROR @ Rotation.from_rotvec(rows[:, skeleton.expmap_columns(joint)]).as_matrix()
        np.testing.assert_allclose(
            Rotation.from_rotvec(mirrored[:, skeleton.expmap_columns(partners[joint])]).as_matrix(),
            seen @ MIRROR, atol=1e-12,
        )
    np.testing.assert_array_equal(mirrored[:, :3], rows[:, :3] * [-1, 1, 1])


def test_a_mirrored_h36m_pose_is_the_pose_in_a_mirror():
    # H3.6M's rest pose is left-right symmetric except the wrist ends (100 / 137.5 mm).
    rng = np.random.default_rng(1)
    rows = rng.normal(0, 0.5, (6, H36M.frame_width))
    symmetric = [j for j, name in enumerate(H36M.joint_names) if "Wrist_End" not in name]
    got = forward_kinematics(mirrored_rows(rows, H36M), H36M)[:, counterparts(H36M)]
    expected = forward_kinematics(rows, H36M) @ MIRROR
    np.testing.assert_allclose(got[:, symmetric], expected[:, symmetric], atol=0.02)  # mm


def test_halfway_is_scipys_slerp_at_one_half():
    rng = np.random.default_rng(2)
    first, second = rng.normal(0, 1.0, (2, 5, H36M.frame_width))
    got = halfway_rows(first, second)
    np.testing.assert_allclose(got[:, :3], (first[:, :3] + second[:, :3]) / 2)
    for joint in range(H36M.num_joints):
        columns = H36M.expmap_columns(joint)
        for row in range(5):
            ends = Rotation.from_rotvec([first[row, columns], second[row, columns]])
            expected = Slerp([0.0, 1.0], ends)([0.5])[0]
            angle = (Rotation.from_rotvec(got[row, columns]) * expected.inv()).magnitude()
            assert angle < 1e-7


@pytest.mark.parametrize("model, take", [
    ("dgcn-h36m", datasets.h36m_take(5, "walking", 1)),
    ("cha-h36m", datasets.h36m_take(5, "eating", 1)),
])
def test_the_mirror_of_a_take_continues_as_the_mirror_of_its_continuation(data_root, model, take):
    # The add-on averages the model's continuation of the take with that of its mirror
    # image, so which side of the body moves does not change what a motion continues as.
    rows = datasets.load_take(take, data_root)
    skeleton = H36M
    absolute = rows_to_absolute(rows[200:260], skeleton)
    predictor = runtime.load(model)
    options = dict(root="in_place", self_check=False, long_method="model")
    take = CanonicalMotion.from_frames(absolute, skeleton, predictor.rate_hz)
    got = continue_motion(take.with_frames(mirrored_rows(absolute, skeleton)),
                          predictor, 25, **options).motion.frames
    expected = mirrored_rows(continue_motion(take, predictor, 25, **options).motion.frames,
                             skeleton)
    positions = [forward_kinematics(f, skeleton, zero_root=True) for f in (got, expected)]
    np.testing.assert_allclose(positions[0], positions[1], atol=1e-3)  # mm
