"""A minimal BVH writer for canonical-skeleton takes (numpy only).

Joints keep the skeleton's names (for CMU these are the names of the common
CMU BVH conversion), leaves become ``End Site``\\ s, every joint rotates with
``Zrotation Yrotation Xrotation`` channels (``R = Rz @ Ry @ Rx``, the local
rotation of :mod:`motion_core.kinematics`), and the root also carries
``Xposition Yposition Zposition``. The file's frame is the data sets' (Y up,
facing +Z), which is what BVH readers expect; lengths are ``scale`` * mm.
Blender's importer keys the first motion row at its start frame.

``oriented=True`` writes the file the way many exporters do (Maya-style joint
orients baked into the motion): every joint's frame is turned so its first
child's offset lies along +X, so the rest pose is no standing figure but the
motion plays the same.
"""

from __future__ import annotations

import os

import numpy as np

from motion_core.kinematics import local_rotations
from motion_core.rotations import expmap_to_rotmat, rotation_between, rotmat_to_euler
from motion_core.skeleton import Skeleton


def _orients(skeleton: Skeleton) -> np.ndarray:
    """Each joint's frame turned so its first child's offset points along +X (identity
    for leaves and zero offsets). -> (J, 3, 3), column form."""
    orients = np.broadcast_to(np.eye(3), (skeleton.num_joints, 3, 3)).copy()
    for j, children in enumerate(skeleton.children):
        lengths = [np.linalg.norm(skeleton.offsets_mm[c]) for c in children]
        if children and max(lengths) > 0:
            first = skeleton.offsets_mm[children[int(np.argmax(lengths))]]
            orients[j] = expmap_to_rotmat(rotation_between([1.0, 0.0, 0.0], first))
    return orients


def bvh_text(
    frames: np.ndarray, skeleton: Skeleton, frame_time: float = 0.04, scale: float = 1.0,
    oriented: bool = False,
) -> str:
    """Data-set rows (T, 3 + 3J) -> the text of a BVH file."""
    frames = np.asarray(frames, dtype=np.float64)
    identity = np.broadcast_to(np.eye(3), (skeleton.num_joints, 3, 3))
    orients = _orients(skeleton) if oriented else identity
    lines = ["HIERARCHY"]
    order: list[int] = []  # joints with channels, in file order

    def write(j: int, depth: int) -> None:
        pad = "  " * depth
        parent = skeleton.parents[j]
        turned = orients[parent].T @ skeleton.offsets_mm[j] if j else skeleton.offsets_mm[j]
        offset = " ".join(f"{v:.6f}" for v in scale * turned)
        if not skeleton.children[j]:
            lines.extend([f"{pad}End Site", f"{pad}{{", f"{pad}  OFFSET {offset}", f"{pad}}}"])
            return
        order.append(j)
        if j == 0:
            lines.append(f"ROOT {skeleton.joint_names[j]}")
            channels = "CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation"
        else:
            lines.append(f"{pad}JOINT {skeleton.joint_names[j]}")
            channels = "CHANNELS 3 Zrotation Yrotation Xrotation"
        lines.extend([f"{pad}{{", f"{pad}  OFFSET {offset}", f"{pad}  {channels}"])
        for c in skeleton.children[j]:
            write(int(c), depth + 1)
        lines.append(f"{pad}}}")

    write(0, 0)
    # G'_j = G_j Q_j, so the file's local rotations are Q_parent^T L_j Q_j.
    parents_orient = orients[np.maximum(skeleton.parents, 0)].copy()
    parents_orient[0] = np.eye(3)
    local = parents_orient.swapaxes(-1, -2) @ local_rotations(frames, skeleton) @ orients
    euler = np.degrees(rotmat_to_euler(local[:, order], "XYZ"))
    values = np.concatenate([scale * frames[:, :3], euler[..., ::-1].reshape(len(frames), -1)], 1)
    lines += ["MOTION", f"Frames: {len(frames)}", f"Frame Time: {frame_time:.6f}"]
    lines += [" ".join(f"{v:.6f}" for v in row) for row in values]
    return "\n".join(lines) + "\n"


def write_bvh(
    path: str | os.PathLike,
    frames: np.ndarray,
    skeleton: Skeleton,
    frame_time: float = 0.04,
    scale: float = 1.0,
    oriented: bool = False,
) -> None:
    with open(path, "w") as handle:
        handle.write(bvh_text(frames, skeleton, frame_time, scale, oriented))
