import numpy as np
import pytest

from motion_core import datasets
from motion_core.skeleton import BODY_PARTS, CMU, H36M, get_skeleton, skeleton_for_width


@pytest.mark.parametrize(
    ("skeleton", "joints", "used", "joint_dims", "links", "joints_3d", "width"),
    [(H36M, 32, 54, 48, 20, 22, 99), (CMU, 38, 70, 64, 22, 25, 117)],
)
def test_counts_match_the_thesis(skeleton, joints, used, joint_dims, links, joints_3d, width):
    assert skeleton.num_joints == joints == len(skeleton.parents) == len(skeleton.offsets_mm)
    assert len(skeleton.used_dims) == used
    assert len(skeleton.joint_dims) == joint_dims
    assert len(skeleton.links) == links
    assert len(skeleton.joints_3d) == joints_3d
    assert skeleton.frame_width == width
    assert skeleton_for_width(width) is skeleton


def test_parents_precede_children():
    for skeleton in (H36M, CMU):
        assert skeleton.parents[0] == -1
        assert all(0 <= p < j for j, p in enumerate(skeleton.parents[1:], start=1))


def test_h36m_3d_protocol_lists_are_the_standard_ones():
    # LearnTrajDep copies joints 16, 20, 23, 24, 28, 31 from 13, 19, 22, 13, 27, 30.
    assert H36M.duplicate_of == {16: 13, 20: 19, 23: 22, 24: 13, 28: 27, 31: 30}
    assert set(range(32)) - set(H36M.joints_3d.tolist()) == {0, 1, 6, 11, 16, 20, 23, 24, 28, 31}


def test_cmu_3d_protocol_lists_are_the_standard_ones():
    copied = {j: s for j, s in CMU.duplicate_of.items() if j not in CMU.static_joints}
    assert copied == {16: 15, 20: 15, 29: 15, 24: 23, 27: 23, 33: 32, 36: 32}
    assert set(range(38)) - set(CMU.joints_3d.tolist()) == {
        0,
        1,
        2,
        7,
        8,
        13,
        16,
        20,
        29,
        24,
        27,
        33,
        36,
    }


@pytest.mark.parametrize("skeleton", [H36M, CMU])
def test_hierarchy_covers_every_used_dimension_once_per_part(skeleton):
    parts = skeleton.part_links
    assert tuple(parts) == BODY_PARTS
    assert all(len(links) >= 4 for links in parts.values())
    covered = np.concatenate([skeleton.link_dims(link) for link in skeleton.links])
    assert set(covered.tolist()) == set(skeleton.used_dims.tolist())
    # Every active joint except the root is the child end of exactly one link.
    ends = [j for link in skeleton.links for j in link.joints[1:]]
    assert sorted(ends) == sorted(set(skeleton.active_joints.tolist()) - {0})


def test_leg_sides_agree_with_the_offsets():
    # Sides come from the names; the data's right side is -X, so the first hip
    # offset with an X component must agree.
    for skeleton in (H36M, CMU):
        for j, part in enumerate(skeleton.part_of_joint):
            if not part.endswith("leg"):
                continue
            chain = [j]
            while skeleton.parents[chain[-1]] > 0:
                chain.append(int(skeleton.parents[chain[-1]]))
            hip_x = next(
                (skeleton.offsets_mm[a, 0] for a in reversed(chain) if skeleton.offsets_mm[a, 0]),
                None,
            )
            if hip_x is not None:  # CMU's LHipJoint itself has a zero offset
                assert (hip_x < 0) == part.startswith("right"), skeleton.joint_names[j]


def test_cmu_hands_are_merged_into_one_link_per_arm():
    hand_links = [link for link in CMU.links if len(link.joints) > 2]
    assert [CMU.joint_names[link.joints[0]] for link in hand_links] == ["LeftHand", "RightHand"]
    assert all(len(link.joints) == 4 for link in hand_links)


def test_unknown_names_are_refused_clearly():
    with pytest.raises(KeyError, match="unknown skeleton"):
        get_skeleton("smpl")
    with pytest.raises(ValueError, match="matches no skeleton"):
        skeleton_for_width(100)
    with pytest.raises(KeyError, match="no joint named"):
        H36M.index("Tail")


@pytest.mark.slow
@pytest.mark.parametrize("dataset", ["h36m", "cmu"])
def test_used_dims_are_the_training_sets_std_selection(data_root, dataset):
    stats, _missing = datasets.training_stats(dataset, data_root)
    np.testing.assert_array_equal(stats.used_dims, get_skeleton(dataset).used_dims)
