"""Every tuned number of the continuation, in one frozen table.

Each field carries a one-line reason; the measurements behind the values are in
``docs/RESULTS.md`` (cited by section). Mechanism modules read :data:`TUNING`; nothing
else on the core path holds a tuned number. A variant for an experiment is
``dataclasses.replace(TUNING, field=value)`` passed where the mechanism takes one.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields


def _tuned(value, reason: str):
    """A table entry: its value and the one line that says why."""
    return field(default=value, metadata={"reason": reason})


@dataclass(frozen=True)
class Tuning:
    """The tuned numbers (seconds, mm, mm/s, radians, ratios); see each reason."""

    # ---- history the core reads ------------------------------------------------------
    history_seconds: float = _tuned(
        2.0, "the history the models are built around (CHA reads this much)")
    cycle_history_seconds: float = _tuned(
        4.0, "the take's own cycle needs more than one stride (1.7 s strides: 1.15 in 2 s)")

    # ---- inputs the model knows (RESULTS.md: Inputs) ---------------------------------
    hold_z: float = _tuned(
        8.0, "a joint this many stds from the training data is held: takes stay under 2.8")
    warn_z: float = _tuned(
        4.0, "past this a joint is unusual for the model, and the panel says so")

    # ---- the model's lead and what plays on after it (RESULTS.md: Long continuations)
    cycle_lead_seconds: float = _tuned(
        0.4, "where the take repeats, its cycle beats the model after 0.4 s (walking 55.9 mm)")
    late_lead_seconds: float = _tuned(
        1.0, "where it does not, the model leads its own first second (72.0 vs 76.9 mm)")
    variation_lead_seconds: float = _tuned(
        1.0, "a match other than the best fits the cut less well: the model leads longer")
    handover_blend_seconds: float = _tuned(
        0.3, "the crossfade from the model into the take's own continuation")
    match_seconds: float = _tuned(0.4, "the last moments compared with the history")
    min_loop_seconds: float = _tuned(0.5, "no shorter loop: a lag of a few rows would stutter")
    history_blend_seconds: float = _tuned(
        0.5, "the played history's seam offset fades over this (shorter: feet skate more)")
    variation_gap_seconds: float = _tuned(0.3, "distinct matches lie at least this far apart")

    # ---- whether a take repeats (RESULTS.md: Periodicity) ----------------------------
    period_min_rms_mm: float = _tuned(
        10.0, "joints that wobble less than this do not make a cycle")
    period_min_cycles: float = _tuned(
        1.25, "2 s of history holds 1.3 of H3.6M's slowest strides")
    period_min_correlation: float = _tuned(
        0.75, "a loosely held cycle (an in-place clip at 0.67-0.73) played 1.37x hold's error")

    # ---- the check on the take (RESULTS.md: The check on the take) -------------------
    check_seconds: float = _tuned(1.0, "each earlier moment is judged on the second after it")
    check_moments: int = _tuned(8, "earlier moments the model continues to judge itself")
    check_stride_seconds: float = _tuned(0.25, "the moments lie this far apart")
    trust_levels: tuple[float, ...] = _tuned(
        (0.0, 0.25, 0.5, 0.75, 1.0), "how far from the pose the model may be kept")
    ramp_choices_seconds: tuple[float, ...] = _tuned(
        (0.1, 0.25, 0.5, 1.0), "how soon the trust is reached: a wave 1.33 -> 1.05 of hold's")
    check_margin: float = _tuned(
        0.01, "choices this near the best count as good as it; the least of the model wins")

    # ---- the root (RESULTS.md: Root and feet) ----------------------------------------
    root_history_seconds: float = _tuned(
        2.0, "about two gait cycles, so the pelvis's sway (10-20 deg of yaw) is no turn")
    turn_speeds_mm_s: tuple[float, float] = _tuned(
        (300.0, 800.0), "a turn goes on in full from the upper speed, not below the lower")
    turn_fade_seconds: float = _tuned(
        0.5, "a turn fades over this: most of a walking curve, no spin after a kick")

    # ---- feet on the ground (RESULTS.md: Root and feet) ------------------------------
    travel_contact_mm: float = _tuned(
        50.0, "a foot joint this near its floor over the last 2 s carries the body")
    max_leg_gain: float = _tuned(
        2.0, "the feet's push scaled onto the root's path: rigs' legs are 0.98-1.18 canonical")
    travelling_mm_s: float = _tuned(
        300.0, "a body slower than this over the history stays put: walks 1-2 m/s, a kick 0.1")
    foot_contact_mm: float = _tuned(
        20.0, "a foot this near its floor is on it: held by the foot lock, measured as sliding")
    planted_speed_mm_s: float = _tuned(
        500.0, "a swinging foot passes the floor at 1-3 m/s; a planted one is slower")
    release_seconds: float = _tuned(0.2, "a released foot rejoins its free path over this")
    floor_seconds: float = _tuned(
        1.0, "the floor under a foot: the lowest it went over this (longer than a swing)")


TUNING = Tuning()


def reasons(table: Tuning = TUNING) -> dict[str, tuple[object, str]]:
    """Every entry of the table: ``{name: (value, reason)}``."""
    return {f.name: (getattr(table, f.name), f.metadata["reason"]) for f in fields(table)}
