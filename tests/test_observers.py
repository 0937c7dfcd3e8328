"""The digital loop's pieces in isolation: the discrete momentum observer, its thresholds,
the supervisor reading them, and the SampleAndHold.

References are closed forms of the paper's arm (tests/planar_reference.py), never the
code's own output.
"""

import numpy as np
import pytest
from planar_reference import coriolis, gravity, mass_matrix
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput, Sine

from freeswing.diagrams.arm import make_arm_plant, preset
from freeswing.systems.dynamics import FreeswingError
from freeswing.systems.faults import (
    FailureSupervisor,
    MomentumObserver,
    ResidualThresholds,
    threshold_floors,
)
from freeswing.systems.observers import DiscreteMomentumObserver
from freeswing.systems.sampling import SampleAndHold

PARAMS = preset("I", passive=(), plane="vertical")
GAIN, PERIOD = 200.0, 1e-3


@pytest.fixture(scope="module")
def plant():
    return make_arm_plant(PARAMS)[0]


def closed_form_terms(q, v):
    """p = M v and beta = F - Mdot v of the paper's arm, from the closed form."""
    L, m = np.array(PARAMS.lengths), np.array(PARAMS.masses)
    M = mass_matrix(L, m, q)
    F = coriolis(L, m, q, v) + gravity(L, m, q, PARAMS.gravity_vector[:2])
    h = 1e-30
    Mdot = mass_matrix(L, m, q + 1j * h * v).imag / h
    return M, M @ v, F - Mdot @ v


def tick(observer, context, k):
    context.SetTime(k * observer.period)
    context.SetDiscreteState(observer.EvalUniquePeriodicDiscreteUpdate(context))


def test_on_fixed_inputs_the_residual_is_the_discrete_lag_of_the_unexplained_torque(plant):
    """x and tau held: p and beta are constant, so r_k = (1 - (1 - K h)^k) (B tau - beta)
    exactly, the continuous observer's (1 - exp(-K t_k)) (B tau - beta) to first order in
    K h; the continuous observer integrated by Drake gives that one."""
    q, v = np.array([0.3, -0.8, 1.1]), np.array([0.7, -1.2, 0.4])
    tau = np.array([5.0, -3.0, 1.5])
    _, _, beta = closed_form_terms(q, v)
    unexplained = tau - beta  # B = I: a motor on every joint
    observer = DiscreteMomentumObserver(plant, GAIN, PERIOD)
    context = observer.CreateDefaultContext()
    observer.GetInputPort("estimated_state").FixValue(context, np.concatenate([q, v]))
    observer.GetInputPort("actuation").FixValue(context, tau)
    observer.ExecuteInitializationEvents(context)
    residual = observer.GetOutputPort("residual")
    np.testing.assert_array_equal(residual.Eval(context), 0.0)
    tick(observer, context, 0)  # the tick at the initial instant itself changes nothing
    np.testing.assert_array_equal(residual.Eval(context), 0.0)
    discrete = []
    for k in range(1, 41):
        tick(observer, context, k)
        expected = (1.0 - (1.0 - GAIN * PERIOD) ** k) * unexplained
        np.testing.assert_allclose(residual.Eval(context), expected, rtol=1e-9, atol=1e-9)
        discrete.append(residual.Eval(context).copy())

    continuous = MomentumObserver(plant, GAIN)
    simulator = Simulator(continuous)
    c_context = simulator.get_mutable_context()
    continuous.GetInputPort("estimated_state").FixValue(c_context, np.concatenate([q, v]))
    continuous.GetInputPort("actuation").FixValue(c_context, tau)
    simulator.get_mutable_integrator().set_target_accuracy(1e-10)
    simulator.Initialize()
    for k, r_k in enumerate(discrete, start=1):
        simulator.AdvanceTo(k * PERIOD)
        r_t = continuous.GetOutputPort("residual").Eval(c_context)
        np.testing.assert_allclose(
            r_t, (1.0 - np.exp(-GAIN * k * PERIOD)) * unexplained, rtol=1e-6, atol=1e-7
        )
        # (1 - x)^k and exp(-k x) differ by at most x / (2 e) + O(x^2), x = K h.
        gap = np.abs(r_k - r_t).max() / np.abs(unexplained).max()
        assert gap <= GAIN * PERIOD / (2 * np.e) * 1.2


def test_the_update_is_the_trapezoid_of_the_momentum_balance(plant):
    """One tick from a random state: z' = z + h (B tau - r) - h/2 (beta_k + beta_k+1),
    r' = K (z' - p_k+1), against the closed form (and the rectangle rule's beta_k)."""
    rng = np.random.default_rng(4)
    for quadrature in ("trapezoid", "euler"):
        observer = DiscreteMomentumObserver(plant, GAIN, PERIOD, quadrature=quadrature)
        context = observer.CreateDefaultContext()
        x0 = np.concatenate([rng.uniform(-2, 2, 3), rng.uniform(-3, 3, 3)])
        tau = rng.uniform(-10, 10, 3)
        observer.GetInputPort("estimated_state").FixValue(context, x0)
        observer.GetInputPort("actuation").FixValue(context, tau)
        observer.ExecuteInitializationEvents(context)
        x1 = x0 + rng.uniform(-0.01, 0.01, 6)
        observer.GetInputPort("estimated_state").FixValue(context, x1)
        tick(observer, context, 1)
        _, p0, beta0 = closed_form_terms(x0[:3], x0[3:])
        _, p1, beta1 = closed_form_terms(x1[:3], x1[3:])
        drift = 0.5 * (beta0 + beta1) if quadrature == "trapezoid" else beta0
        z1 = p0 + PERIOD * (tau - 0.0 - drift)
        np.testing.assert_allclose(
            observer.GetOutputPort("residual").Eval(context), GAIN * (z1 - p1), atol=1e-7
        )


def test_the_trapezoid_stays_quiet_on_a_sampled_motion_where_the_rectangle_does_not(plant):
    """The arm driven by a torque held over each period (a ZOH of sines): nothing is
    missing, so the residual is the quadrature error. The trapezoid's is second order in
    h, the rectangle rule's first order: at 500 Hz the trapezoid's peak is more than 20
    times smaller (measured 32 times)."""
    period = 2e-3
    builder = DiagramBuilder()
    builder.AddSystem(plant)
    drive = builder.AddSystem(
        Sine(np.array([20.0, 10.0, 4.0]), np.array([7.0, 11.0, 13.0]), np.zeros(3))
    )
    hold = builder.AddSystem(SampleAndHold(period, {"actuation": 3}))
    builder.Connect(drive.get_output_port(0), hold.GetInputPort("actuation"))
    builder.Connect(hold.GetOutputPort("actuation"), plant.get_actuation_input_port())
    peaks = {}
    loggers = {}
    for quadrature in ("trapezoid", "euler"):
        observer = builder.AddSystem(
            DiscreteMomentumObserver(plant, 100.0, period, quadrature=quadrature)
        )
        builder.Connect(plant.get_state_output_port(), observer.GetInputPort("estimated_state"))
        builder.Connect(hold.GetOutputPort("actuation"), observer.GetInputPort("actuation"))
        loggers[quadrature] = LogVectorOutput(observer.GetOutputPort("residual"), builder, period)
    state = LogVectorOutput(plant.get_state_output_port(), builder, 0.01)
    simulator = Simulator(builder.Build())
    simulator.get_mutable_integrator().set_target_accuracy(1e-10)
    context = simulator.get_mutable_context()
    plant.SetPositions(plant.GetMyMutableContextFromRoot(context), [0.3, 0.5, -0.2])
    simulator.AdvanceTo(1.0)
    for quadrature, logger in loggers.items():
        peaks[quadrature] = np.abs(logger.FindLog(context).data()).max()
    assert np.abs(state.FindLog(context).data()[3:]).max() > 3.0  # it moves (rad/s)
    assert peaks["trapezoid"] < 0.05 * peaks["euler"], peaks


def test_thresholds_follow_the_rule(plant):
    """fixed + load_fraction |tau_bar| + sigmas K |(M diag(std))_row|, by hand."""
    fixed = threshold_floors([np.inf, 100.0, 20.0], 0.01, 0.05)
    np.testing.assert_allclose(fixed, [0.05, 1.0, 0.2])
    rule = ResidualThresholds(
        fixed=fixed, load_fraction=0.25, noise_sigmas=5.0, velocity_std=[1e-3, 2e-3, 0.0]
    )
    M = np.array([[3.0, 1.0, 0.5], [1.0, 2.0, 0.2], [0.5, 0.2, 0.4]])
    sigma = rule.noise_sigma(GAIN, M)
    np.testing.assert_allclose(sigma, GAIN * np.sqrt((M[:, 0] * 1e-3) ** 2 + (M[:, 1] * 2e-3) ** 2))
    tau_bar = np.array([2.0, -8.0, 0.1])
    thresholds = rule.evaluate(np.array([0, 1, 2]), tau_bar, sigma, 3)
    np.testing.assert_allclose(thresholds, fixed + 0.25 * np.abs(tau_bar) + 5.0 * sigma)
    # Off the actuators (a coordinate without one), nothing is a failure.
    two = ResidualThresholds(fixed=[0.05, 0.2])
    assert np.isinf(two.evaluate(np.array([0, 2]), tau_bar[:2], sigma, 3)[1])
    with pytest.raises(FreeswingError, match="fixed parts must be > 0 N m"):
        ResidualThresholds(fixed=[0.0, 1.0])
    with pytest.raises(FreeswingError, match="load_fraction must be >= 0"):
        ResidualThresholds(fixed=[1.0], load_fraction=-0.1)


def test_the_observer_filters_the_load_and_reports_its_thresholds(plant):
    """tau_bar follows tau through the residual's own lag: tau_bar_k = (1 - (1 - K h)^k) tau."""
    rule = ResidualThresholds(fixed=np.full(3, 0.1), load_fraction=0.5)
    observer = DiscreteMomentumObserver(plant, GAIN, PERIOD, thresholds=rule)
    context = observer.CreateDefaultContext()
    tau = np.array([4.0, -2.0, 1.0])
    observer.GetInputPort("estimated_state").FixValue(context, np.zeros(6))
    observer.GetInputPort("actuation").FixValue(context, tau)
    observer.ExecuteInitializationEvents(context)
    np.testing.assert_allclose(observer.GetOutputPort("threshold").Eval(context), 0.1)
    for k in range(1, 6):
        tick(observer, context, k)
        tau_bar = (1.0 - (1.0 - GAIN * PERIOD) ** k) * tau
        np.testing.assert_allclose(
            observer.GetOutputPort("threshold").Eval(context), 0.1 + 0.5 * np.abs(tau_bar)
        )


def test_the_supervisor_names_the_largest_multiple_of_its_threshold(plant):
    supervisor = FailureSupervisor(
        plant, detection="observer", check_period=1e-3, threshold_input=True
    )
    simulator = Simulator(supervisor)
    context = simulator.get_mutable_context()
    supervisor.GetInputPort("threshold").FixValue(context, [10.0, 1.0, 0.1])
    supervisor.GetInputPort("residual").FixValue(context, [9.0, -0.9, 0.09])  # all below
    simulator.AdvanceTo(0.0105)
    assert supervisor.mode(context) == 0
    # motor1's residual is the largest in N m, motor3's the largest multiple of its threshold.
    supervisor.GetInputPort("residual").FixValue(context, [12.0, 0.5, 0.3])
    simulator.AdvanceTo(0.0125)
    assert supervisor.failed_actuator(context) == "motor3"
    assert supervisor.detection_time(context) == pytest.approx(0.011, abs=1e-12)


def test_sample_and_hold_holds_what_it_sampled_from_initialization_on():
    builder = DiagramBuilder()
    source = builder.AddSystem(Sine(np.array([1.0]), np.array([3.0]), np.zeros(1)))
    hold = builder.AddSystem(SampleAndHold(0.01, {"a": 1, "b": 1}))
    builder.Connect(source.get_output_port(0), hold.GetInputPort("a"))
    const = builder.AddSystem(ConstantVectorSource([7.0]))
    builder.Connect(const.get_output_port(), hold.GetInputPort("b"))
    simulator = Simulator(builder.Build())
    context = simulator.get_mutable_context()
    simulator.Initialize()
    hold_context = hold.GetMyContextFromRoot(context)
    assert hold.GetOutputPort("a").Eval(hold_context)[0] == 0.0  # sin(0), sampled at t = 0
    assert hold.GetOutputPort("b").Eval(hold_context)[0] == 7.0  # defined before any step
    for k in range(1, 6):
        simulator.AdvanceTo(k * 0.01 - 0.004)  # between ticks: the last sample held
        held = hold.GetOutputPort("a").Eval(hold_context)[0]
        assert held == pytest.approx(np.sin(3.0 * (k - 1) * 0.01), abs=1e-12)
    with pytest.raises(FreeswingError, match="period must be a positive number"):
        SampleAndHold(0.0, {"a": 1})


def test_bad_observers_are_one_sentence(plant):
    with pytest.raises(FreeswingError, match="gain times its period must be below 2"):
        DiscreteMomentumObserver(plant, 2500.0, 1e-3)
    with pytest.raises(FreeswingError, match="unknown quadrature 'simpson'"):
        DiscreteMomentumObserver(plant, GAIN, PERIOD, quadrature="simpson")
    with pytest.raises(FreeswingError, match="observer period must be a positive number"):
        DiscreteMomentumObserver(plant, GAIN, 0.0)
