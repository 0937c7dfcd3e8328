"""Ranges, counts and sizes of the pipeline's public functions (runner, sweeps,
experiments, plots, scenarios): a bad value or shape is one FreeswingError sentence naming
the argument, a valid one still gives the value computed by hand here."""

from __future__ import annotations

import argparse
import dataclasses
import math
import subprocess
import types

import numpy as np
import pytest
from matplotlib.figure import Figure
from refusals import remade

from freeswing.diagrams.models import make_model_plant
from freeswing.diagrams.scenario import shipped_scenario
from freeswing.experiments import (
    error_dynamics,
    failure,
    hold,
    off_region,
    pictures,
    reach,
    real_arms,
    regions,
    studies,
)
from freeswing.plots import hold as hold_plots
from freeswing.plots import pictures as picture_plots
from freeswing.plots import regions as region_plots
from freeswing.plots import sweeps as sweep_plots
from freeswing.plots import tracking
from freeswing.runner import notes, summary
from freeswing.runner.run import run as run_scenario
from freeswing.scenarios import cli, common, files, output, reproduce, track
from freeswing.scenarios import regions as region_command
from freeswing.scenarios import run as run_command
from freeswing.sweeps import runner, tasks, variations
from freeswing.systems.arguments import FreeswingError

NAN, INF = math.nan, math.inf
FIGURE7 = shipped_scenario("figure7")
RADIUS = variations.parse_vary("path.radius=0.5:1.5:3")


def _variation(key: str, n: int) -> variations.Variation:
    return variations.Variation(key, tuple(range(n)), tuple(map(str, range(n))))


class Things:
    """What the cases need, made once and only when a case asks: a short run of Figure 7,
    its plant, a coarse region map, a drawing of the arm, an axes."""

    _cache: dict = {}

    def _get(self, name, make):
        if name not in self._cache:
            self._cache[name] = make()
        return self._cache[name]

    @property
    def run(self):
        scenario = dataclasses.replace(
            FIGURE7, path=dataclasses.replace(FIGURE7.path, t_final=0.3), certify="skip"
        )
        return self._get("run", lambda: run_scenario(scenario))

    @property
    def model(self):
        return self._get("model", lambda: make_model_plant(FIGURE7.model))

    @property
    def region_map(self):
        return self._get("map", lambda: regions.paper_region_study(2).region_map)

    @property
    def drawing(self):
        return self._get("drawing", lambda: pictures.arm_drawing(FIGURE7, [0.1, 1.0, -1.7]))

    @property
    def ax(self):
        return self._get("ax", lambda: Figure().add_subplot())

    @property
    def failing(self):
        return failure.planar_failure_scenario("line", "vertical", 3, 1.0, "told")


def _parsed(module, argv):
    parser = common.Parser(prog=f"freeswing {module.COMMAND}")
    module.add_arguments(parser)
    return parser.parse_args(argv)


CASES = {
    # runner: sizes that must agree, counts, finite numbers.
    "ratings of another size": (
        lambda t: summary.rating_ratios(np.array([1.0, 2.0]), np.array([1.0])),
        r"^rating_ratios\(\): peaks and ratings must hold one number per actuator each, got 2 "
        r"peaks and 1 ratings$",
    ),
    "a peak NaN": (
        lambda t: summary.rating_ratios([NAN], [1.0]),
        r"^rating_ratios\(\): peaks must be finite numbers >= 0 .*, got \[nan\]$",
    ),
    "a rating -1": (
        lambda t: summary.rating_ratios([1.0], [-1.0]),
        r"^rating_ratios\(\): ratings must be numbers >= 0 \(inf or 0 where unrated\), "
        r"got \[-1.0\]",
    ),
    "10**15 desired coordinates": (
        lambda t: summary.desired_parts(t.run.log, "position", 10**15),
        r"^desired_parts\(\): k must be a whole number within 1\.\.3, got 1000000000000000$",
    ),
    "times running backwards": (
        lambda t: notes.judge_start([0.0, 2.0, 1.0], np.ones((3, 1)), np.ones((3, 1)), 1.0),
        r"^judge_start\(\): times must be log times in increasing order",
    ),
    "NaN times": (
        lambda t: notes.judge_start([NAN], np.ones((1, 1)), np.ones((1, 1)), 1.0),
        r"^judge_start\(\): times must be an array of finite numbers of shape \(N,\)",
    ),
    "q of five joints for three": (
        lambda t: notes.joint_limit_margins(t.model.plant, np.zeros((2, 5))),
        r"^joint_limit_margins\(\): q must be an array of numbers of shape \(N, 3\)",
    ),
    "a rotation of ones": (
        lambda t: summary.orientation_errors(
            np.ones((1, 3, 3)), [[1.0, 0, 0, 0]], t.model.end_effector
        ),
        r"^orientation_errors\(\): rotations must be a rotation \(a RotationMatrix",
    ),
    "a quaternion of zeros": (
        lambda t: summary.orientation_errors(np.eye(3)[None], [[0.0] * 4], t.model.end_effector),
        r"^orientation_errors\(\): quaternions must be nonzero",
    ),
    "a NaN tip": (
        lambda t: summary.lost_tracking(t.run.log, np.full((len(t.run.log.times), 2), NAN)),
        r"^lost_tracking\(\): tip must be an array of finite numbers of shape \(N, m\)",
    ),
    "damping 1e300": (
        lambda t: summary.damped_samples(
            t.model.plant, t.model.end_effector, np.zeros((1, 3)), np.zeros((1, 3)), 1e300
        ),
        r"^damped_samples\(\): damping must be a finite number within 0\.\.1e\+150, got 1e\+300$",
    ),
    "a passive index 10**15": (
        lambda t: summary.hold_summary(t.model.plant, t.run.log, 0.1, [10**15]),
        r"^hold_summary\(\): passive_index must hold position indices 0\.\.2, got "
        r"\[1000000000000000\]$",
    ),
    "a limit of text in a summary": (
        lambda t: notes.saturation_notes(
            {
                "actuator_names": ["m"],
                "saturated_log_samples_per_actuator": [1],
                "torque_limits_Nm": ["x"],
            }
        ),
        r"^saturation_notes\(\): summary\['torque_limits_Nm'\] must be a list of numbers or None",
    ),
    "ratings of text in a summary": (
        lambda t: notes.rating_notes(
            {
                "actuator_names": ["m"],
                "torque_ratings_Nm": ["x"],
                "max_abs_torque_per_actuator_Nm": [1.0],
            }
        ),
        r"^rating_notes\(\): summary\['torque_ratings_Nm'\] must be a list of numbers or None",
    ),
    "a run whose tip is not its log's": (
        lambda t: remade(t.run, tip=np.zeros((3, 2))),
        r"^Run\(\): tip must be \(N, m\) with N = \d+ \(the log's samples\)",
    ),
    "a run of outcome 'bogus'": (
        lambda t: remade(t.run, outcome="bogus"),
        r"^Run\(\): outcome must be one of completed, ",
    ),
    "a run of no summary": (
        lambda t: remade(t.run, summary={}),
        r"^Run\(\): summary must be the run's \(run_summary\): its joint_names must be 3 names",
    ),
    "a run whose snapshots are past its log": (
        lambda t: remade(t.run, snapshot_indices=t.run.snapshot_indices + 10**6),
        r"^Run\(\): snapshot_indices must be log sample indices 0\.\.",
    ),
    # sweeps: counts bounded, keys and metrics once each.
    "a zipped sweep of 20,000 tasks": (
        lambda t: variations.combinations([_variation("path.radius", 20_000)], zip=True),
        r"^combinations\(\): the sweep has 20,000 tasks, more than 10,000",
    ),
    "a task index -1": (
        lambda t: variations.Task._make(-1, (), FIGURE7, "", ""),
        r"^Task\(\): index must be a whole number within 0\.\.1e\+07, got -1$",
    ),
    "a sweep result of -5 submitted": (
        lambda t: runner.SweepResult._make([RADIUS], [], submitted=-5),
        r"^SweepResult\(\): submitted must be a whole number within 0\.\.1e\+07, got -5$",
    ),
    "a metric twice": (
        lambda t: tasks.metric_list("sim_seconds,sim_seconds"),
        r"^metric_list\(\): --metric sim_seconds is given twice",
    ),
    "a key twice to plot over": (
        lambda t: variations.plot_keys([RADIUS, RADIUS]),
        r"^plot_keys\(\): --vary path.radius is given twice",
    ),
    "a timeout of inf": (
        lambda t: runner.connect("tcp://127.0.0.1:1", timeout=INF),
        r"^connect\(\): timeout must be a finite number > 0 and <= 3600, got inf$",
    ),
    "a figure of 1000 metrics": (
        lambda t: sweep_plots.draw_sweep_figure([], [RADIUS], metric=["sim_seconds"] * 1000),
        r"^draw_sweep_figure\(\): --metric sim_seconds is given twice",
    ),
    "a figure over 27e9 cells": (
        lambda t: sweep_plots.draw_sweep_figure(
            [], [_variation(k, 3000) for k in ("path.radius", "hold_time", "path.t_final")]
        ),
        r"^draw_sweep_figure\(\): the sweep has 3000 x 3000 x 3000 = 27,000,000,000 tasks, "
        r"more than 10,000",
    ),
    # experiments: directions, factors, radii, counts.
    "a zero direction": (
        lambda t: reach.predicted_reach([[0, 0]], [1], [0, 0], 1.0),
        r"^predicted_reach\(\): direction must be a nonzero vector, got \[0.0, 0.0\]$",
    ),
    "a factor of zeros": (
        lambda t: reach.predicted_reach([[0, 0]], [0.0], [1, 0], 1.0),
        r"^predicted_reach\(\): factor must not be all 0",
    ),
    "a path outside the disc": (
        lambda t: reach.predicted_reach([[5, 0]], [1], [1, 0], 1.0),
        r"^predicted_reach\(\): path_points must lie in the disc of radius 1, got a point 5 ",
    ),
    "a disc of 1e300 m": (
        lambda t: reach.predicted_reach([[0, 0]], [1], [1, 0], 1e300),
        r"^predicted_reach\(\): radius must be a finite number > 0 and <= 1e\+06, got 1e\+300$",
    ),
    "an exact error of 1e10 numbers": (
        lambda t: error_dynamics.exact_error(np.zeros(10**5), np.zeros(10**5), 1.0),
        r"^exact_error\(\): 100,000 times of 100,000 coordinates are more than 10,000,000",
    ),
    "an exact error before 0 s": (
        lambda t: error_dynamics.exact_error([-1e300, 1.0], [1.0], 1e300),
        r"^exact_error\(\): times must lie within 0\.\.1e\+09 s, got values from -1e\+300 to 1$",
    ),
    "an approach of text": (
        lambda t: reach.approach_factor(["a"], 1.0),
        r"^approach_factor\(\): times must be finite numbers",
    ),
    "an approach before 0 s": (
        lambda t: reach.approach_factor([-1.0], 1.0),
        r"^approach_factor\(\): times must lie within 0\.\.1e\+09 s",
    ),
    "an accuracy of 1e-300": (
        lambda t: error_dynamics.error_dynamics(accuracy=1e-300),
        r"^error_dynamics\(\): accuracy must be a finite number within 1e-12\.\.0.01, got 1e-300$",
    ),
    "no directions": (
        lambda t: reach.reach_study(directions=0),
        r"^reach_study\(\): directions must be a whole number within 1\.\.360, got 0$",
    ),
    "a figure twice": (
        lambda t: reach.reach_study(figures=[7, 7]),
        r"^reach_study\(\): figures must name each figure once, got \[7, 7\]$",
    ),
    "17 circles": (
        lambda t: off_region.off_region([0.1] * 17),
        r"^off_region\(\): radii must hold at most 16 radii \(two runs each\), got 17$",
    ),
    "a circle beyond the arm": (
        lambda t: off_region.off_region([4.0]),
        r"^off_region\(\): each radius must be at most 3 m \(the arm's reach\), got 4.0$",
    ),
    "a circle twice": (
        lambda t: off_region.off_region([1.2, 1.2]),
        r"^off_region\(\): radii must differ \(to 6 digits\), got \[1.2, 1.2\]$",
    ),
    "joint 10**15 fails": (
        lambda t: failure.planar_failure_scenario("line", "vertical", 10**15, 1.0, "told"),
        r"^planar_failure_scenario\(\): joint must be a whole number within 1\.\.1e\+07",
    ),
    "a failure at 1e300 s": (
        lambda t: failure.planar_failure_scenario("line", "vertical", 3, 1e300, "told"),
        r"^planar_failure_scenario\(\): at must be a finite number within 0\.\.1e\+09, got 1e\+300",
    ),
    "a period of 1e-300 s": (
        lambda t: failure.at_rate(FIGURE7, 1e-300),
        r"^at_rate\(\): period must lie within 1e-05\.\.1e\+09 s, got 1e-300$",
    ),
    "masses 1e300 times off": (
        lambda t: failure.with_mass_error(FIGURE7, 1e300),
        r"^with_mass_error\(\): factor must be a finite number within 0.001\.\.1000, got 1e\+300$",
    ),
    "a rate of 1e300 s, before any run": (
        lambda t: failure.compare(t.failing, rates={"slow": 1e300}),
        r"^compare\(\): rates\['slow'\] must lie within 1e-05\.\.1e\+09 s, got 1e\+300$",
    ),
    "17 mass errors": (
        lambda t: failure.compare(t.failing, mass_errors=[1.0 + k / 100 for k in range(17)]),
        r"^compare\(\): rates and mass_errors must add at most 16 runs, got 0 rates and 17 ",
    ),
    "a mass error twice": (
        lambda t: failure.compare(t.failing, mass_errors=[1.0, 1.0000001]),
        r"^compare\(\): mass_errors must differ \(to 6 digits\)",
    ),
    "a mass error of 1e6": (
        lambda t: failure.compare(t.failing, mass_errors=[1e6]),
        r"^compare\(\): each of mass_errors must lie within 0.001\.\.1000, got 1000000.0$",
    ),
    "a stride of 10**15": (
        lambda t: hold.hold_columns(t.run, 10**15),
        r"^hold_columns\(\): stride must be a whole number within 1\.\.1e\+07",
    ),
    "a hold of 1e300 s": (
        lambda t: hold.hold_scenario(7, 1e300),
        r"^hold_scenario\(\): hold_seconds must be a finite number > 0 and <= 600, got 1e\+300$",
    ),
    "a hold of figure 7 twice": (
        lambda t: hold.hold_after_paths(figures=[7, 7]),
        r"^hold_after_paths\(\): figures must name each figure once, got \[7, 7\]$",
    ),
    "an interval backwards": (
        lambda t: regions.intervals_text([[2.0, 1.0]]),
        r"^intervals_text\(\): each interval must be radii \[low, high\] with 0 <= low <= high",
    ),
    "a region summary of inf s": (
        lambda t: regions.summarize(t.region_map, INF),
        r"^summarize\(\): wall_seconds must be a finite number >= 0, got inf$",
    ),
    "certificates of text": (
        lambda t: regions.summarize(t.region_map, 1.0, {"line": "x"}),
        r"^summarize\(\): certificates must be a mapping of strings to PathCertificates or None",
    ),
    "a study row of the wrong kinds": (
        lambda t: studies.format_studies(
            [{"study": 1, "tasks": "x", "outcomes": 5, "completed_ranges": 3}]
        ),
        r"^format_studies\(\): each row must be a Study's row \(study a name, tasks a count",
    ),
    "a candidate joint twice": (
        lambda t: real_arms.passive_joint_study(FIGURE7, ["a", "a"]),
        r"^passive_joint_study\(\): joints must name 1 to 64 joints, each once",
    ),
    "65 candidate joints": (
        lambda t: real_arms.passive_joint_study(FIGURE7, [f"j{k}" for k in range(65)]),
        r"^passive_joint_study\(\): joints must name 1 to 64 joints, each once",
    ),
    # plots: entries, rows, paths, keywords.
    "a legend of 1001 entries": (
        lambda t: tracking.legend_columns(["a"] * 1001, 100.0),
        r"^legend_columns\(\): labels must be at most 1000 entries, got 1001$",
    ),
    "a legend entry of a million characters": (
        lambda t: tracking.legend_columns(["a" * 10**6], 100.0),
        r"^legend_columns\(\): labels must be at most 10,000 characters each, got one of "
        r"1,000,000$",
    ),
    "a legend placed twice": (
        lambda t: tracking.legend_below(t.ax, width_pt=100.0, loc="best"),
        r"^legend_below\(\): kwargs must not set loc",
    ),
    "a legend keyword that does not exist": (
        lambda t: tracking.legend_below(t.ax, width_pt=100.0, bogus=1),
        r"^legend_below\(\): kwargs must be keywords and values of matplotlib's Axes.legend",
    ),
    "an exact error of text": (
        lambda t: tracking.draw_error_dynamics_figure(t.run, (["a"], [[0.0]]), "t"),
        r"^draw_error_dynamics_figure\(\): exact must be a tuple of 2 \(an array of finite",
    ),
    "17 rows off the region": (
        lambda t: tracking.draw_off_region_figure([("a", t.run, t.run)] * 17, "t"),
        r"^draw_off_region_figure\(\): rows must hold at most 16 rows, got 17$",
    ),
    "a path of text": (
        lambda t: region_plots.draw_regions_figure(t.region_map, "t", {"a": np.array([["x"]])}),
        r"^draw_regions_figure\(\): paths must be a mapping of strings to arrays of finite",
    ),
    "three paths": (
        lambda t: region_plots.draw_regions_figure(
            t.region_map, "t", {k: np.zeros((2, 2)) for k in "abc"}
        ),
        r"^draw_regions_figure\(\): paths must hold at most 2 paths, got 3$",
    ),
    "17 held runs": (
        lambda t: hold_plots.draw_hold_figure({str(k): t.run for k in range(17)}, "t"),
        r"^draw_hold_figure\(\): runs must hold at most 16 runs \(a row each\), got 17$",
    ),
    "17 drawings": (
        lambda t: picture_plots.draw_arm_figure({str(k): t.drawing for k in range(17)}, "t"),
        r"^draw_arm_figure\(\): drawings must hold at most 16 drawings",
    ),
    # scenarios: the parser's keywords, parsed namespaces, rows, paths.
    "parents None": (
        lambda t: common.Parser(parents=None),
        r"^Parser\(\): parents must be a list of ArgumentParsers, got None$",
    ),
    "parents of text": (
        lambda t: common.Parser(parents="abc"),
        r"^Parser\(\): parents must be a list of ArgumentParsers, got 'abc'$",
    ),
    "a conflict handler 'abc'": (
        lambda t: common.Parser(conflict_handler="abc"),
        r"^Parser\(\): conflict_handler must be one of 'error', 'resolve', got 'abc'$",
    ),
    "a formatter that is no formatter": (
        lambda t: common.Parser(formatter_class=int),
        r"^Parser\(\): formatter_class must be argparse.HelpFormatter or a subclass of it",
    ),
    "no prefix characters": (
        lambda t: common.Parser(prefix_chars=""),
        r"^Parser\(\): prefix_chars must be one or more characters",
    ),
    "a parser keyword that does not exist": (
        lambda t: common.Parser(colour=True),
        r"^Parser\(\): got an unexpected keyword argument 'colour'",
    ),
    "a command line of booleans": (
        lambda t: cli.main([True]),
        r"^main\(\): argv must be a list of strings or paths or finite numbers or None, got",
    ),
    "an empty namespace": (
        lambda t: run_command.run(argparse.Namespace()),
        r"^run\(\): args must be the parsed command line of freeswing run .*, got no scenario$",
    ),
    "a track namespace without --path": (
        lambda t: track.scenario_from_arguments(argparse.Namespace(plane="horizontal")),
        r"^scenario_from_arguments\(\): args must be the parsed command line of freeswing track"
        r" .*, got no --path$",
    ),
    "an --out of 5": (
        lambda t: region_command.run(
            argparse.Namespace(**{**vars(_parsed(region_command, [])), "out": 5})
        ),
        r"^run\(\): args must be the parsed command line of freeswing regions .*, got --out 5$",
    ),
    "a table IV": (
        lambda t: common.arm_from_arguments(
            argparse.Namespace(table="IV", passive=3, lengths=None, masses=None)
        ),
        r"^arm_from_arguments\(\): args must hold the arm options .*, got --table 'IV'$",
    ),
    "a reproduce namespace without --animate": (
        lambda t: reproduce.tracking_figure(argparse.Namespace(), 7, "c", None, {}),
        r"^tracking_figure\(\): args must be .* freeswing reproduce .*, got no --animate$",
    ),
    "a region row without its intervals": (
        lambda t: reproduce.format_table([{"figure": 2, "scenario": "x"}]),
        r"^format_table\(\): the row of figure 2 must hold a scenario name and its "
        r"nonsingular_radius_intervals",
    ),
    "a tracking row of text": (
        lambda t: reproduce.format_table(
            [{"figure": 7, "scenario": "x", "max_tracking_error_m": "a"}]
        ),
        r"^format_table\(\): the row of figure 7 must hold a scenario name and its numbers",
    ),
    "an --out with a NUL": (
        lambda t: output.OutputFolder("/tmp/a\x00b", "run"),
        r"^OutputFolder\(\): --out must be a path without NUL characters",
    ),
    "a bar to 1e300": (
        lambda t: common.progress_bar(1e300, "x"),
        r"^progress_bar\(\): total must be a finite number within 0\.\.1e\+10, got 1e\+300$",
    ),
    "a variation of an object": (
        lambda t: variations.Variation("path.radius", (object(),), ("a",)),
        r"^Variation\(\): values must be YAML data",
    ),
    "a default passive joint 10**15": (
        lambda t: common.add_arm_arguments(argparse.ArgumentParser(), default_passive=10**15),
        r"^add_arm_arguments\(\): default_passive must be a passive joint of the paper's cases "
        r"\(1, 2, 3\), got 1000000000000000$",
    ),
    "a command of a module that is none": (
        lambda t: common.add_command(argparse.ArgumentParser().add_subparsers(), common),
        r"^add_command\(\): module must be a command module \(COMMAND, HELP, add_arguments, run\)",
    ),
    "a command's options added twice": (
        lambda t: [run_command.add_arguments(p) for p in [argparse.ArgumentParser()] * 2],
        r"^add_run_arguments\(\): parser must not have these options already \(argument --set: "
        r"conflicting option string: --set\)$",
    ),
    "a table of text": (
        lambda t: files.figure_files(Figure(), {}, {"a": {"x": "y"}}, "c"),
        r"^figure_files\(\): tables\['a'\] must map column names to 1-D numbers, got 'x': 'y'$",
    ),
    "a table of columns of two lengths": (
        lambda t: files.figure_files(Figure(), {}, {"a": {"x": [1, 2], "y": [1]}}, "c"),
        r"^figure_files\(\): tables\['a'\] must hold one or more columns of one length, got "
        r"lengths \[1, 2\]$",
    ),
    "a summary of an object": (
        lambda t: files.figure_files(Figure(), {"x": object()}, {}, "c"),
        r"^figure_files\(\): summary must be JSON data",
    ),
    "a sweep description of nothing": (
        lambda t: files.sweep_files(
            runner.SweepResult._make([RADIUS], []),
            {},
            "",
            metric="sim_seconds",
            keys=[],
            zip=False,
            started=0.0,
            command="sweep",
        ),
        r"^sweep_files\(\): description must be the sweep's \(variations.describe\), got one "
        r"without base_scenario$",
    ),
    "a shared run of text": (
        lambda t: reproduce.tracking_figure(
            argparse.Namespace(animate=False), 7, "c", None, {7: "x"}
        ),
        r"^tracking_figure\(\): shared must hold what reproduce's jobs computed "
        r"\(Figure 7's Run\), got 'x'$",
    ),
    "a drawing of one point": (
        lambda t: dataclasses.replace(t.drawing, points=[[0.0, 0.0, 0.0]]),
        r"^ArmDrawing\(\): points must be \(k \+ 1, 3\), a point per joint and the tip",
    ),
    "a drawing of NaN": (
        lambda t: dataclasses.replace(t.drawing, gravity=[0.0, NAN, 0.0]),
        r"^ArmDrawing\(\): gravity must be an array of finite numbers of shape \(3,\)",
    ),
    "a reach study of radius -1": (
        lambda t: reach.ReachStudy(-1.0, [], {}, {}, {}, {}),
        r"^ReachStudy\(\): radius must be a finite number > 0, got -1.0$",
    ),
    "a module that is no command": (
        lambda t: common.script_main(types.ModuleType("m")),
        r"^script_main\(\): module must be a command module \(COMMAND, add_arguments, run\)",
    ),
}


@pytest.fixture(scope="module")
def things():
    return Things()


@pytest.mark.parametrize("case", list(CASES))
def test_a_bad_value_or_shape_is_one_sentence(case, things):
    call, message = CASES[case]
    with pytest.raises(FreeswingError, match=message) as error:
        call(things)
    assert "\n" not in str(error.value)


def test_the_command_line_returns_its_exit_code(capsys):
    assert cli.main(["bogus"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("freeswing: error: argument COMMAND: invalid")
    assert "'bogus'" in err[0]
    assert cli.main([1.0, 2.0]) == 2  # numbers are words: "1.0" is no command
    assert "'1.0'" in capsys.readouterr().err
    assert cli.main(["--help"]) == 0
    assert "usage: freeswing" in capsys.readouterr().out
    assert cli.main(["--version"]) == 0
    assert capsys.readouterr().out.startswith("freeswing ")
    assert cli.main(["regions", "--resolution"]) == 2  # a usage error of a command
    assert "expected one argument" in capsys.readouterr().err
    # A number is given as its text: --kp 400 is the YAML's kp 400.
    assert cli.main(["track", "--dump-scenario", "--kp", 400]) == 0
    assert "kp: [400.0]" in capsys.readouterr().out
    assert common.script_main(track, ["--bogus"]) == 2
    assert "unrecognized arguments: --bogus" in capsys.readouterr().err


def test_the_console_script_exits_with_the_same_codes():
    from tests.cli_helpers import FREESWING

    done = subprocess.run([FREESWING, "bogus"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and len(done.stderr.strip().splitlines()) == 1
    done = subprocess.run([FREESWING, "--version"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and done.stdout.startswith("freeswing ")


def test_valid_values_still_give_their_values(things):
    # The reach along (3, 4)/5 from the origin with s = 1: the disc's radius itself.
    assert reach.predicted_reach([[0.0, 0.0]], [1.0], [3.0, 4.0], 2.0) == pytest.approx(2.0)
    # |0.5 + e| <= 1 at the start, |0.5 e| <= 1 later: e <= 0.5.
    assert reach.predicted_reach([[0.5, 0.0], [0.0, 0.0]], [1.0, 0.5], [1.0, 0.0], 1.0) == (
        pytest.approx(0.5)
    )
    # s never above 0.25: |0.25 e| <= 1 gives 4 (beyond the first guess of 2 R + |p0|).
    assert reach.predicted_reach([[0.0, 0.0]], [0.25], [1.0, 0.0], 1.0) == pytest.approx(4.0)
    # (1 + w t) e^(-w t) e0 at w = 2: 1 at 0, 2/e at 0.5 s.
    exact = error_dynamics.exact_error([0.0, 0.5], [1.0, 2.0], 4.0)
    np.testing.assert_allclose(exact, [[1.0, 2.0], [2 / math.e, 4 / math.e]])
    np.testing.assert_allclose(reach.approach_factor([0.0, 0.5], 4.0), [1.0, 2 / math.e])
    assert summary.rating_ratios([2.0, 3.0], [4.0, 0.0]) == {
        "max_torque_to_rating": 0.5,
        "torque_to_rating_per_actuator": [0.5, None],
    }
    assert summary.rating_ratios([], [1.0])["torque_to_rating_per_actuator"] == []
    parts = summary.desired_parts(things.run.log, "position", 2)
    assert parts["p"].shape == (len(things.run.log.times), 2)
    assert remade(things.run, message="again").message == "again"
    assert len(variations.combinations([_variation("path.radius", 3)], zip=True)) == 3
    assert tasks.metric_list("sim_seconds,max_abs_torque_Nm") == [
        "sim_seconds",
        "max_abs_torque_Nm",
    ]
    assert regions.intervals_text([[0.0, 0.5], [1.0, 1.25]]) == "[0.000, 0.500], [1.000, 1.250]"
    row = {"study": "s", "tasks": 2, "outcomes": {"completed": 2}, "completed_ranges": {}}
    assert studies.format_studies([row]).startswith("s ")
    table = reproduce.format_table(
        [{"figure": 2, "scenario": "x", "nonsingular_radius_intervals": [[0.0, 0.5]]}]
    )
    assert table.splitlines()[-1].endswith("[0.000, 0.500]")
    parent = common.Parser(add_help=False)
    parent.add_argument("--size", type=int, default=3)
    assert common.Parser(parents=[parent]).parse_args(["--size", "4"]).size == 4
    common.check_parsed(_parsed(track, ["--kp", "400"]), "run", track)
    scenario = failure.planar_failure_scenario("line", "vertical", 3, 1.0, "told")
    assert failure.at_rate(scenario, 0.002).controller.period == 0.002
    assert failure.with_mass_error(scenario, 1e-3).controller_model.masses[0] == pytest.approx(1e-3)
    assert hold.hold_scenario(7, 600.0).hold_time == 600.0
    figure = region_plots.draw_regions_figure(
        things.region_map, "t", {"a": [[0.0, 0.0], [0.1, 0.2]]}
    )
    assert isinstance(figure, Figure)
