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
"""

from __future__ import annotations

import argparse
import sys
import warnings

from freeswing.scenarios import failure, regions, reproduce, sweep, track
from freeswing.scenarios import run as run_command
from freeswing.systems.dynamics import FreeswingError


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("freeswing")
    except PackageNotFoundError:
        return "unknown"


class _Parser(argparse.ArgumentParser):
    """argparse, with its errors as one sentence (not a usage block before it)."""

    def error(self, message):
        self.exit(2, f"freeswing: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="freeswing",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"freeswing {_version()}")
    commands = parser.add_subparsers(
        dest="command", required=True, metavar="COMMAND", parser_class=_Parser
    )
    for module in (run_command, track, regions, failure, sweep, reproduce):
        sub = commands.add_parser(
            module.COMMAND,
            help=module.HELP,
            description=module.__doc__,
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
        module.add_arguments(sub)
        sub.set_defaults(run=module.run)
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    # Overflow and NaN are caught by name (the controller, the guards, strict JSON);
    # numpy's RuntimeWarnings would only add lines of code to that one sentence.
    warnings.filterwarnings("ignore", category=RuntimeWarning)
    try:
        return args.run(args)
    except FreeswingError as error:
        print(f"freeswing: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("freeswing: interrupted; nothing was written", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader went away (e.g. `| head`): say nothing more on that stream.
        sys.stdout = None
        return 5
    except OSError as error:
        where = f" ({error.filename})" if error.filename else ""
        print(f"freeswing: error: {error.strerror or error}{where}", file=sys.stderr)
        return 5


if __name__ == "__main__":
    sys.exit(main())
