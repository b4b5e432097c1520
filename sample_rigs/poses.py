"""Rest poses of the generated rigs, as canonical expmaps (numpy only).

A T- or A-pose variant turns a few bones, each by the smallest rotation that
points it (towards its first child) along a canonical-frame direction of
:data:`REST_POSES`, parents first. Only joints with a non-zero offset are
turned, so no parent's rest-alignment anchor moves: this is the rule
:func:`motion_core.retarget.bind_rig` inverts, so the variants map exactly.
"""

from __future__ import annotations

import numpy as np

from motion_core.retarget import swing_rotation
from motion_core.rotations import rotmat_to_expmap
from motion_core.skeleton import Skeleton

_DOWN_LEFT = np.array([1.0, -1.0, 0.0]) / np.sqrt(2.0)
_DOWN_RIGHT = np.array([-1.0, -1.0, 0.0]) / np.sqrt(2.0)
_LEFT, _RIGHT, _DOWN = np.array([1.0, 0, 0]), np.array([-1.0, 0, 0]), np.array([0, -1.0, 0])

# Canonical-frame rest directions of bones (towards their first child), per rest pose.
REST_POSES = {
    "h36m": {
        "zero": {},
        "t": {"LeftShoulder": _LEFT, "RightShoulder": _RIGHT},
        "a": {"LeftShoulder": _LEFT, "RightShoulder": _RIGHT, "LeftArm": _DOWN_LEFT,
              "RightArm": _DOWN_RIGHT},
    },
    "cmu": {  # CMU's zero pose holds the arms out already; its thighs splay
        "zero": {},
        "t": {"LeftUpLeg": _DOWN, "RightUpLeg": _DOWN},
        "a": {"LeftUpLeg": _DOWN, "RightUpLeg": _DOWN, "LeftArm": _DOWN_LEFT,
              "RightArm": _DOWN_RIGHT},
    },
}


def rest_expmaps(skeleton: Skeleton, rest: str) -> np.ndarray:
    """The rest pose ``rest`` ("zero", "t", "a") as canonical local expmaps. -> (J, 3)."""
    directions = REST_POSES[skeleton.name][rest]
    globals_ = np.empty((skeleton.num_joints, 3, 3))
    expmaps = np.zeros((skeleton.num_joints, 3))
    for j, name in enumerate(skeleton.joint_names):
        parent = globals_[skeleton.parents[j]] if j else np.eye(3)
        globals_[j] = parent
        if name in directions:
            child = next(
                c for c in skeleton.children[j] if np.linalg.norm(skeleton.offsets_mm[c]) > 0
            )
            along = parent @ skeleton.offsets_mm[child]
            globals_[j] = swing_rotation(along / np.linalg.norm(along), directions[name]) @ parent
            expmaps[j] = rotmat_to_expmap(globals_[j].T @ parent)  # local L = parent.T @ G = R(r).T
    return expmaps


def rest_frame(skeleton: Skeleton, rest: str) -> np.ndarray:
    """The rest pose as a data-set row (root at the origin). -> (3 + 3J,)"""
    frame = np.zeros(skeleton.frame_width)
    frame[3:] = rest_expmaps(skeleton, rest).ravel()
    return frame
