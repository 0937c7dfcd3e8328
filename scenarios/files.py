"""The files of each kind of output folder, from the results of the library.

Each function returns name -> bytes (or a writer) for ``OutputFolder.write``:
a tracking run's folder, a failure comparison's, a region figure's, a sweep's,
and the plain figure folders of the other experiments.
"""

from __future__ import annotations

import time

from freeswing.diagrams import visualization
from freeswing.diagrams.scenario import dump_scenario
from freeswing.experiments.failure import FailureComparison
from freeswing.experiments.regions import RegionStudy
from freeswing.plots.regions import draw_regions_figure
from freeswing.plots.sweeps import draw_sweep_figure
from freeswing.plots.tracking import draw_failure_figure, draw_tracking_figure
from freeswing.records import csv_bytes, figure_writer, json_bytes, npz_writer
from freeswing.runner import Run, data_columns
from freeswing.scenarios.output import MARKER_KEY
from freeswing.sweeps.tables import parquet_bytes, table_csv_bytes
from freeswing.sweeps.tasks import TIMING_COLUMNS

# The sweep folder's table.
SWEEP_TABLE = "results.parquet"


def figure_files(figure, summary: dict, arrays: dict, command: str) -> dict:
    """A figure (PNG, SVG), its data (NPZ) and its summary; the summary has an outcome."""
    return {
        "figure.png": figure_writer(figure, "png"),
        "figure.svg": figure_writer(figure, "svg"),
        "data.npz": npz_writer(arrays),
        "summary.json": json_bytes({MARKER_KEY: command, "outcome": "completed", **summary}),
    }


def run_files(run: Run, title: str, command: str, torque_range=None) -> dict:
    """Every file of a tracking run's folder, name -> bytes or writer."""
    figure = draw_tracking_figure(run, title, torque_range=torque_range)
    files = {
        "figure.png": figure_writer(figure, "png"),
        "figure.svg": figure_writer(figure, "svg"),
        "data.npz": npz_writer(
            {
                "t": run.log.times,
                "q": run.log.q,
                "v": run.log.v,
                "actuation": run.log.actuation,
                "commanded": run.log.commanded,
                "desired": run.log.desired,
                "tip": run.tip,
                "singularity_measure": run.log.measure,
            }
        ),
        "data.csv": csv_bytes(data_columns(run)),
        "summary.json": json_bytes({MARKER_KEY: command, **run.summary}),
        "scenario.yaml": dump_scenario(run.scenario).encode(),
    }
    svg = visualization.diagram_svg(run.diagram) if run.diagram is not None else None
    if svg is not None:
        files["diagram.svg"] = svg
    files.update(run.pictures)
    return files


def comparison_files(comparison: FailureComparison, title: str, command: str) -> dict:
    """The failure comparison's folder: figure, data, summary, and the scenario compared."""
    figure = draw_failure_figure(comparison.runs, title)
    return {
        "figure.png": figure_writer(figure, "png"),
        "figure.svg": figure_writer(figure, "svg"),
        "data.npz": npz_writer(comparison.arrays),
        "summary.json": json_bytes({MARKER_KEY: command, **comparison.summary}),
        "scenario.yaml": dump_scenario(comparison.scenario).encode(),
    }


def region_files(study: RegionStudy, command: str) -> dict:
    """The files of a region figure's folder: figure (PNG, SVG), map (NPZ), summary."""
    figure = draw_regions_figure(study.region_map, study.title, study.path_points)
    return {
        "figure.png": figure_writer(figure, "png"),
        "figure.svg": figure_writer(figure, "svg"),
        "data.npz": npz_writer(study.arrays),
        "summary.json": json_bytes({MARKER_KEY: command, **study.summary}),
    }


def sweep_files(
    result,
    description,
    base_yaml,
    *,
    metric,
    keys,
    zip,
    started,
    command: str,
    figure=True,
    timings=True,
):
    """Every file of the sweep's folder, name -> bytes or writer.

    ``timings=False`` (``reproduce --update-figures``) leaves out everything
    machine-dependent: the timing columns, the wall time, and the Parquet
    copy of the table (its metadata names the pyarrow version).
    """
    table = result.table()
    if not timings:
        table = table.drop_columns(list(TIMING_COLUMNS))
    counts = result.counts()
    summary = {
        MARKER_KEY: command,
        "scenario": description["base_scenario"],
        "tasks": len(result.tasks),
        "finished": len(result.finished),
        "complete": result.complete,
        # The sweep's own outcome: every task has its row, or (a checkpoint, an
        # interrupted sweep) not yet; each row's run outcome is in "outcomes".
        "outcome": "completed" if result.complete else "incomplete",
        "outcomes": counts,
        "ran_now": result.submitted,
        "resumed": result.skipped,
        "metric": metric,
        "plot_keys": keys,
    }
    if timings:
        summary["wall_seconds"] = time.perf_counter() - started
    files = {
        "results.csv": table_csv_bytes(table),
        "scenario.yaml": base_yaml.encode(),
        "sweep.json": json_bytes({**description, "columns": table.column_names}),
        "summary.json": json_bytes(summary),
    }
    if timings:
        files[SWEEP_TABLE] = parquet_bytes(table)
    if figure and result.finished:
        drawing = draw_sweep_figure(
            result.rows,
            result.variations,
            metric=metric,
            title=f"sweep of {description['base_scenario']}",
            zip=zip,
            keys=keys,
        )
        files["figure.png"] = figure_writer(drawing, "png", dpi=150)
        files["figure.svg"] = figure_writer(drawing, "svg")
    return files
