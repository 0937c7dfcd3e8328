"""The default integrator settings are accurate in the joints, not only at the tip.

Each paper scenario (Table I, joint 3 passive; line and circle, horizontal
and vertical plane) runs with the scenario's defaults and is compared, at
every logged time (10 ms), with an independent reference: the closed-form
planar model of ``planar_closed_loop.py`` integrated by fixed-step RK4 at
0.5 ms (its own error is <= 1.1e-6 rad against scipy's DOP853 at rtol 1e-12).
"""

import numpy as np
import pytest
from planar_closed_loop import PlanarClosedLoop, circle_path, line_path, rk4
from planar_reference import coriolis, gravity, mass_matrix, tip, tip_bias, tip_jacobian

from freeswing.diagrams.arm import forward_kinematics, hanging_configuration, preset
from freeswing.diagrams.scenario import DEFAULT_LOG_PERIOD
from freeswing.experiments.paper import paper_scenario
from freeswing.runner import run
from freeswing.systems.controller import DEFAULT_KD, DEFAULT_KP
from freeswing.systems.trajectories import paper_circle, paper_line

TIP_BOUND = 1e-6  # m
JOINT_BOUND = 1e-4  # rad
REFERENCE_STEP = 5e-4  # s
T_FINAL = 5.0

PATHS = {
    "line": (paper_line, line_path((0.5, -0.5), (-0.5, 0.5), T_FINAL)),
    "circle": (paper_circle, circle_path((0.0, 0.0), 0.5, T_FINAL)),
}


def closed_form_loop(params, path):
    return PlanarClosedLoop(
        params.lengths,
        params.masses,
        params.passive,
        params.gravity_vector[:2],
        DEFAULT_KP,
        DEFAULT_KD,
        path,
        damping=params.damping,
    )


def test_the_closed_form_model_matches_the_hand_derived_terms():
    rng = np.random.default_rng(12)
    for plane in ("horizontal", "vertical"):
        params = preset("I", 3, plane)
        L, m = np.array(params.lengths), np.array(params.masses)
        loop = closed_form_loop(params, PATHS["line"][1])
        for _ in range(5):
            q, v = rng.uniform(-np.pi, np.pi, 3), rng.uniform(-3, 3, 3)
            p, pdot, M, F, J, Jdot_v = loop.terms(q, v)
            F_ref = coriolis(L, m, q, v) + gravity(L, m, q, params.gravity_vector[:2])
            np.testing.assert_allclose(M, mass_matrix(L, m, q), atol=1e-12)
            np.testing.assert_allclose(F, F_ref, atol=1e-11)
            np.testing.assert_allclose(p, tip(L, q), atol=1e-14)
            np.testing.assert_allclose(J, tip_jacobian(L, q), atol=1e-14)
            np.testing.assert_allclose(Jdot_v, tip_bias(L, q, v), atol=1e-12)
            np.testing.assert_allclose(pdot, tip_jacobian(L, q) @ v, atol=1e-13)


@pytest.mark.parametrize("path", ["line", "circle"])
@pytest.mark.parametrize("plane", ["horizontal", "vertical"])
def test_defaults_hold_tip_and_joints_over_the_whole_run(path, plane):
    params = preset("I", 3, plane)
    make_source, closed_form_path = PATHS[path]
    source = make_source()
    q0 = hanging_configuration(params, source.start_point())
    result = run(paper_scenario(path, plane))
    log = result.log
    np.testing.assert_allclose(log.q[0], q0, atol=1e-12)

    reference = rk4(
        closed_form_loop(params, closed_form_path),
        np.concatenate([q0, np.zeros(3)]),
        T_FINAL,
        REFERENCE_STEP,
        DEFAULT_LOG_PERIOD,
    )
    expected_times = np.arange(reference.shape[0]) * DEFAULT_LOG_PERIOD
    np.testing.assert_allclose(log.times, expected_times, atol=1e-12)

    joint_error = np.abs(np.angle(np.exp(1j * (log.q - reference[:, :3])))).max()
    tip_error = np.linalg.norm(
        forward_kinematics(params, log.q)[:, -1] - source.sample(log.times)[0], axis=1
    ).max()
    assert tip_error <= TIP_BOUND, f"tip {tip_error:.2e} m"
    assert joint_error <= JOINT_BOUND, f"joints {joint_error:.2e} rad"
    # The reference tracks the path too (it is the same closed loop).
    reference_tip = forward_kinematics(params, reference[:, :3])[:, -1]
    assert np.linalg.norm(reference_tip - source.sample(log.times)[0], axis=1).max() < 1e-6
