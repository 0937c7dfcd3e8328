"""Three studies beyond the paper, each a sweep of a shipped scenario (README, "Sweeps").

``STUDIES`` holds the small grid of each that ``freeswing reproduce`` runs
(77 tasks in all); the header of each shipped study file gives its full grid.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

from freeswing.diagrams.scenario import Scenario, dump_scenario, shipped_scenario
from freeswing.sweeps.runner import SweepResult, _DaskClient, run_sweep
from freeswing.sweeps.tasks import metric_list
from freeswing.sweeps.variations import describe, parse_vary, plot_keys
from freeswing.systems.arguments import check_arguments, is_number, shown
from freeswing.systems.dynamics import FreeswingError

# (shipped scenario and folder, --vary lists, --metric).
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


@dataclass(frozen=True)
class Study:
    """A finished study grid and what its folder needs.

    Attributes:
        base: the shipped scenario swept.
        result: the sweep's rows.
        description: keys, values and mode (``variations.describe``).
        metrics: the figure's metrics; keys: its plot keys.
        row: the headline numbers (tasks, outcomes, ranges over the completed rows).
    """

    base: Scenario
    result: SweepResult
    description: dict
    metrics: list
    keys: list
    row: dict

    @property
    def base_yaml(self) -> str:
        return dump_scenario(self.base)


def run_study(
    name: str, vary: Sequence[str], metric: str, *, client: _DaskClient | None, timings: bool = True
) -> Study:
    """A shipped study scenario's grid on a Dask ``client`` (None: in this process)."""
    started = time.perf_counter()
    base = shipped_scenario(name)
    variations = [parse_vary(text) for text in vary]
    metrics = metric_list(metric)
    result = run_sweep(base, variations, client=client)
    row = {"study": name, "tasks": len(result.tasks), "vary": list(vary)}
    row["outcomes"] = {k: n for k, n in result.counts().items() if n}
    completed = [r for r in result.rows if r["outcome"] == "completed"]
    row["completed_ranges"] = {}
    for column in metrics:
        values = [r[column] for r in completed if r[column] is not None]
        row["completed_ranges"][column] = [min(values), max(values)] if values else None
    if timings:
        row["wall_seconds"] = time.perf_counter() - started
    return Study(base, result, describe(base, variations), metrics, plot_keys(variations), row)


# The keys of a study's row (``Study.row``) that format_studies reads.
ROW_KEYS = ("study", "tasks", "outcomes", "completed_ranges")


def _check_row(row: dict) -> None:
    """A Study's row: its name, its task count, outcome -> count, column -> [low, high] or
    None (and wall_seconds, when there, a number)."""
    outcomes, ranges = row["outcomes"], row["completed_ranges"]
    good = (
        isinstance(row["study"], str)
        and isinstance(row["tasks"], int)
        and not isinstance(row["tasks"], bool)
        and isinstance(outcomes, dict)
        and all(isinstance(k, str) and isinstance(n, int) for k, n in outcomes.items())
        and isinstance(ranges, dict)
        and all(
            isinstance(k, str)
            and (
                v is None
                or (isinstance(v, list | tuple) and len(v) == 2 and all(map(is_number, v)))
            )
            for k, v in ranges.items()
        )
        and ("wall_seconds" not in row or is_number(row["wall_seconds"]))
    )
    if not good:
        raise FreeswingError(
            "format_studies(): each row must be a Study's row (study a name, tasks a count, "
            "outcomes a mapping of outcomes to counts, completed_ranges of columns to [low, "
            f"high] or None), got {shown(row)}"
        )


def format_studies(rows: list[dict]) -> str:
    """The studies' headline numbers, one line each (over the completed rows)."""
    for row in rows:
        missing = [key for key in ROW_KEYS if key not in row]
        if missing:
            raise FreeswingError(
                f"format_studies(): each row must be a Study's row (with {', '.join(ROW_KEYS)}), "
                f"got one without {', '.join(missing)}"
            )
    for row in rows:
        _check_row(row)
    lines = []
    for row in rows:
        counts = ", ".join(f"{n} {k}" for k, n in row["outcomes"].items())
        ranges = "; ".join(
            f"{column} {value[0]:.3g}..{value[1]:.3g}"
            for column, value in row["completed_ranges"].items()
            if value is not None
        )
        seconds = f" ({row['wall_seconds']:.1f} s)" if "wall_seconds" in row else ""
        lines.append(
            f"{row['study']:<18} {row['tasks']:>3} tasks{seconds}: {counts}; completed: {ranges}"
        )
    return "\n".join(lines)


check_arguments(globals())
