"""Reproduce every figure of the paper: regions (Figures 2-6) and tracking (7-10).

Then the figures beyond it (a joint failing mid-task, the hold after the path,
Theorem 1 from an initial error, circles off the safe region) and a small grid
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

import json
import time
from pathlib import Path

import numpy as np

from freeswing.analysis.regions import RegionCache
from freeswing.diagrams.scenario import shipped_scenario
from freeswing.experiments.error_dynamics import INITIAL_OFFSET_M, error_dynamics
from freeswing.experiments.failure import compare, planar_failure_scenario
from freeswing.experiments.hold import HOLD_SECONDS, hold_after_paths
from freeswing.experiments.off_region import DAMPING, TORQUE_LIMIT_NM, off_region
from freeswing.experiments.paper import REGION_FIGURES, TORQUE_PAIRS, TRACKING_FIGURES
from freeswing.experiments.regions import paper_region_study
from freeswing.experiments.studies import STUDIES, format_studies, run_study
from freeswing.plots.tracking import (
    draw_error_dynamics_figure,
    draw_hold_figure,
    draw_off_region_figure,
)
from freeswing.records import json_bytes
from freeswing.runner import run as run_scenario
from freeswing.scenarios.common import progress_bar
from freeswing.scenarios.files import (
    comparison_files,
    figure_files,
    region_files,
    run_files,
    sweep_files,
)
from freeswing.scenarios.output import MARKER_KEY, OutputFolder
from freeswing.systems.dynamics import FreeswingError

COMMAND = "reproduce"
HELP = "reproduce Figures 2-10 of the paper and small grids of the studies into one folder"
DEFAULT_OUT = "out/reproduce"
COMMITTED_FIGURES = "figures"
# Keys that differ from machine to machine: left out of the committed figures.
TIMING_KEYS = ("wall_seconds", "realtime_ratio", "map_seconds", "timings")


def add_arguments(parser):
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


def tracking_figure(args, number: int, caption: str, cache, shared) -> tuple[dict, dict]:
    """Figure 7-10: one shipped tracking scenario, certified first."""
    run = _tracking_run(args, number, cache, shared)
    partner = _tracking_run(args, TORQUE_PAIRS[number], cache, shared)
    peak = 1.05 * max(np.abs(run.log.actuation).max(), np.abs(partner.log.actuation).max())
    files = run_files(run, f"Fig. {number}. {caption}", COMMAND, torque_range=(-peak, peak))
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


def region_figure(args, number: int, table: str, passive: int, cache, shared):
    """Figures 2-6: the regions of one arm and passive joint."""
    study = paper_region_study(number, cache=cache)
    row = {
        "figure": number,
        "scenario": f"regions, Table {table}, joint {passive} passive",
        "nonsingular_radius_intervals": study.summary["nonsingular_radius_intervals"],
        "wall_seconds": study.summary["wall_seconds"],
    }
    return row, region_files(study, COMMAND)


def hold_figure(args, cache, shared) -> tuple[dict, dict]:
    """Beyond the paper: the tip held at the end point for 20 s after each path."""
    study = hold_after_paths()
    figure = draw_hold_figure(
        study.runs,
        f"After the path: the tip held at its end for {HOLD_SECONDS:g} s; the internal "
        "dynamics the Cartesian law leaves free",
    )
    peak = max(r["peak_abs_torque_Nm"] for r in study.summary["runs"].values())
    row = {"figure": "hold", "scenario": "Figs. 7-10 + 20 s hold", "peak_hold_torque_Nm": peak}
    return row, figure_files(figure, study.summary, study.arrays, COMMAND)


def error_dynamics_figure(args, cache, shared) -> tuple[dict, dict]:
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
    return row, figure_files(figure, study.summary, study.arrays, COMMAND)


def off_region_figure(args, cache, shared) -> tuple[dict, dict]:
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
    return row, figure_files(figure, study.summary, study.arrays, COMMAND)


def failure_figure(args, path: str, cache, shared) -> tuple[dict, dict]:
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
        ("error_dynamics", "Theorem 1 from an initial error", error_dynamics_figure, ()),
        ("off_region", "circles off the safe region", off_region_figure, ()),
    ]
    return jobs


def format_table(rows: list[dict]) -> str:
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


def run_studies(args, folders, bar) -> list[dict]:
    """The studies' small grids, each a sweep folder, on one LocalCluster."""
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


def run(args) -> int:
    start = time.perf_counter()
    out = Path(COMMITTED_FIGURES if args.update_figures else args.out)
    jobs = figure_jobs()
    # Every folder is checked before any work; the index is a folder of folders.
    index = OutputFolder(out, COMMAND)
    folders = {name: OutputFolder(out / name, COMMAND) for name, *_ in jobs}
    folders.update({name: OutputFolder(out / name, COMMAND) for name, *_ in STUDIES})
    cache, shared = RegionCache(), {}
    rows = []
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
    wall = time.perf_counter() - start
    summary = {MARKER_KEY: COMMAND, "outcome": "completed", "figures": rows, "studies": study_rows}
    if not args.update_figures:
        summary["wall_seconds"] = wall
    index.write_file("summary.json", json_bytes(summary))
    print(format_table(rows))
    print(format_studies(study_rows))
    print(f"reproduce: {len(rows)} figures and {len(study_rows)} studies in {wall:.1f} s -> {out}")
    return 0


if __name__ == "__main__":
    import sys

    from freeswing.scenarios.common import script_main

    sys.exit(script_main(sys.modules[__name__]))
