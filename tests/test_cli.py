"""The `freeswing` command: outputs of a run, and bad input as one clear sentence.

Each test runs the command line's main() with the process's stdout and stderr
captured (``cli_helpers.freeswing``); the console script itself, ``python -m
freeswing`` and the plain scripts run as subprocesses.
"""

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from cli_helpers import FREESWING, assert_one_sentence, freeswing

ROOT = Path(__file__).resolve().parents[1]
RUN_FILES = {"figure.png", "figure.svg", "data.npz", "data.csv", "summary.json", "scenario.yaml"}


def test_track_writes_figure_data_summary_and_scenario(tmp_path):
    out = tmp_path / "run"
    result = freeswing("track", "--path", "circle", "--plane", "vertical", "--out", out)
    assert result.code == 0, result.err
    assert RUN_FILES <= {p.name for p in out.iterdir()}
    summary = json.loads((out / "summary.json").read_text())
    for key in (
        "max_tracking_error_m",
        "max_abs_torque_Nm",
        "min_singularity_measure",
        "q_final",
        "sim_seconds",
        "wall_seconds",
        "outcome",
    ):
        assert key in summary
    assert summary["outcome"] == "completed"
    assert summary["freeswing_command"] == "track"
    assert summary["max_tracking_error_m"] <= 1e-6
    assert summary["sim_seconds"] == pytest.approx(5.0)
    assert summary["path_certified_nonsingular"] is True
    data = np.load(out / "data.npz")
    np.testing.assert_allclose(data["q"][-1], summary["q_final"])
    assert data["actuation"].shape[1] == 2
    header = (out / "data.csv").read_text().splitlines()[0].split(",")
    assert header[:4] == ["t_s", "q_joint1_rad", "q_joint2_rad", "q_joint3_rad"]
    assert "tau_motor1_Nm" in header and "det_DDt" in header
    png = (out / "figure.png").read_bytes()
    assert png.startswith(b"\x89PNG") and len(png) > 20_000
    assert (out / "figure.svg").read_text().lstrip().startswith("<?xml")
    # no temporary files left behind, beside or inside
    assert not [p for p in out.iterdir() if p.name.startswith(".")]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_dump_scenario_piped_to_run_gives_the_same_summary(tmp_path):
    dumped = freeswing("track", "--path", "circle", "--plane", "vertical", "--dump-scenario")
    assert dumped.code == 0 and dumped.err == ""
    assert "path: !CirclePath" in dumped.out
    (tmp_path / "s.yaml").write_text(dumped.out)
    a = freeswing("track", "--path", "circle", "--plane", "vertical", "--out", tmp_path / "a")
    b = freeswing("run", tmp_path / "s.yaml", "--out", tmp_path / "b", "--quiet")
    assert a.code == b.code == 0, (a.err, b.err)
    assert b.err == ""
    sa = json.loads((tmp_path / "a" / "summary.json").read_text())
    sb = json.loads((tmp_path / "b" / "summary.json").read_text())
    different = {k for k in sa if sa[k] != sb[k]}
    assert different == {"freeswing_command", "wall_seconds", "realtime_ratio", "timings"}
    # The scenario the run wrote runs again to the same result.
    c = freeswing("run", tmp_path / "b" / "scenario.yaml", "--out", tmp_path / "c", "--quiet")
    assert c.code == 0
    sc = json.loads((tmp_path / "c" / "summary.json").read_text())
    assert sc["q_final"] == sb["q_final"]


def test_run_with_set_overrides(tmp_path):
    """Table II's safe annulus (1.0-2.0 m) from the command line: a circle of radius 1.5."""
    dumped = freeswing(
        "track",
        "--table",
        "II",
        "--path",
        "circle",
        "--dump-scenario",
        "--set",
        "path.radius=1.5",
        "--set",
        "path.start_angle=0",
    )
    assert dumped.code == 0, dumped.err
    (tmp_path / "s.yaml").write_text(dumped.out)
    result = freeswing(
        "run", tmp_path / "s.yaml", "--set", "hold_time=0.5", "--out", tmp_path / "o", "--quiet"
    )
    assert result.code == 0, result.err
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["path_parameters"]["radius"] == 1.5
    assert summary["sim_seconds"] == pytest.approx(5.5)
    assert summary["max_tracking_error_m"] <= 1e-6
    assert summary["path_certified_nonsingular"] is True


@pytest.mark.long
def test_scenario_runs_as_a_plain_script(tmp_path):
    result = subprocess.run(
        [sys.executable, str(ROOT / "scenarios" / "track.py"), "--out", str(tmp_path), "--quiet"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr
    assert result.stderr == ""
    assert json.loads((tmp_path / "summary.json").read_text())["path"] == "line"


def test_python_dash_m_and_version():
    result = subprocess.run(
        [sys.executable, "-m", "freeswing", "--version"], capture_output=True, text=True
    )
    assert result.returncode == 0 and result.stdout.startswith("freeswing ")
    assert freeswing("--version").out == result.stdout
    helped = freeswing("run", "--help")
    assert helped.code == 0 and "Exit codes" in helped.out


BAD_INPUT = [
    (["track", "--lengths", "1", "-1", "1"], "length of link 2 must be positive, got -1 m"),
    (["track", "--masses", "1", "0", "1"], "mass of link 2 must be positive, got 0 kg"),
    (["track", "--passive", "5"], "unknown passive joint 5"),
    (["track", "--lengths", "1", "1", "--masses", "1", "1", "--passive", "2"], "r >= m"),
    (["track", "--lengths", "0.2", "0.2", "0.2"], "outside the workspace 0.000..0.600 m"),
    (["track", "--table", "III"], "semi-singular"),
    (
        ["track", "--table", "III", "--allow-semi-singular"],
        "start point (0.5, -0.5) m is out of reach with the passive link hanging",
    ),
    (["track", "--accuracy", "0"], "--accuracy must be positive, got 0"),
    (["track", "--q0", "0.1", "0.2"], "--q0 needs 3 finite joint angles, got 2"),
    (["track", "--q0", "0", "0", "nan"], "initial.q0[2] must be a finite number"),
    (["track", "--q0", "0.3", "0.2", "0.1"], "semi-singular"),
    (["track", "--eps", "0"], "--eps must be a positive threshold, got 0"),
    (["track", "--eps", "0.1"], "semi-singular"),
    (["track", "--kp", "-5"], "kp must be positive"),
    (["track", "--set", "path.radius=2"], "path.radius is not a field of the scenario"),
    (["track", "--set", "model.masses[7]=2"], "model.masses[7]: index [7] is out of range"),
    (["track", "--set", "hold_time=-1"], "hold_time must be >= 0, got -1"),
    (["track", "--set", "simulator.integration_scheme=rk99"], "simulator.integration_scheme"),
    (["track", "--set", "nonsense"], "--set takes KEY=VALUE, got 'nonsense'"),
    (["run", "missing.yaml"], "cannot read the scenario file 'missing.yaml'"),
]


@pytest.mark.parametrize("argv, needle", BAD_INPUT, ids=[" ".join(a) for a, _ in BAD_INPUT])
def test_bad_input_is_one_sentence_and_writes_nothing(tmp_path, argv, needle):
    out = tmp_path / "out"
    result = freeswing(*argv, "--out", out, "--quiet", cwd=tmp_path)
    assert_one_sentence(result, needle)
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []


BAD_SCENARIOS = [
    ("modl: 1\n", "modl is not a field of Scenario; its fields are name, model, path"),
    ("path: !CirclePath {radius: abc}\n", "path.radius must be a number, got 'abc'"),
    ("model: !Foo {}\n", "model has the tag !Foo; use one of !PlanarArmModel, !ModelFile"),
    ("model: {lengths: [1, 1]}\n", "got 2 link lengths but 3 masses"),
    ("name: [\n", "the scenario is not valid YAML"),
    (
        "model: !ModelFile {file: nowhere.urdf, end_effector_frame: tip}\npath: {start: [0, 0],"
        " end: [1, 1]}\n",
        "model.file",
    ),
    (
        "model: !ModelFile {file: package://drake/examples/acrobot/Acrobot.urdf,"
        " end_effector_frame: hand, axes: z, passive_joints: [wrist]}\n"
        "path: {start: [-2.9], end: [-2.0]}\n",
        "model.passive_joints names 'wrist', which is not a joint of the model; its joints are"
        " shoulder, elbow",
    ),
    (
        "model: !ModelFile {file: package://drake/examples/acrobot/Acrobot.urdf,"
        " end_effector_frame: palm, axes: z}\npath: {start: [-2.9], end: [-2.0]}\n",
        "model.end_effector_frame 'palm' is not a frame of the model; its frames are",
    ),
    (
        "model: !ModelFile {file: package://drake/examples/acrobot/Acrobot.urdf,"
        " end_effector_frame: hand, axes: z, passive_joints: [shoulder]}\n"
        "path: {start: [-3.5], end: [-2.0]}\n",
        "out of reach",
    ),
]


@pytest.mark.parametrize("text, needle", BAD_SCENARIOS, ids=[t for t, _ in BAD_SCENARIOS])
def test_bad_scenario_files_are_one_sentence(tmp_path, text, needle):
    (tmp_path / "s.yaml").write_text(text)
    out = tmp_path / "out"
    result = freeswing("run", tmp_path / "s.yaml", "--out", out, "--quiet")
    assert_one_sentence(result, needle)
    assert not out.exists()


def test_a_bad_model_file_gives_the_parsers_reason(tmp_path):
    (tmp_path / "arm.urdf").write_text("<robot name='x'><link name='a'></robot>")
    (tmp_path / "s.yaml").write_text(
        "model: !ModelFile {file: arm.urdf, end_effector_frame: a, axes: z}\n"
        "path: {start: [0], end: [1]}\n"
    )
    result = freeswing("run", tmp_path / "s.yaml", "--out", tmp_path / "out", "--quiet")
    assert_one_sentence(result, "does not parse")


def test_an_out_folder_of_someone_elses_files_is_refused(tmp_path):
    (tmp_path / "mine.txt").write_text("keep me")
    result = freeswing("track", "--out", tmp_path, "--quiet")
    assert_one_sentence(result, "holds files that are not a freeswing run")
    assert (tmp_path / "mine.txt").read_text() == "keep me"


def test_a_file_as_out_is_refused_before_any_work(tmp_path):
    (tmp_path / "f").write_text("x")
    result = freeswing("track", "--out", tmp_path / "f" / "run", "--quiet")
    assert_one_sentence(result, "is a file, not a folder")


PAPER_ONLY = (
    "--set",
    "guard.max_abs_torque_Nm=0",
    "--set",
    "guard.max_abs_joint_rate_rad_per_s=0",
)


def test_a_singularity_exits_3_and_writes_the_stopped_run(tmp_path):
    out = tmp_path / "run"
    singular = ("track", "--lengths", "1", "0.6", "1", "--allow-semi-singular", "--quiet")
    result = freeswing(*singular, *PAPER_ONLY, "--out", out)
    assert result.code == 3, result.err
    assert "singularity" in result.err and "Traceback" not in result.err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["outcome"] == "singularity"
    assert 0 < summary["stop"]["time_s"] < 5 and summary["stop"]["singularity_measure"] <= 1e-7
    # With the default bounds the torque bound fires first, and says how near D's rank loss.
    guarded = freeswing(*singular, "--out", tmp_path / "guarded")
    assert guarded.code == 3, guarded.err
    assert "torque bound" in guarded.err and "det(D D^T) = " in guarded.err
    summary = json.loads((tmp_path / "guarded" / "summary.json").read_text())
    assert summary["outcome"] == "limit"
    assert summary["stop"]["criterion"] == "guard.max_abs_torque_Nm"
    assert (
        summary["stop"]["time_s"]
        <= json.loads((out / "summary.json").read_text())["stop"]["time_s"]
    )


def test_animate_writes_an_offline_replay_and_the_diagram(tmp_path):
    from freeswing.diagrams.visualization import external_resources

    result = freeswing("track", "--path", "circle", "--animate", "--out", tmp_path / "r", "--quiet")
    assert result.code == 0, result.err
    html = (tmp_path / "r" / "animation.html").read_text()
    assert html.lstrip().lower().startswith("<!doctype html") or "<html" in html[:500].lower()
    assert external_resources(html) == []
    assert (tmp_path / "r" / "diagram.svg").exists() == bool(shutil.which("dot"))
    if shutil.which("dot"):  # CI installs Graphviz
        svg = (tmp_path / "r" / "diagram.svg").read_text()
        assert "cartesian_controller" in svg and "singularity_measure" in svg
    # A second run into the same folder without --animate replaces the whole set.
    assert freeswing("track", "--out", tmp_path / "r", "--quiet").code == 0
    assert not (tmp_path / "r" / "animation.html").exists()
    assert json.loads((tmp_path / "r" / "summary.json").read_text())["path"] == "line"


def test_the_console_script_is_the_installed_one():
    assert Path(FREESWING).exists()


@pytest.mark.parametrize(
    "argv, needle",
    [
        (
            ["--masses", "1e-300", "1e-300", "1e-300"],
            "mass of link 1 must lie within 1e-06..1e+06 kg",
        ),
        (["--lengths", "1e-300", "1", "1"], "length of link 1 must lie within 0.0001..10000 m"),
        (["--set", "simulator.accuracy=-1"], "simulator.accuracy must be positive, got -1"),
        (["--set", "simulator.log_period=-1"], "simulator.log_period must be >= 0, got -1"),
        (["--set", "path.t_final=-1"], "path.t_final must be positive, got -1"),
        (["--set", "controller.damping=1e200"], "damping"),
    ],
)
def test_values_out_of_a_meaningful_range_are_refused(tmp_path, argv, needle):
    result = freeswing("track", *argv, "--out", tmp_path / "o", "--quiet")
    assert_one_sentence(result, needle)
    assert not (tmp_path / "o").exists()


def test_run_takes_a_shipped_scenario_by_name_and_a_file_first(tmp_path):
    result = freeswing("run", "figure7", "--set", "path.t_final=0.5", "--out", tmp_path / "a")
    assert result.code == 0, result.err
    assert json.loads((tmp_path / "a" / "summary.json").read_text())["scenario"] == "figure7"
    result = freeswing("run", "figure77", "--out", tmp_path / "b", "--quiet")
    assert_one_sentence(result, "cannot read the scenario file 'figure77'")


def test_a_torque_that_overflows_is_named(tmp_path):
    """kd = 1e300 overflowed the torque within the first step (the run ended named, exit 4);
    a gain is now at most 1e12 (a bandwidth of 1e6 rad/s), refused where it enters."""
    result = freeswing(
        "run", "figure7", "--set", "controller.kd=[1e300]", "--set",
        "guard.max_abs_torque_Nm=0", "--out", tmp_path / "o", "--quiet",
    )  # fmt: skip
    assert result.code == 2, result.err
    assert result.err.strip() == (
        "freeswing: error: kd must be at most 1e+12 (a bandwidth of 1e6 rad/s), got [1e+300]"
    )
    assert not (tmp_path / "o").exists()
    # A start at 1e308 rad/s overflowed at t = 0; a start is now bounded where it enters.
    result = freeswing(
        "run", "figure7", "--set", "initial.v0=[0, 1e+308, 0]", "--set",
        "guard.max_abs_joint_rate_rad_per_s=0", "--set", "guard.max_abs_torque_Nm=0",
        "--out", tmp_path / "p", "--quiet",
    )  # fmt: skip
    assert_one_sentence(result, "initial.v0[1] must lie within +-1e+06 (rad/s or m/s)")
    assert not (tmp_path / "p").exists()


@pytest.mark.parametrize(
    "content, needle",
    [
        (b"\xff\xfe\x00bad", "is not UTF-8 text (byte 0)"),
        (b"", "is empty"),
        (b"name: a\nname: b: c\n", "not valid YAML"),
    ],
)
def test_a_scenario_file_that_is_not_text_or_empty_is_one_sentence(tmp_path, content, needle):
    (tmp_path / "s.yaml").write_bytes(content)
    result = freeswing("run", tmp_path / "s.yaml", "--out", tmp_path / "o", "--quiet")
    assert_one_sentence(result, needle)
    assert not (tmp_path / "o").exists()


def test_argparse_errors_are_one_sentence():
    result = freeswing("track", "--plane", "up")
    assert_one_sentence(result, "argument --plane: invalid choice: 'up'")
    assert "(see freeswing track --help)" in result.err


def test_an_out_folder_the_system_refuses_is_found_before_any_work(tmp_path):
    result = freeswing("run", "figure7", "--out", "/proc/freeswing_run", "--quiet")
    assert_one_sentence(result, "--out '/proc/freeswing_run': cannot create a folder in '/proc'")


def test_a_huge_angle_does_not_hang_the_figure(tmp_path):
    """q0 = 1e10 rad once made the figure draw a line every 2 pi, 1.6e9 of them; it is
    refused now (beyond 1e6 rad), and 1e5 rad (16,000 turns) draws no grid."""
    start = time.monotonic()
    result = freeswing(
        "run", "figure7", "--set", "path.t_final=0.5", "--set",
        "initial.q0=[1.0e+5, 2.4188584057763776, 2.7175616140990524]",
        "--out", tmp_path / "o", "--quiet",
    )  # fmt: skip
    assert result.code in (0, 3), result.err
    assert (tmp_path / "o" / "figure.png").exists()
    assert time.monotonic() - start < 60  # measured 5 s
    result = freeswing(
        "run", "figure7", "--set", "initial.q0=[1.0e+10, 2.4, 2.7]", "--out", tmp_path / "p"
    )
    assert_one_sentence(result, "initial.q0[0] must lie within +-1e+06")


def test_a_sweep_too_large_is_refused_with_its_count(tmp_path):
    result = freeswing(
        "sweep", "figure7", "--workers", "0", "--vary", "path.t_final=1:2:100000000000",
        "--out", tmp_path / "o",
    )  # fmt: skip
    assert_one_sentence(result, "100,000,000,000 values is more than a sweep runs")
    result = freeswing(
        "sweep", "figure7", "--workers", "0", "--checkpoint-seconds", "nan",
        "--vary", "hold_time=0,1", "--out", tmp_path / "o",
    )  # fmt: skip
    assert_one_sentence(
        result, "--checkpoint-seconds must be a finite number of seconds >= 0, got nan"
    )
    result = freeswing(
        "sweep", "figure7", "--scheduler", "not a url", "--connect-timeout", "2",
        "--vary", "hold_time=0,1", "--out", tmp_path / "o",
    )  # fmt: skip
    assert_one_sentence(result, "--scheduler 'not a url' is not a Dask address")
    assert not (tmp_path / "o").exists()


ONE_JOINT_URDF = """<?xml version="1.0"?>
<robot name="r">
  <link name="base"/>
  <link name="l1"><inertial><mass value="{mass}"/>
    <inertia ixx="{ixx}" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="weld" type="fixed"><parent link="world"/><child link="base"/></joint>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="{x} 0 0"/><axis xyz="{ax} 0 1"/>
    <limit lower="{lower}" upper="1" effort="10" velocity="1"/></joint>
  <transmission type="SimpleTransmission" name="t"><actuator name="m"/><joint name="j1"/>
    <mechanicalReduction>1</mechanicalReduction></transmission>
</robot>
"""
GOOD_JOINT = {"mass": 1, "ixx": 0.1, "x": 0, "ax": 0, "lower": -1}


@pytest.mark.parametrize(
    "change, needle",
    [
        # Drake's parser asserts (SystemExit), or only warns, or takes what it cannot simulate.
        ({"lower": 2}, "pos_lower_limits.array() <= pos_upper_limits.array()"),
        ({"mass": -1}, "is not physical: Drake's check 'mass > 0' failed"),
        ({"ixx": -0.01}, "is not physical: Drake's check 'CouldBePhysicallyValid()' failed"),
        ({"x": "1e308"}, "joint 'j1' has an offset of 1e+308 m, beyond 1e+06 m"),
        ({"ax": "nan"}, "does not parse: Expected 3 values for attribute xyz"),
    ],
)
def test_a_model_drake_cannot_simulate_is_refused_in_one_sentence(tmp_path, change, needle):
    (tmp_path / "arm.urdf").write_text(ONE_JOINT_URDF.format(**{**GOOD_JOINT, **change}))
    (tmp_path / "s.yaml").write_text(
        "model: !ModelFile {file: arm.urdf, end_effector_frame: l1,"
        " end_effector_point: [0.5, 0, 0], axes: x}\n"
        "path: {start: [0.5], end: [0.4], t_final: 1}\ncertify: skip\n"
    )
    result = freeswing("run", tmp_path / "s.yaml", "--out", tmp_path / "o", "--quiet")
    assert_one_sentence(result, needle)
    assert "WARNING" not in result.err and "RuntimeWarning" not in result.err


def test_an_out_that_is_a_symbolic_link_is_followed_or_refused_before_work(tmp_path):
    """A link to a run folder: the run replaces the folder it points to, the link stays."""
    run = tmp_path / "run"
    short = ("--set", "path.t_final=0.3", "--quiet")
    assert freeswing("run", "figure7", *short, "--out", run).code == 0
    (tmp_path / "link").symlink_to(run)
    result = freeswing(
        "run", "figure7", *short, "--set", "hold_time=0.1", "--out", tmp_path / "link"
    )
    assert result.code == 0, result.err
    assert (tmp_path / "link").is_symlink() and (tmp_path / "link").resolve() == run
    assert json.loads((run / "summary.json").read_text())["sim_seconds"] == pytest.approx(0.4)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link", "run"]  # no hidden leftovers
    (tmp_path / "dangling").symlink_to(tmp_path / "nowhere")
    result = freeswing("run", "figure7", *short, "--out", tmp_path / "dangling")
    assert_one_sentence(result, "is a symbolic link to")
    (tmp_path / "loop").symlink_to(tmp_path / "loop")
    assert_one_sentence(freeswing("run", "figure7", "--out", tmp_path / "loop"), "symbolic link")


def test_a_scenario_that_is_not_a_regular_file_is_refused_without_reading_it(tmp_path):
    os.mkfifo(tmp_path / "pipe")  # nothing writes to it: reading would block forever
    for path in (tmp_path / "pipe", "/dev/zero", tmp_path):
        result = freeswing("run", path, "--out", tmp_path / "o", "--quiet")
        assert_one_sentence(result, "is not a regular file")


@pytest.mark.long
@pytest.mark.parametrize("signal_name", ["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("after", [0.15, 0.6, 1.2, 3.0])
def test_a_signal_at_any_moment_is_one_line_and_writes_nothing(tmp_path, signal_name, after):
    """While the command line loads (pydrake's import: from 0.06 s, Python's own start, to
    about 1.6 s) and while it runs."""
    import signal

    out = tmp_path / "out"
    process = subprocess.Popen(
        [FREESWING, "run", "figure9", "--set", "path.t_final=30", "--out", str(out), "--quiet"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(after)
    process.send_signal(getattr(signal, signal_name))
    _, err = process.communicate(timeout=120)
    expected = {"SIGINT": (130, "interrupted"), "SIGTERM": (143, "terminated")}[signal_name]
    assert process.returncode == expected[0], err
    assert err.strip().splitlines() == [f"freeswing: {expected[1]}; nothing was written"], err
    assert not out.exists() and list(tmp_path.iterdir()) == []


def _tree(folder: Path) -> dict:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file()}  # fmt: skip


@pytest.mark.long
def test_a_signal_during_the_failure_comparison_leaves_the_previous_folder_as_it_was(tmp_path):
    """Ctrl-C or SIGTERM while the four variants run (each takes about a second): the
    previous complete comparison is left byte for byte, and nothing is left beside it."""
    import signal

    out = tmp_path / "failure"
    command = [FREESWING, "failure", "--quick", "--out", str(out), "--quiet"]
    first = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert first.returncode == 0, first.stderr
    before = _tree(out)
    for signal_name, after in [("SIGINT", 0.3), ("SIGINT", 2.5), ("SIGTERM", 4.0)]:
        process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                   text=True)  # fmt: skip
        time.sleep(after)
        process.send_signal(getattr(signal, signal_name))
        _, err = process.communicate(timeout=120)
        if process.returncode == 0:  # it had finished: a fast machine
            before = _tree(out)
            continue
        code, word = {"SIGINT": (130, "interrupted"), "SIGTERM": (143, "terminated")}[signal_name]
        assert process.returncode == code, err
        lines = err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"freeswing: {word}"), err
        assert _tree(out) == before
        assert [p.name for p in tmp_path.iterdir()] == ["failure"]


@pytest.mark.parametrize("signal_name", ["SIGINT", "SIGTERM"])
def test_a_signal_after_the_command_is_done_does_not_end_it_by_the_signal(signal_name):
    """CI saw a sweep that had finished end with -2 and no word: the Ctrl-C came while the
    interpreter shut down, after Python had put the default handlers back."""
    script = (
        "import atexit, os, signal, sys\n"
        "from freeswing.entry import main\n"
        f"atexit.register(lambda: os.kill(os.getpid(), signal.{signal_name}))\n"
        "code = main(['regions', '--help'])\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    assert "usage: freeswing regions" in done.stdout
    assert done.stderr == ""


@pytest.mark.parametrize(
    "argv, needle",
    [
        (
            [
                "--set",
                "model=!ModelFile {file: package://drake/examples/acrobot/Acrobot.urdf, "
                "package_map: {drake: /etc}, end_effector_frame: hand, axes: z}",
                "--set",
                "path=!LinePath {start: [-2.9], end: [-2.0]}",
            ],
            "model.package_map.drake: Drake refuses '/etc'",
        ),
        (
            [
                "--set",
                "model=!ModelFile {file: package://drake/../../etc/passwd, end_effector_frame: x}",
            ],
            "climbs out of its package",
        ),
        (["--set", "path.t_final=1e308"], "path.t_final must lie within 0.001..1e+09 s"),
        (["--set", "hold_time=1e308"], "hold_time must lie within 0..1e+09 s"),
    ],
)
def test_values_drake_or_python_would_choke_on_are_refused_first(tmp_path, argv, needle):
    result = freeswing("run", "figure7", *argv, "--out", tmp_path / "o", "--quiet")
    assert_one_sentence(result, needle)
    assert not (tmp_path / "o").exists()


def test_an_out_name_too_long_is_bad_input(tmp_path):
    result = freeswing("run", "figure7", "--out", tmp_path / ("x" * 250), "--quiet")
    assert_one_sentence(result, "--out's folder name is 250 bytes long, more than 200")
    assert list(tmp_path.iterdir()) == []


MIMIC_URDF = """<?xml version="1.0"?>
<robot name="r">
  <link name="base"/>
  <link name="l1"><inertial><mass value="1"/>
    <inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="l2"><inertial><mass value="1"/>
    <inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="weld" type="fixed"><parent link="world"/><child link="base"/></joint>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="1 0 0"/><axis xyz="0 0 1"/><mimic joint="j1" multiplier="1"/>
    <limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
</robot>
"""


def test_a_mimic_joint_is_refused_unless_its_pair_is_locked(tmp_path):
    """A <mimic> coupling ends a continuous run in integrator_failure: refused up front."""
    (tmp_path / "arm.urdf").write_text(MIMIC_URDF)
    (tmp_path / "s.yaml").write_text(
        "model: !ModelFile {file: arm.urdf, end_effector_frame: l2, actuators: from_limits}\n"
        "path: {start: [1.5, 0.5], end: [1.2, 0.8], t_final: 1.0}\ncertify: skip\n"
    )
    result = freeswing("run", tmp_path / "s.yaml", "--out", tmp_path / "out", "--quiet")
    assert_one_sentence(result, "couples joint 'j2' to 'j1' (<mimic>)")
    assert not (tmp_path / "out").exists()
    # Pass 8: with one of the pair locked the coupling was dropped with a note; refused too.
    (tmp_path / "one.yaml").write_text(
        "model: !ModelFile {file: arm.urdf, end_effector_frame: l2, actuators: from_limits,\n"
        "  locked_joints: {j2: 0.0}}\n"
        "path: {start: [1.5, 0.5], end: [1.2, 0.8], t_final: 1.0}\ncertify: skip\n"
    )
    result = freeswing("run", tmp_path / "one.yaml", "--out", tmp_path / "out", "--quiet")
    assert_one_sentence(result, "couples joint 'j2' to 'j1' (<mimic>)")
    assert not (tmp_path / "out").exists()


def test_a_negative_effort_limit_is_refused_not_taken_for_passive(tmp_path):
    """Pass 8: <limit effort="-5"> under actuators: from_limits left the joint passive."""
    urdf = MIMIC_URDF.replace('<mimic joint="j1" multiplier="1"/>', "").replace(
        'effort="10"', 'effort="-5"', 1
    )
    (tmp_path / "arm.urdf").write_text(urdf)
    (tmp_path / "s.yaml").write_text(
        "model: !ModelFile {file: arm.urdf, end_effector_frame: l2, actuators: from_limits}\n"
        "path: {start: [1.5, 0.5], end: [1.2, 0.8], t_final: 1.0}\ncertify: skip\n"
    )
    result = freeswing("run", tmp_path / "s.yaml", "--out", tmp_path / "out", "--quiet")
    assert_one_sentence(result, "gives joint 'j1' <limit effort='-5'>: an effort limit is")
    assert not (tmp_path / "out").exists()
