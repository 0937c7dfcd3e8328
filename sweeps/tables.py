"""A sweep's rows as a table: pyarrow, written as Parquet and CSV.

The columns, in order: ``task`` (the key of the task's scenario YAML), one
column per varied key (named by the key, ``initial.passive_angle_deg``), then
``RESULT_COLUMNS`` (``outcome``, ``message``, ``stop_time_s``, ``certified``,
the summary.json numbers, ``task_seconds``, ``finished_at``). Rows are in the
sweep's task order, whatever order they finished in.
"""

from __future__ import annotations

import io

import pyarrow as pa
import pyarrow.csv as pa_csv
import pyarrow.parquet as pq

from freeswing.sweeps.tasks import RESULT_COLUMNS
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


def rows_table(rows: list[dict], variations) -> pa.Table:
    """The table of ``rows`` (each with ``task``, the varied keys and RESULT_COLUMNS)."""
    variations = list(variations)
    columns = {"task": pa.array([row["task"] for row in rows], type=pa.string())}
    for variation in variations:
        columns[variation.key] = _key_array(variation, [row[variation.key] for row in rows])
    for name in RESULT_COLUMNS:
        kind = RESULT_TYPES.get(name, pa.float64())
        columns[name] = pa.array([row.get(name) for row in rows], type=kind)
    return pa.table(columns)


def parquet_bytes(table: pa.Table) -> bytes:
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink, compression="zstd")
    return sink.getvalue().to_pybytes()


def table_csv_bytes(table: pa.Table) -> bytes:
    stream = io.BytesIO()
    pa_csv.write_csv(table, stream)
    return stream.getvalue()


def read_rows(filename) -> list[dict]:
    """The rows of a results.parquet a sweep wrote (for resuming)."""
    try:
        return pq.read_table(filename).to_pylist()
    except (OSError, pa.ArrowException) as error:
        raise FreeswingError(f"cannot read the sweep's table {str(filename)!r}: {error}") from None
