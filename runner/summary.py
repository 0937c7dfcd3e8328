"""The headline numbers of a run, the same keys for every model, from its log."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Annotated, Literal

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Context

from freeswing.diagrams.closed_loop import ClosedLoop, Log
from freeswing.diagrams.models import position_names
from freeswing.diagrams.paths import PATH_KINDS
from freeswing.diagrams.scenario import FailureSpec, PlanarArmModel, Scenario
from freeswing.diagrams.stepping import OUTCOMES
from freeswing.systems.arguments import (
    Array,
    Count,
    NonNegative,
    Of,
    Range,
    check_arguments,
    check_array,
    check_count,
    check_finalized,
    check_number,
    shown,
)
from freeswing.systems.dynamics import (
    EndEffector,
    FreeswingError,
    calc_decoupling_terms,
    damping_schedule,
)
from freeswing.systems.faults import actuator_names
from freeswing.systems.rest import HoldSettings, link_motion, passive_link, swing_period
from freeswing.systems.tasks import check_rotation

# A completed run whose tip strays this far (m) beyond its initial error has lost
# the path: the paper's premise (exact decoupling) is gone.
TRACKING_LOST_M = 1e-3


# A completed run whose tool turns this far (rad) beyond its initial orientation error
# has lost its orientation task.
TRACKING_LOST_RAD = 1e-2


def desired_parts(
    log: Log, kind: Literal["position", "pointing", "pose"], k: Annotated[int, Range(1, 3)]
) -> dict[str, np.ndarray | None]:
    """The logged desired state split by the task's layout (``kind``, k position
    coordinates): p (N, k), pdot (N, k), and for a pointing or pose task quaternion
    (N, 4, w x y z) and w (N, 3, world)."""
    k = check_count("desired_parts(): k", k)
    needed = 2 * k if kind == "position" else 2 * k + 7
    if log.desired.ndim != 2 or log.desired.shape[1] != needed:
        raise FreeswingError(
            f"desired_parts(): a {kind} task of k = {k} coordinates logs {needed} desired "
            f"columns; this log has {log.desired.shape[1:] or 'none'}"
        )
    if kind == "position":
        return {
            "p": log.desired[:, :k],
            "pdot": log.desired[:, k : 2 * k],
            "quaternion": None,
            "w": None,
        }
    return {
        "p": log.desired[:, :k],
        "quaternion": log.desired[:, k : k + 4],
        "pdot": log.desired[:, k + 4 : 2 * k + 4],
        "w": log.desired[:, 2 * k + 4 : 2 * k + 7],
    }


def orientation_errors(
    rotations: Array("N", 3, 3), quaternions: Array("N", 4), end_effector: EndEffector
) -> np.ndarray:
    """The angle (rad) between each frame R_WF (N, 3, 3) and its desired orientation
    (quaternions (N, 4), w x y z; any length but 0)."""
    rotations = check_array("orientation_errors(): rotations", rotations, 3)
    if rotations.shape[1:] != (3, 3):
        raise FreeswingError(
            f"orientation_errors(): rotations must be (N, 3, 3) rotation matrices, got shape "
            f"{rotations.shape}"
        )
    quaternions = check_array(
        "orientation_errors(): quaternions", quaternions, 2, len(rotations), columns=4
    )
    if len(rotations):
        check_rotation("orientation_errors(): rotations", rotations)
        norms = np.linalg.norm(quaternions, axis=1)
        if not (norms > 1e-12).all():
            k = int(np.argmin(norms))
            raise FreeswingError(
                f"orientation_errors(): quaternions must be nonzero (w x y z, any length), got "
                f"{shown(quaternions[k].tolist())} at row {k}"
            )
    from pydrake.common.eigen_geometry import Quaternion
    from pydrake.math import RotationMatrix

    from freeswing.diagrams.initial import orientation_miss

    out = np.empty(len(rotations))
    for i, (R, q) in enumerate(zip(rotations, quaternions, strict=True)):
        R_d = RotationMatrix(Quaternion(q / np.linalg.norm(q))).matrix()
        out[i] = orientation_miss(end_effector, R, R_d)
    return out


def _check_log(who: str, log: Log, plant: MultibodyPlant) -> None:
    """``log`` a log of ``plant``: its q, v and torques one column per position, rate and
    actuator."""
    sizes = {
        "q": plant.num_positions(),
        "v": plant.num_velocities(),
        "actuation": plant.num_actuators(),
    }
    for name, size in sizes.items():
        array = getattr(log, name)
        if array.ndim != 2 or array.shape[1] != size:
            raise FreeswingError(
                f"{who}(): log must be a log of the plant given ({size} columns of {name}), got "
                f"{name} of shape {array.shape}"
            )


def lost_tracking(log: Log, tip: Array("N", "m"), orientation_error: Array("N") | None = None):
    """(sentence, time) when the tip strayed TRACKING_LOST_M beyond its start error (or the
    tool TRACKING_LOST_RAD beyond its start orientation error)."""
    n = len(log.times)
    tip = check_array("lost_tracking(): tip", tip, 2, n)
    if not 1 <= tip.shape[1] <= log.desired.shape[1]:
        raise FreeswingError(
            f"lost_tracking(): tip must hold the controlled coordinates (at most "
            f"{log.desired.shape[1]}), got shape {tip.shape}"
        )
    if orientation_error is not None:
        orientation_error = check_array(
            "lost_tracking(): orientation_error", orientation_error, 1, n
        )
    if n == 0:
        return None
    m = tip.shape[1]
    checks = [(np.linalg.norm(tip - log.desired[:, :m], axis=1), TRACKING_LOST_M, "tip", "m")]
    if orientation_error is not None:
        checks.append((orientation_error, TRACKING_LOST_RAD, "tool's orientation", "rad"))
    for error, allowed, what, unit in checks:
        bound = allowed + error[0]
        beyond = np.flatnonzero(error > bound)
        if beyond.size:
            k = int(beyond[0])
            return (
                f"the {what} lost the path: its error reached {error.max():.3g} {unit} (first "
                f"above {bound:.3g} {unit} at t = {log.times[k]:.3f} s)",
                float(log.times[k]),
            )
    return None


def damped_samples(
    plant: MultibodyPlant,
    end_effector: Annotated[EndEffector, Of("plant")],
    q: Array("N", "nq"),
    v: Array("N", "nv"),
    damping: Annotated[float, Range(0.0, 1e150)],
) -> int:
    """How many logged states the damped inverse acted at (lambda > 0; ``damping`` is the
    largest lambda, at most 1e150, so that lambda^2 is a number)."""
    damping = check_number("damped_samples(): damping", damping, nonnegative=True)
    check_finalized(plant, "damped_samples(): plant")
    q = check_array("damped_samples(): q", q, 2, columns=plant.num_positions())
    v = check_array("damped_samples(): v", v, 2, len(q), columns=plant.num_velocities())
    if damping <= 0.0:
        return 0
    context = plant.CreateDefaultContext()
    count = 0
    for q_k, v_k in zip(q, v):
        plant.SetPositionsAndVelocities(context, np.concatenate([q_k, v_k]))
        D = calc_decoupling_terms(plant, context, end_effector).D
        count += damping_schedule(D, damping) > 0.0
    return int(count)


def failure_summary(
    failure: FailureSpec, loop: ClosedLoop, root_context: Context, log: Log
) -> dict:
    """When the failure happened, was detected and the law switched; the residual's peaks.

    ``loop`` is the closed loop of a scenario with ``failure``, ``root_context`` the
    root context of its diagram and ``log`` what it logged."""
    if loop.supervisor is None or log.mode is None:
        raise FreeswingError(
            "failure_summary(): loop must be the closed loop of a scenario with a failure: "
            "section (it has no failure supervisor)"
        )
    try:
        supervisor_context = loop.supervisor.GetMyContextFromRoot(root_context)
    except (RuntimeError, ValueError):
        raise FreeswingError(
            "failure_summary(): root_context must be the root context of the loop's diagram"
        ) from None
    if failure.actuator not in actuator_names(loop.plant):
        raise FreeswingError(
            f"failure_summary(): failure must be the loop's failure: {failure.actuator!r} is "
            f"not an actuator of its plant ({', '.join(actuator_names(loop.plant))})"
        )
    detected = loop.supervisor.detection_time(supervisor_context)
    injected = failure.variant != "no_failure"
    out = {
        "actuator": failure.actuator,
        "joint": loop.plant.GetJointActuatorByName(failure.actuator).joint().name(),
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
    if loop.hold is not None and out["switch_time_s"] is not None:
        # A sampled loop holds the old law's torque until its next tick.
        period = loop.hold.period
        out["switch_time_s"] = float(np.floor(out["switch_time_s"] / period + 1e-9) + 1) * period
    # Anything detected with no failure, or before it, is a false alarm.
    out["false_alarm"] = out["detection_time_s"] is not None and (
        not injected or out["detection_time_s"] < failure.time
    )
    if log.residual is not None:
        residual, times = np.abs(log.residual), log.times
        before = times < failure.time if injected else np.ones(len(times), dtype=bool)
        out["residual_peak_before_failure_Nm"] = (
            float(residual[before].max()) if before.any() else None
        )
        out["residual_threshold_Nm"] = failure.threshold
        if log.threshold is not None and before.any():
            coordinates = np.isfinite(log.threshold[0])
            ratio = residual[before][:, coordinates] / log.threshold[before][:, coordinates]
            out["residual_peak_fraction_of_threshold"] = float(ratio.max())
            out["residual_peak_per_actuator_Nm"] = residual[before][:, coordinates].max(0).tolist()
            out["threshold_min_per_actuator_Nm"] = (
                log.threshold[before][:, coordinates].min(0).tolist()
            )
    return out


def _rms(times: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Time-weighted RMS of each column over the log (trapezoidal weights)."""
    if len(times) < 2:
        return np.abs(values).max(axis=0) if len(values) else np.zeros(values.shape[1])
    weights = np.gradient(times)
    return np.sqrt((values**2 * weights[:, None]).sum(axis=0) / weights.sum())


def hold_summary(
    plant: MultibodyPlant,
    log: Log,
    t_final: NonNegative,
    passive_index: list[int],
    *,
    end_effector: Annotated[EndEffector, Of("plant")] | None = None,
    passive_joints: Sequence[str] = (),
    tip: Array("N", "m") | None = None,
    end: Array("m") | None = None,
    settings: HoldSettings | None = None,
) -> dict:
    """What the arm does after the path (t > t_final): held, or brought to rest.

    The Cartesian law controls the tip only: the motion that remains is the
    internal (zero) dynamics. Its kinetic energy 1/2 v^T M(q) v is all of the
    arm's while the tip is still. The passive link's motion is read from its
    absolute angle in the plane of the task (``rest.link_motion``; the joint's
    own angle where the task is not planar): ``period_s`` is the period of
    that motion (``rest.swing_period``) in the mode ``hold``;
    ``time_to_rest_s`` the time after the path from which its rate stays at
    most the settings' tolerance (None if it never does);
    ``max_tip_excursion_m`` the tip's largest distance from the path's end
    ``end``; ``growth`` the peak torque of the last third of the phase over
    that of the first third.
    """
    check_finalized(plant, "hold_summary(): plant")
    t_final = check_number("hold_summary(): t_final", t_final, nonnegative=True)
    _check_log("hold_summary", log, plant)
    nq = plant.num_positions()
    for index in passive_index:
        if not 0 <= index < nq:
            raise FreeswingError(
                f"hold_summary(): passive_index must hold position indices 0..{nq - 1}, got "
                f"{passive_index!r}"
            )
    if tip is not None:
        tip = check_array("hold_summary(): tip", tip, 2, len(log.times))
        if end is not None and (np.ndim(end) != 1 or np.size(end) != tip.shape[1]):
            raise FreeswingError(
                f"hold_summary(): end must hold the tip's {tip.shape[1]} coordinates, got {end!r}"
            )
    settings = HoldSettings() if settings is None else settings
    hold = log.times > t_final
    if np.count_nonzero(hold) < 3:
        return {}
    times, q, v, tau = log.times[hold], log.q[hold], log.v[hold], log.actuation[hold]
    context = plant.CreateDefaultContext()
    energy = np.empty(len(times))
    for k in range(len(times)):
        plant.SetPositions(context, q[k])
        energy[k] = 0.5 * v[k] @ plant.CalcMassMatrix(context) @ v[k]
    angle = rate = None
    if end_effector is not None and passive_joints:
        try:
            link = passive_link(plant, end_effector, passive_joints[0])
            angle, rate = link_motion(plant, link, end_effector, q, v)
        except FreeswingError:  # not a planar task, or the tip is on another link
            angle = rate = None
    if angle is None and passive_index:
        angle, rate = q[:, passive_index[0]], v[:, passive_index[0]]
    period = rest_time = rate_at_end = None
    if rate is not None:
        rate_at_end = float(abs(rate[-1]))
        if settings.mode == "hold":
            period = swing_period(times, angle, rate)
        moving = np.flatnonzero(np.abs(rate) > settings.rest_tolerance_rad_per_s)
        if moving.size == 0:
            rest_time = 0.0
        elif moving[-1] + 1 < len(times):
            rest_time = float(times[moving[-1] + 1] - t_final)
    excursion = None
    if tip is not None and end is not None:
        distance = np.linalg.norm(tip[hold] - np.asarray(end)[None, :], axis=1)
        excursion = (float(distance.max()), float(distance[-1]))
    third = max(1, len(times) // 3)
    first = float(np.abs(tau[:third]).max()) if tau.size else 0.0
    last = float(np.abs(tau[-third:]).max()) if tau.size else 0.0
    out = {
        "mode": settings.mode,
        "hold_seconds": float(times[-1] - t_final),
        "period_s": period,
        "time_to_rest_s": rest_time,
        "rest_tolerance_rad_per_s": settings.rest_tolerance_rad_per_s,
        "passive_rate_at_end_rad_per_s": rate_at_end,
        "max_tip_excursion_m": None if excursion is None else excursion[0],
        "tip_offset_at_end_m": None if excursion is None else excursion[1],
        "max_tip_excursion_bound_m": (
            settings.max_tip_excursion_m if settings.mode == "rest" else None
        ),
        "peak_abs_torque_Nm": float(np.abs(tau).max()) if tau.size else 0.0,
        "rms_torque_per_actuator_Nm": _rms(times, tau).tolist(),
        "kinetic_energy_max_J": float(energy.max()),
        "kinetic_energy_mean_J": float(energy.mean()),
        "kinetic_energy_at_end_J": float(energy[-1]),
        "peak_torque_growth": last / first if first > 0 else None,
        "q1_travel_turns": float(np.ptp(q[:, 0]) / (2 * np.pi)),
        "times": times,
        "kinetic_energy_J": energy,
    }
    if angle is not None:
        out["link_angle_rad"] = np.asarray(angle)
        out["link_rate_rad_per_s"] = np.asarray(rate)
    return out


def rating_ratios(peaks: np.ndarray, ratings: np.ndarray) -> dict:
    """``max_torque_to_rating`` (the largest |tau| / rating over the actuators, None when no
    actuator has a rating) and ``torque_to_rating_per_actuator`` (None where unrated).

    ``peaks`` are the largest |tau| per actuator (finite, >= 0), or none at all (no step
    was monitored); ``ratings`` one per actuator, > 0, or inf (or 0) where unrated."""
    peaks = check_array("rating_ratios(): peaks", peaks, 1)
    ratings = check_array("rating_ratios(): ratings", ratings, 1)
    if not (np.isfinite(peaks) & (peaks >= 0.0)).all():
        raise FreeswingError(
            f"rating_ratios(): peaks must be finite numbers >= 0 (the largest |tau| of each "
            f"actuator), got {shown(peaks.tolist())}"
        )
    if (np.isnan(ratings) | (ratings < 0.0)).any():
        raise FreeswingError(
            f"rating_ratios(): ratings must be numbers >= 0 (inf or 0 where unrated), got "
            f"{shown(ratings.tolist())}"
        )
    if peaks.size == 0:  # no step was monitored
        return {"max_torque_to_rating": None, "torque_to_rating_per_actuator": []}
    if peaks.shape != ratings.shape:
        raise FreeswingError(
            f"rating_ratios(): peaks and ratings must hold one number per actuator each, got "
            f"{peaks.size} peaks and {ratings.size} ratings"
        )
    rated = np.isfinite(ratings) & (ratings > 0)
    ratios = [float(p / r) if ok else None for p, r, ok in zip(peaks, ratings, rated)]
    known = [x for x in ratios if x is not None]
    return {
        "max_torque_to_rating": max(known) if known else None,
        "torque_to_rating_per_actuator": ratios,
    }


def _finite_or_none(x):
    x = float(x)
    return x if np.isfinite(x) else None


def run_summary(
    scenario: Scenario,
    loop: ClosedLoop,
    log: Log,
    tip: np.ndarray,
    *,
    wall_seconds: NonNegative,
    outcome: Literal[OUTCOMES],
    message: str,
    q0_rule: str,
    integrator_steps: Count,
    peak_torques: Array("nu") | None,
) -> dict:
    """The headline numbers of a run; the same keys for every model.

    ``peak_torques`` are the largest |tau| per actuator over every accepted
    integration step (the step monitor's; the log can miss a peak).
    """
    if outcome not in OUTCOMES:
        raise FreeswingError(
            f"run_summary(): outcome must be one of {', '.join(OUTCOMES)}, got {outcome!r}"
        )
    wall_seconds = check_number("run_summary(): wall_seconds", wall_seconds, nonnegative=True)
    integrator_steps = check_count("run_summary(): integrator_steps", integrator_steps)
    tip = check_array("run_summary(): tip", tip, 2, len(log.times))
    _check_log("run_summary", log, loop.plant)
    if peak_torques is not None and np.size(peak_torques) not in (0, loop.plant.num_actuators()):
        raise FreeswingError(
            f"run_summary(): peak_torques must hold one number per actuator "
            f"({loop.plant.num_actuators()}), got {np.size(peak_torques)}"
        )
    model = loop.model
    plant = model.plant
    m = tip.shape[1]
    error = np.linalg.norm(tip - log.desired[:, :m], axis=1)
    names = position_names(plant)
    travel = np.abs(log.q - log.q[0]).max(axis=0) if len(log.q) else np.zeros(len(names))
    torque = np.zeros(0) if peak_torques is None else np.asarray(peak_torques, dtype=float)
    ratings = model.ratings
    passive_index = [names.index(j) for j in model.passive_joints if j in names]
    limits = loop.torque_limits
    nu = plant.num_actuators()
    saturated = (
        (np.abs(log.commanded) > np.broadcast_to(np.asarray(limits, dtype=float), (nu,)))
        .sum(axis=0)
        .tolist()
        if limits is not None
        else [0] * nu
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
        "task": {"kind": model.end_effector.kind, "m": model.end_effector.m},
        "gravity_m_per_s2": np.asarray(plant.gravity_field().gravity_vector()).tolist(),
        "joint_names": names,
        "actuator_names": actuator_names(plant),
        "passive_joints": list(model.passive_joints),
        "max_tracking_error_m": float(error.max()) if len(error) else None,
        "final_tracking_error_m": float(error[-1]) if len(error) else None,
        "max_abs_torque_Nm": float(torque.max()) if torque.size else 0.0,
        "max_abs_torque_per_actuator_Nm": torque.tolist(),
        "torque_ratings_Nm": [_finite_or_none(x) for x in ratings],
        **rating_ratios(torque, ratings),
        "saturation": scenario.saturation,
        "torque_limits_Nm": (
            None if limits is None else [_finite_or_none(x) for x in np.broadcast_to(limits, (nu,))]
        ),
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
        "integrator_steps": int(integrator_steps),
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
        "integrator_steps": int(integrator_steps),
    }
    if isinstance(scenario.model, PlanarArmModel):
        summary["plane"] = scenario.model.plane
        summary["lengths_m"] = list(scenario.model.lengths)
        summary["masses_kg"] = list(scenario.model.masses)
    return summary


check_arguments(globals())
