"""The training set beyond H3.6M (benchmarks/training_set.py): what stays out, and a take
read through the add-on into the rows a model trains on."""

import sys
from pathlib import Path

import numpy as np
import pytest

from motion_core.continuation import resolve_predictor
from motion_core.root_motion import rows_to_absolute
from motion_core.rotations import expmap_to_rotmat
from motion_core.sample_takes import walk_cycle
from motion_core.skeleton import H36M
from sample_rigs.bvh import write_bvh

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import training_set  # noqa: E402

pytestmark = pytest.mark.bpy


def test_evaluation_takes_stay_out_of_training():
    corpus_paths, corpus_hashes = {"data/dataset-1_walk_happy_002.bvh"}, {"abc"}

    def reason(path, digest="fff"):
        return training_set.held_out_reason(path, digest, corpus_paths, corpus_hashes)

    assert "_001" in reason("data/dataset-2_walk_active_001.bvh")
    assert "corpus" in reason("data/dataset-1_walk_happy_002.bvh")
    assert "corpus" in reason("elsewhere/renamed.bvh", digest="abc")
    assert reason("data/dataset-2_walk_active_002.bvh") is None


def test_a_take_is_read_at_25_hz_and_coded_as_the_model_reads_it(tmp_path, scene):
    # A 30 fps file: rows 5k fall on its frames 6k, so they must be those frames' poses.
    walk = rows_to_absolute(walk_cycle(H36M, 4.0), H36M)
    path = tmp_path / "walk.bvh"
    write_bvh(path, walk, H36M, frame_time=1.0 / 30.0)
    rows, fps, frames = training_set.read_take(path, resolve_predictor("dgcn", "h36m"))
    assert frames == len(walk) and fps == pytest.approx(30.0, abs=1e-3)
    assert rows.shape == (int((len(walk) - 1) * 25 / 30) + 1, H36M.frame_width)
    on_frames, of_file = rows[::5], walk[::6][: len(rows[::5])]
    joints = (H36M.frame_width - 3) // 3

    def rotations(r):
        return expmap_to_rotmat(r[:, 6:].reshape(len(r), joints - 1, 3))

    np.testing.assert_allclose(rotations(on_frames), rotations(of_file), atol=1e-3)
    start = expmap_to_rotmat(walk[0, 3:6]).T
    decoded = rows_to_absolute(rows, H36M, start_position=walk[0, :3], start_rotation=start)
    np.testing.assert_allclose(decoded[::5, :3], of_file[:, :3], atol=1.0)  # mm
