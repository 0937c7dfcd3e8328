"""Fresh pass 9's findings (records built by hand, a controller's end effector, a negative
radius): each refused in one FreeswingError sentence naming the value."""

import math

import numpy as np
import pytest
from refusals import not_refused, remade

from freeswing.analysis.regions import region_map_for_arm
from freeswing.diagrams.arm import make_arm_plant, preset
from freeswing.diagrams.scenario import Payload
from freeswing.systems.dynamics import TaskEvaluation
from freeswing.systems.faults import LockedJointController
from freeswing.systems.tasks import TaskCommand
from freeswing.systems.trajectories import PathSample


@pytest.fixture(scope="module")
def regions():
    return region_map_for_arm(preset(), resolution_deg=10.0)


def test_pass_nines_findings_are_one_sentence(regions):
    plant, handles = make_arm_plant(preset())
    _, other = make_arm_plant(preset())
    smap = regions.singularity_map
    z = np.zeros
    cases = {
        "a locked-joint law of another plant's end effector": (
            lambda: LockedJointController(plant, other.end_effector, "joint3"),
            r"end_effector is an EndEffector of another plant or system, not of the plant",
        ),
        "a negative radius": (
            lambda: regions.classify_radius([-1.0]),
            r"classify_radius\(\): radius must be distances >= 0 m",
        ),
        "a command of rows that differ": (
            lambda: TaskCommand(z(2), z(3), z(2)),
            r"TaskCommand\(\): error_rate must be of shape \(m,\) with m = 2 as in error",
        ),
        "a path sample of rows that differ": (
            lambda: PathSample(z((3, 2)), z((3, 2)), z((5, 2)), z((3, 4)), z((3, 3)), z((3, 3))),
            r"PathSample\(\): pddot must be of shape \(N, k\) with N = 3 as in p",
        ),
        "an evaluation whose J is not of M's size": (
            lambda: TaskEvaluation(z(2), z((2, 7)), np.eye(3), z(3), z(2), z((2, 2)), z(2)),
            r"TaskEvaluation\(\): M must be of shape \(n, n\) with n = 7 as in J",
        ),
        "a map of NaN": (
            lambda: remade(smap, measure=np.full(smap.shape, math.nan)),
            r"SingularityMap\(\): measure must be finite numbers",
        ),
        "a map of a negative eps": (
            lambda: remade(smap, eps=-1.0),
            r"SingularityMap\(\): eps must be a finite number > 0, got -1.0",
        ),
        "a map's measure of another shape": (
            lambda: remade(smap, measure=np.ones(3)),
            r"SingularityMap\(\): measure must be of the map's grid",
        ),
        "a payload of 1e30 kg": (
            lambda: Payload(frame="tip", mass=1e30),
            r"model.payload.mass must lie within 1e-06..1e\+06 kg",
        ),
    }
    assert not_refused(cases) == []
    # What is valid still is: the map itself, a radius inside the reach, a command of m rows.
    assert remade(smap).eps == smap.eps
    assert regions.classify_radius([0.5]).shape == (1,)
    assert TaskCommand(z(2), z(2), np.ones(2)).acceleration.tolist() == [1.0, 1.0]
