"""A sweep's rows as a table: pyarrow, written as Parquet and CSV.

The columns, in order: ``task`` (the key of the task's scenario YAML), one
column per varied key (named by the key, ``initial.passive_angle_deg``), then
``RESULT_COLUMNS`` (``outcome``, ``message``, ``stop_time_s``, ``certified``,
the summary.json numbers, ``task_seconds``, ``finished_at``). Rows are in the
sweep's task order, whatever order they finished in.
"""

from __future__ import annotations

import io
import os

import pyarrow as pa
import pyarrow.csv as pa_csv
import pyarrow.parquet as pq

from freeswing.sweeps.tasks import RESULT_COLUMNS
from freeswing.sweeps.variations import Variation, check_variations
from freeswing.systems.arguments import check_arguments
from freeswing.systems.dynamics import FreeswingError

RESULT_TYPES = {
    "outcome": pa.string(),
    "message": pa.string(),
    "certified": pa.bool_(),
    "finished_at": pa.string(),
}


def _key_array(variation, values) -> pa.Array:
    stored = [variation.column(v) for v in values]
    if variation.numeric:
        if all(isinstance(v, int) for v in variation.values):
            return pa.array(stored, type=pa.int64())
        return pa.array([float(v) for v in stored], type=pa.float64())
    try:
        return pa.array(stored)
    except (pa.ArrowInvalid, pa.ArrowTypeError):  # strings mixed with numbers
        return pa.array([str(v) for v in stored], type=pa.string())


def rows_table(rows: list[dict], variations: list[Variation]) -> pa.Table:
    """The table of ``rows`` (each with ``task``, the varied keys and RESULT_COLUMNS)."""
    variations = check_variations(variations, "rows_table")
    if isinstance(rows, str | bytes | dict) or not hasattr(rows, "__iter__"):
        raise FreeswingError(f"rows_table needs a list of rows (mappings), got {rows!r}")
    rows = list(rows)
    needed = ["task", *(v.key for v in variations)]
    for row in rows:
        missing = [k for k in needed if not isinstance(row, dict) or k not in row]
        if missing:
            raise FreeswingError(
                f"rows_table needs rows (mappings) with task and the varied keys; a row lacks "
                f"{', '.join(missing)}"
            )
    column = "task"
    try:
        columns = {"task": pa.array([row["task"] for row in rows], type=pa.string())}
        for variation in variations:
            column = variation.key
            columns[column] = _key_array(variation, [row[column] for row in rows])
        for column in RESULT_COLUMNS:
            kind = RESULT_TYPES.get(column, pa.float64())
            columns[column] = pa.array([row.get(column) for row in rows], type=kind)
    except (pa.ArrowInvalid, pa.ArrowTypeError, TypeError, ValueError) as error:
        reason = str(error).strip().splitlines()[0] if str(error).strip() else ""
        raise FreeswingError(
            f"rows_table: the column {column} cannot hold its values: {reason}"
        ) from None
    return pa.table(columns)


def parquet_bytes(table: pa.Table) -> bytes:
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink, compression="zstd")
    return sink.getvalue().to_pybytes()


def table_csv_bytes(table: pa.Table) -> bytes:
    stream = io.BytesIO()
    pa_csv.write_csv(table, stream)
    return stream.getvalue()


def read_rows(filename: str | os.PathLike) -> list[dict]:
    """The rows of a results.parquet a sweep wrote (for resuming)."""
    try:
        return pq.read_table(filename).to_pylist()
    except (OSError, pa.ArrowException) as error:
        raise FreeswingError(f"cannot read the sweep's table {str(filename)!r}: {error}") from None


check_arguments(globals())
