"""The figures' and the experiments' arguments: each bad one is one FreeswingError sentence.

Every public function of ``freeswing.plots`` and ``freeswing.experiments`` checks its
arguments against its annotations (``systems.arguments``), and what an annotation
cannot say (a range, a size, a key) at its top. The adversarial review's findings
first, then a representative set of the checks, then valid calls that still work.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from matplotlib.figure import Figure

from freeswing.diagrams.scenario import Scenario, shipped_scenario
from freeswing.experiments import (
    error_dynamics,
    failure,
    off_region,
    paper,
    pictures,
    reach,
    real_arms,
    regions,
    studies,
)
from freeswing.experiments import hold as hold_experiments
from freeswing.plots import failure as failure_plots
from freeswing.plots import hold as hold_plots
from freeswing.plots import reach as reach_plots
from freeswing.plots import regions as region_plots
from freeswing.plots import sweeps, tracking
from freeswing.runner import run as run_scenario
from freeswing.systems.arguments import FreeswingError

NAN = math.nan

# (the call, the sentence it raises): the adversarial review's findings.
FINDINGS = {
    "off-region rows of text": (
        lambda: tracking.draw_off_region_figure("rows", "t"),
        r"draw_off_region_figure\(\): rows must be a list of tuples of 3 \(a string, a Run, "
        r"a Run\), got 'rows'",
    ),
    "a legend width -5": (
        lambda: tracking.legend_columns(["a"], -5),
        r"legend_columns\(\): width_pt must be a finite number > 0, got -5",
    ),
    "an axis label of None": (
        lambda: sweeps.axis_label(None),
        r"axis_label\(\): key must be a string, got None",
    ),
    "a zigzag paper scenario": (
        lambda: paper.paper_scenario("zigzag", "horizontal"),
        r"paper_scenario\(\): path must be one of 'line', 'circle', got 'zigzag'",
    ),
    "a paper scenario in no plane": (
        lambda: paper.paper_scenario("line", None),
        r"paper_scenario\(\): plane must be one of 'horizontal', 'vertical', got None",
    ),
    "the title of None": (
        lambda: paper.scenario_title(None),
        r"scenario_title\(\): scenario must be a Scenario, got None",
    ),
    "same_run of None": (
        lambda: paper.same_run(None, None),
        r"same_run\(\): a must be a Scenario, got None",
    ),
    "the figure number of text": (
        lambda: paper.paper_figure_number("x"),
        r"paper_figure_number\(\): scenario must be a Scenario, got 'x'",
    ),
    "intervals of text": (
        lambda: regions.intervals_text("abc"),
        r"intervals_text\(\): intervals must be a list of lists of finite numbers, got 'abc'",
    ),
    "compare None": (
        lambda: failure.compare(None),
        r"compare\(\): scenario must be a Scenario, got None",
    ),
    "the failed arm of a scenario without a failure": (
        lambda: failure.failed_arm(Scenario()),
        r"failed_arm\(\): scenario must have a failure: section, got 'scenario' without one",
    ),
    "check_failed_arm None": (
        lambda: failure.check_failed_arm(None),
        r"check_failed_arm\(\): scenario must be a Scenario, got None",
    ),
    "motor_choice None": (
        lambda: failure.motor_choice(None),
        r"motor_choice\(\): scenario must be a Scenario, got None",
    ),
    "exact bands of text": (
        lambda: regions.exact_case1_bands("x"),
        r"exact_case1_bands\(\): params must be an ArmParameters or None, got 'x'",
    ),
    "the arm title of None": (
        lambda: regions.arm_title(None),
        r"arm_title\(\): params must be an ArmParameters, got None",
    ),
    "the exact error at NaN": (
        lambda: error_dynamics.exact_error(NAN, [0.1, 0.0], 4.0),
        r"exact_error\(\): times must be finite numbers .*, got nan",
    ),
    "the saturated share below NaN": (
        lambda: off_region.saturated_share(NAN, 1.0),
        r"saturated_share\(\): result must be a Run, got nan",
    ),
}


@pytest.mark.parametrize("case", list(FINDINGS))
def test_the_reviews_findings_are_one_sentence(case):
    call, message = FINDINGS[case]
    with pytest.raises(FreeswingError, match=message):
        call()


# (the call, the sentence): the new checks, the annotations' and the explicit ones.
CHECKS = {
    "a legend font size 0": (
        lambda: tracking.legend_columns(["a"], 100.0, 0.0),
        r"legend_columns\(\): fontsize must be a finite number > 0, got 0.0",
    ),
    "legend labels holding a number": (
        lambda: tracking.legend_columns(["a", 1.0], 100.0),
        r"legend_columns\(\): labels must be a list of strings, got \['a', 1.0\]",
    ),
    "a legend width of a billion": (
        lambda: tracking.legend_columns(["a"], 10**9),
        r"legend_columns\(\): width_pt must be at most 100000 points, got 1000000000",
    ),
    "a legend on no axes": (
        lambda: tracking.legend_below(object(), width_pt=100.0),
        r"legend_below\(\): ax must be an Axes, got <object object",
    ),
    "snapshots on text": (
        lambda: tracking.draw_snapshots("ax", None),
        r"draw_snapshots\(\): ax must be an Axes, got 'ax'",
    ),
    "failure marks at a time of text": (
        lambda: tracking.mark_failure_events(Figure().subplots(), {"failure_time_s": "soon"}),
        r"mark_failure_events\(\): failure\['failure_time_s'\] must be a number, got 'soon'",
    ),
    "an empty off-region figure": (
        lambda: tracking.draw_off_region_figure([], "t"),
        r"draw_off_region_figure\(\): rows must hold at least one row, got \[\]",
    ),
    "a failure figure of an unknown variant": (
        lambda: tracking.draw_failure_figure({"maybe": None}, "t"),
        r"draw_failure_figure\(\): runs' keys must be variants \(no_failure, .*\), got 'maybe'",
    ),
    "a sweep figure titled None": (
        lambda: sweeps.draw_sweep_figure([], [], title=None),
        r"draw_sweep_figure\(\): title must be a string, got None",
    ),
    "a sweep figure zipped 'yes'": (
        lambda: sweeps.draw_sweep_figure([], [], zip="yes"),
        r"draw_sweep_figure\(\): zip must be true or false, got 'yes'",
    ),
    "a sweep row without an outcome": (
        lambda: sweeps.draw_sweep_figure([{"task": 0}], []),
        r"draw_sweep_figure\(\): each row's outcome must be one of completed, .*, got None",
    ),
    "failure columns of text": (
        lambda: failure_plots.failure_columns("run"),
        r"failure_columns\(\): run must be a Run, got 'run'",
    ),
    "a real failure figure of text": (
        lambda: failure_plots.draw_real_failure_figure("x", "t"),
        r"draw_real_failure_figure\(\): comparison must be a FailureComparison, got 'x'",
    ),
    "a hold figure of no runs": (
        lambda: hold_plots.draw_hold_figure({}, "t"),
        r"draw_hold_figure\(\): runs must hold at least one run, got \{\}",
    ),
    "a hold figure of a number": (
        lambda: hold_plots.draw_hold_figure({"a": 1.0}, "t"),
        r"draw_hold_figure\(\): runs must be a mapping of strings to Runs, got \{'a': 1.0\}",
    ),
    "a reach figure of text": (
        lambda: reach_plots.draw_reach_figure("x", "t"),
        r"draw_reach_figure\(\): study must be a ReachStudy, got 'x'",
    ),
    "a regions figure of text": (
        lambda: region_plots.draw_regions_figure("x", "t"),
        r"draw_regions_figure\(\): region_map must be a RegionMap, got 'x'",
    ),
    "the exact error at kp -1": (
        lambda: error_dynamics.exact_error([0.0, 1.0], [0.1, 0.0], -1),
        r"exact_error\(\): kp must be a finite number > 0, got -1",
    ),
    "an offset of three numbers": (
        lambda: error_dynamics.error_dynamics([0.1, 0.0, 0.0]),
        r"error_dynamics\(\): offset must hold 2 numbers, got 3",
    ),
    "a failing joint 0": (
        lambda: failure.planar_failure_scenario("line", "vertical", 0, 1.0, "observer"),
        r"planar_failure_scenario\(\): joint must be a whole number within 1\.\.1e\+07, got 0",
    ),
    "a detection 'soon'": (
        lambda: failure.planar_failure_scenario("line", "vertical", 3, 1.0, "soon"),
        r"planar_failure_scenario\(\): detect must be one of 'told', 'observer', got 'soon'",
    ),
    "a negative period": (
        lambda: failure.at_rate(Scenario(), -0.001),
        r"at_rate\(\): period must be a finite number >= 0, got -0.001",
    ),
    "a mass factor NaN": (
        lambda: failure.with_mass_error(Scenario(), NAN),
        r"with_mass_error\(\): factor must be a finite number within 0.001\.\.1000, got nan",
    ),
    "a progress that is text": (
        lambda: failure.compare(Scenario(), progress="x"),
        r"compare\(\): progress must be a callable or None, got 'x'",
    ),
    "a hold of figure 2": (
        lambda: hold_experiments.hold_scenario(2),
        r"hold_scenario\(\): the figure must be one of 7, 8, 9, 10, got 2",
    ),
    "a hold mode 'swing'": (
        lambda: hold_experiments.hold_scenario(7, mode="swing"),
        r"hold_scenario\(\): mode must be one of 'hold', 'rest', got 'swing'",
    ),
    "a table stride 0": (
        lambda: hold_experiments.hold_columns.__wrapped__(None, 0),
        r"hold_columns\(\): stride must be at least 1, got 0",
    ),
    "a saturation limit -1": (
        lambda: off_region.saturated_share.__wrapped__(None, -1.0),
        r"saturated_share\(\): limit must be a finite number >= 0, got -1.0",
    ),
    "no radii": (
        lambda: off_region.off_region([]),
        r"off_region\(\): radii must hold at least one radius, got \[\]",
    ),
    "a radius 0": (
        lambda: off_region.off_region([1.2, 0.0]),
        r"off_region\(\): each radius must be a finite number > 0, got 0.0",
    ),
    "a drawing at two angles of three": (
        lambda: pictures.arm_drawing(shipped_scenario("figure7"), [0.0, 0.0]),
        r"arm_drawing\(\): q must hold 3 numbers, got 2",
    ),
    "a reach of a billion directions": (
        lambda: reach.reach_study(directions=10**9),
        r"reach_study\(\): directions must be a whole number within 1\.\.360, got 1000000000",
    ),
    "a reach of figure 2": (
        lambda: reach.reach_study(figures=[2]),
        r"reach_study\(\): figures must be some of 7, 8, 9, 10, got \[2\]",
    ),
    "a reach direction of three numbers": (
        lambda: reach.predicted_reach([[0.0, 0.0]], [1.0], [1.0, 0.0, 0.0], 1.0),
        r"predicted_reach\(\): path_points must be \(N, m\), factor \(N,\) and direction \(m,\)",
    ),
    "a reach radius NaN": (
        lambda: reach.predicted_reach([[0.0, 0.0]], [1.0], [1.0, 0.0], NAN),
        r"predicted_reach\(\): radius must be a finite number > 0 and <= 1e\+06, got nan",
    ),
    "a study of no joints": (
        lambda: real_arms.passive_joint_study(Scenario(), []),
        r"passive_joint_study\(\): joints must name at least one joint, got \[\]",
    ),
    "an interval of three numbers": (
        lambda: regions.intervals_text([[0.0, 1.0, 2.0]]),
        r"intervals_text\(\): each interval must be \[low, high\], got \[0.0, 1.0, 2.0\]",
    ),
    "a region figure number 'two'": (
        lambda: regions.paper_region_study("two"),
        r"paper_region_study\(\): number must be a whole number, got 'two'",
    ),
    "a study row without its numbers": (
        lambda: studies.format_studies([{"study": "s"}]),
        r"format_studies\(\): each row must be a Study's row .*, got one without tasks",
    ),
    "a study client of text": (
        lambda: studies.run_study("study_survival", [], "sim_seconds", client="x"),
        r"run_study\(\): client must be a dask.distributed Client or None, got 'x'",
    ),
}


@pytest.mark.parametrize("case", list(CHECKS))
def test_a_bad_argument_is_one_sentence(case):
    call, message = CHECKS[case]
    with pytest.raises(FreeswingError, match=message):
        call()


@pytest.fixture(scope="module")
def short_run():
    scenario = shipped_scenario("figure7")
    path = dataclasses.replace(scenario.path, t_final=0.3)
    return run_scenario(dataclasses.replace(scenario, path=path, certify="skip"))


def test_a_title_with_math_text_is_drawn_as_written(short_run):
    title = r"$\frac{1}{$ costs $5"
    figure = tracking.draw_tracking_figure(short_run, title)
    figure.canvas.draw()  # matplotlib parsed r"$\frac{1}{$" as math and raised
    assert figure.get_suptitle() == r"\$\frac{1}{\$ costs \$5"


def test_a_title_without_dollars_is_unchanged(short_run):
    figure = tracking.draw_tracking_figure(short_run, "Fig. 7 (line, horizontal)")
    assert figure.get_suptitle() == "Fig. 7 (line, horizontal)"


def test_bad_torque_ranges_are_refused(short_run):
    with pytest.raises(FreeswingError, match=r"torque_range must be \(low, high\) with low < high"):
        tracking.draw_tracking_figure(short_run, "t", torque_range=(5.0, -5.0))
    with pytest.raises(FreeswingError, match="torque_range must be a list of finite numbers"):
        tracking.draw_tracking_figure(short_run, "t", torque_range="wide")
    figure = tracking.draw_tracking_figure(short_run, "t", torque_range=[-5, 5])
    (torques,) = [a for a in figure.axes if a.get_title().startswith("(d)")]
    assert torques.get_ylim() == (-5.0, 5.0)


def test_snapshots_take_gravity_as_a_list(short_run):
    ax = Figure().subplots()
    view = tracking.draw_snapshots(ax, short_run, gravity=[0.0, -9.81, 0.0])
    assert view == (0, 1)
    with pytest.raises(FreeswingError, match=r"gravity must hold 3 numbers, got 2"):
        tracking.draw_snapshots(ax, short_run, gravity=[0.0, -9.81])


def test_valid_calls_still_work():
    assert tracking.legend_columns(["a", "b", "c"], 300.0) == 3
    assert tracking.legend_columns([], 300.0) == 1
    assert tracking.legend_columns([r"$\frac{1}{$"], 300.0) == 1  # measured as plain text
    assert sweeps.axis_label("path.radius") == "path radius (m)"
    assert sweeps.axis_label("kp") == "kp"
    assert regions.intervals_text([(0.0, 0.5)], " m") == "[0.000, 0.500] m"
    assert regions.intervals_text([]) == "none"
    assert regions.exact_case1_bands(None) is None
    times = np.linspace(0.0, 1.0, 5)
    exact = error_dynamics.exact_error(times, (0.06, -0.04), 25.0)
    assert exact.shape == (5, 2)
    np.testing.assert_allclose(exact[0], [0.06, -0.04])
    np.testing.assert_allclose(reach.approach_factor(times, 25.0), exact[:, 0] / 0.06)
    assert paper.paper_figure_number(paper.paper_scenario("line", "vertical")) == 9
    assert paper.scenario_title(paper.paper_scenario("circle", "horizontal")).startswith("Fig. 8.")
    scenario = failure.planar_failure_scenario("line", "vertical", 3, 1.0, "observer")
    assert scenario.failure.actuator == "motor3"
    assert failure.at_rate(scenario, 0.001).controller.period == 0.001
    assert failure.with_mass_error(scenario, 1.05).controller_model.masses[0] > 0
    assert hold_experiments.hold_scenario(9, 2.0, "rest").hold_time == 2.0
    drawing = pictures.arm_drawing(shipped_scenario("figure7"), np.radians([10.0, 60.0, -100.0]))
    assert drawing.points.shape == (4, 3)
