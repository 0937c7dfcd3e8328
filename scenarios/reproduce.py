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

import os
import tempfile
import time
from pathlib import Path

from freeswing.analysis.certify import check_scenario
from freeswing.analysis.regions import RegionCache
from freeswing.diagrams.scenario import shipped_scenario
from freeswing.diagrams.tracking import run_tracking
from freeswing.scenarios import regions, sweep, track
from freeswing.scenarios.common import progress_bar
from freeswing.scenarios.output import MARKER_KEY, OutputFolder, json_bytes
from freeswing.scenarios.run import run_files
from freeswing.systems.dynamics import FreeswingError

COMMAND = "reproduce"
HELP = "reproduce Figures 2-10 of the paper and small grids of the studies into one folder"
DEFAULT_OUT = "out/reproduce"
COMMITTED_FIGURES = "figures"
# Keys that differ from machine to machine: left out of the committed figures.
TIMING_KEYS = ("wall_seconds", "realtime_ratio", "map_seconds")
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


def tracking_figure(args, number: int, caption: str, cache) -> tuple[dict, dict]:
    """Figure 7-10: one tracking scenario file, certified first."""
    scenario = shipped_scenario(f"figure{number}")
    certificate = check_scenario(scenario, cache=cache)
    meshcat = None
    if args.animate:
        from freeswing.diagrams.visualization import make_recording_meshcat

        meshcat = make_recording_meshcat()
    run = run_tracking(scenario=scenario, meshcat=meshcat, certificate=certificate)
    if run.outcome != "completed":
        raise FreeswingError(f"Figure {number} did not complete: {run.message}")
    files = run_files(run, f"Fig. {number}. {caption}", COMMAND)
    s = run.summary
    row = {
        "figure": number,
        "scenario": scenario.name,
        "max_tracking_error_m": s["max_tracking_error_m"],
        "max_abs_torque_Nm": s["max_abs_torque_Nm"],
        "min_singularity_measure": s["min_singularity_measure"],
        "q1_max_travel_turns": s["q1_max_travel_turns"],
        "realtime_ratio": s["realtime_ratio"],
        "wall_seconds": s["wall_seconds"],
    }
    return row, files


def region_figure(args, number: int, table: str, passive: int, cache) -> tuple[dict, dict]:
    """Figures 2-6: the regions of one arm and passive joint."""
    s, files = regions.run_figure(number, quiet=True, command=COMMAND, cache=cache)
    row = {
        "figure": number,
        "scenario": f"regions, Table {table}, joint {passive} passive",
        "nonsingular_radius_intervals": s["nonsingular_radius_intervals"],
        "wall_seconds": s["wall_seconds"],
    }
    return row, files


def figure_jobs():
    """(figure number, description, job, arguments), in the paper's order."""
    jobs = [
        (number, f"Table {table}, joint {passive} passive", region_figure, (number, table, passive))
        for number, table, passive in regions.PAPER_FIGURES
    ]
    for (path, plane), (number, caption) in track.PAPER_FIGURES.items():
        jobs.append((number, f"{path}, {plane} plane", tracking_figure, (number, caption)))
    return sorted(jobs, key=lambda job: job[0])


def format_table(rows: list[dict]) -> str:
    lines = [
        f"{'fig':>3}  {'scenario':<38} {'max err (m)':>11} {'max|tau| (Nm)':>13} "
        f"{'q1 turns':>8} {'x realtime':>10}  nonsingular radii (m)"
    ]
    for row in sorted(rows, key=lambda r: r["figure"]):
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
    index = OutputFolder(out, COMMAND)
    folders = {number: OutputFolder(out / f"figure{number}", COMMAND) for number, *_ in jobs}
    folders.update({name: OutputFolder(out / name, COMMAND) for name, *_ in STUDIES})
    del index
    cache = RegionCache()
    rows = []
    with progress_bar(len(jobs) + len(STUDIES), "reproduce", quiet=args.quiet) as bar:
        for number, description, job, job_args in jobs:
            row, files = job(args, *job_args, cache)
            if args.update_figures:
                files = _without_timings(files)
                row = {k: v for k, v in row.items() if k not in TIMING_KEYS}
            folders[number].write(files)
            rows.append(row)
            bar.set_postfix_str(f"Fig. {number} ({description})")
            bar.update()
        study_rows = run_studies(args, folders, bar)
    wall = time.perf_counter() - start
    summary = {MARKER_KEY: COMMAND, "figures": sorted(rows, key=lambda r: r["figure"])}
    summary["studies"] = study_rows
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
