"""The two canonical skeletons: Human3.6M (32 joints) and CMU (38 joints).

A data-set frame is a row of ``3 + 3 * J`` numbers: the root position (mm) and
then one exponential map per joint, the root's rotation first
(:func:`Skeleton.expmap_columns`). Everything else here is derived from the
parents, the offsets and the set of *used* dimensions:

* ``used_dims`` are the columns whose standard deviation over the training set
  is at least 1e-4, as Martinez et al. select them (54 for H3.6M, 70 for CMU).
  They are stored as constants because the add-on cannot read the data sets;
  ``tests/test_skeleton.py`` recomputes them from ``../shared/data``.
* ``joint_dims`` are the used dimensions without the root's six (48 / 64): the
  angle models' nodes.
* The 3D protocol keeps the joints that move once the root is zeroed and are not
  duplicates of another joint (22 of 32, 25 of 38); duplicates sit on another
  joint (zero offset from their parent, or the same parent and offset as a
  sibling) and are copied from it at evaluation.
* CHA's hierarchy: joint links (H1), five body parts (H2) and two halves (H3).
  A link joins an *active* joint (one carrying used dimensions) to its nearest
  active ancestor. Within a body part, the links below a joint with two or more
  active children (CMU's wrists: hand, fingers and thumb) are merged into one
  node that also reads the wrist, so H3.6M has 20 links and CMU 22 (26 before
  the merge), as the thesis counts them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

BODY_PARTS = ("torso", "left_arm", "right_arm", "left_leg", "right_leg")
HALVES = {"upper": ("torso", "left_arm", "right_arm"), "lower": ("left_leg", "right_leg")}


def ancestors(parents, index: int) -> list[int]:
    """Parent, grandparent, ... of ``index`` in a tree given by ``parents`` (-1 for a
    root). (N,), int -> [int]."""
    chain = []
    while parents[index] >= 0:
        index = int(parents[index])
        chain.append(index)
    return chain


@dataclass(frozen=True)
class Link:
    """One H1 node: the joints whose used dimensions it reads (parent side first)."""

    joints: tuple[int, ...]
    part: str


@dataclass(frozen=True, eq=False)
class Skeleton:
    name: str
    joint_names: tuple[str, ...]
    parents: np.ndarray = field(repr=False)  # (J,) int, -1 for the root
    offsets_mm: np.ndarray = field(repr=False)  # (J, 3), child position in the parent's frame
    used_dims: np.ndarray = field(repr=False)  # columns of the data row the angle models use
    head_joint: str = "Head"

    @property
    def num_joints(self) -> int:
        return len(self.joint_names)

    @property
    def frame_width(self) -> int:
        """Width of a data-set row: root position plus one expmap per joint."""
        return 3 + 3 * self.num_joints

    def index(self, joint_name: str) -> int:
        try:
            return self.joint_names.index(joint_name)
        except ValueError:
            raise KeyError(f"{self.name} skeleton has no joint named {joint_name!r}") from None

    @staticmethod
    def expmap_columns(joint: int) -> slice:
        """Columns of joint ``joint``'s exponential map in a data-set row."""
        return slice(3 + 3 * joint, 6 + 3 * joint)

    @cached_property
    def joint_dims(self) -> np.ndarray:
        """Used dimensions without the root's position and rotation (48 / 64)."""
        return self.used_dims[self.used_dims >= 6]

    @cached_property
    def children(self) -> tuple[tuple[int, ...], ...]:
        return tuple(tuple(np.flatnonzero(self.parents == j)) for j in range(self.num_joints))

    @cached_property
    def active_joints(self) -> np.ndarray:
        """Joints with at least one used dimension (the root always counts)."""
        joints = {0} | {int(c - 3) // 3 for c in self.used_dims if c >= 3}
        return np.array(sorted(joints))

    # ---- 3D protocol ---------------------------------------------------------
    @cached_property
    def duplicate_of(self) -> dict[int, int]:
        """Joints that always sit on another joint -> the earliest joint they sit on."""
        duplicates: dict[int, int] = {}
        for j in range(1, self.num_joints):
            p = int(self.parents[j])
            if np.allclose(self.offsets_mm[j], 0.0):
                duplicates[j] = duplicates.get(p, p)
                continue
            for sibling in self.children[p]:
                if sibling < j and np.allclose(self.offsets_mm[sibling], self.offsets_mm[j]):
                    duplicates[j] = duplicates.get(sibling, sibling)
                    break
        return duplicates

    @cached_property
    def static_joints(self) -> np.ndarray:
        """Joints whose position is fixed once the root's six values are zeroed:
        the root and joints below it through inactive rotations only."""
        active = set(self.active_joints.tolist()) - {0}
        static = [
            j for j in range(self.num_joints) if not set(ancestors(self.parents, j)) & active
        ]
        return np.array(static)

    @cached_property
    def joints_3d(self) -> np.ndarray:
        """Joints a 3D model predicts (22 for H3.6M, 25 for CMU)."""
        dropped = set(self.static_joints.tolist()) | set(self.duplicate_of)
        return np.array([j for j in range(self.num_joints) if j not in dropped])

    # ---- CHA hierarchy -------------------------------------------------------
    @cached_property
    def part_of_joint(self) -> tuple[str, ...]:
        """Body part of every joint. The torso is the path from the root to the
        head and below; a limb is a subtree hanging off that path, a leg when it
        hangs off the root; its side comes from the joint names."""
        head = self.index(self.head_joint)
        torso = set(ancestors(self.parents, head)) | {head}
        stack = [head]
        while stack:  # the head's own subtree (end sites)
            for c in self.children[stack.pop()]:
                torso.add(int(c))
                stack.append(int(c))
        parts = []
        for j in range(self.num_joints):
            if j in torso:
                parts.append("torso")
                continue
            limb_root = j
            while int(self.parents[limb_root]) not in torso:
                limb_root = int(self.parents[limb_root])
            kind = "leg" if self.parents[limb_root] == 0 else "arm"
            parts.append(f"{_side_of(self.joint_names[limb_root])}_{kind}")
        return tuple(parts)

    @cached_property
    def links(self) -> tuple[Link, ...]:
        """H1 nodes in body-part order (see the module docstring)."""
        active = set(self.active_joints.tolist())
        active_parent = {}
        for j in sorted(active - {0}):
            active_parent[j] = next(a for a in ancestors(self.parents, j) if a in active)
        links: list[Link] = []
        for part in BODY_PARTS:
            joints = [j for j in sorted(active_parent) if self.part_of_joint[j] == part]
            active_children = {
                j: [c for c in joints if active_parent[c] == j]
                for j in [active_parent[k] for k in joints]
            }
            branch = next((j for j in joints if len(active_children.get(j, [])) >= 2), None)
            below = [k for k in joints if branch in ancestors(self.parents, k)] if branch else []
            for j in joints:
                if j not in below:
                    links.append(Link((active_parent[j], j), part))
            if below:
                links.append(Link((branch, *below), part))
        return tuple(links)

    def link_dims(self, link: Link) -> np.ndarray:
        """Used data-row columns that an H1 node reads, in column order."""
        columns = []
        for j in link.joints:
            lo = 0 if j == 0 else 3 + 3 * j  # the root brings its position too
            columns.extend(c for c in self.used_dims if lo <= c < 6 + 3 * j)
        return np.array(columns)

    def link_used_positions(self) -> list[np.ndarray]:
        """Per H1 node, where its columns sit within :attr:`used_dims` (the
        models' normalised input vector)."""
        return [np.searchsorted(self.used_dims, self.link_dims(link)) for link in self.links]

    @cached_property
    def part_links(self) -> dict[str, tuple[int, ...]]:
        """H2: body part -> indices into :attr:`links`."""
        return {
            part: tuple(i for i, link in enumerate(self.links) if link.part == part)
            for part in BODY_PARTS
        }


def _side_of(joint_name: str) -> str:
    lowered = joint_name.lower()
    if (
        lowered.startswith("left")
        or lowered.startswith("l_")
        or (joint_name[0] == "L" and joint_name[1:2].isupper())
    ):
        return "left"
    if (
        lowered.startswith("right")
        or lowered.startswith("r_")
        or (joint_name[0] == "R" and joint_name[1:2].isupper())
    ):
        return "right"
    raise ValueError(f"cannot tell the side of limb joint {joint_name!r}")


# ---- Human3.6M ---------------------------------------------------------------
_H36M_NAMES = (
    "Hips", "RightUpLeg", "RightLeg", "RightFoot", "RightToeBase", "RightToeBase_end",
    "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase", "LeftToeBase_end",
    "Spine", "Spine1", "Neck", "Head", "Head_end",
    "LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand", "LeftHandThumb", "LeftHandThumb_end",
    "L_Wrist_End", "L_Wrist_End_end",
    "RightShoulder", "RightArm", "RightForeArm", "RightHand", "RightHandThumb",
    "RightHandThumb_end", "R_Wrist_End", "R_Wrist_End_end",
)
_H36M_PARENTS = np.array(
    [-1, 0, 1, 2, 3, 4, 0, 6, 7, 8, 9, 0, 11, 12, 13, 14, 12, 16, 17, 18, 19, 20, 19, 22,
     12, 24, 25, 26, 27, 28, 27, 30]
)
_H36M_OFFSETS = np.array([
    [0, 0, 0], [-132.948591, 0, 0], [0, -442.894612, 0], [0, -454.206447, 0],
    [0, 0, 162.767078], [0, 0, 74.999437], [132.948826, 0, 0], [0, -442.894413, 0],
    [0, -454.206590, 0], [0, 0, 162.767426], [0, 0, 74.999948], [0, 0.1, 0],
    [0, 233.383263, 0], [0, 257.077681, 0], [0, 121.134938, 0], [0, 115.002227, 0],
    [0, 257.077681, 0], [0, 151.034226, 0], [0, 278.882773, 0], [0, 251.733451, 0],
    [0, 0, 0], [0, 0, 99.999627], [0, 100.000188, 0], [0, 0, 0],
    [0, 257.077681, 0], [0, 151.031437, 0], [0, 278.892924, 0], [0, 251.728680, 0],
    [0, 0, 0], [0, 0, 99.999888], [0, 137.499922, 0], [0, 0, 0],
])
_H36M_USED = np.array(
    [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 12, 13, 14, 15, 21, 22, 23, 24, 27, 28, 29, 30, 36, 37, 38,
     39, 40, 41, 42, 43, 44, 45, 46, 47, 51, 52, 53, 54, 55, 56, 57, 60, 61, 62, 75, 76, 77, 78,
     79, 80, 81, 84, 85, 86]
)

# ---- CMU (Li et al. 2018 form of the CMU ASF skeleton, scaled to mm) ----------
_CMU_NAMES = (
    "Hips", "LHipJoint", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase", "LeftToeBase_end",
    "RHipJoint", "RightUpLeg", "RightLeg", "RightFoot", "RightToeBase", "RightToeBase_end",
    "LowerBack", "Spine", "Spine1", "Neck", "Neck1", "Head", "Head_end",
    "LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand", "LeftFingerBase", "LeftHandIndex1",
    "LeftHandIndex1_end", "LThumb", "LThumb_end",
    "RightShoulder", "RightArm", "RightForeArm", "RightHand", "RightFingerBase",
    "RightHandIndex1", "RightHandIndex1_end", "RThumb", "RThumb_end",
)
_CMU_PARENTS = np.array(
    [-1, 0, 1, 2, 3, 4, 5, 0, 7, 8, 9, 10, 11, 0, 13, 14, 15, 16, 17, 18, 15, 20, 21, 22, 23,
     24, 25, 23, 27, 15, 29, 30, 31, 32, 33, 34, 32, 36]
)
_CMU_OFFSETS = 70.0 * np.array([
    [0, 0, 0], [0, 0, 0], [1.65674, -1.80282, 0.62477], [2.59720, -7.13576, 0],
    [2.49236, -6.84770, 0], [0.19704, -0.54136, 2.14581], [0, 0, 1.11249], [0, 0, 0],
    [-1.61070, -1.80282, 0.62476], [-2.59502, -7.12977, 0], [-2.46780, -6.78024, 0],
    [-0.23024, -0.63258, 2.13368], [0, 0, 1.11569], [0, 0, 0], [0.01961, 2.05450, -0.14112],
    [0.01021, 2.06436, -0.05921], [0, 0, 0], [0.00713, 1.56711, 0.14968],
    [0.03429, 1.56041, -0.10006], [0.01305, 1.62560, -0.05265], [0, 0, 0],
    [3.54205, 0.90436, -0.17364], [4.86513, 0, 0], [3.35554, 0, 0], [0, 0, 0],
    [0.66117, 0, 0], [0.53306, 0, 0], [0, 0, 0], [0.54120, 0, 0.54120], [0, 0, 0],
    [-3.49802, 0.75994, -0.32616], [-5.02649, 0, 0], [-3.36431, 0, 0], [0, 0, 0],
    [-0.73041, 0, 0], [-0.58887, 0, 0], [0, 0, 0], [-0.59786, 0, 0.59786],
])
_CMU_USED = np.array(
    [0, 1, 2, 3, 4, 5, 9, 10, 11, 12, 13, 15, 16, 17, 18, 19, 27, 28, 29, 30, 31, 33, 34, 35,
     36, 37, 42, 43, 44, 45, 46, 47, 48, 49, 50, 51, 52, 53, 54, 55, 56, 57, 58, 59, 66, 67, 68,
     70, 71, 72, 75, 76, 77, 80, 84, 85, 86, 93, 94, 95, 97, 98, 99, 102, 103, 104, 107, 111,
     112, 113]
)

H36M = Skeleton("h36m", _H36M_NAMES, _H36M_PARENTS, _H36M_OFFSETS, _H36M_USED)
CMU = Skeleton("cmu", _CMU_NAMES, _CMU_PARENTS, _CMU_OFFSETS, _CMU_USED)
SKELETONS = {"h36m": H36M, "cmu": CMU}
# Both skeletons' legs, hip to toe: the joints the feet's rules (travel on planted feet,
# the foot lock, foot sliding) work on, and the foot joints among them.
LEGS = (("LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase"),
        ("RightUpLeg", "RightLeg", "RightFoot", "RightToeBase"))
FOOT_JOINTS = tuple(leg[2] for leg in LEGS) + tuple(leg[3] for leg in LEGS)
# Real time of one data-set row as the models see it (after the subsampling by 2), by
# skeleton: the rate lives with the skeleton, apart from the file reader, so the
# add-on's path never imports the data sets. H3.6M is captured at 50 Hz, so its rows
# are 25 Hz. The CMU files are the 120 Hz capture: their rows are 60 Hz, not the 25 Hz
# the published protocol's "40 ms" labels assume (the labels are kept for the tables).
# Both are checked from the data's gait cycles in tests/test_datasets.py.
ROW_RATE_HZ = {"h36m": 25.0, "cmu": 60.0}
SOURCE_FPS = 50  # H3.6M's capture rate
MODEL_FPS = 25  # its rows after the subsampling
SUBSAMPLE = SOURCE_FPS // MODEL_FPS  # source frames a row spans


def get_skeleton(name: str) -> Skeleton:
    try:
        return SKELETONS[name]
    except KeyError:
        raise KeyError(f"unknown skeleton {name!r}; choose one of {sorted(SKELETONS)}") from None


def skeleton_for_width(width: int) -> Skeleton:
    """The skeleton whose data rows are ``width`` wide (99 -> H3.6M, 117 -> CMU)."""
    for skeleton in SKELETONS.values():
        if skeleton.frame_width == width:
            return skeleton
    raise ValueError(f"a frame of {width} values matches no skeleton (H3.6M: 99, CMU: 117)")
