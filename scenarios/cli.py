"""freeswing: Cartesian control of underactuated arms with free-swinging joints.

Reproduces and extends Shin & Lee, "Dynamic Control of Underactuated
Manipulators with Free-Swinging Passive Joints in Cartesian Space".
Each command writes a figure (PNG), its data (NPZ) and summary.json.
"""

from __future__ import annotations

import argparse
import sys

from freeswing.scenarios import regions, reproduce, track
from freeswing.systems.dynamics import DynamicSingularityError, FreeswingError


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="freeswing",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in (track, regions, reproduce):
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
    try:
        return args.run(args)
    except (FreeswingError, DynamicSingularityError) as error:
        print(f"freeswing: error: {error}", file=sys.stderr)
        return 2
    except RuntimeError as error:  # e.g. the integrator giving up; one sentence all the same
        first_line = str(error).strip().splitlines()[0] if str(error).strip() else "unknown"
        print(f"freeswing: error: the simulation failed: {first_line}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("freeswing: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
