"""Real arms: which joint may fail (be passive) for a task, and why.

Shin & Lee's conditions on a real arm: with one joint passive, the decoupling matrix
D = J M^-1 B of the task must keep full rank along the path (det(D D^T) well above
the threshold, and well above a small fraction of its start value), and the torques
it asks for must be within the motors' ratings. ``passive_joint_study`` runs one task
with each candidate joint passive in turn (the others motorized), the same start
rule, path and controller, and reports per joint: the outcome, how far along the path
it got, the smallest det(D D^T) and its ratio to the start, the largest |tau| /
rating, the errors and the joint-limit margin. The study runs without saturation
(``saturation: torque_limits``, none given), so the ratio shows what each choice asks
of its motors, and without certification (the sampled kind takes seconds per path).

The shipped scenarios are the answers: ``panda_pose`` (panda_joint1 passive, of the
Panda's 7) and ``ur5_pointing`` (wrist_3_joint, of the UR5's 3 wrist joints).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from freeswing.analysis.regions import RegionCache
from freeswing.diagrams.scenario import Scenario, shipped_scenario
from freeswing.runner import Run, run
from freeswing.systems.arguments import check_arguments, shown
from freeswing.systems.dynamics import FreeswingError

# The candidates of each shipped real-arm task: the Panda's seven joints, the UR5's wrists.
STUDIES = {
    "panda_pose": [f"panda_joint{k}" for k in range(1, 8)],
    "ur5_pointing": ["wrist_1_joint", "wrist_2_joint", "wrist_3_joint"],
}
# The columns of a study's table, in order.
ROW_KEYS = (
    "passive_joint",
    "outcome",
    "reached_s",
    "min_singularity_measure",
    "start_singularity_measure",
    "min_measure_to_start",
    "max_torque_to_rating",
    "max_tracking_error_m",
    "max_orientation_error_rad",
    "passive_joint_max_travel_rad",
    "min_joint_limit_margin_rad",
    "message",
)


# The most candidate joints one study runs (one run each): a humanoid has fewer.
MAX_CANDIDATES = 64


@dataclass(frozen=True)
class PassiveJointStudy:
    """One task with each candidate joint passive.

    Attributes:
        scenario: the task (its own passive joint is the chosen one).
        rows: one dict per candidate (``ROW_KEYS``), in the candidates' order.
        runs: passive joint -> Run (absent where the run could not start).
        scenarios: passive joint -> the scenario run.
    """

    scenario: Scenario
    rows: list
    runs: dict
    scenarios: dict

    @property
    def chosen(self) -> str:
        return self.scenario.model.passive_joints[0]

    def summary(self) -> dict:
        return {
            "scenario": self.scenario.name,
            "chosen_passive_joint": self.chosen,
            "t_final_s": self.scenario.path.t_final,
            "rows": {row["passive_joint"]: row for row in self.rows},
        }

    def table(self) -> dict:
        """The rows as columns (units in the names), for data.csv."""
        return {key: [row[key] for row in self.rows] for key in ROW_KEYS if key != "message"}


def _row(joint: str, result: Run | None, message: str) -> dict:
    row = dict.fromkeys(ROW_KEYS)
    row["passive_joint"], row["message"] = joint, message
    if result is None:
        row["outcome"] = "refused"
        return row
    s, measure = result.summary, result.log.measure
    row["outcome"] = result.outcome
    row["reached_s"] = float(result.log.times[-1])
    row["min_singularity_measure"] = float(measure.min())
    row["start_singularity_measure"] = float(measure[0])
    row["min_measure_to_start"] = float(measure.min() / measure[0]) if measure[0] else None
    for key in (
        "max_torque_to_rating",
        "max_tracking_error_m",
        "max_orientation_error_rad",
        "min_joint_limit_margin_rad",
    ):
        row[key] = s.get(key)
    travel = s["passive_joint_max_travel_rad"]
    row["passive_joint_max_travel_rad"] = travel[0] if travel else None
    return row


def passive_joint_study(
    scenario: Scenario,
    joints: Sequence[str],
    *,
    progress: Callable | None = None,
    cache: RegionCache | None = None,
) -> PassiveJointStudy:
    """Runs ``scenario`` with each of ``joints`` as its one passive joint.

    ``progress(joint)`` is called before each run. A start that cannot be found (the
    inverse kinematics misses) is a row with the outcome ``refused`` and its sentence.
    """
    if not joints:
        raise FreeswingError("passive_joint_study(): joints must name at least one joint, got []")
    if len(joints) > MAX_CANDIDATES or len(set(joints)) != len(joints):
        raise FreeswingError(
            f"passive_joint_study(): joints must name 1 to {MAX_CANDIDATES} joints, each once, "
            f"got {shown(list(joints))}"
        )
    rows, runs, scenarios = [], {}, {}
    for joint in joints:
        if progress is not None:
            progress(joint)
        variant = dataclasses.replace(
            scenario,
            name=f"{scenario.name}_{joint}_passive",
            model=dataclasses.replace(scenario.model, passive_joints=[joint]),
            saturation="torque_limits",
            certify="skip",
        )
        scenarios[joint] = variant
        try:
            result = run(variant, cache=cache)
        except FreeswingError as error:
            rows.append(_row(joint, None, str(error)))
            continue
        runs[joint] = result
        rows.append(_row(joint, result, result.message))
    return PassiveJointStudy(scenario, rows, runs, scenarios)


def shipped_study(
    name: str, *, progress: Callable | None = None, cache: RegionCache | None = None
) -> PassiveJointStudy:
    """The study of a shipped real-arm scenario (``STUDIES``: panda_pose, ur5_pointing)."""
    if name not in STUDIES:
        raise FreeswingError(f"no passive-joint study of {name!r}; there are {', '.join(STUDIES)}")
    return passive_joint_study(
        shipped_scenario(name), STUDIES[name], progress=progress, cache=cache
    )


def summary_row(study: PassiveJointStudy, joint: str) -> dict:
    """The row of ``joint``."""
    for row in study.rows:
        if row["passive_joint"] == joint:
            return row
    raise FreeswingError(f"{joint!r} is not a candidate of the study of {study.scenario.name}")


# The posture comparison: the shipped UR5 paths, wrist_1 free-swinging or all six motors
# healthy, under the law the UR5 scenarios had (null-space damping 5 N m s/rad) and the
# posture term they have now (5 rad/s, critically damped).
POSTURE_CASES = {
    "ur5_line, wrist_1 passive": ("ur5_line", None),
    "ur5_circle, wrist_1 passive": ("ur5_circle", None),
    "ur5_line, all six motors": ("ur5_line", []),
    "ur5_circle, all six motors": ("ur5_circle", []),
}
POSTURE_LAWS = {
    "null-space damping 5 N m s/rad (before)": [
        ("controller.posture_frequency", 0.0),
        ("controller.null_space_damping", 5.0),
    ],
    "posture term 5 rad/s (the default)": [],
}


@dataclass(frozen=True)
class PostureComparison:
    """The UR5's self-motion with and without the posture term.

    Attributes:
        runs: (case, law) -> Run, the keys of POSTURE_CASES and POSTURE_LAWS.
        summary: per case and law: outcome, max error, each joint's largest travel
            from the start, the largest |tau| / rating.
    """

    runs: dict
    summary: dict


def posture_comparison(
    *, progress: Callable | None = None, cache: RegionCache | None = None
) -> PostureComparison:
    """Runs POSTURE_CASES under each of POSTURE_LAWS."""
    from freeswing.diagrams.scenario import with_values

    runs, summary = {}, {}
    for case, (name, passive) in POSTURE_CASES.items():
        base = shipped_scenario(name)
        if passive is not None:
            base = with_values(base, [("model.passive_joints", passive)])
        for law, settings in POSTURE_LAWS.items():
            if progress is not None:
                progress(case, law)
            scenario = dataclasses.replace(
                with_values(base, settings) if settings else base,
                name=f"{name}_{'healthy' if passive == [] else 'wrist_1_passive'}_"
                + ("posture" if not settings else "damping"),
            )
            result = run(scenario, cache=cache)
            runs[case, law] = result
            s = result.summary
            summary.setdefault(case, {})[law] = {
                "scenario": scenario.name,
                "outcome": result.outcome,
                "max_tracking_error_m": s["max_tracking_error_m"],
                "joint_names": s["joint_names"],
                "joint_max_travel_rad": s["joint_max_travel_rad"],
                "largest_travel_rad": max(s["joint_max_travel_rad"]),
                "largest_travel_joint": s["joint_names"][int(np.argmax(s["joint_max_travel_rad"]))],
                "max_torque_to_rating": s["max_torque_to_rating"],
            }
    return PostureComparison(runs, summary)


__all__ = [
    "STUDIES",
    "PassiveJointStudy",
    "PostureComparison",
    "passive_joint_study",
    "posture_comparison",
    "shipped_study",
    "summary_row",
]


check_arguments(globals())
