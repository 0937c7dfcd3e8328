"""The replay of a failure: the failed joint marked in the recorded page from the failure on."""

import numpy as np
import pytest
from replay_helpers import page_commands

from freeswing.diagrams.arm import make_arm_plant, preset
from freeswing.diagrams.scenario import FailureSpec, LinePath, PlanarArmModel, Scenario
from freeswing.diagrams.visualization import FAILED_JOINT_PATH, make_recording_meshcat
from freeswing.runner import run
from freeswing.systems.controller import ControllerConfig

T_FAIL = 0.5


@pytest.fixture(scope="module")
def recorded():
    """motor3 fails at 0.5 s on the fully actuated arm's line (told), 1 s recorded."""
    scenario = Scenario(
        model=PlanarArmModel(passive_joints=[], plane="vertical"),
        path=LinePath(t_final=1.0),
        controller=ControllerConfig(null_space_damping=10.0),
        failure=FailureSpec(actuator="motor3", time=T_FAIL, detection="told"),
        certify="skip",
    )
    result = run(scenario, meshcat=make_recording_meshcat())
    return result, page_commands(result.pictures["animation.html"].decode())


def test_the_failed_joint_is_a_red_sphere_shown_from_the_failure_on(recorded):
    result, commands = recorded
    (marker,) = [
        c for c in commands if c["type"] == "set_object" and c["path"] == FAILED_JOINT_PATH
    ]
    material = marker["object"]["materials"][0]
    assert material["color"] == pytest.approx(int("e50c0c", 16), abs=0x030303)
    (animation,) = [c for c in commands if c["type"] == "set_animation"]
    (clip,) = [a["clip"] for a in animation["animations"] if a["path"] == FAILED_JOINT_PATH]
    tracks = {track["name"]: track["keys"] for track in clip["tracks"]}
    fps = clip["fps"]
    visible = {key["time"]: key["value"] for key in tracks[".visible"]}
    shown = sorted(frame for frame, value in visible.items() if value)
    assert shown[0] == int(np.ceil(T_FAIL * fps)) and shown[-1] == max(visible)
    assert not any(visible[frame] for frame in visible if frame < T_FAIL * fps)
    # It sits on joint 3 (the origin of link 3) at every frame: the plant's kinematics anew.
    plant, arm = make_arm_plant(preset("I", passive=(), plane="vertical"))
    context = plant.CreateDefaultContext()
    log = result.log
    for key in tracks[".position"][:: max(1, len(tracks[".position"]) // 8)]:
        t = key["time"] / fps
        plant.SetPositions(context, [np.interp(t, log.times, log.q[:, j]) for j in range(3)])
        joint = arm.joints[2].frame_on_child()
        np.testing.assert_allclose(
            key["value"], joint.CalcPoseInWorld(context).translation(), atol=1e-9
        )
