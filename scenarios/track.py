"""Track the paper's straight line or circle with the Cartesian controller.

Section 5.2 of Shin & Lee: the 3-link arm of Table I with joint 3 passive
follows a quintic-timed straight line or circle, in the horizontal plane
(G = 0, Figures 7 and 8) or the vertical plane (Figures 9 and 10). The run
writes figure.png (a: snapshots of the arm, b: actual and desired path,
c: joint angles, d: control torques), data.npz, summary.json, diagram.svg
(when Graphviz is installed) and, with --animate, animation.html.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from freeswing.diagrams import visualization
from freeswing.diagrams.arm import (
    ArmParameters,
    forward_kinematics,
    hanging_configuration,
    make_arm_plant,
)
from freeswing.diagrams.closed_loop import (
    DEFAULT_ACCURACY,
    DEFAULT_INTEGRATOR,
    TrackingLog,
    build_tracking_diagram,
    simulate,
)
from freeswing.scenarios.common import (
    add_arm_arguments,
    add_output_arguments,
    arm_from_arguments,
    figure_writer,
    json_bytes,
    npz_writer,
    progress,
    write_outputs,
)
from freeswing.systems.controller import DEFAULT_KD, DEFAULT_KP
from freeswing.systems.dynamics import (
    DEFAULT_SINGULARITY_THRESHOLD,
    FreeswingError,
    actuation_partition,
    calc_decoupling_terms,
    calc_task_position,
    check_assumption_1,
    damping_schedule,
)
from freeswing.systems.trajectories import CartesianPathSource, paper_circle, paper_line

COMMAND = "track"
HELP = "track the paper's line or circle (Figures 7-10)"

PATHS = {"line": paper_line, "circle": paper_circle}

# Files a tracking run writes only when it can (dot installed) or is asked (--animate).
OPTIONAL_PICTURES = {"diagram.svg", "animation.html"}

# (path, plane) -> the paper's figure number and caption.
PAPER_FIGURES = {
    ("line", "horizontal"): (
        7,
        "Dynamic control results when G(q) = 0 and the desired trajectory is the "
        "straight line motion.",
    ),
    ("circle", "horizontal"): (
        8,
        "Dynamic control results when G(q) = 0 and the desired trajectory is the circular motion.",
    ),
    ("line", "vertical"): (
        9,
        "Dynamic control results when G(q) != 0 and the desired trajectory is the "
        "straight line motion.",
    ),
    ("circle", "vertical"): (
        10,
        "Dynamic control results when G(q) != 0 and the desired trajectory is the circular motion.",
    ),
}


@dataclass(frozen=True)
class TrackingRun:
    """A finished tracking run: its log, the actual tip path and the summary."""

    params: ArmParameters
    path: str
    log: TrackingLog
    tip: np.ndarray
    summary: dict
    # diagram.svg (when Graphviz is installed), animation.html (when animated)
    pictures: dict = field(default_factory=dict)


def tip_path(plant, end_effector, q: np.ndarray) -> np.ndarray:
    """Controlled coordinates of the end-effector at each logged configuration."""
    context = plant.CreateDefaultContext()
    tip = np.empty((len(q), end_effector.m))
    for k, q_k in enumerate(q):
        plant.SetPositions(context, q_k)
        tip[k] = calc_task_position(plant, context, end_effector)
    return tip


def damped_samples(plant, end_effector, q: np.ndarray, damping: float) -> np.ndarray:
    """Which logged configurations the damped inverse acted at (lambda > 0)."""
    if damping <= 0.0:
        return np.zeros(len(q), dtype=bool)
    context = plant.CreateDefaultContext()
    partition = actuation_partition(plant)
    damped = np.empty(len(q), dtype=bool)
    for k, q_k in enumerate(q):
        plant.SetPositions(context, q_k)
        D = calc_decoupling_terms(plant, context, end_effector, partition).D
        damped[k] = damping_schedule(D, damping) > 0.0
    return damped


def make_path(name: str) -> CartesianPathSource:
    """The paper's path called ``name`` ("line" or "circle")."""
    if name not in PATHS:
        raise FreeswingError(f"unknown path {name!r}: use 'line' or 'circle'")
    return PATHS[name]()


def run_tracking(
    params: ArmParameters,
    source: CartesianPathSource,
    *,
    name: str = "path",
    q0=None,
    kp=DEFAULT_KP,
    kd=DEFAULT_KD,
    singularity_threshold: float = DEFAULT_SINGULARITY_THRESHOLD,
    damping: float = 0.0,
    accuracy: float = DEFAULT_ACCURACY,
    settle_time: float = 0.0,
    certificate=None,
    animate: bool = False,
) -> TrackingRun:
    """Simulates one tracking scenario and returns its log and summary.

    Args:
        params: the arm.
        source: the desired path (2 coordinates, x and y); a Drake system
            belongs to one diagram, so pass a new source for each run.
        name: what the summary calls the path.
        q0: initial joint angles; default: the passive link hanging, the
            tip on the path's start point (PAPER-NOTES item 4).
        kp, kd, singularity_threshold, damping: controller settings.
        accuracy: the integrator's accuracy (error-controlled RK3).
        settle_time: seconds simulated after the path's end.
        certificate: the path certificate to record in the summary.
        animate: record the run with Meshcat and keep the replay page
            (``pictures["animation.html"]``); without it no Meshcat is made.
    """
    if q0 is None:
        q0 = hanging_configuration(params, source.start_point())
    meshcat = visualization.make_recording_meshcat() if animate else None
    tracking = build_tracking_diagram(
        params,
        source,
        kp=kp,
        kd=kd,
        singularity_threshold=singularity_threshold,
        damping=damping,
        meshcat=meshcat,
    )
    if meshcat is not None:
        visualization.start_replay(
            meshcat,
            tracking.visualizer,
            visualization.path_points_xy(source),
            reach=sum(params.lengths),
        )
    t_final = source.t_final + settle_time
    start = time.perf_counter()
    log = simulate(tracking, q0, t_final, accuracy=accuracy)
    wall = time.perf_counter() - start
    pictures = {}
    svg = visualization.diagram_svg(tracking.diagram)
    if svg is not None:
        pictures["diagram.svg"] = svg
    if meshcat is not None:
        html = visualization.finish_replay(meshcat, tracking.visualizer)
        pictures["animation.html"] = html.encode("utf-8")
    tip = tip_path(tracking.plant, tracking.arm.end_effector, log.q)
    damped = damped_samples(tracking.plant, tracking.arm.end_effector, log.q, damping)
    summary = tracking_summary(
        params, name, log, tip, wall, singularity_threshold, damping, accuracy
    )
    summary["damped_log_samples"] = int(np.count_nonzero(damped))
    if certificate is not None:
        summary["path_certified_nonsingular"] = bool(certificate.certified)
    summary["animated"] = meshcat is not None
    return TrackingRun(
        params=params, path=name, log=log, tip=tip, summary=summary, pictures=pictures
    )


def tracking_summary(
    params, path, log: TrackingLog, tip, wall_seconds, threshold, damping, accuracy
) -> dict:
    m = tip.shape[1]
    error = np.linalg.norm(tip - log.desired[:, :m], axis=1)
    q1_travel = np.abs(log.q[:, 0] - log.q[0, 0])
    min_measure = float(log.measure.min())
    summary = {
        "path": path,
        "plane": params.plane,
        "lengths_m": list(params.lengths),
        "masses_kg": list(params.masses),
        "passive_joints": list(params.passive),
        "max_tracking_error_m": float(error.max()),
        "final_tracking_error_m": float(error[-1]),
        "max_abs_torque_Nm": float(np.abs(log.actuation).max()),
        "max_abs_torque_per_actuator_Nm": np.abs(log.actuation).max(axis=0).tolist(),
        "min_singularity_measure": min_measure,
        "singularity_threshold": threshold,
        "singularity_margin": min_measure - threshold,
        "damping": damping,
        "q_initial": log.q[0].tolist(),
        "q_final": log.q[-1].tolist(),
        "q1_max_travel_turns": float(q1_travel.max() / (2 * np.pi)),
        "sim_seconds": float(log.times[-1]),
        "wall_seconds": float(wall_seconds),
        "realtime_ratio": float(log.times[-1] / wall_seconds) if wall_seconds > 0 else None,
        "logged_samples": int(len(log.times)),
        "integrator": DEFAULT_INTEGRATOR,
        "accuracy": accuracy,
    }
    return summary


def draw_tracking_figure(run: TrackingRun, title: str):
    """The paper's four-panel layout: (a) snapshots, (b) X-Y path, (c) q, (d) tau."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    log, params = run.log, run.params
    fig, axes = plt.subplots(2, 2, figsize=(11, 9), layout="constrained")
    ax = axes[0, 0]
    snapshots = np.linspace(0, len(log.times) - 1, 11).round().astype(int)
    for k, index in enumerate(snapshots):
        points = forward_kinematics(params, log.q[index])
        shade = 0.25 + 0.75 * k / (len(snapshots) - 1)
        for link in range(params.n):
            passive = (link + 1) in params.passive
            color = (0.95, 0.5, 0.1) if passive else (0.16, 0.45, 0.78)
            ax.plot(
                points[link : link + 2, 0],
                points[link : link + 2, 1],
                "-",
                color=color,
                alpha=shade,
                lw=2,
            )
        ax.plot(points[:-1, 0], points[:-1, 1], "o", color="k", ms=3, alpha=shade)
    ax.plot(log.desired[:, 0], log.desired[:, 1], "k--", lw=1)
    ax.plot(0, 0, "ks", ms=6)
    reach = 1.1 * np.abs(forward_kinematics(params, log.q[snapshots])).max()
    ax.set(
        xlim=(-reach, reach),
        ylim=(-reach, reach),
        aspect="equal",
        xlabel="X (m)",
        ylabel="Y (m)",
        title="(a) snapshots of the arm (passive link orange)",
    )
    ax = axes[0, 1]
    ax.plot(run.tip[:, 0], run.tip[:, 1], "-", label="actual", lw=2)
    ax.plot(log.desired[:, 0], log.desired[:, 1], "k--", label="desired", lw=1)
    ax.set(
        aspect="equal",
        xlabel="X (m)",
        ylabel="Y (m)",
        title=f"(b) end-effector path, max error {run.summary['max_tracking_error_m']:.1e} m",
    )
    ax.legend()
    ax = axes[1, 0]
    for j, style in zip(range(params.n), ["-", "--", "-.", ":"] * params.n):
        ax.plot(log.times, log.q[:, j], style, label=f"q{j + 1}")
    ax.set(xlabel="time (s)", ylabel="joint angle (rad)", title="(c) joint angles")
    ax.legend()
    ax = axes[1, 1]
    for j, (joint, style) in enumerate(zip(params.active, ["-", "--", "-.", ":"] * 4)):
        ax.plot(log.times, log.actuation[:, j], style, label=f"tau{joint}")
    ax.set(xlabel="time (s)", ylabel="torque (N m)", title="(d) control torques")
    ax.legend()
    for a in axes.flat:
        a.grid(True, alpha=0.3)
    fig.suptitle(title)
    return fig


def write_tracking_run(run: TrackingRun, out_dir, title: str):
    """Writes figure.png, data.npz, summary.json and the run's pictures (whole or not at all)."""
    log = run.log
    files = {
        "figure.png": figure_writer(draw_tracking_figure(run, title)),
        "data.npz": npz_writer(
            {
                "t": log.times,
                "q": log.q,
                "v": log.v,
                "actuation": log.actuation,
                "desired": log.desired,
                "tip": run.tip,
                "singularity_measure": log.measure,
            }
        ),
        "summary.json": json_bytes(run.summary),
    }
    files.update(run.pictures)
    written = write_outputs(out_dir, files)
    # A picture this run did not make must not be left from an earlier run.
    for name in OPTIONAL_PICTURES - run.pictures.keys():
        (written[0].parent / name).unlink(missing_ok=True)
    return written


def note_skipped_pictures(args, run: TrackingRun):
    """One line on stderr when diagram.svg could not be drawn."""
    if "diagram.svg" not in run.pictures:
        progress(args, "track: skipped diagram.svg (Graphviz `dot` is not installed, or it failed)")


def scenario_title(path: str, plane: str, params: ArmParameters) -> str:
    key = (path, plane)
    paper = params.passive == (3,) and params.lengths == (1.0, 1.0, 1.0)
    if key in PAPER_FIGURES and paper:
        number, caption = PAPER_FIGURES[key]
        return f"Fig. {number}. {caption}"
    return f"{path} in the {plane} plane, passive joint(s) {list(params.passive)}"


def add_arguments(parser):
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
        default=DEFAULT_ACCURACY,
        help=f"integrator accuracy. Default: {DEFAULT_ACCURACY:g}",
    )
    parser.add_argument(
        "--allow-semi-singular",
        action="store_true",
        help="simulate even when the path leaves the certified nonsingular region",
    )
    parser.add_argument(
        "--animate",
        action="store_true",
        help="also write animation.html: a Meshcat replay that plays offline in a browser",
    )
    add_output_arguments(parser, "out/track")


def certify_or_refuse(
    params,
    source,
    allow_semi_singular: bool,
    *,
    eps: float = DEFAULT_SINGULARITY_THRESHOLD,
    start_tip=None,
):
    """Certifies the path against the nonsingular region at ``eps`` (Section 4).

    With ``start_tip`` (the tip at an explicit initial configuration), the
    start point is certified too: the arm begins there, not on the path.
    Returns the path's certificate; raises FreeswingError naming the first
    point outside the region unless ``allow_semi_singular`` (an unreachable
    point is refused either way).
    """
    from freeswing.analysis.certify import certify_path, certify_source
    from freeswing.analysis.regions import region_map_for_arm

    regions = region_map_for_arm(params, eps=eps)
    certificates = [certify_source(regions, source)]
    if start_tip is not None:
        start = certify_path(regions, np.asarray(start_tip, dtype=float)[None, :], [0.0])
        certificates.insert(0, start)
    for certificate in certificates:
        if certificate.certified:
            continue
        if certificate.first_violation_region == "unreachable":
            raise FreeswingError(certificate.message)
        if not allow_semi_singular:
            raise FreeswingError(
                f"{certificate.message}; pass --allow-semi-singular to simulate anyway"
            )
    return certificates[-1]


def run(args) -> int:
    params = arm_from_arguments(args, plane=args.plane)
    if not np.isfinite(args.accuracy) or args.accuracy <= 0:
        raise FreeswingError(f"--accuracy must be positive, got {args.accuracy!r}")
    if not np.isfinite(args.eps) or args.eps <= 0:
        raise FreeswingError(f"--eps must be a positive threshold, got {args.eps!r}")
    source = make_path(args.path)
    plant, arm = make_arm_plant(params)
    check_assumption_1(actuation_partition(plant), arm.end_effector)
    q0, start_tip = None, None
    if args.q0 is not None:
        q0 = np.asarray(args.q0, dtype=float)
        if q0.shape != (params.n,) or not np.all(np.isfinite(q0)):
            raise FreeswingError(
                f"--q0 needs {params.n} finite joint angles, got {len(q0)}: {args.q0!r}"
            )
        start_tip = tip_path(plant, arm.end_effector, q0[None, :])[0]
    certificate = certify_or_refuse(
        params, source, args.allow_semi_singular, eps=args.eps, start_tip=start_tip
    )
    if q0 is None:
        q0 = hanging_configuration(params, source.start_point())
    progress(args, f"track: simulating the {args.path} in the {args.plane} plane ...")
    run_ = run_tracking(
        params,
        source,
        name=args.path,
        q0=q0,
        kp=args.kp,
        kd=args.kd,
        singularity_threshold=args.eps,
        damping=args.damping,
        accuracy=args.accuracy,
        certificate=certificate,
        animate=args.animate,
    )
    note_skipped_pictures(args, run_)
    written = write_tracking_run(run_, args.out, scenario_title(args.path, args.plane, params))
    s = run_.summary
    print(
        f"{args.path}/{args.plane}: max error {s['max_tracking_error_m']:.2e} m, "
        f"max |tau| {s['max_abs_torque_Nm']:.1f} N m, "
        f"min det(DD^T) {s['min_singularity_measure']:.3e}, "
        f"{s['sim_seconds']:.1f} s simulated in {s['wall_seconds']:.2f} s "
        f"-> {written[0].parent}"
    )
    return 0


if __name__ == "__main__":
    import sys

    from freeswing.scenarios.cli import main

    sys.exit(main([COMMAND, *sys.argv[1:]]))
