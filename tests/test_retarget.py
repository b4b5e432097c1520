"""Retargeting maths without Blender: a synthetic rig built here with numpy stands
for an armature (bone rest matrices with arbitrary rolls, an object transform)."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from motion_core import retarget
from motion_core.kinematics import CANONICAL_TO_BLENDER as C
from motion_core.kinematics import forward_kinematics_with_rotations
from motion_core.motion import CanonicalMotion
from motion_core.rotations import BLENDER_EULER_ORDERS, expmap_to_rotmat, geodesic_angle
from motion_core.skeleton import CMU, H36M
from sample_rigs.poses import rest_frame

RNG = np.random.default_rng(11)


def transform(rotation=None, location=(0, 0, 0), scale=1.0):
    m = np.eye(4)
    m[:3, :3] = scale * (np.eye(3) if rotation is None else rotation)
    m[:3, 3] = location
    return m


def random_motion(skeleton, frames=20, spread=0.6, seed=0):
    rng = np.random.default_rng(seed)
    expmaps = spread * rng.standard_normal((frames, skeleton.num_joints, 3)) / np.sqrt(3)
    roots = np.cumsum(rng.standard_normal((frames, 3)) * 30, 0) + [0, 900, 0]
    return CanonicalMotion(roots, expmaps, skeleton, 25.0)


class SyntheticRig:
    """One bone per joint; bone frames are the joint's canonical frame turned by a
    random roll; rest pose from ``sample_rigs.poses``; object transform ``world``."""

    def __init__(self, skeleton, rest="zero", world=None, scale=0.001, seed=1):
        self.skeleton, self.scale = skeleton, scale
        self.world = transform() if world is None else world
        self.roll = Rotation.random(skeleton.num_joints, random_state=seed).as_matrix()
        self.rest = rest_frame(skeleton, rest)
        rest_pose = CanonicalMotion.from_frames(self.rest[None], skeleton, 25.0)
        self.rest_world = self.pose_world(rest_pose)[0]

    def pose_world(self, motion):
        """World pose matrices for canonical motion, by construction: bone rotation
        C G C.T roll (in the object), head at scale * C p. -> (T, J, 4, 4)."""
        positions, globals_ = forward_kinematics_with_rotations(motion.frames, self.skeleton)
        local = np.zeros(globals_.shape[:-2] + (4, 4))
        local[..., :3, :3] = C @ globals_ @ C.T @ self.roll
        local[..., :3, 3] = self.scale * positions @ C.T
        local[..., 3, 3] = 1.0
        return self.world @ local

    def bind(self, joint_bones=None, fill=None):
        joint_bones = np.arange(self.skeleton.num_joints) if joint_bones is None else joint_bones
        return retarget.bind_rig(self.skeleton, joint_bones, self.rest_world, fill)


def angles(expmaps_a, expmaps_b):
    return geodesic_angle(expmap_to_rotmat(expmaps_a), expmap_to_rotmat(expmaps_b))


# ---- rotation channels ---------------------------------------------------------------
def scipy_rotation(channels: np.ndarray, mode: str) -> np.ndarray:
    """Blender rotation channels read by scipy. (N, 4|3) -> (N, 3, 3)."""
    if mode == "QUATERNION":
        return Rotation.from_quat(channels[:, [1, 2, 3, 0]]).as_matrix()
    if mode == "AXIS_ANGLE":
        return Rotation.from_rotvec(channels[:, :1] * channels[:, 1:]).as_matrix()
    # Blender's "XYZ" applies X first about fixed axes: scipy's extrinsic "xyz".
    angles = channels[:, ["XYZ".index(a) for a in mode]]
    return Rotation.from_euler(mode.lower(), angles).as_matrix()


@pytest.mark.parametrize("mode", retarget.ROTATION_MODES)
def test_rotation_channels_match_scipy(mode):
    rotations = Rotation.random(500, random_state=2)
    channels = retarget.rotation_to_channels(rotations.as_matrix(), mode)
    np.testing.assert_allclose(scipy_rotation(channels, mode), rotations.as_matrix(), atol=1e-10)


@pytest.mark.parametrize("mode", retarget.ROTATION_MODES)
def test_rotation_channels_are_continuous(mode):
    """Two and a half turns about a wobbling axis, in steps of 0.05 rad: no channel jumps,
    and the first value follows on from the previous one given (here wound by a turn).
    Euler orders turn about their first axis (about the middle one they would pass
    gimbal lock, where no Euler path is smooth)."""
    t = np.linspace(0, 5 * np.pi, 315)
    axis = np.stack([0.3 * np.sin(t / 3), 0.2 * np.cos(t / 2), np.ones_like(t)], -1)
    if mode in BLENDER_EULER_ORDERS:
        axis = np.roll(axis, "XYZ".index(mode[0]) - 2, axis=-1)
    axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
    rotations = Rotation.from_rotvec(axis * t[:, None]).as_matrix()
    channels = retarget.rotation_to_channels(rotations[1:], mode)
    assert np.abs(np.diff(channels, axis=0)).max() < 0.2
    previous = channels[0].copy()
    if mode == "QUATERNION":
        previous = -previous  # the other hemisphere: the keys must follow it
    else:
        previous[0 if mode == "AXIS_ANGLE" else 2] += 2 * np.pi
    following = retarget.rotation_to_channels(rotations[2:], mode, previous)
    assert np.abs(following[0] - previous).max() < 0.2
    assert np.abs(np.diff(following, axis=0)).max() < 0.2
    np.testing.assert_allclose(scipy_rotation(following, mode), rotations[2:], atol=1e-10)


# ---- binding -----------------------------------------------------------------------
def test_kabsch_and_swing_match_scipy():
    truth = Rotation.random(random_state=5)
    u = RNG.standard_normal((6, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    np.testing.assert_allclose(retarget._kabsch(u, truth.apply(u)), truth.as_matrix(), atol=1e-12)
    a, b = u[0], u[1]
    swing = retarget.swing_rotation(a, b)
    np.testing.assert_allclose(swing @ a, b, atol=1e-12)
    expected, _ = Rotation.align_vectors(b[None], a[None])  # the smallest rotation a -> b
    np.testing.assert_allclose(swing, expected.as_matrix(), atol=1e-9)
    np.testing.assert_allclose(retarget.swing_rotation(a, -a) @ a, -a, atol=1e-12)


@pytest.mark.parametrize("skeleton", [H36M, CMU], ids=["h36m", "cmu"])
@pytest.mark.parametrize("rest", ["zero", "t", "a"])
def test_bind_recovers_rest_pose_and_scale(skeleton, rest):
    rig = SyntheticRig(skeleton, rest, world=transform(scale=2.5, location=(3, -1, 2)))
    binding = rig.bind()
    expected = forward_kinematics_with_rotations(rig.rest, skeleton)[1]
    assert geodesic_angle(binding.rest_rotations, expected).max() < 1e-9
    assert binding.rig_scale == pytest.approx(0.0025, rel=1e-12)


@pytest.mark.parametrize("skeleton", [H36M, CMU], ids=["h36m", "cmu"])
@pytest.mark.parametrize("rest", ["zero", "a"])
def test_world_pose_to_canonical_and_back(skeleton, rest):
    motion = random_motion(skeleton)
    rig = SyntheticRig(skeleton, rest, world=transform(scale=1.3))
    binding = rig.bind()
    world = rig.pose_world(motion)
    read = retarget.canonical_from_world_pose(binding, world, 25.0)
    assert angles(read.expmaps, motion.expmaps).max() < 1e-9
    np.testing.assert_allclose(read.root_positions, motion.root_positions, atol=1e-9)
    rotations, heads = retarget.world_targets_from_canonical(binding, read)
    np.testing.assert_allclose(rotations, retarget.rotation_part(world), atol=1e-9)
    np.testing.assert_allclose(heads, world[:, 0, :3, 3], atol=1e-9)


def test_object_rotation_turns_the_canonical_motion():
    """A rig object turned by Q reads as the canonical motion turned by C.T Q C."""
    motion = random_motion(H36M)
    turn = Rotation.from_euler("xyz", [0.4, -0.2, 1.1]).as_matrix()
    rig = SyntheticRig(H36M, "t", world=transform(turn, location=(2, 1, 0)))
    read = retarget.canonical_from_world_pose(rig.bind(), rig.pose_world(motion), 25.0)
    canonical_turn = C.T @ turn @ C
    expected_root = canonical_turn @ expmap_to_rotmat(motion.expmaps[:, 0]).swapaxes(-1, -2)
    got_root = expmap_to_rotmat(read.expmaps[:, 0]).swapaxes(-1, -2)
    assert geodesic_angle(got_root, expected_root).max() < 1e-9
    assert angles(read.expmaps[:, 1:], motion.expmaps[:, 1:]).max() < 1e-9
    expected_positions = motion.root_positions @ canonical_turn.T + C.T @ [2, 1, 0] / 0.001
    np.testing.assert_allclose(read.root_positions, expected_positions, atol=1e-6)


def test_unmapped_joints_are_filled_and_their_children_keep_their_globals():
    motion = random_motion(CMU)
    rig = SyntheticRig(CMU)
    unmapped = [CMU.index(n) for n in ("LHipJoint", "RHipJoint", "Neck", "LowerBack")]
    joint_bones = np.arange(CMU.num_joints)
    joint_bones[unmapped] = -1
    fill = np.zeros((CMU.num_joints, 3))
    fill[unmapped] = [0.1, -0.2, 0.05]
    binding = rig.bind(joint_bones, fill)
    read = retarget.canonical_from_world_pose(binding, rig.pose_world(motion), 25.0)
    filled = np.broadcast_to(fill[unmapped], (20, 4, 3))
    np.testing.assert_allclose(read.expmaps[:, unmapped], filled)
    true_globals = forward_kinematics_with_rotations(motion.frames, CMU)[1]
    read_globals = forward_kinematics_with_rotations(read.frames, CMU)[1]
    mapped = joint_bones >= 0
    assert geodesic_angle(read_globals[:, mapped], true_globals[:, mapped]).max() < 1e-9


def test_bind_refuses_a_rig_without_root():
    rig = SyntheticRig(H36M)
    joint_bones = np.arange(H36M.num_joints)
    joint_bones[0] = -1
    with pytest.raises(ValueError, match="root joint 'Hips' has no bone"):
        rig.bind(joint_bones)


# ---- the rig's own hierarchy --------------------------------------------------------
def compose_pose(parents, rest_local, basis):
    """Armature-space pose matrices, as Blender composes them. (T, B, 4, 4)."""
    pose = np.empty_like(basis)
    for b in retarget.bone_order(parents):
        p = parents[b]
        parent = pose[:, p] @ np.linalg.inv(rest_local[p]) if p >= 0 else np.eye(4)
        pose[:, b] = parent @ rest_local[b] @ basis[:, b]
    return pose


def test_bone_basis_reaches_targets_through_unmapped_bones():
    """Bones listed children first, an unmapped root and middle bone, held scale."""
    parents = np.array([3, 0, 1, -1, 1])  # 3 -> 0 -> 1 -> {2, 4}
    rest_local = np.stack(
        [
            transform(Rotation.random(random_state=i).as_matrix(), RNG.standard_normal(3))
            for i in range(5)
        ]
    )
    frames = 7
    held = np.stack(
        [
            transform(Rotation.random(random_state=10 + i).as_matrix(), RNG.standard_normal(3))
            for i in range(5)
        ]
    )
    held[:, :3, :3] *= 1.5
    object_world = transform(Rotation.random(random_state=20).as_matrix(), (1, 2, 3), 0.7)
    targets = {b: Rotation.random(frames, random_state=30 + b).as_matrix() for b in (0, 2, 4)}
    root_head = RNG.standard_normal((frames, 3))
    basis = retarget.bone_basis_from_targets(
        parents, rest_local, object_world, held, targets, (0, root_head)
    )
    world = object_world @ compose_pose(parents, rest_local, basis)
    for b, target in targets.items():
        np.testing.assert_allclose(retarget.rotation_part(world[:, b]), target, atol=1e-9)
    np.testing.assert_allclose(world[:, 0, :3, 3], root_head, atol=1e-9)
    for b in (1, 3):
        np.testing.assert_allclose(basis[:, b], np.broadcast_to(held[b], (frames, 4, 4)))
    np.testing.assert_allclose(basis[:, 2, :3, 3], np.broadcast_to(held[2, :3, 3], (frames, 3)))
    np.testing.assert_allclose(np.linalg.norm(basis[:, 2, :3, :3], axis=-2), 1.5)


# ---- time ----------------------------------------------------------------------------
def test_resample_matches_scipy_slerp():
    motion = random_motion(H36M, frames=12, spread=1.5)
    times = np.arange(12)
    new_times = np.linspace(-0.5, 11.5, 40)
    out = retarget.resample_motion(motion, times, new_times, 40 / 12)
    clipped = np.clip(new_times, 0, 11)
    for j in (0, 7, 25):
        expected = Slerp(times, Rotation.from_rotvec(motion.expmaps[:, j]))(clipped)
        np.testing.assert_allclose(
            expmap_to_rotmat(out.expmaps[:, j]), expected.as_matrix(), atol=1e-9
        )
    for axis in range(3):
        np.testing.assert_allclose(
            out.root_positions[:, axis], np.interp(clipped, times, motion.root_positions[:, axis])
        )
