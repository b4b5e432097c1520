"""A take mirrored left to right, in data-set rows, numpy only.

Mirroring the world through the body's midline (x -> -x in the canonical frame, where
the character faces +Z) turns every joint's rotation ``R`` into ``M R M`` with
``M = diag(-1, 1, 1)``; for an exponential map ``(x, y, z)`` that is ``(x, -y, -z)``,
the rotation of the joint's left-right counterpart in the mirrored take. The root's
position goes to ``(-x, y, z)``. Both skeletons' joint frames are the world's at rest,
so this needs no rest pose: only the pairs of joints, found by name.

The add-on continues a take and its mirror image and averages the two, the mirror
brought back (:func:`halfway_rows`), so a motion continues the same whichever side
of the body makes it. Measured at 1 s, with the check on the take as it was before
its margin: on the real-take corpus (benchmarks/real_takes.py, dgcn) 14 -> 15 of 17
takes beat holding the last pose, the mean 0.82 / 0.81 -> 0.80 / 0.81 of holding's
error at 400 ms / 1 s, most on walks (a Bandai walk 0.51 -> 0.47, a CMU walk 0.98 ->
0.93 at 1 s); on H3.6M's test takes (benchmarks/long_horizon.py --horizon 1) the
model alone 36.4 / 70.2 -> 35.8 / 69.7 mm at 0-400 ms / 0-1 s, the add-on's core
call 37.0 / 71.5 -> 36.6 / 71.2. It costs a second model pass over the batch: a 1 s
continuation 43 -> 60 ms, with the check 370 -> 490 ms (one core). The standard
protocols measure the models themselves, unmirrored; mirrored, dgcn-h36m's euler
error there would be no better (1.554 -> 1.564 rad at 1 s, 0.313 -> 0.314 at 80 ms).
"""

from __future__ import annotations

import re
from functools import cache

import numpy as np

from motion_core.rotations import expmap_to_quat, quat_slerp, quat_to_expmap
from motion_core.skeleton import Skeleton

_SIDES = {"Left": "Right", "Right": "Left", "L": "R", "R": "L"}
# "Left"/"Right" anywhere, or a leading L/R before a capital or "_" (LHipJoint, R_Wrist_End)
_SIDE = re.compile(r"Left|Right|^[LR](?=[A-Z_])")


def counterpart_name(name: str) -> str:
    """The joint name on the other side (itself on the midline): ``LeftArm`` ->
    ``RightArm``, ``LThumb`` -> ``RThumb``, ``Spine`` -> ``Spine``."""
    return _SIDE.sub(lambda side: _SIDES[side.group()], name)


@cache
def counterparts(skeleton: Skeleton) -> np.ndarray:
    """Each joint's left-right counterpart (itself on the midline). -> (J,) int.
    Raises ValueError for a skeleton whose sides do not pair up by name."""
    names = skeleton.joint_names
    try:
        partners = np.array([names.index(counterpart_name(n)) for n in names])
    except ValueError as error:
        raise ValueError(f"the {skeleton.name} skeleton's sides do not pair up: {error}") from None
    if not np.array_equal(skeleton.parents[partners], np.where(
            skeleton.parents >= 0, partners[skeleton.parents], -1)):
        raise ValueError(f"the {skeleton.name} skeleton's left and right chains differ")
    return partners


def mirrored_rows(rows: np.ndarray, skeleton: Skeleton) -> np.ndarray:
    """The rows of the take mirrored left to right (see the module); mirroring twice
    gives the rows back. (..., W) -> (..., W)"""
    rows = np.asarray(rows)
    out = np.empty_like(rows)
    out[..., :3] = rows[..., :3] * (-1.0, 1.0, 1.0)
    expmaps = rows[..., 3:].reshape(rows.shape[:-1] + (skeleton.num_joints, 3))
    out[..., 3:] = (expmaps[..., counterparts(skeleton), :] * (1.0, -1.0, -1.0)).reshape(
        rows.shape[:-1] + (-1,)
    )
    return out


def halfway_rows(first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """Rows halfway between two: the root's positions averaged, each rotation the
    midpoint of the shortest arc between the two. (..., W) x2 -> (..., W)"""
    shape = first.shape[:-1] + (-1, 3)
    quats = [expmap_to_quat(rows[..., 3:].reshape(shape)) for rows in (first, second)]
    out = np.empty(first.shape)
    out[..., :3] = 0.5 * (first[..., :3] + second[..., :3])
    out[..., 3:] = quat_to_expmap(quat_slerp(*quats, 0.5)).reshape(first.shape[:-1] + (-1,))
    return out
