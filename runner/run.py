"""``run(scenario)``: certify, build, simulate, summarize; every run ends with a named outcome.

- ``completed``: the whole duration was simulated;
- ``singularity``: D lost rank (det(D D^T) <= the threshold, or the guard's
  fraction of its start value) and the run stopped, with t, q and the measure;
- ``tracking_lost``: it completed, but the tip strayed more than
  TRACKING_LOST_M beyond its initial error;
- ``limit``: a guard's torque or rate bound, or the wall-clock budget
  (``simulator.max_wall_seconds``), stopped it;
- ``stalled``: it simulated too little per wall-clock second;
- ``integrator_failure``: Drake's integrator gave up, or a value overflowed.

A path that the scenario's ``certify`` policy refuses, or any value that
cannot be run, is a ``FreeswingError`` before anything is simulated. The log
and summary hold the run up to its stop.
"""

from __future__ import annotations

import copy
import dataclasses
import time
from collections.abc import Callable
from dataclasses import field

import numpy as np
from pydrake.geometry import Meshcat
from pydrake.systems.framework import DiagramBuilder

from freeswing.analysis.certify import ScenarioCertificate, check_scenario
from freeswing.analysis.regions import RegionCache
from freeswing.diagrams import visualization
from freeswing.diagrams.closed_loop import ClosedLoop, Log, add_closed_loop
from freeswing.diagrams.initial import initial_state
from freeswing.diagrams.models import (
    chain_joints,
    chain_points,
    frame_rotations,
    task_positions,
)
from freeswing.diagrams.scenario import Scenario
from freeswing.diagrams.stepping import OUTCOMES, StepMonitor, advance, new_simulator
from freeswing.runner.notes import (
    free_motion_note,
    joint_limit_margins,
    judge_start,
    rating_notes,
    saturation_notes,
)
from freeswing.runner.summary import (
    damped_samples,
    desired_parts,
    failure_summary,
    hold_summary,
    lost_tracking,
    orientation_errors,
    run_summary,
)
from freeswing.systems.arguments import (
    check_arguments,
    check_fields,
    is_number,
    result_record,
    shown,
    unchecked,
)
from freeswing.systems.dynamics import FreeswingError
from freeswing.systems.faults import actuator_joint_name

# Log samples the arm's snapshots are drawn at.
SNAPSHOTS = 11


@result_record("freeswing.runner.run()")
class Run:
    """A finished (or stopped) run of a scenario.

    Attributes:
        scenario: what was run.
        outcome: one of ``stepping.OUTCOMES``.
        message: one sentence on how the run ended.
        stop: where a stopped run stopped (time_s; q, singularity_measure,
            criterion, value and threshold where a criterion stopped it), None
            when completed.
        log: the logged signals up to the end or the stop.
        tip: (N, m) actual controlled coordinates at the log times.
        snapshot_indices: log samples the chain is drawn at.
        chain: (S, k + 2, 3) world positions of the base, the chain's k
            joints and the end-effector at those samples.
        chain_passive: for each segment of ``chain`` (k + 1), whether the
            joint that moves it is passive (the first, base, segment is fixed).
        axes: the controlled world axes (0 = x, 1 = y, 2 = z).
        hold: ``hold_summary`` of the hold after the path (with its times and
            kinetic energy arrays), empty without a hold.
        summary: the headline numbers (``summary.run_summary``).
        orientation_error: (N,) the angle (rad) between the end-effector frame
            and its desired orientation (pose), or between the tool axis and
            its desired direction (pointing); None for a position task.
        certificate: what certification said (None when skipped).
        pictures: extra files the run made (``animation.html`` when
            recorded), name -> bytes.
        diagram: the simulated Diagram (for ``visualization.diagram_svg``); a
            deep copy shares it, a pickled Run leaves it out (None).
    """

    scenario: Scenario
    outcome: str
    message: str
    stop: dict | None
    log: Log
    tip: np.ndarray
    snapshot_indices: np.ndarray
    chain: np.ndarray
    chain_passive: tuple[bool, ...]
    axes: tuple[int, ...]
    hold: dict
    summary: dict
    certificate: ScenarioCertificate | None = None
    orientation_error: np.ndarray | None = None
    pictures: dict = field(default_factory=dict)
    diagram: object = field(default=None, repr=False)

    def __post_init__(self):
        check_fields(self)
        if self.outcome not in OUTCOMES:
            raise FreeswingError(
                f"Run(): outcome must be one of {', '.join(OUTCOMES)}, got {shown(self.outcome)}"
            )
        if "\n" in self.message or "\r" in self.message:  # the command line prints one line
            raise FreeswingError(f"Run(): message must be one line, got {shown(self.message)}")
        if (self.outcome == "completed") != (self.stop is None) and self.outcome != (
            "tracking_lost"
        ):
            raise FreeswingError(
                f"Run(): a completed run has no stop, and a stopped one its stop; got outcome "
                f"{self.outcome!r} with stop {shown(self.stop)}"
            )
        for name in ("tip", "snapshot_indices", "chain", "orientation_error"):
            value = getattr(self, name)
            if value is not None:
                value = np.asarray(value)
                if value.dtype.kind not in "iuf":
                    raise FreeswingError(f"Run(): {name} must be numbers, got {shown(value)}")
                object.__setattr__(self, name, value)
        times = self.log.times
        n = len(times)
        back = np.flatnonzero(np.diff(times) < 0.0) if times.ndim == 1 else [0]
        if len(back) or not np.isfinite(times).all():
            raise FreeswingError(
                f"Run(): log.times must be finite seconds that do not decrease, got {shown(times)}"
            )
        tip, chain, indices = self.tip, self.chain, self.snapshot_indices
        if tip.ndim != 2 or len(tip) != n or not 1 <= tip.shape[1] <= self.log.desired.shape[1]:
            raise FreeswingError(
                f"Run(): tip must be (N, m) with N = {n} (the log's samples) and m at most "
                f"{self.log.desired.shape[1]}, got shape {tip.shape}"
            )
        if len(self.axes) != tip.shape[1] or not all(a in (0, 1, 2) for a in self.axes):
            raise FreeswingError(
                f"Run(): axes must be the tip's {tip.shape[1]} world axes (0, 1, 2), got "
                f"{shown(self.axes)}"
            )
        if (
            indices.ndim != 1
            or indices.dtype.kind not in "iu"
            or not ((indices >= 0) & (indices < n)).all()
        ):
            raise FreeswingError(
                f"Run(): snapshot_indices must be log sample indices 0..{n - 1}, got "
                f"{shown(indices)}"
            )
        if chain.ndim != 3 or len(chain) != len(indices) or chain.shape[1:2] == (0,):
            raise FreeswingError(
                f"Run(): chain must be (S, k + 2, 3) with S = {len(indices)} (a snapshot each), "
                f"got shape {chain.shape}"
            )
        if chain.shape[2] != 3 or len(self.chain_passive) != chain.shape[1] - 1:
            raise FreeswingError(
                f"Run(): chain must be (S, k + 2, 3) world points and chain_passive one flag per "
                f"segment (k + 1), got shape {chain.shape} and {len(self.chain_passive)} flags"
            )
        error = self.orientation_error
        if error is not None and error.shape != (n,):
            raise FreeswingError(
                f"Run(): orientation_error must be (N,) with N = {n}, got shape {error.shape}"
            )
        self._check_summary()

    def _check_summary(self) -> None:
        """The summary's names match the log's columns (what the tables and figures read)."""
        s, log = self.summary, self.log
        names = {
            "joint_names": log.q.shape[1],
            "actuator_names": log.actuation.shape[1],
            "controlled_axes": self.tip.shape[1],
        }
        for key, size in names.items():
            value = s.get(key)
            if not (
                isinstance(value, list | tuple | str)
                and len(value) == size
                and all(isinstance(x, str) for x in value)
            ):
                raise FreeswingError(
                    f"Run(): summary must be the run's (run_summary): its {key} must be {size} "
                    f"names, one per column of the log (the axes as letters), got {shown(value)}"
                )
        if s.get("outcome", self.outcome) != self.outcome:
            raise FreeswingError(
                f"Run(): summary must be the run's: its outcome is {shown(s.get('outcome'))}, "
                f"the run's {self.outcome!r}"
            )
        if self.tip.dtype.kind == "f" and not np.isfinite(self.tip).all():
            raise FreeswingError(f"Run(): tip must be finite positions, got {shown(self.tip)}")
        if s.get("scenario") != self.scenario.name:
            raise FreeswingError(
                f"Run(): summary must be the run's (run_summary) of its scenario: it names "
                f"{shown(s.get('scenario'))}, the scenario is {self.scenario.name!r}"
            )
        numbers = ("max_abs_torque_Nm", "singularity_threshold")
        for key in ("max_tracking_error_m", *numbers):
            value = s.get(key)
            if not (is_number(value) or (value is None and key not in numbers)):
                raise FreeswingError(
                    f"Run(): summary must be the run's (run_summary): its {key} must be a "
                    f"number, got {shown(value)}"
                )
        if not isinstance(s.get("passive_joints"), list | tuple):
            raise FreeswingError(
                "Run(): summary must be the run's (run_summary): its passive_joints must be a "
                f"list of names, got {shown(s.get('passive_joints'))}"
            )

    def __getstate__(self) -> dict:
        """A pickled Run leaves out its Diagram (a Drake system does not pickle): the
        copy's ``diagram`` is None, its data whole."""
        return {**self.__dict__, "diagram": None}

    def __deepcopy__(self, memo) -> Run:
        """A deep copy shares the simulated Diagram (a Drake system does not clone
        itself here) and copies the data."""
        memo[id(self.diagram)] = self.diagram
        copied = object.__new__(type(self))
        for name, value in self.__dict__.items():
            object.__setattr__(copied, name, copy.deepcopy(value, memo))
        return copied

    @property
    def tracking_error(self) -> np.ndarray:
        """|tip - desired| at the log times (N,), m."""
        return np.linalg.norm(self.tip - self.log.desired[:, : self.tip.shape[1]], axis=1)


def _check_arguments(scenario, meshcat, progress, cache) -> Scenario:
    if not isinstance(scenario, Scenario):
        raise FreeswingError(f"run(): scenario must be a Scenario, got {shown(scenario)}")
    # Its checks again: a record changed behind them (object.__setattr__) is refused here.
    try:
        scenario = dataclasses.replace(scenario)
    except AttributeError:  # object.__new__(Scenario): no fields at all
        raise FreeswingError(
            "run(): scenario was not made by Scenario() (it has no fields); build it with "
            "Scenario(...) or read it with read_scenario"
        ) from None
    if progress is not None and not callable(progress):
        raise FreeswingError(f"progress must be a function progress(t, duration), got {progress!r}")
    if meshcat is not None:
        if not isinstance(meshcat, Meshcat):
            raise FreeswingError(f"meshcat must be a pydrake Meshcat, got {meshcat!r}")
    if cache is not None and not isinstance(cache, RegionCache):
        raise FreeswingError(f"cache must be a RegionCache, got {cache!r}")
    return scenario


def run(
    scenario: Scenario,
    *,
    meshcat: Meshcat | None = None,
    progress: Callable[[float, float], None] | None = None,
    cache: RegionCache | None = None,
) -> Run:
    """Certifies (per ``scenario.certify``), builds, initializes and simulates ``scenario``.

    Args:
        scenario: the run, as data.
        meshcat: a pydrake Meshcat to record the run in (``animation.html``
            in ``Run.pictures``); None builds no visualization.
        progress: called as progress(t, duration) about once a second of
            wall-clock time while the run simulates.
        cache: a ``RegionCache`` for the region maps certification computes
            (a sweep or ``reproduce`` shares one across runs).

    Raises:
        FreeswingError: the certify policy refuses the path
            (``CertificationRefused``), or a value the scenario holds cannot
            be run (an unknown frame, an unreachable start, ...), in one
            sentence; nothing was simulated.
    """
    scenario = _check_arguments(scenario, meshcat, progress, cache)
    certificate = check_scenario(scenario, cache=cache)
    builder = DiagramBuilder()
    loop = add_closed_loop(builder, scenario, meshcat=meshcat)
    diagram = builder.Build()
    diagram.set_name(f"freeswing_{scenario.name}")
    model, plant = loop.model, loop.plant
    start_rotation = loop.source.start_rotation()
    q0, v0, q0_rule = initial_state(
        scenario,
        model,
        loop.source.start_point(),
        None if start_rotation is None else start_rotation.matrix(),
    )
    simulator = new_simulator(diagram, plant, q0, v0, scenario.simulator.simulator_config())
    context = simulator.get_mutable_context()
    _start_replay(loop, meshcat)
    monitor = StepMonitor(
        loop,
        plant,
        threshold=scenario.controller.singularity_threshold,
        exact=scenario.controller.damping == 0.0,
        guard=scenario.guard,
        max_wall_seconds=scenario.simulator.max_wall_seconds,
        stall_seconds=scenario.simulator.stall_seconds,
        duration=scenario.duration,
        progress=progress,
    )
    start, cpu_start = time.perf_counter(), time.process_time()
    outcome, message, stop = advance(simulator, monitor, scenario.duration)
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu_start
    if outcome == "completed":
        message = f"simulated {scenario.duration:g} s"
    pictures = {}
    log = loop.read_log(context)
    if loop.visualizer is not None:
        failure = scenario.failure
        if failure is not None and failure.variant != "no_failure" and len(log.times):
            visualization.mark_failed_joint(
                meshcat,
                loop.visualizer,
                plant,
                actuator_joint_name(plant, failure.actuator),
                log.times,
                log.q,
                failure.time,
            )
        html = visualization.finish_replay(meshcat, loop.visualizer)
        pictures["animation.html"] = html.encode("utf-8")

    if len(log.times) == 0:  # the first sample itself failed: nothing was simulated
        raise FreeswingError(f"the run cannot start: {message}")
    # The whole log, however long (the public functions bound a user's request).
    tip = unchecked(task_positions)(plant, model.end_effector, log.q)
    orientation_error = None
    if model.end_effector.kind != "position":
        orientation_error = orientation_errors(
            unchecked(frame_rotations)(plant, model.end_effector, log.q),
            desired_parts(log, "pose", model.end_effector.position_size)["quaternion"],
            model.end_effector,
        )
    if outcome == "completed":
        lost = lost_tracking(log, tip, orientation_error)
        if lost is not None:
            outcome, message = "tracking_lost", lost[0]
            stop = {"time_s": lost[1]}
    summary = run_summary(
        scenario,
        loop,
        log,
        tip,
        wall_seconds=wall,
        outcome=outcome,
        message=message,
        q0_rule=q0_rule,
        integrator_steps=simulator.get_num_steps_taken(),
        peak_torques=monitor.peak,
    )
    if orientation_error is not None:
        summary["max_orientation_error_rad"] = float(orientation_error.max())
        summary["final_orientation_error_rad"] = float(orientation_error[-1])
    summary["stop"] = stop
    if scenario.failure is not None:
        summary["failure"] = failure_summary(scenario.failure, loop, context, log)
    hold = {}
    if scenario.hold_time > 0:
        hold = hold_summary(
            plant,
            log,
            scenario.path.t_final,
            _passive_indices(loop),
            end_effector=model.end_effector,
            passive_joints=model.passive_joints,
            tip=tip,
            end=loop.source.sample([scenario.path.t_final])[0][0],
            settings=scenario.hold,
        )
        summary["hold"] = {k: v for k, v in hold.items() if not isinstance(v, np.ndarray)}
    summary["damped_log_samples"] = damped_samples(
        loop.control.plant, loop.control.end_effector, log.q, log.v, scenario.controller.damping
    )
    summary["notes"] = list(model.notes)
    _note_rejected_steps(summary, simulator, scenario.simulator.integration_scheme)
    # The process CPU time of the simulation (the monitor and the loggers included).
    summary["timings"]["simulation_cpu_seconds"] = float(cpu)
    summary["derivative_evaluations"] = int(
        simulator.get_integrator().get_num_derivative_evaluations()
    )
    start, poor_start = judge_start(log.times, log.commanded, log.v, scenario.path.t_final)
    summary["start"] = start
    summary["notes"] += saturation_notes(summary) + rating_notes(summary)
    margins, limit_notes = joint_limit_margins(plant, log.q)
    summary.update(margins)
    summary["notes"] += limit_notes
    if poor_start is not None:
        summary["notes"].append(poor_start)
    if outcome == "limit" and len(log.measure):
        free = unchecked(free_motion_note)(
            stop,
            summary["max_tracking_error_m"],
            float(log.measure[0]),
            # The certificate is of the scenario's passive joints, not of a failed arm.
            certified=certificate is not None
            and bool(certificate.certified)
            and (
                scenario.failure is None
                or scenario.failure.variant == "no_failure"
                or scenario.failure.time > stop["time_s"]
            ),
        )
        if free is not None:
            summary["notes"].append(free)
    failure = scenario.failure
    if failure is not None and failure.time > scenario.duration:
        summary["notes"].append(
            f"the failure of {failure.actuator} at t = {failure.time:g} s comes after the "
            f"run's end ({scenario.duration:g} s): the actuator never failed"
        )
    if certificate is not None:
        summary["path_certified_nonsingular"] = bool(certificate.certified)
        summary["certificate"] = certificate.message
    snapshots = np.unique(np.linspace(0, len(log.times) - 1, SNAPSHOTS).round().astype(int))
    return Run._make(
        scenario=scenario,
        outcome=outcome,
        message=message,
        stop=stop,
        log=log,
        tip=tip,
        snapshot_indices=snapshots,
        chain=chain_points(plant, model.end_effector, log.q[snapshots]),
        chain_passive=(False,)
        + tuple(
            joint.name() in model.passive_joints
            for joint in chain_joints(plant, model.end_effector)
        ),
        axes=model.end_effector.axes,
        hold=hold,
        summary=summary,
        certificate=certificate,
        orientation_error=orientation_error,
        pictures=pictures,
        diagram=diagram,
    )


# Drake 1.51's error control restores a rejected step's state without marking it
# changed, so the caches that depend on the state alone (the plant's kinematics, its
# state output) keep the values of the rejected attempt's last stage; the integrators
# that end an attempt by evaluating there (first same as last) retry from them.
# benchmarks/bench_closed_loop.py shows it: the same runs with caching disabled.
STALE_RETRY_SCHEMES = ("runge_kutta5", "bogacki_shampine3")


def _note_rejected_steps(summary: dict, simulator, scheme: str) -> None:
    """summary["integrator_rejected_steps"], and a note when a retry may have been stale."""
    rejected = int(simulator.get_integrator().get_num_step_shrinkages_from_error_control())
    summary["integrator_rejected_steps"] = rejected
    if rejected and scheme in STALE_RETRY_SCHEMES:
        summary["notes"].append(
            f"the integrator rejected {rejected} steps; Drake's {scheme} retries a rejected "
            "step from the rejected attempt's kinematics, which costs accuracy: a smaller "
            "simulator.max_step_size (no step rejected) or runge_kutta3 avoids it"
        )


def _passive_indices(loop: ClosedLoop) -> list[int]:
    from freeswing.diagrams.models import position_names

    names = position_names(loop.plant)
    return [names.index(j) for j in loop.model.passive_joints if j in names]


def _start_replay(loop: ClosedLoop, meshcat) -> None:
    if loop.visualizer is None:
        return
    arm = loop.model.arm
    if arm is None:
        source = loop.source
        points = source.sample(np.linspace(0.0, source.t_final, 200))[0]
        if points.shape[1] == 3:
            visualization.start_spatial_replay(meshcat, loop.visualizer, points)
        else:
            loop.visualizer.StartRecording()
        return
    # The planar preset: the top-down view with the desired path drawn.
    source = loop.source
    points = source.sample(np.linspace(0.0, source.t_final, 200))[0]
    visualization.start_replay(meshcat, loop.visualizer, points, reach=sum(arm.params.lengths))


def data_columns(run: Run) -> dict[str, np.ndarray]:
    """The logged signals of a run as named columns with their units."""
    log, summary = run.log, run.summary
    columns = {"t_s": log.times}
    for j, name in enumerate(summary["joint_names"]):
        columns[f"q_{name}_rad"] = log.q[:, j]
    for j, name in enumerate(summary["joint_names"]):
        columns[f"v_{name}_rad_per_s"] = log.v[:, j]
    for j, name in enumerate(summary["actuator_names"]):
        columns[f"tau_{name}_Nm"] = log.actuation[:, j]
    kind = summary.get("task", {"kind": "position"})["kind"]
    desired = desired_parts(log, kind, len(summary["controlled_axes"]))
    for k, axis in enumerate(summary["controlled_axes"]):
        columns[f"desired_{axis}_m"] = desired["p"][:, k]
        columns[f"desired_{axis}dot_m_per_s"] = desired["pdot"][:, k]
        columns[f"tip_{axis}_m"] = run.tip[:, k]
    if desired["quaternion"] is not None:
        for k, name in enumerate("wxyz"):
            columns[f"desired_quaternion_{name}"] = desired["quaternion"][:, k]
        for k, name in enumerate("xyz"):
            columns[f"desired_w{name}_rad_per_s"] = desired["w"][:, k]
        columns["orientation_error_rad"] = run.orientation_error
    columns["det_DDt"] = log.measure
    columns["tracking_error_m"] = run.tracking_error
    if log.mode is not None:  # a failure: the supervisor's mode, the observer's residual
        columns["supervisor_mode"] = log.mode
    for j, name in enumerate(summary["joint_names"]):
        if log.residual is not None:
            columns[f"residual_{name}_Nm"] = log.residual[:, j]
        if log.threshold is not None and np.isfinite(log.threshold[0, j]):
            columns[f"threshold_{name}_Nm"] = log.threshold[:, j]
    return columns


# run checks each of its arguments itself (``_check_arguments``), in its own sentences.
check_arguments(globals(), skip=("run",))
