"""Figures a reader of the paper wants: the arm itself (the paper's Fig. 1), and each
tracking run's joint path on its singularity map."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from freeswing.diagrams.initial import initial_state
from freeswing.diagrams.models import chain_joints, chain_points, make_model_plant
from freeswing.diagrams.paths import make_source
from freeswing.diagrams.scenario import Scenario, shipped_scenario
from freeswing.runner import Run
from freeswing.systems.arguments import (
    Array,
    check_arguments,
    check_fields,
    check_vector,
    shown,
)
from freeswing.systems.dynamics import FreeswingError


@dataclass(frozen=True)
class ArmDrawing:
    """The arm of a scenario at its initial configuration, from the model's kinematics.

    Attributes:
        scenario: the scenario drawn.
        points: (k + 1, 3) world positions: each joint (base first), then the tip.
        joints: the chain's joint names, base first.
        passive: for each joint, whether it is passive.
        q: the configuration (rad).
        gravity: the world's gravity vector (m/s^2).
        path: (N, m) points of the scenario's desired path.
    """

    scenario: Scenario
    points: Array("p", 3)
    joints: list[str]
    passive: list[bool]
    q: Array("k")
    gravity: Array(3)
    path: Array("N", "m")

    def __post_init__(self):
        check_fields(self)
        for name in ("points", "q", "gravity", "path"):
            object.__setattr__(self, name, np.asarray(getattr(self, name), dtype=float))
        k = len(self.joints)
        if not len(self.points) == k + 1 == len(self.passive) + 1 or len(self.q) < k:
            raise FreeswingError(
                f"ArmDrawing(): points must be (k + 1, 3), a point per joint and the tip, passive "
                f"a flag per joint and q at least a position per joint, for the k = {k} joints; "
                f"got {len(self.points)} points, {len(self.passive)} flags and {len(self.q)} "
                "positions"
            )

    def table(self) -> dict:
        """The drawn points as columns (the folder's data.csv): one row per chain point."""
        return {
            "point_index": np.arange(len(self.points), dtype=float),
            "x_m": self.points[:, 0],
            "y_m": self.points[:, 1],
            "z_m": self.points[:, 2],
        }


# The configuration Fig. 1 is drawn at (deg): a pose where every angle shows.
FIGURE1_Q_DEG = (10.0, 60.0, -100.0)


def arm_drawing(scenario: Scenario, q: ArrayLike | None = None) -> ArmDrawing:
    """The arm of ``scenario`` at ``q`` (rad, one per joint position; default: the
    configuration its run starts from)."""
    handles = make_model_plant(scenario.model)
    plant = handles.plant
    source = make_source(scenario.path)
    if q is None:
        q0, _, _ = initial_state(scenario, handles, source.start_point())
    else:
        q0 = check_vector("arm_drawing(): q", q, plant.num_positions())
    joints = [j.name() for j in chain_joints(plant, handles.end_effector)]
    return ArmDrawing(
        scenario=scenario,
        points=chain_points(plant, handles.end_effector, q0)[0][1:],
        joints=joints,
        passive=[name in handles.passive_joints for name in joints],
        q=np.asarray(q0),
        gravity=np.asarray(plant.gravity_field().gravity_vector()),
        path=source.sample(np.linspace(0.0, source.t_final, 201))[0],
    )


def paper_arm_drawings() -> dict:
    """Figs. 9 and 7's arm (Table I, joint 3 passive) at FIGURE1_Q_DEG, in both planes."""
    q = np.radians(FIGURE1_Q_DEG)
    return {
        "vertical plane (Figs. 9, 10)": arm_drawing(shipped_scenario("figure9"), q),
        "horizontal plane (Figs. 7, 8)": arm_drawing(shipped_scenario("figure7"), q),
    }


def joint_path_table(run: Run, joints: Sequence[str] = ("joint2", "joint3")) -> dict:
    """A run's logged joint path over the map's two joints (deg, each turn as 0..360)."""
    names = run.summary["joint_names"]
    if not joints or len(set(joints)) != len(joints):
        raise FreeswingError(
            f"joint_path_table(): joints must name one or more of the run's joints, each once, "
            f"got {shown(list(joints))}"
        )
    unknown = [name for name in joints if name not in names]
    if unknown:
        raise FreeswingError(
            f"joint_path_table(): joints must be joints of the run's arm ({', '.join(names)}), "
            f"got {', '.join(map(repr, unknown))}"
        )
    columns = {"t_s": run.log.times}
    for name in joints:
        q = run.log.q[:, names.index(name)]
        columns[f"q_{name}_deg"] = np.degrees(q)
        columns[f"q_{name}_mod_360_deg"] = np.mod(np.degrees(q), 360.0)
    columns["det_DDt"] = run.log.measure
    return columns


check_arguments(globals())
