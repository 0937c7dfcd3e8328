"""What the scenario scripts share: arm options, output options, progress lines."""

from __future__ import annotations

import argparse
import sys

from freeswing.diagrams.arm import CASES, TABLES, ArmParameters, preset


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
        help=f"folder the figure, data and summary are written to (replaced whole). "
        f"Default: {default_out}",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress messages on stderr")


def progress(args, message: str):
    """One progress line on stderr, unless --quiet."""
    if not getattr(args, "quiet", False):
        print(message, file=sys.stderr, flush=True)


def progress_bar(total: int, label: str, *, quiet: bool = False, unit: str = "step"):
    """A tqdm progress bar on stderr (rate, ETA); silent with ``quiet``.

    On a terminal it is redrawn in place; in a log (CI, a pipe) it writes a
    line at most every 10 seconds.
    """
    from tqdm import tqdm

    return tqdm(
        total=total,
        desc=label,
        unit=unit,
        disable=quiet,
        file=sys.stderr,
        mininterval=0.2 if sys.stderr.isatty() else 10.0,
        dynamic_ncols=True,
    )
