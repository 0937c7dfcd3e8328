"""One task of a sweep: a scenario's YAML text in, one row of numbers out.

``run_task`` is what a Dask worker runs. It receives only the scenario's YAML
text (pydrake objects do not pickle), builds the diagram in the worker,
certifies and simulates it, and returns the row: a flat dict of strict-JSON
values. It never raises for a scenario: a certification refusal, a
singularity, an integrator failure and any other exception are each an
``outcome`` with a one-line ``message``.
"""

from __future__ import annotations

import hashlib
import math
import threading
import time
from collections.abc import Sequence
from datetime import UTC, datetime
from typing import Literal

from freeswing.analysis.certify import CertificationRefused
from freeswing.analysis.regions import RegionCache
from freeswing.diagrams.scenario import scenario_from_yaml
from freeswing.runner import OUTCOMES as RUN_OUTCOMES
from freeswing.runner import run
from freeswing.systems.arguments import check_arguments
from freeswing.systems.dynamics import FreeswingError

# Every outcome a row can have: those of a simulated run (``runner.run``'s), then the
# two of a task that never simulated.
ROW_OUTCOMES = (*RUN_OUTCOMES, "refused", "error")

# The summary.json numbers copied into each row, under their summary.json names.
SUMMARY_COLUMNS = (
    "max_tracking_error_m",
    "final_tracking_error_m",
    "max_abs_torque_Nm",
    "q1_max_travel_turns",
    "min_singularity_measure",
    "sim_seconds",
    "wall_seconds",
)

# The columns of a row, in table order (the varied keys come after ``task``).
RESULT_COLUMNS = (
    "outcome",
    "message",
    "stop_time_s",
    "certified",
    *SUMMARY_COLUMNS,
    "task_seconds",
    "finished_at",
)

# What each result column holds: text, a flag, or a (finite) number; any of them may be
# None (a task that did not simulate, a column a row lacks).
TEXT_COLUMNS = ("outcome", "message", "finished_at")
FLAG_COLUMNS = ("certified",)
NUMBER_COLUMNS = tuple(c for c in RESULT_COLUMNS if c not in TEXT_COLUMNS + FLAG_COLUMNS)
# Times, distances, magnitudes and turns travelled: never negative in a row a run made
# (det(D D^T) may round to a hair below 0, so its minimum is not among them).
NONNEGATIVE_COLUMNS = tuple(c for c in NUMBER_COLUMNS if c != "min_singularity_measure")


def column_kind(column: str, value) -> str | None:
    """What ``column`` of a row must hold when ``value`` is not that; None when it is."""
    if value is None:
        return None
    if column in TEXT_COLUMNS:
        return None if isinstance(value, str) else "text or None"
    if column in FLAG_COLUMNS:
        return None if isinstance(value, bool) else "true, false or None"
    if column in NUMBER_COLUMNS:
        number = isinstance(value, int | float) and not isinstance(value, bool)
        if column in NONNEGATIVE_COLUMNS:
            fits = number and math.isfinite(value) and value >= 0
            return None if fits else "a finite number >= 0 or None"
        return None if number and math.isfinite(value) else "a finite number or None"
    raise FreeswingError(f"column_kind(): {column!r} is not a result column")


# Columns a sweep's figure can show.
METRICS = ("stop_time_s", *SUMMARY_COLUMNS, "task_seconds")
DEFAULT_METRIC = "max_abs_torque_Nm"

# Columns that differ from machine to machine and from run to run.
TIMING_COLUMNS = ("wall_seconds", "task_seconds", "finished_at")

MESSAGE_LIMIT = 400


class _LockedRegionCache(RegionCache):
    """A RegionCache that a worker's threads can share."""

    def __init__(self, kept: int = 16):
        super().__init__(kept)
        self._lock = threading.Lock()

    def get(self, key, compute):
        with self._lock:
            return super().get(key, compute)


# One per worker process: the region maps certification needs, computed once
# per arm in each process (about 0.5 s each) instead of once per task. The
# cache never changes a result, only how soon it comes.
_WORKER_REGIONS = _LockedRegionCache()


def yaml_key(scenario_yaml: str) -> str:
    """The task key of a scenario's YAML text: 16 hex digits of its SHA-256."""
    return hashlib.sha256(scenario_yaml.encode("utf-8")).hexdigest()[:16]


def one_line(text: str) -> str:
    """The first line of a message, whitespace collapsed, at most MESSAGE_LIMIT characters."""
    lines = [line.strip() for line in str(text).strip().splitlines() if line.strip()]
    line = " ".join(lines[0].split()) if lines else ""
    return line if len(line) <= MESSAGE_LIMIT else line[: MESSAGE_LIMIT - 3] + "..."


def _number(value):
    if value is None:
        return None
    x = float(value)
    return x if math.isfinite(x) else None


def empty_row(task: str, outcome: Literal["refused", "error"], message: str) -> dict:
    """A row of a task that did not simulate (refused, error)."""
    row = {"task": task, **{column: None for column in RESULT_COLUMNS}}
    row.update(outcome=outcome, message=one_line(message))
    return row


def _stamp(row: dict, start: float) -> dict:
    row["task_seconds"] = time.perf_counter() - start
    row["finished_at"] = datetime.now(UTC).isoformat(timespec="microseconds")
    return row


# ``scenario_yaml`` has no annotation on purpose: run_task never raises, and a value that
# is not YAML text is its ``error`` row.
def run_task(scenario_yaml) -> dict:
    """Runs one scenario given as YAML text; returns its row (never raises for a scenario).

    The row holds ``task`` (the key of the YAML text), ``outcome`` (one of
    ROW_OUTCOMES), ``message`` (one line: how the run ended, the certification's
    refusal, or the exception's type and first line), ``stop_time_s`` (where
    a singularity or an integrator failure stopped the run), ``certified``
    (what certification said of the path: True, False, or None when skipped
    or refused), the SUMMARY_COLUMNS numbers of the run, ``task_seconds``
    (the whole task: reading, certifying, building, simulating) and
    ``finished_at`` (UTC, ISO 8601).
    """
    start = time.perf_counter()
    if not isinstance(scenario_yaml, str):
        return empty_row(
            "",
            "error",
            f"run_task needs a scenario's YAML text, got {type(scenario_yaml).__name__}",
        )
    task = yaml_key(scenario_yaml)
    try:
        result = run(scenario_from_yaml(scenario_yaml), cache=_WORKER_REGIONS)
    except CertificationRefused as refusal:
        return _stamp(empty_row(task, "refused", str(refusal)), start)
    except Exception as error:  # any failure of one task is its row, never the sweep's end
        text = one_line(str(error))
        message = f"{type(error).__name__}: {text}" if text else type(error).__name__
        return _stamp(empty_row(task, "error", message), start)
    summary = result.summary
    row = {
        "task": task,
        "outcome": result.outcome,
        "message": one_line(result.message),
        "stop_time_s": None if result.stop is None else _number(result.stop["time_s"]),
        "certified": None if result.certificate is None else bool(result.certificate.certified),
    }
    for column in SUMMARY_COLUMNS:
        row[column] = _number(summary.get(column))
    return _stamp(row, start)


def check_metric(metric: str) -> str:
    if metric not in METRICS:
        raise FreeswingError(
            f"--metric {metric!r} is not a column; use one of {', '.join(METRICS)}"
        )
    return metric


def metric_list(metric: str | Sequence[str]) -> list[str]:
    """``"a,b"`` or ``["a", "b"]`` -> checked metric names."""
    names = metric.split(",") if isinstance(metric, str) else list(metric)
    names = [check_metric(name.strip()) for name in names]
    if not names:
        raise FreeswingError("--metric needs at least one column name")
    for name in names:
        if names.count(name) > 1:
            raise FreeswingError(f"--metric {name} is given twice; name each column once")
    return names


check_arguments(globals())
