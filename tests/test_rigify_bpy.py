"""A Rigify rig generated from Blender's Human metarig: read from its deform bones,
continued on its controls (issue 24).

Rigify is generated once for the module (a few seconds; the time is printed) and
appended into each test's fresh scene. Takes are a procedural walk keyed on the
controls an animator keys, with the legs in FK or in IK. Parity: the same take, as
Rigify's deform bones play it, keyed on a plain rig and continued there.
"""

import time

import bpy
import numpy as np
import pytest

pytestmark = pytest.mark.bpy

from helpers import played_walk, world_matrices  # noqa: E402

from blender_addon import actions, control_rig, mapping, rig, session  # noqa: E402
from blender_addon.ghost import ghost_of  # noqa: E402
from motion_core.continuation import ContinuationSettings  # noqa: E402
from motion_core.kinematics import forward_kinematics  # noqa: E402
from motion_core.periodicity import foot_sliding  # noqa: E402
from motion_core.skeleton import H36M  # noqa: E402
from sample_rigs.rigify import (  # noqa: E402
    control_names,
    generate_rigify,
    key_control_take,
)
from sample_rigs.rigs import build_rig, key_take  # noqa: E402

FPS = 25
TAKE = np.arange(1, 126)  # 5 s
CUT = 76
AFTER = np.arange(CUT + 1, CUT + 26)  # the second after the cut
MODEL = "dgcn"
# The prediction on Rigify follows the plain rig's within this (mm, mean over joints and
# the second after the cut; measured 1.2 with FK legs, 2.6 with IK legs): Rigify's
# middle spine is set between hips and chest, so the model's own bend of it is not kept,
# and an IK leg's knee swings where the IK puts it (up to 29 mm).
PARITY_MM = 5.0


@pytest.fixture(scope="module")
def rigify_file(tmp_path_factory):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    start = time.perf_counter()
    generate_rigify()
    print(f"\nRigify generated in {time.perf_counter() - start:.1f} s")
    path = tmp_path_factory.mktemp("rigify") / "rigify.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    return path


@pytest.fixture
def scene(rigify_file):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.fps, scene.render.fps_base = FPS, 1.0
    return scene


def append_rigify(path, scene) -> bpy.types.Object:
    with bpy.data.libraries.load(str(path)) as (_, into):
        into.objects = ["rig"]
    obj = into.objects[0]
    scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = obj
    return obj



def positions(motion) -> np.ndarray:
    return forward_kinematics(motion.frames, H36M)


def continue_take(obj, scene, model=MODEL):
    settings = ContinuationSettings(model=model, cut_frame=CUT, horizon_seconds=1.0)
    return session.continue_armature(obj, scene, settings)


def keyed_after_cut(obj, action) -> set[str]:
    """Bones with a key after the cut in ``action``."""
    bones = set()
    for curve in actions.fcurves_of(action, obj):
        match = control_rig._BONE_PATH.match(curve.data_path)
        if match and actions.read_keys(curve)["co"][:, 0].max() > CUT + 1e-3:
            bones.add(match.group(1))
    return bones


@pytest.fixture(params=[False, True], ids=["fk-legs", "ik-legs"])
def rigify_walk(request, rigify_file, scene):
    obj = append_rigify(rigify_file, scene)
    start = time.perf_counter()
    take = key_control_take(obj, played_walk(), legs_ik=request.param)
    print(f"take keyed on the controls in {time.perf_counter() - start:.1f} s")
    return obj, take, request.param


def test_rigify_is_recognised_and_its_deform_bones_are_mapped(rigify_file, scene):
    obj = append_rigify(rigify_file, scene)
    assert mapping.is_rigify(obj.data)
    detected = mapping.detect_mapping(obj.data, "h36m")
    assert set(detected.joints.values()) <= {b.name for b in obj.data.bones if
                                             b.name.startswith("DEF-")}
    assert detected.joints["LeftArm"] == "DEF-upper_arm.L"
    assert detected.joints["RightArm"] == "DEF-upper_arm.R"
    assert detected.joints["Head"] == "DEF-spine.006"
    assert not mapping.is_rigify(build_rig("h36m").data)


def test_continue_keys_only_controls_and_follows_the_plain_rig(rigify_walk, scene):
    obj, take, legs_ik = rigify_walk
    binding = rig.bind(obj, H36M)
    fps = rig.scene_fps(bpy.context.scene)
    played = rig.read_motion(obj, binding, TAKE, fps)  # the take as the deform bones play it
    plain = build_rig("h36m", name="Plain")
    key_take(plain, played.frames)
    start = time.perf_counter()
    result = continue_take(obj, scene)
    print(f"continued in {time.perf_counter() - start:.1f} s; {result.warnings}")
    continue_take(plain, scene)

    keyed = keyed_after_cut(obj, result.action)
    assert keyed == set(control_names(legs_ik)), keyed ^ set(control_names(legs_ik))
    assert not any(b.startswith(mapping.RIGIFY_HELPER_PREFIXES) for b in keyed)

    continued = rig.read_motion(obj, binding, AFTER, fps)
    expected = rig.read_motion(plain, rig.bind(plain, H36M), AFTER, fps)
    apart = np.linalg.norm(positions(continued) - positions(expected), axis=-1)
    print(f"Rigify vs plain after the cut: mean {apart.mean():.1f} mm, max {apart.max():.1f}")
    assert apart.mean() < PARITY_MM
    feet = [H36M.index("LeftFoot"), H36M.index("RightFoot")]
    sliding = [foot_sliding(positions(m), feet, FPS).mean() for m in (continued, expected)]
    print(f"feet sliding: Rigify {sliding[0]:.1f} mm/s, plain {sliding[1]:.1f}")
    # FK legs slide as the plain rig's do; IK legs keep their pole, so the knee swings
    # where the IK puts it and the ankle read through the canonical skeleton slides more
    # (measured 1071 against 657 mm/s; switched to FK instead, 657 against 657).
    assert sliding[0] <= (1.7 if legs_ik else 1.1) * sliding[1] + 5.0


def test_the_ghost_plays_the_take_and_apply_and_discard_work(rigify_walk, scene):
    obj, take, _ = rigify_walk
    names = [b.name for b in obj.pose.bones if b.name.startswith("DEF-")]
    truth = world_matrices(obj, names, AFTER)
    result = continue_take(obj, scene)
    height = max(obj.dimensions)
    ghost = world_matrices(ghost_of(obj), names, AFTER)
    deviation = np.linalg.norm(ghost[..., :3, 3] - truth[..., :3, 3], axis=-1).max() / height
    print(f"ghost deviation {1000 * deviation:.3f} per mille of the rig's height")
    assert deviation < 1e-3
    assert np.abs(world_matrices(obj, names, AFTER) - truth).max() > 1e-2

    kept = world_matrices(obj, names, AFTER)
    continued = result.action.name
    session.apply_continuation(obj)
    assert obj.animation_data.action == take and ghost_of(obj) is None
    np.testing.assert_allclose(world_matrices(obj, names, AFTER), kept, atol=1e-5)
    assert continued not in bpy.data.actions

    continue_take(obj, scene, "zero-velocity")
    session.discard_continuation(obj)
    assert obj.animation_data.action == take
    np.testing.assert_allclose(world_matrices(obj, names, AFTER), kept, atol=1e-5)


