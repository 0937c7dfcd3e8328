"""A real industrial arm: the UR5 of example-robot-data with a free-swinging wrist.

Needs the `robots` extra (pip install "freeswing[robots]"); without it the tests
skip with the reason, and fail when FREESWING_REQUIRE_TOOLS=1 (CI).
"""

import importlib.metadata

import numpy as np
import pytest
from replay_helpers import skip_unless

from freeswing.diagrams.models import make_model_plant
from freeswing.diagrams.paths import make_source
from freeswing.diagrams.scenario import shipped_scenario
from freeswing.runner import run as run_scenario


def _installed() -> bool:
    try:
        importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        return False
    return True


@pytest.fixture(scope="module", autouse=True)
def robots():
    skip_unless(
        _installed(), "example-robot-data is not installed (pip install 'freeswing[robots]')"
    )


def test_the_ur5_loads_with_its_wrist_made_passive_and_its_ratings():
    handles = make_model_plant(shipped_scenario("ur5_line").model)
    plant = handles.plant
    assert plant.num_positions() == 6 and plant.num_actuators() == 5
    assert handles.passive_joints == ("wrist_1_joint",)


@pytest.mark.parametrize("name", ["ur5_line", "ur5_circle"])
def test_the_ur5_tracks_a_3d_path_with_a_free_swinging_wrist(name):
    scenario = shipped_scenario(name)
    run = run_scenario(scenario)
    s = run.summary
    assert run.outcome == "completed"
    # The tip against the path evaluated anew, in all three coordinates.
    desired = make_source(scenario.path).sample(run.log.times)[0]
    assert np.linalg.norm(run.tip - desired, axis=1).max() <= 1e-6
    # The passive joint receives no torque: wrist_1 has no actuator left.
    assert "wrist_1_motor" not in s["actuator_names"] and len(s["actuator_names"]) == 5
    assert s["passive_joints"] == ["wrist_1_joint"]
    assert s["passive_joint_max_travel_rad"][0] > 0.01  # it really swings
    # Within the actuators' ratings (150/150/150/28/28 N m for the five left).
    assert s["torque_ratings_Nm"] == [150.0, 150.0, 150.0, 28.0, 28.0]
    ratio = np.array(s["max_abs_torque_per_actuator_Nm"]) / np.array(s["torque_ratings_Nm"])
    assert ratio.max() < 1.0
    # The null-space damping keeps the self-motion small: no joint turns a full round.
    assert max(s["joint_max_travel_rad"]) < 2 * np.pi


def test_without_null_space_damping_the_self_motion_runs_away():
    """The minimum-norm law alone leaves wrist_3 free: it spins (measured > 500 rad)."""
    import dataclasses

    scenario = shipped_scenario("ur5_line")
    plain = dataclasses.replace(
        scenario, controller=dataclasses.replace(scenario.controller, null_space_damping=0.0)
    )
    run = run_scenario(plain)
    assert max(run.summary["joint_max_travel_rad"]) > 10 * np.pi
