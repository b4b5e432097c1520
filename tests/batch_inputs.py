"""Inputs for the batch's tests: generated takes written as BVH files."""

from pathlib import Path

from motion_core.root_motion import rows_to_absolute
from motion_core.sample_takes import walk_cycle
from motion_core.skeleton import H36M
from sample_rigs.bvh import write_bvh


def walk_bvh(path: Path, seconds: float = 4.0) -> Path:
    """A generated walk of ``seconds`` at 25 fps on the H3.6M skeleton, as BVH."""
    write_bvh(path, rows_to_absolute(walk_cycle(H36M, seconds), H36M), H36M)
    return path
