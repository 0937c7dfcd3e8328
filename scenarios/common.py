"""What the scenario scripts share: arm options, output writing, progress."""

from __future__ import annotations

import argparse
import io
import json
import os
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

from freeswing.diagrams.arm import CASES, TABLES, ArmParameters, preset
from freeswing.systems.dynamics import FreeswingError


def add_arm_arguments(parser: argparse.ArgumentParser, *, default_passive: int = 3):
    """--table, --passive, --lengths, --masses: the arm of a scenario."""
    group = parser.add_argument_group("arm")
    group.add_argument(
        "--table",
        default="I",
        type=str.upper,
        choices=sorted(TABLES),
        help="link parameters: the paper's Table II or III, or our Table I "
        "(three unit rods of 1 kg; the paper's values were lost). Default: I.",
    )
    group.add_argument(
        "--passive",
        type=int,
        default=default_passive,
        metavar="N",
        help=f"number (1 = base) of the passive joint. Default: {default_passive} "
        f"(paper's Case {next(c for c, j in CASES.items() if j == default_passive)}).",
    )
    group.add_argument(
        "--lengths",
        type=float,
        nargs="+",
        metavar="L",
        help="override the link lengths (m)",
    )
    group.add_argument(
        "--masses",
        type=float,
        nargs="+",
        metavar="M",
        help="override the link masses (kg)",
    )


def arm_from_arguments(args, plane: str = "horizontal") -> ArmParameters:
    return preset(
        args.table,
        passive=args.passive,
        plane=plane,
        lengths=args.lengths,
        masses=args.masses,
    )


def add_output_arguments(parser: argparse.ArgumentParser, default_out: str):
    parser.add_argument(
        "--out",
        default=default_out,
        metavar="DIR",
        help=f"folder the figure, data and summary are written to. Default: {default_out}",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress messages on stderr")


def progress(args, message: str):
    """One progress line on stderr, unless --quiet."""
    if not getattr(args, "quiet", False):
        print(message, file=sys.stderr, flush=True)


def _jsonable(value):
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    return value


def write_outputs(out_dir, files: dict[str, Callable[[io.BufferedWriter], None] | bytes]):
    """Writes every file whole or none of them.

    ``files`` maps a file name to its bytes or to a function that writes
    them into an open binary file. Each file is written to a temporary file
    in ``out_dir`` first; only when all are written are they renamed into
    place, so a failure leaves no partial file behind.
    """
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise FreeswingError(f"--out {str(out)!r} exists and is not a folder")
    out.mkdir(parents=True, exist_ok=True)
    staged = []
    try:
        for name, content in files.items():
            fd, tmp = tempfile.mkstemp(prefix=f".{name}.", dir=out)
            staged.append((tmp, out / name))
            with os.fdopen(fd, "wb") as stream:
                if isinstance(content, bytes):
                    stream.write(content)
                else:
                    content(stream)
    except BaseException:
        for tmp, _ in staged:
            Path(tmp).unlink(missing_ok=True)
        raise
    umask = os.umask(0)
    os.umask(umask)
    for tmp, final in staged:
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the usual mode
        os.replace(tmp, final)
    return [final for _, final in staged]


def json_bytes(summary: dict) -> bytes:
    return (json.dumps(_jsonable(summary), indent=2, sort_keys=False) + "\n").encode()


def npz_writer(arrays: dict[str, np.ndarray]):
    return lambda stream: np.savez_compressed(stream, **arrays)


def figure_writer(figure, dpi: int = 110):
    """Saves a matplotlib figure as PNG into a stream, then closes it."""

    def write(stream):
        import matplotlib.pyplot as plt

        figure.savefig(stream, format="png", dpi=dpi)
        plt.close(figure)

    return write
