"""Runs end with a named criterion on an accepted step, within bounded time; bad values are caught.

The run's stop criteria: the paper's criterion, the scale-aware guards beside it,
non-finite inputs to the controller, and the outcome of each.
"""

import dataclasses
import time

import numpy as np
import pytest

from freeswing.diagrams.arm import make_arm_plant, preset
from freeswing.diagrams.models import make_model_plant
from freeswing.diagrams.scenario import CirclePath, GuardSettings, Scenario
from freeswing.runner import run as run_scenario
from freeswing.systems.controller import CartesianUnderactuatedController, ControllerConfig
from freeswing.systems.dynamics import FreeswingError, calc_decoupling_terms

OFF_REGION = CirclePath(radius=1.2)  # Table I, Case 1: semi-singular, q2 reaches 0 near 1 s


def measure_at(scenario, q):
    handles = make_model_plant(scenario.model)
    context = handles.plant.CreateDefaultContext()
    handles.plant.SetPositions(context, q)
    return calc_decoupling_terms(handles.plant, context, handles.end_effector).measure


# The paper's criterion alone: the backstop bounds off.
PAPER_ONLY = GuardSettings(max_abs_torque_Nm=0.0, max_abs_joint_rate_rad_per_s=0.0)


@pytest.mark.parametrize(
    "guard, threshold, criterion, outcome",
    [
        (PAPER_ONLY, 1e-7, "singularity_threshold", "singularity"),
        (
            GuardSettings(relative_measure=1e-4, max_abs_torque_Nm=0.0),
            1e-30,
            "guard.relative_measure",
            "singularity",
        ),
        # The defaults: the exact law passes 1e6 N m before det(D D^T) reaches 1e-7.
        (GuardSettings(), 1e-7, "guard.max_abs_torque_Nm", "limit"),
        (GuardSettings(max_abs_torque_Nm=1e3), 1e-7, "guard.max_abs_torque_Nm", "limit"),
        (
            GuardSettings(max_abs_torque_Nm=0.0, max_abs_joint_rate_rad_per_s=20),
            1e-7,
            "guard.max_abs_joint_rate_rad_per_s",
            "limit",
        ),
    ],
)
def test_whichever_criterion_fires_first_is_named_with_an_accepted_step(
    guard, threshold, criterion, outcome
):
    scenario = Scenario(
        path=OFF_REGION,
        controller=ControllerConfig(singularity_threshold=threshold),
        guard=guard,
        certify="skip",
    )
    start = time.perf_counter()
    run = run_scenario(scenario)
    assert time.perf_counter() - start < 120  # bounded: measured about 1 s
    assert run.outcome == outcome and run.stop["criterion"] == criterion
    stop = run.stop
    if outcome == "limit":  # a bound exceeded
        assert stop["value"] > stop["threshold"]
    else:  # a measure fallen to its threshold
        assert stop["value"] <= stop["threshold"]
    assert f"t = {stop['time_s']:.4f} s" in run.message
    # The configuration is that of an accepted step: re-evaluating the measure there
    # gives what the run reported.
    assert measure_at(scenario, stop["q"]) == pytest.approx(stop["singularity_measure"], rel=1e-9)
    if criterion == "singularity_threshold":
        assert stop["singularity_measure"] <= 1e-7
    assert run.log.times[-1] <= stop["time_s"] + 1e-12


def test_the_controller_refuses_non_finite_inputs_in_one_sentence():
    plant, arm = make_arm_plant(preset("I"))
    controller = CartesianUnderactuatedController(plant, arm.end_effector)
    context = controller.CreateDefaultContext()
    controller.GetInputPort("estimated_state").FixValue(context, [0.1, 0.5, 0.3, 0, 0, 0])
    controller.GetInputPort("desired_state").FixValue(context, [np.nan, 0, 0, 0])
    controller.GetInputPort("desired_acceleration").FixValue(context, [0, 0])
    with pytest.raises(FreeswingError, match="desired_state or desired_acceleration holds a value"):
        controller.GetOutputPort("actuation").Eval(context)
    controller.GetInputPort("estimated_state").FixValue(context, [0.1, np.inf, 0.3, 0, 0, 0])
    with pytest.raises(FreeswingError, match="estimated_state holds a value that is not finite"):
        controller.GetOutputPort("actuation").Eval(context)


def test_a_controller_told_not_to_stop_stays_finite_at_a_singular_state():
    plant, arm = make_arm_plant(preset("I"))
    for stop in (True, False):
        controller = CartesianUnderactuatedController(
            plant, arm.end_effector, ControllerConfig(stop_at_singularity=stop)
        )
        context = controller.CreateDefaultContext()
        controller.GetInputPort("estimated_state").FixValue(context, [0.3, 0.0, 1.0, 0, 0, 0])
        controller.GetInputPort("desired_state").FixValue(context, [1.5, 0.5, 0, 0])
        controller.GetInputPort("desired_acceleration").FixValue(context, [0, 0])
        port = controller.GetOutputPort("actuation")
        if stop:  # q2 = 0: singular for Case 1; the default raises
            from freeswing.systems.dynamics import DynamicSingularityError

            with pytest.raises(DynamicSingularityError):
                port.Eval(context)
        else:
            assert np.all(np.isfinite(port.Eval(context)))


def test_a_run_that_stops_advancing_ends_stalled_in_bounded_time():
    from freeswing.diagrams.scenario import SimulatorSettings

    # A scenario refuses a step below 10 us; the guard is for runs that crawl anyway (a
    # stiff model), so the crawl is forged here past the check, at 1 ns steps.
    settings = SimulatorSettings(stall_seconds=2.0)
    object.__setattr__(settings, "max_step_size", 1e-9)
    scenario = Scenario(simulator=settings, certify="skip")
    start = time.perf_counter()
    run = run_scenario(scenario)
    assert time.perf_counter() - start < 30
    assert run.outcome == "stalled" and run.stop["criterion"] == "simulator.stall_seconds"
    assert run.stop["value"] < 1e-4 and run.stop["time_s"] < 1e-2


def test_case_2_runs_end_named_within_their_budget():
    """Table I with joint 2 passive on the paper's line: the review's hard runs."""
    from freeswing.diagrams.scenario import PlanarArmModel, SimulatorSettings

    def case_2(**controller):
        return Scenario(
            model=PlanarArmModel(passive_joints=[2]),
            controller=ControllerConfig(**controller),
            simulator=SimulatorSettings(max_wall_seconds=5.0),
            certify="skip",
        )

    start = time.perf_counter()
    exact = run_scenario(case_2())  # torques pass 1e16 N m before Drake gives up
    assert exact.outcome == "limit" and exact.stop["criterion"] == "guard.max_abs_torque_Nm"
    assert 0.0 < exact.stop["time_s"] < 5.0 and len(exact.stop["q"]) == 3
    assert exact.stop["value"] > 1e6 and exact.stop["singularity_measure"] > 1e-7
    # Its own, larger budget: on a loaded machine 5 s of wall clock can come first.
    unguarded = run_scenario(
        dataclasses.replace(
            case_2(), guard=PAPER_ONLY, simulator=SimulatorSettings(max_wall_seconds=120.0)
        )
    )
    assert unguarded.outcome == "integrator_failure"  # what the review saw, now with t and q
    assert unguarded.stop["time_s"] > exact.stop["time_s"] and len(unguarded.stop["q"]) == 3
    damped = run_scenario(case_2(damping=0.1))  # measured: 0.06x real time
    assert damped.outcome == "limit" and damped.stop["criterion"] == "simulator.max_wall_seconds"
    assert time.perf_counter() - start < 180


def _rod(name, length, mass):
    inertia = mass * length**2 / 12
    return f"""
  <link name="{name}"><inertial><origin xyz="{length / 2} 0 0"/><mass value="{mass}"/>
    <inertia ixx="1e-4" iyy="{inertia}" izz="{inertia}" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>"""


def _joint(name, parent, child, xyz, axis):
    return f"""
  <joint name="{name}" type="continuous"><parent link="{parent}"/><child link="{child}"/>
    <origin xyz="{xyz}"/><axis xyz="{axis}"/></joint>
  <transmission type="SimpleTransmission" name="{name}_tr"><actuator name="{name}_motor"/>
    <joint name="{name}"/><mechanicalReduction>1</mechanicalReduction></transmission>"""


# A spatial 4-joint arm: a turret about z, then three pitch joints about y.
SPATIAL_URDF = (
    '<?xml version="1.0"?>\n<robot name="spatial4">\n  <link name="base"/>'
    '\n  <link name="turret"><inertial><mass value="2"/>'
    '<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>'
    + _rod("l2", 1.0, 3.0)
    + _rod("l3", 1.0, 2.0)
    + _rod("l4", 0.5, 1.0)
    + '\n  <joint name="weld" type="fixed"><parent link="world"/><child link="base"/></joint>'
    + _joint("j1", "base", "turret", "0 0 0", "0 0 1")
    + _joint("j2", "turret", "l2", "0 0 0.3", "0 1 0")
    + _joint("j3", "l2", "l3", "1 0 0", "0 1 0")
    + _joint("j4", "l3", "l4", "1 0 0", "0 1 0")
    + "\n</robot>\n"
)


def _independent_measure(urdf, q, passive="j2", point=(0.5, 0.0, 0.0), rows=(0, 2)):
    """det(D D^T), D = J M^-1 B, from Drake's mass matrix and Jacobian (not freeswing's math)."""
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant
    from pydrake.multibody.tree import JacobianWrtVariable

    plant = MultibodyPlant(0.0)
    Parser(plant).AddModels(str(urdf))
    plant.Finalize()
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    M = plant.CalcMassMatrix(context)
    J = plant.CalcJacobianTranslationalVelocity(
        context,
        JacobianWrtVariable.kV,
        plant.GetFrameByName("l4"),
        np.asarray(point, dtype=float),
        plant.world_frame(),
        plant.world_frame(),
    )[list(rows)]
    active = [
        plant.GetJointByName(j).velocity_start() for j in ("j1", "j2", "j3", "j4") if j != passive
    ]
    B = np.eye(plant.num_velocities())[:, active]
    D = J @ np.linalg.solve(M, B)
    return float(np.linalg.det(D @ D.T))


def test_the_spatial_arm_the_papers_criterion_misses_ends_named(tmp_path):
    """A spatial 4-joint arm: torques explode while det(D D^T) stays above eps.

    The shoulder (j2) is passive, the tip (x, z) follows a line that leaves the
    region the passive shoulder can be balanced in. Unguarded, the run ends in
    Drake's generic step-size failure with det(D D^T) far above the paper's
    eps; with the default guard it ends on an accepted step with a named
    criterion, whose measure an independent computation reproduces.
    """
    from freeswing.diagrams.scenario import LinePath, ModelFile, SimulatorSettings

    urdf = tmp_path / "spatial4.urdf"
    urdf.write_text(SPATIAL_URDF)
    base = Scenario(
        model=ModelFile(
            file=str(urdf),
            passive_joints=["j2"],
            end_effector_frame="l4",
            end_effector_point=[0.5, 0.0, 0.0],
            axes="xz",
        ),
        path=LinePath(start=[0.5, 0.5], end=[2.0, 0.5], t_final=3.0),
        simulator=SimulatorSettings(max_wall_seconds=60.0),
        certify="skip",
    )
    runs = {}
    for name, guard in {
        "relative": GuardSettings(max_abs_torque_Nm=0.0, max_abs_joint_rate_rad_per_s=0.0),
        "backstops": GuardSettings(relative_measure=0.0),  # the dimensionless measure off
        "default": GuardSettings(),
        "paper": GuardSettings(
            relative_measure=0.0, max_abs_torque_Nm=0.0, max_abs_joint_rate_rad_per_s=0.0
        ),
    }.items():
        start = time.perf_counter()
        runs[name] = run_scenario(dataclasses.replace(base, guard=guard))
        assert time.perf_counter() - start < 60  # measured about 1 s each

    paper = runs["paper"]
    assert paper.outcome == "integrator_failure"  # the review's generic Drake failure
    assert paper.summary["max_abs_torque_Nm"] > 1e10
    assert paper.summary["min_singularity_measure"] > 1.0  # eps = 1e-7 never came close
    assert paper.stop["time_s"] > 1.0 and len(paper.stop["q"]) == 4
    # Drake's several sentences become one, with t and q.
    assert paper.message.startswith(f"the integrator failed at t = {paper.stop['time_s']:.4f} s: ")
    assert "minimum allowed" in paper.message and "This is typically" not in paper.message
    assert paper.message.endswith(" rad") and "at q = [" in paper.message

    relative = runs["relative"]
    stop = relative.stop
    assert relative.outcome == "singularity" and stop["criterion"] == "guard.relative_measure"
    assert stop["value"] <= 1e-7 < stop["singularity_measure"]  # relative yes, absolute no
    assert stop["time_s"] <= paper.stop["time_s"]
    measured = _independent_measure(urdf, stop["q"])
    assert measured == pytest.approx(stop["singularity_measure"], rel=1e-6)
    # The ratio is to the measure at the start, computed independently too.
    start_measure = _independent_measure(urdf, relative.log.q[0])
    assert stop["value"] == pytest.approx(measured / start_measure, rel=1e-6)
    assert relative.log.times[-1] <= stop["time_s"] + 1e-12

    backstop = runs["backstops"]
    assert backstop.outcome == "limit"
    assert backstop.stop["criterion"] in (
        "guard.max_abs_torque_Nm",
        "guard.max_abs_joint_rate_rad_per_s",
    )
    assert backstop.stop["value"] > backstop.stop["threshold"]
    assert _independent_measure(urdf, backstop.stop["q"]) == pytest.approx(
        backstop.stop["singularity_measure"], rel=1e-6
    )
    assert f"t = {backstop.stop['time_s']:.4f} s" in backstop.message
    # The defaults: whichever fires first, no later than either alone.
    default = runs["default"]
    assert default.stop["criterion"] in (backstop.stop["criterion"], "guard.relative_measure")
    assert default.stop["time_s"] <= min(stop["time_s"], backstop.stop["time_s"]) + 1e-12
