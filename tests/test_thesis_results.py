"""The transcribed thesis tables agree with the averages the thesis prints."""

import numpy as np

from motion_core.thesis_results import published


def averages(kind, dataset, metric, horizons):
    table = published(kind, dataset, metric)
    return [np.mean([row[str(h)] for row in table.values()]) for h in horizons]


def test_cmu_averages_match_the_printed_ones():
    # THESIS_NOTES / tables 3.5-3.6 and 4.4: CMU averages over the 8 actions.
    np.testing.assert_allclose(
        averages("cha", "cmu", "euler", (80, 160, 320, 400, 560, 720, 840, 1000)),
        [0.30, 0.50, 0.83, 0.96, 1.18, 1.29, 1.38, 1.41], atol=0.011,
    )
    np.testing.assert_allclose(averages("dgcn", "cmu", "euler", (80, 160, 320, 400)),
                               [0.23, 0.38, 0.69, 0.78], atol=0.006)
    np.testing.assert_allclose(averages("dgcn3d", "cmu", "mpjpe", (80, 160, 320, 400)),
                               [8.96, 17.16, 36.84, 46.56], atol=0.06)


def test_h36m_tables_cover_the_evaluable_actions():
    for kind in ("cha", "dgcn"):
        assert len(published(kind, "h36m", "euler")) == 11
    assert set(published("cha", "h36m", "euler")["walking"]) == {
        "80",
        "160",
        "320",
        "400",
        "560",
        "840",
        "1000",
    }
    assert published("dgcn3d", "h36m", "mpjpe")["walking"]["400"] == 33.2
