"""The generated walker the data-model tests continue: an H3.6M rig keyed with 5 s of
the sample walk cycle at the scene's rate (frames 1-125 at 25 fps)."""

from motion_core.root_motion import rows_to_absolute
from motion_core.sample_takes import walk_cycle
from motion_core.skeleton import H36M
from sample_rigs.rigs import build_rig, key_take


def walk_rig(name: str = "Walker", action_name: str = "walk"):
    obj = build_rig("h36m", name=name)
    key_take(obj, rows_to_absolute(walk_cycle(H36M, 5.0), H36M), action_name=action_name)
    return obj
