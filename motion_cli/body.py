"""Meshes skinned rigidly to a rig, and a simple body for the generated rigs.

:func:`rigid_mesh` makes one mesh object out of parts that each follow one bone
(a vertex group per bone, weight 1, an Armature modifier, parented to the
armature): the render's bone shapes and the body below are such meshes.

:func:`add_body` gives an armature from :func:`sample_rigs.rigs.build_rig` a mesh
the way a character comes: a mannequin of ellipsoids, one around each body
segment's bone (wider across the body than front to back), reaching a little
past both ends so neighbouring segments overlap at the joints, each moving
wholly with its bone as a wooden mannequin bends. Segment sizes are by canonical
joint, in mm of the canonical skeleton, scaled to the rig.
"""

from __future__ import annotations

from collections.abc import Sequence

import bpy
import numpy as np

from sample_rigs.rigs import PROPERTY

# Joint -> (radius across the body, radius front to back), mm. Joints left out
# (end sites, fingers, thumbs, the CMU hip joints) get no segment.
SEGMENTS_MM = {
    "Hips": (150, 105), "Spine": (140, 95), "LowerBack": (140, 95), "Spine1": (160, 105),
    "Neck": (50, 50), "Neck1": (50, 50), "Head": (95, 105),
    "LeftShoulder": (48, 48), "RightShoulder": (48, 48),
    "LeftArm": (50, 50), "RightArm": (50, 50), "LeftForeArm": (40, 40), "RightForeArm": (40, 40),
    "LeftHand": (45, 25), "RightHand": (45, 25),
    "LeftUpLeg": (78, 78), "RightUpLeg": (78, 78), "LeftLeg": (55, 55), "RightLeg": (55, 55),
    "LeftFoot": (45, 40), "RightFoot": (45, 40), "LeftToeBase": (42, 30), "RightToeBase": (42, 30),
}
MIN_SEGMENT_MM = 60.0  # short bones (hands, head) still get a segment this long
RINGS, SIDES = 10, 16


def unit_sphere() -> tuple[np.ndarray, list[list[int]]]:
    """A UV sphere of radius 1 about the y axis: vertices (V, 3) and faces (quads, and
    triangles at the poles) as vertex index lists."""
    polar = np.linspace(0, np.pi, RINGS + 1)[1:-1]
    around = np.linspace(0, 2 * np.pi, SIDES, endpoint=False)
    ring = np.stack(
        np.broadcast_arrays(
            np.sin(polar)[:, None] * np.cos(around), -np.cos(polar)[:, None],
            np.sin(polar)[:, None] * np.sin(around),
        ), axis=-1,
    ).reshape(-1, 3)
    vertices = np.concatenate([[[0, -1, 0]], ring, [[0, 1, 0]]])
    index = 1 + np.arange((RINGS - 1) * SIDES).reshape(RINGS - 1, SIDES)
    following = np.roll(index, -1, axis=1)
    quads = np.stack([index[:-1], following[:-1], following[1:], index[1:]], -1).reshape(-1, 4)
    bottom = np.stack([np.zeros(SIDES, int), following[0], index[0]], -1)
    top = np.stack([np.full(SIDES, len(vertices) - 1), index[-1], following[-1]], -1)
    return vertices, bottom.tolist() + quads.tolist() + top.tolist()


def _segment_frame(head: np.ndarray, tail: np.ndarray) -> np.ndarray:
    """(3,), (3,) -> (3, 3) columns: across the body, along the bone, front to back
    (rest pose, Blender's frame: the character faces -Y, its left on +X)."""
    along = (tail - head) / np.linalg.norm(tail - head)
    for reference in (np.array([1.0, 0, 0]), np.array([0, 0, 1.0])):
        across = reference - reference.dot(along) * along
        if np.linalg.norm(across) > 0.3:
            break
    across /= np.linalg.norm(across)
    return np.stack([across, along, np.cross(across, along)], axis=1)


def rigid_mesh(
    armature: bpy.types.Object, name: str, parts: Sequence[tuple[str, np.ndarray, list]]
) -> bpy.types.Object:
    """A mesh object (not yet in any collection) of ``parts``, each (bone name, vertices
    (V, 3) in the armature's space, faces as vertex index lists of the part), each part
    moving wholly with its bone."""
    mesh = bpy.data.meshes.new(name)
    offsets = np.cumsum([0] + [len(vertices) for _, vertices, _ in parts])
    faces = [[first + corner for corner in face]
             for first, (_, _, part_faces) in zip(offsets[:-1], parts, strict=True)
             for face in part_faces]
    mesh.from_pydata(np.concatenate([v for _, v, _ in parts]).tolist(), [], faces)
    obj = bpy.data.objects.new(name, mesh)
    for first, (bone, vertices, _) in zip(offsets[:-1], parts, strict=True):
        group = obj.vertex_groups.get(bone) or obj.vertex_groups.new(name=bone)
        group.add(range(int(first), int(first) + len(vertices)), 1.0, "REPLACE")
    obj.parent = armature
    obj.modifiers.new("Armature", "ARMATURE").object = armature
    return obj


def add_body(armature: bpy.types.Object, name: str | None = None) -> bpy.types.Object:
    """A skinned mannequin mesh on a generated rig (see the module docstring), in the
    armature's collections."""
    scale = armature.data.get(PROPERTY, {}).get("scale")
    if scale is None:
        raise ValueError(f"{armature.name} is not a generated rig (sample_rigs.rigs.build_rig)")
    sphere, faces = unit_sphere()
    parts = []
    for bone in armature.data.bones:
        size = SEGMENTS_MM.get(bone.get(PROPERTY, ""))
        if size is None or bone.length < 1e-6:
            continue
        head, tail = np.array(bone.head_local), np.array(bone.tail_local)
        length = max(bone.length, MIN_SEGMENT_MM * scale)
        radii = np.array([size[0] * scale, length / 2 + 0.35 * min(size) * scale, size[1] * scale])
        centre = head + (tail - head) / bone.length * length / 2
        parts.append((bone.name, centre + (sphere * radii) @ _segment_frame(head, tail).T, faces))
    body = rigid_mesh(armature, name or f"{armature.name}_body", parts)
    body.data.shade_smooth()
    for collection in armature.users_collection:
        collection.objects.link(body)
    return body
