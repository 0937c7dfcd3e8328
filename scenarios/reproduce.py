"""Reproduce every figure of the paper: regions (Figures 2-6) and tracking (7-10).

Then the figures beyond it (a joint failing mid-task, the hold after the path,
Theorem 1 from an initial error, circles off the safe region), the real arms (the
Panda's pose and the UR5's pointing with a free-swinging joint, the studies that chose
those joints, the UR5's posture held: the robots extra) and a small grid
of each of the three studies (README, "Sweeps": start pose, survival in the
semi-singular region, model error), each a `freeswing sweep` folder, on a
LocalCluster.

The tracking figures run the scenario files shipped with freeswing
(package/data/figure7.yaml ... figure10.yaml in the repository; `freeswing run`
runs each one alone). Writes one folder per figure into --out (figure PNG and
SVG, data, summary.json; each folder replaced whole), a summary.json of the
headline numbers of all of them, and prints them as a table. By default --out
is out/reproduce, so the checkout stays clean; --update-figures refreshes the
committed figures/ folder instead, leaving out the wall-clock timings so that
nothing machine-dependent is committed.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import sys
import time
import typing
from pathlib import Path
from typing import Literal

import numpy as np

from freeswing.analysis.regions import RegionCache
from freeswing.diagrams.arm import TABLES
from freeswing.diagrams.scenario import PlanarArmModel, Scenario, shipped_scenario
from freeswing.experiments.error_dynamics import INITIAL_OFFSET_M, error_dynamics
from freeswing.experiments.failure import (
    MASS_ERRORS,
    RATES,
    compare,
    motor_choice,
    planar_failure_scenario,
)
from freeswing.experiments.hold import HOLD_SECONDS, HoldStudy, hold_after_paths
from freeswing.experiments.off_region import DAMPING, TORQUE_LIMIT_NM, off_region
from freeswing.experiments.paper import REGION_FIGURES, TRACKING_FIGURES
from freeswing.experiments.pictures import FIGURE1_Q_DEG, joint_path_table, paper_arm_drawings
from freeswing.experiments.reach import BEYOND, INSIDE, reach_study
from freeswing.experiments.regions import paper_region_study
from freeswing.experiments.studies import STUDIES, format_studies, run_study
from freeswing.plots.hold import draw_hold_figure, draw_rest_figure
from freeswing.plots.pictures import draw_arm_figure, draw_joint_paths_figure
from freeswing.plots.reach import draw_reach_figure
from freeswing.plots.tracking import draw_error_dynamics_figure, draw_off_region_figure
from freeswing.records import json_bytes
from freeswing.runner import Run, data_columns
from freeswing.runner import run as run_scenario
from freeswing.scenarios.common import (
    adds_options,
    check_parsed,
    interrupt_behind,
    progress_bar,
)
from freeswing.scenarios.files import (
    comparison_files,
    figure_files,
    region_files,
    run_files,
    sweep_files,
)
from freeswing.scenarios.output import MARKER_KEY, OutputFolder, out_path, remove_own_staging
from freeswing.scenarios.reproduce_real_arms import check_robots, real_arm_jobs
from freeswing.signals import EXIT_INTERRUPTED, EXIT_TERMINATED, Terminated
from freeswing.signals import held as signals_held
from freeswing.systems.arguments import check_arguments, is_number, shown
from freeswing.systems.dynamics import FreeswingError

COMMAND = "reproduce"
HELP = "reproduce Figures 2-10 of the paper and small grids of the studies into one folder"
DEFAULT_OUT = "out/reproduce"
COMMITTED_FIGURES = "figures"
# Keys that differ from machine to machine: left out of the committed figures.
TIMING_KEYS = ("wall_seconds", "realtime_ratio", "map_seconds", "timings")


@adds_options
def add_arguments(parser: argparse.ArgumentParser):
    parser.add_argument(
        "--animate",
        action="store_true",
        help="also write animation.html (offline Meshcat replay) for Figures 7-10",
    )
    parser.add_argument(
        "--update-figures",
        action="store_true",
        help=f"write into the committed {COMMITTED_FIGURES}/ folder (instead of --out), "
        "without timings",
    )
    parser.add_argument(
        "--out",
        default=DEFAULT_OUT,
        metavar="DIR",
        help=f"folder the figures are written to. Default: {DEFAULT_OUT}",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress messages on stderr")


def _tracking_run(args, number: int, cache, shared: dict):
    """The run of Figure ``number`` (7-10), computed once per reproduce."""
    if number in shared and not isinstance(shared[number], Run):
        raise FreeswingError(
            f"shared must hold what reproduce's jobs computed (Figure {number}'s Run), got "
            f"{shown(shared[number])}"
        )
    if number not in shared:
        meshcat = None
        if args.animate:
            from freeswing.diagrams.visualization import make_recording_meshcat

            meshcat = make_recording_meshcat()
        run = run_scenario(shipped_scenario(f"figure{number}"), meshcat=meshcat, cache=cache)
        if run.outcome != "completed":
            raise FreeswingError(f"Figure {number} did not complete: {run.message}")
        shared[number] = run
    return shared[number]


def tracking_figure(
    args: argparse.Namespace,
    number: int,
    caption: str,
    cache: RegionCache | None,
    shared: dict,
) -> tuple[dict, dict]:
    """Figure 7-10: one shipped tracking scenario, certified first."""
    check_parsed(args, "tracking_figure", sys.modules[__name__], ("animate",))
    numbers = sorted(n for n, _ in TRACKING_FIGURES.values())
    if number not in numbers:
        raise FreeswingError(
            f"tracking_figure(): number must be one of {', '.join(map(str, numbers))}, got "
            f"{number!r}"
        )
    run = _tracking_run(args, number, cache, shared)
    files = run_files(run, f"Fig. {number}. {caption}", COMMAND)
    s = run.summary
    row = {
        "figure": number,
        "scenario": run.scenario.name,
        "max_tracking_error_m": s["max_tracking_error_m"],
        "max_abs_torque_Nm": s["max_abs_torque_Nm"],
        "min_singularity_measure": s["min_singularity_measure"],
        "q1_max_travel_turns": s["q1_max_travel_turns"],
        "realtime_ratio": s["realtime_ratio"],
        "wall_seconds": s["wall_seconds"],
    }
    return row, files


def region_figure(
    args: argparse.Namespace,
    number: int,
    table: str,
    passive: int,
    cache: RegionCache | None,
    shared: dict,
) -> tuple[dict, dict]:
    """Figures 2-6: the regions of one arm and passive joint."""
    if (number, table, passive) not in REGION_FIGURES:
        known = ", ".join(f"({n}, {t!r}, {j})" for n, t, j in REGION_FIGURES)
        raise FreeswingError(
            f"region_figure(): (number, table, passive) must be one of the paper's {known}, got "
            f"({number!r}, {table!r}, {passive!r})"
        )
    study = paper_region_study(number, cache=cache)
    row = {
        "figure": number,
        "scenario": f"regions, Table {table}, joint {passive} passive",
        "nonsingular_radius_intervals": study.summary["nonsingular_radius_intervals"],
        "wall_seconds": study.summary["wall_seconds"],
    }
    arm = Scenario(
        name=f"figure{number}_arm",
        model=PlanarArmModel(
            lengths=list(TABLES[table][0]), masses=list(TABLES[table][1]), passive_joints=[passive]
        ),
        certify="skip",
    )
    return row, region_files(study, COMMAND, scenario=arm)


def _hold_study(shared: dict, mode: str):
    """The hold (or rest) after Figs. 7-10's paths, computed once per reproduce."""
    key = f"hold_{mode}"
    if key in shared and not isinstance(shared[key], HoldStudy):
        raise FreeswingError(
            f"shared must hold what reproduce's jobs computed (the {mode} study), got "
            f"{shown(shared[key])}"
        )
    if key not in shared:
        shared[key] = hold_after_paths(mode=mode)
    return shared[key]


def hold_figure(
    args: argparse.Namespace, cache: RegionCache | None, shared: dict
) -> tuple[dict, dict]:
    """Beyond the paper: the tip held at the end point for 20 s after each path."""
    study = _hold_study(shared, "hold")
    figure = draw_hold_figure(
        study.runs,
        f"After the path: the tip held at its end for {HOLD_SECONDS:g} s; the passive link "
        "swings on as a pendulum about the tip, "
        r"$\ddot\theta_3 = 3 g \cos\theta_3 / L_3$",
    )
    peak = max(r["peak_abs_torque_Nm"] for r in study.summary["runs"].values())
    row = {"figure": "hold", "scenario": "Figs. 7-10 + 20 s hold", "peak_hold_torque_Nm": peak}
    files = figure_files(figure, study.summary, study.tables, COMMAND, study.scenarios)
    return row, files


def rest_figure(
    args: argparse.Namespace, cache: RegionCache | None, shared: dict
) -> tuple[dict, dict]:
    """Beyond the paper: hold against rest (``hold: rest``) after each path."""
    held, rested = _hold_study(shared, "hold"), _hold_study(shared, "rest")
    bound = next(iter(rested.scenarios.values())).hold.max_tip_excursion_m
    figure = draw_rest_figure(
        held.runs,
        rested.runs,
        f"After the path, hold: rest. The tip moves within {1e3 * bound:g} mm of the path's end "
        "until the passive link rests, then holds (grey: the plain hold).\nWith gravity in the "
        "plane the crane's anti-sway law moves it; without, a shake at 45 degrees to the link",
    )
    times = [r["time_to_rest_s"] for r in rested.summary["runs"].values()]
    row = {
        "figure": "rest",
        "scenario": "Figs. 7-10 + 20 s rest",
        "time_to_rest_s": times,
    }
    files = figure_files(figure, rested.summary, rested.tables, COMMAND, rested.scenarios)
    return row, files


def error_dynamics_figure(
    args: argparse.Namespace, cache: RegionCache | None, shared: dict
) -> tuple[dict, dict]:
    """Beyond the paper: Theorem 1 from an initial tip error, against its exact solution."""
    study = error_dynamics()
    kp = study.summary["kp"]
    figure = draw_error_dynamics_figure(
        study.run,
        (study.run.log.times, study.exact),
        f"Theorem 1 from an initial error e0 = {INITIAL_OFFSET_M} m (Fig. 9's arm and line, "
        f"Kp = {kp:g}, Kv = 2 sqrt(Kp))",
    )
    row = {
        "figure": "error_dynamics",
        "scenario": "Fig. 9 + initial error",
        "max_deviation_from_exact_m": study.summary["max_deviation_from_exact_m"],
    }
    columns = data_columns(study.run)
    for k, axis in enumerate(study.run.summary["controlled_axes"]):
        columns[f"error_{axis}_m"] = study.arrays["e"][:, k]
        columns[f"exact_error_{axis}_m"] = study.exact[:, k]
    files = figure_files(
        figure,
        study.summary,
        {study.run.scenario.name: columns},
        COMMAND,
        {study.run.scenario.name: study.run.scenario},
    )
    return row, files


def off_region_figure(
    args: argparse.Namespace, cache: RegionCache | None, shared: dict
) -> tuple[dict, dict]:
    """Beyond the paper: circles off the safe region, exact law and damped law."""
    study = off_region()
    figure = draw_off_region_figure(
        study.rows,
        "Off the safe region: Table I, Case 1, horizontal circles in the semi-singular band.\n"
        f"The exact law stops at the singularity; the damped law (lambda_max "
        f"{DAMPING:g}, |tau| <= {TORQUE_LIMIT_NM:g} N m) goes on, "
        "bounded, but loses the path",
    )
    row = {"figure": "off_region", "scenario": "Table I circles R = 1.2, 1.5 m"}
    runs = [run for _, *pair in study.rows for run in pair]
    tables = {run.scenario.name: data_columns(run) for run in runs}
    scenarios = {run.scenario.name: run.scenario for run in runs}
    return row, figure_files(figure, study.summary, tables, COMMAND, scenarios)


def arm_figure(
    args: argparse.Namespace, cache: RegionCache | None, shared: dict
) -> tuple[dict, dict]:
    """The paper's Fig. 1: the arm, from the model's kinematics, in both planes."""
    drawings = paper_arm_drawings()
    figure = draw_arm_figure(
        drawings,
        "Fig. 1. The arm of Table I with joint 3 passive (free-swinging), joints numbered "
        "from the base",
    )
    summary = {
        "q_deg": list(FIGURE1_Q_DEG),
        "joints": next(iter(drawings.values())).joints,
        "passive": next(iter(drawings.values())).passive,
    }
    tables = {label.split(" (")[0]: d.table() for label, d in drawings.items()}
    scenarios = {d.scenario.name: d.scenario for d in drawings.values()}
    row = {"figure": "arm", "scenario": "Table I, joint 3 passive"}
    return row, figure_files(figure, summary, tables, COMMAND, scenarios)


def joint_paths_figure(
    args: argparse.Namespace, cache: RegionCache | None, shared: dict
) -> tuple[dict, dict]:
    """Each tracking run's (q2, q3) path on the singularity map of its arm (Figure 2's)."""
    check_parsed(args, "joint_paths_figure", sys.modules[__name__], ("animate",))
    region_map = paper_region_study(2, cache=cache).region_map
    runs = {}
    for (path, plane), (number, _) in TRACKING_FIGURES.items():
        runs[f"Fig. {number} ({path}, {plane})"] = _tracking_run(args, number, cache, shared)
    runs = dict(sorted(runs.items(), key=lambda item: int(item[0].split()[1])))
    figure = draw_joint_paths_figure(
        region_map,
        runs,
        "The joint paths of Figs. 7-10 on the singularity map of their arm "
        "(Table I, Case 1: singular where q2 = 0 or 180 deg)",
    )
    summary = {
        "runs": {
            run.scenario.name: {
                "min_singularity_measure": run.summary["min_singularity_measure"],
                "q2_range_deg": [
                    float(np.degrees(run.log.q[:, 1].min())),
                    float(np.degrees(run.log.q[:, 1].max())),
                ],
            }
            for run in runs.values()
        }
    }
    tables = {run.scenario.name: joint_path_table(run) for run in runs.values()}
    scenarios = {run.scenario.name: run.scenario for run in runs.values()}
    row = {"figure": "joint_paths", "scenario": "Figs. 7-10 on the Case 1 map"}
    return row, figure_files(figure, summary, tables, COMMAND, scenarios)


def reach_figure(
    args: argparse.Namespace, cache: RegionCache | None, shared: dict
) -> tuple[dict, dict]:
    """Theorem 1's reach: the largest initial error whose approach stays nonsingular."""
    study = reach_study(cache=cache)
    figure = draw_reach_figure(
        study,
        "Theorem 1's reach: the starts from which the approach stays in the nonsingular disc "
        f"(r <= {study.radius:.3f} m)\nsimulated just inside ({INSIDE:g}x) and beyond "
        f"({BEYOND:g}x) the predicted reach in {study.summary['directions']} directions",
    )
    row = {
        "figure": "reach",
        "scenario": "Figs. 7-10 from initial errors",
        "smallest_reach_m": [f["smallest_reach_m"] for f in study.summary["figures"].values()],
    }
    scenarios = {f"figure{n}": s for n, s in study.scenarios.items()}
    return row, figure_files(figure, study.summary, {"starts": study.table()}, COMMAND, scenarios)


def failure_figure(
    args: argparse.Namespace,
    path: Literal["line", "circle"],
    cache: RegionCache | None,
    shared: dict,
) -> tuple[dict, dict]:
    """Beyond the paper, first: joint 3 fails at 2 s, four ways (``freeswing failure``)."""
    comparison = compare(planar_failure_scenario(path, "vertical", 3, 2.0, "observer"))
    title = f"Joint 3 fails mid-task: the {path} in the vertical plane, Table I arm"
    switch = comparison.summary["variants"]["switch"]
    row = {
        "figure": f"failure_{path}",
        "scenario": f"joint 3 fails at 2 s, {path}",
        "detection_delay_s": comparison.summary["detection_delay_s"],
        "switch_max_error_from_0_5_s_after_m": switch["max_error_from_0_5_s_after_switch_m"],
        "no_switch_outcome": comparison.summary["variants"]["no_switch"]["outcome"],
    }
    return row, comparison_files(comparison, title, COMMAND)


# The failure on a real arm (README, "A motor fails on a real arm"): shipped scenario ->
# the figure's title.
REAL_ARM_FAILURES = {
    "panda_failure": "A Franka Panda's base motor fails at the end of a fast turn (6-D pose)",
    "ur5_failure": "A UR5's last wrist motor fails under a 2 kg tool (pointing)",
}


def real_failure_figure(
    args: argparse.Namespace, name: str, cache: RegionCache | None, shared: dict
) -> tuple[dict, dict]:
    """A motor fails on a real arm: the four variants, the rates, the model error and
    which motor may fail (``experiments.failure.motor_choice``)."""
    if name not in REAL_ARM_FAILURES:
        raise FreeswingError(
            f"real_failure_figure(): name must be one of {', '.join(REAL_ARM_FAILURES)}, got "
            f"{name!r}"
        )
    import importlib.metadata

    try:
        importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        raise FreeswingError(
            f"the {name} figure needs the robots extra (pip install -e '.[robots]')"
        ) from None
    scenario = shipped_scenario(name)
    comparison = compare(scenario, rates=RATES, mass_errors=MASS_ERRORS)
    comparison.summary["motor_choice"] = motor_choice(scenario)
    s = comparison.summary
    row = {
        "figure": name,
        "scenario": f"{scenario.failure.actuator} fails at {scenario.failure.time:g} s",
        "detection_delay_s": s["detection_delay_s"],
        "detected_actuator": s["detected_actuator"],
        "false_alarm": s["false_alarm"],
        "no_switch_outcome": s["variants"]["no_switch"]["outcome"],
        "switch_final_error_continuous_m": s["rates"]["continuous"]["final_tracking_error_m"],
    }
    return row, comparison_files(comparison, f"{REAL_ARM_FAILURES[name]}: {name}", COMMAND)


def figure_jobs():
    """(folder, description, job, arguments), in the paper's order, then the new ones."""
    jobs = [
        (
            f"figure{number}",
            f"Table {table}, joint {passive} passive",
            region_figure,
            (number, table, passive),
        )
        for number, table, passive in REGION_FIGURES
    ]
    for (path, plane), (number, caption) in TRACKING_FIGURES.items():
        jobs.append(
            (f"figure{number}", f"{path}, {plane} plane", tracking_figure, (number, caption))
        )
    jobs.sort(key=lambda job: int(job[0][len("figure") :]))
    jobs += [
        ("failure_line", "joint 3 fails on the line", failure_figure, ("line",)),
        ("failure_circle", "joint 3 fails on the circle", failure_figure, ("circle",)),
        ("hold", "after the path: 20 s hold", hold_figure, ()),
        ("rest", "after the path: hold: rest", rest_figure, ()),
        ("error_dynamics", "Theorem 1 from an initial error", error_dynamics_figure, ()),
        ("off_region", "circles off the safe region", off_region_figure, ()),
        ("arm", "the arm (the paper's Fig. 1)", arm_figure, ()),
        ("joint_paths", "the joint paths on the map", joint_paths_figure, ()),
        ("reach", "Theorem 1's reach", reach_figure, ()),
    ]
    jobs += real_arm_jobs()  # the UR5 and the Panda (the robots extra)
    jobs += [
        (name, f"{name}: a motor fails on a real arm", real_failure_figure, (name,))
        for name in REAL_ARM_FAILURES
    ]
    return jobs


# The numbers of a tracking figure's row in the table.
_TRACKING_KEYS = ("max_tracking_error_m", "max_abs_torque_Nm", "q1_max_travel_turns")


def _check_table_row(row: dict) -> None:
    """A figure's row (an int figure) is a tracking row (its numbers) or a region row (its
    radius intervals): one FreeswingError sentence when it is neither."""
    if not isinstance(row["figure"], int):
        return
    if "max_tracking_error_m" in row:
        good = all(is_number(row.get(key)) for key in _TRACKING_KEYS) and (
            row.get("realtime_ratio") is None or is_number(row["realtime_ratio"])
        )
        what = f"numbers {', '.join(_TRACKING_KEYS)} (and realtime_ratio or None)"
    else:
        intervals = row.get("nonsingular_radius_intervals")
        good = isinstance(intervals, list | tuple) and all(
            isinstance(pair, list | tuple) and len(pair) == 2 and all(map(is_number, pair))
            for pair in intervals
        )
        what = "nonsingular_radius_intervals, a list of [low, high]"
    if not good or not isinstance(row["scenario"], str):
        raise FreeswingError(
            f"format_table(): the row of figure {row['figure']} must hold a scenario name and "
            f"its {what}, got {shown(row)}"
        )


def format_table(rows: list[dict]) -> str:
    """The figures' headline numbers as a text table (the rows of the jobs)."""
    for row in rows:
        if "figure" not in row or "scenario" not in row:
            raise FreeswingError(
                f"format_table(): rows must be the jobs' rows (with figure and scenario), got "
                f"{row!r}"
            )
    for row in rows:
        _check_table_row(row)
    lines = [
        f"{'fig':>3}  {'scenario':<38} {'max err (m)':>11} {'max|tau| (Nm)':>13} "
        f"{'q1 turns':>8} {'x realtime':>10}  nonsingular radii (m)"
    ]
    for row in rows:
        if not isinstance(row["figure"], int):
            continue
        if "max_tracking_error_m" in row:
            realtime = row.get("realtime_ratio")
            lines.append(
                f"{row['figure']:>3}  {row['scenario']:<38} "
                f"{row['max_tracking_error_m']:>11.2e} {row['max_abs_torque_Nm']:>13.1f} "
                f"{row['q1_max_travel_turns']:>8.2f} "
                + (f"{realtime:>10.1f}" if realtime else f"{'':>10}")
            )
        else:
            intervals = (
                ", ".join(f"[{a:.3f}, {b:.3f}]" for a, b in row["nonsingular_radius_intervals"])
                or "none"
            )
            lines.append(f"{row['figure']:>3}  {row['scenario']:<38} {'':>46}  {intervals}")
    return "\n".join(lines)


def _without_timings(files: dict) -> dict:
    summary = json.loads(files["summary.json"])
    for key in TIMING_KEYS:
        summary.pop(key, None)
    return {**files, "summary.json": json_bytes(summary)}


@typing.runtime_checkable
class _Bar(typing.Protocol):
    """What ``run_studies`` uses of a tqdm progress bar, as an annotation (tqdm is
    imported when a bar is made)."""

    def set_postfix_str(self, *args, **kwargs): ...

    def update(self, *args, **kwargs): ...


_Bar.__name__ = _Bar.__qualname__ = "tqdm progress bar"


def run_studies(
    args: argparse.Namespace, folders: dict[str, OutputFolder], bar: _Bar
) -> list[dict]:
    """The studies' small grids, each a sweep folder, on one LocalCluster."""
    check_parsed(args, "run_studies", sys.modules[__name__], ("update_figures",))
    missing = [name for name, *_ in STUDIES if name not in folders]
    if missing:
        raise FreeswingError(
            f"run_studies(): folders must hold an OutputFolder for each study; it lacks "
            f"{', '.join(missing)}"
        )
    from freeswing.sweeps.runner import close_client, default_workers, local_client

    client = local_client(default_workers())
    rows = []
    timings = not args.update_figures
    try:
        for name, vary, metric in STUDIES:
            started = time.perf_counter()
            study = run_study(name, vary, metric, client=client, timings=timings)
            files = sweep_files(
                study.result,
                study.description,
                study.base_yaml,
                metric=study.metrics,
                keys=study.keys,
                zip=False,
                started=started,
                command="sweep",
                timings=timings,
            )
            folders[name].write(files)
            rows.append(study.row)
            bar.set_postfix_str(f"{name} ({study.row['tasks']} tasks)")
            bar.update()
    finally:
        close_client(client)
    return rows


def run(args: argparse.Namespace) -> int:
    """``freeswing reproduce``: ``args`` its parsed command line; returns the exit code."""
    check_parsed(args, "run", sys.modules[__name__])
    start = time.perf_counter()
    out = Path(COMMITTED_FIGURES) if args.update_figures else out_path(args.out)
    check_robots()
    jobs = figure_jobs()
    # Every folder is checked before any work; the index is a folder of folders, each
    # figure's a run's, each study's a sweep's.
    index = OutputFolder(out, COMMAND, kind="collection")
    folders = {name: OutputFolder(out / name, COMMAND, kind="run") for name, *_ in jobs}
    folders.update({name: OutputFolder(out / name, COMMAND, kind="sweep") for name, *_ in STUDIES})
    # The folders this reproduce will make (--out and any missing parent): removed again
    # if it ends before a figure's folder is whole in them.
    made = _missing_folders(out)
    cache, shared = RegionCache(), {}
    rows = []
    began = time.time()
    try:
        with progress_bar(len(jobs) + len(STUDIES), "reproduce", quiet=args.quiet) as bar:
            for name, description, job, job_args in jobs:
                bar.set_postfix_str(f"{name} ({description})")
                row, files = job(args, *job_args, cache, shared)
                if args.update_figures:
                    files = _without_timings(files)
                    row = {k: v for k, v in row.items() if k not in TIMING_KEYS}
                folders[name].write(files)
                rows.append(row)
                bar.update()
            study_rows = run_studies(args, folders, bar)
    except BaseException as error:
        # Nothing new is left without a figure (a second signal must not stop the clean-up
        # halfway); Ctrl-C or SIGTERM then says what is there, and so does one that an
        # import turned into another error (matplotlib's Agg backend, imported as the first
        # figure is saved, answers it with "ImportError: initialization failed").
        with signals_held():
            remove_own_staging(out)  # a write's staging folder an interrupt cut off
            _remove_if_unused(made)
        interrupt = interrupt_behind(error)
        if interrupt is None:
            raise
        return _interrupted(interrupt, out, folders, began)
    wall = time.perf_counter() - start
    summary = {MARKER_KEY: COMMAND, "outcome": "completed", "figures": rows, "studies": study_rows}
    if not args.update_figures:
        summary["wall_seconds"] = wall
    index.write_file("summary.json", json_bytes(summary))
    print(format_table(rows))
    print(format_studies(study_rows))
    print(f"reproduce: {len(rows)} figures and {len(study_rows)} studies in {wall:.1f} s -> {out}")
    return 0


def _missing_folders(out: Path) -> list[Path]:
    """The folders that writing into ``out`` will create: ``out`` and its missing parents,
    deepest first."""
    missing = []
    for folder in [out, *out.parents]:
        if folder.exists() or folder.is_symlink():
            break
        missing.append(folder)
    return missing


def _remove_if_unused(made: list[Path]) -> None:
    """Removes what this process left half-made in the folders of ``made`` (a figure's
    hidden staging folder), then each of them (deepest first) that is empty: a reproduce
    that ended before any figure's folder was whole leaves no new folder. A finished
    figure's folder, and anything not this process's, stays (and so its folders)."""
    mine = re.compile(rf"\.[^/]+\.{os.getpid()}\.[a-z0-9_]+\.new")
    for folder in made:
        try:
            entries = list(folder.iterdir())
        except OSError:  # not there (never made), or not ours to read
            continue
        for entry in entries:
            if mine.fullmatch(entry.name) and entry.is_dir() and not entry.is_symlink():
                shutil.rmtree(entry, ignore_errors=True)
        try:
            folder.rmdir()  # only when it is empty now
        except OSError:
            return


def _interrupted(interrupt, out: Path, folders, began: float) -> int:
    """The one line of an interrupted reproduce: the figure folders it finished (each
    whole), or that it wrote nothing; its exit code."""
    terminated = isinstance(interrupt, Terminated)
    written = [
        name
        for name in folders
        if (out / name / "summary.json").is_file()
        and (out / name / "summary.json").stat().st_mtime >= began
    ]
    what = (
        f"the {len(written)} folders it finished are in {out}, each whole "
        f"({', '.join(written)}); the index summary.json is not written"
        if written
        else "nothing was written"
    )
    print(f"freeswing: {'terminated' if terminated else 'interrupted'}; {what}", file=sys.stderr)
    return EXIT_TERMINATED if terminated else EXIT_INTERRUPTED


if __name__ == "__main__":
    from freeswing.scenarios.common import script_main

    sys.exit(script_main(sys.modules[__name__]))


check_arguments(globals())
