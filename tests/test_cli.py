"""The `freeswing` command: outputs of a run, and bad input as one clear sentence."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from freeswing.scenarios.cli import main

ROOT = Path(__file__).resolve().parents[1]
# The console script installed beside this interpreter (the venv may not be on PATH).
FREESWING = str(Path(sys.executable).with_name("freeswing"))


def test_track_writes_figure_data_and_summary(tmp_path):
    out = tmp_path / "run"
    result = subprocess.run(
        [FREESWING, "track", "--path", "circle", "--plane", "vertical", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr
    assert {"figure.png", "data.npz", "summary.json"} <= {p.name for p in out.iterdir()}
    summary = json.loads((out / "summary.json").read_text())
    for key in (
        "max_tracking_error_m",
        "max_abs_torque_Nm",
        "min_singularity_measure",
        "q_final",
        "sim_seconds",
        "wall_seconds",
    ):
        assert key in summary
    assert summary["max_tracking_error_m"] <= 1e-6
    assert summary["sim_seconds"] == pytest.approx(5.0)
    assert summary["path_certified_nonsingular"] is True
    data = np.load(out / "data.npz")
    np.testing.assert_allclose(data["q"][-1], summary["q_final"])
    assert data["actuation"].shape[1] == 2
    png = (out / "figure.png").read_bytes()
    assert png.startswith(b"\x89PNG") and len(png) > 20_000
    # no temporary files left behind
    assert not [p for p in out.iterdir() if p.name.startswith(".")]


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
    (["track", "--q0", "0", "0", "nan"], "--q0 needs 3 finite joint angles"),
    (["track", "--q0", "0.3", "0.2", "0.1"], "semi-singular"),
    (["track", "--eps", "0"], "--eps must be a positive threshold, got 0"),
    (["track", "--eps", "0.1"], "semi-singular"),
    (["track", "--kp", "-5"], "kp must be positive"),
]


@pytest.mark.parametrize("argv, needle", BAD_INPUT, ids=[" ".join(a) for a, _ in BAD_INPUT])
def test_bad_input_is_one_sentence_and_writes_nothing(tmp_path, capsys, argv, needle):
    out = tmp_path / "out"
    code = main([*argv, "--out", str(out), "--quiet"])
    captured = capsys.readouterr()
    assert code == 2
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("freeswing: error: ")
    assert needle in lines[0]
    assert "Traceback" not in captured.err
    assert not out.exists() or not any(out.iterdir())


def test_bad_input_through_the_console_script(tmp_path):
    result = subprocess.run(
        [FREESWING, "track", "--passive", "7", "--out", str(tmp_path / "x")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1 and "Traceback" not in result.stderr
    assert "unknown passive joint 7" in result.stderr
    assert not (tmp_path / "x").exists()


def test_animate_writes_an_offline_replay_and_the_diagram(tmp_path):
    from freeswing.diagrams.visualization import external_resources

    code = main(["track", "--path", "circle", "--animate", "--out", str(tmp_path), "--quiet"])
    assert code == 0
    html = (tmp_path / "animation.html").read_text()
    assert html.lstrip().lower().startswith("<!doctype html") or "<html" in html[:500].lower()
    assert external_resources(html) == []
    assert json.loads((tmp_path / "summary.json").read_text())["animated"] is True
    assert (tmp_path / "diagram.svg").exists() == bool(shutil.which("dot"))
    if shutil.which("dot"):  # CI installs Graphviz
        svg = (tmp_path / "diagram.svg").read_text()
        assert "cartesian_controller" in svg and "singularity_measure" in svg
    # A second run into the same folder without --animate leaves no stale replay.
    assert main(["track", "--out", str(tmp_path), "--quiet"]) == 0
    assert not (tmp_path / "animation.html").exists()
    assert json.loads((tmp_path / "summary.json").read_text())["animated"] is False
