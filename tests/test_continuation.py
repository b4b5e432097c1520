from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from motion_core import datasets, runtime
from motion_core.continuation import (
    ContinuationError,
    ContinuationSettings,
    Trust,
    continue_motion,
)
from motion_core.kinematics import forward_kinematics
from motion_core.model_edge import model_input
from motion_core.motion import CanonicalMotion
from motion_core.recipe import BEST_MATCH, FULL_TRUST, MODEL_ALONE, OWN_CYCLE, Options, decide
from motion_core.root_motion import heading, rows_to_absolute, yaw_matrix
from motion_core.root_travel import continue_root
from motion_core.rotations import expmap_make_continuous, expmap_to_rotmat, geodesic_angle
from motion_core.sample_takes import walk_cycle
from motion_core.seam import blend_seam, toward_pose, trust_ramp
from motion_core.self_check import check_on_take
from motion_core.skeleton import CMU, FOOT_JOINTS, H36M
from motion_core.tuning import TUNING

CONTACT_MM, HOLD_Z = TUNING.travel_contact_mm, TUNING.hold_z
RAMP_CHOICES_SECONDS, TURN_FADE_SECONDS = TUNING.ramp_choices_seconds, TUNING.turn_fade_seconds


def turning_path(frames=60, turn_per_frame=0.02, speed=40.0):
    """A root walking forward (mm a frame) while turning left at a constant rate."""
    yaw = turn_per_frame * np.arange(frames)
    step = speed * np.stack([np.sin(yaw), np.zeros(frames), np.cos(yaw)], -1)
    positions = np.cumsum(step, axis=0) + [0.0, 900.0, 0.0]
    return positions, yaw_matrix(yaw)


def walk_motion(skeleton, seconds=4.0, fps=25.0) -> CanonicalMotion:
    rows = walk_cycle(skeleton, seconds, fps)
    return CanonicalMotion.from_frames(rows_to_absolute(rows, skeleton), skeleton, fps)


def test_heading_of_a_yaw():
    angles = np.array([0.0, 0.5, -2.0, 3.0])
    np.testing.assert_allclose(heading(yaw_matrix(angles)), angles, atol=1e-12)


def faded_turn(rate_per_row: float, rows: np.ndarray, rate_hz: float = 25.0) -> np.ndarray:
    """The heading gained after ``rows`` rows by a turn that fades (continue_root's rule)."""
    fade = TURN_FADE_SECONDS * rate_hz
    return rate_per_row * fade * (1.0 - np.exp(-rows / fade))


def test_root_keeps_its_speed_and_a_fading_turn():
    positions, rotations = turning_path()
    observed = (positions[:50], rotations[:50])
    got_p, got_r = continue_root(observed, "continue", 25.0, 10)
    np.testing.assert_allclose(
        np.unwrap(heading(got_r)), 0.02 * 49 + faded_turn(0.02, np.arange(1, 11)), atol=1e-9
    )
    steps = np.diff(np.concatenate([positions[49:50], got_p]), axis=0)
    np.testing.assert_allclose(np.linalg.norm(steps[:, [0, 2]], axis=-1), 40.0, rtol=1e-6)
    np.testing.assert_allclose(got_p[:, 1], positions[49, 1])


def test_a_body_turning_on_the_spot_does_not_keep_spinning():
    positions, rotations = turning_path(speed=0.0, turn_per_frame=0.05)  # a kick, a spin
    _, got_r = continue_root((positions[:50], rotations[:50]), "continue", 25.0, 10)
    np.testing.assert_allclose(heading(got_r), heading(rotations[49]), atol=1e-9)


def test_root_in_place_stays_at_the_cut():
    positions, rotations = turning_path()
    got_p, got_r = continue_root((positions[:50], rotations[:50]), "in_place", 12, 10)
    np.testing.assert_allclose(got_p[:, [0, 2]], np.repeat(positions[49:50, [0, 2]], 10, 0))
    np.testing.assert_allclose(heading(got_r), 0.02 * 49, atol=1e-9)
    with pytest.raises(ValueError, match="root motion must be one of"):
        continue_root((positions, rotations), "fly", 25.0, 10)


def test_blend_removes_the_pop_and_fades_out():
    take = walk_cycle(H36M, seconds=3)
    observed = take[:50]
    popped = take[50:60].copy()
    popped[:, 3:] += 0.3  # a prediction that starts away from the observed motion

    def joints(frames):
        return expmap_to_rotmat(frames[..., 3:].reshape(frames.shape[:-1] + (32, 3)))

    blended = blend_seam(observed, popped, blend_rows=4)
    seam_jump = geodesic_angle(joints(observed[-1]), joints(blended[0])).max()
    raw_jump = geodesic_angle(joints(observed[-1]), joints(popped[0])).max()
    assert seam_jump < raw_jump / 3
    np.testing.assert_allclose(blended[4:], popped[4:])


def turning_walk(skeleton, lifted_mm=0.0, still_legs=False):
    """A walk whose root travels a left turn, lifted by ``lifted_mm`` at the cut; with
    ``still_legs`` the first pose held throughout (a body carried along)."""
    motion = walk_motion(skeleton)
    positions, rotations = turning_path(100, speed=48.0)
    positions[45:, 1] += lifted_mm
    expmaps = np.repeat(motion.expmaps[:1], 100, 0) if still_legs else motion.expmaps.copy()
    expmaps[:, 0] = Rotation.from_matrix(rotations).as_rotvec() * -1  # column form -> data's
    return replace(motion, root_positions=positions, expmaps=expmaps)[:50]


@pytest.mark.parametrize("skeleton", [H36M, CMU])
def test_a_turning_walk_in_flight_keeps_its_speed_and_turn(skeleton):
    # No foot near the floor at the cut (the body is lifted clear): the root keeps the
    # ground speed and the turn it had.
    history = turning_walk(skeleton, lifted_mm=2 * CONTACT_MM + 300.0)
    result = continue_motion(history, runtime.load("zero-velocity"), 25, blend_rows=0)
    got = result.motion
    assert len(got) == 26 and result.model == "zero-velocity"
    np.testing.assert_allclose(got.expmaps[0], history.expmaps[-1], atol=1e-12)  # row 0: the cut
    steps = np.diff(got.root_positions[:, [0, 2]], axis=0)
    np.testing.assert_allclose(np.linalg.norm(steps, axis=-1), 48.0, rtol=1e-6)
    root = expmap_to_rotmat(got.expmaps[:, 0]).swapaxes(-1, -2)
    np.testing.assert_allclose(
        np.unwrap(heading(root)), 0.02 * 49 + faded_turn(0.02, np.arange(26)), atol=1e-9
    )


@pytest.mark.parametrize("skeleton", [H36M, CMU])
def test_legs_held_still_keep_their_planted_foot_where_it_is(skeleton):
    # A body on the ground, continued by zero-velocity: it turns on as it did, but legs
    # that do not move do not travel - the planted foot stays put instead of skating on
    # at the speed the root had.
    history = turning_walk(skeleton, still_legs=True)
    got = continue_motion(history, runtime.load("zero-velocity"), 25, blend_rows=0).motion
    root = expmap_to_rotmat(got.expmaps[:, 0]).swapaxes(-1, -2)
    np.testing.assert_allclose(
        np.unwrap(heading(root)), 0.02 * 49 + faded_turn(0.02, np.arange(26)), atol=1e-9
    )
    feet = [skeleton.index(name) for name in FOOT_JOINTS]
    world = forward_kinematics(got.frames, skeleton)[:, feet]  # absolute root
    drift = np.linalg.norm(world[:, :, [0, 2]] - world[:1, :, [0, 2]], axis=-1).max(0)  # (F,)
    # One foot joint carries the body: its pivot's push, scaled by how far the history's
    # root went for what its feet pushed (here the most, MAX_LEG_GAIN: a body carried
    # along), moves it under 0.1 of the 1.2 m the root had gone in as long.
    assert drift.min() < 0.1 * 48.0 * 25
    travelled = np.linalg.norm(got.root_positions[-1, [0, 2]] - got.root_positions[0, [0, 2]])
    assert travelled < 0.2 * 48.0 * 25  # pivoting on the foot, not walking on


def test_expmaps_made_continuous_through_pi_agree_with_scipy():
    angles = np.linspace(2.9, 3.5, 13)
    axis = np.array([0.0, 0.6, 0.8])
    wrapped = Rotation.from_rotvec(angles[:, None] * axis).as_rotvec()  # scipy flips past pi
    assert np.abs(np.diff(wrapped, axis=0)).max() > 4.0
    continuous = expmap_make_continuous(wrapped[:, None])[:, 0]
    np.testing.assert_allclose(continuous, angles[:, None] * axis, atol=1e-9)
    np.testing.assert_allclose(
        Rotation.from_rotvec(continuous).as_matrix(), Rotation.from_rotvec(wrapped).as_matrix(),
        atol=1e-12,
    )


def test_joints_far_outside_training_are_held_and_named():
    predictor = runtime.load("dgcn-cmu")
    motion = walk_motion(CMU, fps=60.0)
    toe = CMU.joint_names.index("LeftToeBase")
    mean, std = predictor.stats
    column = 3 + 3 * toe
    expmaps = motion.expmaps.copy()
    expmaps[:, toe] = 0.0
    expmaps[:, toe, 0] = mean[column] + 3 * HOLD_Z * std[column]  # a rig convention, static
    history = replace(motion, expmaps=expmaps)[:120]
    plain = motion[:120]
    result = continue_motion(history, predictor, 30)
    before = continue_motion(plain, predictor, 30).held_joints
    assert set(result.held_joints) - set(before) == {"LeftToeBase"}
    assert any("LeftToeBase" in w for w in result.warnings)
    np.testing.assert_allclose(  # the take's own pose, as a rotation
        expmap_to_rotmat(result.motion.expmaps[:, toe]),
        expmap_to_rotmat(expmaps[119:120, toe]).repeat(31, 0), atol=1e-9,
    )


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"horizon_seconds": 0.0}, "more than 0"),
        ({"horizon_seconds": -1.0}, "more than 0"),
        ({"horizon_seconds": float("nan")}, "number of seconds"),
        ({"horizon_seconds": float("inf")}, "number of seconds"),
        ({"horizon_seconds": 61.0}, "at most 60"),
        ({"cut_frame": 100.5}, "whole scene frame"),
        ({"cut_frame": float("nan")}, "scene frame number"),
        ({"root_motion": "fly"}, "root motion"),
        ({"blend_seconds": -0.1}, "seam blend"),
    ],
)
def test_settings_refuse_what_cannot_run(changes, message):
    with pytest.raises(ContinuationError, match=message):
        ContinuationSettings(**changes)


def test_settings_take_a_whole_float_cut():
    assert ContinuationSettings(cut_frame=100.0).cut_frame == 100


def test_sixty_seconds_stay_physical():
    motion = walk_motion(H36M)
    history = motion[:50]
    for name in ("dgcn-h36m", "constant-velocity"):
        result = continue_motion(history, runtime.load(name), 60 * 25)
        heights = result.motion.root_positions[:, 1]
        assert np.all(np.isfinite(result.motion.expmaps))
        low, high = history.root_positions[:, 1].min(), history.root_positions[:, 1].max()
        assert low - 100.0 - 1e-6 <= heights.min() <= heights.max() <= high + 100.0 + 1e-6


def test_no_model_moves_the_roots_tilt_and_height():
    """H3.6M codes the root as per-frame deltas: repeating the last one (what a DGCN pass
    or zero-velocity does with columns it does not predict) would keep the body tipping,
    and CHA's own root tips and sinks the body on takes from elsewhere."""
    motion = walk_motion(H36M)
    pitch = np.clip(np.arange(50) - 40, 0, None) * 0.02  # leaning forward faster and faster
    root = Rotation.from_rotvec(np.stack([pitch, 0 * pitch, 0 * pitch], -1)).as_matrix()
    expmaps = motion.expmaps[:50].copy()
    expmaps[:, 0] = Rotation.from_matrix(root.swapaxes(-1, -2)).as_rotvec()  # data's form
    positions = motion.root_positions[:50].copy()
    positions[-10:, 1] -= np.arange(1, 11) * 5.0  # and sinking
    history = CanonicalMotion(positions, expmaps, H36M, 25.0)
    for name in ("zero-velocity", "dgcn-h36m", "cha-h36m"):
        predictor = runtime.load(name)
        got = continue_motion(history, predictor, 25).motion
        tilt = geodesic_angle(
            expmap_to_rotmat(got.expmaps[:, 0]), expmap_to_rotmat(expmaps[-1:, 0])
        )
        assert tilt.max() < 1e-9, name
        np.testing.assert_allclose(got.root_positions[:, 1], positions[-1, 1])


def test_a_repeating_take_goes_on_with_its_own_cycle():
    motion = walk_motion(H36M, seconds=8.0)
    history = motion[:50]
    predictor = runtime.load("dgcn-h36m")

    def speed(m: CanonicalMotion) -> float:  # mean joint speed, root zeroed, mm a row
        positions = forward_kinematics(m.frames, H36M, zero_root=True)
        return float(np.linalg.norm(np.diff(positions, axis=0), axis=-1).mean())

    observed = speed(history)
    handed = continue_motion(history, predictor, 100)
    plain = continue_motion(history, predictor, 100, long_method="model", self_check=False)
    assert handed.recipe.plays_on == OWN_CYCLE and plain.model == "dgcn-h36m"
    assert plain.recipe.plays_on == MODEL_ALONE
    # a take that hands over to its cycle is not damped
    assert not handed.recipe.check_on_take and handed.trust == FULL_TRUST
    late = slice(50, None)  # 2-4 s
    assert speed(handed.motion[late]) > 0.7 * observed
    lead = int(TUNING.cycle_lead_seconds * 25)  # the model's own rows, before the hand-over
    np.testing.assert_allclose(handed.motion.expmaps[:lead], plain.motion.expmaps[:lead])
    short = continue_motion(history, predictor, lead)  # within the model's lead: the model
    assert short.recipe.plays_on == MODEL_ALONE and short.trust.level == 1.0


def test_a_motionless_take_stays_still_once_the_models_drift_is_removed():
    motion = walk_motion(H36M)
    still = motion.with_frames(np.repeat(motion.frames[30:31], 50, 0))
    predictor = runtime.load("dgcn-h36m")

    def moved(result) -> float:  # largest joint rotation away from the held pose (rad)
        return float(geodesic_angle(expmap_to_rotmat(result.motion.expmaps[:, 1:]),
                                    expmap_to_rotmat(still.expmaps[-1:, 1:])).max())

    assert moved(continue_motion(still, predictor, 25)) < 1e-6
    assert moved(continue_motion(still, predictor, 25, remove_drift=False, self_check=False)) > 0.05


def test_a_baseline_stays_itself_past_the_models_lead():
    motion = walk_motion(H36M, seconds=8.0)  # a take that repeats
    history = motion[:100]
    held = continue_motion(history, runtime.load("zero-velocity"), 50, blend_rows=0)
    assert held.model == "zero-velocity" and not held.history_plays_on
    assert not held.recipe.check_on_take and not held.recipe.lock_feet
    np.testing.assert_allclose(
        held.motion.expmaps[:, 1:], history.expmaps[-1:, 1:].repeat(51, 0), atol=1e-12
    )


def test_toward_pose_follows_the_shortest_arc_like_scipys_slerp():
    rng = np.random.default_rng(3)
    joints = H36M.num_joints
    pose = np.concatenate([[10.0, 20.0, 30.0], rng.normal(0, 0.8, 3 * joints)])
    predicted = np.concatenate([[1.0, 2.0, 3.0], rng.normal(0, 0.8, 3 * joints)])[None]
    for trust in (0.0, 0.3, 1.0):
        got = toward_pose(predicted, pose, trust)[0]
        np.testing.assert_array_equal(got[:6], predicted[0, :6])  # the root is left alone
        for j in range(1, joints):
            ends = Rotation.from_rotvec([pose[3 + 3 * j : 6 + 3 * j],
                                         predicted[0, 3 + 3 * j : 6 + 3 * j]])
            expected = Slerp([0.0, 1.0], ends)([trust])[0]
            angle = (Rotation.from_rotvec(got[3 + 3 * j : 6 + 3 * j]) * expected.inv()).magnitude()
            assert angle < 1e-7


@pytest.mark.parametrize("ramp_seconds", RAMP_CHOICES_SECONDS)
def test_the_trust_is_reached_over_the_ramp_after_the_seam(ramp_seconds):
    weights = trust_ramp(Trust(0.25, ramp_seconds), 50, 25.0)
    ramp_rows = int(np.ceil(ramp_seconds * 25))  # the row that reaches the trust
    np.testing.assert_allclose(weights[0], 1.0 - 0.75 / (ramp_seconds * 25))  # near the model
    assert np.all(np.diff(weights[:ramp_rows]) < 0)
    np.testing.assert_allclose(weights[ramp_rows - 1 :], 0.25)


def test_a_model_that_loses_to_holding_on_the_take_is_damped_towards_the_pose():
    # A motionless take and the model's drift kept: on every earlier moment of the take
    # holding the pose is exact and the model drifts, so the check trusts it not at all.
    motion = walk_motion(H36M)
    still = motion.with_frames(np.repeat(motion.frames[30:31], 75, 0))
    predictor = runtime.load("dgcn-h36m")

    def moved(result, rows) -> float:  # largest joint rotation away from the held pose
        return float(geodesic_angle(expmap_to_rotmat(result.motion.expmaps[rows, 1:]),
                                    expmap_to_rotmat(still.expmaps[-1:, 1:])).max())

    # The model going on alone; in place, so no planted foot bends the held legs.
    alone = dict(remove_drift=False, long_method="model", root="in_place")
    checked = continue_motion(still, predictor, 50, **alone)
    unchecked = continue_motion(still, predictor, 50, self_check=False, **alone)
    # Holding is exact from the first moment, so the check also picks the quickest ramp.
    after_ramp = slice(int(RAMP_CHOICES_SECONDS[0] * 25) + 1, None)
    assert checked.trust == (0.0, RAMP_CHOICES_SECONDS[0])
    assert moved(checked, after_ramp) < 1e-6 < 0.05 < moved(unchecked, after_ramp)
    assert unchecked.trust == FULL_TRUST and not unchecked.recipe.check_on_take
    baseline = continue_motion(still, runtime.load("constant-velocity"), 50)
    assert not baseline.recipe.check_on_take  # a baseline stays itself
    assert baseline.trust == FULL_TRUST and not baseline.recipe.mirror


def test_of_the_choices_as_good_as_the_best_the_check_keeps_least_of_the_model():
    # A walk the model continues far better than holding does: the check trusts it in
    # full; were every choice counted as good as the best, the pose would win at once.
    motion = walk_motion(H36M, seconds=6.0)
    history = motion[:125]
    predictor = runtime.load("dgcn-h36m")

    take = model_input(history, predictor)
    recipe = decide(Options(25, long_method="model", root="in_place"), predictor, take.history)
    assert recipe.check_on_take

    def trust(margin: float):
        return check_on_take(take, predictor, recipe, replace(TUNING, check_margin=margin))

    assert trust(TUNING.check_margin) == FULL_TRUST
    assert trust(1e9) == (0.0, RAMP_CHOICES_SECONDS[0])
    assert continue_motion(history, predictor, 25, long_method="model",
                           root="in_place").trust == FULL_TRUST


def test_a_real_walk_continued_travels_at_the_pace_its_feet_set(data_root):
    # H3.6M S5 walking: where the add-on hands over to the take's own cycle, the root
    # moves as the planted feet push it; over 1-4 s it keeps the truth's ground speed
    # within a fifth.
    rows = datasets.load_take(datasets.h36m_take(5, "walking", 1), data_root)
    predictor = runtime.load("dgcn-h36m")

    def ground_speed(positions):  # mm a row
        return float(np.linalg.norm(np.diff(positions[:, [0, 2]], axis=0), axis=-1).mean())

    ratios = []
    for cut in range(100, len(rows) - 100, 75):
        absolute = rows_to_absolute(rows[cut - 100 : cut + 101], H36M)
        history = CanonicalMotion.from_frames(absolute[:100], H36M, 25.0)
        result = continue_motion(history, predictor, 100)
        if result.recipe.plays_on != OWN_CYCLE:  # where the walk turns it does not repeat
            continue
        got = result.motion
        ratios.append(ground_speed(got.root_positions[25:]) / ground_speed(absolute[124:, :3]))
    assert len(ratios) >= 4 and 0.8 < np.mean(ratios) < 1.2


def test_a_take_that_does_not_repeat_plays_on_from_its_best_match_after_the_models_second(
    data_root,
):
    rows = datasets.load_take(datasets.h36m_take(5, "greeting", 1), data_root)
    predictor = runtime.load("dgcn-h36m")

    def speed(m: CanonicalMotion) -> float:  # mean joint speed, root zeroed, mm a row
        positions = forward_kinematics(m.frames, H36M, zero_root=True)
        return float(np.linalg.norm(np.diff(positions, axis=0), axis=-1).mean())

    checked = 0
    for cut in range(100, len(rows) - 100, 100):
        history = CanonicalMotion.from_frames(rows_to_absolute(rows[cut - 100 : cut], H36M),
                                              H36M, 25.0)
        default = continue_motion(history, predictor, 100)
        if default.recipe.plays_on == OWN_CYCLE:  # this stretch repeats: the 0.4 s hand-over
            continue
        assert default.recipe.plays_on == BEST_MATCH and default.recipe.lead_seconds == 1.0
        alone = continue_motion(history, predictor, 100, long_method="model", self_check=False)
        lead = int(TUNING.late_lead_seconds * 25)  # the model's own rows, before the hand-over
        np.testing.assert_allclose(default.motion.expmaps[:lead], alone.motion.expmaps[:lead])
        late = slice(50, None)  # 2-4 s
        moving = [speed(m[late]) for m in (default.motion, alone.motion)]
        assert moving[0] > 2 * moving[1]
        short = continue_motion(history, predictor, lead)  # within the lead: the model alone
        assert short.recipe.plays_on == MODEL_ALONE
        checked += 1
    assert checked >= 3
