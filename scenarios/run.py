"""Run any scenario file: a typed YAML scenario, with optional --set overrides.

    freeswing run scenario.yaml --set path.radius=1.5 --set hold_time=2 --out out/run

The scenario (model, path, initial state, controller, simulator, certify
policy) is described in the README; `freeswing track --dump-scenario` prints
a complete one to start from. The run writes into --out, whole or not at all:
figure.png and figure.svg, data.npz and data.csv (the logged signals with
units), summary.json (its outcome and headline numbers), scenario.yaml (the
exact scenario run, to rerun it), diagram.svg when Graphviz is installed, and
animation.html with --animate.

SCENARIO is a file, or the name of a scenario shipped with freeswing
(figure7 ... figure10, acrobot, ur5_line, ur5_circle, study_...).

Exit codes: 0 completed; 2 bad input (nothing written); 3 the run was stopped
by a dynamic singularity, a guard's bound or the wall-clock budget, or lost
the path; 4 the integrator failed or the run stalled; 5 the operating system
refused; 130 interrupted (nothing written).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from freeswing.diagrams import visualization
from freeswing.diagrams.scenario import Scenario, dump_scenario, read_scenario, with_values
from freeswing.experiments.paper import scenario_title
from freeswing.runner import run as run_scenario
from freeswing.scenarios.common import adds_options, check_parsed, progress, progress_bar
from freeswing.scenarios.files import run_files
from freeswing.scenarios.output import OutputFolder
from freeswing.systems.arguments import check_arguments
from freeswing.systems.dynamics import FreeswingError

COMMAND = "run"
HELP = "run a scenario file (YAML), with optional --set KEY=VALUE overrides"

# Exit code of each outcome (README, "Outcomes and exit codes").
EXIT_CODES = {
    "completed": 0,
    "singularity": 3,
    "tracking_lost": 3,
    "limit": 3,
    "integrator_failure": 4,
    "stalled": 4,
}


@adds_options
def add_run_arguments(parser: argparse.ArgumentParser, default_out: str):
    """--set, --out, --quiet, --animate, --dump-scenario (run and track)."""
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a scenario field, KEY as --dump-scenario prints it (path.radius, "
        "initial.q0[2], controller.kp); VALUE in YAML. Repeatable.",
    )
    parser.add_argument(
        "--dump-scenario",
        action="store_true",
        help="print the scenario that would run, as YAML, and exit",
    )
    parser.add_argument(
        "--animate",
        action="store_true",
        help="also write animation.html: a Meshcat replay that plays offline in a browser",
    )
    parser.add_argument(
        "--out",
        default=default_out,
        metavar="DIR",
        help=f"folder the run is written to (replaced whole). Default: {default_out}",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress messages on stderr")


@adds_options
def add_arguments(parser: argparse.ArgumentParser):
    parser.add_argument(
        "scenario",
        metavar="SCENARIO.yaml",
        help="the scenario file, or a shipped scenario's name (figure9, ur5_circle, ...)",
    )
    add_run_arguments(parser, "out/run")


def apply_overrides(scenario: Scenario, settings: Sequence[str]) -> Scenario:
    """Applies ``--set KEY=VALUE`` strings, in order, checked once at the end."""
    items = []
    for setting in settings:
        key, sep, value = setting.partition("=")
        if not sep or not key.strip():
            raise FreeswingError(f"--set takes KEY=VALUE, got {setting!r}")
        items.append((key.strip(), value.strip()))
    return with_values(scenario, items) if items else scenario


def execute(
    args: argparse.Namespace, scenario: Scenario, *, command: str, title: str | None = None
) -> int:
    """Runs and writes one scenario (certified per its policy); returns its outcome's exit code.

    ``args`` holds the options of ``add_run_arguments`` (run's and track's)."""
    check_parsed(
        args, "execute", sys.modules[__name__], ("dump_scenario", "out", "animate", "quiet")
    )
    if args.dump_scenario:
        print(dump_scenario(scenario), end="")
        return 0
    out = OutputFolder(args.out, command)
    meshcat = visualization.make_recording_meshcat() if args.animate else None
    # The bar appears with the simulation's first progress call, after the diagram is
    # built: a scenario refused while building is its one sentence, nothing before it.
    bars = []

    def advance(t, duration):
        if not bars:
            bars.append(
                progress_bar(
                    round(scenario.duration, 6),
                    f"{command}: {scenario.name}",
                    quiet=args.quiet,
                    unit="s",
                )
            )
        bars[0].update(round(t - bars[0].n, 6))

    try:
        run = run_scenario(scenario, meshcat=meshcat, progress=advance)
        if bars:  # where the run ended
            advance(float(run.log.times[-1]), scenario.duration)
    finally:
        for bar in bars:
            bar.close()
    if run.certificate is not None and not run.certificate.certified:
        progress(args, f"{command}: warning: {run.certificate.message}")
    if args.animate and "animation.html" not in run.pictures:
        raise FreeswingError(f"{scenario.name}: no animation was recorded, so none is written")
    files = run_files(run, title or scenario_title(scenario), command)
    if "diagram.svg" not in files:
        progress(
            args, f"{command}: skipped diagram.svg (Graphviz `dot` is not installed, or it failed)"
        )
    for note in run.summary.get("notes", []):
        progress(args, f"{command}: note: {note}")
    written = out.write(files)
    s = run.summary
    error = s["max_tracking_error_m"]
    print(
        f"{scenario.name}: {run.outcome}; max error "
        f"{'n/a' if error is None else f'{error:.2e} m'}, "
        f"max |tau| {s['max_abs_torque_Nm']:.4g} N m, "
        f"{s['sim_seconds']:.2f} s simulated in {s['wall_seconds']:.2f} s -> {written}"
    )
    if run.outcome != "completed":
        print(f"freeswing: {run.outcome}: {run.message}", file=sys.stderr)
    return EXIT_CODES[run.outcome]


def run(args: argparse.Namespace) -> int:
    """``freeswing run``: ``args`` its parsed command line; returns the exit code."""
    check_parsed(args, "run", sys.modules[__name__])
    scenario = apply_overrides(read_scenario(args.scenario), args.set)
    return execute(args, scenario, command=COMMAND)


if __name__ == "__main__":
    from freeswing.scenarios.common import script_main

    sys.exit(script_main(sys.modules[__name__]))


check_arguments(globals())
