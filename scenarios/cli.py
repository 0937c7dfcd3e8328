"""freeswing: Cartesian control of underactuated arms with free-swinging joints.

Reproduces and extends Shin & Lee, "Dynamic Control of Underactuated
Manipulators with Free-Swinging Passive Joints in Cartesian Space".
Each command writes a figure (PNG and SVG), its data (NPZ, CSV) and
summary.json into its --out folder, replaced whole at the end.

exit codes:
  0    completed
  2    bad input (one sentence on stderr, nothing written)
  3    the run was stopped by a dynamic singularity or a guard, or lost the path
  4    the integrator failed, or the run stalled
  5    the operating system refused (disk full, permission, broken pipe)
  130  interrupted (Ctrl-C; nothing written)
  143  terminated (SIGTERM; nothing written)
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

from freeswing.scenarios import failure, regions, reproduce, sweep, track
from freeswing.scenarios import run as run_command
from freeswing.scenarios.common import (
    Parser,
    add_command,
    command_text,
    execute,
    exit_code,
    parse,
)
from freeswing.systems.arguments import check_arguments

COMMANDS = (run_command, track, regions, failure, sweep, reproduce)


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("freeswing")
    except PackageNotFoundError:
        return "unknown"


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="freeswing",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"freeswing {_version()}")
    commands = parser.add_subparsers(
        dest="command", required=True, metavar="COMMAND", parser_class=Parser
    )
    for module in COMMANDS:
        add_command(commands, module)
    return parser


def main(argv: Sequence[str | os.PathLike | float] | None = None) -> int:
    """``freeswing COMMAND ...`` in this process; returns the exit code (see above).

    ``argv`` (default: ``sys.argv[1:]``) are the words of the command line: strings,
    paths, or numbers, each given as its text (``0.5`` is ``"0.5"``). Nothing raises
    SystemExit: --help and --version return 0, a usage error prints its one line and
    returns 2."""
    argv = sys.argv[1:] if argv is None else [command_text(a) for a in argv]
    parser = build_parser()
    names = {module.COMMAND for module in COMMANDS}
    if not any(word in names for word in argv):
        # argparse names a missing COMMAND before an unknown option: the option first.
        unknown = [w for w in argv if w.startswith("-") and w not in ("-h", "--help", "--version")]
        if unknown and not any(w in ("-h", "--help", "--version") for w in argv):
            try:
                parser.error(f"unrecognized arguments: {unknown[0]} (and no COMMAND)")
            except SystemExit as error:
                return exit_code(error)
    args = parse(parser, argv)
    if isinstance(args, int):  # --help, --version, or a usage error (its line said)
        return args
    args.argv = argv  # the command line itself, for a command that runs itself again
    return execute(args.run, args)


if __name__ == "__main__":
    sys.exit(main())


check_arguments(globals())
