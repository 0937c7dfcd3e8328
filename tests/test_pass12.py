"""Fresh pass 12's findings: an explicit !!int or !!float tag reads by YAML 1.2's rules
(it brought back 1.1's: !!int 010 was 8, !!float '1:30' 90, !!int 0.1 a traceback); an
angle past 1,000 turns; a Run whose summary is of another scenario; the older call form
of the controller with its axes as letters."""

import dataclasses

import numpy as np
import pytest
from cli_helpers import assert_one_sentence, freeswing
from refusals import not_refused, remade

from freeswing.diagrams.arm import hanging_configuration, make_arm_plant, preset
from freeswing.diagrams.scenario import (
    ModelFile,
    Scenario,
    parse_yaml,
    scenario_from_yaml,
    shipped_scenario,
)
from freeswing.runner import run
from freeswing.systems.controller import CartesianUnderactuatedController


@pytest.mark.parametrize(
    "text",
    ["!!int '1:30'", "!!float '1:30'", "!!int 1_0", "!!float 1_0.5", "!!int 0b101",
     "!!int 0.1", "!!int abc", "!!float [1]"],
)  # fmt: skip
def test_a_tagged_number_that_yaml_1_2_does_not_read_is_refused(text):
    with pytest.raises(Exception) as caught:
        scenario_from_yaml(f"hold_time: {text}\n")
    assert type(caught.value).__name__ == "FreeswingError", caught.value
    assert "is not a YAML 1.2" in str(caught.value)


@pytest.mark.parametrize(
    "text, value",
    [("!!int 2", 2), ("!!float 2", 2.0), ("!!float 1.5", 1.5), ("!!float -.inf", -np.inf),
     ("!!int 1234567890123456789012", 1.2345678901234568e21), ("2", 2), ("1.5e0", 1.5),
     ("!!int 010", 10), ("!!int 0x10", 16), ("!!int 0o17", 15), ("010", 10), ("0x10", 16)],
)  # fmt: skip
def test_a_tagged_number_yaml_1_2_reads_is_its_value(text, value):
    assert parse_yaml(f"a: {text}\n")["a"] == value


def test_a_tagged_value_on_the_command_line_is_one_sentence(tmp_path):
    result = freeswing("run", "figure7", "--set", "path.t_final=!!int 0.1", "--out", tmp_path)
    assert_one_sentence(result, "'0.1' (line 1) is not a YAML 1.2 integer for its !!int tag")


def test_records_and_calls_of_pass_12():
    plant, arm = make_arm_plant(preset())
    short = dataclasses.replace(shipped_scenario("figure7"), name="t")
    short = dataclasses.replace(short, path=dataclasses.replace(short.path, t_final=0.05))
    done = run(short)
    cases = {
        "a start angle of 1e300 rad": (
            lambda: hanging_configuration(preset(), [1.0, 0.5], passive_angle=1e300),
            r"passive_angle must be a finite number within -6283.19..6283.19",
        ),
        "a run given another scenario than its summary's": (
            lambda: remade(done, scenario=Scenario(name="other")),
            r"Run\(\): summary must be the run's .* it names 't', the scenario is 'other'",
        ),
        "axes in the point's place": (
            lambda: CartesianUnderactuatedController(plant, arm.end_effector.frame, point="xy"),
            r"point must be finite numbers \(x, y, z in the frame\), got 'xy'",
        ),
    }
    assert not_refused(cases) == []
    # The older call form (plant, frame, point, axes) takes the axes as letters.
    frame = arm.end_effector.frame
    law = CartesianUnderactuatedController(plant, frame, [1.0, 0.0, 0.0], "xy")
    same = CartesianUnderactuatedController(plant, frame, [1.0, 0.0, 0.0], [0, 1])
    assert law.end_effector.axes == same.end_effector.axes == (0, 1)
    assert remade(done).scenario.name == "t"


def test_pass_13s_findings_are_one_sentence():
    from freeswing.diagrams.arm import forward_kinematics
    from freeswing.diagrams.scenario import SensingSettings
    from freeswing.systems.controller import ControllerConfig

    short = dataclasses.replace(shipped_scenario("figure7"), name="t")
    short = dataclasses.replace(short, path=dataclasses.replace(short.path, t_final=0.05))
    done = run(short)
    nan_tip = np.full_like(done.tip, np.nan)
    cases = {
        "a summary of another outcome": (
            lambda: remade(done, summary={**done.summary, "outcome": "singularity"}),
            r"Run\(\): summary must be the run's: its outcome is 'singularity'",
        ),
        "a tip of NaN": (
            lambda: remade(done, tip=nan_tip),
            r"Run\(\): tip must be finite positions",
        ),
        "a completed run with a stop": (
            lambda: remade(done, stop={"t": "x"}),
            r"Run\(\): a completed run has no stop",
        ),
        "a message of two lines": (
            lambda: remade(done, message="a\nb"),
            r"Run\(\): message must be one line",
        ),
        "a null-space damping of 1e300": (
            lambda: ControllerConfig(null_space_damping=1e300),
            r"null_space_damping must be at most 1e\+12 N m s/rad",
        ),
        "a posture damping ratio of 1e300": (
            lambda: ControllerConfig(posture_damping_ratio=1e300),
            r"posture_damping_ratio must be at most 1e\+06",
        ),
        "a seed past numpy's": (
            lambda: SensingSettings(seed=2**200),
            r"sensing.seed must be at most 999999999999999999 \(18 digits\)",
        ),
        "an angle of 1e300 rad": (
            lambda: forward_kinematics(preset(), [1e300, 0.0, 0.0]),
            r"q must be finite joint angles within \+-1e\+06 rad",
        ),
    }
    assert not_refused(cases) == []
    assert SensingSettings(seed=10**18 - 1).seed == 10**18 - 1
    assert forward_kinematics(preset(), [0.0, 0.0, 0.0])[-1].tolist() == [3.0, 0.0]


MJCF = """<mujoco model="mj"><worldbody><body name="b1" pos="0 0 0">
<joint name="j1" type="hinge" axis="0 1 0"/>
<geom type="capsule" fromto="0 0 0 0 0 -1" size="0.05" mass="1"/>
<body name="b2" pos="0 0 -1"><joint name="j2" type="hinge" axis="0 1 0"/>
<geom type="capsule" fromto="0 0 0 0 0 -1" size="0.05" mass="1"/></body></body></worldbody>
<actuator><motor joint="j1" name="m1"/><motor joint="j2" name="m2"/></actuator>{equality}
</mujoco>
"""


def test_a_mujoco_coupling_drake_drops_is_refused_and_skipped_tags_are_named(tmp_path):
    from freeswing.diagrams.models import make_model_plant

    (tmp_path / "m.xml").write_text(MJCF.format(equality=""))
    model = ModelFile(file=str(tmp_path / "m.xml"), passive_joints=[], end_effector_frame="b2")
    assert make_model_plant(model).plant.num_actuators() == 2
    coupled = '<equality><joint joint1="j1" joint2="j2"/></equality>'
    (tmp_path / "m.xml").write_text(MJCF.format(equality=coupled))
    with pytest.raises(Exception, match=r"couples its bodies with <equality><joint>") as caught:
        make_model_plant(model)
    assert type(caught.value).__name__ == "FreeswingError"
    (tmp_path / "m.xml").write_text(
        MJCF.format(equality="").replace("<geom", '<site name="s"/><geom', 1)
    )
    notes = make_model_plant(model).notes
    assert any("Drake ignored 1 tag(s)" in n and "<site> in <body>" in n for n in notes), notes
