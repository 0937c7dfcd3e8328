"""Eight runs of shipped scenarios at once give what each gives alone.

The runs share nothing but the machine and, for the UR5 animated, the mesh cache
(a fresh one, so two runs convert the same meshes at the same moment and publish
them by one rename each): their folders, summaries and logged data are those of the
same runs made one after another.
"""

import json
import os
import re
import subprocess

import numpy as np
import pytest
from cli_helpers import FREESWING
from replay_helpers import skip_unless_robots

pytestmark = pytest.mark.long

# What a run's summary holds that the machine's clock decides, not the run.
CLOCK_KEYS = {"wall_seconds", "realtime_ratio", "simulation_cpu_seconds"}

RUNS = {
    "figure7": ["figure7", "--set", "path.t_final=0.5"],
    "figure8": ["figure8", "--set", "path.t_final=0.5"],
    "figure9": ["figure9", "--set", "path.t_final=0.5"],
    "figure10": ["figure10", "--set", "path.t_final=0.5"],
    "ur5_line": ["ur5_line", "--animate"],
    "ur5_line_again": ["ur5_line", "--animate"],
    "panda_pose": ["panda_pose"],
    "ur5_pointing": ["ur5_pointing"],
}


def _start(name, folder, cache):
    return subprocess.Popen(
        [FREESWING, "run", *RUNS[name], "--out", str(folder / name), "--quiet"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "XDG_CACHE_HOME": str(cache)},
    )


def _finish(process) -> None:
    out, err = process.communicate(timeout=600)
    assert process.returncode == 0, err
    assert err == "", err


def _result(folder):
    summary = json.loads((folder / "summary.json").read_text())
    data = np.load(folder / "data.npz")
    summary["timings"] = {k: v for k, v in summary["timings"].items() if k not in CLOCK_KEYS}
    # Which run converted a mesh and which found it cached is the race's to decide.
    summary["notes"] = [re.sub(r": \d+ converted now, \d+ from the cache", "", n)
                        for n in summary["notes"]]  # fmt: skip
    return {k: v for k, v in summary.items() if k not in CLOCK_KEYS}, data


def test_eight_runs_at_once_are_the_runs_made_one_by_one(tmp_path):
    skip_unless_robots(["example-robot-data", "trimesh"])
    together, alone = tmp_path / "together", tmp_path / "alone"
    started = [_start(name, together, tmp_path / "cache") for name in RUNS]
    for process in started:
        _finish(process)
    for name in RUNS:
        _finish(_start(name, alone, tmp_path / "cache_alone"))
    for name in RUNS:
        names = sorted(p.name for p in (together / name).iterdir())
        assert names == sorted(p.name for p in (alone / name).iterdir())
        (summary_a, data_a), (summary_b, data_b) = _result(together / name), _result(alone / name)
        assert summary_a == summary_b, name
        assert sorted(data_a.files) == sorted(data_b.files)
        for key in data_a.files:
            np.testing.assert_array_equal(data_a[key], data_b[key], err_msg=f"{name}: {key}")
    # The shared cache holds whole conversions only: no scratch folder left behind.
    assert not [p for p in (tmp_path / "cache" / "freeswing" / "meshes").iterdir()
                if p.name.startswith(".tmp-")]  # fmt: skip
