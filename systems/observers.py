"""The momentum observer on a digital controller's clock: ``DiscreteMomentumObserver``.

A sampled law (``ControllerConfig.period`` h > 0) holds each torque tau_k
over [t_k, t_k + h). Its observer runs on the same clock, from the sampled
joint states only. With the generalized momentum p = M(q) v and
beta(q, v) = F(q, v) - Mdot(q, v) v (so that dp/dt = B tau - beta, see
``MomentumObserver``), at each tick k + 1 it reads x_{k+1} and the torque
held over the interval just ended, tau_k, and updates

    z_{k+1} = z_k + h (B tau_k - r_k) - (h/2) (beta_k + beta_{k+1}),   z_0 = p_0
    r_{k+1} = K (z_{k+1} - p_{k+1})

so r_{k+1} = (1 - K h) r_k + K h B (tau_k - tau_actual) + K (the
quadrature error of beta over the interval): the continuous observer's
first-order lag in discrete time, stable for K h < 2. The trapezoid keeps
the quadrature error second order in h: on a healthy UR5 at 500 Hz the
residual stays near 4e-4 N m, where the rectangle rule (beta_k alone) reads
0.08 N m and falsely names a motor (the research behind issue 17). Pairing
tau_{k+1} (the torque just computed) with the interval instead of the held
tau_k reads several N m: the hold's order matters.

With a one-sample sensor delay the states read at tick k + 1 are x_k, so
the torque paired with them is tau_{k-1} (kept in the state).
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import EventStatus, LeafSystem

from freeswing.systems.arguments import check_arguments, check_period, unchecked
from freeswing.systems.dynamics import FreeswingError, calc_nonactuation_forces
from freeswing.systems.faults import (
    ResidualThresholds,
    _check_positive,
    _declare_terms_cache,
    _noise_sigma,
    _thresholds_now,
    actuator_coordinates,
    calc_mass_matrix_rate_times_v,
    check_thresholds,
)

QUADRATURES = ("trapezoid", "euler")


class DiscreteMomentumObserver(LeafSystem):
    """De Luca and Mattone's momentum residual, sampled every ``period`` (see the module).

    .. pydrake_system::

        name: DiscreteMomentumObserver
        input_ports:
        - estimated_state
        - actuation
        output_ports:
        - residual
        - threshold

    Ports:
        estimated_state: the sampled plant state [q; v] (a sensor's
            ``measured_state``, or the plant's state read at the ticks).
        actuation: the torques held on the actuators (nu), e.g. a
            ``SampleAndHold``'s output after any torque limit: read at a tick,
            before the hold's own update there, it is the torque of the
            interval just ended.
        residual: r_k (nv), N m for revolute joints, held between ticks.
        threshold: (only with ``thresholds``) the threshold of each
            coordinate at the last tick (``ResidualThresholds``).

    Discrete state: [z; r; beta; threshold (nv each); tau_bar; tau_previous
    (nu each); ticks; time of the last tick], set at initialization (z_0 =
    p_0, r = 0) and updated every ``period`` (offset 0, so its ticks are
    the very instants of a sensor's and a ``SampleAndHold``'s of the same
    period: an offset of one period computes the same times a rounding
    apart, and the observer then reads a sample one tick old at some ticks,
    0.4 N m of residual on a Panda); the tick at the initial time itself is
    skipped. With a delay the first tick reads the initial state again (a
    delayed sensor's first two samples are the same), so it only keeps the
    torque.

    Args:
        plant: the finalized plant whose model the observer believes.
        gain: K (1/s), > 0 with K period < 2.
        period: h (s), > 0: the controller's sampling period.
        thresholds: a ``ResidualThresholds`` rule, or None.
        delayed_state: True when the states read are one sample old.
        quadrature: "trapezoid" (the default) or "euler" (beta_k alone; for
            comparison only).
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        gain: float,
        period: float,
        *,
        thresholds: ResidualThresholds | None = None,
        delayed_state: bool = False,
        quadrature: str = "trapezoid",
    ):
        super().__init__()
        self._gain = _check_positive("the observer gain", gain)
        self._period = check_period(period, "the observer period")
        if self._gain * self._period >= 2.0:
            raise FreeswingError(
                f"the observer gain times its period must be below 2 (stable), got "
                f"{self._gain:g} 1/s x {self._period:g} s = {self._gain * self._period:g}"
            )
        if quadrature not in QUADRATURES:
            raise FreeswingError(
                f"unknown quadrature {quadrature!r}: use one of {', '.join(QUADRATURES)}"
            )
        self._plant = plant
        self._trapezoid = quadrature == "trapezoid"
        if not isinstance(delayed_state, bool):
            raise FreeswingError(f"delayed_state must be true or false, got {delayed_state!r}")
        self._delayed = delayed_state
        self._thresholds = check_thresholds(thresholds, plant)
        self._B = np.asarray(plant.MakeActuationMatrix(), dtype=float)
        self._coordinates = actuator_coordinates(plant)
        nv, nu = plant.num_velocities(), plant.num_actuators()
        self._nv, self._nu = nv, nu
        nx = plant.num_positions() + nv
        self._state_port = self.DeclareVectorInputPort("estimated_state", nx)
        self._actuation_port = self.DeclareVectorInputPort("actuation", nu)
        self._terms_cache = _declare_terms_cache(self, plant, self._state_port, self._calc_terms)
        self._state = self.DeclareDiscreteState(4 * nv + 2 * nu + 2)
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize)
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._update)
        ticket = {self.discrete_state_ticket(self._state)}
        self.DeclareVectorOutputPort(
            "residual", nv, self._calc_residual, prerequisites_of_calc=ticket
        )
        if thresholds is not None:
            self.DeclareVectorOutputPort(
                "threshold", nv, self._calc_threshold, prerequisites_of_calc=ticket
            )

    @property
    def gain(self) -> float:
        return self._gain

    @property
    def period(self) -> float:
        return self._period

    def _calc_terms(self, context, abstract_value):
        scratch = abstract_value.get_mutable_value()
        plant, plant_context = self._plant, scratch.plant_context
        plant.SetPositionsAndVelocities(plant_context, self._state_port.Eval(context))
        M = plant.CalcMassMatrix(plant_context)
        beta = _calc_nonactuation_forces(plant, plant_context) - _calc_mass_matrix_rate_times_v(
            plant, plant_context, scratch.shifted_context
        )
        scratch.value = (M, M @ plant.GetVelocities(plant_context), beta)

    def _parts(self, vector):
        nv, nu = self._nv, self._nu
        return (
            vector[:nv],
            vector[nv : 2 * nv],
            vector[2 * nv : 3 * nv],
            vector[3 * nv : 4 * nv],
            vector[4 * nv : 4 * nv + nu],
            vector[4 * nv + nu : 4 * nv + 2 * nu],
            vector[-2],
        )

    def _threshold_now(self, M, tau_bar) -> np.ndarray:
        if self._thresholds is None:
            return np.full(self._nv, np.inf)
        sigma = _noise_sigma(self._thresholds, self._gain, M)
        return _thresholds_now(self._thresholds, self._coordinates, tau_bar, sigma, self._nv)

    def _initialize(self, context, discrete_state):
        M, p, beta = self._terms_cache.Eval(context).value
        zeros_u, threshold = np.zeros(self._nu), self._threshold_now(M, np.zeros(self._nu))
        discrete_state.get_mutable_vector(self._state).SetFromVector(
            np.concatenate(
                [p, np.zeros(self._nv), beta, threshold, zeros_u, zeros_u, [0, context.get_time()]]
            )
        )

    def _update(self, context, discrete_state):
        state = context.get_discrete_state(self._state).get_value()
        now = context.get_time()
        if now <= state[-1]:  # the initial instant: initialized there already
            return EventStatus.DidNothing()
        z, r, beta_previous, threshold, tau_bar, tau_previous, ticks = self._parts(state)
        tau_held = np.array(self._actuation_port.Eval(context), dtype=float)
        if self._delayed and ticks == 0:  # the delayed sensor still shows the initial state
            discrete_state.get_mutable_vector(self._state).SetFromVector(
                np.concatenate([z, r, beta_previous, threshold, tau_bar, tau_held, [1, now]])
            )
            return EventStatus.Succeeded()
        M, p, beta = self._terms_cache.Eval(context).value
        tau = tau_previous if self._delayed else tau_held
        h, K = self._period, self._gain
        drift = 0.5 * (beta_previous + beta) if self._trapezoid else beta_previous
        z = z + h * (self._B @ tau - r - drift)
        r = K * (z - p)
        tau_bar = tau_bar + K * h * (tau - tau_bar)
        discrete_state.get_mutable_vector(self._state).SetFromVector(
            np.concatenate(
                [z, r, beta, self._threshold_now(M, tau_bar), tau_bar, tau_held, [ticks + 1, now]]
            )
        )
        return EventStatus.Succeeded()

    def _calc_residual(self, context, output):
        output.SetFromVector(self._parts(context.get_discrete_state(self._state).get_value())[1])

    def _calc_threshold(self, context, output):
        output.SetFromVector(self._parts(context.get_discrete_state(self._state).get_value())[3])


__all__ = ["QUADRATURES", "DiscreteMomentumObserver"]


check_arguments(globals())

# The per-step math calls the implementations, not the checked wrappers.
_calc_mass_matrix_rate_times_v, _calc_nonactuation_forces = map(
    unchecked, (calc_mass_matrix_rate_times_v, calc_nonactuation_forces)
)
