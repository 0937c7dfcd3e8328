"""Sweep a scenario: a family of runs on Dask, one row per task, as Parquet and CSV.

    freeswing sweep SCENARIO.yaml --vary KEY=VALUES [--vary KEY=VALUES ...] [--zip]
        [--set KEY=VALUE] [--workers N | --scheduler ADDRESS] [--metric NAME] [--out DIR]

Each task is the scenario with one combination of values set: the product of
the --vary lists (the last one varying fastest), or with --zip their values
side by side. KEY is a scenario field as `freeswing track --dump-scenario`
prints it (path.radius, initial.passive_angle_deg, controller_model.masses[2]).

VALUES is a comma-separated list; each item is a YAML value (0.5, vertical,
[0.5, 0], !CirclePath {radius: 1}) or a range a:b:n, n evenly spaced numbers
from a to b with both ends included:

    --vary initial.passive_angle_deg=0:330:12     0, 30, ..., 330 (12 values)
    --vary controller_model.masses[2]=0.7:1.3:13  0.7, 0.75, ..., 1.3
    --vary model.plane=horizontal,vertical        two values

By default the tasks run on a LocalCluster of worker processes, one per core
(--workers N for another number, 0 for this process without Dask);
--scheduler ADDRESS runs them on an existing Dask cluster instead (its workers
need freeswing installed). Only the scenario's YAML travels to a worker.

--out DIR gets results.parquet and results.csv (one row per task: task, the
varied keys, outcome, message, stop_time_s, certified, max_tracking_error_m,
final_tracking_error_m, max_abs_torque_Nm, q1_max_travel_turns,
min_singularity_measure, sim_seconds, wall_seconds, task_seconds,
finished_at), scenario.yaml (the base scenario), sweep.json (keys, values,
mode), summary.json (rows per outcome) and figure.png / figure.svg (--metric
over the varied keys, outcomes marked). The folder is rewritten whole as rows
finish (at most every --checkpoint-seconds), so a kill leaves a readable
table of the finished rows. Running the same sweep into the same folder
resumes it: finished rows (matched by the hash of their scenario's YAML) are
kept, not run again; run it once more with another --metric to redraw.

Exit codes: 0 every task has its row (whatever its outcome); 2 bad input,
nothing written (an unknown key, a range with no values, a scheduler that
cannot be reached, a folder holding a different sweep, a run's output or a
collection of folders such as reproduce's); 130 interrupted (the finished rows
are written first).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from freeswing.diagrams.scenario import dump_scenario, read_scenario
from freeswing.scenarios.common import adds_options, check_parsed, progress, progress_bar
from freeswing.scenarios.files import SWEEP_TABLE as TABLE
from freeswing.scenarios.files import sweep_files
from freeswing.scenarios.output import OutputFolder
from freeswing.scenarios.run import apply_overrides
from freeswing.signals import Terminated, ended_by, held
from freeswing.sweeps.runner import (
    DEFAULT_CONNECT_TIMEOUT,
    SweepInterrupted,
    check_connect_timeout,
    check_workers,
    connect,
    run_sweep,
)
from freeswing.sweeps.tables import read_rows
from freeswing.sweeps.tasks import DEFAULT_METRIC, METRICS, metric_list
from freeswing.sweeps.variations import describe, expand, parse_vary
from freeswing.sweeps.variations import plot_keys as figure_keys
from freeswing.systems.arguments import check_arguments
from freeswing.systems.dynamics import FreeswingError

COMMAND = "sweep"
HELP = "run a family of scenarios on Dask (--vary KEY=VALUES): a Parquet/CSV table of rows"
DEFAULT_OUT = "out/sweep"
# What must match for a folder to hold the same sweep.
IDENTITY = ("mode", "keys", "values")


@adds_options
def add_arguments(parser: argparse.ArgumentParser):
    parser.add_argument(
        "scenario",
        metavar="SCENARIO.yaml",
        help="the base scenario file, or a shipped scenario's name (study_survival, ...)",
    )
    parser.add_argument(
        "--vary",
        action="append",
        required=True,
        metavar="KEY=VALUES",
        help="a field and its values: a comma list of YAML values, or a range a:b:n "
        "(n evenly spaced values from a to b, both included). Repeatable: the tasks are "
        "the product of all --vary lists.",
    )
    parser.add_argument(
        "--zip",
        action="store_true",
        help="pair the --vary lists value by value (equal lengths) instead of their product",
    )
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a field of the base scenario first, as in `freeswing run`. Repeatable.",
    )
    where = parser.add_mutually_exclusive_group()
    where.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="worker processes of the LocalCluster (default: one per core; 0: in this "
        "process, one task after another, without Dask)",
    )
    where.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run on an existing Dask cluster (tcp://host:8786) instead of a LocalCluster",
    )
    parser.add_argument(
        "--connect-timeout",
        type=float,
        default=DEFAULT_CONNECT_TIMEOUT,
        metavar="S",
        help=f"seconds to reach --scheduler. Default: {DEFAULT_CONNECT_TIMEOUT:g}",
    )
    parser.add_argument(
        "--metric",
        default=DEFAULT_METRIC,
        metavar="NAME",
        help=f"the column the figure shows, or several joined by commas (one row of panels "
        f"each): {', '.join(METRICS)}. Default: {DEFAULT_METRIC}",
    )
    parser.add_argument(
        "--plot",
        metavar="KEY[,KEY]",
        help="the varied keys the figure is drawn over: one (lines) or two (a heat map). "
        "Default: the first two keys with 3 or more values, else the first key.",
    )
    parser.add_argument(
        "--checkpoint-seconds",
        type=float,
        default=5.0,
        metavar="S",
        help="rewrite the table at most every S seconds while the sweep runs. Default: 5",
    )
    parser.add_argument(
        "--out",
        default=DEFAULT_OUT,
        metavar="DIR",
        help=f"folder of the sweep (resumed when it holds the same sweep). Default: {DEFAULT_OUT}",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar on stderr")


def _existing_rows(out: Path, description: dict, base_yaml: str) -> list[dict]:
    """Finished rows of the same sweep in ``out``; refuses a folder of a different sweep."""
    where = f"--out {str(out)!r}"
    try:
        stored = json.loads((out / "sweep.json").read_text())
    except FileNotFoundError:
        return []
    except (OSError, ValueError) as error:
        raise FreeswingError(f"{where}: its sweep.json cannot be read ({error})") from None
    try:
        stored_base = (out / "scenario.yaml").read_text()
    except OSError:
        stored_base = None
    differences = [name for name in IDENTITY if stored.get(name) != description[name]]
    if stored_base != base_yaml:
        differences.insert(0, "base scenario")
    if differences:
        plural = len(differences) > 1 or differences[0] in ("keys", "values")
        raise FreeswingError(
            f"{where} holds a different sweep (its {' and '.join(differences)} "
            f"{'differ' if plural else 'differs'}); give a new folder, or the same scenario and "
            "--vary lists to resume it"
        )
    if not (out / TABLE).exists():
        return []
    return read_rows(out / TABLE)


@dataclass(frozen=True)
class _Plan:
    """A checked sweep, ready to run: nothing here has been written yet."""

    base: object
    variations: list
    tasks: list
    description: dict
    base_yaml: str
    metrics: list
    keys: list
    out: OutputFolder
    done: list


def _plan(args, *, tasks: bool = True) -> _Plan | None:
    """Every check of the input, before any work; without ``tasks``, all but the tasks'
    own (each task's scenario built: seconds for thousands), and no plan."""
    base = apply_overrides(read_scenario(args.scenario), args.set)
    variations = [parse_vary(text) for text in args.vary]
    metrics = metric_list(args.metric)
    requested = [k.strip() for k in args.plot.split(",")] if args.plot else None
    keys = figure_keys(variations, zip=args.zip, keys=requested)
    check_connect_timeout(args.connect_timeout)
    check_workers(args.workers)
    if not math.isfinite(args.checkpoint_seconds) or args.checkpoint_seconds < 0:
        raise FreeswingError(
            "--checkpoint-seconds must be a finite number of seconds >= 0, got "
            f"{args.checkpoint_seconds!r}"
        )
    if not tasks:
        firsts = [
            dataclasses.replace(v, values=v.values[:1], labels=v.labels[:1]) for v in variations
        ]
        expand(base, firsts, zip=args.zip)  # the keys and the first values: one task
        OutputFolder(args.out, COMMAND)
        return None
    tasks = _expand_showing_progress(args, base, variations)
    description = describe(base, variations, zip=args.zip)
    base_yaml = dump_scenario(base)
    out = OutputFolder(args.out, COMMAND)
    done = _existing_rows(out.path, description, base_yaml) if out.path.is_dir() else []
    return _Plan(base, variations, tasks, description, base_yaml, metrics, keys, out, done)


# A sweep of this many tasks shows a bar while it prepares them (about 3 ms each).
PREPARING_BAR_TASKS = 1000


def _expand_showing_progress(args, base, variations):
    """The tasks; a bar on stderr while a large sweep's are prepared (unless --quiet)."""
    bar = None

    def shown(done, total):
        nonlocal bar
        if bar is None and total >= PREPARING_BAR_TASKS and not args.quiet:
            bar = progress_bar(total, "preparing the tasks", unit="task")
        if bar is not None:
            bar.update(done - bar.n)

    try:
        return expand(base, variations, zip=args.zip, progress=shown)
    finally:
        if bar is not None:
            bar.close()


# Set in the environment of a sweep that runs in its own session (``_in_own_session``).
SESSION_ENV = "FREESWING_SWEEP_SESSION"


def run(args: argparse.Namespace) -> int:
    """``freeswing sweep``: ``args`` its parsed command line (and ``argv``, the words it
    was parsed from, when it runs in a session of its own); returns the exit code."""
    check_parsed(args, "run", sys.modules[__name__])
    started = time.perf_counter()
    if args.scheduler is None and args.workers != 0 and os.environ.get(SESSION_ENV) != "1":
        _plan(args, tasks=False)  # the input refused here, before a second process starts
        argv = getattr(args, "argv", None)
        if not (isinstance(argv, list) and all(isinstance(word, str) for word in argv)):
            raise FreeswingError(
                "run(): args must hold argv, the words of the command line it was parsed "
                f"from (cli.main sets it), to run the sweep in a session of its own; got "
                f"{argv!r}"
            )
        return _in_own_session(args)
    plan = _plan(args)
    client = None
    if args.scheduler is not None:  # reached (or refused) before any work
        client = connect(args.scheduler, timeout=args.connect_timeout)
    try:
        return _run(args, plan, client, started)
    finally:
        if client is not None:
            client.close()


def _in_own_session(args) -> int:
    """Runs this sweep again in a session of its own, passing Ctrl-C and SIGTERM on to it.

    A terminal's Ctrl-C goes to every process of its foreground group, and the
    LocalCluster's worker processes would each answer it with a traceback of their
    own (one caught while it imports prints it whatever we do). In a session of its
    own the sweep and its workers hear only what this process passes on: the sweep
    writes its finished rows, closes its cluster and exits 130 (143), and so does this
    process. The sweep is told to stop when this process dies (PR_SET_PDEATHSIG).
    """
    from freeswing.signals import Terminated

    command = [sys.executable, "-m", "freeswing", *args.argv]
    child = subprocess.Popen(
        command,
        start_new_session=True,
        env={**os.environ, SESSION_ENV: "1"},
        preexec_fn=_stop_with_parent,
    )
    while True:
        try:
            return _exit_code(child.wait())
        except Terminated:
            child.send_signal(signal.SIGTERM)
        except KeyboardInterrupt:
            child.send_signal(signal.SIGINT)


def _exit_code(returncode: int) -> int:
    """The sweep's exit code; a sweep ended by a signal before it could answer it says so.

    A signal that reaches the sweep while its interpreter starts (before its own
    handlers are in place) ends it as the signal's default does, with nothing
    written and nothing said: that is exit 130 (143) and one line, as at any other
    moment, not Popen's negative code.
    """
    if returncode >= 0:
        return returncode
    if -returncode in (signal.SIGINT, signal.SIGTERM):
        line, code = ended_by(-returncode)
        print(line, file=sys.stderr)
        return code
    name = signal.Signals(-returncode).name if -returncode in signal.valid_signals() else "?"
    print(f"freeswing: error: the sweep's process was ended by signal {name}", file=sys.stderr)
    return 128 - returncode


def _stop_with_parent() -> None:
    """In the child before it starts: SIGTERM when its parent dies (Linux; elsewhere none)."""
    import ctypes
    import ctypes.util

    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def _run(args, plan: _Plan, client, started: float) -> int:
    out = plan.out

    def write(result, *, figure):
        files = sweep_files(
            result,
            plan.description,
            plan.base_yaml,
            metric=plan.metrics,
            keys=plan.keys,
            zip=args.zip,
            started=started,
            command=COMMAND,
            figure=figure,
        )
        return out.write(files)

    last = [time.perf_counter()]

    def checkpoint(row, result):
        del row
        if time.perf_counter() - last[0] >= args.checkpoint_seconds and not result.complete:
            write(result, figure=False)
            last[0] = time.perf_counter()

    resumed = len({row.get("task") for row in plan.done} & {t.key for t in plan.tasks})
    progress(
        args,
        f"{COMMAND}: {len(plan.tasks)} tasks of {plan.base.name}"
        + (f", {resumed} already done" if resumed else "")
        + f" -> {out.path}",
    )
    try:
        result = run_sweep(
            plan.base,
            plan.variations,
            zip=args.zip,
            workers=args.workers,
            client=client,
            done=plan.done,
            on_row=checkpoint,
            progress=not args.quiet,
            tasks=plan.tasks,
        )
    except SweepInterrupted as interrupt:
        result = interrupt.result
        code, word = (143, "terminated") if interrupt.terminated else (130, "interrupted")
        if not result.finished:
            print(f"freeswing: {word}; no row had finished, nothing was written", file=sys.stderr)
            return code
        with held():  # a second signal would lose the rows since the last checkpoint
            write(result, figure=False)
        print(
            f"freeswing: {word}; {len(result.finished)} of {len(result.tasks)} rows "
            f"are in {out.path / TABLE} (run the same command to resume)",
            file=sys.stderr,
        )
        return code
    try:
        try:
            written = write(result, figure=True)
        except (OverflowError, ValueError) as error:  # matplotlib cannot draw the values
            reason = str(error).strip().splitlines()[0] if str(error).strip() else ""
            print(
                f"freeswing: note: the sweep's figure cannot be drawn ({type(error).__name__}: "
                f"{reason}); its rows are written without it",
                file=sys.stderr,
            )
            written = write(result, figure=False)
    except KeyboardInterrupt as interrupt:
        # Every row is done: they are written as an interrupted sweep's are, without the
        # figure (the folder held its last checkpoint, whole, until then); a second
        # signal now would lose them.
        code, word = (
            (143, "terminated") if isinstance(interrupt, Terminated) else (130, "interrupted")
        )
        with held():
            write(result, figure=False)
        print(
            f"freeswing: {word} while drawing; all {len(result.finished)} rows are in "
            f"{out.path / TABLE}, without the figure (run the same command to draw it)",
            file=sys.stderr,
        )
        return code
    counts = ", ".join(f"{n} {k}" for k, n in result.counts().items() if n)
    print(
        f"sweep: {len(result.tasks)} tasks ({result.submitted} run, {result.skipped} resumed): "
        f"{counts} -> {written}"
    )
    return 0


if __name__ == "__main__":
    from freeswing.scenarios.common import script_main

    sys.exit(script_main(sys.modules[__name__]))


check_arguments(globals())
