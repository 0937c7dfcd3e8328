"""Sweeps: the --vary grammar, task rows, Dask against in-process, resuming, Ctrl-C.

The sweeps are kept tiny (a handful of tasks of one-second paths): the whole
file runs in about a minute on two cores. The CLI runs as a subprocess.
"""

import hashlib
import json
import math
import os
import re
import signal
import socket
import subprocess
import time
from pathlib import Path

import pyarrow.csv as pa_csv
import pyarrow.parquet as pq
import pytest
from cli_helpers import FREESWING, assert_one_sentence, freeswing, run_python_block

from freeswing.diagrams.scenario import Scenario, dump_scenario, shipped_scenario, with_value
from freeswing.plots.sweeps import axis_label, draw_sweep_figure
from freeswing.sweeps import (
    RESULT_COLUMNS,
    ROW_OUTCOMES,
    expand,
    parquet_bytes,
    parse_vary,
    rows_table,
    run_sweep,
    run_task,
    table_csv_bytes,
    task_key,
)
from freeswing.sweeps.tasks import METRICS, TIMING_COLUMNS
from freeswing.sweeps.variations import plot_keys
from freeswing.systems.dynamics import FreeswingError

README = Path(__file__).resolve().parents[1] / "README.md"
SWEEP_FILES = {
    "results.parquet",
    "results.csv",
    "scenario.yaml",
    "sweep.json",
    "summary.json",
    "figure.png",
    "figure.svg",
}


def short_survival():
    """The survival study on a one-second circle: cheap tasks of every simulated kind."""
    return with_value(shipped_scenario("study_survival"), "path.t_final", 1.0)


def same_result(a: dict, b: dict):
    """Rows agree in every column but the timings, numbers exactly."""
    keys = set(a) | set(b)
    for key in keys - set(TIMING_COLUMNS):
        assert a[key] == b[key], (key, a[key], b[key])


# ---------------------------------------------------------------------------
# The --vary grammar and the tasks.
# ---------------------------------------------------------------------------


def test_a_range_is_n_values_from_a_to_b_inclusive():
    angles = parse_vary("initial.passive_angle_deg=0:330:12")
    assert angles.values == tuple(range(0, 331, 30))
    assert all(isinstance(v, int) for v in angles.values)
    masses = parse_vary("controller_model.masses[2]=0.7:1.3:13")
    assert masses.values[:3] == (0.7, 0.75, 0.8) and masses.values[-1] == 1.3
    assert len(masses.values) == 13
    assert parse_vary("path.radius=0.5:1.5:3,2").values == (0.5, 1.0, 1.5, 2)
    assert parse_vary("hold_time=1:1:1").values == (1,)


def test_a_list_is_yaml_values_split_on_commas_outside_brackets():
    assert parse_vary("model.plane=horizontal, vertical").values == ("horizontal", "vertical")
    assert parse_vary("controller.damping=1e-3,0").values == (1e-3, 0)
    center = parse_vary("path.center=[0, 0],[0.5, 0]")
    assert center.values == ([0, 0], [0.5, 0]) and not center.scalar
    paths = parse_vary("path=!LinePath {},!CirclePath {radius: 1, center: [0, 0]}")
    assert [v["_tag"] for v in paths.values] == ["!LinePath", "!CirclePath"]
    assert paths.labels == ("LinePath", "!CirclePath {radius: 1, center: [0, 0]}")


@pytest.mark.parametrize(
    "text, needle",
    [
        ("initial.passive_angle_deg=0:360:0", "no values"),
        ("path.radius=0.5:1.5:1", "both ends"),
        ("path.radius=0.5:1.5:2.5", "whole number"),
        ("path.radius=0.5:1.5", "a:b:n"),
        ("path.radius=", "no values"),
        ("path.radius", "KEY=VALUES"),
        ("path.radius=0.5,0.5", "twice"),
        ("path.radius=0.5,,1", "empty item"),
        ("path..radius=1", "not a scenario key"),
    ],
)
def test_bad_values_are_one_sentence(text, needle):
    with pytest.raises(FreeswingError, match=needle) as error:
        parse_vary(text)
    assert "\n" not in str(error.value)


def test_expand_gives_the_product_or_the_zip_each_a_checked_scenario():
    base = short_survival()
    radius = parse_vary("path.radius=0.75,1.0,1.25")
    angle = parse_vary("initial.passive_angle_deg=0,90,180")
    product = expand(base, [radius, angle])
    assert len(product) == 9
    assert [dict(t.values) for t in product[:2]] == [
        {"path.radius": 0.75, "initial.passive_angle_deg": 0},
        {"path.radius": 0.75, "initial.passive_angle_deg": 90},
    ]
    task = product[5]
    assert task.scenario.path.radius == 1.0 and task.scenario.initial.passive_angle_deg == 180
    assert task.yaml == dump_scenario(task.scenario)
    assert task.key == task_key(task.scenario)
    assert task.key == hashlib.sha256(task.yaml.encode()).hexdigest()[:16]
    assert len({t.key for t in product}) == 9
    zipped = expand(base, [radius, angle], zip=True)
    assert [dict(t.values) for t in zipped][2] == {
        "path.radius": 1.25,
        "initial.passive_angle_deg": 180,
    }
    with pytest.raises(FreeswingError, match="same number of values"):
        expand(base, [radius, parse_vary("model.plane=horizontal,vertical")], zip=True)
    with pytest.raises(FreeswingError, match="given twice"):
        expand(base, [radius, radius])
    with pytest.raises(FreeswingError, match="path.radius must be positive"):
        expand(base, [parse_vary("path.radius=-1,1")])


def test_an_unknown_key_names_itself_and_the_valid_fields():
    with pytest.raises(FreeswingError) as error:
        expand(short_survival(), [parse_vary("initial.passive_angle=0,90")])
    text = str(error.value)
    assert text.startswith("expand(): initial.passive_angle is not a field of the scenario")
    assert "initial.passive_angle_deg" in text and "path.radius" in text


# ---------------------------------------------------------------------------
# Rows.
# ---------------------------------------------------------------------------


def test_every_outcome_of_a_task_is_a_row_never_an_exception():
    base = short_survival()
    cases = {
        "completed": with_value(base, "path.radius", 0.75),
        # r = 1 with the passive link along +x puts joint 3 on the base: singular at t = 0.
        "singularity": with_value(base, "initial.passive_angle_deg", 0),
        "refused": with_value(with_value(base, "path.radius", 1.5), "certify", "refuse"),
        # Pointing away from the base, the passive link leaves joint 3 out of reach.
        "error": with_value(with_value(base, "path.radius", 1.5), "initial.passive_angle_deg", 180),
    }
    for outcome, scenario in cases.items():
        row = run_task(dump_scenario(scenario))
        assert list(row) == ["task", *RESULT_COLUMNS]
        assert row["task"] == task_key(scenario)
        assert row["outcome"] == outcome, row
        assert "\n" not in row["message"]
        json.dumps(row, allow_nan=False)  # strict JSON
        assert row["task_seconds"] > 0
    completed = run_task(dump_scenario(cases["completed"]))
    assert completed["certified"] is True and completed["stop_time_s"] is None
    assert completed["sim_seconds"] == pytest.approx(1.0)
    assert completed["max_tracking_error_m"] < 1e-5
    singular = run_task(dump_scenario(cases["singularity"]))
    assert singular["stop_time_s"] == 0.0 and singular["certified"] is False
    assert singular["message"].startswith("dynamic singularity at t = 0.0000 s")
    refused = run_task(dump_scenario(cases["refused"]))
    assert "semi-singular" in refused["message"] and refused["max_abs_torque_Nm"] is None
    error = run_task(dump_scenario(cases["error"]))
    assert error["message"].startswith("FreeswingError: start point (1.5, 0) m is out of reach")
    garbage = run_task("model: [not, a, model]")
    assert garbage["outcome"] == "error" and garbage["message"].startswith("FreeswingError")


def test_the_table_has_one_typed_column_per_key_and_result():
    variations = [parse_vary("path.radius=0.75,1.0"), parse_vary("model.plane=vertical")]
    rows = [
        {"task": "a" * 16, "path.radius": 0.75, "model.plane": "vertical", "outcome": "completed"},
        {"task": "b" * 16, "path.radius": 1.0, "model.plane": "vertical", "outcome": "error"},
    ]
    table = rows_table(rows, variations)
    assert table.column_names == ["task", "path.radius", "model.plane", *RESULT_COLUMNS]
    assert str(table.schema.field("path.radius").type) == "double"
    assert str(table.schema.field("max_abs_torque_Nm").type) == "double"
    assert str(table.schema.field("certified").type) == "bool"
    import io

    assert pq.read_table(io.BytesIO(parquet_bytes(table))).equals(table)
    header = table_csv_bytes(table).decode().splitlines()[0]
    assert header.startswith('"task","path.radius","model.plane","outcome"')


# ---------------------------------------------------------------------------
# Dask.
# ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def cluster():
    """A two-worker LocalCluster (worker processes, one thread each), shared by the module."""
    from distributed import LocalCluster

    with LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        silence_logs=40,
    ) as local:
        yield local


@pytest.mark.long
def test_a_two_worker_cluster_gives_the_rows_of_running_each_task_here(cluster):
    from distributed import Client

    base = short_survival()
    variations = [
        parse_vary("path.radius=0.75,1.0"),
        parse_vary("initial.passive_angle_deg=0,90"),
    ]
    with Client(cluster, set_as_default=False) as client:
        result = run_sweep(base, variations, client=client)
        assert result.submitted == 4 and result.skipped == 0 and result.complete
        expected = {**dict.fromkeys(ROW_OUTCOMES, 0), "completed": 2, "singularity": 2}
        assert result.counts() == expected
        workers = client.run(os.getpid)
        assert len(set(workers.values())) == 2 and os.getpid() not in workers.values()
        again = run_sweep(base, variations, client=client, done=result.rows)
        assert again.submitted == 0 and again.skipped == 4
        assert again.rows == result.rows
    singular = [r for r in result.rows if r["outcome"] == "singularity"]
    assert sorted(r["stop_time_s"] for r in singular)[0] == 0.0
    assert 0.0 < sorted(r["stop_time_s"] for r in singular)[1] < 1.0
    for task, row in zip(expand(base, variations), result.rows):
        assert row["task"] == task.key
        assert {k: row[k] for k, _ in task.values} == dict(task.values)
        here = run_task(task.yaml)
        same_result({k: row[k] for k in here}, here)


@pytest.mark.long
def test_the_command_on_a_scheduler_writes_resumes_and_refuses_a_different_sweep(cluster, tmp_path):
    base_file = tmp_path / "base.yaml"
    base_file.write_text(dump_scenario(short_survival()))
    out = tmp_path / "sweep"
    command = [
        "sweep",
        base_file,
        "--vary",
        "path.radius=0.75,1.0",
        "--vary",
        "initial.passive_angle_deg=0,90,180",
        "--scheduler",
        cluster.scheduler_address,
        "--out",
        out,
    ]
    first = freeswing(*command, "--quiet")
    assert first.code == 0, first.err
    assert "6 tasks (6 run, 0 resumed)" in first.out
    assert {p.name for p in out.iterdir()} == SWEEP_FILES
    table = pq.read_table(out / "results.parquet")
    assert table.column_names == [
        "task",
        "path.radius",
        "initial.passive_angle_deg",
        *RESULT_COLUMNS,
    ]
    rows = table.to_pylist()
    assert [(r["path.radius"], r["initial.passive_angle_deg"]) for r in rows] == [
        (0.75, 0),
        (0.75, 90),
        (0.75, 180),
        (1.0, 0),
        (1.0, 90),
        (1.0, 180),
    ]
    assert [r["outcome"] for r in rows] == ["completed"] * 3 + ["singularity"] * 3
    csv = pa_csv.read_csv(out / "results.csv")
    assert csv.column_names == table.column_names and csv.num_rows == 6
    assert (
        csv.column("max_abs_torque_Nm").to_pylist() == table.column("max_abs_torque_Nm").to_pylist()
    )
    sweep = json.loads((out / "sweep.json").read_text())
    assert sweep["mode"] == "product" and sweep["tasks"] == 6
    assert sweep["keys"] == ["path.radius", "initial.passive_angle_deg"]
    assert sweep["values"] == [[0.75, 1.0], [0, 90, 180]]
    assert (out / "scenario.yaml").read_text() == base_file.read_text()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["freeswing_command"] == "sweep" and summary["complete"] is True
    assert summary["outcomes"]["singularity"] == 3
    assert (out / "figure.png").read_bytes().startswith(b"\x89PNG")

    # The same sweep again: nothing runs, the rows are the same rows.
    again = freeswing(*command, "--quiet", "--metric", "sim_seconds")
    assert again.code == 0, again.err
    assert "6 tasks (0 run, 6 resumed)" in again.out
    assert pq.read_table(out / "results.parquet").equals(table)

    # Another sweep into the same folder: one sentence, nothing touched.
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    other = freeswing(*command[:-2], "--out", out, "--vary", "model.plane=vertical")
    assert_one_sentence(other, "holds a different sweep (its keys and values differ)")
    changed = freeswing(*command, "--set", "path.t_final=2")
    assert_one_sentence(changed, "holds a different sweep (its base scenario differs)")
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize(
    "arguments, needle",
    [
        (["--vary", "initial.passive_angle=0,90"], "initial.passive_angle is not a field"),
        (["--vary", "initial.passive_angle_deg=0:360:0"], "the range has no values"),
        (["--vary", "path.radius=1", "--metric", "torque"], "--metric 'torque' is not a column"),
        (
            ["--vary", "path.radius=1", "--scheduler", "tcp://127.0.0.1:{port}"],
            "cannot reach the Dask scheduler at 'tcp://127.0.0.1:",
        ),
    ],
)
def test_bad_input_is_one_sentence_and_writes_nothing(tmp_path, arguments, needle):
    base_file = tmp_path / "base.yaml"
    base_file.write_text(dump_scenario(short_survival()))
    arguments = [a.format(port=_free_port()) for a in arguments]
    start = time.perf_counter()
    result = freeswing(
        "sweep", base_file, *arguments, "--connect-timeout", "2", "--out", tmp_path / "out"
    )
    assert_one_sentence(result, needle)
    if needle.startswith("initial.passive_angle is"):
        assert "valid keys:" in result.err and "initial.passive_angle_deg" in result.err
    assert time.perf_counter() - start < 30
    assert sorted(p.name for p in tmp_path.iterdir()) == ["base.yaml"]


@pytest.mark.long
def test_ctrl_c_keeps_the_finished_rows_and_a_rerun_runs_only_the_rest(tmp_path):
    """SIGINT to the command's process group (as a terminal's Ctrl-C) on its own LocalCluster."""
    base_file = tmp_path / "base.yaml"
    base_file.write_text(dump_scenario(with_value(short_survival(), "path.radius", 0.75)))
    out = tmp_path / "sweep"
    command = ["sweep", base_file, "--vary", "initial.passive_angle_deg=0:315:8", "--out", out]
    process = subprocess.Popen(
        [FREESWING, *map(str, command), "--workers", "2", "--checkpoint-seconds", "0"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        deadline = time.monotonic() + 180
        while not (out / "results.parquet").exists():
            assert process.poll() is None, process.communicate()
            assert time.monotonic() < deadline, "no row was written"
            time.sleep(0.05)
        os.killpg(process.pid, signal.SIGINT)
        _, err = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
    assert process.returncode == 130, err
    assert "Traceback" not in err
    assert "freeswing: interrupted;" in err and "run the same command to resume" in err
    kept = pq.read_table(out / "results.parquet").to_pylist()
    assert 1 <= len(kept) < 8
    assert all(row["outcome"] == "completed" for row in kept)
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]

    resumed = freeswing(*command, "--workers", "0", "--quiet")
    assert resumed.code == 0, resumed.err
    assert f"8 tasks ({8 - len(kept)} run, {len(kept)} resumed)" in resumed.out
    rows = {row["task"]: row for row in pq.read_table(out / "results.parquet").to_pylist()}
    assert len(rows) == 8
    for row in kept:  # the finished rows were kept, not run again
        assert rows[row["task"]] == row


# ---------------------------------------------------------------------------
# Figures.
# ---------------------------------------------------------------------------


def _synthetic_rows(variations, outcome_of):
    rows = []
    for task in expand(short_survival(), variations):
        values = dict(task.values)
        outcome = outcome_of(values)
        rows.append(
            {
                "task": task.key,
                **values,
                "outcome": outcome,
                "max_abs_torque_Nm": None if outcome in ("refused", "error") else 10.0,
                "sim_seconds": 1.0,
            }
        )
    return rows


def test_a_heat_map_over_two_keys_hatches_the_rows_that_did_not_complete():
    variations = [
        parse_vary("path.radius=0.5:1.5:5"),
        parse_vary("initial.passive_angle_deg=0:270:4"),
        parse_vary("model.plane=horizontal,vertical"),
    ]
    assert plot_keys(variations) == ["path.radius", "initial.passive_angle_deg"]

    def outcome_of(values):
        if values["path.radius"] < 1:
            return "completed"
        return "error" if values["initial.passive_angle_deg"] == 180 else "singularity"

    rows = _synthetic_rows(variations, outcome_of)
    figure = draw_sweep_figure(rows, variations, metric="max_abs_torque_Nm,sim_seconds")
    maps = [ax for ax in figure.axes if ax.get_xlabel() == axis_label("path.radius")]
    assert len(maps) == 4  # two metrics x two planes
    assert {ax.get_title() for ax in maps} == {"model.plane=horizontal", "model.plane=vertical"}
    for ax in maps:
        hatched = [p for p in ax.patches if p.get_hatch()]
        assert len(hatched) == 3 * 4  # the three radii >= 1 m, every angle
        letters = [t.get_text() for t in ax.texts if t.get_text() in ("S", "E")]
        assert letters.count("E") == 3 and letters.count("S") == 9


def test_lines_over_one_key_mark_the_outcomes():
    variations = [
        parse_vary("initial.passive_angle_deg=0:315:8"),
        parse_vary("model.plane=horizontal,vertical"),
    ]
    assert plot_keys(variations) == ["initial.passive_angle_deg"]
    rows = _synthetic_rows(
        variations,
        lambda v: "singularity" if v["initial.passive_angle_deg"] == 90 else "completed",
    )
    figure = draw_sweep_figure(rows, variations, metric="max_abs_torque_Nm")
    (ax,) = figure.axes
    labels = [line.get_label() for line in ax.get_lines()]
    assert "model.plane=horizontal" in labels and "singularity" in labels
    broken = [line for line in ax.get_lines() if line.get_label() == "model.plane=vertical"][0]
    assert sum(math.isnan(y) for y in broken.get_ydata()) == 1  # the line breaks there
    with pytest.raises(FreeswingError, match="is not a column"):
        draw_sweep_figure(rows, variations, metric="torque")
    assert "max_abs_torque_Nm" in METRICS


# ---------------------------------------------------------------------------
# The README.
# ---------------------------------------------------------------------------


@pytest.mark.long
def test_the_readme_sweeps_example_runs_and_its_columns_are_the_table_s(tmp_path):
    text = README.read_text()
    section = text[text.index("## Sweeps") : text.index("## The figures")]
    result = run_python_block(section, tmp_path)
    assert result.returncode == 0, result.stderr
    lines = [line.split() for line in result.stdout.splitlines()]
    assert [line[:3] for line in lines] == [
        ["0.75", "0", "completed"],
        ["0.75", "90", "completed"],
        ["1.0", "0", "singularity"],
        ["1.0", "90", "singularity"],
    ]
    assert lines[2][3] == "0.0" and 0.0 < float(lines[3][3]) < 1.0
    documented = re.findall(r"^\| (`[^|]*`|one per varied key) \|", section, re.M)
    names = [n for cell in documented for n in re.findall(r"`([A-Za-z_0-9]+)`", cell)]
    assert names == ["task", *RESULT_COLUMNS]
    for command in ("freeswing sweep", "--scheduler tcp://", "dask worker"):
        assert command in section


def test_every_outcome_of_a_run_is_counted_in_a_sweep():
    """Rows ending ``limit`` or ``tracking_lost`` were once dropped from the counts."""
    from freeswing.runner import OUTCOMES as RUN_OUTCOMES

    assert set(RUN_OUTCOMES) <= set(ROW_OUTCOMES)
    off_disc = run_sweep(short_survival(), [parse_vary("path.radius=0.75,1.3")], workers=0)
    # Off the disc the torque bound fires (1e6 N m) before det(D D^T) reaches eps.
    assert [row["outcome"] for row in off_disc.rows] == ["completed", "limit"]
    wrong_mass = run_sweep(
        shipped_scenario("study_model_error"),
        [parse_vary("controller_model.masses[2]=1,1.3")],
        workers=0,
    )
    assert [row["outcome"] for row in wrong_mass.rows] == ["completed", "tracking_lost"]
    for result in (off_disc, wrong_mass):
        counts = result.counts()
        assert sum(counts.values()) == len(result.rows) == 2
        assert counts["completed"] == 1


@pytest.mark.parametrize(
    "call, needle",
    [
        (lambda: parse_vary(None), "text must be a string, got None"),
        (lambda: run_sweep(Scenario(), "str"), "needs a list of variations"),
        (lambda: run_sweep("x", []), "run_sweep needs a Scenario, got str"),
        (
            lambda: run_sweep(Scenario(), [parse_vary("hold_time=0,1")], workers="2"),
            "workers must be a whole number or None, got '2'",
        ),
        (
            lambda: run_sweep(Scenario(), [parse_vary("hold_time=0,1")], workers=0, on_row=5),
            "on_row must be a function",
        ),
    ],
)
def test_the_sweeps_api_refuses_wrong_arguments_in_one_sentence(call, needle):
    from freeswing.systems.dynamics import FreeswingError

    with pytest.raises(FreeswingError, match=needle):
        call()


def test_run_task_never_raises_even_for_no_text():
    row = run_task(None)
    assert row["outcome"] == "error" and "needs a scenario's YAML text" in row["message"]


@pytest.mark.parametrize(
    "arguments, needle",
    [
        (
            ["--connect-timeout", "1e308"],
            "connect_timeout (--connect-timeout) must lie within 0..3600 s",
        ),
        (["--scheduler", "inproc://x"], "reaches no scheduler outside this process"),
    ],
)
def test_an_unbounded_wait_or_an_in_process_scheduler_is_refused(tmp_path, arguments, needle):
    out = tmp_path / "out"
    argv = ["sweep", "study_survival", "--vary", "path.radius=0.5,1", "--out", out]
    if "--scheduler" not in arguments:
        argv += ["--scheduler", "tcp://127.0.0.1:1"]
    result = freeswing(*argv, *arguments)
    assert_one_sentence(result, needle)
    assert not out.exists()


@pytest.mark.parametrize(
    "returncode, code, line",
    [
        (0, 0, ""),
        (3, 3, ""),
        (-signal.SIGINT, 130, "freeswing: interrupted; nothing was written\n"),
        (-signal.SIGTERM, 143, "freeswing: terminated; nothing was written\n"),
        (
            -signal.SIGKILL,
            137,
            "freeswing: error: the sweep's process was ended by signal SIGKILL\n",
        ),
    ],
)
def test_a_sweep_ended_by_a_signal_while_it_starts_is_one_line(capsys, returncode, code, line):
    """A Ctrl-C passed on before the sweep's interpreter has its handlers kills it (Popen: -2).

    CI saw this as exit 254 (sys.exit(-2)) and nothing on stderr when the Ctrl-C
    came 4.5 s after the start, as the sweep's own process was being started.
    """
    from freeswing.scenarios.sweep import _exit_code

    assert _exit_code(returncode) == code
    captured = capsys.readouterr()
    assert captured.err == line
    assert captured.out == ""


def _signalled_sweep(argv, signals):
    """Runs ``freeswing *argv`` in a session of its own, sends each (delay s, signal) to its
    group as a terminal would, and waits: (the finished process, its stderr)."""
    process = subprocess.Popen(
        [FREESWING, *map(str, argv)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        for delay, signum in signals:
            time.sleep(delay)
            os.killpg(process.pid, signum)
        _, err = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
    return process, err


@pytest.mark.long
@pytest.mark.parametrize("after", [2.0, 3.0, 4.5])
def test_ctrl_c_while_the_cluster_starts_is_one_line_and_exit_130(tmp_path, after):
    """No 'Exception ignored in atexit callback' from a cluster whose start was interrupted."""
    out = tmp_path / "sweep"
    command = ["sweep", "study_survival", "--vary", "path.radius=0.5,0.75", "--out", out]
    process, err = _signalled_sweep(
        [*command, "--workers", "2", "--quiet"], [(after, signal.SIGINT)]
    )
    if process.returncode == 0:  # the two tasks finished first: a fast machine
        assert err.strip() == "" and out.is_dir(), err
        return
    assert process.returncode == 130, err
    lines = err.strip().splitlines()
    # "interrupted;" or, when the two tasks had finished, "interrupted while writing;"
    assert len(lines) == 1 and lines[0].startswith("freeswing: interrupted"), err


@pytest.mark.parametrize("answer", [None, b"HTTP/1.0 400 Bad Request\r\n\r\n"])
def test_a_port_that_does_not_speak_dask_is_refused_within_the_timeout(tmp_path, answer):
    """A mute listener or an HTTP server: the Client waited minutes past --connect-timeout."""
    import threading

    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(8)
    port = server.getsockname()[1]
    held = []

    def serve():
        while True:
            try:
                connection, _ = server.accept()
            except OSError:
                return
            held.append(connection)
            if answer is not None:
                connection.sendall(answer)
                connection.close()

    threading.Thread(target=serve, daemon=True).start()
    try:
        start = time.perf_counter()
        result = freeswing(
            "sweep", "figure7", "--vary", "path.t_final=1,2", "--out", tmp_path / "o",
            "--scheduler", f"tcp://127.0.0.1:{port}", "--connect-timeout", "2", "--quiet",
        )  # fmt: skip
        assert time.perf_counter() - start < 20
    finally:
        server.close()
        for connection in held:
            connection.close()
    assert_one_sentence(result, f"cannot reach the Dask scheduler at 'tcp://127.0.0.1:{port}'")
    assert not (tmp_path / "o").exists()


@pytest.mark.long
def test_a_second_signal_while_a_sweep_saves_its_rows_loses_none(tmp_path):
    """SIGINT, then SIGTERM 0.2 s later: the rows finished are written and said, once."""
    out = tmp_path / "sweep"
    command = ["sweep", "figure7", "--set", "path.t_final=5", "--vary", "hold_time=0:1:16"]
    process, err = _signalled_sweep(
        [*command, "--workers", "2", "--out", out, "--quiet"],
        [(7.0, signal.SIGINT), (0.2, signal.SIGTERM)],
    )
    if process.returncode == 0:  # it had finished: a fast machine
        return
    assert process.returncode in (130, 143), err
    (line,) = err.strip().splitlines()
    if "no row had finished" in line:
        assert not out.exists()
        return
    match = re.search(r"; (\d+) of 16 rows are in", line)
    assert match, line
    assert json.loads((out / "summary.json").read_text())["finished"] == int(match.group(1))
