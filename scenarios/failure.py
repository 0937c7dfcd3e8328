"""A joint fails mid-task: the four-way comparison that makes the paper's case.

    freeswing failure [SCENARIO.yaml] [--set KEY=VALUE] [--out DIR]
    freeswing failure --path line|circle --plane vertical --joint N --at T --detect observer

Four runs of one scenario whose `failure:` section names an actuator: (i) no
failure; (ii) the failure, and the all-actuated law keeps commanding the dead
motor; (iii) the failure, then the joint is braked and the rest of the arm
controlled (earlier work's approach); (iv) the failure, detected (told, or by a
generalized-momentum observer), and the underactuated law of Shin & Lee takes
over with the joint swinging freely. SCENARIO is a file or a shipped scenario's
name (panda_failure, ur5_failure: real arms); without one, the flags build the
paper's arm (Table I, fully actuated), whose motor of joint --joint fails at
--at seconds on the paper's line or circle. Any model works: the actuator is
one of the model's (an unknown one is refused, listing them).

A sampled scenario (controller.period > 0, a robot's real loop) also runs the
switch at the continuous law, 1 kHz and 500 Hz, and the run without failure
with the controller's masses off by -5 % and +5 % (does the observer stay
quiet?); --quick leaves those out.

Writes figure.png and figure.svg, data.npz, data.csv, summary.json
(failure_time_s, detection_delay_s, switch_time_s, detected_actuator,
false_alarm, and per variant max_tracking_error_m, final_tracking_error_m,
max_abs_torque_Nm, the orientation errors of a pointing or pose task and the
outcome; rates and model_errors when run) and scenario.yaml (the switch
variant; `freeswing run` reruns it); with --animate, animation.html, the
switch variant's replay with the failed joint marked from the failure on.

Exit codes: 0 when the switched law completes; 2 bad input; 3 when it does not.
"""

import argparse
import math
import sys

from freeswing.diagrams.closed_loop import check_failure
from freeswing.diagrams.models import make_model_plant
from freeswing.diagrams.scenario import read_scenario
from freeswing.experiments.failure import (
    MASS_ERRORS,
    PLANAR_NULL_SPACE_DAMPING,
    RATES,
    check_comparable,
    check_failed_arm,
    compare,
    planar_failure_scenario,
)
from freeswing.scenarios.common import adds_options, check_parsed, progress, progress_bar
from freeswing.scenarios.files import comparison_files
from freeswing.scenarios.output import OutputFolder
from freeswing.scenarios.run import apply_overrides
from freeswing.systems.arguments import check_arguments, unchecked
from freeswing.systems.dynamics import FreeswingError

COMMAND = "failure"
HELP = "a joint fails mid-task: no failure, no switch, brake, switch (four-way comparison)"


@adds_options
def add_arguments(parser: argparse.ArgumentParser):
    parser.add_argument(
        "scenario",
        nargs="?",
        metavar="SCENARIO.yaml",
        help="a scenario with a failure: section (a file or a shipped name); default: the "
        "paper's arm built from the flags below",
    )
    planar = parser.add_argument_group("the paper's arm, without SCENARIO")
    # Defaults None: filled in by _planar_scenario, so a flag given beside SCENARIO is seen.
    planar.add_argument("--path", choices=("line", "circle"), help="Default: line")
    planar.add_argument("--plane", choices=("horizontal", "vertical"), help="Default: vertical")
    planar.add_argument(
        "--joint",
        type=int,
        metavar="N",
        help="the joint whose motor fails (1 = base). Default: 3",
    )
    planar.add_argument("--at", type=float, metavar="T", help="failure time (s). Default: 2")
    planar.add_argument(
        "--detect",
        choices=("told", "observer"),
        help="how the controller learns of it. Default: observer",
    )
    planar.add_argument(
        "--null-space-damping",
        type=float,
        metavar="K",
        help="damping of the self-motion while the arm is "
        f"redundant (N m s/rad). Default: {PLANAR_NULL_SPACE_DAMPING:g}",
    )
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a field of the scenario (as --dump-scenario of track)",
    )
    parser.add_argument(
        "--out",
        default="out/failure",
        metavar="DIR",
        help="folder the comparison is written to. Default: out/failure",
    )
    parser.add_argument(
        "--quick",
        action="store_true",
        help="only the four variants (a sampled scenario also compares rates and model error)",
    )
    parser.add_argument(
        "--animate",
        action="store_true",
        help="also write animation.html: the switch variant's Meshcat replay, offline",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress messages on stderr")


# The planar flags' defaults (the paper's arm, Table I, joint 3 failing at 2 s).
PLANAR_DEFAULTS = {
    "path": "line",
    "plane": "vertical",
    "joint": 3,
    "at": 2.0,
    "detect": "observer",
    "null_space_damping": PLANAR_NULL_SPACE_DAMPING,
}


def _scenario(args):
    if args.scenario is not None:
        given = [name for name in PLANAR_DEFAULTS if getattr(args, name) is not None]
        if given:
            flags = ", ".join("--" + name.replace("_", "-") for name in given)
            raise FreeswingError(
                f"{flags} describe{'s' if len(given) == 1 else ''} the paper's arm and "
                f"appl{'ies' if len(given) == 1 else 'y'} only without SCENARIO; with "
                f"{args.scenario!r} use --set (failure.actuator, failure.time, "
                "failure.detection, ...)"
            )
        scenario, title = apply_overrides(read_scenario(args.scenario), args.set), None
    else:
        scenario, title = _planar_scenario(args)
    if scenario.failure is None:  # a file without one, or --set failure=null
        raise FreeswingError(f"the scenario {scenario.name!r} has no failure: section to compare")
    return scenario, title or f"{scenario.failure.actuator} fails mid-task: {scenario.name}"


def _planar_scenario(args):
    """The paper's arm from the planar flags (--path --plane --joint --at), overridden."""
    args = argparse.Namespace(**vars(args))
    for name, default in PLANAR_DEFAULTS.items():
        if getattr(args, name, None) is None:
            setattr(args, name, default)
    if not math.isfinite(args.null_space_damping) or args.null_space_damping < 0:
        raise FreeswingError(
            f"--null-space-damping must be finite and >= 0, got {args.null_space_damping!r}"
        )
    # unchecked: --set may give the arm more links, and so a joint --joint names.
    scenario = unchecked(planar_failure_scenario)(
        args.path, args.plane, args.joint, args.at, args.detect, args.null_space_damping
    )
    title = (
        f"Joint {args.joint} fails mid-task: the {args.path} in the {args.plane} plane, Table I arm"
    )
    return apply_overrides(scenario, args.set), title


def run(args: argparse.Namespace) -> int:
    """``freeswing failure``: ``args`` its parsed command line; returns the exit code."""
    check_parsed(args, "run", sys.modules[__name__])
    out = OutputFolder(args.out, COMMAND)
    scenario, title = _scenario(args)
    check_comparable(scenario)  # before the progress bar: a refusal is its one line
    handles = make_model_plant(scenario.model)
    check_failure(scenario.failure, handles.plant, handles.end_effector)
    if scenario.certify != "skip":
        progress(args, f"{COMMAND}: the failed arm's path: {check_failed_arm(scenario)}")
    sampled = scenario.controller.period > 0.0 and not args.quick
    rates = RATES if sampled else None
    mass_errors = MASS_ERRORS if sampled else ()
    total = 4 + (len(rates) + len(mass_errors) if sampled else 0)
    meshcat = None
    if args.animate:
        from freeswing.diagrams.visualization import make_recording_meshcat

        meshcat = make_recording_meshcat()
    with progress_bar(total, COMMAND, quiet=args.quiet) as bar:

        def advance(variant):
            bar.set_postfix_str(variant)
            if variant != "no_failure":
                bar.update()

        comparison = compare(
            scenario, progress=advance, rates=rates, mass_errors=mass_errors, meshcat=meshcat
        )
        bar.update(total - bar.n)
    files = comparison_files(comparison, title, COMMAND)
    if args.animate and "animation.html" not in files:
        notes = comparison.runs["switch"].summary.get("notes") or ["no SceneGraph"]
        progress(args, f"{COMMAND}: no animation.html: {notes[-1]}")
    written = out.write(files)
    summary = comparison.summary
    for variant, entry in summary["variants"].items():
        print(f"{variant:>10}: {_line(entry)}")
    for label, entry in summary.get("rates", {}).items():
        print(f"{'switch':>10} at {label}: {_line(entry)}")
    for label, entry in summary.get("model_errors", {}).items():
        print(
            f"{'healthy':>10}, {label}: residual peak "
            f"{entry['residual_peak_fraction_of_threshold']:.2f} of its threshold, "
            f"{'a false alarm' if entry['false_alarm'] else 'no false alarm'}"
        )
    delay = summary["detection_delay_s"]
    delay_text = "none" if delay is None else f"{delay * 1e3:.1f} ms"
    print(
        f"failure: {scenario.failure.actuator} at {scenario.failure.time:g} s; detected "
        f"{summary['detected_actuator'] or 'nothing'} after {delay_text}"
        f"{', after a false alarm' if summary['false_alarm'] else ''} -> {written}"
    )
    return 0 if summary["outcome"] == "completed" else 3


def _line(entry: dict) -> str:
    """One variant's outcome and errors on one line."""
    text = (
        f"{entry['outcome']:<14} error max {entry['max_tracking_error_m']:.2e} m, final "
        f"{entry['final_tracking_error_m']:.2e} m"
    )
    if "final_orientation_error_rad" in entry:
        text += (
            f"; orientation max {entry['max_orientation_error_rad']:.2e} rad, final "
            f"{entry['final_orientation_error_rad']:.2e} rad"
        )
    ratio = entry.get("max_torque_to_rating")
    torque = (
        f"{ratio:.2f} of its rating"
        if ratio is not None
        else f"{entry['max_abs_torque_Nm']:.3g} N m"
    )
    return f"{text}; max |tau| {torque}"


if __name__ == "__main__":
    from freeswing.scenarios.common import script_main

    sys.exit(script_main(sys.modules[__name__]))


check_arguments(globals())
