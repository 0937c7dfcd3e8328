"""The pipeline's inputs an adversarial review found accepted or failing raw (output file
names, sweep outcomes and values, time axes, a joint the arm lacks, path shapes): each is
one FreeswingError sentence naming it, before any work; the valid input still works."""

from __future__ import annotations

import math

import numpy as np
import pytest
from refusals import remade

from freeswing.diagrams.scenario import shipped_scenario
from freeswing.experiments import error_dynamics, failure, reach
from freeswing.scenarios.output import OutputFolder
from freeswing.sweeps import runner, variations
from freeswing.systems.arguments import FreeswingError

NAN, INF = math.nan, math.inf
BAD_NAMES = ["../x", "/etc/x", "a\x00b", "sub/x.txt", "", ".", ".."]
FIGURE7 = shipped_scenario("figure7")
PLAIN = r"must be one plain file name inside the folder \(not empty, no '/', not '\.' or '\.\.', "


@pytest.fixture
def folder(tmp_path):
    return OutputFolder(tmp_path / "run", "test")


def _nothing_written(tmp_path):
    """Only the folder's own name (or nothing) beside it: no file outside, no staging."""
    assert sorted(p.name for p in tmp_path.iterdir()) in ([], ["run"])
    assert not (tmp_path / "run").exists() or not any((tmp_path / "run").iterdir())


@pytest.mark.parametrize("name", BAD_NAMES)
def test_write_file_refuses_a_name_that_is_not_one_plain_name(name, folder, tmp_path):
    with pytest.raises(FreeswingError, match=r"^OutputFolder\.write_file\(\): name " + PLAIN):
        folder.write_file(name, b"x")
    _nothing_written(tmp_path)


@pytest.mark.parametrize("name", BAD_NAMES)
def test_write_refuses_such_a_name_before_writing_anything(name, folder, tmp_path):
    with pytest.raises(FreeswingError, match=r"^OutputFolder\.write\(\): each name in files "):
        folder.write({"good.txt": b"1", name: b"2"})
    _nothing_written(tmp_path)


def test_a_file_name_past_the_length_limit_is_refused(folder, tmp_path):
    with pytest.raises(FreeswingError, match=r"at most 200 bytes, got 201: 'aaa"):
        folder.write_file("a" * 201, b"x")
    with pytest.raises(FreeswingError, match=r"^OutputFolder\.write\(\): .* at most 200 bytes"):
        folder.write({"a" * 201: b"x"})
    _nothing_written(tmp_path)


def test_plain_names_are_still_written(folder):
    out = folder.write({"a.txt": b"1", "..b": b"2", "c" * 200: b"3"})
    assert (out / "a.txt").read_bytes() == b"1" and (out / "..b").read_bytes() == b"2"
    assert folder.write_file("summary.json", b"{}") == out / "summary.json"
    assert sorted(p.name for p in out.iterdir()) == ["..b", "a.txt", "c" * 200, "summary.json"]


def _result(finished=None):
    variation = variations.Variation("path.t_final", (0.5,), ("0.5",))
    task = variations.expand(FIGURE7, [variation])[0]
    return runner.SweepResult._make([variation], [task], finished or {}), task


def test_counts_refuses_an_outcome_that_is_not_one():
    result, task = _result()
    assert result.counts()["completed"] == 0
    result.finished[task.key] = {"outcome": "exploded"}
    with pytest.raises(
        FreeswingError,
        match=rf"^SweepResult\.counts\(\): the outcome of task '{task.key}' must be one of "
        r"completed, .*, got 'exploded'$",
    ):
        result.counts()
    result.finished[task.key] = {"outcome": "completed"}
    assert result.counts()["completed"] == 1


def test_a_sweep_result_made_by_hand_is_checked():
    result, task = _result({})
    made = runner.SweepResult._make(result.variations, result.tasks, {task.key: {"outcome": 7}})
    for call, who in ((made.counts, "counts"), (made.table, "table")):
        with pytest.raises(
            FreeswingError, match=rf"^SweepResult\.{who}\(\): the outcome of task .* got 7$"
        ):
            call()
    with pytest.raises(FreeswingError, match=r"^SweepResult\(\): submitted must be a whole"):
        runner.SweepResult._make(result.variations, result.tasks, submitted=-1)
    with pytest.raises(FreeswingError, match=r"^SweepResult is the result of .*run_sweep\(\)"):
        runner.SweepResult(result.variations, result.tasks)  # only run_sweep makes one
    good = runner.SweepResult._make(
        result.variations, result.tasks, {task.key: {"outcome": "error"}}
    )
    assert good.counts()["error"] == 1 and good.complete


@pytest.mark.parametrize(
    "values, bad",
    [((NAN,), "nan"), ((1.0, INF), "inf"), (([1.0, -INF],), "-inf"), (({"a": [NAN]},), "nan")],
)
def test_a_variation_value_that_is_not_finite_is_refused(values, bad):
    labels = tuple(str(i) for i in range(len(values)))
    with pytest.raises(
        FreeswingError,
        match=rf"^Variation\(\): --vary path\.t_final: values must be finite where they are "
        rf"numbers, got {bad} ",
    ):
        variations.Variation("path.t_final", values, labels)


def test_a_vary_past_the_float_range_is_refused_and_finite_ones_taken():
    with pytest.raises(
        FreeswingError, match=r"^parse_vary\(\): --vary path\.t_final: .* got inf \(in the value"
    ):
        variations.parse_vary("path.t_final=1e999")
    assert variations.Variation("path.t_final", (1.0, [2, 3.5]), ("1", "x")).values[0] == 1.0
    assert variations.parse_vary("path.t_final=1,2.5").values == (1, 2.5)


@pytest.mark.parametrize(
    "call, who",
    [
        (lambda t: error_dynamics.exact_error(t, [0.1], 4.0), "exact_error"),
        (lambda t: reach.approach_factor(t, 4.0), "approach_factor"),
    ],
)
def test_times_that_decrease_are_refused(call, who):
    with pytest.raises(
        FreeswingError,
        match=rf"^{who}\(\): times must not decrease, got 2 s then 1 s \(entries 1 and 2\)$",
    ):
        call([0.0, 2.0, 1.0])
    assert call([0.0, 0.5, 0.5, 1.0]).shape[0] == 4  # a time may repeat


def test_a_failed_joint_the_arm_lacks_is_refused():
    with pytest.raises(
        FreeswingError,
        match=r"^planar_failure_scenario\(\): joint must be a joint of the paper's 3-joint arm "
        r"\(1\.\.3\), got 10$",
    ):
        failure.planar_failure_scenario("line", "vertical", 10, 1.0, "told")
    scenario = failure.planar_failure_scenario("line", "vertical", 3, 1.0, "told")
    assert scenario.failure.actuator == "motor3"


def test_the_command_line_may_still_fail_a_joint_of_a_longer_arm():
    from freeswing.scenarios import failure as command
    from freeswing.scenarios.common import Parser

    parser = Parser(prog="freeswing failure")
    command.add_arguments(parser)
    args = parser.parse_args(
        ["--joint", "4", "--set", "model.lengths=[1, 1, 1, 1]", "--set", "model.masses=[1,1,1,1]"]
    )
    scenario, _ = command._planar_scenario(args)
    assert scenario.failure.actuator == "motor4" and len(scenario.model.lengths) == 4


@pytest.fixture(scope="module")
def region_map():
    from freeswing.experiments import regions

    return regions.paper_region_study(2).region_map


@pytest.mark.parametrize(
    "points, shape",
    [(np.zeros((4, 3)), r"\(4, 3\)"), (np.zeros((4, 1)), r"\(4, 1\)"), (np.zeros(4), r"\(4,\)")],
)
def test_a_region_figure_path_that_is_not_n_by_2_is_refused(points, shape, region_map):
    from freeswing.plots.regions import draw_regions_figure

    with pytest.raises(FreeswingError, match=r"^draw_regions_figure\(\): paths"):
        draw_regions_figure(region_map, "t", {"a": points})
    with pytest.raises(FreeswingError, match=rf"paths\['a'\] must be \(N, 2\) points, .*{shape}$"):
        from freeswing.plots import regions as module

        module._check_paths({"a": points})  # what the package's own calls meet


def test_a_region_figure_of_n_by_2_paths_is_drawn(region_map):
    from matplotlib.figure import Figure

    from freeswing.plots.regions import draw_regions_figure

    figure = draw_regions_figure(region_map, "t", {"a": [[0.0, 0.0], [0.1, 0.2]], "b": [[0, 1]]})
    assert isinstance(figure, Figure)


@pytest.fixture(scope="module")
def short_run():
    import dataclasses

    from freeswing.runner.run import run

    path = dataclasses.replace(FIGURE7.path, t_final=0.3)
    return run(dataclasses.replace(FIGURE7, path=path, certify="skip"))


def test_a_run_whose_log_times_decrease_is_refused(short_run):

    # Pass 9: the Log itself refuses them, before a Run is made of it.
    with pytest.raises(FreeswingError, match=r"^Log\(\): times must be finite and not decrease"):
        remade(short_run.log, times=short_run.log.times[::-1].copy())
    assert remade(short_run).outcome == short_run.outcome


def test_the_exact_error_must_be_at_the_run_s_log_times(short_run):
    from matplotlib.figure import Figure

    from freeswing.plots.tracking import draw_error_dynamics_figure

    t, e = short_run.log.times, np.zeros_like(short_run.tip)
    with pytest.raises(
        FreeswingError,
        match=r"^draw_error_dynamics_figure\(\): exact's times must be the run's log times, "
        r"got 1 s for the log's 0 s \(sample 0\)$",
    ):
        draw_error_dynamics_figure(short_run, (t + 1.0, e), "t")
    assert isinstance(draw_error_dynamics_figure(short_run, (t, e), "t"), Figure)


@pytest.mark.parametrize("joints", [(), ("joint2", "joint2")])
def test_a_joint_path_table_of_no_joint_or_one_twice_is_refused(joints, short_run):
    from freeswing.experiments.pictures import joint_path_table

    with pytest.raises(
        FreeswingError,
        match=r"^joint_path_table\(\): joints must name one or more of the run's joints, each "
        r"once, got \[",
    ):
        joint_path_table(short_run, joints)
    assert set(joint_path_table(short_run, ("joint3",))) >= {"t_s", "q_joint3_deg"}


def test_an_arm_drawing_whose_path_is_not_planar_points_is_refused():
    import dataclasses

    from freeswing.experiments.pictures import arm_drawing
    from freeswing.plots.pictures import draw_arm_figure

    drawing = arm_drawing(FIGURE7, [0.1, 1.0, -1.7])
    bad = dataclasses.replace(drawing, path=np.zeros((5, 1)))
    with pytest.raises(
        FreeswingError,
        match=r"^draw_arm_figure\(\): drawings\['a'\] must have a path of \(N, 2\) points in "
        r"the arm's plane, got one of shape \(5, 1\)$",
    ):
        draw_arm_figure({"a": bad}, "t")
    assert draw_arm_figure({"a": drawing}, "t") is not None


def test_a_failure_after_the_run_is_noted():
    """Pass 8: a scenario's failure.time past the run's end completed without a word."""
    from freeswing.diagrams.scenario import with_value
    from freeswing.experiments.failure import planar_failure_scenario
    from freeswing.runner import run

    scenario = with_value(
        planar_failure_scenario("line", "horizontal", 3, 100.0, "told"), "path.t_final", 0.3
    )
    result = run(scenario)
    assert result.outcome == "completed"
    assert (
        "the failure of motor3 at t = 100 s comes after the run's end (0.3 s): the actuator "
        "never failed"
    ) in result.summary["notes"]
