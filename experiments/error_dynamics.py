"""Theorem 1 from an initial error: the simulated tip error against the exact solution."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Annotated

import numpy as np
from numpy.typing import ArrayLike

from freeswing.diagrams.scenario import shipped_scenario
from freeswing.runner import Run, run
from freeswing.systems.arguments import (
    MAX_COUNT,
    Positive,
    Range,
    check_arguments,
    check_number,
    check_vector,
)
from freeswing.systems.dynamics import FreeswingError

INITIAL_OFFSET_M = (0.06, -0.04)
# The latest time the exact solution is evaluated at (s): a run's longest duration.
MAX_TIME_S = 1e9


def check_times(who: str, times) -> np.ndarray:
    """``times`` (s) as a 1-D array of numbers within 0..MAX_TIME_S, in order (the
    error's clock starts at 0 and runs forward; a time may repeat)."""
    times = check_vector(f"{who}(): times", times)
    if times.size and not (0.0 <= times.min() and times.max() <= MAX_TIME_S):
        raise FreeswingError(
            f"{who}(): times must lie within 0..{MAX_TIME_S:g} s, got values from "
            f"{times.min():g} to {times.max():g}"
        )
    back = np.flatnonzero(np.diff(times) < 0.0)
    if back.size:
        k = int(back[0])
        raise FreeswingError(
            f"{who}(): times must not decrease, got {times[k]:g} s then {times[k + 1]:g} s "
            f"(entries {k} and {k + 1})"
        )
    return times


def exact_error(times: ArrayLike, e0: ArrayLike, kp: Positive) -> np.ndarray:
    """The critically damped solution (1 + w t) e^(-w t) e0, w = sqrt(kp), e_dot(0) = 0:
    (N, m) at the N ``times`` (s, 0..MAX_TIME_S) for the m-vector ``e0`` (at most
    MAX_COUNT numbers in all)."""
    times = check_times("exact_error", times)
    e0 = check_vector("exact_error(): e0", e0)
    kp = check_number("exact_error(): kp", kp, positive=True)
    if times.size * e0.size > MAX_COUNT:
        raise FreeswingError(
            f"exact_error(): {times.size:,} times of {e0.size:,} coordinates are more than "
            f"{MAX_COUNT:,} numbers"
        )
    w = np.sqrt(kp)
    return ((1.0 + w * times) * np.exp(-w * times))[:, None] * np.asarray(e0)[None, :]


@dataclass(frozen=True)
class ErrorDynamicsStudy:
    """Figure 9's run from a tip offset, and the exact error it must follow."""

    run: Run
    exact: np.ndarray
    summary: dict
    arrays: dict


# The integrator accuracies the study takes: finer would take hours of wall time.
ACCURACY_RANGE = (1e-12, 1e-2)


def error_dynamics(
    offset: ArrayLike = INITIAL_OFFSET_M,
    accuracy: Annotated[float, Range(*ACCURACY_RANGE)] = 1e-8,
) -> ErrorDynamicsStudy:
    """Figure 9's arm and line started with the tip ``offset`` (m, 2 numbers) off the
    path, simulated at ``accuracy`` (1e-12..1e-2). ``error_at_0_5_s_m`` is None when
    the run stopped before 0.5 s."""
    offset = check_vector("error_dynamics(): offset", offset, 2).tolist()
    check_number("error_dynamics(): accuracy", accuracy, positive=True)
    base = shipped_scenario("figure9")
    scenario = dataclasses.replace(
        base,
        name="figure9_initial_error",
        initial=dataclasses.replace(base.initial, tip_offset=list(offset)),
        simulator=dataclasses.replace(base.simulator, accuracy=accuracy),
        certify="skip",
    )
    result = run(scenario)
    kp = scenario.controller.kp[0]
    exact = exact_error(result.log.times, offset, kp)
    e = result.tip - result.log.desired[:, :2]
    summary = {
        "scenario": scenario.name,
        "initial_error_m": list(offset),
        "kp": kp,
        "max_deviation_from_exact_m": float(np.abs(e - exact).max()),
        "error_at_0_5_s_m": (
            float(np.linalg.norm(e[np.searchsorted(result.log.times, 0.5)]))
            if result.log.times[-1] >= 0.5
            else None
        ),
        "max_abs_torque_Nm": result.summary["max_abs_torque_Nm"],
        "outcome": result.outcome,
    }
    arrays = {"t": result.log.times, "e": e, "e_exact": exact, "actuation": result.log.actuation}
    return ErrorDynamicsStudy(result, exact, summary, arrays)


check_arguments(globals())
