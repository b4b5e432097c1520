import numpy as np
import pytest

from motion_core import world_measures as wm

FPS = 30.0
HEIGHT = 2.0


def walk(speed: float, frames: int, start: int = 0, height: float = 1.0) -> np.ndarray:
    """Hips going along +X at ``speed`` (units / s). -> (frames, 3)"""
    t = (start + np.arange(frames)) / FPS
    return np.stack([speed * t, np.zeros_like(t), np.full_like(t, height)], -1)


def test_travel_error_is_the_ground_gap_over_the_truths_travel():
    truth, half = walk(1.0, 31), walk(0.5, 31)
    assert wm.travel_error(half, truth, 30, HEIGHT) == pytest.approx(0.5)
    assert wm.travel_error(truth, truth, 30, HEIGHT) == 0.0
    assert wm.travel_gap(half, truth, 30, HEIGHT) == pytest.approx(0.25)
    assert np.isnan(wm.travel_error(truth, walk(0.0, 31), 30, HEIGHT))
    assert np.isnan(wm.travel_error(truth, walk(0.05, 31), 30, HEIGHT))  # 0.025 heights
    assert wm.travel(truth, 30, HEIGHT) == pytest.approx(0.5)


def test_going_back_against_the_truths_heading_is_counted_per_frame():
    truth = walk(1.0, 31)
    assert wm.against_heading_share(walk(-1.0, 31), truth, HEIGHT, FPS) == 1.0
    assert wm.against_heading_share(truth, truth, HEIGHT, FPS) == 0.0
    sway = walk(-0.03, 31)  # a slow drift back (0.015 heights / s) is a sway, not counted
    assert wm.against_heading_share(sway, truth, HEIGHT, FPS) == 0.0
    back = truth.copy()
    back[11:, 0] = back[10, 0] - (back[11:, 0] - back[10, 0])  # back from frame 10 on
    assert wm.against_heading_share(back, truth, HEIGHT, FPS) == pytest.approx(20 / 30)
    assert np.isnan(wm.against_heading_share(truth, walk(0.0, 31), HEIGHT, FPS))


def test_the_planted_foot_is_the_lowest_near_the_floor_and_its_speed_is_measured():
    frames = 31
    planted = walk(0.3, frames, height=0.0)  # sliding on the floor at 0.3 / s
    lifted = walk(3.0, frames, height=0.5)  # the swing foot, fast, in the air
    feet = np.stack([planted, lifted], 1)
    speeds = wm.planted_foot_speeds(feet, 0.0, HEIGHT, FPS)
    assert len(speeds) == frames - 1
    assert np.allclose(speeds, 0.3 / HEIGHT)
    assert wm.planted_skate(feet[:, 1:], 0.0, HEIGHT, FPS) != wm.planted_skate(
        feet, 0.0, HEIGHT, FPS
    )
    assert np.isnan(wm.planted_skate(feet[:, 1:], 0.0, HEIGHT, FPS))  # none on the floor


def test_penetration_is_the_deepest_sink_below_the_floor():
    feet = np.zeros((5, 2, 3))
    assert wm.penetration(feet, 0.0, HEIGHT) == 0.0
    feet[3, 1, 2] = -0.1
    assert wm.penetration(feet, 0.0, HEIGHT) == pytest.approx(0.05)
    assert wm.floor_height(feet) == pytest.approx(-0.1)


def test_baselines_hold_the_hips_or_continue_their_last_velocity():
    truth = walk(1.0, 61)  # 30 frames of history, the cut, 30 after
    still = wm.still_hips(truth, 30)
    assert still.shape == (31, 3) and np.allclose(still, truth[30])
    assert np.allclose(wm.continued_velocity(truth, 30, FPS), truth[30:])


def test_cut_measures_of_a_perfect_result_and_of_one_standing_still():
    truth = walk(1.2, 61, start=-30)
    feet = np.stack([walk(0.0, 61, start=-30, height=0.0)] * 2, 1)  # planted, never slide
    measures = wm.cut_measures(truth[30:], feet[30:], truth, feet, 30, HEIGHT, FPS)
    assert measures["model_travel_error_1s"] == 0.0
    assert measures["still_travel_error_1s"] == pytest.approx(1.0)
    assert measures["velocity_travel_error_1s"] == pytest.approx(0.0)
    assert measures["truth_travel_1s"] == pytest.approx(0.6)
    assert measures["model_skate"] == 0.0 and measures["model_penetration"] == 0.0
    standing = wm.cut_measures(np.repeat(truth[30:31], 31, 0), feet[30:], truth, feet, 30,
                               HEIGHT, FPS)
    assert standing["model_travel_error_1s"] == pytest.approx(1.0)
    assert standing["model_travel_1s"] == 0.0 and standing["model_travel_gap_1s"] == 0.6
    with pytest.raises(ValueError, match="result frames"):
        wm.cut_measures(truth[31:], feet[31:], truth, feet, 30, HEIGHT, FPS)


def test_instants_past_the_horizon_have_no_travel_figures():
    truth = walk(1.2, 43, start=-30)  # 12 frames after the cut: 0.4 s
    feet = np.zeros((43, 2, 3))
    measures = wm.cut_measures(truth[30:], feet[30:], truth, feet, 30, HEIGHT, FPS)
    assert measures["model_travel_error_400ms"] == 0.0
    assert np.isnan(measures["model_travel_error_1s"]) and np.isnan(measures["truth_travel_1s"])
