"""What a run's summary says in words beyond its numbers: saturation, ratings, a poor start.

Each function returns sentences for the summary's ``notes`` (which ``freeswing run``
also prints on stderr), so a run that completed but did something a real cell would
stop (a motor past its rating, a start that needs a torque far above what the path
does) says so instead of passing silently.

**The start is judged** against what the path itself needs. A configuration the
automatic start chooses (inverse kinematics from the seed) can put the tip on the
path's first point in a pose from which following the path costs far more torque, or
far faster joints, than the rest of the path does: near a singular configuration, or
with the passive link away from its rest. A start is named poor when, over its first
``START_WINDOW_FRACTION`` of the path, the largest |tau| (or |qdot|) is more than
``START_FACTOR`` times its median over the path, and above a floor
(``START_TORQUE_FLOOR_NM``, ``START_RATE_FLOOR_RAD_PER_S``) that keeps a nearly idle
run from being judged by its noise.
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.plant import MultibodyPlant

from freeswing.systems.arguments import (
    Array,
    NonNegative,
    check_arguments,
    check_array,
    check_finalized,
    check_number,
    is_number,
    shown,
)
from freeswing.systems.dynamics import FreeswingError

# The start transient: this fraction of the path's duration (at least two log samples).
START_WINDOW_FRACTION = 0.05
# A start needing more than this many times the path's median torque (or rate) is poor.
START_FACTOR = 10.0
# Floors below which a start is not judged (N m, rad/s).
START_TORQUE_FLOOR_NM = 1.0
START_RATE_FLOOR_RAD_PER_S = 0.5
# The guard's bounds a diverging free motion trips.
_GROWTH_BOUNDS = {
    "guard.max_abs_torque_Nm": "torque",
    "guard.max_abs_joint_rate_rad_per_s": "joint rate",
}


def _summary_keys(who: str, summary: dict, keys: tuple[str, ...]) -> None:
    missing = [key for key in keys if key not in summary]
    if missing:
        raise FreeswingError(
            f"{who}(): summary must be a run's summary (run_summary), it lacks {', '.join(missing)}"
        )


def _number_or_none(value) -> bool:
    return value is None or is_number(value)


# What each summary key the notes read holds: its words, and the test of one entry.
_LISTS = {
    "actuator_names": ("names (strings)", lambda x: isinstance(x, str)),
    "saturated_log_samples_per_actuator": (
        "counts (whole numbers >= 0)",
        lambda x: is_number(x) and float(x).is_integer() and x >= 0,
    ),
    "torque_limits_Nm": ("numbers or None", _number_or_none),
    "torque_to_rating_per_actuator": ("numbers or None", _number_or_none),
    "torque_ratings_Nm": ("numbers or None", _number_or_none),
    "max_abs_torque_per_actuator_Nm": ("numbers", is_number),
}


# Lists that are empty when no integration step was monitored.
_EMPTY = {"torque_to_rating_per_actuator": (0,), "max_abs_torque_per_actuator_Nm": (0,)}


def _summary_lists(who: str, summary: dict, keys: tuple[str, ...]) -> None:
    """Each of ``keys`` that ``summary`` holds is a list of what ``_LISTS`` says (None for
    the optional ones), one entry per actuator."""
    count = len(summary["actuator_names"]) if isinstance(summary["actuator_names"], list) else 0
    for key in keys:
        value = summary.get(key)
        if value is None and key != "actuator_names":
            continue
        words, test = _LISTS[key]
        if (
            not isinstance(value, list | tuple)
            or (key != "actuator_names" and len(value) not in (count, *_EMPTY.get(key, ())))
            or not all(test(x) for x in value)
        ):
            raise FreeswingError(
                f"{who}(): summary[{key!r}] must be a list of {words}, one per actuator, got "
                f"{shown(value)}"
            )


def saturation_notes(summary: dict) -> list[str]:
    """One sentence per actuator whose command passed its limit in the log."""
    _summary_keys("saturation_notes", summary, ("actuator_names",))
    _summary_lists(
        "saturation_notes",
        summary,
        ("actuator_names", "saturated_log_samples_per_actuator", "torque_limits_Nm"),
    )
    notes = []
    limits = summary.get("torque_limits_Nm")
    samples = summary.get("logged_samples", 0)
    source = "its rating" if summary.get("saturation") == "ratings" else "its torque limit"
    for name, count, limit in zip(
        summary["actuator_names"],
        summary.get("saturated_log_samples_per_actuator", []),
        limits or [],
        strict=False,
    ):
        if count and limit is not None:
            notes.append(
                f"{name} saturated at {source}, {limit:g} N m, in {count} of {samples} log samples"
            )
    return notes


def rating_notes(summary: dict) -> list[str]:
    """One sentence per actuator whose peak |tau| exceeded its rating (no saturation there)."""
    _summary_keys(
        "rating_notes",
        summary,
        ("actuator_names", "torque_ratings_Nm", "max_abs_torque_per_actuator_Nm"),
    )
    _summary_lists(
        "rating_notes",
        summary,
        (
            "actuator_names",
            "torque_ratings_Nm",
            "max_abs_torque_per_actuator_Nm",
            "torque_to_rating_per_actuator",
        ),
    )
    notes = []
    ratios = summary.get("torque_to_rating_per_actuator") or []
    for name, ratio, rating, peak in zip(
        summary["actuator_names"],
        ratios,
        summary["torque_ratings_Nm"],
        summary["max_abs_torque_per_actuator_Nm"],
        strict=False,
    ):
        if ratio is not None and rating is not None and ratio > 1.0 + 1e-9:
            notes.append(
                f"{name} peaked at {peak:.4g} N m, {ratio:.3g} times its rating of {rating:g} N m"
            )
    return notes


def free_motion_note(
    stop: dict | None, max_tracking_error_m: float, measure_0: float, certified: bool
) -> str | None:
    """A sentence when a run on a certified path stopped on a torque or rate bound with
    its tip on the path: the motion the law leaves free diverged (None otherwise).

    Theorem 1 bounds the end effector only; the passive joints' swing (and, for
    r > m, the self-motion the posture term does not reach) follows from the
    dynamics, and on some arms it runs away with the tip still on its path (the
    4-link arm of unit rods with joint 3 passive: its torque passes 1e6 N m an
    eighth of the way along the line, 1e-9 m from it, on any time scaling). On a
    path certified nonsingular D keeps its rank at every configuration that reaches
    the path, so a bound that fires there is this motion, not D; off such a path
    (or with the tip lost) nothing is said, since an approaching singularity grows
    the torque as well. Saying so keeps a user from looking for a singularity or a
    bad gain.

    Args:
        stop: the run's ``summary["stop"]`` (its ``criterion`` and
            ``singularity_measure``), or None for a run that was not stopped.
        max_tracking_error_m: the largest tip error over the run (m).
        measure_0: det(D D^T) at the start.
        certified: whether the path was certified nonsingular.
    """
    from freeswing.runner.summary import TRACKING_LOST_M

    if not certified or not isinstance(stop, dict):
        return None
    what = _GROWTH_BOUNDS.get(stop.get("criterion"))
    if what is None or not max_tracking_error_m <= TRACKING_LOST_M:
        return None
    measure = stop.get("singularity_measure")
    share = ""
    if is_number(measure) and is_number(measure_0) and measure_0 > 0:
        share = f" (det(D D^T) at {measure / measure_0:.2g} of its start value)"
    return (
        f"the path is certified nonsingular and the tip stayed within "
        f"{max_tracking_error_m:.3g} m of it while the {what} grew past its bound{share}: "
        "the motion the law leaves free (the passive joints' swing, and the self-motion "
        "when r > m) diverged, which Theorem 1 does not bound; another passive joint, start "
        "or path may keep it bounded"
    )


def judge_start(
    times: Array("N"), torque: Array("N", "nu"), rates: Array("N", "nv"), t_final: NonNegative
):
    """How the start compares with the path: a dict of the numbers and a sentence (None
    for a fair start).

    Args:
        times: (N,) log times (s), in increasing order.
        torque: (N, nu) commanded torques.
        rates: (N, nv) joint rates.
        t_final: the path's duration (s); the hold after it is not judged.
    """
    times = check_array("judge_start(): times", times, 1)
    torque = check_array("judge_start(): torque", torque, 2, len(times))
    rates = check_array("judge_start(): rates", rates, 2, len(times))
    t_final = check_number("judge_start(): t_final", t_final, nonnegative=True)
    if (np.diff(times) < 0.0).any():
        raise FreeswingError(
            f"judge_start(): times must be log times in increasing order, got {shown(times)}"
        )
    on_path = times <= t_final + 1e-12
    out = {"window_s": START_WINDOW_FRACTION * t_final, "factor": START_FACTOR, "poor": False}
    if np.count_nonzero(on_path) < 4 or torque.size == 0:
        return out, None
    window = on_path & (times <= times[0] + out["window_s"])
    window[: min(2, len(window))] = True
    sentences = []
    for key, values, floor, unit, what in (
        ("torque", np.abs(torque), START_TORQUE_FLOOR_NM, "N m", "|tau|"),
        ("rate", np.abs(rates), START_RATE_FLOOR_RAD_PER_S, "rad/s", "joint rate"),
    ):
        largest = values.max(axis=1)
        start, median = float(largest[window].max()), float(np.median(largest[on_path]))
        out[f"start_{key}"] = start
        out[f"median_{key}"] = median
        if start > floor and start > START_FACTOR * median:
            ratio = start / median if median > 0 else float("inf")
            k = int(np.flatnonzero(window)[np.argmax(largest[window])])
            sentences.append(
                f"its {what} reaches {start:.3g} {unit} at t = {times[k]:.2f} s, "
                f"{ratio:.3g} times the path's median of {median:.3g} {unit}"
            )
    if not sentences:
        return out, None
    out["poor"] = True
    sentence = (
        "the start is poor for this path: "
        + "; ".join(sentences)
        + " (give initial.q0, or an initial.seed nearer a good pose)"
    )
    return out, sentence


def joint_limit_margins(plant: MultibodyPlant, q: Array("N", "nq")) -> tuple[dict, list[str]]:
    """How close each joint came to its position limits over the log, and a sentence per
    joint that left them (a continuous plant applies no limit force).

    Returns ({"joint_limit_margin_rad": per joint (None where unlimited),
    "min_joint_limit_margin_rad": the smallest, None without limits}, notes). A margin
    is the smallest distance to the nearer limit; negative beyond it.
    """
    from freeswing.diagrams.models import position_names

    check_finalized(plant, "joint_limit_margins(): plant")
    q = check_array("joint_limit_margins(): q", q, 2, columns=plant.num_positions())
    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    names = position_names(plant)
    margins, notes = [], []
    for j, name in enumerate(names):
        if not (np.isfinite(lower[j]) or np.isfinite(upper[j])) or len(q) == 0:
            margins.append(None)
            continue
        margin = float(np.minimum(q[:, j] - lower[j], upper[j] - q[:, j]).min())
        margins.append(margin)
        if margin < 0.0:
            notes.append(
                f"{name} left its limits [{lower[j]:.4g}, {upper[j]:.4g}] by {-margin:.3g} rad "
                "(or m)"
            )
    known = [m for m in margins if m is not None]
    return {
        "joint_limit_margin_rad": margins,
        "min_joint_limit_margin_rad": min(known) if known else None,
    }, notes


check_arguments(globals())
