import numpy as np

from motion_core.kinematics import forward_kinematics
from motion_core.root_motion import rows_to_trajectory
from motion_core.sample_takes import walk_cycle
from motion_core.skeleton import CMU, H36M


def test_walk_cycle_is_an_upright_forward_walk():
    for skeleton in (H36M, CMU):
        frames = walk_cycle(skeleton, seconds=3.0)
        assert frames.shape == (75, skeleton.frame_width)
        positions, rotations = rows_to_trajectory(frames, skeleton)
        body = forward_kinematics(frames, skeleton, zero_root=True)
        p = np.einsum("tij,tkj->tki", rotations, body) + positions[:, None]
        hips, head = p[:, 0], p[:, skeleton.index("Head")]
        assert np.all(head[:, 1] > hips[:, 1] + 400)
        hands = p[:, [skeleton.index("LeftHand"), skeleton.index("RightHand")], 1]
        assert np.all(hands < hips[:, None, 1] + 100)  # the arms hang, unlike the zero pose
        assert np.all(np.diff(hips[:, 2]) > 0)  # walking towards +Z
        feet = p[:, [skeleton.index("LeftFoot"), skeleton.index("RightFoot")], 2] - hips[:, None, 2]
        assert np.corrcoef(feet[:, 0], feet[:, 1])[0, 1] < -0.5  # the feet alternate
