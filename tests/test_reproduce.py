"""`freeswing reproduce`: every figure folder, in an output folder, nothing else touched."""

import json

from cli_helpers import freeswing

FOLDERS = [f"figure{n}" for n in range(2, 11)] + ["hold", "error_dynamics", "off_region"]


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
        assert {"figure.png", "figure.svg", "data.npz", "summary.json"} <= files, name
        summary = json.loads((out / name / "summary.json").read_text())
        assert summary["freeswing_command"] == "reproduce"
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
