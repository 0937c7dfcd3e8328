"""Sweeps: families of tracking runs on Dask, one task per scenario.

``parse_vary("path.radius=0.5:1.5:5")`` -> a Variation; ``expand(base, variations)``
-> the tasks (the base scenario with each combination of values set);
``run_task(scenario_yaml)`` -> one row (what a worker runs; it never raises for a
scenario); ``run_sweep(base, variations, ...)`` runs the tasks on a LocalCluster,
a scheduler address or in this process and returns the rows; ``rows_table``,
``parquet_bytes`` and ``table_csv_bytes`` make them a table; ``draw_sweep_figure``
draws a metric over the varied keys (``freeswing.plots.sweeps``).
"""

from freeswing.sweeps.runner import SweepInterrupted, SweepResult, run_sweep
from freeswing.sweeps.tables import parquet_bytes, read_rows, rows_table, table_csv_bytes
from freeswing.sweeps.tasks import RESULT_COLUMNS, ROW_OUTCOMES, SUMMARY_COLUMNS, run_task
from freeswing.sweeps.variations import Task, Variation, describe, expand, parse_vary, task_key

__all__ = [
    "ROW_OUTCOMES",
    "RESULT_COLUMNS",
    "SUMMARY_COLUMNS",
    "SweepInterrupted",
    "SweepResult",
    "Task",
    "Variation",
    "describe",
    "expand",
    "parquet_bytes",
    "parse_vary",
    "read_rows",
    "rows_table",
    "run_sweep",
    "run_task",
    "table_csv_bytes",
    "task_key",
]
