"""The real arms' folders of ``freeswing reproduce``: the shipped UR5 and Panda runs, and
the passive-joint studies that chose their passive joints.

Each job is ``job(args, cache, shared) -> (row, files)`` as ``reproduce.figure_jobs``
lists them; they need the ``robots`` extra (``check_robots`` says so before any work).
"""

from __future__ import annotations

import argparse
import importlib.metadata

import numpy as np

from freeswing.analysis.regions import RegionCache
from freeswing.diagrams.scenario import shipped_scenario
from freeswing.experiments.real_arms import STUDIES, shipped_study
from freeswing.plots.real_arms import draw_passive_joint_studies
from freeswing.runner import run as run_scenario
from freeswing.scenarios.files import figure_files, run_files
from freeswing.systems.arguments import check_arguments
from freeswing.systems.dynamics import FreeswingError

COMMAND = "reproduce"
# The shipped real-arm runs, folder -> (scenario, caption).
REAL_ARM_RUNS = {
    "panda_pose": (
        "panda_pose",
        "The Panda, panda_joint1 free-swinging: the hand's pose (m = r = 6) on a 0.25 m line "
        "while it turns 25 deg",
    ),
    "ur5_pointing": (
        "ur5_pointing",
        "The UR5, wrist_3 free-swinging: tool0 on a 0.36 m line, its z axis pointing down "
        "(m = r = 5)",
    ),
    "ur5_line": (
        "ur5_line",
        "The UR5, wrist_1 free-swinging: tool0 on a 0.15 m line (m = 3 < r = 5), the posture "
        "held in the null space",
    ),
    "ur5_circle": (
        "ur5_circle",
        "The UR5, wrist_1 free-swinging: tool0 on a circle of 0.1 m (m = 3 < r = 5), the "
        "posture held in the null space",
    ),
}
STUDY_FOLDER = "passive_joints"


def check_robots() -> None:
    """One sentence, before any work, when the robots extra is missing."""
    for name in ("example-robot-data",):
        try:
            importlib.metadata.distribution(name)
        except importlib.metadata.PackageNotFoundError:
            raise FreeswingError(
                f"reproduce runs the UR5 and the Panda, which need {name} (pip install -e "
                "'.[robots]')"
            ) from None


def real_arm_figure(
    args: argparse.Namespace, folder: str, cache: RegionCache | None, shared: dict
) -> tuple[dict, dict]:
    """A shipped real-arm scenario's run and figure."""
    if folder not in REAL_ARM_RUNS:
        raise FreeswingError(
            f"real_arm_figure(): folder must be one of {', '.join(REAL_ARM_RUNS)}, got {folder!r}"
        )
    name, caption = REAL_ARM_RUNS[folder]
    run = run_scenario(shipped_scenario(name), cache=cache)
    if run.outcome != "completed":
        raise FreeswingError(f"{name} did not complete: {run.message}")
    s = run.summary
    row = {
        "figure": folder,
        "scenario": name,
        "max_tracking_error_m": s["max_tracking_error_m"],
        "max_orientation_error_rad": s.get("max_orientation_error_rad"),
        "max_torque_to_rating": s["max_torque_to_rating"],
        "joint_max_travel_rad": max(s["joint_max_travel_rad"]),
        "realtime_ratio": s["realtime_ratio"],
        "wall_seconds": s["wall_seconds"],
    }
    return row, run_files(run, caption, COMMAND)


def _numeric(value) -> float:
    return float("nan") if value is None else float(value)


def passive_joint_figure(
    args: argparse.Namespace, cache: RegionCache | None, shared: dict
) -> tuple[dict, dict]:
    """The passive-joint studies of panda_pose and ur5_pointing, one figure."""
    studies = {name: shipped_study(name, cache=cache) for name in STUDIES}
    figure = draw_passive_joint_studies(
        studies,
        "Which joint may be the passive one: each candidate free-swinging on the shipped task "
        "(the others motorized, no saturation).\npanda_pose: the Panda's hand pose (m = r = 6); "
        "ur5_pointing: the UR5's tool position and axis (m = r = 5)",
    )
    summary = {"studies": {name: study.summary() for name, study in studies.items()}}
    tables = {}
    for name, study in studies.items():
        for row in study.rows:
            columns = {
                key: np.array([_numeric(row[key])])
                for key in study.table()
                if key not in ("passive_joint", "outcome")
            }
            tables[f"{name}_{row['passive_joint']}_passive"] = columns
    scenarios = {name: study.scenario for name, study in studies.items()}
    row = {
        "figure": STUDY_FOLDER,
        "scenario": "each joint passive: panda_pose, ur5_pointing",
        "chosen": {name: study.chosen for name, study in studies.items()},
    }
    return row, figure_files(figure, summary, tables, COMMAND, scenarios)


def real_arm_jobs():
    """(folder, description, job, arguments) of the real arms, for ``reproduce.figure_jobs``."""
    jobs = [
        (folder, f"{name}, shipped", real_arm_figure, (folder,))
        for folder, (name, _) in REAL_ARM_RUNS.items()
    ]
    jobs.append((STUDY_FOLDER, "which joint may be passive", passive_joint_figure, ()))
    jobs.append((POSTURE_FOLDER, "the UR5's posture held", posture_figure, ()))
    return jobs


POSTURE_FOLDER = "posture"


def posture_figure(
    args: argparse.Namespace, cache: RegionCache | None, shared: dict
) -> tuple[dict, dict]:
    """The UR5's self-motion under the old null-space damping and the posture term."""
    from freeswing.experiments.real_arms import posture_comparison
    from freeswing.plots.real_arms import draw_posture_figure
    from freeswing.runner import data_columns

    comparison = posture_comparison(cache=cache)
    figure = draw_posture_figure(
        comparison,
        "The UR5's self-motion (r > m = 3): each joint's largest travel from the start under "
        "the null-space damping the scenarios had and the posture term they have now\n"
        "(dotted: 1 rad; the tip's path needs at most the posture term's travel)",
    )
    tables = {run.scenario.name: data_columns(run) for run in comparison.runs.values()}
    scenarios = {run.scenario.name: run.scenario for run in comparison.runs.values()}
    row = {"figure": POSTURE_FOLDER, "scenario": "UR5 line, circle: damping against posture"}
    return row, figure_files(figure, {"cases": comparison.summary}, tables, COMMAND, scenarios)


check_arguments(globals())
