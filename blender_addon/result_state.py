"""What an armature keeps of its last Continue Motion: the one place that reads and writes it.

The state lives in the armature object's custom property :data:`KEY` (so it is saved
with the file, undone with the scene and readable with the add-on unregistered). The
take and each variation's action are ID pointers, not names: renaming either keeps the
pair, a deleted take reads as ``None``, and Shift+D gives the copy a state that points
at the actions Blender duplicated for it. An ID pointer is a user, so the take stays in
the file while a result plays in its place without a fake user.

A state written before the pointers (names) is read by looking the names up once.
"""

from __future__ import annotations

from dataclasses import dataclass

import bpy

KEY = "motion_continuation"  # custom property on the armature object


@dataclass(frozen=True)
class Variation:
    """One continuation of the cut: its action and how far it was from the take."""

    action: bpy.types.Action | None  # None once deleted
    method: str  # what made the motion, in words
    error_seconds: tuple[float, ...] = ()  # time after the cut of each error sample
    error_mm: tuple[float, ...] = ()  # canonical mm at those instants
    error_scene: tuple[float, ...] = ()  # the same in scene units


@dataclass(frozen=True)
class ResultState:
    take: bpy.types.Action | None  # the user's take behind the result; None once deleted
    take_name: str  # the take's name when continued, for messages only
    model: str
    skeleton: str
    cut_frame: int
    variations: tuple[Variation, ...]  # the first is the default continuation
    shown: int = 1  # the variation Show Variation played last (1-based)

    def actions(self) -> list[bpy.types.Action]:
        """The variations' actions that still exist, the first first."""
        return [v.action for v in self.variations if v.action is not None]

    def number_of(self, action: bpy.types.Action | None) -> int:
        """The 1-based number of the variation that is ``action`` (0 for none)."""
        for number, variation in enumerate(self.variations, start=1):
            if action is not None and variation.action == action:
                return number
        return 0


def has(obj: bpy.types.Object | None) -> bool:
    return obj is not None and KEY in obj


def _action(value) -> bpy.types.Action | None:
    """An ID pointer as stored, or an action's name as a state before pointers kept it."""
    if isinstance(value, bpy.types.Action):
        return value
    return bpy.data.actions.get(value) if isinstance(value, str) and value else None


def _variation(stored) -> Variation:
    return Variation(
        _action(stored.get("action")), str(stored.get("method", "")),
        *(tuple(float(x) for x in stored.get(name, ()))
          for name in ("error_seconds", "error_mm", "error_scene")),
    )


def read(obj: bpy.types.Object | None) -> ResultState | None:
    """``obj``'s result state, or None where it has none."""
    stored = obj.get(KEY) if obj is not None else None
    if stored is None:
        return None
    take = stored.get("take", stored.get("original"))
    variations = stored.get("variations") or [stored]  # one variation before there were more
    name = take.name if isinstance(take, bpy.types.ID) else str(stored.get("take_name", take))
    return ResultState(
        _action(take), name, str(stored.get("model", "")), str(stored.get("skeleton", "")),
        int(stored.get("cut_frame", 0)), tuple(_variation(v) for v in variations),
        int(stored.get("shown", 1)),
    )


def write(obj: bpy.types.Object, state: ResultState) -> None:
    obj[KEY] = {
        "take": state.take, "take_name": state.take_name, "model": state.model,
        "skeleton": state.skeleton, "cut_frame": int(state.cut_frame), "shown": state.shown,
        "variations": [
            {"action": v.action, "method": v.method, "error_seconds": list(v.error_seconds),
             "error_mm": list(v.error_mm), "error_scene": list(v.error_scene)}
            for v in state.variations
        ],
    }


def clear(obj: bpy.types.Object) -> None:
    if KEY in obj:
        del obj[KEY]


def referenced_elsewhere(action: bpy.types.Action, obj: bpy.types.Object) -> bool:
    """Whether an object other than ``obj`` plays ``action`` or keeps it in its result
    (a Shift+D copy shares them where Blender did not duplicate the actions)."""
    for other in bpy.data.objects:
        if other == obj:
            continue
        animation = other.animation_data
        if animation is not None and animation.action == action:
            return True
        state = read(other) if other.type == "ARMATURE" else None
        if state is not None and (state.take == action or action in state.actions()):
            return True
    return False
