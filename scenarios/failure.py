"""A joint fails mid-task: the four-way comparison that makes the paper's case.

    freeswing failure [SCENARIO.yaml] [--set KEY=VALUE] [--out DIR]
    freeswing failure --path line|circle --plane vertical --joint N --at T --detect observer

Four runs of one scenario whose `failure:` section names an actuator: (i) no
failure; (ii) the failure, and the all-actuated law keeps commanding the dead
motor; (iii) the failure, then the joint is braked and the rest of the arm
controlled (earlier work's approach); (iv) the failure, detected (told, or by a
generalized-momentum observer), and the underactuated law of Shin & Lee takes
over with the joint swinging freely. SCENARIO is a file or a shipped scenario's
name; without one, the flags build the paper's arm (Table I, fully actuated),
whose motor of joint --joint fails at --at seconds on the paper's line or
circle. Writes figure.png and figure.svg, data.npz, summary.json
(failure_time_s, detection_delay_s, switch_time_s and per variant
max_tracking_error_m, final_tracking_error_m, max_abs_torque_Nm and outcome)
and scenario.yaml (the switch variant; `freeswing run` reruns it).

Exit codes: 0 when the switched law completes; 2 bad input; 3 when it does not.
"""

import math
import sys

from freeswing.diagrams.closed_loop import check_failure
from freeswing.diagrams.models import make_model_plant
from freeswing.diagrams.scenario import read_scenario
from freeswing.experiments.failure import (
    PLANAR_NULL_SPACE_DAMPING,
    check_failed_arm,
    compare,
    planar_failure_scenario,
)
from freeswing.scenarios.common import progress, progress_bar
from freeswing.scenarios.files import comparison_files
from freeswing.scenarios.output import OutputFolder
from freeswing.scenarios.run import apply_overrides
from freeswing.systems.dynamics import FreeswingError

COMMAND = "failure"
HELP = "a joint fails mid-task: no failure, no switch, brake, switch (four-way comparison)"


def add_arguments(parser):
    parser.add_argument(
        "scenario",
        nargs="?",
        metavar="SCENARIO.yaml",
        help="a scenario with a failure: section (a file or a shipped name); default: the "
        "paper's arm built from the flags below",
    )
    planar = parser.add_argument_group("the paper's arm, without SCENARIO")
    planar.add_argument("--path", choices=("line", "circle"), default="line")
    planar.add_argument("--plane", choices=("horizontal", "vertical"), default="vertical")
    planar.add_argument(
        "--joint",
        type=int,
        default=3,
        metavar="N",
        help="the joint whose motor fails (1 = base). Default: 3",
    )
    planar.add_argument(
        "--at", type=float, default=2.0, metavar="T", help="failure time (s). Default: 2"
    )
    planar.add_argument(
        "--detect",
        choices=("told", "observer"),
        default="observer",
        help="how the controller learns of it. Default: observer",
    )
    planar.add_argument(
        "--null-space-damping",
        type=float,
        default=PLANAR_NULL_SPACE_DAMPING,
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
    parser.add_argument("--quiet", action="store_true", help="no progress messages on stderr")


def _scenario(args):
    if args.scenario is not None:
        scenario = apply_overrides(read_scenario(args.scenario), args.set)
        if scenario.failure is None:
            raise FreeswingError(
                f"the scenario {scenario.name!r} has no failure: section to compare"
            )
        return scenario, f"{scenario.failure.actuator} fails mid-task: {scenario.name}"
    if not math.isfinite(args.null_space_damping) or args.null_space_damping < 0:
        raise FreeswingError(
            f"--null-space-damping must be finite and >= 0, got {args.null_space_damping!r}"
        )
    scenario = planar_failure_scenario(
        args.path, args.plane, args.joint, args.at, args.detect, args.null_space_damping
    )
    title = (
        f"Joint {args.joint} fails mid-task: the {args.path} in the {args.plane} plane, Table I arm"
    )
    return apply_overrides(scenario, args.set), title


def run(args) -> int:
    out = OutputFolder(args.out, COMMAND)
    scenario, title = _scenario(args)
    handles = make_model_plant(scenario.model)
    check_failure(scenario.failure, handles.plant, handles.end_effector)
    progress(args, f"{COMMAND}: the failed arm's path: {check_failed_arm(scenario)}")
    with progress_bar(4, COMMAND, quiet=args.quiet) as bar:

        def advance(variant):
            bar.set_postfix_str(variant)
            if variant != "no_failure":
                bar.update()

        comparison = compare(scenario, progress=advance)
        bar.update()
    written = out.write(comparison_files(comparison, title, COMMAND))
    summary = comparison.summary
    for variant, entry in summary["variants"].items():
        print(
            f"{variant:>10}: {entry['outcome']:<18} max error "
            f"{entry['max_tracking_error_m']:.2e} m, final {entry['final_tracking_error_m']:.2e} m,"
            f" max |tau| {entry['max_abs_torque_Nm']:.3g} N m"
        )
    delay = summary["detection_delay_s"]
    delay_text = "none" if delay is None else f"{delay * 1e3:.1f} ms"
    print(f"failure: detection delay {delay_text} -> {written}")
    return 0 if summary["outcome"] == "completed" else 3


if __name__ == "__main__":
    from freeswing.scenarios.common import script_main

    sys.exit(script_main(sys.modules[__name__]))
