"""Scenarios as data: YAML round trips, overrides, models from files, one library call."""

import dataclasses

import numpy as np
import pytest

from freeswing.diagrams.scenario import (
    CirclePath,
    InitialState,
    LinePath,
    ModelFile,
    PlanarArmModel,
    Scenario,
    WaypointsPath,
    dump_scenario,
    load_scenario,
    scenario_fields,
    scenario_from_yaml,
    shipped_scenario,
    shipped_scenario_names,
    with_value,
)
from freeswing.runner import run as run_scenario
from freeswing.systems.controller import ControllerConfig
from freeswing.systems.dynamics import FreeswingError

ACROBOT = ModelFile(
    file="package://drake/examples/acrobot/Acrobot.urdf",
    passive_joints=["shoulder"],
    end_effector_frame="hand",
    axes="z",
)


def every_kind_of_scenario():
    yield Scenario()
    yield Scenario(
        name="spatial",
        model=ACROBOT,
        path=LinePath(start=[-2.9], end=[-2.0], t_final=3.0),
        hold_time=1.5,
        initial=InitialState(q0=[0.1, 0.2], v0=[0.0, 0.5]),
        controller=ControllerConfig(kp=[400.0], kd=[40.0], damping=0.05, torque_limits=[10.0]),
        certify="record",
    )
    yield Scenario(path=CirclePath(center=[0.1, 0.0], radius=0.3, sweep=-np.pi))
    yield Scenario(
        path=WaypointsPath(points=[[0.5, 0.0], [0.0, 0.5]]),
        controller_model=PlanarArmModel(masses=[1, 1, 1.2]),
    )
    yield from (shipped_scenario(name) for name in shipped_scenario_names())


@pytest.mark.parametrize("scenario", list(every_kind_of_scenario()), ids=lambda s: s.name)
def test_a_scenario_round_trips_through_yaml(scenario, tmp_path):
    text = dump_scenario(scenario)
    assert scenario_from_yaml(text) == scenario
    (tmp_path / "s.yaml").write_text(text)
    assert load_scenario(tmp_path / "s.yaml") == scenario


def test_scenarios_are_frozen_values():
    scenario = Scenario()
    with pytest.raises(dataclasses.FrozenInstanceError):
        scenario.name = "x"
    with pytest.raises(dataclasses.FrozenInstanceError):
        scenario.path.t_final = 1.0
    # Loading thawed them only while it ran.
    scenario_from_yaml("name: loaded\n")
    with pytest.raises(dataclasses.FrozenInstanceError):
        Scenario().hold_time = 1.0


def test_overrides_use_the_keys_the_yaml_prints():
    scenario = Scenario()
    keys = scenario_fields(scenario)
    assert {"path.t_final", "model.masses[2]", "initial.q0", "controller.kp[0]"} <= set(keys)
    changed = with_value(scenario, "model.masses[2]", "0.7")
    assert changed.model.masses == [1.0, 1.0, 0.7]
    assert scenario.model.masses == [1.0, 1.0, 1.0]  # the original is untouched
    circle = with_value(scenario, "path", "!CirclePath {radius: 0.4}")
    assert circle.path == CirclePath(radius=0.4)
    with pytest.raises(FreeswingError, match="path.radius is not a field"):
        with_value(scenario, "path.radius", "1")
    with pytest.raises(FreeswingError, match=r"path.t_final must be positive, got -2.0"):
        with_value(scenario, "path.t_final", "-2")


def test_relative_model_files_are_taken_from_the_scenario_folder(tmp_path):
    (tmp_path / "models").mkdir()
    text = dump_scenario(
        dataclasses.replace(
            Scenario(),
            model=dataclasses.replace(ACROBOT, file="models/arm.urdf"),
            path=LinePath(start=[0.0], end=[1.0]),
        )
    )
    (tmp_path / "s.yaml").write_text(text)
    loaded = load_scenario(tmp_path / "s.yaml")
    assert loaded.model.file == str(tmp_path / "models" / "arm.urdf")


def test_the_acrobot_tip_height_follows_a_quintic_rise():
    """Drake's own Acrobot: the shoulder has no transmission and swings freely."""
    scenario = shipped_scenario("acrobot")
    run = run_scenario(scenario)
    assert run.outcome == "completed"
    s = run.summary
    assert s["passive_joints"] == ["shoulder"] and s["actuator_names"] == ["elbow"]
    assert s["controlled_axes"] == "z" and run.tip.shape[1] == 1
    # The desired height is the quintic from -2.9 m to -2.0 m (independent closed form).
    tau = np.clip(run.log.times / 5.0, 0.0, 1.0)
    z_d = -2.9 + 0.9 * tau**3 * (10 - 15 * tau + 6 * tau**2)
    np.testing.assert_allclose(run.log.desired[:, 0], z_d, atol=1e-12)
    assert np.abs(run.tip[:, 0] - z_d).max() <= 1e-6
    # IK put the hand on the start with the shoulder at rest under gravity.
    assert s["q_initial_rule"] == "ik"
    assert abs(run.tip[0, 0] + 2.9) < 1e-6
    assert np.ptp(run.log.q[:, 0]) > 0.1  # the passive shoulder really swings


def test_ik_refuses_an_unreachable_start_saying_by_how_much():
    scenario = dataclasses.replace(
        shipped_scenario("acrobot"), path=LinePath(start=[-3.5], end=[-2.0]), certify="skip"
    )
    with pytest.raises(FreeswingError, match=r"out of reach: .* misses it by 0\.\d+ m"):
        run_scenario(scenario)


def test_certification_of_a_non_planar_task_is_sampled_evidence():
    from freeswing.analysis.certify import certify_scenario

    certificate = certify_scenario(shipped_scenario("acrobot"), evidence_points=5, evidence_seeds=6)
    assert certificate.method == "sampling"
    assert certificate.certified and not certificate.refused
    assert certificate.message.startswith("evidence, not a certificate")
    assert min(certificate.evidence.configurations_per_point) >= 1
    # The smallest measure is that of a configuration that really reaches its point.
    from freeswing.diagrams.models import make_model_plant
    from freeswing.systems.dynamics import calc_decoupling_terms

    handles = make_model_plant(shipped_scenario("acrobot").model)
    context = handles.plant.CreateDefaultContext()
    handles.plant.SetPositions(context, certificate.evidence.min_q)
    terms = calc_decoupling_terms(handles.plant, context, handles.end_effector)
    assert terms.measure == pytest.approx(certificate.evidence.min_measure, rel=1e-9)


def test_a_planar_certificate_refuses_at_its_first_offending_point():
    from freeswing.analysis.certify import check_scenario

    scenario = Scenario(model=PlanarArmModel(lengths=[1.0, 0.6, 1.0]))
    with pytest.raises(FreeswingError, match="leaves the nonsingular region at t = "):
        check_scenario(scenario)
    recorded = check_scenario(dataclasses.replace(scenario, certify="record"))
    assert recorded.method == "regions" and recorded.refused and not recorded.certified
    assert check_scenario(dataclasses.replace(scenario, certify="skip")) is None


def test_an_off_path_start_is_certified_along_its_approach():
    """From a tip offset, the tip reaches the path along e(t) of Theorem 1: checked too."""
    from freeswing.analysis.certify import check_scenario, error_response

    small = with_value(shipped_scenario("figure9"), "initial.tip_offset", "[0.06, -0.04]")
    assert check_scenario(small).certified
    large = with_value(shipped_scenario("figure9"), "initial.tip_offset", "[0.6, -0.4]")
    with pytest.raises(FreeswingError, match=r"at t = 0\.000 s: point \(1\.100, -0\.900\) m"):
        check_scenario(large)
    # The response is the exact one: critically damped at the paper's gains.
    t = np.linspace(0.0, 0.5, 11)
    w = np.sqrt(1000.0)
    expected = ((1 + w * t) * np.exp(-w * t))[:, None] * np.array([0.06, -0.04])
    got = error_response(t, [0.06, -0.04], [0.0, 0.0], 1000.0, 2 * w)
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-15)


def test_an_unreachable_path_is_refused_whatever_the_policy_says():
    from freeswing.analysis.certify import check_scenario

    short = Scenario(model=PlanarArmModel(lengths=[0.2, 0.2, 0.2]), certify="record")
    with pytest.raises(FreeswingError, match="outside the workspace 0.000..0.600 m"):
        check_scenario(short)
    semi = check_scenario(Scenario(model=PlanarArmModel(lengths=[1.0, 0.6, 1.0]), certify="record"))
    assert semi.refused and not semi.unreachable  # recorded, run anyway


def test_an_exponent_without_a_sign_is_a_number_as_pydrake_reads_it():
    """YAML 1.1 reads 1e5 as text; pydrake's typed loader converts it, so the check does too."""
    from freeswing.diagrams.scenario import scenario_from_yaml

    loaded = scenario_from_yaml("simulator: {accuracy: 2e-5, max_wall_seconds: 1e2}\n")
    assert loaded.simulator.max_wall_seconds == 100.0 and loaded.simulator.accuracy == 2e-5
    loaded = scenario_from_yaml("initial: {q0: [1E0, 5e-1, .3]}\n")
    assert loaded.initial.q0 == [1.0, 0.5, 0.3]
    with pytest.raises(FreeswingError, match="simulator.accuracy must be below 1, got 100000.0"):
        scenario_from_yaml("simulator: {accuracy: 1e5}\n")
    with pytest.raises(FreeswingError, match="initial.q0\\[0\\] must be a number, got '1e'"):
        scenario_from_yaml("initial: {q0: [1e, 0, 0]}\n")


def test_one_number_set_on_a_list_of_numbers_is_that_list():
    """--set controller.kp=500 means [500], as the README's "one value or one per axis"."""
    from freeswing.diagrams.scenario import with_values

    changed = with_values(Scenario(), [("controller.kp", "500"), ("controller.kd", 40)])
    assert changed.controller.kp == [500.0] and changed.controller.kd == [40.0]
    with pytest.raises(FreeswingError, match="got 1 link lengths but 3 masses"):
        with_values(Scenario(), [("model.lengths", "2")])


def test_a_key_given_twice_is_named_with_both_lines():
    text = "name: twice\npath:\n  t_final: 4\n  start: [0.5, -0.5]\n  t_final: 6\n"
    with pytest.raises(
        FreeswingError,
        match=r"^scenario_from_yaml\(\): path.t_final is given twice \(lines 3 and 5\)$",
    ):
        scenario_from_yaml(text)


def test_yaml_booleans_are_true_and_false_only():
    loaded = scenario_from_yaml("simulator: {use_error_control: false}\n")
    assert loaded.simulator.use_error_control is False
    for word in ("no", "off", "yes"):
        with pytest.raises(FreeswingError, match=f"must be true or false, got '{word}'"):
            scenario_from_yaml(f"simulator: {{use_error_control: {word}}}\n")


def test_the_loader_is_bounded_before_it_builds_anything():
    """A list of a million numbers is refused by its count, in a second, not minutes."""
    import time

    start = time.perf_counter()
    huge = "initial:\n  q0: [" + ", ".join(["0.1"] * 1_000_000) + "]\n"
    with pytest.raises(FreeswingError, match="holds more than 20,000 values"):
        scenario_from_yaml(huge)
    many = "initial:\n  q0: [" + ", ".join(["0.1"] * 1_001) + "]\n"
    with pytest.raises(FreeswingError, match=r"initial.q0 holds 1,001 items, more than a list's"):
        scenario_from_yaml(many)
    assert time.perf_counter() - start < 20
