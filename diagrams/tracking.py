"""One library call runs a scenario: ``run_tracking(scenario=...)``.

It builds the closed loop the scenario describes (model, path source,
controller, optional torque saturation, loggers), picks the initial state,
simulates it with Drake's Simulator, and returns a ``TrackingRun``: the log,
the actual tip path, the arm's chain at snapshot times (from the plant's own
kinematics, for any model) and a summary whose keys are the same for every
model. A run always ends with a named ``outcome``:

- ``completed``: the whole duration was simulated;
- ``singularity``: D lost rank (det(D D^T) <= the threshold) and the
  controller stopped the run, with t, q and the measure in ``message``;
- ``tracking_lost``: it completed, but the tip strayed more than
  TRACKING_LOST_M beyond its initial error;
- ``limit``: a guard's torque or rate bound, or the wall-clock budget
  (``simulator.max_wall_seconds``), stopped it;
- ``stalled``: it simulated less than STALL_REALTIME_RATE s per wall-clock
  second over ``simulator.stall_seconds``;
- ``integrator_failure``: Drake's integrator gave up (e.g. the step size
  collapsed), with t and the message.

The log and summary hold the run up to its stop. Certification against the
nonsingular region is an analysis step (``freeswing.analysis.certify``) done
before this call; its certificate can be passed in to be recorded.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.framework import DiagramBuilder

from freeswing.diagrams import visualization
from freeswing.diagrams.closed_loop import (
    TrackingLog,
    add_cartesian_controller,
    new_simulator,
)
from freeswing.diagrams.fault_tolerant import add_fault_tolerant_loop
from freeswing.diagrams.initial import initial_state
from freeswing.diagrams.models import (
    ModelHandles,
    actuator_effort_limits,
    actuator_names,
    add_model,
    chain_joints,
    chain_points,
    make_model_plant,
    position_names,
)
from freeswing.diagrams.scenario import (
    CirclePath,
    LinePath,
    PlanarArmModel,
    Scenario,
    WaypointsPath,
)
from freeswing.diagrams.stepping import OUTCOMES as OUTCOMES  # re-exported: run outcomes
from freeswing.diagrams.stepping import StepMonitor, advance
from freeswing.systems.dynamics import (
    FreeswingError,
    calc_decoupling_terms,
    calc_task_position,
    damping_schedule,
)
from freeswing.systems.trajectories import CircleSource, StraightLineSource, WaypointsSource

PATH_KINDS = {LinePath: "line", CirclePath: "circle", WaypointsPath: "waypoints"}
SNAPSHOTS = 11


@dataclass(frozen=True)
class TrackingRun:
    """A finished (or stopped) run of a scenario.

    Attributes:
        scenario: what was run.
        outcome: one of OUTCOMES.
        message: one sentence on how the run ended.
        stop: where a stopped run stopped (time_s; for a singularity also q,
            singularity_measure and threshold), None when completed.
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
        summary: the headline numbers (see ``tracking_summary``).
        pictures: extra files the run made (``animation.html`` when
            recorded), name -> bytes.
        diagram: the simulated Diagram (for ``diagram_svg``).
    """

    scenario: Scenario
    outcome: str
    message: str
    stop: dict | None
    log: TrackingLog
    tip: np.ndarray
    snapshot_indices: np.ndarray
    chain: np.ndarray
    chain_passive: tuple[bool, ...]
    axes: tuple[int, ...]
    hold: dict
    summary: dict
    pictures: dict = field(default_factory=dict)
    diagram: object = field(default=None, repr=False)


def make_source(path):
    """The Drake source of a scenario's path."""
    if isinstance(path, LinePath):
        return StraightLineSource(start=path.start, end=path.end, t_final=path.t_final)
    if isinstance(path, CirclePath):
        return CircleSource(
            center=path.center,
            radius=path.radius,
            t_final=path.t_final,
            theta_start=path.start_angle,
            theta_end=path.start_angle + path.sweep,
            normal=path.normal if len(path.center) == 3 else None,
        )
    if isinstance(path, WaypointsPath):
        return WaypointsSource(points=path.points, t_final=path.t_final)
    raise FreeswingError(f"unknown path type {type(path).__name__}")


def _control_model(scenario: Scenario, simulated: ModelHandles) -> ModelHandles:
    """The plant the controller believes: the simulated one unless given."""
    if scenario.controller_model is None:
        return simulated
    believed = make_model_plant(scenario.controller_model)
    a, b = simulated.plant, believed.plant
    sizes = lambda p: (p.num_positions(), p.num_velocities(), p.num_actuators())  # noqa: E731
    if sizes(a) != sizes(b) or position_names(a) != position_names(b):
        raise FreeswingError(
            "controller_model must have the simulated model's joints and actuators, in the "
            f"same order: (nq, nv, nu) = {sizes(b)} against {sizes(a)}"
        )
    return believed


def run_tracking(
    *, scenario: Scenario, meshcat=None, certificate=None, progress=None
) -> TrackingRun:
    """Builds, initializes and simulates ``scenario``; returns its TrackingRun.

    Args:
        scenario: the run, as data.
        meshcat: a pydrake Meshcat to visualize in (a SceneGraph and a
            MeshcatVisualizer are added); None builds no visualization.
        certificate: a path certificate (``freeswing.analysis.certify``) to
            record in the summary.
        progress: called as progress(t, duration) about once a second of
            wall-clock time while the run simulates.

    Raises:
        FreeswingError: a value the scenario holds cannot be run (an unknown
            frame, an unreachable start, ...), in one sentence.
    """
    if not isinstance(scenario, Scenario):
        raise FreeswingError(f"run_tracking needs a Scenario, got {type(scenario).__name__}")
    if progress is not None and not callable(progress):
        raise FreeswingError(f"progress must be a function progress(t, duration), got {progress!r}")
    if meshcat is not None:
        from pydrake.geometry import Meshcat

        if not isinstance(meshcat, Meshcat):
            raise FreeswingError(f"meshcat must be a pydrake Meshcat, got {meshcat!r}")
    if certificate is not None and not all(
        hasattr(certificate, a) for a in ("certified", "message")
    ):
        raise FreeswingError(
            "certificate must be what freeswing.analysis.certify returns (a "
            f"ScenarioCertificate), got {certificate!r}"
        )
    builder = DiagramBuilder()
    model = add_model(builder, scenario.model, scene_graph=meshcat is not None)
    control = _control_model(scenario, model)
    source = make_source(scenario.path)
    # The monitor stops the run on accepted steps; the controller's output stays pure.
    config = dataclasses.replace(scenario.controller, stop_at_singularity=False)
    if scenario.failure is not None:
        if scenario.controller_model is not None:
            raise FreeswingError("a scenario with a failure cannot also have a controller_model")
        loop = add_fault_tolerant_loop(
            builder,
            model.plant,
            model.end_effector,
            source,
            failure=scenario.failure,
            variant=scenario.failure.variant,
            config=config,
            log_period=scenario.simulator.log_period,
        )
    else:
        loop = add_cartesian_controller(
            builder,
            model.plant,
            model.end_effector,
            source,
            config=config,
            control_plant=control.plant,
            control_end_effector=control.end_effector,
            log_period=scenario.simulator.log_period,
        )
    visualizer = None
    if meshcat is not None and model.scene_graph is not None:
        from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams, Role

        visualizer = MeshcatVisualizer.AddToBuilder(
            builder,
            model.scene_graph,
            meshcat,
            MeshcatVisualizerParams(role=Role.kIllustration, publish_period=1 / 32),
        )
    diagram = builder.Build()
    diagram.set_name(f"freeswing_{scenario.name}")

    q0, v0, q0_rule = initial_state(scenario, model, source.start_point())
    simulator = new_simulator(diagram, model.plant, q0, v0, scenario.simulator.simulator_config())
    context = simulator.get_mutable_context()

    if visualizer is not None:
        if model.arm is not None:  # the planar preset: the top-down view with the path
            points = source.sample(np.linspace(0.0, source.t_final, 200))[0]
            reach = sum(model.arm.params.lengths)
            visualization.start_replay(meshcat, visualizer, points, reach=reach)
        else:
            visualizer.StartRecording()
    monitor = StepMonitor(
        loop,
        model.plant,
        threshold=scenario.controller.singularity_threshold,
        exact=scenario.controller.damping == 0.0,
        guard=scenario.guard,
        max_wall_seconds=scenario.simulator.max_wall_seconds,
        stall_seconds=scenario.simulator.stall_seconds,
        duration=scenario.duration,
        progress=progress,
    )
    start = time.perf_counter()
    outcome, message, stop = advance(simulator, monitor, scenario.duration)
    if outcome == "completed":
        message = f"simulated {scenario.duration:g} s"
    wall = time.perf_counter() - start
    pictures = {}
    if visualizer is not None:
        html = visualization.finish_replay(meshcat, visualizer)
        pictures["animation.html"] = html.encode("utf-8")

    log = loop.read_log(context, model.plant.num_positions())
    if len(log.times) == 0:  # the first sample itself failed: nothing was simulated
        raise FreeswingError(f"the run cannot start: {message}")
    plant = model.plant
    tip = tip_positions(plant, model.end_effector, log.q)
    snapshots = np.unique(np.linspace(0, len(log.times) - 1, SNAPSHOTS).round().astype(int))
    chain = chain_points(plant, model.end_effector, log.q[snapshots])
    chain_passive = (False,) + tuple(
        joint.name() in model.passive_joints for joint in chain_joints(plant, model.end_effector)
    )
    summary = tracking_summary(
        scenario,
        model,
        log,
        tip,
        wall_seconds=wall,
        outcome=outcome,
        message=message,
        q0_rule=q0_rule,
        evaluations=simulator.get_num_steps_taken(),
    )
    if outcome == "completed" and len(log.times):
        lost = _lost_tracking(log, tip)
        if lost is not None:
            outcome, message = "tracking_lost", lost[0]
            stop = {"time_s": lost[1]}
            summary["outcome"], summary["message"] = outcome, message
    per_step = monitor.peak if monitor.peak is not None else np.zeros(0)
    summary["max_abs_torque_Nm"] = float(per_step.max()) if per_step.size else 0.0
    summary["max_abs_torque_per_actuator_Nm"] = per_step.tolist()
    summary["stop"] = stop
    if scenario.failure is not None:
        summary["failure"] = failure_summary(scenario.failure, loop, context, log)
    hold = {}
    if scenario.hold_time > 0:
        names = position_names(plant)
        passive_index = [names.index(j) for j in model.passive_joints if j in names]
        hold = hold_summary(plant, log, scenario.path.t_final, passive_index)
        summary["hold"] = {k: v for k, v in hold.items() if not isinstance(v, np.ndarray)}
    summary["damped_log_samples"] = damped_samples(
        control.plant, control.end_effector, log.q, log.v, scenario.controller.damping
    )
    summary["notes"] = list(model.notes)
    if certificate is not None:
        summary["path_certified_nonsingular"] = bool(certificate.certified)
        summary["certificate"] = certificate.message
    return TrackingRun(
        scenario=scenario,
        outcome=outcome,
        message=message,
        stop=stop,
        log=log,
        tip=tip,
        snapshot_indices=snapshots,
        chain=chain,
        chain_passive=chain_passive,
        axes=model.end_effector.axes,
        hold=hold,
        summary=summary,
        pictures=pictures,
        diagram=diagram,
    )


def tip_positions(plant, end_effector, q: np.ndarray) -> np.ndarray:
    """Controlled coordinates of the end-effector at each configuration of ``q``."""
    context = plant.CreateDefaultContext()
    tip = np.empty((len(q), end_effector.m))
    for k, q_k in enumerate(q):
        plant.SetPositions(context, q_k)
        tip[k] = calc_task_position(plant, context, end_effector)
    return tip


# A completed run whose tip strays this far (m) beyond its initial error has lost
# the path: the paper's premise (exact decoupling) is gone.
TRACKING_LOST_M = 1e-3


def _lost_tracking(log: TrackingLog, tip: np.ndarray):
    """(sentence, time) when the tip strayed TRACKING_LOST_M beyond its start error."""
    m = tip.shape[1]
    error = np.linalg.norm(tip - log.desired[:, :m], axis=1)
    bound = TRACKING_LOST_M + error[0]
    beyond = np.flatnonzero(error > bound)
    if beyond.size == 0:
        return None
    k = int(beyond[0])
    return (
        f"the tip lost the path: its error reached {error.max():.3g} m (first above "
        f"{bound:.3g} m at t = {log.times[k]:.3f} s)",
        float(log.times[k]),
    )


def damped_samples(plant, end_effector, q, v, damping: float) -> int:
    """How many logged states the damped inverse acted at (lambda > 0)."""
    if damping <= 0.0:
        return 0
    context = plant.CreateDefaultContext()
    count = 0
    for q_k, v_k in zip(q, v):
        plant.SetPositionsAndVelocities(context, np.concatenate([q_k, v_k]))
        D = calc_decoupling_terms(plant, context, end_effector).D
        count += damping_schedule(D, damping) > 0.0
    return int(count)


def failure_summary(failure, loop, root_context, log: TrackingLog) -> dict:
    """When the failure happened, was detected and the law switched; the residual's peaks."""
    supervisor_context = loop.supervisor.GetMyContextFromRoot(root_context)
    detected = loop.supervisor.detection_time(supervisor_context)
    injected = failure.variant != "no_failure"
    out = {
        "actuator": failure.actuator,
        "mode": failure.mode,
        "detection": failure.detection,
        "variant": failure.variant,
        "failure_time_s": failure.time if injected else None,
        "detection_time_s": float(detected) if np.isfinite(detected) else None,
        "detected_actuator": loop.supervisor.failed_actuator(supervisor_context),
    }
    out["detection_delay_s"] = (
        out["detection_time_s"] - failure.time
        if injected and out["detection_time_s"] is not None
        else None
    )
    out["switch_time_s"] = (
        out["detection_time_s"] if failure.variant in ("switch", "brake") else None
    )
    if loop.residual_logger is not None:
        residual = np.abs(loop.residual_logger.FindLog(root_context).data().T)
        times = loop.residual_logger.FindLog(root_context).sample_times()
        before = times < failure.time if injected else np.ones(len(times), dtype=bool)
        out["residual_peak_before_failure_Nm"] = (
            float(residual[before].max()) if before.any() else None
        )
        out["residual_threshold_Nm"] = failure.threshold
    return out


def _rms(times: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Time-weighted RMS of each column over the log (trapezoidal weights)."""
    if len(times) < 2:
        return np.abs(values).max(axis=0) if len(values) else np.zeros(values.shape[1])
    weights = np.gradient(times)
    return np.sqrt((values**2 * weights[:, None]).sum(axis=0) / weights.sum())


def hold_summary(plant, log: TrackingLog, t_final: float, passive_index: list[int]) -> dict:
    """What the arm does while its tip is held at the path's end (t > t_final).

    The Cartesian law controls the tip only: the motion that remains is the
    internal (zero) dynamics. Its kinetic energy 1/2 v^T M(q) v is all of the
    arm's, since the tip is still. The period is the mean time between
    upward zero crossings of the first passive joint's rate; ``growth`` is the
    peak torque of the last third of the hold over that of the first third.
    """
    hold = log.times > t_final
    if np.count_nonzero(hold) < 3:
        return {}
    times, q, v, tau = log.times[hold], log.q[hold], log.v[hold], log.actuation[hold]
    context = plant.CreateDefaultContext()
    energy = np.empty(len(times))
    for k in range(len(times)):
        plant.SetPositions(context, q[k])
        energy[k] = 0.5 * v[k] @ plant.CalcMassMatrix(context) @ v[k]
    period = None
    if passive_index:
        rate = v[:, passive_index[0]]
        up = np.flatnonzero((rate[:-1] < 0.0) & (rate[1:] >= 0.0))
        if up.size >= 2:
            crossing = times[up] - rate[up] * (times[up + 1] - times[up]) / (
                rate[up + 1] - rate[up]
            )
            period = float(np.mean(np.diff(crossing)))
    third = max(1, len(times) // 3)
    first = float(np.abs(tau[:third]).max()) if tau.size else 0.0
    last = float(np.abs(tau[-third:]).max()) if tau.size else 0.0
    return {
        "hold_seconds": float(times[-1] - t_final),
        "peak_abs_torque_Nm": float(np.abs(tau).max()) if tau.size else 0.0,
        "rms_torque_per_actuator_Nm": _rms(times, tau).tolist(),
        "kinetic_energy_max_J": float(energy.max()),
        "kinetic_energy_mean_J": float(energy.mean()),
        "passive_period_s": period,
        "peak_torque_growth": last / first if first > 0 else None,
        "q1_travel_turns": float(np.ptp(q[:, 0]) / (2 * np.pi)),
        "times": times,
        "kinetic_energy_J": energy,
    }


def _finite_or_none(x):
    x = float(x)
    return x if np.isfinite(x) else None


def tracking_summary(
    scenario: Scenario,
    model: ModelHandles,
    log: TrackingLog,
    tip: np.ndarray,
    *,
    wall_seconds: float,
    outcome: str,
    message: str,
    q0_rule: str,
    evaluations: int,
) -> dict:
    """The headline numbers of a run; the same keys for every model."""
    plant = model.plant
    m = tip.shape[1]
    error = np.linalg.norm(tip - log.desired[:, :m], axis=1)
    names = position_names(plant)
    travel = np.abs(log.q - log.q[0]).max(axis=0) if len(log.q) else np.zeros(len(names))
    torque = np.abs(log.actuation).max(axis=0) if len(log.actuation) else np.zeros(0)
    ratings = actuator_effort_limits(plant)
    passive_index = [names.index(j) for j in model.passive_joints if j in names]
    limits = scenario.controller.torque_limits
    saturated = (
        (np.abs(log.commanded) > np.broadcast_to(np.asarray(limits, dtype=float), torque.shape))
        .sum(axis=0)
        .tolist()
        if limits
        else [0] * len(torque)
    )
    min_measure = float(log.measure.min()) if len(log.measure) else float("nan")
    sim_seconds = float(log.times[-1]) if len(log.times) else 0.0
    summary = {
        "scenario": scenario.name,
        "outcome": outcome,
        "message": message,
        "model": type(scenario.model).__name__,
        "path": PATH_KINDS[type(scenario.path)],
        "path_parameters": dataclasses.asdict(scenario.path),
        "controlled_axes": model.end_effector.axis_names,
        "gravity_m_per_s2": np.asarray(plant.gravity_field().gravity_vector()).tolist(),
        "joint_names": names,
        "actuator_names": actuator_names(plant),
        "passive_joints": list(model.passive_joints),
        "max_tracking_error_m": float(error.max()) if len(error) else None,
        "final_tracking_error_m": float(error[-1]) if len(error) else None,
        "max_abs_torque_Nm": float(torque.max()) if torque.size else 0.0,
        "max_abs_torque_per_actuator_Nm": torque.tolist(),
        "torque_ratings_Nm": [_finite_or_none(x) for x in ratings],
        "saturated_log_samples_per_actuator": saturated,
        "min_singularity_measure": _finite_or_none(min_measure),
        "singularity_threshold": scenario.controller.singularity_threshold,
        "singularity_margin": _finite_or_none(
            min_measure - scenario.controller.singularity_threshold
        ),
        "damping": scenario.controller.damping,
        "q_initial_rule": q0_rule,
        "q_initial": log.q[0].tolist() if len(log.q) else None,
        "q_final": log.q[-1].tolist() if len(log.q) else None,
        "joint_max_travel_rad": travel.tolist(),
        "q1_max_travel_turns": float(travel[0] / (2 * np.pi)) if travel.size else 0.0,
        "passive_joint_max_travel_rad": [float(travel[i]) for i in passive_index],
        "sim_seconds": sim_seconds,
        "wall_seconds": float(wall_seconds),
        "realtime_ratio": sim_seconds / wall_seconds if wall_seconds > 0 else None,
        "integrator_steps": int(evaluations),
        "logged_samples": int(len(log.times)),
        "integrator": scenario.simulator.integration_scheme,
        "accuracy": scenario.simulator.accuracy,
    }
    if len(log.times):
        rates = np.abs(log.v)
        k = np.unravel_index(int(np.argmax(rates)), rates.shape)
        summary["max_abs_joint_rate_rad_per_s"] = float(rates[k])
        summary["max_abs_joint_rate_joint"] = names[k[1]]
        summary["max_abs_joint_rate_time_s"] = float(log.times[k[0]])
        summary["rms_torque_per_actuator_Nm"] = _rms(log.times, log.actuation).tolist()
        end = int(np.argmin(np.abs(log.times - scenario.path.t_final)))
        summary["state_at_path_end"] = {
            "t_s": float(log.times[end]),
            "q": log.q[end].tolist(),
            "v": log.v[end].tolist(),
        }
    summary["timings"] = {
        "wall_seconds": float(wall_seconds),
        "realtime_ratio": summary["realtime_ratio"],
        "integrator_steps": int(evaluations),
    }
    if isinstance(scenario.model, PlanarArmModel):
        summary["plane"] = scenario.model.plane
        summary["lengths_m"] = list(scenario.model.lengths)
        summary["masses_kg"] = list(scenario.model.masses)
    return summary
