"""A run whose free motion runs away on a certified path is told so, and only then.

Theorem 1 bounds the end effector; the passive joints' swing (and the self-motion
for r > m) is left to the dynamics. The 4-link arm of unit rods with joint 3
passive shows it: on the paper's line, certified nonsingular, the tip stays on the
path while the torque passes the guard's 1e6 N m an eighth of the way along. In the
horizontal plane (G = 0) the motion from rest is invariant under time scaling
(q(t) solves the path p(t) iff q(t / k) solves p(t / k), every torque scaled by
1 / k^2, the passive joint's zero torque included), so the runaway is a property
of the path's geometry: it comes at the same fraction of the path, at the same
configuration, for any t_final. That is checked first (without the posture term, whose
5 rad/s sets a time scale of its own; the tip's PD sees no error), so the note is known
to be about the arm's free motion and not an artefact of the integrator.
"""

import dataclasses

import numpy as np
import pytest

from freeswing.diagrams.scenario import (
    CirclePath,
    GuardSettings,
    LinePath,
    PlanarArmModel,
    Scenario,
    SimulatorSettings,
    scenario_controller,
)
from freeswing.runner import run as run_scenario
from freeswing.runner.notes import free_motion_note
from freeswing.systems.arguments import unchecked

FOUR_LINKS = PlanarArmModel(lengths=[1.0] * 4, masses=[1.0] * 4, passive_joints=[3])
TIGHT = SimulatorSettings(accuracy=1e-9)
NOTE = "the motion the law leaves free"


def _quintic_fraction(t, t_final):
    s = t / t_final
    return 10 * s**3 - 15 * s**4 + 6 * s**5


@pytest.fixture(scope="module")
def four_link_runs():
    return {
        t_final: run_scenario(
            Scenario(
                model=FOUR_LINKS,
                path=LinePath(t_final=t_final),
                controller=dataclasses.replace(scenario_controller(), posture_frequency=0.0),
                simulator=TIGHT,
            )
        )
        for t_final in (2.5, 5.0)
    }


def test_the_runaway_is_the_paths_geometry_not_its_time_scale(four_link_runs):
    slow, fast = four_link_runs[5.0], four_link_runs[2.5]
    for run in (slow, fast):
        assert run.outcome == "limit" and run.stop["criterion"] == "guard.max_abs_torque_Nm"
        assert run.summary["path_certified_nonsingular"] is True
        assert run.summary["max_tracking_error_m"] < 1e-5  # the tip on its path
    # The same point of the path: the stop's time scales with t_final (within the
    # steps near a blow-up, where the torque grows by orders of magnitude per ms).
    fraction = slow.stop["time_s"] / 5.0
    assert fast.stop["time_s"] / 2.5 == pytest.approx(fraction, abs=2e-3)
    # A quarter of the time, an eighth of the way along the line (quintic timing).
    assert 0.1 < _quintic_fraction(slow.stop["time_s"], 5.0) < 0.15
    # Before it, the same motion on half the clock: q(t / 2) = q(t), tau(t / 2) = 4 tau(t).
    i, j = (int(np.argmin(abs(r.log.times - t))) for r, t in ((slow, 1.0), (fast, 0.5)))
    assert slow.log.times[i] == pytest.approx(1.0) and fast.log.times[j] == pytest.approx(0.5)
    assert np.allclose(fast.log.q[j], slow.log.q[i], atol=1e-6)
    assert np.allclose(fast.log.commanded[j], 4.0 * slow.log.commanded[i], rtol=1e-4, atol=1e-6)
    # Far from D's rank loss: the measure is a sizeable share of its start value.
    assert slow.stop["singularity_measure"] > 0.1 * slow.log.measure[0]


def test_the_run_says_its_free_motion_diverged(four_link_runs):
    run = four_link_runs[5.0]
    notes = [note for note in run.summary["notes"] if NOTE in note]
    assert len(notes) == 1
    error = run.summary["max_tracking_error_m"]
    share = run.stop["singularity_measure"] / run.log.measure[0]
    assert f"within {error:.3g} m" in notes[0]
    assert f"det(D D^T) at {share:.2g} of its start value" in notes[0]
    assert "torque grew past its bound" in notes[0]


@pytest.mark.parametrize("passive", [1, 2, 4])
def test_other_passive_joints_of_the_same_arm_complete(passive):
    # What the note suggests (and the README says) is true of this arm.
    model = dataclasses.replace(FOUR_LINKS, passive_joints=[passive])
    run = run_scenario(Scenario(model=model, path=LinePath(t_final=2.5)))
    assert run.outcome == "completed"
    assert not any(NOTE in note for note in run.summary["notes"])


@pytest.mark.parametrize(
    "guard",
    [GuardSettings(max_abs_torque_Nm=1e3), GuardSettings(max_abs_joint_rate_rad_per_s=20)],
)
def test_an_uncertified_path_nearing_a_singularity_gets_no_such_note(guard):
    # Table I off its region: a low bound fires while det(D D^T) is still 0.1-0.2 of
    # its start value, with the tip on the path, but it is the singularity coming.
    run = run_scenario(Scenario(path=CirclePath(radius=1.2), guard=guard, certify="skip"))
    assert run.outcome == "limit" and run.summary["max_tracking_error_m"] < 1e-3
    assert run.stop["singularity_measure"] > 0.05 * run.log.measure[0]
    assert not any(NOTE in note for note in run.summary["notes"])


STOP = {"criterion": "guard.max_abs_torque_Nm", "singularity_measure": 0.1}


@pytest.mark.parametrize(
    "stop, error, certified, said",
    [
        (STOP, 1e-9, True, True),
        ({**STOP, "criterion": "guard.max_abs_joint_rate_rad_per_s"}, 1e-9, True, True),
        (STOP, 1e-9, False, False),  # not certified: a singularity may be coming
        (STOP, 2e-3, True, False),  # the tip lost its path: that is the story
        (STOP, float("nan"), True, False),
        ({**STOP, "criterion": "singularity_threshold"}, 1e-9, True, False),
        ({**STOP, "criterion": "simulator.max_wall_seconds"}, 1e-9, True, False),
        (None, 1e-9, True, False),
    ],
)
def test_the_note_needs_a_certified_path_a_held_tip_and_a_growth_bound(
    stop, error, certified, said
):
    # The runner calls the body (a NaN error is the runner's to pass, not a user's).
    note = unchecked(free_motion_note)(stop, error, 0.4, certified)
    assert (note is not None) == said
    if said:
        assert "det(D D^T) at 0.25 of its start value" in note
