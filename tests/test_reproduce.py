"""`freeswing reproduce`: every figure folder, in an output folder, nothing else touched."""

import json

import pytest
from cli_helpers import assert_one_sentence, freeswing

# The whole of reproduce and the failure comparisons: the long group (.ci/run).
pytestmark = pytest.mark.long

FOLDERS = [f"figure{n}" for n in range(2, 11)] + [
    "failure_line",
    "failure_circle",
    "hold",
    "error_dynamics",
    "off_region",
    "rest",
    "arm",
    "joint_paths",
    "reach",
    "study_start_pose",
    "study_survival",
    "study_model_error",
    # The real arms (the robots extra).
    "panda_pose",
    "ur5_pointing",
    "ur5_line",
    "ur5_circle",
    "passive_joints",
    "posture",
    "panda_failure",
    "ur5_failure",
]


def test_reproduce_writes_every_figure_into_its_output_folder(tmp_path):
    result = freeswing("reproduce", "--quiet", cwd=tmp_path, timeout=900)
    assert result.code == 0, result.err
    assert result.err == ""
    # The default folder is out/reproduce of where it runs, and nothing else appears.
    assert [p.name for p in tmp_path.iterdir()] == ["out"]
    out = tmp_path / "out" / "reproduce"
    assert sorted(p.name for p in out.iterdir()) == sorted([*FOLDERS, "summary.json"])
    for name in FOLDERS:
        files = {p.name for p in (out / name).iterdir()}
        data = "results.csv" if name.startswith("study_") else "data.csv"
        assert {"figure.png", "figure.svg", data, "summary.json"} <= files, name
        summary = json.loads((out / name / "summary.json").read_text())
        assert "freeswing_command" in summary
    index = json.loads((out / "summary.json").read_text())
    rows = {row["figure"]: row for row in index["figures"]}
    assert rows[9]["max_tracking_error_m"] <= 1e-6
    assert rows[2]["nonsingular_radius_intervals"][0][0] == 0.0
    assert rows["error_dynamics"]["max_deviation_from_exact_m"] < 1e-8
    off = json.loads((out / "off_region" / "summary.json").read_text())
    assert {r["exact_outcome"] for r in off["radii"].values()} == {"singularity"}
    # The table printed on stdout names every paper figure.
    for number in range(2, 11):
        assert any(line.split()[:1] == [str(number)] for line in result.out.splitlines())


def test_the_failure_comparison_makes_the_papers_case(tmp_path):
    """Joint 3 fails at 2 s on the vertical line: only the switch recovers."""
    out = tmp_path / "f"
    result = freeswing("failure", "--out", out, "--quiet", timeout=900)
    assert result.code == 0, result.err
    s = json.loads((out / "summary.json").read_text())
    assert s["failure_time_s"] == 2.0 and s["failed_actuator"] == "motor3"
    assert 0.0 < s["detection_delay_s"] <= 0.05  # measured 2 ms
    assert s["residual_peak_without_failure_Nm"] < s["residual_threshold_Nm"] / 100
    v = s["variants"]
    assert set(v) == {"no_failure", "no_switch", "brake", "switch", "switch_plain"}
    assert (
        v["no_failure"]["outcome"] == "completed" and v["no_failure"]["max_tracking_error_m"] < 1e-6
    )
    # (iv) recovers: half a second after the switch the error is below 1e-5 m.
    assert v["switch"]["outcome"] == "completed"
    assert v["switch"]["max_error_from_0_5_s_after_switch_m"] < 1e-5
    assert v["switch"]["final_tracking_error_m"] < 1e-9
    # (ii) the law that keeps commanding the dead motor ends far from the path.
    assert (
        v["no_switch"]["outcome"] != "completed" or v["no_switch"]["final_tracking_error_m"] > 0.1
    )
    assert v["no_switch"]["max_tracking_error_m"] > 0.1
    assert (out / "scenario.yaml").read_text().count("failure:") == 1


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["--joint", "4"], "motor4"),
        (["--at", "7"], "the failure time 7 s is outside the run (0..5 s)"),
        (
            ["--set", "model.lengths=[1, 1]", "--set", "model.masses=[1, 1]", "--joint", "2"],
            "r >= m",
        ),
    ],
)
def test_failure_bad_input_is_one_sentence(tmp_path, argv, needle):
    result = freeswing("failure", *argv, "--out", tmp_path / "f", "--quiet")
    assert_one_sentence(result, needle)
    assert not (tmp_path / "f").exists()
