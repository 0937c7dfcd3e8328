"""After the path: the hold's period against the pendulum's closed form, and ``hold: rest``.

The period the summary reports is measured from crossings of the logged
absolute angle; the reference is the quadrature of theta'' = 3 g cos(theta) / L3
from one logged state (tests/pendulum_reference.py). The rest phase is checked
on what the log shows: the link's rate and energy, the tip's distance from the
path's end, against the bound the scenario sets.
"""

import numpy as np
import pytest
from pendulum_reference import link_energy, pendulum_period

from freeswing.diagrams.scenario import (
    Scenario,
    dump_scenario,
    scenario_from_yaml,
    shipped_scenario,
    with_value,
    with_values,
)
from freeswing.runner import run
from freeswing.systems.dynamics import FreeswingError
from freeswing.systems.rest import HoldSettings, swing_period

G = 9.81


def _link(run_result):
    """theta3 = q1 + q2 + q3 and its rate: the planar arm's passive link, absolutely."""
    return run_result.log.q.sum(axis=1), run_result.log.v.sum(axis=1)


@pytest.mark.parametrize("number, hold_time", [(9, 6.0), (10, 2.5)])
def test_the_hold_period_is_the_pendulums_closed_form(number, hold_time):
    result = run(with_value(shipped_scenario(f"figure{number}"), "hold_time", hold_time))
    theta, rate = _link(result)
    k = int(np.searchsorted(result.log.times, 5.5))
    expected = pendulum_period(theta[k], rate[k], G, 1.0)
    assert result.summary["hold"]["mode"] == "hold"
    assert result.summary["hold"]["period_s"] == pytest.approx(expected, abs=1e-3)
    # Measured: 2.854 s (Fig. 9, a swing at 0.99 of the energy of the top), 0.964 s.
    assert expected == pytest.approx({9: 2.854, 10: 0.964}[number], abs=2e-3)
    # The link's energy about the held tip is conserved: the closed form applies.
    held = result.log.times > 5.0
    energy = link_energy(theta[held], rate[held], G, 1.0)
    assert np.ptp(energy) < 1e-3 * (3 * G)


def test_swing_period_of_a_sampled_rotation_and_swing():
    t = np.linspace(0.0, 10.0, 1001)
    assert swing_period(t, 0.3 + 2.0 * t, np.full_like(t, 2.0)) == pytest.approx(np.pi, abs=1e-9)
    w = 2 * np.pi / 1.7
    period = swing_period(t, 0.4 * np.sin(w * t) + 1.0, 0.4 * w * np.cos(w * t))
    assert period == pytest.approx(1.7, abs=1e-6)
    assert swing_period(t[:50], np.sin(t[:50]), np.cos(t[:50])) is None


def test_rest_brings_the_passive_link_to_rest_within_the_tip_bound():
    bound = 0.03
    scenario = with_values(
        shipped_scenario("figure10"),
        [("hold_time", 8.0), ("hold.mode", "rest"), ("hold.max_tip_excursion_m", bound)],
    )
    result = run(scenario)
    assert result.outcome == "completed", result.message
    theta, rate = _link(result)
    held = result.log.times > 5.0
    end = np.array([0.5, 0.0])  # the circle's end point
    distance = np.linalg.norm(result.tip[held] - end, axis=1)
    assert distance.max() <= bound
    assert distance[-1] < 1e-4  # back at the path's end (measured 2.6e-5 m after 6 s)
    assert abs(rate[-1]) <= 1e-3
    # At rest the link hangs below the tip: the bottom of its energy, -3 g / L.
    assert link_energy(theta[-1], rate[-1], G, 1.0) == pytest.approx(-3 * G, abs=1e-4)
    assert np.abs(result.log.v[-1]).max() <= 1e-3
    hold = result.summary["hold"]
    assert hold["mode"] == "rest" and hold["period_s"] is None
    assert hold["max_tip_excursion_m"] == pytest.approx(distance.max(), rel=1e-9)
    assert 0.0 < hold["time_to_rest_s"] < 8.0
    last_moving = result.log.times[held][np.abs(rate[held]) > 1e-3][-1]
    assert hold["time_to_rest_s"] == pytest.approx(last_moving - 5.0, abs=0.011)
    assert hold["passive_rate_at_end_rad_per_s"] == pytest.approx(abs(rate[-1]), abs=1e-9)


def test_hold_rest_is_yaml_and_checked():
    scenario = scenario_from_yaml("hold_time: 3\nhold: rest\n")
    assert scenario.hold == HoldSettings(mode="rest")
    assert scenario_from_yaml(dump_scenario(scenario)) == scenario
    with pytest.raises(FreeswingError, match="hold must be one of hold, rest"):
        scenario_from_yaml("hold: brake\n")
    with pytest.raises(FreeswingError, match="hold.max_tip_excursion_m must be a finite number"):
        scenario_from_yaml("hold: {mode: rest, max_tip_excursion_m: -1}\n")
    with pytest.raises(FreeswingError, match="one passive link; this model has 2"):
        run(
            Scenario(
                hold_time=1.0,
                hold=HoldSettings(mode="rest"),
                certify="skip",
                model=scenario.model.__class__(passive_joints=[2, 3]),
            )
        )
