"""What the bpy tests compare an action by: every channel's keys."""

from blender_addon import actions


def snapshot(action, obj) -> dict[tuple[str, int], dict]:
    """Every channel's keys (co, handles, interpolation, ...), for checking that an
    action did not change. -> {(data_path, index): {attribute: (K, ...) array}}"""
    curves = actions.fcurves_of(action, obj)
    return {(c.data_path, c.array_index): actions.read_keys(c) for c in curves}
