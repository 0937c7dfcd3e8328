"""The file formats of freeswing's outputs: strict JSON, CSV with units, NPZ, figures.

Each function returns the bytes of a file, or a writer ``write(stream)`` for
the large ones, so a folder can be written whole or not at all
(``freeswing.scenarios.output.OutputFolder``).
"""

from __future__ import annotations

import json
import math

import numpy as np


def strict_json(value):
    """``value`` with NaN and infinities as None, numpy as Python: strict JSON."""
    if isinstance(value, dict):
        return {str(k): strict_json(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [strict_json(v) for v in value]
    if isinstance(value, np.ndarray):
        return strict_json(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def json_bytes(summary: dict) -> bytes:
    """``summary`` as strict, indented JSON text."""
    return (json.dumps(strict_json(summary), indent=2, allow_nan=False) + "\n").encode()


def csv_bytes(columns: dict[str, np.ndarray]) -> bytes:
    """Named numeric columns (units in their names) as CSV, 10 significant digits."""
    names = list(columns)
    table = np.column_stack([np.asarray(columns[n], dtype=float) for n in names])
    lines = [",".join(names)]
    lines.extend(",".join(f"{x:.10g}" for x in row) for row in table)
    return ("\n".join(lines) + "\n").encode()


def runs_csv_bytes(tables: dict[str, dict[str, np.ndarray]]) -> bytes:
    """Several runs' columns as one CSV: a first column ``run`` naming each row's run.

    Columns a run lacks are empty in its rows; numbers have 10 significant
    digits, units in the column names as in ``csv_bytes``.
    """
    names = list(dict.fromkeys(name for columns in tables.values() for name in columns))
    lines = [",".join(["run", *names])]
    for label, columns in tables.items():
        arrays = [np.asarray(columns[n], dtype=float) if n in columns else None for n in names]
        rows = max(len(a) for a in arrays if a is not None)
        for k in range(rows):
            cells = [label]
            for a in arrays:
                cells.append("" if a is None or not math.isfinite(a[k]) else f"{a[k]:.10g}")
            lines.append(",".join(cells))
    return ("\n".join(lines) + "\n").encode()


def npz_writer(arrays: dict[str, np.ndarray]):
    """A writer of the arrays as one compressed NPZ file."""
    return lambda stream: np.savez_compressed(stream, **arrays)


def figure_writer(figure, fmt: str = "png", dpi: int = 150):
    """A writer of a matplotlib Figure (PNG at 150 dpi, or SVG), the same bytes each run."""

    def write(stream):
        import warnings

        import matplotlib

        metadata = {"Date": None} if fmt == "svg" else {"Software": None}
        # A fixed salt makes the SVG's element ids the same from run to run.
        with matplotlib.rc_context({"svg.hashsalt": "freeswing"}), warnings.catch_warnings():
            # A crowded figure (a region map with nothing under its threshold) keeps the
            # layout it had; that is not worth a warning on the command's stderr.
            warnings.filterwarnings("ignore", "constrained_layout not applied", UserWarning)
            # A scenario's name in a title may hold characters the font lacks (an emoji):
            # drawn as a box, which the figure shows; no warning per glyph.
            warnings.filterwarnings("ignore", "Glyph .* missing from", UserWarning)
            figure.savefig(stream, format=fmt, dpi=dpi, metadata=metadata)

    return write
