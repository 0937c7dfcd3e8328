"""The files of each kind of output folder, from the results of the library.

Each function returns name -> bytes (or a writer) for ``OutputFolder.write``:
a tracking run's folder, a failure comparison's, a region figure's, a sweep's,
and the plain figure folders of the other experiments.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure

from freeswing.diagrams import visualization
from freeswing.diagrams.scenario import ModelFile, Scenario, dump_scenario
from freeswing.experiments.failure import FailureComparison
from freeswing.experiments.regions import RegionStudy
from freeswing.plots.failure import draw_real_failure_figure, failure_columns
from freeswing.plots.regions import draw_regions_figure
from freeswing.plots.sweeps import draw_sweep_figure
from freeswing.plots.tracking import draw_failure_figure, draw_tracking_figure
from freeswing.records import csv_bytes, figure_writer, json_bytes, npz_writer, runs_csv_bytes
from freeswing.runner import Run, data_columns
from freeswing.scenarios.output import MARKER_KEY
from freeswing.sweeps.runner import SweepResult
from freeswing.sweeps.tables import parquet_bytes, table_csv_bytes
from freeswing.sweeps.tasks import TIMING_COLUMNS
from freeswing.systems.arguments import check_arguments, check_number, shown
from freeswing.systems.dynamics import FreeswingError

# The sweep folder's table.
SWEEP_TABLE = "results.parquet"


def figure_files(
    figure: Figure,
    summary: dict,
    tables: dict[str, Mapping],
    command: str,
    scenarios: dict[str, Scenario] | None = None,
) -> dict:
    """A figure (PNG, SVG), its data (one CSV, a ``run`` column naming each run), its summary
    (with an outcome) and the scenarios it ran (``scenario.yaml`` for one, else
    ``scenario_<name>.yaml`` each)."""
    _check_tables(tables)
    files = {
        "figure.png": figure_writer(figure, "png"),
        "figure.svg": figure_writer(figure, "svg"),
        "data.csv": runs_csv_bytes(tables),
        "summary.json": _json(
            "figure_files", {MARKER_KEY: command, "outcome": "completed", **summary}
        ),
    }
    files.update(scenario_files(scenarios or {}))
    return files


def _check_tables(tables: dict) -> None:
    """Each table (a run's columns) named columns of numbers, 1-D and of one length."""
    for label, columns in tables.items():
        lengths = set()
        for name, values in columns.items():
            try:
                array = np.asarray(values, dtype=float)
            except (TypeError, ValueError):
                array = None
            if not isinstance(name, str) or array is None or array.ndim != 1:
                raise FreeswingError(
                    f"figure_files(): tables[{label!r}] must map column names to 1-D numbers, "
                    f"got {shown(name)}: {shown(values)}"
                )
            lengths.add(len(array))
        if len(lengths) != 1:
            raise FreeswingError(
                f"figure_files(): tables[{label!r}] must hold one or more columns of one length, "
                f"got lengths {sorted(lengths)}"
            )


def _json(who: str, summary: dict) -> bytes:
    """``json_bytes(summary)``, or one sentence when it is not JSON data."""
    try:
        return json_bytes(summary)
    except (TypeError, ValueError) as error:
        raise FreeswingError(
            f"{who}(): summary must be JSON data (numbers, strings, lists, mappings), got "
            f"{shown(summary)} ({error})"
        ) from None


def scenario_files(scenarios: dict[str, Scenario]) -> dict:
    """name -> Scenario as YAML files: ``scenario.yaml`` for one, ``scenario_<name>.yaml`` each."""
    if len(scenarios) == 1:
        (scenario,) = scenarios.values()
        return {"scenario.yaml": dump_scenario(scenario).encode()}
    return {f"scenario_{name}.yaml": dump_scenario(s).encode() for name, s in scenarios.items()}


def run_files(
    run: Run, title: str, command: str, torque_range: Sequence[float] | None = None
) -> dict:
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
    """The failure comparison's folder: figure, data, summary, and the scenario compared
    (and the switch variant's replay, when it was recorded). A model file's comparison
    (a real arm) gets the figure with torque/rating, orientation, residual and rates."""
    real = isinstance(comparison.scenario.model, ModelFile) or comparison.rates
    if real:
        figure = draw_real_failure_figure(comparison, title)
    else:
        figure = draw_failure_figure(comparison.runs, title)
    runs = {**comparison.runs}
    runs.update({f"switch_{label}": run for label, run in comparison.rates.items()})
    runs.update({f"no_failure_{label}": run for label, run in comparison.model_errors.items()})
    # A real arm's runs are many and wide: their CSV holds what the figure draws (the
    # full logs are in data.npz).
    columns = failure_columns if real else data_columns
    files = {
        # The real arm's figure is tall (8 panels): 110 dpi keeps it readable and small.
        "figure.png": figure_writer(figure, "png", dpi=110 if real else 150),
        "figure.svg": figure_writer(figure, "svg"),
        "data.npz": npz_writer(comparison.arrays),
        "data.csv": runs_csv_bytes({name: columns(run) for name, run in runs.items()}),
        "summary.json": json_bytes({MARKER_KEY: command, **comparison.summary}),
        "scenario.yaml": dump_scenario(comparison.scenario).encode(),
    }
    files.update(comparison.runs["switch"].pictures)
    return files


def region_files(study: RegionStudy, command: str, scenario: Scenario | None = None) -> dict:
    """The files of a region figure's folder: figure (PNG, SVG), map (NPZ, and a coarser
    CSV), summary, and the arm as a scenario when given."""
    figure = draw_regions_figure(study.region_map, study.title, study.path_points)
    files = {
        "figure.png": figure_writer(figure, "png"),
        "figure.svg": figure_writer(figure, "svg"),
        "data.npz": npz_writer(study.arrays),
        "data.csv": csv_bytes(study.table()),
        "summary.json": json_bytes({MARKER_KEY: command, **study.summary}),
    }
    if scenario is not None:
        files["scenario.yaml"] = (
            "# The arm of this figure (its model; `freeswing regions` draws its regions).\n"
            + dump_scenario(scenario)
        ).encode()
    return files


def sweep_files(
    result: SweepResult,
    description: dict,
    base_yaml: str,
    *,
    metric: str | list[str],
    keys: list[str],
    zip: bool,
    started: float,
    command: str,
    figure: bool = True,
    timings: bool = True,
) -> dict:
    """Every file of the sweep's folder, name -> bytes or writer.

    ``timings=False`` (``reproduce --update-figures``) leaves out everything
    machine-dependent: the timing columns, the wall time, and the Parquet
    copy of the table (its metadata names the pyarrow version). ``started`` is the
    ``time.perf_counter()`` the sweep began at.
    """
    check_number("sweep_files(): started", started)
    missing = [key for key in ("base_scenario",) if key not in description]
    if missing:
        raise FreeswingError(
            f"sweep_files(): description must be the sweep's (variations.describe), got one "
            f"without {', '.join(missing)}"
        )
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


check_arguments(globals())
