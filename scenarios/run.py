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

import dataclasses
import sys

import numpy as np

from freeswing.analysis.certify import check_scenario
from freeswing.diagrams import visualization
from freeswing.diagrams.scenario import (
    CirclePath,
    LinePath,
    PlanarArmModel,
    Scenario,
    dump_scenario,
    load_scenario,
    with_values,
)
from freeswing.diagrams.tracking import TrackingRun, run_tracking
from freeswing.scenarios.common import progress, progress_bar
from freeswing.scenarios.figures import draw_tracking_figure
from freeswing.scenarios.output import (
    MARKER_KEY,
    OutputFolder,
    figure_writer,
    json_bytes,
    npz_writer,
)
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


def paper_scenario(path: str, plane: str) -> Scenario:
    """The scenario of one of the paper's Figures 7-10."""
    number, _ = PAPER_FIGURES[(path, plane)]
    return Scenario(
        name=f"figure{number}",
        model=PlanarArmModel(plane=plane),
        path=(LinePath() if path == "line" else CirclePath()),
    )


def same_run(a: Scenario, b: Scenario) -> bool:
    """Equal but for the name."""
    return dataclasses.replace(a, name="-") == dataclasses.replace(b, name="-")


def scenario_title(scenario: Scenario) -> str:
    """The paper's caption for its own scenarios, else the scenario's name."""
    for (path, plane), (number, caption) in PAPER_FIGURES.items():
        if same_run(scenario, paper_scenario(path, plane)):
            return f"Fig. {number}. {caption}"
    return scenario.name


def add_run_arguments(parser, default_out: str):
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


def add_arguments(parser):
    parser.add_argument(
        "scenario",
        metavar="SCENARIO.yaml",
        help="the scenario file, or a shipped scenario's name (figure9, ur5_circle, ...)",
    )
    add_run_arguments(parser, "out/run")


def apply_overrides(scenario, settings):
    """Applies ``--set KEY=VALUE`` strings, in order, checked once at the end."""
    items = []
    for setting in settings:
        key, sep, value = setting.partition("=")
        if not sep or not key.strip():
            raise FreeswingError(f"--set takes KEY=VALUE, got {setting!r}")
        items.append((key.strip(), value.strip()))
    return with_values(scenario, items) if items else scenario


def data_columns(run: TrackingRun) -> dict[str, np.ndarray]:
    """The logged signals as named columns with their units."""
    log, summary = run.log, run.summary
    columns = {"t_s": log.times}
    for j, name in enumerate(summary["joint_names"]):
        columns[f"q_{name}_rad"] = log.q[:, j]
    for j, name in enumerate(summary["joint_names"]):
        columns[f"v_{name}_rad_per_s"] = log.v[:, j]
    for j, name in enumerate(summary["actuator_names"]):
        columns[f"tau_{name}_Nm"] = log.actuation[:, j]
    axes = summary["controlled_axes"]
    m = len(axes)
    for k, axis in enumerate(axes):
        columns[f"desired_{axis}_m"] = log.desired[:, k]
        columns[f"desired_{axis}dot_m_per_s"] = log.desired[:, m + k]
        columns[f"tip_{axis}_m"] = run.tip[:, k]
    columns["det_DDt"] = log.measure
    return columns


def csv_bytes(columns: dict[str, np.ndarray]) -> bytes:
    names = list(columns)
    table = np.column_stack([np.asarray(columns[n], dtype=float) for n in names])
    lines = [",".join(names)]
    lines.extend(",".join(f"{x:.10g}" for x in row) for row in table)
    return ("\n".join(lines) + "\n").encode()


def run_files(run: TrackingRun, title: str, command: str, torque_range=None) -> dict:
    """Every file of a tracking run's folder, name -> bytes or writer."""
    figure = draw_tracking_figure(run, title, torque_range=torque_range)
    columns = data_columns(run)
    summary = {MARKER_KEY: command, **run.summary}
    files = {
        "figure.png": figure_writer(figure, "png"),
        "figure.svg": figure_writer(figure, "svg"),
        "data.npz": npz_writer(
            {
                "t": run.log.times,
                "q": run.log.q,
                "v": run.log.v,
                "actuation": run.log.actuation,
                "commanded": run.log.commanded,
                "desired": run.log.desired,
                "tip": run.tip,
                "singularity_measure": run.log.measure,
            }
        ),
        "data.csv": csv_bytes(columns),
        "summary.json": json_bytes(summary),
        "scenario.yaml": dump_scenario(run.scenario).encode(),
    }
    svg = visualization.diagram_svg(run.diagram) if run.diagram is not None else None
    if svg is not None:
        files["diagram.svg"] = svg
    files.update(run.pictures)
    return files


def execute(args, scenario, *, command: str, title: str | None = None, cache=None) -> int:
    """Certifies, runs and writes one scenario; returns the exit code of its outcome."""
    if args.dump_scenario:
        print(dump_scenario(scenario), end="")
        return 0
    out = OutputFolder(args.out, command)
    certificate = check_scenario(scenario, cache=cache)
    if certificate is not None and not certificate.certified:
        progress(args, f"{command}: warning: {certificate.message}")
    meshcat = visualization.make_recording_meshcat() if args.animate else None
    with progress_bar(
        round(scenario.duration, 6), f"{command}: {scenario.name}", quiet=args.quiet, unit="s"
    ) as bar:

        def advance(t, duration):
            bar.update(round(t - bar.n, 6))

        run = run_tracking(
            scenario=scenario, meshcat=meshcat, certificate=certificate, progress=advance
        )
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


def read_scenario(name: str):
    """A scenario file, or (when no such file exists) a shipped scenario of that name."""
    from pathlib import Path

    from freeswing.diagrams.scenario import shipped_scenario, shipped_scenario_names

    if not Path(name).exists() and name in shipped_scenario_names():
        return shipped_scenario(name)
    return load_scenario(name)


def run(args) -> int:
    scenario = apply_overrides(read_scenario(args.scenario), args.set)
    return execute(args, scenario, command=COMMAND)


if __name__ == "__main__":
    from freeswing.scenarios.cli import main

    sys.exit(main([COMMAND, *sys.argv[1:]]))
