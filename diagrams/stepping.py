"""How a run advances and ends: the one Simulator, its monitor on accepted steps.

``new_simulator`` is the only place a Simulator is made, and ``advance`` the
only loop that runs one, so every run ends the same way, with one of OUTCOMES:

- ``completed``: the whole duration was simulated;
- ``singularity``: det(D D^T) fell to the paper's eps, or to the guard's
  fraction of its start value;
- ``tracking_lost``: the tip strayed from the path (judged from the log, after
  the run: ``freeswing.runner``);
- ``limit``: a guard's torque or joint-rate bound, or the wall-clock budget;
- ``stalled``: less than STALL_REALTIME_RATE simulated s per wall-clock s;
- ``integrator_failure``: Drake's integrator gave up, or a value overflowed.

The stops are judged on accepted integration steps (a Simulator monitor),
never at the integrator's trial states, so the t and q they report are a
state the simulation reached.
"""

from __future__ import annotations

import math
import re
import time
from collections.abc import Callable
from typing import Annotated

import numpy as np
from numpy.typing import ArrayLike
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import (
    ApplySimulatorConfig,
    GetIntegrationSchemes,
    Simulator,
    SimulatorConfig,
)
from pydrake.systems.framework import Context, Diagram, EventStatus

from freeswing.diagrams.closed_loop import ClosedLoop
from freeswing.diagrams.scenario import MAX_DURATION_S, GuardSettings
from freeswing.systems.arguments import (
    NonNegative,
    Of,
    Range,
    check_arguments,
    check_array,
)
from freeswing.systems.dynamics import DynamicSingularityError, FreeswingError

OUTCOMES = (
    "completed",
    "tracking_lost",
    "singularity",
    "limit",
    "stalled",
    "integrator_failure",
)
# Simulated seconds per wall-clock second below which a run has stalled.
STALL_REALTIME_RATE = 1e-4
# A run's simulated seconds (and a wall-clock budget): 0..MAX_DURATION_S.
Seconds = Annotated[float, Range(0.0, MAX_DURATION_S)]
# The slowest pace a SimulatorConfig may ask for (0: as fast as it goes).
MIN_REALTIME_RATE = 1e-2


def set_initial_state(
    plant: MultibodyPlant,
    plant_context: Annotated[Context, Of("plant")],
    q0: ArrayLike,
    v0: ArrayLike | None = None,
) -> None:
    """Sets (q0, v0) (v0 None: at rest), refusing a misshapen or non-finite one in one sentence."""
    try:
        q0 = np.asarray(q0, dtype=float)
        v0 = np.zeros(plant.num_velocities()) if v0 is None else np.asarray(v0, dtype=float)
    except (TypeError, ValueError):
        raise FreeswingError(f"q0 and v0 must be lists of numbers, got {q0!r} and {v0!r}") from None
    for name, value, size in (
        ("q0", q0, plant.num_positions()),
        ("v0", v0, plant.num_velocities()),
    ):
        if value.shape != (size,) or not np.all(np.isfinite(value)):
            raise FreeswingError(f"{name} must be {size} finite numbers, got {value.tolist()!r}")
    plant.SetPositions(plant_context, q0)
    plant.SetVelocities(plant_context, v0)


def new_simulator(
    diagram: Diagram,
    plant: MultibodyPlant,
    q0: ArrayLike,
    v0: ArrayLike | None,
    config: SimulatorConfig,
) -> Simulator:
    """A Simulator of ``diagram`` configured by ``config``, with ``plant`` (a system of
    ``diagram``) at (q0, v0)."""
    _check_config(config)
    simulator = Simulator(diagram)
    ApplySimulatorConfig(config, simulator)
    try:
        context = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
        plant.ValidateContext(context)  # a plant of no diagram takes the root's context
    except RuntimeError:
        named = f" {diagram.get_name()!r}" if diagram.get_name() else " given"
        raise FreeswingError(
            f"new_simulator(): plant must be a system of the diagram{named}, got another plant"
        ) from None
    set_initial_state(plant, context, q0, v0)
    return simulator


def _check_config(config: SimulatorConfig) -> None:
    """The SimulatorConfig's values Drake would assert on (ending the process), loop on
    for ever, or take silently (an accuracy of NaN): one sentence naming the field."""
    if config.integration_scheme not in GetIntegrationSchemes():
        raise FreeswingError(
            f"config.integration_scheme must be one of {', '.join(GetIntegrationSchemes())}, "
            f"got {config.integration_scheme!r}"
        )
    # A tiny step is not refused: it crawls, and a StepMonitor's stall and wall-clock
    # guards end such a run (a scenario's max_step_size is at least MIN_PERIOD_S).
    step = config.max_step_size
    if not (math.isfinite(step) and 0.0 < step <= MAX_DURATION_S):
        raise FreeswingError(
            f"config.max_step_size must be a finite number of seconds > 0 and <= "
            f"{MAX_DURATION_S:g}, got {step!r}"
        )
    if not (math.isfinite(config.start_time) and abs(config.start_time) <= MAX_DURATION_S):
        raise FreeswingError(
            f"config.start_time must lie within -{MAX_DURATION_S:g}..{MAX_DURATION_S:g} s, got "
            f"{config.start_time!r}"
        )
    if not (math.isfinite(config.accuracy) and 0.0 < config.accuracy < 1.0):
        raise FreeswingError(f"config.accuracy must lie within 0..1, got {config.accuracy!r}")
    rate = config.target_realtime_rate
    if not (rate == 0.0 or (math.isfinite(rate) and MIN_REALTIME_RATE <= rate <= 1e9)):
        raise FreeswingError(
            f"config.target_realtime_rate must be 0 (as fast as it goes) or lie within "
            f"{MIN_REALTIME_RATE:g}..1e9, got {rate!r}"
        )


class StepMonitor:
    """Called by the Simulator after every accepted step (not on trial states).

    Keeps the largest actuator torque over every step (the 10 ms log can
    miss a peak); stops the run at a dynamic singularity (the paper's
    criterion, unless the controller is damped) or when a guard of the
    scenario fires, with t and q of that accepted step; ends a run that
    overruns its wall-clock budget; reports progress in simulated time. The
    controller's output stays pure: it does not raise inside a simulation.
    """

    def __init__(
        self,
        loop: ClosedLoop,
        plant: MultibodyPlant,
        *,
        threshold: NonNegative,
        exact: bool,
        guard: GuardSettings,
        max_wall_seconds: Seconds,
        stall_seconds: Seconds,
        duration: Seconds,
        progress: Callable | None = None,
    ):
        """
        Args:
            loop: the built loop (its ``applied_actuation_port`` and
                ``measure_port``).
            plant: the simulated MultibodyPlant.
            threshold: the paper's eps on det(D D^T); applied when ``exact``
                (an undamped law).
            guard: a ``GuardSettings`` (relative_measure, max_abs_torque_Nm,
                max_abs_joint_rate_rad_per_s; 0 turns one off).
            max_wall_seconds: the wall-clock budget (0: none).
            stall_seconds: the window a stall is judged over (0: never).
            duration: the simulated seconds the run is for (for progress).
            progress: called as progress(t, duration) about once a second.
        """
        if plant is not loop.plant:
            raise FreeswingError("StepMonitor(): plant must be the loop's plant (loop.plant)")
        self._actuation = loop.applied_actuation_port
        self._measure = loop.measure_port
        self.plant = self._plant = plant
        self._threshold = threshold
        self._exact = exact
        self._guard = guard
        self._budget = max_wall_seconds
        self._stall = stall_seconds
        self._window = None  # (wall, t) where the current stall window began
        self._duration = duration
        self._progress = progress
        self._start = time.perf_counter()
        self._last_report = self._start - 1.0  # the first check reports (the start)
        self._measure_0 = None
        self._root = None  # the root context the subcontexts below belong to
        self._contexts = None  # (measure's, actuation's, plant's) subcontexts of it
        self._peak = None  # the largest |tau| per actuator so far, Python floats
        self.stop = None  # (outcome, message, stop dict)

    @staticmethod
    def _eval(port, root_context):
        return port.Eval(port.get_system().GetMyContextFromRoot(root_context))

    @property
    def peak(self) -> np.ndarray | None:
        """The largest |tau| per actuator over the accepted steps so far (None before any)."""
        return None if self._peak is None else np.array(self._peak)

    def _subcontexts(self, root_context):
        """(measure's, actuation's, plant's) contexts in ``root_context``, looked up once."""
        if root_context is not self._root:
            self._root = root_context
            self._contexts = tuple(
                system.GetMyContextFromRoot(root_context)
                for system in (
                    self._measure.get_system(),
                    self._actuation.get_system(),
                    self._plant,
                )
            )
        return self._contexts

    def _stopped(self, root_context, outcome, criterion, value, bound, message):
        """Ends the run; ``message`` is "what: detail" (the time and q are added)."""
        plant_context = self._plant.GetMyContextFromRoot(root_context)
        t = root_context.get_time()
        q = np.array(self._plant.GetPositions(plant_context))
        q_text = ", ".join(f"{x:.4f}" for x in q)
        head, _, detail = message.partition(": ")
        sentence = f"{head} at t = {t:.4f} s: {detail} at q = [{q_text}] rad (an accepted step)"
        measure = float(self._eval(self._measure, root_context)[0])
        self.stop = (
            outcome,
            sentence,
            {
                "time_s": t,
                "q": q.tolist(),
                "singularity_measure": measure,
                "criterion": criterion,
                "value": float(value),
                "threshold": float(bound),
            },
        )
        return EventStatus.ReachedTermination(None, sentence)

    def _measure_note(self, measure: float) -> str:
        """ ", det(D D^T) = ... (... of its start)": how near a singularity a bound fired."""
        ratio = measure / self._measure_0 if self._measure_0 else float("nan")
        return f" with det(D D^T) = {measure:.3e} ({ratio:.1e} of its start value)"

    def __call__(self, root_context):
        g = self._guard
        measure_context, actuation_context, plant_context = self._subcontexts(root_context)
        measure = self._measure.Eval(measure_context).item(0)
        if self._measure_0 is None:
            self._measure_0 = measure
        # The rates first: they need no torque, which a runaway state may overflow.
        # Python floats: numpy's per-call cost exceeds the arithmetic on a few joints.
        rates = self._plant.GetVelocities(plant_context).tolist()
        rate = max(map(abs, rates), default=0.0)
        limit = g.max_abs_joint_rate_rad_per_s
        if limit > 0 and rate > limit:
            return self._stopped(
                root_context,
                "limit",
                "guard.max_abs_joint_rate_rad_per_s",
                rate,
                limit,
                f"joint-rate bound: a joint rate of {rate:.3g} rad/s exceeds "
                f"{limit:g} rad/s{self._measure_note(measure)}",
            )
        tau = list(map(abs, self._actuation.Eval(actuation_context).tolist()))
        self._peak = tau if self._peak is None else list(map(max, self._peak, tau))
        torque = max(tau, default=0.0)
        if self._exact and measure <= self._threshold:
            return self._stopped(
                root_context,
                "singularity",
                "singularity_threshold",
                measure,
                self._threshold,
                f"dynamic singularity: det(D D^T) = {measure:.3e} <= {self._threshold:.1e}",
            )
        ratio = measure / self._measure_0 if self._measure_0 > 0 else 1.0
        if self._exact and g.relative_measure > 0 and ratio <= g.relative_measure:
            return self._stopped(
                root_context,
                "singularity",
                "guard.relative_measure",
                ratio,
                g.relative_measure,
                f"dynamic singularity: det(D D^T) fell to {ratio:.3e} of its start value "
                f"(<= {g.relative_measure:g})",
            )
        if g.max_abs_torque_Nm > 0 and torque > g.max_abs_torque_Nm:
            return self._stopped(
                root_context,
                "limit",
                "guard.max_abs_torque_Nm",
                torque,
                g.max_abs_torque_Nm,
                f"torque bound: a torque of {torque:.3g} N m exceeds "
                f"{g.max_abs_torque_Nm:g} N m{self._measure_note(measure)}",
            )
        now = time.perf_counter()
        if self._progress is not None and now - self._last_report >= 1.0:
            self._last_report = now
            self._progress(root_context.get_time(), self._duration)
        t = root_context.get_time()
        if self._window is None:
            self._window = (now, t)
        elif self._stall > 0 and now - self._window[0] >= self._stall:
            rate = (t - self._window[1]) / (now - self._window[0])
            if rate < STALL_REALTIME_RATE:
                return self._stopped(
                    root_context,
                    "stalled",
                    "simulator.stall_seconds",
                    rate,
                    STALL_REALTIME_RATE,
                    f"the run stalled: {rate:.2e} simulated s per wall-clock s over the last "
                    f"{now - self._window[0]:.0f} s",
                )
            self._window = (now, t)
        if self._budget > 0 and now - self._start > self._budget:
            return self._stopped(
                root_context,
                "limit",
                "simulator.max_wall_seconds",
                now - self._start,
                self._budget,
                f"wall-clock budget: the run overran its {self._budget:g} s",
            )
        return EventStatus.Succeeded()


def failure_sentence(error: Exception, t: float, q: np.ndarray) -> str:
    """Drake's (or the controller's) error as one sentence with t and q.

    Drake's messages run to several sentences ("Error control wants to select
    step smaller than minimum allowed (1e-14). This is typically an
    indication that ..."); the first one says what happened.
    """
    q = check_array("q", q, 1)  # NaN and inf allowed: the state a failure reached
    text = " ".join(str(error).split()) or type(error).__name__
    if isinstance(error, FreeswingError) and " at t = " in text:  # it names t itself
        return f"the simulation broke down: {text}"
    first = re.split(r"(?<=[^.\d])\.\s+(?=[A-Z])", text, maxsplit=1)[0].rstrip(".")
    q_text = ", ".join(f"{x:.4f}" for x in q)
    return f"the integrator failed at t = {t:.4f} s: {first}, at q = [{q_text}] rad"


def advance(simulator: Simulator, monitor: StepMonitor, duration: Seconds):
    """Initializes ``simulator`` and advances it to ``duration`` under ``monitor``.

    ``duration`` (s) is no earlier than the simulator's time; the monitor's plant
    and ports are systems of the simulator's diagram.

    Returns (outcome, message, stop): ("completed", "", None), or the
    monitor's stop, or the singularity or failure that ended the run, each
    with t and q. Nothing is raised for how a run ends.
    """
    context = simulator.get_mutable_context()
    if not duration >= context.get_time():  # Drake asserts, ending the process (NaN too)
        raise FreeswingError(
            f"advance(): duration must not be before the simulator's time "
            f"{context.get_time():g} s, got {duration!r}"
        )
    plant = monitor.plant
    try:
        plant_context = plant.GetMyContextFromRoot(context)
        monitor._subcontexts(context)
    except RuntimeError:
        raise FreeswingError(
            "advance(): the monitor's plant and ports must be systems of the simulator's diagram"
        ) from None
    simulator.set_monitor(monitor)
    try:
        simulator.Initialize()  # the loggers take their first sample
        monitor(context)  # the start itself may be singular: judged before the first step
        if monitor.stop is None:
            simulator.AdvanceTo(duration)
    except DynamicSingularityError as error:  # a controller built to raise (stop_at_singularity)
        return (
            "singularity",
            str(error),
            {
                "time_s": error.time,
                "q": error.q.tolist(),
                "singularity_measure": error.measure,
                "threshold": error.threshold,
            },
        )
    except (RuntimeError, FreeswingError, SystemExit) as error:
        # FreeswingError: a value gone non-finite; SystemExit: a Drake assertion (its
        # "Failure at ..."), which would end the caller's program: any other exit is not ours.
        if isinstance(error, SystemExit) and not str(error).startswith("Failure at "):
            raise
        # The context holds the last state the simulator reached.
        q = np.asarray(plant.GetPositions(plant_context))
        stop = {"time_s": context.get_time(), "q": q.tolist()}
        return "integrator_failure", failure_sentence(error, context.get_time(), q), stop
    if monitor.stop is not None:
        return monitor.stop
    return "completed", "", None


check_arguments(globals())
