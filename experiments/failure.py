"""A joint fails mid-task: the four-way comparison that makes the paper's case.

The arm, fully actuated (or with fewer passive joints than it will have),
tracks its path; at ``failure.time`` one actuator fails. Four runs of one
scenario, differing only in ``failure.variant``: (i) ``no_failure``; (ii)
``no_switch``, the all-actuated law goes on commanding the dead motor; (iii)
``brake``, the joint braked and the rest of the arm controlled (earlier work's
approach); (iv) ``switch``, the failure detected and the underactuated law of
Shin & Lee taking over with the joint swinging freely.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Annotated, Literal

import numpy as np
from pydrake.geometry import Meshcat

from freeswing.analysis.certify import check_scenario
from freeswing.diagrams.models import make_model_plant
from freeswing.diagrams.scenario import (
    DEFAULT_ACCURACY,
    DEFAULT_INTEGRATOR,
    DEFAULT_MAX_STEP_SIZE,
    MAX_DURATION_S,
    VARIANTS,
    CirclePath,
    FailureSpec,
    LinePath,
    ModelFile,
    PlanarArmModel,
    Scenario,
    SensingSettings,
)
from freeswing.runner import Run, run
from freeswing.systems.arguments import (
    NonNegative,
    PositiveCount,
    Range,
    check_arguments,
    check_count,
    check_number,
    check_period,
    implementation,
    shown,
)
from freeswing.systems.controller import ControllerConfig
from freeswing.systems.dynamics import FreeswingError

# The self-motion damping of the planar comparison's healthy, redundant phase
# (r = 3 > m = 2): N m s / rad.
PLANAR_NULL_SPACE_DAMPING = 10.0
# The fifth run's key: the switch, with the plain minimum-norm law before the failure.
PLAIN_VARIANT = "switch_plain"
# Numbers of each variant copied into the comparison's summary.
VARIANT_KEYS = ("max_tracking_error_m", "final_tracking_error_m", "max_abs_torque_Nm")
# And, for pointing and pose tasks, their orientation errors.
ORIENTATION_KEYS = ("max_orientation_error_rad", "final_orientation_error_rad")
# Per variant, what the failure stage saw (from the run's summary["failure"]).
DETECTION_KEYS = ("detection_time_s", "detected_actuator", "false_alarm", "switch_time_s")


def _planar_failure_scenario(
    path, plane, joint, at, detect, null_space_damping=PLANAR_NULL_SPACE_DAMPING
) -> Scenario:
    """``planar_failure_scenario`` without the bound on ``joint``: the command line's
    --set may give the arm more links after it (a joint it lacks: "no motorN")."""
    check_count("planar_failure_scenario(): joint", joint, minimum=1)
    # ``at`` and ``null_space_damping``: the scenario's fields check their range.
    scenario = Scenario(
        name=f"failure_{path}_{plane}_joint{joint}",
        model=PlanarArmModel(passive_joints=[], plane=plane),
        path=LinePath() if path == "line" else CirclePath(),
        # The healthy phase's self-motion damped, as the committed figures show it, and no
        # posture term (a scenario's default where r > m): these figures compare the
        # paper's minimum-norm law, with and without that damping.
        controller=ControllerConfig(null_space_damping=null_space_damping, posture_frequency=0.0),
        # The paper's arm is modelled exactly: its one fixed threshold (0.05 N m) detects
        # motor3's 0.15 N m within 2 ms; no rating or load part (the figures' numbers).
        failure=FailureSpec(
            actuator=f"motor{joint}", time=at, detection=detect, threshold_load_fraction=0.0
        ),
        certify="skip",
    )
    return scenario


@implementation(_planar_failure_scenario)
def planar_failure_scenario(
    path: Literal["line", "circle"],
    plane: Literal["horizontal", "vertical"],
    joint: PositiveCount,
    at: Annotated[float, Range(0.0, MAX_DURATION_S)],
    detect: Literal["told", "observer"],
    null_space_damping: NonNegative = PLANAR_NULL_SPACE_DAMPING,
) -> Scenario:
    """The paper's arm (Table I), fully actuated, whose joint ``joint`` (1 = base) fails
    at ``at`` s (``compare`` refuses a time outside the run)."""
    joints = len(PlanarArmModel().lengths)
    if check_count("planar_failure_scenario(): joint", joint, minimum=1) > joints:
        raise FreeswingError(
            f"planar_failure_scenario(): joint must be a joint of the paper's {joints}-joint "
            f"arm (1..{joints}), got {joint}"
        )
    return _planar_failure_scenario(path, plane, joint, at, detect, null_space_damping)


def failed_arm(scenario: Scenario) -> Scenario:
    """The arm after the failure, as a scenario without one: the failed joint passive."""
    _needs_failure(scenario, "failed_arm")
    handles = make_model_plant(scenario.model)
    actuator = handles.plant.GetJointActuatorByName(scenario.failure.actuator)
    joint = actuator.joint().name()
    model = scenario.model
    if isinstance(model, PlanarArmModel):
        number = [j.name() for j in handles.arm.joints].index(joint) + 1
        model = dataclasses.replace(model, passive_joints=[*model.passive_joints, number])
    elif isinstance(model, ModelFile):
        model = dataclasses.replace(model, passive_joints=[*model.passive_joints, joint])
    return dataclasses.replace(scenario, model=model, failure=None, certify="record")


def _needs_failure(scenario: Scenario, who: str) -> None:
    if scenario.failure is None:
        raise FreeswingError(
            f"{who}(): scenario must have a failure: section, got {scenario.name!r} without one"
        )


def check_comparable(scenario: Scenario) -> None:
    """Refuses a scenario ``compare`` cannot run: no failure, or one outside the run."""
    failure = scenario.failure
    if failure is None:
        raise FreeswingError("the failure comparison needs a scenario with a failure: section")
    if not 0.0 <= failure.time < scenario.duration:
        raise FreeswingError(
            f"the failure time {failure.time:g} s is outside the run (0..{scenario.duration:g} s)"
        )


def check_failed_arm(scenario: Scenario) -> str:
    """The failed arm's certificate of the path (one sentence); refused when unreachable."""
    return check_scenario(failed_arm(scenario)).message


@dataclass(frozen=True)
class FailureComparison:
    """The four runs and what they say.

    Attributes:
        scenario: the compared scenario (its variant is that of the last run).
        runs: variant -> Run.
        summary: failure_time_s, detection_delay_s, switch_time_s, the residual
            without failure and its threshold, and per variant its numbers
            (VARIANT_KEYS), outcome and message; the comparison's ``outcome`` is
            that of the switch.
        arrays: per variant its log (t, q, actuation, tip, desired).
        rates: label -> Run of the switch variant at each controller rate
            (``at_rate``), empty unless asked for.
        model_errors: label -> Run of the no_failure variant with the
            controller's model off (``with_mass_error``), empty unless asked for.
    """

    scenario: Scenario
    runs: dict
    summary: dict
    arrays: dict
    rates: dict = field(default_factory=dict)
    model_errors: dict = field(default_factory=dict)


# The rates the switch is compared at (label -> controller.period, s): the continuous
# law, and the digital loops of a Franka Panda (1 kHz) and a UR e-series arm (500 Hz).
RATES = {"continuous": 0.0, "1 kHz": 0.001, "500 Hz": 0.002}
# The healthy run with the controller and the observer believing every mass and inertia
# off by these factors (the true arm unchanged).
MASS_ERRORS = (0.95, 1.05)


def at_rate(scenario: Scenario, period: NonNegative) -> Scenario:
    """``scenario`` with its controller sampled every ``period`` s.

    0 is the continuous law, which reads the exact state (no sensing) and is
    integrated with the default integrator; a period (MIN_PERIOD_S..MAX_PERIOD_S)
    keeps the scenario's sensing (its noise and delay) and simulator.
    """
    check_number("at_rate(): period", period, nonnegative=True)
    if period != 0.0:
        check_period(period, "at_rate(): period")
    controller = dataclasses.replace(scenario.controller, period=float(period))
    if period > 0.0:
        return dataclasses.replace(scenario, controller=controller)
    simulator = dataclasses.replace(
        scenario.simulator,
        integration_scheme=DEFAULT_INTEGRATOR,
        accuracy=DEFAULT_ACCURACY,
        max_step_size=DEFAULT_MAX_STEP_SIZE,
        use_error_control=True,
    )
    return dataclasses.replace(
        scenario, controller=controller, sensing=SensingSettings(), simulator=simulator
    )


# The mass errors a comparison takes: a model a thousand times off is no model.
MASS_FACTOR_RANGE = (1e-3, 1e3)
# The most runs ``compare`` adds to its four (or five): rates and mass errors together.
MAX_EXTRA_RUNS = 16


def with_mass_error(
    scenario: Scenario, factor: Annotated[float, Range(*MASS_FACTOR_RANGE)]
) -> Scenario:
    """``scenario`` whose controller (and observer) believes every mass and inertia
    ``factor`` times the true one (1e-3..1e3): its ``controller_model`` is the model so
    scaled."""
    check_number("with_mass_error(): factor", factor, positive=True)
    model = scenario.model
    if isinstance(model, PlanarArmModel):
        believed = dataclasses.replace(model, masses=[m * factor for m in model.masses])
    else:
        believed = dataclasses.replace(model, mass_scale={"*": float(factor)})
    return dataclasses.replace(scenario, controller_model=believed)


def compare(
    scenario: Scenario,
    *,
    progress: Callable | None = None,
    rates: Mapping[str, float] | None = None,
    mass_errors: Sequence[float] = (),
    meshcat: Meshcat | None = None,
) -> FailureComparison:
    """Runs the four variants of ``scenario`` (which must have a ``failure``).

    ``progress(variant)`` is called before each run. ``rates`` (label ->
    controller period, e.g. ``RATES``) adds the switch variant at each rate
    (``at_rate``); ``mass_errors`` (factors, e.g. ``MASS_ERRORS``) adds the
    no_failure variant with the controller's model so far off
    (``with_mass_error``): does the observer stay quiet? ``meshcat`` records
    the switch variant's replay (its ``pictures``), the failed joint marked.
    """
    check_comparable(scenario)
    if len(rates or {}) + len(mass_errors) > MAX_EXTRA_RUNS:
        raise FreeswingError(
            f"compare(): rates and mass_errors must add at most {MAX_EXTRA_RUNS} runs, got "
            f"{len(rates or {})} rates and {len(mass_errors)} mass errors"
        )
    for label, period in (rates or {}).items():
        check_number(f"compare(): rates[{label!r}]", period, nonnegative=True)
        if period != 0.0:
            check_period(period, f"compare(): rates[{label!r}]")
    low, high = MASS_FACTOR_RANGE
    for factor in mass_errors:
        check_number("compare(): each of mass_errors", factor, positive=True)
        if not low <= factor <= high:
            raise FreeswingError(
                f"compare(): each of mass_errors must lie within {low:g}..{high:g}, got {factor!r}"
            )
        with_mass_error(scenario, factor)  # the model so scaled must be one (before any run)
    labels = [f"{factor:g}" for factor in mass_errors]
    if len(set(labels)) != len(labels):
        raise FreeswingError(
            f"compare(): mass_errors must differ (to 6 digits), got {shown(list(mass_errors))}"
        )
    failure = scenario.failure
    runs = {}
    for variant in VARIANTS:
        if progress is not None:
            progress(variant)
        runs[variant] = run(
            dataclasses.replace(
                scenario,
                name=f"{scenario.name}_{variant}",
                failure=dataclasses.replace(failure, variant=variant),
            ),
            meshcat=meshcat if variant == "switch" else None,
        )
    if scenario.controller.null_space_damping > 0.0:
        # The fifth run: the switch with the paper's plain minimum-norm law in the healthy,
        # redundant phase (no null-space damping), to show what that damping does.
        if progress is not None:
            progress(PLAIN_VARIANT)
        runs[PLAIN_VARIANT] = run(
            dataclasses.replace(
                scenario,
                name=f"{scenario.name}_{PLAIN_VARIANT}",
                controller=dataclasses.replace(scenario.controller, null_space_damping=0.0),
                failure=dataclasses.replace(failure, variant="switch"),
            )
        )
    rate_runs, error_runs = {}, {}
    switch = dataclasses.replace(failure, variant="switch")
    for label, period in (rates or {}).items():
        candidate = dataclasses.replace(
            at_rate(scenario, period),
            name=f"{scenario.name}_switch_{label.replace(' ', '_')}",
            failure=switch,
        )
        if dataclasses.replace(candidate, name="rate") == dataclasses.replace(
            runs["switch"].scenario, name="rate"
        ):
            rate_runs[label] = runs["switch"]  # the scenario's own rate: that run
            continue
        if progress is not None:
            progress(f"switch at {label}")
        rate_runs[label] = run(candidate)
    for factor in mass_errors:
        label = f"masses x {factor:g}"
        if progress is not None:
            progress(f"no_failure, {label}")
        error_runs[label] = run(
            dataclasses.replace(
                with_mass_error(scenario, factor),
                name=f"{scenario.name}_no_failure_masses_{factor:g}",
                failure=dataclasses.replace(failure, variant="no_failure"),
            )
        )
    summary = _summary(scenario, runs)
    if rate_runs:
        summary["rates"] = {
            label: {
                "controller_period_s": result.scenario.controller.period,
                "sensing": dataclasses.asdict(result.scenario.sensing),
                **_variant_entry(result, failure),
            }
            for label, result in rate_runs.items()
        }
    if error_runs:
        summary["model_errors"] = {
            label: {
                "mass_scale": float(label.split(" x ")[1]),
                "outcome": result.outcome,
                **{
                    key: result.summary["failure"].get(key)
                    for key in (
                        "false_alarm",
                        "detection_time_s",
                        "detected_actuator",
                        "residual_peak_fraction_of_threshold",
                        "residual_peak_per_actuator_Nm",
                        "threshold_min_per_actuator_Nm",
                    )
                },
            }
            for label, result in error_runs.items()
        }
        summary["false_alarm_with_model_error"] = any(
            result.summary["failure"]["false_alarm"] for result in error_runs.values()
        )
    return FailureComparison(
        scenario, runs, summary, _arrays(runs), rates=rate_runs, model_errors=error_runs
    )


def _summary(scenario: Scenario, runs: dict[str, Run]) -> dict:
    failure = scenario.failure
    switch = runs["switch"].summary["failure"]
    summary = {
        "scenario": scenario.name,
        "failed_actuator": failure.actuator,
        "failure_time_s": failure.time,
        "detection": failure.detection,
        "detection_delay_s": switch["detection_delay_s"],
        "switch_time_s": switch["switch_time_s"],
        "residual_peak_without_failure_Nm": runs["no_failure"]
        .summary["failure"]
        .get("residual_peak_before_failure_Nm"),
        "residual_threshold_Nm": failure.threshold,
        "null_space_damping_Nms_per_rad": scenario.controller.null_space_damping,
        "detected_actuator": switch["detected_actuator"],
        # Anything detected before the failure (or in the run without one).
        "false_alarm": any(r.summary["failure"]["false_alarm"] for r in runs.values()),
        "controller_period_s": scenario.controller.period,
        "variants": {},
    }
    healthy = runs["no_failure"].summary["failure"]
    for key in (
        "residual_peak_fraction_of_threshold",
        "residual_peak_per_actuator_Nm",
        "threshold_min_per_actuator_Nm",
    ):
        if key in healthy:
            summary[f"{key}_without_failure"] = healthy[key]
    for variant, result in runs.items():
        entry = _variant_entry(result, failure)
        entry["q1_at_failure_rad"] = float(
            result.log.q[
                min(np.searchsorted(result.log.times, failure.time), len(result.log.q) - 1), 0
            ]
        )
        if variant in ("switch", PLAIN_VARIANT) and switch["switch_time_s"] is not None:
            later = result.log.times >= switch["switch_time_s"] + 0.5
            entry["max_error_from_0_5_s_after_switch_m"] = (
                float(result.tracking_error[later].max()) if later.any() else None
            )
        summary["variants"][variant] = entry
    summary["outcome"] = runs["switch"].outcome  # the paper's law decides the comparison
    return summary


def motor_choice(scenario: Scenario, *, progress: Callable | None = None) -> dict:
    """Which motor may fail: each actuator's failure, at the scenario's time, on its task.

    For each actuator k: the torque it carries at the failure time in the healthy
    run (what an observer can see go), and the switch variant with the failure
    told at once, on the continuous law (what is left for the paper's law when k is
    lost): its outcome, the smallest det(D D^T) after the failure (of the law with k
    passive; at a stop, the stop's), the largest |tau| / rating after the failure
    (logged) and the final errors. Returns actuator -> numbers.
    """
    check_comparable(scenario)
    failure = scenario.failure
    base = at_rate(scenario, 0.0)
    healthy = run(
        dataclasses.replace(
            base,
            name=f"{scenario.name}_healthy",
            failure=dataclasses.replace(failure, variant="no_failure", detection="told"),
        )
    )
    at_failure = min(np.searchsorted(healthy.log.times, failure.time), len(healthy.log.times) - 1)
    ratings = np.array(
        [np.inf if r is None else r for r in healthy.summary["torque_ratings_Nm"]], dtype=float
    )
    out = {}
    for k, actuator in enumerate(healthy.summary["actuator_names"]):
        if progress is not None:
            progress(actuator)
        result = run(
            dataclasses.replace(
                base,
                name=f"{scenario.name}_{actuator}_fails",
                failure=dataclasses.replace(
                    failure, actuator=actuator, detection="told", told_delay=0.0, variant="switch"
                ),
            )
        )
        after = result.log.times > failure.time  # the law with k passive
        measure = result.log.measure[after]
        torque = np.abs(result.log.actuation[after]) / ratings[None, :]
        tau_k = float(healthy.log.commanded[at_failure, k])
        s = result.summary
        out[actuator] = {
            "torque_at_failure_Nm": tau_k,
            "torque_at_failure_to_rating": float(abs(tau_k) / ratings[k]),
            "outcome": result.outcome,
            "stop_time_s": (result.stop or {}).get("time_s"),
            "min_measure_after_failure": _finite_or_none(
                min([*measure, (result.stop or {}).get("singularity_measure", np.inf)])
            ),
            "max_torque_to_rating_after_failure": float(torque.max()) if torque.size else None,
            **{key: s[key] for key in VARIANT_KEYS + ORIENTATION_KEYS if key in s},
        }
    return out


def _finite_or_none(x) -> float | None:
    x = float(x)
    return x if np.isfinite(x) else None


def _variant_entry(result: Run, failure: FailureSpec) -> dict:
    """One run's numbers in the comparison's summary."""
    s = result.summary
    entry = {key: s[key] for key in VARIANT_KEYS}
    entry.update({key: s[key] for key in ORIENTATION_KEYS if key in s})
    entry.update({key: s["failure"][key] for key in DETECTION_KEYS})
    detected = s["failure"]["detection_time_s"]
    entry["detection_delay_s"] = (
        detected - failure.time
        if detected is not None and s["failure"]["failure_time_s"] is not None
        else None
    )
    entry["max_torque_to_rating"] = _torque_to_rating(s)
    entry["saturated_log_samples"] = int(sum(s["saturated_log_samples_per_actuator"]))
    entry["outcome"], entry["message"] = result.outcome, result.message
    return entry


def _torque_to_rating(summary: dict) -> float | None:
    """The largest |tau| / rating over the actuators that have a rating (None: none has)."""
    ratings = np.array([np.nan if r is None else r for r in summary["torque_ratings_Nm"]])
    peaks = np.asarray(summary["max_abs_torque_per_actuator_Nm"], dtype=float)
    rated = np.isfinite(ratings)
    if not rated.any() or peaks.size != ratings.size:
        return None
    return float((peaks[rated] / ratings[rated]).max())


def _arrays(runs: dict[str, Run]) -> dict:
    arrays = {}
    for variant, result in runs.items():
        arrays[f"{variant}_t"] = result.log.times
        arrays[f"{variant}_q"] = result.log.q
        arrays[f"{variant}_actuation"] = result.log.actuation
        arrays[f"{variant}_tip"] = result.tip
        arrays[f"{variant}_desired"] = result.log.desired
    return arrays


__all__ = [
    "MASS_ERRORS",
    "RATES",
    "FailureComparison",
    "at_rate",
    "check_failed_arm",
    "compare",
    "failed_arm",
    "motor_choice",
    "planar_failure_scenario",
    "with_mass_error",
]


check_arguments(globals())
