import numpy as np
import pytest

from motion_core.timing import ModelClock


@pytest.mark.parametrize("rate", [25.0, 60.0])
@pytest.mark.parametrize("fps", [24, 25, 30, 30000 / 1001, 60, 120])
def test_history_rows_and_keys_sit_on_the_scene_frames(rate, fps):
    clock = ModelClock(rate, fps)
    history = clock.history_instants(100, 50)
    assert history[-1] == 100 and len(history) == 50
    np.testing.assert_allclose(np.diff(history), fps / rate)
    rows = clock.row_instants(100, clock.rows_in(1.0))
    assert rows[-1] == pytest.approx(100 + fps, abs=fps / rate)  # one second after the cut
    keys = clock.key_frames(100, clock.rows_in(5.0))
    assert keys[0] == 100 and keys[-1] == np.floor(100 + clock.rows_in(5.0) * fps / rate + 1e-9)
    np.testing.assert_array_equal(np.diff(keys), 1)
    np.testing.assert_allclose(clock.rows_at(100, rows), np.arange(1, len(rows) + 1))


def test_counts_of_rows():
    clock = ModelClock(60.0, 30.0)
    assert clock.rows_in(1.0) == 60 and clock.rows_in(0.001) == 1
    assert clock.rows_between(1, 61) == 121  # frames 1..61 at 30 fps hold 2 s of 60 Hz rows
    assert clock.seconds(120) == 2.0


@pytest.mark.parametrize("bad", [0.0, -25.0, float("nan"), float("inf")])
def test_a_clock_needs_positive_rates(bad):
    with pytest.raises(ValueError, match="positive"):
        ModelClock(bad, 25.0)
