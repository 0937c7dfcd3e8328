"""Reproduce every figure of the paper: regions (Figures 2-6) and tracking (7-10).

Then a small grid of each of the three studies (README, "Sweeps": start pose, survival in
the semi-singular region, model error), each a `freeswing sweep` folder, on a LocalCluster.

The tracking figures run the scenario files shipped with freeswing
(package/data/figure7.yaml ... figure10.yaml in the repository; `freeswing run` runs each
one alone). Writes one folder per figure into --out (figure PNG and SVG, data,
summary.json; each folder replaced whole), a summary.json of the headline
numbers of all of them, and prints them as a table. By default --out is
out/reproduce, so the checkout stays clean; --update-figures refreshes the
committed figures/ folder instead, leaving out the wall-clock timings so that
nothing machine-dependent is committed.
"""

from __future__ import annotations

import dataclasses
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from freeswing.analysis.certify import check_scenario
from freeswing.analysis.regions import RegionCache
from freeswing.diagrams.scenario import (
    CirclePath,
    GuardSettings,
    InitialState,
    PlanarArmModel,
    Scenario,
    shipped_scenario,
)
from freeswing.diagrams.tracking import run_tracking
from freeswing.scenarios import regions, sweep
from freeswing.scenarios.common import progress_bar
from freeswing.scenarios.figures import (
    draw_error_dynamics_figure,
    draw_hold_figure,
    draw_off_region_figure,
)
from freeswing.scenarios.output import (
    MARKER_KEY,
    OutputFolder,
    figure_writer,
    json_bytes,
    npz_writer,
)
from freeswing.scenarios.run import PAPER_FIGURES, run_files
from freeswing.systems.controller import ControllerConfig
from freeswing.systems.dynamics import FreeswingError

COMMAND = "reproduce"
HELP = "reproduce Figures 2-10 of the paper and small grids of the studies into one folder"
DEFAULT_OUT = "out/reproduce"
COMMITTED_FIGURES = "figures"
# Keys that differ from machine to machine: left out of the committed figures.
TIMING_KEYS = ("wall_seconds", "realtime_ratio", "map_seconds", "timings")
# After the paper's figures: a small grid of each study (README, "Sweeps", gives the large
# ones), run on one LocalCluster: (shipped scenario and folder, --vary lists, --metric).
STUDIES = (
    (
        "study_start_pose",
        [
            "initial.passive_angle_deg=0:315:8",
            "model.plane=horizontal,vertical",
            "path=!LinePath {},!CirclePath {}",
        ],
        "max_abs_torque_Nm,q1_max_travel_turns,min_singularity_measure",
    ),
    (
        "study_survival",
        ["path.radius=0.5:1.5:5", "initial.passive_angle_deg=0:270:4"],
        "sim_seconds",
    ),
    (
        "study_model_error",
        ["controller_model.masses[2]=0.7:1.3:5", "controller_model.lengths[2]=0.7:1.3:5"],
        "max_tracking_error_m,max_abs_torque_Nm",
    ),
)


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


# The paper's tracking figures in pairs that share one torque axis: the same path
# in the horizontal and the vertical plane.
TORQUE_PAIRS = {7: 9, 9: 7, 8: 10, 10: 8}
HOLD_SECONDS = 20.0
INITIAL_OFFSET_M = (0.06, -0.04)
OFF_REGION_RADII_M = (1.2, 1.5)
# The damped law alone does not get through these circles in bounded time (at
# damping 0.05-1 it flails with 1e5-1e9 N m until the wall-clock budget ends it,
# measured); with its torques limited it completes, bounded, but loses the path.
OFF_REGION_DAMPING = 0.1
OFF_REGION_TORQUE_LIMIT_NM = 50.0


def _tracking_run(args, number: int, cache, shared: dict):
    """The run of Figure ``number`` (7-10), computed once per reproduce."""
    if number not in shared:
        scenario = shipped_scenario(f"figure{number}")
        certificate = check_scenario(scenario, cache=cache)
        meshcat = None
        if args.animate:
            from freeswing.diagrams.visualization import make_recording_meshcat

            meshcat = make_recording_meshcat()
        run = run_tracking(scenario=scenario, meshcat=meshcat, certificate=certificate)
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
    s, files = regions.run_figure(number, quiet=True, command=COMMAND, cache=cache)
    row = {
        "figure": number,
        "scenario": f"regions, Table {table}, joint {passive} passive",
        "nonsingular_radius_intervals": s["nonsingular_radius_intervals"],
        "wall_seconds": s["wall_seconds"],
    }
    return row, files


def _figure_files(figure, summary: dict, arrays: dict) -> dict:
    return {
        "figure.png": figure_writer(figure, "png"),
        "figure.svg": figure_writer(figure, "svg"),
        "data.npz": npz_writer(arrays),
        "summary.json": json_bytes({MARKER_KEY: COMMAND, "outcome": "completed", **summary}),
    }


def hold_figure(args, cache, shared) -> tuple[dict, dict]:
    """Beyond the paper: the tip held at the end point for 20 s after each path."""
    runs, summary, arrays = {}, {"hold_seconds": HOLD_SECONDS, "runs": {}}, {}
    for number in (7, 8, 9, 10):
        base = shipped_scenario(f"figure{number}")
        scenario = dataclasses.replace(base, name=f"{base.name}_hold", hold_time=HOLD_SECONDS)
        run = run_tracking(scenario=scenario)
        label = f"Fig. {number} ({run.summary['path']}, {run.summary['plane']})"
        runs[label] = run
        summary["runs"][scenario.name] = {"outcome": run.outcome, **run.summary["hold"]}
        arrays[f"{scenario.name}_t"] = run.log.times
        arrays[f"{scenario.name}_q"] = run.log.q
        arrays[f"{scenario.name}_v"] = run.log.v
        arrays[f"{scenario.name}_actuation"] = run.log.actuation
    figure = draw_hold_figure(
        runs,
        f"After the path: the tip held at its end for {HOLD_SECONDS:g} s; the internal "
        "dynamics the Cartesian law leaves free",
    )
    peak = max(r["peak_abs_torque_Nm"] for r in summary["runs"].values())
    row = {"figure": "hold", "scenario": "Figs. 7-10 + 20 s hold", "peak_hold_torque_Nm": peak}
    return row, _figure_files(figure, summary, arrays)


def exact_error(times, e0, kp: float):
    """The critically damped solution (1 + w t) e^(-w t) e0, w = sqrt(kp), e_dot(0) = 0."""
    w = np.sqrt(kp)
    return ((1.0 + w * times) * np.exp(-w * times))[:, None] * np.asarray(e0)[None, :]


def error_dynamics_figure(args, cache, shared) -> tuple[dict, dict]:
    """Beyond the paper: Theorem 1 from an initial tip error, against its exact solution."""
    base = shipped_scenario("figure9")
    scenario = dataclasses.replace(
        base,
        name="figure9_initial_error",
        initial=dataclasses.replace(base.initial, tip_offset=list(INITIAL_OFFSET_M)),
        simulator=dataclasses.replace(base.simulator, accuracy=1e-8),
        certify="skip",
    )
    run = run_tracking(scenario=scenario)
    kp = scenario.controller.kp[0]
    exact = exact_error(run.log.times, INITIAL_OFFSET_M, kp)
    e = run.tip - run.log.desired[:, :2]
    deviation = float(np.abs(e - exact).max())
    figure = draw_error_dynamics_figure(
        run,
        (run.log.times, exact),
        f"Theorem 1 from an initial error e0 = {INITIAL_OFFSET_M} m (Fig. 9's arm and line, "
        f"Kp = {kp:g}, Kv = 2 sqrt(Kp))",
    )
    summary = {
        "scenario": dataclasses.asdict(scenario)["name"],
        "initial_error_m": list(INITIAL_OFFSET_M),
        "kp": kp,
        "max_deviation_from_exact_m": deviation,
        "error_at_0_5_s_m": float(np.linalg.norm(e[np.searchsorted(run.log.times, 0.5)])),
        "max_abs_torque_Nm": run.summary["max_abs_torque_Nm"],
        "outcome": run.outcome,
    }
    arrays = {"t": run.log.times, "e": e, "e_exact": exact, "actuation": run.log.actuation}
    row = {
        "figure": "error_dynamics",
        "scenario": "Fig. 9 + initial error",
        "max_deviation_from_exact_m": deviation,
    }
    return row, _figure_files(figure, summary, arrays)


def off_region_figure(args, cache, shared) -> tuple[dict, dict]:
    """Beyond the paper: circles off the safe region, exact law and damped law."""
    rows, arrays = [], {}
    summary = {
        "damping": OFF_REGION_DAMPING,
        "torque_limit_Nm": OFF_REGION_TORQUE_LIMIT_NM,
        "radii": {},
    }
    for radius in OFF_REGION_RADII_M:
        base = Scenario(
            name=f"circle_r{radius:g}",
            model=PlanarArmModel(),
            path=CirclePath(center=[0.0, 0.0], radius=radius),
            initial=InitialState(),
            certify="record",
            # The paper's criterion alone: the torque bound would fire at the same instant.
            guard=GuardSettings(max_abs_torque_Nm=0.0, max_abs_joint_rate_rad_per_s=0.0),
        )
        stopped = run_tracking(scenario=base)
        damped = run_tracking(
            scenario=dataclasses.replace(
                base,
                name=f"{base.name}_damped",
                controller=ControllerConfig(
                    damping=OFF_REGION_DAMPING, torque_limits=[OFF_REGION_TORQUE_LIMIT_NM]
                ),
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
        }
        for name, run in (("exact", stopped), ("damped", damped)):
            arrays[f"r{radius:g}_{name}_t"] = run.log.times
            arrays[f"r{radius:g}_{name}_q"] = run.log.q
            arrays[f"r{radius:g}_{name}_measure"] = run.log.measure
    figure = draw_off_region_figure(
        rows,
        "Off the safe region: Table I, Case 1, horizontal circles in the semi-singular band.\n"
        f"The exact law stops at the singularity; the damped law (lambda_max "
        f"{OFF_REGION_DAMPING:g}, |tau| <= {OFF_REGION_TORQUE_LIMIT_NM:g} N m) goes on, "
        "bounded, but loses the path",
    )
    row = {"figure": "off_region", "scenario": "Table I circles R = 1.2, 1.5 m"}
    return row, _figure_files(figure, summary, arrays)


def failure_figure(args, path: str, cache, shared) -> tuple[dict, dict]:
    """Beyond the paper, first: joint 3 fails at 2 s, four ways (``freeswing failure``)."""
    from freeswing.scenarios import failure

    scenario = failure.failure_scenario(
        path, "vertical", 3, 2.0, "observer", failure.DEFAULT_NULL_SPACE_DAMPING
    )
    runs, summary, arrays = failure.comparison(scenario)
    title = f"Joint 3 fails mid-task: the {path} in the vertical plane, Table I arm"
    files = failure.comparison_files(scenario, runs, summary, arrays, title, COMMAND)
    switch = summary["variants"]["switch"]
    row = {
        "figure": f"failure_{path}",
        "scenario": f"joint 3 fails at 2 s, {path}",
        "detection_delay_s": summary["detection_delay_s"],
        "switch_max_error_from_0_5_s_after_m": switch["max_error_from_0_5_s_after_switch_m"],
        "no_switch_outcome": summary["variants"]["no_switch"]["outcome"],
    }
    return row, files


def figure_jobs():
    """(folder, description, job, arguments), in the paper's order, then the new ones."""
    jobs = [
        (
            f"figure{number}",
            f"Table {table}, joint {passive} passive",
            region_figure,
            (number, table, passive),
        )
        for number, table, passive in regions.PAPER_FIGURES
    ]
    for (path, plane), (number, caption) in PAPER_FIGURES.items():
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
    import json

    summary = json.loads(files["summary.json"])
    for key in TIMING_KEYS:
        summary.pop(key, None)
    return {**files, "summary.json": json_bytes(summary)}


def _write_index(out: Path, summary: dict):
    """The top-level summary.json, replaced in one rename."""
    out.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".summary.json.", dir=out)
    try:
        with os.fdopen(fd, "wb") as stream:
            stream.write(json_bytes(summary))
        os.chmod(tmp, 0o644)
        os.replace(tmp, out / "summary.json")
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def run_studies(args, folders, bar) -> list[dict]:
    """The studies' small grids, each a sweep folder, on one LocalCluster."""
    from freeswing.sweeps.runner import close_client, default_workers, local_client

    client = local_client(default_workers())
    rows = []
    try:
        for name, vary, metric in STUDIES:
            row, files = sweep.run_study(
                name, vary, metric, client=client, timings=not args.update_figures
            )
            folders[name].write(files)
            rows.append(row)
            bar.set_postfix_str(f"{name} ({row['tasks']} tasks)")
            bar.update()
    finally:
        close_client(client)
    return rows


def run(args) -> int:
    start = time.perf_counter()
    out = Path(COMMITTED_FIGURES if args.update_figures else args.out)
    jobs = figure_jobs()
    # Every folder is checked before any work.
    OutputFolder(out, COMMAND)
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
    _write_index(out, summary)
    print(format_table(rows))
    print(sweep.format_studies(study_rows))
    print(f"reproduce: {len(rows)} figures and {len(study_rows)} studies in {wall:.1f} s -> {out}")
    return 0


if __name__ == "__main__":
    import sys

    from freeswing.scenarios.cli import main

    sys.exit(main([COMMAND, *sys.argv[1:]]))
