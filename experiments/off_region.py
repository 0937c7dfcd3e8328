"""Off the safe region: circles in the semi-singular band, the exact law and the damped one."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from freeswing.diagrams.scenario import (
    CirclePath,
    GuardSettings,
    InitialState,
    PlanarArmModel,
    Scenario,
)
from freeswing.runner import Run, run
from freeswing.systems.arguments import NonNegative, check_arguments, check_number, shown
from freeswing.systems.controller import ControllerConfig
from freeswing.systems.dynamics import FreeswingError

RADII_M = (1.2, 1.5)
# The damped law alone does not get through these circles in bounded time (at
# damping 0.05-1 it flails with 1e5-1e9 N m until the wall-clock budget ends it,
# measured); with its torques limited it completes, bounded, but loses the path.
DAMPING = 0.1
TORQUE_LIMIT_NM = 50.0


# The most circles one study runs (two runs each).
MAX_RADII = 16


def saturated_share(result: Run, limit: NonNegative) -> float:
    """The share of logged samples at which some actuator's command exceeded ``limit``."""
    limit = check_number("saturated_share(): limit", limit, nonnegative=True)
    commanded = np.abs(result.log.commanded)
    return float(np.mean((commanded > limit).any(axis=1))) if len(commanded) else 0.0


@dataclass(frozen=True)
class OffRegionStudy:
    """Per radius: (label, the exact law's Run, the damped law's Run), and the numbers."""

    rows: list
    summary: dict
    arrays: dict


def off_region(radii: Sequence[float] = RADII_M) -> OffRegionStudy:
    """The Table I arm (Case 1) on horizontal circles of ``radii`` (m) about the base: 1 to
    MAX_RADII of them, each within the arm's reach and named once (to 6 digits)."""
    if not radii:
        raise FreeswingError("off_region(): radii must hold at least one radius, got []")
    if len(radii) > MAX_RADII:
        raise FreeswingError(
            f"off_region(): radii must hold at most {MAX_RADII} radii (two runs each), got "
            f"{len(radii)}"
        )
    reach = sum(PlanarArmModel().lengths)
    for radius in radii:
        check_number("off_region(): each radius", radius, positive=True)
        if radius > reach:
            raise FreeswingError(
                f"off_region(): each radius must be at most {reach:g} m (the arm's reach), got "
                f"{radius!r}"
            )
    labels = [f"{radius:g}" for radius in radii]
    if len(set(labels)) != len(labels):
        raise FreeswingError(f"off_region(): radii must differ (to 6 digits), got {shown(radii)}")
    rows, arrays = [], {}
    summary = {"damping": DAMPING, "torque_limit_Nm": TORQUE_LIMIT_NM, "radii": {}}
    for radius in radii:
        base = Scenario(
            name=f"circle_r{radius:g}",
            model=PlanarArmModel(),
            path=CirclePath(center=[0.0, 0.0], radius=radius),
            initial=InitialState(),
            certify="record",
            # The paper's criterion alone: the torque bound would fire at the same instant.
            guard=GuardSettings(max_abs_torque_Nm=0.0, max_abs_joint_rate_rad_per_s=0.0),
        )
        stopped = run(base)
        damped = run(
            dataclasses.replace(
                base,
                name=f"{base.name}_damped",
                controller=ControllerConfig(damping=DAMPING, torque_limits=[TORQUE_LIMIT_NM]),
            )
        )
        rows.append((f"R = {radius:g} m", stopped, damped))
        summary["radii"][f"{radius:g}"] = {
            "exact_outcome": stopped.outcome,
            "exact_stop": stopped.stop,
            "exact_max_abs_torque_Nm": stopped.summary["max_abs_torque_Nm"],
            "damped_outcome": damped.outcome,
            "damped_max_abs_torque_Nm": damped.summary["max_abs_torque_Nm"],
            "damped_max_tracking_error_m": damped.summary["max_tracking_error_m"],
            "damped_log_samples": damped.summary["damped_log_samples"],
            "exact_max_abs_logged_torque_Nm": float(np.abs(stopped.log.actuation).max()),
            "damped_saturated_share": saturated_share(damped, TORQUE_LIMIT_NM),
        }
        for name, result in (("exact", stopped), ("damped", damped)):
            arrays[f"r{radius:g}_{name}_t"] = result.log.times
            arrays[f"r{radius:g}_{name}_q"] = result.log.q
            arrays[f"r{radius:g}_{name}_measure"] = result.log.measure
    return OffRegionStudy(rows, summary, arrays)


check_arguments(globals())
