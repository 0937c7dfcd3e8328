"""Track the paper's straight line or circle with the Cartesian controller.

Section 5.2 of Shin & Lee: the 3-link arm of Table I with joint 3 passive
follows a quintic-timed straight line or circle, in the horizontal plane
(G = 0, Figures 7 and 8) or the vertical plane (Figures 9 and 10). The flags
build a scenario (`--dump-scenario` prints it as YAML, for `freeswing run`);
`--set KEY=VALUE` overrides any field of it. The run writes figure.png and
figure.svg (a: snapshots of the arm, b: actual and desired path, c: joint
angles, d: control torques), data.npz, data.csv, summary.json, scenario.yaml,
diagram.svg (when Graphviz is installed) and, with --animate, animation.html.

Exit codes: 0 completed; 2 bad input; 3 stopped by a dynamic singularity, a
guard's bound or the wall-clock budget, or lost the path; 4 integrator failure
or a stalled run; 5 the operating system refused; 130 interrupted.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

from freeswing.diagrams.arm import ArmParameters
from freeswing.diagrams.scenario import (
    CirclePath,
    InitialState,
    LinePath,
    PlanarArmModel,
    Scenario,
    SimulatorSettings,
    scenario_controller,
)
from freeswing.experiments.paper import paper_figure_number, scenario_title
from freeswing.scenarios.common import (
    add_arm_arguments,
    adds_options,
    arm_from_arguments,
    check_parsed,
)
from freeswing.scenarios.run import add_run_arguments, apply_overrides, execute
from freeswing.systems.arguments import check_arguments
from freeswing.systems.controller import DEFAULT_KD, DEFAULT_KP
from freeswing.systems.dynamics import DEFAULT_SINGULARITY_THRESHOLD, FreeswingError

COMMAND = "track"
HELP = "track the paper's line or circle (Figures 7-10)"

PATHS = {"line": LinePath, "circle": CirclePath}


def planar_model(params: ArmParameters) -> PlanarArmModel:
    return PlanarArmModel(
        lengths=list(params.lengths),
        masses=list(params.masses),
        passive_joints=list(params.passive),
        plane=params.plane,
        damping=float(params.damping[0]) if len(set(params.damping)) == 1 else 0.0,
    )


@adds_options
def add_arguments(parser: argparse.ArgumentParser):
    parser.add_argument("--path", choices=sorted(PATHS), default="line")
    parser.add_argument(
        "--plane",
        choices=("horizontal", "vertical"),
        default="horizontal",
        help="horizontal: G(q) = 0; vertical: gravity along -y. Default: horizontal.",
    )
    add_arm_arguments(parser)
    parser.add_argument(
        "--q0",
        type=float,
        nargs="+",
        metavar="RAD",
        help="initial joint angles; default: the passive link hanging, elbow up",
    )
    parser.add_argument("--kp", type=float, default=DEFAULT_KP, help="default: 1000")
    parser.add_argument("--kd", type=float, default=DEFAULT_KD, help="default: 2 sqrt(1000)")
    parser.add_argument(
        "--eps",
        type=float,
        default=DEFAULT_SINGULARITY_THRESHOLD,
        help="singularity threshold on det(D D^T). Default: 1e-7 (paper).",
    )
    parser.add_argument(
        "--damping",
        type=float,
        default=0.0,
        help="largest damping of a damped pseudoinverse that takes over smoothly where "
        "the smallest singular value of D falls below it, instead of stopping at a "
        "singularity. Default: 0 (stop)",
    )
    parser.add_argument(
        "--accuracy",
        type=float,
        default=SimulatorSettings().accuracy,
        help=f"integrator accuracy. Default: {SimulatorSettings().accuracy:g}",
    )
    parser.add_argument(
        "--hold", type=float, default=0.0, metavar="S", help="seconds simulated after the path"
    )
    parser.add_argument(
        "--allow-semi-singular",
        action="store_true",
        help="simulate even when the path leaves the certified nonsingular region",
    )
    add_run_arguments(parser, "out/track")


def scenario_from_arguments(args: argparse.Namespace) -> Scenario:
    """The scenario the flags describe (then --set overrides): ``args`` the parsed
    command line of freeswing track."""
    check_parsed(args, "scenario_from_arguments", sys.modules[__name__])
    params = arm_from_arguments(args, plane=args.plane)
    if args.q0 is not None and len(args.q0) != params.n:
        raise FreeswingError(
            f"--q0 needs {params.n} finite joint angles, got {len(args.q0)}: {args.q0!r}"
        )
    if not args.accuracy > 0:
        raise FreeswingError(f"--accuracy must be positive, got {args.accuracy!r}")
    if not args.eps > 0:
        raise FreeswingError(f"--eps must be a positive threshold, got {args.eps!r}")
    scenario = Scenario(
        name=f"{args.path}_{args.plane}",
        model=planar_model(params),
        path=PATHS[args.path](),
        hold_time=args.hold,
        initial=InitialState(q0=list(args.q0 or [])),
        controller=scenario_controller(
            kp=[args.kp], kd=[args.kd], singularity_threshold=args.eps, damping=args.damping
        ),
        simulator=SimulatorSettings(accuracy=args.accuracy),
        certify="record" if args.allow_semi_singular else "refuse",
    )
    number = paper_figure_number(scenario)
    if number is not None:
        scenario = dataclasses.replace(scenario, name=f"figure{number}")
    return apply_overrides(scenario, args.set)


def run(args: argparse.Namespace) -> int:
    """``freeswing track``: ``args`` its parsed command line; returns the exit code."""
    check_parsed(args, "run", sys.modules[__name__])
    scenario = scenario_from_arguments(args)
    return execute(args, scenario, command=COMMAND, title=scenario_title(scenario))


if __name__ == "__main__":
    from freeswing.scenarios.common import script_main

    sys.exit(script_main(sys.modules[__name__]))


check_arguments(globals())
