"""What the commands share: the parser, the errors as exit codes, arm and output options.

Each command module (run, track, regions, failure, sweep, reproduce) has
COMMAND, HELP, ``add_arguments(parser)`` and ``run(args) -> exit code``;
``freeswing.scenarios.cli`` gathers them under one ``freeswing`` command, and
``script_main`` runs one of them as a plain script (``python scenarios/track.py``).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
import types
import warnings
from collections.abc import Callable, Sequence
from typing import Literal

from freeswing.diagrams.arm import CASES, TABLES, ArmParameters, preset
from freeswing.signals import Terminated, ended_by
from freeswing.systems.arguments import check_arguments, check_number
from freeswing.systems.dynamics import FreeswingError


class Parser(argparse.ArgumentParser):
    """argparse, with its errors as one sentence (not a usage block before it)."""

    def error(self, message):
        self.exit(2, f"freeswing: error: {message} (see {self.prog} --help)\n")

    def _print_message(self, message, file=None):
        """--help and --version: a reader that went away is one sentence and exit 5
        (argparse's own says nothing and exits 0)."""
        try:
            if (file or sys.stdout) is None:  # standard output closed (`>&-`)
                raise BrokenPipeError
            (file or sys.stdout).write(message)
            (file or sys.stdout).flush()
        except BrokenPipeError:
            if file is not sys.stderr:
                sys.stdout = None
                with contextlib.suppress(OSError):
                    sys.stderr.write(
                        "freeswing: error: standard output's reader went away (broken pipe)\n"
                    )
            sys.exit(5)


def execute(command: Callable[[argparse.Namespace], int], args: argparse.Namespace) -> int:
    """Runs ``command(args)``; how it ends is its exit code, and at most one line on stderr.

    0-4 are the command's own (its run's outcome); 2 bad input (FreeswingError);
    5 the operating system refused (disk full, permission, broken pipe); 130
    interrupted (Ctrl-C); 143 terminated (SIGTERM).
    """
    # Overflow and NaN are caught by name (the controller, the guards, strict JSON);
    # numpy's RuntimeWarnings would only add lines of code to that one sentence.
    warnings.filterwarnings("ignore", category=RuntimeWarning)
    if sys.stdout is None:  # started with its standard output closed (`>&-`)
        print("freeswing: error: standard output is closed", file=sys.stderr)
        return 5
    try:
        return command(args)
    except FreeswingError as error:
        print(f"freeswing: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as error:  # Ctrl-C, or SIGTERM as Terminated
        line, code = ended_by(signal.SIGTERM if isinstance(error, Terminated) else signal.SIGINT)
        print(line, file=sys.stderr)
        return code
    except BrokenPipeError:
        # The reader of stdout went away (e.g. `| head`): nothing more on that stream, the
        # sentence on stderr (a folder the command wrote is whole: it was written first).
        sys.stdout = None
        with contextlib.suppress(OSError):
            print(
                "freeswing: error: standard output's reader went away (broken pipe)",
                file=sys.stderr,
            )
        return 5
    except OSError as error:
        where = f" ({error.filename})" if error.filename else ""
        print(f"freeswing: error: {error.strerror or error}{where}", file=sys.stderr)
        return 5


def add_command(commands: argparse._SubParsersAction, module: types.ModuleType) -> None:
    """Adds a command module's subparser to ``commands`` (argparse subparsers)."""
    sub = commands.add_parser(
        module.COMMAND,
        help=module.HELP,
        description=module.__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    module.add_arguments(sub)
    sub.set_defaults(run=module.run)


def script_main(
    module: types.ModuleType, argv: Sequence[str | os.PathLike | float] | None = None
) -> int:
    """Runs one command module as a plain script, with the CLI's errors and exit codes."""
    parser = Parser(
        prog=f"freeswing {module.COMMAND}",
        description=module.__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    module.add_arguments(parser)
    argv = sys.argv[1:] if argv is None else [str(a) for a in argv]
    args = parser.parse_args(argv)
    args.argv = [module.COMMAND, *argv]
    return execute(module.run, args)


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


def arm_from_arguments(
    args: argparse.Namespace, plane: Literal["horizontal", "vertical"] = "horizontal"
) -> ArmParameters:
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


def progress(args: argparse.Namespace, message: str):
    """One progress line on stderr, unless --quiet."""
    if not getattr(args, "quiet", False):
        print(message, file=sys.stderr, flush=True)


def progress_bar(total: float, label: str, *, quiet: bool = False, unit: str = "step"):
    """A tqdm progress bar on stderr (rate, ETA); silent with ``quiet``.

    On a terminal it is redrawn in place; in a log (CI, a pipe) it writes a
    line at most every 10 seconds.
    """
    check_number("progress_bar(): total", total, nonnegative=True)
    from tqdm import tqdm

    return tqdm(
        total=total,
        desc=label,
        unit=unit,
        disable=quiet,
        file=sys.stderr,
        mininterval=0.2 if sys.stderr.isatty() else 10.0,
        dynamic_ncols=True,
        # Seconds of simulated time are floats: print them rounded (4.27/5.00 s).
        bar_format=(
            "{desc}: {percentage:3.0f}%|{bar}| {n:.2f}/{total:.2f} s [{elapsed}<{remaining}]"
            if unit == "s"
            else None
        ),
    )


check_arguments(globals())
