"""The argument checks of freeswing.sweeps, freeswing.runner and freeswing.scenarios:
every bad value is one FreeswingError sentence naming the function and the argument."""

import argparse
import math

import numpy as np
import pytest

from freeswing.diagrams.scenario import Scenario
from freeswing.runner import notes, summary
from freeswing.runner import run as run_scenario
from freeswing.scenarios import common, files, output, reproduce, reproduce_real_arms
from freeswing.scenarios import run as run_command
from freeswing.sweeps import runner, tables, tasks, variations, workers
from freeswing.systems.arguments import FreeswingError

NAN = math.nan
ARGS = argparse.Namespace(quiet=True, animate=False, update_figures=False)


@pytest.mark.parametrize(
    "call, needle",
    [
        # The findings of the review and the fuzz harness.
        (lambda: runner.close_client(None), r"close_client\(\): client must be a dask"),
        (lambda: runner.close_client("x"), r"close_client\(\): client must be a dask"),
        (lambda: runner.local_client(10**9), r"local_client\(\): workers 1000000000 is more"),
        (lambda: runner.local_client(0), r"local_client\(\): workers must be at least 1, got 0"),
        (lambda: runner.local_client(-1), r"local_client\(\): workers must be at least 1"),
        (lambda: runner.local_client(2.0), r"local_client\(\): workers must be a whole number"),
        (lambda: tables.read_rows(None), r"read_rows\(\): filename must be a string or a path"),
        (lambda: tables.read_rows(True), r"read_rows\(\): filename must be"),
        (lambda: tasks.metric_list(None), r"metric_list\(\): metric must be a string or a list"),
        (lambda: tasks.metric_list([1.0, "a"]), r"metric_list\(\): metric must be"),
        (lambda: tasks.metric_list([]), "--metric needs at least one column name"),
        (lambda: variations.combinations(None), r"combinations\(\): variations must be a list"),
        (lambda: variations.combinations("x"), r"combinations\(\): variations must be a list"),
        (lambda: variations.combinations([]), "a sweep needs at least one --vary"),
        (lambda: variations.plot_keys(None), r"plot_keys\(\): variations must be a list"),
        (lambda: variations.plot_keys([1.0, "a"]), r"plot_keys\(\): variations must be a list"),
        (lambda: workers.dask_setup(None), r"dask_setup\(\): worker must be a Worker, got None"),
        (
            lambda: notes.joint_limit_margins(NAN, np.zeros((2, 3))),
            r"joint_limit_margins\(\): plant must be a finalized MultibodyPlant, got nan",
        ),
        (
            lambda: summary.damped_samples(NAN, None, np.zeros((1, 3)), np.zeros((1, 3)), 0.1),
            r"damped_samples\(\): plant must be a finalized MultibodyPlant, got nan",
        ),
        (
            lambda: summary.orientation_errors(np.zeros((2, 3, 3)), np.zeros((2, 4)), None),
            r"orientation_errors\(\): end_effector must be an EndEffector, got None",
        ),
        (
            lambda: summary.orientation_errors(NAN, NAN, None),
            r"orientation_errors\(\): rotations must be an array of finite numbers of shape "
            r"\(N, 3, 3\), got nan",
        ),
        (
            lambda: summary.rating_ratios(NAN, NAN),
            r"rating_ratios\(\): peaks must be an array of numbers",
        ),
        (
            lambda: summary.rating_ratios([[1.0]], [1.0]),
            r"rating_ratios\(\): peaks must be an array of numbers of shape \(N,\), got shape",
        ),
        (
            lambda: summary.rating_ratios(["a"], [1.0]),
            r"rating_ratios\(\): peaks must be an array of numbers",
        ),
        # Counts, ranges and sizes.
        (
            lambda: notes.judge_start(np.zeros(3), np.zeros((3, 1)), np.zeros((3, 1)), NAN),
            r"judge_start\(\): t_final must be a finite number >= 0, got nan",
        ),
        (
            lambda: notes.judge_start(np.zeros(3), np.zeros((2, 1)), np.zeros((3, 1)), 1.0),
            r"judge_start\(\): torque must be of shape \(N, nu\) with N = 3 as in times",
        ),
        (lambda: notes.saturation_notes({}), r"saturation_notes\(\): summary must be a run's"),
        (lambda: notes.rating_notes({"actuator_names": []}), r"rating_notes\(\): summary .*lacks"),
        (lambda: common.progress_bar(NAN, "x"), r"progress_bar\(\): total must be a finite"),
        (lambda: common.progress_bar(-1, "x"), r"progress_bar\(\): total must be a finite"),
        (lambda: common.progress(None, "x"), r"progress\(\): args must be a Namespace, got None"),
        (
            lambda: common.arm_from_arguments(ARGS, "sideways"),
            r"arm_from_arguments\(\): plane must be one of 'horizontal', 'vertical'",
        ),
        (lambda: common.add_command(None, common), r"add_command\(\): commands must be a"),
        (lambda: common.script_main("x"), r"script_main\(\): module must be a module, got 'x'"),
        (lambda: output.OutputFolder(None, "run"), r"OutputFolder\(\): path must be a string or"),
        (
            lambda: run_command.apply_overrides(Scenario(), "hold_time=1"),
            r"apply_overrides\(\): settings must be a list of strings",
        ),
        (lambda: run_command.run(None), r"run\(\): args must be a Namespace, got None"),
        (lambda: files.scenario_files({"a": 1}), r"scenario_files\(\): scenarios must be a"),
        (
            lambda: files.sweep_files(
                None, {}, "", metric="m", keys=[], zip=False, started=0.0, command="sweep"
            ),
            r"sweep_files\(\): result must be a SweepResult, got None",
        ),
        (
            lambda: reproduce.hold_figure(None, None, {}),
            r"hold_figure\(\): args must be a Namespace, got None",
        ),
        (
            lambda: reproduce.off_region_figure(ARGS, "x", {}),
            r"off_region_figure\(\): cache must be a RegionCache or None, got 'x'",
        ),
        (
            lambda: reproduce.tracking_figure(ARGS, 11, "caption", None, {}),
            r"tracking_figure\(\): number must be one of 7, 8, 9, 10, got 11",
        ),
        (
            lambda: reproduce.region_figure(ARGS, 2, "II", 3, None, {}),
            r"region_figure\(\): \(number, table, passive\) must be one of the paper's",
        ),
        (
            lambda: reproduce.failure_figure(ARGS, "square", None, {}),
            r"failure_figure\(\): path must be one of 'line', 'circle', got 'square'",
        ),
        (
            lambda: reproduce.real_failure_figure(ARGS, "kuka_failure", None, {}),
            r"real_failure_figure\(\): name must be one of panda_failure, ur5_failure",
        ),
        (
            lambda: reproduce.run_studies(ARGS, {}, None),
            r"run_studies\(\): bar must be a tqdm progress bar, got None",
        ),
        (lambda: reproduce.format_table([{}]), r"format_table\(\): rows must be the jobs' rows"),
        (
            lambda: reproduce_real_arms.real_arm_figure(ARGS, "kuka", None, {}),
            r"real_arm_figure\(\): folder must be one of panda_pose",
        ),
        (
            lambda: run_scenario(Scenario(), progress=5),
            r"progress must be a function progress\(t, duration\), got 5",
        ),
        (lambda: run_scenario(Scenario(), cache="x"), r"cache must be a RegionCache, got 'x'"),
        (lambda: variations.Variation("x", "x", "x"), r"Variation\(\): values must be a tuple"),
        (
            lambda: variations.expand(Scenario(), [], progress=5),
            r"progress must be a function \(done, total\) or None, got 5",
        ),
        (
            lambda: tasks.empty_row("k", "completed", "m"),
            r"empty_row\(\): outcome must be one of 'refused', 'error', got 'completed'",
        ),
        (
            lambda: runner.check_workers(True),
            r"check_workers\(\): workers must be a whole number or None, got True",
        ),
        (
            lambda: runner.run_sweep(
                Scenario(), [variations.parse_vary("hold_time=0,1")], workers=10**9
            ),
            r"workers \(--workers\) 1000000000 is more processes than this machine runs well",
        ),
        (
            lambda: runner.run_sweep(
                Scenario(), [variations.parse_vary("hold_time=0,1")], client="x"
            ),
            r"client must be a dask.distributed Client",
        ),
    ],
)
def test_bad_arguments_are_one_sentence(call, needle):
    with pytest.raises(FreeswingError, match=needle) as error:
        call()
    assert "\n" not in str(error.value)


def test_run_task_still_never_raises():
    for value in (None, 5, [1.0, "a"], "x"):
        row = tasks.run_task(value)
        assert row["outcome"] == "error"


def test_valid_calls_still_work(tmp_path):
    assert tasks.metric_list("max_abs_torque_Nm,sim_seconds") == [
        "max_abs_torque_Nm",
        "sim_seconds",
    ]
    assert tasks.metric_list(("sim_seconds",)) == ["sim_seconds"]
    radius = variations.parse_vary("path.radius=0.5:1.5:3")
    angle = variations.parse_vary("initial.passive_angle_deg=0,90")
    assert len(variations.combinations([radius, angle])) == 6
    assert len(variations.combinations((radius, angle))) == 6
    assert variations.plot_keys([radius, angle]) == ["path.radius"]
    assert variations.plot_keys([radius, angle], keys=["initial.passive_angle_deg"]) == [
        "initial.passive_angle_deg"
    ]
    rows = [{"task": "a", "path.radius": 0.5, "outcome": "completed"}]
    table = tables.rows_table(rows, [variations.parse_vary("path.radius=0.5")])
    (tmp_path / "t.parquet").write_bytes(tables.parquet_bytes(table))
    assert tables.read_rows(tmp_path / "t.parquet")[0]["task"] == "a"
    assert tables.read_rows(str(tmp_path / "t.parquet"))[0]["outcome"] == "completed"
    ratios = summary.rating_ratios(np.array([1.0, 2.0]), np.array([2.0, np.inf]))
    assert ratios == {"max_torque_to_rating": 0.5, "torque_to_rating_per_actuator": [0.5, None]}
    assert summary.rating_ratios([], [1.0])["torque_to_rating_per_actuator"] == []
    out, sentence = notes.judge_start(np.linspace(0, 1, 10), np.ones((10, 1)), np.ones((10, 2)), 1)
    assert sentence is None and not out["poor"]
    runner.check_workers(None)
    runner.check_workers(0)
    common.progress(argparse.Namespace(quiet=True), "quiet")
    folder = output.OutputFolder(tmp_path / "out", "run")
    assert folder.path == tmp_path / "out"


def test_a_sweep_on_a_local_cluster_still_runs():
    """dask_setup runs in each worker with the Worker it is given (the annotation)."""
    result = runner.run_sweep(
        Scenario(certify="skip"), [variations.parse_vary("hold_time=0,0.5")], workers=1
    )
    assert result.complete and len(result.rows) == 2
