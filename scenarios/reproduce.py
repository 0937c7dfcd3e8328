"""Reproduce every figure of the paper: regions (Figures 2-6) and tracking (7-10).

Writes one folder per figure into --out (figure PNG, data NPZ, summary.json)
and a summary.json of the headline numbers of all of them, and prints them as
a table.
"""

from __future__ import annotations

import time

from freeswing.diagrams.arm import preset
from freeswing.scenarios import regions, track
from freeswing.scenarios.common import add_output_arguments, json_bytes, write_outputs
from freeswing.scenarios.progress import Progress

COMMAND = "reproduce"
HELP = "reproduce Figures 2-10 of the paper into one folder"


def add_arguments(parser):
    parser.add_argument(
        "--animate",
        action="store_true",
        help="also write animation.html (offline Meshcat replay) for Figures 7-10",
    )
    add_output_arguments(parser, "figures")


def tracking_figure(args, number: int, path: str, plane: str, caption: str) -> dict:
    """Figure 7-10: one tracking scenario, certified first."""
    params = preset("I", passive=3, plane=plane)
    source = track.make_path(path)
    certificate = track.certify_or_refuse(params, source, allow_semi_singular=False)
    run = track.run_tracking(
        params, source, name=path, certificate=certificate, animate=args.animate
    )
    track.write_tracking_run(run, f"{args.out}/figure{number}", f"Fig. {number}. {caption}")
    track.note_skipped_pictures(args, run)
    s = run.summary
    return {
        "figure": number,
        "scenario": f"{path}, {plane}",
        "max_tracking_error_m": s["max_tracking_error_m"],
        "max_abs_torque_Nm": s["max_abs_torque_Nm"],
        "min_singularity_measure": s["min_singularity_measure"],
        "q1_max_travel_turns": s["q1_max_travel_turns"],
        "realtime_ratio": s["realtime_ratio"],
        "wall_seconds": s["wall_seconds"],
    }


def region_figure(args, number: int, table: str, passive: int) -> dict:
    """Figures 2-6: the regions of one arm and passive joint."""
    s = regions.run_figure(number, f"{args.out}/figure{number}", quiet=True)
    return {
        "figure": number,
        "scenario": f"regions, Table {table}, joint {passive} passive",
        "nonsingular_radius_intervals": s["nonsingular_radius_intervals"],
        "wall_seconds": s["wall_seconds"],
    }


def figure_jobs():
    """(figure number, description, job(args) -> row), in the paper's order."""
    jobs = [
        (number, f"Table {table}, joint {passive} passive", region_figure, (number, table, passive))
        for number, table, passive in regions.PAPER_FIGURES
    ]
    for (path, plane), (number, caption) in track.PAPER_FIGURES.items():
        jobs.append(
            (number, f"{path}, {plane} plane", tracking_figure, (number, path, plane, caption))
        )
    return sorted(jobs, key=lambda job: job[0])


def format_table(rows: list[dict]) -> str:
    lines = [
        f"{'fig':>3}  {'scenario':<38} {'max err (m)':>11} {'max|tau| (Nm)':>13} "
        f"{'q1 turns':>8} {'x realtime':>10}  nonsingular radii (m)"
    ]
    for row in sorted(rows, key=lambda r: r["figure"]):
        if "max_tracking_error_m" in row:
            lines.append(
                f"{row['figure']:>3}  {row['scenario']:<38} "
                f"{row['max_tracking_error_m']:>11.2e} {row['max_abs_torque_Nm']:>13.1f} "
                f"{row['q1_max_travel_turns']:>8.2f} {row['realtime_ratio']:>10.1f}"
            )
        else:
            intervals = (
                ", ".join(f"[{a:.3f}, {b:.3f}]" for a, b in row["nonsingular_radius_intervals"])
                or "none"
            )
            lines.append(f"{row['figure']:>3}  {row['scenario']:<38} {'':>46}  {intervals}")
    return "\n".join(lines)


def run(args) -> int:
    start = time.perf_counter()
    jobs = figure_jobs()
    rows = []
    with Progress(len(jobs), "reproduce", quiet=args.quiet) as bar:
        for number, description, job, job_args in jobs:
            rows.append(job(args, *job_args))
            bar.advance(detail=f"Fig. {number} ({description})")
    wall = time.perf_counter() - start
    summary = {"figures": sorted(rows, key=lambda r: r["figure"]), "wall_seconds": wall}
    write_outputs(args.out, {"summary.json": json_bytes(summary)})
    print(format_table(rows))
    print(f"reproduce: {len(rows)} figures in {wall:.1f} s -> {args.out}")
    return 0


if __name__ == "__main__":
    import sys

    from freeswing.scenarios.cli import main

    sys.exit(main([COMMAND, *sys.argv[1:]]))
