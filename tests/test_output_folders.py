"""An output folder holds one complete run or the previous one, never a mix.

A run is killed (SIGKILL, nothing to clean up with) at many moments while it
works and writes into a folder that holds an earlier complete run; after each
kill the folder still holds one coherent set, and the next run clears what the
killed one left beside it.
"""

import json
import os
import signal
import subprocess
import time

import numpy as np
import pytest
from cli_helpers import FREESWING, freeswing

RUN_FILES = {"figure.png", "figure.svg", "data.npz", "data.csv", "summary.json", "scenario.yaml"}


def coherent_run(folder) -> str:
    """The path kind of the complete run the folder holds (asserts it is one run)."""
    names = {p.name for p in folder.iterdir()}
    assert RUN_FILES <= names, names
    summary = json.loads((folder / "summary.json").read_text())
    data = np.load(folder / "data.npz")
    np.testing.assert_allclose(data["q"][-1], summary["q_final"])  # the same run's files
    assert ("!CirclePath" in (folder / "scenario.yaml").read_text()) == (
        summary["path"] == "circle"
    )
    return summary["path"]


@pytest.mark.long
def test_a_killed_run_leaves_the_old_complete_set_or_the_new_one(tmp_path):
    out = tmp_path / "run"
    first = freeswing("track", "--set", "path.t_final=1", "--out", out, "--quiet")
    assert first.code == 0, first.err
    assert coherent_run(out) == "line"
    for delay in (0.4, 1.0, 1.6, 2.2, 2.8, 3.4, 4.0, 5.0):
        process = subprocess.Popen(
            [
                FREESWING,
                "track",
                "--path",
                "circle",
                "--set",
                "path.t_final=1",
                "--out",
                str(out),
                "--quiet",
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        time.sleep(delay)
        if process.poll() is None:
            os.kill(process.pid, signal.SIGKILL)
        process.wait(timeout=60)
        # The old line run, or the new circle run whole: never a mix.
        assert coherent_run(out) in ("line", "circle")
    # Whatever a killed run left beside the folder is gone after the next run.
    assert freeswing("track", "--set", "path.t_final=1", "--out", out, "--quiet").code == 0
    assert [p.name for p in tmp_path.iterdir()] == ["run"]
    assert not [p for p in out.iterdir() if p.name.startswith(".")]


def test_a_users_folders_beside_the_output_are_left_alone(tmp_path):
    """Only the hidden siblings a run makes (.NAME.<pid>.<random>.new, .NAME.<pid>.old holding
    a run), of a process that has ended, are cleared or restored; a user's .NAME.keep or
    .NAME.old, and a live run's staging folder, stay as they were."""
    out = tmp_path / "run"
    keep, old = tmp_path / ".run.keep", tmp_path / ".run.old"
    for folder in (keep, old):
        folder.mkdir()
        (folder / "notes.txt").write_text("mine")
    stale = tmp_path / f".run.{_gone_pid()}.abc123.new"  # a killed run's staging folder
    live = tmp_path / f".run.{os.getpid()}.def456.new"  # a run writing beside this one
    live.mkdir()
    stale.mkdir()
    result = freeswing("run", "figure7", "--set", "path.t_final=0.2", "--out", out, "--quiet")
    assert result.code == 0, result.err
    assert (keep / "notes.txt").read_text() == "mine"
    assert (old / "notes.txt").read_text() == "mine"
    assert not stale.exists()
    assert live.is_dir()
    assert coherent_run(out) == "line"


def _gone_pid() -> int:
    """The pid of a process that has ended."""
    child = subprocess.Popen(["true"])
    child.wait()
    return child.pid
