"""A minimal BVH writer for canonical-skeleton takes (numpy only).

Joints keep the skeleton's names (for CMU these are the names of the common
CMU BVH conversion), leaves become ``End Site``\\ s, every joint rotates with
``Zrotation Yrotation Xrotation`` channels (``R = Rz @ Ry @ Rx``, the local
rotation of :mod:`motion_core.kinematics`), and the root also carries
``Xposition Yposition Zposition``. The file's frame is the data sets' (Y up,
facing +Z), which is what BVH readers expect; lengths are ``scale`` * mm.
Blender's importer keys the first motion row at its start frame.
"""

from __future__ import annotations

import os

import numpy as np

from motion_core.kinematics import local_rotations
from motion_core.rotations import rotmat_to_euler
from motion_core.skeleton import Skeleton


def bvh_text(
    frames: np.ndarray, skeleton: Skeleton, frame_time: float = 0.04, scale: float = 1.0
) -> str:
    """Data-set rows (T, 3 + 3J) -> the text of a BVH file."""
    frames = np.asarray(frames, dtype=np.float64)
    lines = ["HIERARCHY"]
    order: list[int] = []  # joints with channels, in file order

    def write(j: int, depth: int) -> None:
        pad = "  " * depth
        offset = " ".join(f"{v:.6f}" for v in scale * skeleton.offsets_mm[j])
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
    euler = np.degrees(rotmat_to_euler(local_rotations(frames, skeleton)[:, order], "XYZ"))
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
) -> None:
    with open(path, "w") as handle:
        handle.write(bvh_text(frames, skeleton, frame_time, scale))
