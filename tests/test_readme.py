"""The README stays true: its example runs and its Quick start holds two commands."""

import re
from pathlib import Path

import numpy as np
from cli_helpers import run_python_block

README = Path(__file__).resolve().parents[1] / "README.md"


def section(title: str) -> str:
    text = README.read_text()
    start = text.index(title)
    end = text.find("\n## ", start + 1)
    return text[start : end if end > 0 else None]


def test_quick_start_holds_exactly_two_commands():
    block = re.search(r"```bash\n(.*?)```", section("## Quick start"), re.S).group(1)
    commands = [line for line in block.splitlines() if line.strip() and not line.startswith("#")]
    assert len(commands) == 2
    assert "freeswing reproduce" in commands[0]
    assert "pytest" in commands[1]


def test_composition_example_runs_and_tracks(tmp_path):
    result = run_python_block(section("## Composing the controller"), tmp_path, timeout=120)
    assert result.returncode == 0, result.stderr
    tip_line = next(line for line in result.stdout.splitlines() if line.startswith("tip"))
    tip = np.array([float(x) for x in re.findall(r"[-+0-9.e]+", tip_line.split(":")[1])])
    np.testing.assert_allclose(tip, [0.5, 0.0], atol=1e-5)
    measure = float(result.stdout.split("min det(D D^T):")[1])
    assert measure > 1e-3


def test_scenario_example_runs_and_its_yaml_loads(tmp_path):
    """The 'A run is a value' section: the Python example and the YAML form agree."""
    from freeswing.diagrams.scenario import CirclePath, PlanarArmModel, Scenario, scenario_from_yaml

    text = section("## A run is a value")
    result = run_python_block(text, tmp_path)
    assert result.returncode == 0, result.stderr
    first = result.stdout.splitlines()[0].split()
    assert first[0] == "completed" and float(first[3]) <= 1e-6
    yaml_text = re.search(r"```yaml\n(.*?)```", text, re.S).group(1)
    expected = Scenario(
        name="table2_circle",
        model=PlanarArmModel(lengths=[1.5, 1.0, 0.5], masses=[3.0, 2.0, 1.0], plane="vertical"),
        path=CirclePath(center=[0.0, 0.0], radius=1.5, t_final=5.0),
    )
    assert scenario_from_yaml(yaml_text) == expected
