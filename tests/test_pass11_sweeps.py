"""Pass 11 of the review, the sweeps:

- a done row that run_sweep takes must hold, in each result column, what a real row holds
  there (text, a flag, a finite number, or None), refused before any task runs;
- a Task's key is the key of its YAML text and its YAML is its scenario's;
- a range whose step or values pass the float range is refused as typed;
- a value listed twice in a Variation is named by its value, not its label;
- ``reproduce --out ''`` and ``sweep --out ''`` say what ``run --out ''`` says.
"""

import dataclasses
import hashlib

import numpy as np
import pytest
from cli_helpers import assert_one_sentence, freeswing
from refusals import remade

from freeswing.diagrams.scenario import dump_scenario, shipped_scenario, with_value
from freeswing.sweeps import runner
from freeswing.sweeps import tasks as sweep_tasks
from freeswing.sweeps.variations import Task, Variation, expand, parse_vary
from freeswing.systems.dynamics import FreeswingError

FIGURE7 = shipped_scenario("figure7")
T_FINAL = "path.t_final=0.3,0.4"


@pytest.fixture
def ran(monkeypatch):
    """The YAML texts of the tasks run_sweep runs (each a row of outcome error, at once)."""
    texts = []

    def task(scenario_yaml):
        texts.append(scenario_yaml)
        key = hashlib.sha256(scenario_yaml.encode()).hexdigest()[:16]
        return sweep_tasks.empty_row(key, "error", "not run")

    monkeypatch.setattr(runner, "run_task", task)
    return texts


def _real_row(key: str) -> dict:
    """A row as a completed task has it (the values are made up, their types are not)."""
    return {
        "task": key,
        "outcome": "completed",
        "message": "earlier",
        "stop_time_s": None,
        "certified": True,
        "max_tracking_error_m": 0.001,
        "final_tracking_error_m": 0.0005,
        "max_abs_torque_Nm": 12.5,
        "q1_max_travel_turns": 1,
        "min_singularity_measure": 0.3,
        "sim_seconds": 0.4,
        "wall_seconds": 0.2,
        "task_seconds": 0.25,
        "finished_at": "2024-01-01T00:00:00.000000+00:00",
    }


# 1. a done row's columns ---------------------------------------------------------------


@pytest.mark.parametrize(
    ("column", "value", "kind"),
    [
        ("max_abs_torque_Nm", "lots", "a finite number >= 0 or None"),
        ("stop_time_s", True, "a finite number >= 0 or None"),
        ("stop_time_s", -5.0, "a finite number >= 0 or None"),  # pass 12
        ("task_seconds", float("nan"), "a finite number >= 0 or None"),
        ("sim_seconds", [1.0], "a finite number >= 0 or None"),
        ("min_singularity_measure", "x", "a finite number or None"),
        ("certified", "yes", "true, false or None"),
        ("certified", 1, "true, false or None"),
        ("message", 3, "text or None"),
        ("finished_at", 1.5, "text or None"),
    ],
)
def test_a_done_row_whose_column_holds_another_type_is_refused_before_any_task_runs(
    ran, column, value, kind
):
    good = expand(FIGURE7, [parse_vary(T_FINAL)])
    row = _real_row(good[1].key)
    row[column] = value
    with pytest.raises(FreeswingError) as refusal:
        runner.run_sweep(FIGURE7, [parse_vary(T_FINAL)], workers=0, done=[row])
    message = str(refusal.value)
    assert "\n" not in message
    assert message == (
        f"run_sweep(): done: the {column} of task '{good[1].key}' must be {kind}, got {value!r}"
    )
    assert ran == []


def test_a_done_row_of_real_types_is_taken_and_one_of_another_task_is_not_checked(ran):
    good = expand(FIGURE7, [parse_vary(T_FINAL)])
    row = _real_row(good[0].key)
    bare = {"task": good[1].key, "outcome": "refused", "message": "no"}  # columns left out
    foreign = {**_real_row("0123456789abcdef"), "max_abs_torque_Nm": "lots"}  # not ours
    result = runner.run_sweep(FIGURE7, [parse_vary(T_FINAL)], workers=0, done=[row, bare, foreign])
    assert ran == [] and result.skipped == 2
    assert result.rows[0]["max_abs_torque_Nm"] == 12.5
    assert result.rows[0]["q1_max_travel_turns"] == 1
    assert result.rows[1]["max_abs_torque_Nm"] is None
    assert result.table().num_rows == 2


def test_every_result_column_has_a_kind():
    for column in sweep_tasks.RESULT_COLUMNS:
        assert sweep_tasks.column_kind(column, None) is None
    real = _real_row("k")
    for column in sweep_tasks.RESULT_COLUMNS:
        assert sweep_tasks.column_kind(column, real[column]) is None, column
    with pytest.raises(FreeswingError, match="'speed' is not a result column"):
        sweep_tasks.column_kind("speed", 1.0)


# 2. a Task's fields agree ------------------------------------------------------------------


def test_a_task_whose_key_is_not_its_yamls_is_refused():
    task = expand(FIGURE7, [parse_vary(T_FINAL)])[0]
    expected = hashlib.sha256(task.yaml.encode()).hexdigest()[:16]
    with pytest.raises(FreeswingError) as refusal:
        remade(task, key="0" * 16)
    assert str(refusal.value) == (
        f"Task(): key '{'0' * 16}' is not the key of its YAML text ('{expected}', yaml_key(yaml))"
    )


def test_a_task_is_made_by_expand_only():
    """A Task says its YAML is its scenario's, which only expand knows (it wrote it)."""
    task = expand(FIGURE7, [parse_vary(T_FINAL)])[1]
    assert task.yaml == dump_scenario(with_value(FIGURE7, "path.t_final", 0.4))
    for call in (
        lambda: Task(-1, (), FIGURE7, "", ""),
        lambda: dataclasses.replace(task, yaml="name: other"),
        lambda: dataclasses.replace(task, scenario=with_value(FIGURE7, "path.t_final", 9.0)),
    ):
        with pytest.raises(FreeswingError) as refusal:
            call()
        assert str(refusal.value) == (
            "Task is the result of freeswing.sweeps.expand(); it is not built or changed by "
            "hand (dataclasses.replace included): call freeswing.sweeps.expand()"
        )


def test_expand_writes_each_tasks_yaml_once(monkeypatch):
    import freeswing.sweeps.variations as variations

    calls = []
    original = variations.dump_scenario

    def counting(scenario):
        calls.append(1)
        return original(scenario)

    monkeypatch.setattr(variations, "dump_scenario", counting)
    tasks = expand(FIGURE7, [parse_vary("path.t_final=0.3:0.6:4")])
    assert len(calls) == 4 and len({t.key for t in tasks}) == 4


# 3. ranges past the float range ----------------------------------------------------------


@pytest.mark.parametrize(
    "text",
    [
        "path.t_final=1e308:-1e308:3",
        "path.t_final=-1e308:1e308:2",
        "path.t_final=-1.7e308:1.7e308:5",
    ],
)
def test_a_range_past_the_float_range_is_refused_as_typed(text):
    with pytest.raises(FreeswingError) as refusal:
        parse_vary(text)
    assert (
        str(refusal.value)
        == f"parse_vary(): --vary {text}: the range's values pass the float range"
    )


def test_a_wide_range_within_floats_still_gives_its_values():
    variation = parse_vary("path.t_final=-8e307:8e307:5,1e308:9e307:2")
    assert variation.values == (-8e307, -4e307, 0.0, 4e307, 8e307, 1e308, 9e307)
    assert all(np.isfinite(variation.values))
    assert parse_vary("path.t_final=0.7:1.3:13").values[1] == 0.75


# 4. a value listed twice ---------------------------------------------------------------


def test_a_value_given_twice_is_named_by_its_value():
    with pytest.raises(FreeswingError) as refusal:
        Variation(key="path.t_final", values=(0.1, 0.1), labels=("a", "b"))
    assert str(refusal.value) == (
        "Variation(): --vary path.t_final lists the value 0.1 twice (labelled 'a' and 'b')"
    )
    with pytest.raises(FreeswingError) as refusal:
        parse_vary("path.t_final=0.1,1e-1")
    assert str(refusal.value) == "parse_vary(): --vary path.t_final lists the value 0.1 twice"
    with pytest.raises(FreeswingError) as refusal:
        Variation(key="path.start", values=([0.5, 0], [0.5, 0]), labels=("p", "q"))
    assert str(refusal.value) == (
        "Variation(): --vary path.start lists the value [0.5, 0] twice (labelled 'p' and 'q')"
    )


# 5. an empty --out -----------------------------------------------------------------------


@pytest.mark.parametrize(
    "argv",
    [
        ["run", "figure7"],
        ["reproduce"],
        ["sweep", "figure7", "--vary", T_FINAL, "--workers", "0"],
    ],
)
def test_an_empty_out_is_the_same_sentence_for_every_command(argv, tmp_path):
    result = freeswing(*argv, "--out", "", "--quiet", cwd=tmp_path)
    assert_one_sentence(result, "--out must name a folder, got ''")
    assert result.err.strip() == "freeswing: error: --out must name a folder, got ''"
    assert list(tmp_path.iterdir()) == []
