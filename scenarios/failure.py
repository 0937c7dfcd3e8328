"""A joint fails mid-task: the four-way comparison that makes the paper's case.

The paper's arm (Table I), fully actuated, tracks its line or circle; at --at
seconds the motor of joint --joint fails (free swinging). Four runs: (i) no
failure; (ii) the failure, and the all-actuated law keeps commanding the dead
motor; (iii) the failure, then the joint is braked and the rest of the arm
controlled (earlier work's approach); (iv) the failure, detected (told, or by a
generalized-momentum observer), and the underactuated law of Shin & Lee takes
over with the joint swinging freely. Writes figure.png and figure.svg,
data.npz, summary.json (failure_time_s, detection_delay_s, switch_time_s and
per variant max_tracking_error_m, final_tracking_error_m, max_abs_torque_Nm
and outcome) and scenario.yaml (the switch variant; `freeswing run` reruns it).

Exit codes: 0 when the switched law completes; 2 bad input; 3 when it does not.
"""

import dataclasses

import numpy as np

from freeswing.analysis.certify import check_scenario
from freeswing.diagrams.fault_tolerant import VARIANTS, FailureSpec
from freeswing.diagrams.scenario import (
    CirclePath,
    LinePath,
    PlanarArmModel,
    Scenario,
    dump_scenario,
)
from freeswing.diagrams.tracking import run_tracking
from freeswing.scenarios.common import progress, progress_bar
from freeswing.scenarios.figures import draw_failure_figure
from freeswing.scenarios.output import (
    MARKER_KEY,
    OutputFolder,
    figure_writer,
    json_bytes,
    npz_writer,
)
from freeswing.scenarios.run import apply_overrides
from freeswing.systems.controller import ControllerConfig
from freeswing.systems.dynamics import FreeswingError

COMMAND = "failure"
HELP = "a joint fails mid-task: no failure, no switch, brake, switch (four-way comparison)"
DEFAULT_NULL_SPACE_DAMPING = 10.0
VARIANT_KEYS = ("max_tracking_error_m", "final_tracking_error_m", "max_abs_torque_Nm")


def add_arguments(parser):
    parser.add_argument("--path", choices=("line", "circle"), default="line")
    parser.add_argument("--plane", choices=("horizontal", "vertical"), default="vertical")
    parser.add_argument(
        "--joint",
        type=int,
        default=3,
        metavar="N",
        help="the joint whose motor fails (1 = base). Default: 3",
    )
    parser.add_argument(
        "--at", type=float, default=2.0, metavar="T", help="failure time (s). Default: 2"
    )
    parser.add_argument(
        "--detect",
        choices=("told", "observer"),
        default="observer",
        help="how the controller learns of it. Default: observer",
    )
    parser.add_argument(
        "--null-space-damping",
        type=float,
        default=DEFAULT_NULL_SPACE_DAMPING,
        metavar="K",
        help="damping of the self-motion while the arm is "
        f"redundant (N m s/rad). Default: {DEFAULT_NULL_SPACE_DAMPING:g}",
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


def failure_scenario(path: str, plane: str, joint: int, at: float, detect: str, k_null: float):
    """The switch variant of the comparison, as a scenario."""
    return Scenario(
        name=f"failure_{path}_{plane}_joint{joint}",
        model=PlanarArmModel(passive_joints=[], plane=plane),
        path=LinePath() if path == "line" else CirclePath(),
        controller=ControllerConfig(null_space_damping=k_null),
        failure=FailureSpec(actuator=f"motor{joint}", time=at, detection=detect),
        certify="skip",
    )


def check_failed_arm(scenario: Scenario) -> str:
    """The failed arm's certificate of the path (one sentence), refused when unreachable."""
    from freeswing.diagrams.models import make_model_plant

    handles = make_model_plant(scenario.model)
    plant = handles.plant
    actuator = plant.GetJointActuatorByName(scenario.failure.actuator)
    number = [j.name() for j in handles.arm.joints].index(actuator.joint().name()) + 1
    failed = dataclasses.replace(
        scenario,
        model=dataclasses.replace(scenario.model, passive_joints=[number]),
        failure=None,
        certify="record",
    )
    certificate = check_scenario(failed)
    return certificate.message


def comparison(scenario: Scenario, *, quiet: bool = True) -> tuple[dict, dict, dict]:
    """Runs the four variants; returns (runs, summary, arrays)."""
    failure = scenario.failure
    if not 0.0 <= failure.time < scenario.duration:
        raise FreeswingError(
            f"the failure time {failure.time:g} s is outside the run (0..{scenario.duration:g} s)"
        )
    runs = {}
    with progress_bar(len(VARIANTS), COMMAND, quiet=quiet) as bar:
        for variant in VARIANTS:
            bar.set_postfix_str(variant)
            runs[variant] = run_tracking(
                scenario=dataclasses.replace(
                    scenario,
                    name=f"{scenario.name}_{variant}",
                    failure=dataclasses.replace(failure, variant=variant),
                )
            )
            bar.update()
    switch = runs["switch"].summary["failure"]
    summary = {
        "scenario": scenario.name,
        "failed_actuator": failure.actuator,
        "failure_time_s": failure.time,
        "detection": failure.detection,
        "detection_delay_s": switch["detection_delay_s"],
        "switch_time_s": switch["switch_time_s"],
        "residual_peak_without_failure_Nm": runs["no_failure"]
        .summary["failure"]
        .get("residual_peak_before_failure_Nm"),
        "residual_threshold_Nm": failure.threshold,
        "variants": {},
    }
    arrays = {}
    for variant, run in runs.items():
        s = run.summary
        entry = {key: s[key] for key in VARIANT_KEYS}
        entry["outcome"], entry["message"] = run.outcome, run.message
        if variant == "switch" and switch["switch_time_s"] is not None:
            m = run.tip.shape[1]
            error = np.linalg.norm(run.tip - run.log.desired[:, :m], axis=1)
            later = run.log.times >= switch["switch_time_s"] + 0.5
            entry["max_error_from_0_5_s_after_switch_m"] = (
                float(error[later].max()) if later.any() else None
            )
        summary["variants"][variant] = entry
        if variant == "switch":  # the comparison's outcome is that of the paper's law
            summary["outcome"] = run.outcome
        arrays[f"{variant}_t"] = run.log.times
        arrays[f"{variant}_q"] = run.log.q
        arrays[f"{variant}_actuation"] = run.log.actuation
        arrays[f"{variant}_tip"] = run.tip
        arrays[f"{variant}_desired"] = run.log.desired
    return runs, summary, arrays


def comparison_files(scenario, runs, summary, arrays, title: str, command: str) -> dict:
    figure = draw_failure_figure(runs, title)
    return {
        "figure.png": figure_writer(figure, "png"),
        "figure.svg": figure_writer(figure, "svg"),
        "data.npz": npz_writer(arrays),
        "summary.json": json_bytes({MARKER_KEY: command, **summary}),
        "scenario.yaml": dump_scenario(scenario).encode(),
    }


def run(args) -> int:
    out = OutputFolder(args.out, COMMAND)
    if not np.isfinite(args.null_space_damping) or args.null_space_damping < 0:
        raise FreeswingError(
            f"--null-space-damping must be finite and >= 0, got {args.null_space_damping!r}"
        )
    scenario = failure_scenario(
        args.path, args.plane, args.joint, args.at, args.detect, args.null_space_damping
    )
    scenario = apply_overrides(scenario, args.set)
    from freeswing.diagrams.models import make_model_plant

    handles = make_model_plant(scenario.model)
    scenario.failure.check(handles.plant, handles.end_effector)
    progress(args, f"{COMMAND}: the failed arm's path: {check_failed_arm(scenario)}")
    runs, summary, arrays = comparison(scenario, quiet=args.quiet)
    title = (
        f"Joint {args.joint} fails mid-task: the {args.path} in the {args.plane} plane, Table I arm"
    )
    written = out.write(comparison_files(scenario, runs, summary, arrays, title, COMMAND))
    for variant, entry in summary["variants"].items():
        print(
            f"{variant:>10}: {entry['outcome']:<18} max error "
            f"{entry['max_tracking_error_m']:.2e} m, final {entry['final_tracking_error_m']:.2e} m,"
            f" max |tau| {entry['max_abs_torque_Nm']:.3g} N m"
        )
    print(f"failure: detection delay {summary['detection_delay_s']} s -> {written}")
    return 0 if summary["outcome"] == "completed" else 3


if __name__ == "__main__":
    import sys

    from freeswing.scenarios.cli import main

    sys.exit(main([COMMAND, *sys.argv[1:]]))
