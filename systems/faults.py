"""Actuator failures as Drake systems: fault, brake, torque limits, detection, switching.

The paper's motivating case (Section 1): a working manipulator suffers a
*free-swinging failure* -- a joint loses its torque -- and the end-effector
should go on along its path with that joint swinging freely. The systems here
sit between a controller's ``actuation`` output and the plant's ``actuation``
input, or beside them, so a user can compose them into any diagram:

- ``ActuatorSaturation``: the actuators' torque limits, with a per-actuator
  ``saturated`` flag so saturation is never silent.
- ``ActuatorFault``: one actuator fails at ``t_fail`` -- free swinging (its
  torque is 0), locked (a brake holds the joint where it was) or stuck (its
  torque stays at the value it had).
- ``JointBrake``: a brake that a supervisor engages on the failed joint
  (the approach earlier work used, which the paper avoids).
- ``MomentumObserver``: De Luca and Mattone's generalized-momentum residual,
  which estimates the generalized torque that was commanded but did not
  arrive.
- ``FailureSupervisor``: decides when the controller learns of the failure
  (told at a known time, or when the residual crosses a threshold) and which
  control law runs; its ``selector`` output drives a Drake ``PortSwitch``.

Actuators are named as in the plant (``JointActuator.name()``, e.g. "motor3"
for joint 3 of the planar preset) and indexed in the order of the plant's
``actuation`` input port.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Annotated

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import (
    Context,
    EventStatus,
    InputPortIndex,
    LeafSystem,
    ValueProducer,
)

from freeswing.systems.arguments import (
    Array,
    NonNegative,
    Of,
    Positive,
    Range,
    check_arguments,
    implementation,
    number_array,
    shown,
    unchecked,
)
from freeswing.systems.arguments import check_period as check_period_s
from freeswing.systems.controller import ControllerConfig
from freeswing.systems.dynamics import (
    DecouplingEvaluator,
    DynamicSingularityError,
    EndEffector,
    FreeswingError,
    actuation_partition,
    calc_nonactuation_forces,
    check_assumption_1,
    check_finalized,
    check_number,
    damping_schedule,
    decoupling_matrix_and_drift,
    is_number,
    pseudoinverse_solve,
    singularity_measure,
)
from freeswing.systems.tasks import measure_task, task_command

FAULT_MODES = ("free_swinging", "locked", "stuck")
DETECTION_METHODS = ("told", "observer")

# Drake's Python LeafSystem cannot declare a single timed event
# (DoCalcNextUpdateTime is not bound), so an event at time t is a periodic one
# with offset t and a period no simulation reaches; its handler acts once.
_ONE_SHOT_PERIOD = 1e12

# The brake of a locked joint: a stiff torsional spring-damper about the
# angle the joint had when the brake engaged. On a joint of inertia I it rings
# at sqrt(Kb / I) with damping ratio Db / (2 sqrt(Kb I)): for Table I's last
# link about its joint (I = 1/3 kg m^2), 173 rad/s and 0.87. Stiff enough to
# hold that link within 5 mrad while the arm moves (tests/test_fault_tolerant.py),
# soft enough for an error-controlled explicit integrator.
DEFAULT_BRAKE_STIFFNESS = 1.0e4  # N m / rad
DEFAULT_BRAKE_DAMPING = 100.0  # N m s / rad

# The supervisor checks the residual at 1 kHz, like a digital fault monitor.
DEFAULT_CHECK_PERIOD = 1e-3


def actuator_names(plant: MultibodyPlant) -> list[str]:
    """The plant's actuator names, in the order of its ``actuation`` input port."""
    actuators = [plant.get_joint_actuator(index) for index in plant.GetJointActuatorIndices()]
    actuators.sort(key=lambda actuator: actuator.input_start())
    return [actuator.name() for actuator in actuators]


def actuator_index(plant: MultibodyPlant, actuator: str) -> int:
    """Index of the named actuator in the plant's actuation vector.

    Raises FreeswingError, listing the valid names, for an unknown name.
    """
    check_finalized(plant, "the failure's plant")
    names = actuator_names(plant)
    if actuator not in names:
        valid = ", ".join(names) if names else "none"
        raise FreeswingError(
            f"the plant has no actuator named {actuator!r}; its actuators are: {valid}"
        )
    return names.index(actuator)


def actuator_joint_name(plant: MultibodyPlant, actuator: str) -> str:
    """The name of the joint the named actuator drives."""
    actuator_index(plant, actuator)  # the one-sentence error for a bad name
    return plant.GetJointActuatorByName(actuator).joint().name()


def actuator_coordinates(plant: MultibodyPlant) -> np.ndarray:
    """For each actuator (port order), the index into v of the coordinate it drives."""
    B = np.asarray(plant.MakeActuationMatrix(), dtype=float)
    return np.argmax(np.abs(B), axis=0)


def check_failure_time(t_fail) -> float:
    """Returns ``t_fail`` as a float; FreeswingError unless it is finite and >= 0."""
    try:
        return check_number("the failure time", t_fail, nonnegative=True)
    except FreeswingError:
        raise FreeswingError(
            f"the failure time must be a finite number of seconds >= 0, got {t_fail!r}"
        ) from None


def check_fault_mode(mode: str) -> str:
    if mode not in FAULT_MODES:
        raise FreeswingError(f"unknown fault mode {mode!r}: use one of {', '.join(FAULT_MODES)}")
    return mode


# The largest observer gain K_O (1/s): the residual's bandwidth; beyond 1e6 1/s it is
# past any joint sensor's, and the observer's products leave the floats.
MAX_OBSERVER_GAIN = 1e6
# The largest brake stiffness (N m/rad) and damping (N m s/rad): the controller's gain
# bound; beyond, the brake's torque at any deflection leaves the floats' useful range.
MAX_BRAKE_GAIN = 1e12


def _check_positive(name: str, value) -> float:
    try:
        return check_number(name, value, positive=True)
    except FreeswingError:
        raise FreeswingError(f"{name} must be positive and finite, got {value!r}") from None


@dataclass(frozen=True)
class BrakeGains:
    """A brake as a torsional spring-damper: tau = -stiffness * deflection - damping * rate.

    Attributes:
        stiffness: N m / rad, about the angle at engagement.
        damping: N m s / rad.
    """

    stiffness: float = DEFAULT_BRAKE_STIFFNESS
    damping: float = DEFAULT_BRAKE_DAMPING

    def __post_init__(self):
        for name, value in (("stiffness", self.stiffness), ("damping", self.damping)):
            if _check_positive(f"the brake {name}", value) > MAX_BRAKE_GAIN:
                raise FreeswingError(
                    f"the brake {name} must be at most {MAX_BRAKE_GAIN:g}, got {value!r}"
                )

    def torque(self, deflection: float, rate: float) -> float:
        return -self.stiffness * deflection - self.damping * rate


class ActuatorFault(LeafSystem):
    """One actuator fails at ``t_fail``; the other torques pass through unchanged.

    .. pydrake_system::

        name: ActuatorFault
        input_ports:
        - actuation
        - estimated_state
        output_ports:
        - actuation

    Ports:
        actuation (input): the commanded torques (nu), in the order of the
            plant's ``actuation`` input port.
        estimated_state (input): the plant state [q; v]; read only in the
            ``locked`` mode (connect it there).
        actuation (output): the torques that reach the plant.

    Modes, for the failed actuator k and t >= t_fail:

    - ``free_swinging``: tau_k = 0 (the paper's free-swinging failure).
    - ``locked``: a brake holds joint k at the angle it had at t_fail,
      tau_k = -Kb (q_k - q_k(t_fail)) - Db v_k (``BrakeGains``). The
      deflection q_k - q_k(t_fail) is this system's continuous state.
    - ``stuck``: tau_k keeps the commanded value it had at t_fail.

    The failure is latched by a discrete update at t_fail (discrete state:
    [failed, tau_k(t_fail)]), so the simulator lands on t_fail and the torque
    is discontinuous only there, between two integration steps.

    Args:
        plant: the finalized MultibodyPlant the fault feeds.
        actuator: the failed actuator's name (``JointActuator.name()``).
        t_fail: failure time (s), finite and >= 0.
        mode: one of ``FAULT_MODES``.
        brake: the brake of the ``locked`` mode.
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        actuator: str,
        t_fail: float,
        mode: str = "free_swinging",
        *,
        brake: BrakeGains | None = None,
    ):
        super().__init__()
        self._index = actuator_index(plant, actuator)
        self._t_fail = check_failure_time(t_fail)
        self._mode = check_fault_mode(mode)
        if brake is not None and not isinstance(brake, BrakeGains):
            raise FreeswingError(f"brake must be a BrakeGains or None, got {brake!r}")
        self._brake = BrakeGains() if brake is None else brake
        self._actuator = actuator
        self._nq = plant.num_positions()
        self._coordinate = int(actuator_coordinates(plant)[self._index])
        nu = plant.num_actuators()
        nx = plant.num_positions() + plant.num_velocities()
        self._actuation_input = self.DeclareVectorInputPort("actuation", nu)
        self._state_port = self.DeclareVectorInputPort("estimated_state", nx)
        # [failed (0/1), the failed actuator's torque at t_fail]
        self._latch = self.DeclareDiscreteState(2)
        self.DeclarePeriodicDiscreteUpdateEvent(_ONE_SHOT_PERIOD, self._t_fail, self._fail)
        prerequisites = {self._actuation_input.ticket(), self.xd_ticket()}
        if self._mode == "locked":
            self.DeclareContinuousState(1)  # the brake's deflection
            prerequisites |= {self.xc_ticket(), self._state_port.ticket()}
        self._actuation_output = self.DeclareVectorOutputPort(
            "actuation", nu, self._calc_actuation, prerequisites_of_calc=prerequisites
        )

    @property
    def actuator(self) -> str:
        return self._actuator

    @property
    def actuator_index(self) -> int:
        """Index of the failed actuator in the actuation vector."""
        return self._index

    @property
    def t_fail(self) -> float:
        return self._t_fail

    @property
    def mode(self) -> str:
        return self._mode

    def _failed(self, context) -> bool:
        return context.get_discrete_state(self._latch).GetAtIndex(0) > 0.5

    def _fail(self, context, discrete_state):
        if self._failed(context):
            return EventStatus.DidNothing()
        tau = self._actuation_input.Eval(context)
        discrete_state.get_mutable_vector(self._latch).SetFromVector([1.0, tau[self._index]])
        return EventStatus.Succeeded()

    def _joint_rate(self, context) -> float:
        return self._state_port.Eval(context)[self._nq + self._coordinate]

    def DoCalcTimeDerivatives(self, context, derivatives):
        # Only the locked mode has continuous state: d/dt deflection = v_k once braked.
        if self._mode != "locked":
            return
        rate = self._joint_rate(context) if self._failed(context) else 0.0
        derivatives.get_mutable_vector().SetAtIndex(0, rate)

    def _calc_actuation(self, context, output):
        tau = np.array(self._actuation_input.Eval(context), dtype=float)
        if self._failed(context):
            if self._mode == "free_swinging":
                tau[self._index] = 0.0
            elif self._mode == "stuck":
                tau[self._index] = context.get_discrete_state(self._latch).GetAtIndex(1)
            else:
                deflection = context.get_continuous_state_vector().GetAtIndex(0)
                tau[self._index] = _torque(self._brake, deflection, self._joint_rate(context))
        output.SetFromVector(tau)


class JointBrake(LeafSystem):
    """Brakes the joint of a failed actuator once a supervisor says so.

    Earlier fault-tolerant schemes brake the failed joint and go on with the
    remaining ones; the paper lets it swing. This system models the brake as
    a stiff spring-damper about the angle at engagement (``BrakeGains``),
    applied in the failed actuator's slot of the actuation vector (the same
    generalized force as a brake on that joint).

    .. pydrake_system::

        name: JointBrake
        input_ports:
        - actuation
        - estimated_state
        - active_mode
        output_ports:
        - actuation

    Ports:
        actuation (input): torques (nu) on their way to the plant.
        estimated_state (input): the plant state [q; v].
        active_mode (input): 0 while nothing is braked, k + 1 to brake the
            joint of actuator k (a ``FailureSupervisor``'s ``active_mode``).
        actuation (output): the input, with entry k replaced by the brake
            torque while actuator k's joint is braked.

    Continuous state: the deflection of each actuator's joint since its brake
    engaged (nu), so no event is needed to remember the locked angle.
    """

    def __init__(self, plant: MultibodyPlant, brake: BrakeGains | None = None):
        super().__init__()
        check_finalized(plant, "JointBrake's plant")
        self._brake = BrakeGains() if brake is None else brake
        self._nq = plant.num_positions()
        self._coordinates = actuator_coordinates(plant)
        nu = plant.num_actuators()
        nx = plant.num_positions() + plant.num_velocities()
        self._actuation_input = self.DeclareVectorInputPort("actuation", nu)
        self._state_port = self.DeclareVectorInputPort("estimated_state", nx)
        self._mode_port = self.DeclareVectorInputPort("active_mode", 1)
        self.DeclareContinuousState(nu)
        self.DeclareVectorOutputPort(
            "actuation",
            nu,
            self._calc_actuation,
            prerequisites_of_calc={
                self._actuation_input.ticket(),
                self._state_port.ticket(),
                self._mode_port.ticket(),
                self.xc_ticket(),
            },
        )

    def _braked(self, context) -> int | None:
        mode = int(round(self._mode_port.Eval(context)[0]))
        return mode - 1 if mode > 0 else None

    def DoCalcTimeDerivatives(self, context, derivatives):
        rates = np.zeros(len(self._coordinates))
        k = self._braked(context)
        if k is not None:
            rates[k] = self._state_port.Eval(context)[self._nq + self._coordinates[k]]
        derivatives.get_mutable_vector().SetFromVector(rates)

    def _calc_actuation(self, context, output):
        tau = np.array(self._actuation_input.Eval(context), dtype=float)
        k = self._braked(context)
        if k is not None:
            deflection = context.get_continuous_state_vector().GetAtIndex(k)
            rate = self._state_port.Eval(context)[self._nq + self._coordinates[k]]
            tau[k] = _torque(self._brake, deflection, rate)
        output.SetFromVector(tau)


# A torque limit (N m): > 0, inf for none.
Limit = Annotated[float, Range(0.0, math.inf, low_open=True, infinite=True)]
Limits = Limit | np.ndarray | Sequence[Limit]


def torque_limit_vector(limits: Limits, nu: int) -> np.ndarray:
    """Per-actuator limits (N m) from a scalar or nu values, each > 0 (inf = none)."""
    if not 0 <= nu <= 10_000:
        raise FreeswingError(f"nu (the actuators) must lie within 0..10,000, got {nu!r}")
    items = np.ravel(limits).tolist() if isinstance(limits, list | tuple | np.ndarray) else [limits]
    if not all(is_number(v) for v in items):
        raise FreeswingError(
            f"torque limits must be a positive number or {nu} positive numbers "
            f"(inf for none), got {limits!r}"
        )
    values = np.asarray(items, dtype=float).reshape(-1)
    if values.size == 1:
        values = np.full(nu, values.item())
    if values.size != nu or np.any(np.isnan(values)) or np.any(values <= 0.0):
        raise FreeswingError(
            f"torque limits must be a positive number or {nu} positive numbers "
            f"(inf for none), got {limits!r}"
        )
    return values


class ActuatorSaturation(LeafSystem):
    """The actuators' torque limits: tau_k clipped to [-limit_k, limit_k].

    .. pydrake_system::

        name: ActuatorSaturation
        input_ports:
        - actuation
        output_ports:
        - actuation
        - saturated

    Ports:
        actuation (input): the commanded torques (nu).
        actuation (output): the torques the actuators can give.
        saturated: 1.0 for each actuator whose command exceeds its limit,
            else 0.0; log it to count saturated samples per actuator
            (``saturation_counts``).

    Args:
        plant: the finalized plant (for nu).
        limits: a positive scalar or one per actuator (N m); inf: no limit.
    """

    def __init__(self, plant: MultibodyPlant, limits: Limits):
        super().__init__()
        check_finalized(plant, "ActuatorSaturation's plant")
        nu = plant.num_actuators()
        self._limits = torque_limit_vector(limits, nu)
        self._input = self.DeclareVectorInputPort("actuation", nu)
        self.DeclareVectorOutputPort(
            "actuation",
            nu,
            self._calc_actuation,
            prerequisites_of_calc={self._input.ticket()},
        )
        self.DeclareVectorOutputPort(
            "saturated",
            nu,
            self._calc_saturated,
            prerequisites_of_calc={self._input.ticket()},
        )

    @property
    def limits(self) -> np.ndarray:
        return self._limits.copy()

    def _calc_actuation(self, context, output):
        output.SetFromVector(np.clip(self._input.Eval(context), -self._limits, self._limits))

    def _calc_saturated(self, context, output):
        output.SetFromVector((np.abs(self._input.Eval(context)) > self._limits).astype(float))


def saturation_counts(saturated_log: np.ndarray) -> np.ndarray:
    """Saturated samples per actuator from a logged ``saturated`` output (N x nu: 0/1, or
    true/false)."""
    if np.ndim(saturated_log) != 2:
        raise FreeswingError(
            "saturation_counts(): saturated_log must be a 2-D array (N samples x nu), got "
            f"shape {np.shape(saturated_log)}"
        )
    log = np.asarray(saturated_log)
    if log.dtype.kind not in "biuf" or not np.isin(log, (0, 1)).all():
        raise FreeswingError(
            "saturation_counts(): saturated_log must hold 0/1 (or true/false) samples, got "
            f"{shown(saturated_log)}"
        )
    return np.count_nonzero(log > 0.5, axis=0)


@dataclass(frozen=True)
class ResidualThresholds:
    """The threshold of a momentum residual, per actuator, as a rule.

    For actuator k (driving coordinate c), at each instant:

        threshold_c = fixed_k + load_fraction |tau_bar_k| + noise_sigmas sigma_c

    - ``fixed``: a floor (N m) per actuator, e.g. a small fraction of each
      actuator's rating (``FailureSpec.threshold_rating_fraction``).
    - ``load_fraction``: tau_bar is the commanded torque through the same
      first-order lag as the residual (bandwidth K_O). A model whose masses
      are off by a fraction e leaves a residual of about e times each
      joint's load, where a failed motor leaves all of it: the rule scales
      with the arm, from a wrist of 1 N m to a shoulder of 100 N m.
    - ``noise_sigmas``: sigma_c = K_O |(M(q) diag(velocity_std))_c| (2-norm of
      the row), the standard deviation of the residual a sampled observer
      reads from velocities with that noise (r = K_O (z - M v)); position
      noise acts only through M(q) and F(q, v), far less.

    Unactuated coordinates have an infinite threshold.

    Attributes:
        fixed: (nu,) N m, each > 0.
        load_fraction: >= 0.
        noise_sigmas: >= 0.
        velocity_std: (nv,) rad/s (or m/s), >= 0; None: noise-free.
    """

    fixed: np.ndarray
    load_fraction: float = 0.0
    noise_sigmas: float = 0.0
    velocity_std: np.ndarray | None = None

    def __post_init__(self):
        try:
            fixed = number_array(self.fixed).reshape(-1)
        except (TypeError, ValueError):
            raise FreeswingError(
                f"the residual thresholds' fixed parts must be numbers (N m), got {self.fixed!r}"
            ) from None
        if fixed.size == 0 or not np.all(fixed > 0.0) or np.any(np.isnan(fixed)):
            raise FreeswingError(
                f"the residual thresholds' fixed parts must be > 0 N m, got {fixed.tolist()!r}"
            )
        object.__setattr__(self, "fixed", fixed)
        for name in ("load_fraction", "noise_sigmas"):
            value = check_number(f"the residual thresholds' {name}", getattr(self, name))
            if value < 0.0:
                raise FreeswingError(f"the residual thresholds' {name} must be >= 0, got {value!r}")
            object.__setattr__(self, name, value)
        if self.velocity_std is not None:
            std = number_array(self.velocity_std, "velocity_std").reshape(-1)
            if not np.all(np.isfinite(std)) or np.any(std < 0.0):
                raise FreeswingError(f"velocity_std must be >= 0, got {std.tolist()!r}")
            object.__setattr__(self, "velocity_std", std if np.any(std > 0.0) else None)

    def _noise_sigma(self, gain, M):
        if self.velocity_std is None or self.noise_sigmas == 0.0:
            return np.zeros(M.shape[0])
        return gain * np.linalg.norm(M * self.velocity_std[None, :], axis=1)

    @implementation(_noise_sigma)
    def noise_sigma(self, gain: Positive, M: Array("n", "n")) -> np.ndarray:
        """sigma (nv): the residual's noise standard deviation at the mass matrix M."""
        if self.velocity_std is not None and self.velocity_std.size != M.shape[0]:
            raise FreeswingError(
                f"noise_sigma(): M must be {self.velocity_std.size} x {self.velocity_std.size} "
                f"(one row per velocity_std), got {M.shape[0]} x {M.shape[1]}"
            )
        return self._noise_sigma(gain, M)

    def _evaluate(self, coordinates, tau_bar, sigma, nv):
        out = np.full(nv, np.inf)
        load = self.load_fraction * np.abs(tau_bar)
        out[coordinates] = self.fixed + load + self.noise_sigmas * sigma[coordinates]
        return out

    @implementation(_evaluate)
    def evaluate(
        self,
        coordinates: Array("nu"),
        tau_bar: Array("nu"),
        sigma: Array("nv"),
        nv: Annotated[int, Range(1, 10_000)],
    ) -> np.ndarray:
        """The thresholds (nv) from tau_bar (nu) and sigma (nv); inf off the actuators.
        ``coordinates``: the velocity index each actuator drives."""
        index = coordinates.astype(int)
        if (
            not np.array_equal(index, coordinates)
            or np.any((index < 0) | (index >= nv))
            or self.fixed.size not in (1, index.size)
            or sigma.size != nv
        ):
            raise FreeswingError(
                f"evaluate(): coordinates must be {self.fixed.size} velocity indices below nv = "
                f"{nv} and sigma {nv} values, got {shown(coordinates)} and {sigma.size}"
            )
        return self._evaluate(index, tau_bar, sigma, nv)


def check_thresholds(thresholds, plant: MultibodyPlant | None = None):
    """``thresholds`` if it is a ResidualThresholds or None (of ``plant``'s sizes when
    given: a fixed part per actuator, a velocity_std per velocity); else one sentence."""
    if thresholds is not None and not isinstance(thresholds, ResidualThresholds):
        raise FreeswingError(f"thresholds must be a ResidualThresholds or None, got {thresholds!r}")
    if thresholds is not None and plant is not None:
        nu, nv = plant.num_actuators(), plant.num_velocities()
        std = thresholds.velocity_std
        if thresholds.fixed.size not in (1, nu) or (std is not None and std.size != nv):
            raise FreeswingError(
                f"thresholds must be of the plant's sizes: fixed one or {nu} values (one per "
                f"actuator), velocity_std {nv} (one per velocity); got {thresholds.fixed.size} "
                f"and {'None' if std is None else std.size}"
            )
    return thresholds


def threshold_floors(
    ratings: np.ndarray | Sequence[float],
    rating_fraction: NonNegative,
    absolute: NonNegative,
) -> np.ndarray:
    """Per actuator: ``rating_fraction`` of its rating, or ``absolute`` (N m) without one.
    A rating that is not a positive finite number (inf, NaN, 0) is no rating."""
    ratings = np.asarray(ratings, dtype=float)
    if ratings.ndim != 1:
        raise FreeswingError(
            f"threshold_floors(): ratings must be one number per actuator, got {shown(ratings)}"
        )
    rated = np.isfinite(ratings) & (ratings > 0.0) & (rating_fraction > 0.0)
    return np.where(rated, rating_fraction * np.where(rated, ratings, 0.0), float(absolute))


class _Scratch:
    """Per-Context scratch of the systems below: plant contexts and a result.

    ``shifted_context`` is a second plant context for evaluations at a
    shifted state (the observer's central difference).
    """

    __slots__ = ("plant_context", "shifted_context", "forces", "value")

    def __init__(self, plant):
        self.plant_context = plant.CreateDefaultContext()
        self.shifted_context = plant.CreateDefaultContext()
        self.forces = None  # a MultibodyForces work space, made on first use
        self.value = None


def _declare_terms_cache(system: LeafSystem, plant: MultibodyPlant, state_port, calc):
    """A cache entry holding a scratch plant context, recomputed when the state changes."""
    model = AbstractValue.Make(_Scratch(plant))
    return system.DeclareCacheEntry(
        description="plant_context_and_terms",
        value_producer=ValueProducer(allocate=model.Clone, calc=calc),
        prerequisites_of_calc={state_port.ticket()},
    )


# Step of the central difference of M along qdot, relative to max|qdot|:
# the cube root of machine epsilon balances truncation and round-off.
_MDOT_STEP = np.cbrt(np.finfo(float).eps)


def calc_mass_matrix_rate_times_v(
    plant: MultibodyPlant,
    context: Annotated[Context, Of("plant")],
    shifted_context: Annotated[Context, Of("plant")],
) -> np.ndarray:
    """Mdot(q, v) v by a central difference of M(q) along qdot.

    ``shifted_context`` is a scratch context of ``plant`` (its positions are
    overwritten). Exact to about 1e-10 relative for positions in a vector
    space (revolute, prismatic joints), which is all the planar preset has.
    """
    q = plant.GetPositions(context)
    v = plant.GetVelocities(context)
    qdot = plant.MapVelocityToQDot(context, v)
    scale = float(np.max(np.abs(qdot), initial=0.0))
    if scale == 0.0:
        return np.zeros(plant.num_velocities())
    h = _MDOT_STEP / scale
    plant.SetPositions(shifted_context, q + h * qdot)
    M_plus = plant.CalcMassMatrix(shifted_context)
    plant.SetPositions(shifted_context, q - h * qdot)
    M_minus = plant.CalcMassMatrix(shifted_context)
    return (M_plus - M_minus) @ v / (2.0 * h)


class MomentumObserver(LeafSystem):
    """De Luca and Mattone's generalized-momentum residual, signed as the missing torque.

    With the generalized momentum p = M(q) v, Drake's dynamics
    M vdot + F(q, v) = B tau_actual (F = C v + G + damping, see
    ``calc_nonactuation_forces``) give dp/dt = B tau_actual - F + Mdot v, and
    Mdot v - C v = C^T v, so this is the residual of the paper-style
    formula with C^T v - G written as Mdot v - F. The observer integrates

        dz/dt = B tau_cmd - F(q, v) + Mdot(q, v) v - r,   z(0) = M(q0) v0,
        r = K_O (z - M(q) v),

    which gives dr/dt = K_O (B (tau_cmd - tau_actual) - r): r is a first-order
    (time constant 1 / K_O) estimate of the generalized torque that was
    commanded but did not arrive (De Luca's r with the opposite sign). After
    a free-swinging failure of actuator k it tends to tau_cmd,k on actuator
    k's coordinate and stays near zero on the others, which isolates the
    failure. No acceleration is measured.

    .. pydrake_system::

        name: MomentumObserver
        input_ports:
        - estimated_state
        - actuation
        output_ports:
        - residual

    Ports:
        estimated_state: the plant state [q; v].
        actuation: the commanded torques tau_cmd (nu), as sent to the
            actuators (after any torque limit).
        residual: r (nv), N m for revolute joints.

    Continuous state z (nv), set to M(q0) v0 by an initialization event;
    with ``thresholds`` whose load fraction is > 0, also tau_bar (nu), the
    commanded torque through the residual's lag: d tau_bar/dt = K_O (tau -
    tau_bar), from 0.

    Args:
        plant: the finalized plant (float); its model is the observer's.
        gain: K_O (1/s), > 0.
        thresholds: a ``ResidualThresholds`` rule: adds the output
            ``threshold`` (nv) for a supervisor's ``threshold`` input. None:
            no such output (the supervisor's fixed threshold).
    """

    def __init__(
        self, plant: MultibodyPlant, gain: float, thresholds: ResidualThresholds | None = None
    ):
        super().__init__()
        check_finalized(plant, "the observer's plant")
        self._plant = plant
        self._gain = _check_positive("the observer gain", gain)
        if self._gain > MAX_OBSERVER_GAIN:
            raise FreeswingError(
                f"the observer gain must be at most {MAX_OBSERVER_GAIN:g} 1/s (a bandwidth "
                f"far past any sensor's), got {gain!r}"
            )
        self._B = np.asarray(plant.MakeActuationMatrix(), dtype=float)
        nv = plant.num_velocities()
        nx = plant.num_positions() + nv
        self._nv = nv
        self._state_port = self.DeclareVectorInputPort("estimated_state", nx)
        self._actuation_port = self.DeclareVectorInputPort("actuation", plant.num_actuators())
        self._thresholds = check_thresholds(thresholds, plant)
        self._filtered = thresholds is not None and thresholds.load_fraction > 0.0
        self.DeclareContinuousState(nv + (plant.num_actuators() if self._filtered else 0))
        self._terms_cache = _declare_terms_cache(self, plant, self._state_port, self._calc_terms)
        self.DeclareInitializationUnrestrictedUpdateEvent(self._initialize)
        self.DeclareVectorOutputPort(
            "residual",
            nv,
            self._calc_residual,
            prerequisites_of_calc={self.xc_ticket(), self._terms_cache.ticket()},
        )
        if thresholds is not None:
            self._coordinates = actuator_coordinates(plant)
            self.DeclareVectorOutputPort(
                "threshold",
                nv,
                self._calc_threshold,
                prerequisites_of_calc={self.xc_ticket()},
            )

    @property
    def gain(self) -> float:
        return self._gain

    def _calc_terms(self, context, abstract_value):
        scratch = abstract_value.get_mutable_value()
        plant, plant_context = self._plant, scratch.plant_context
        plant.SetPositionsAndVelocities(plant_context, self._state_port.Eval(context))
        scratch.value = (
            plant.CalcMassMatrix(plant_context) @ plant.GetVelocities(plant_context),  # M v
            _calc_nonactuation_forces(plant, plant_context),  # F
            calc_mass_matrix_rate_times_v(plant, plant_context, scratch.shifted_context),
        )

    def _momentum(self, context) -> np.ndarray:
        return self._terms_cache.Eval(context).value[0]

    def _residual(self, context) -> np.ndarray:
        z = context.get_continuous_state_vector().CopyToVector()[: self._nv]
        return self._gain * (z - self._momentum(context))

    def _initialize(self, context, state):
        x = np.zeros(state.get_continuous_state().size())
        x[: self._nv] = self._momentum(context)
        state.get_mutable_continuous_state().SetFromVector(x)

    def DoCalcTimeDerivatives(self, context, derivatives):
        _, F, Mdot_v = self._terms_cache.Eval(context).value
        tau_cmd = self._actuation_port.Eval(context)
        zdot = self._B @ tau_cmd - F + Mdot_v - self._residual(context)
        if self._filtered:
            tau_bar = context.get_continuous_state_vector().CopyToVector()[self._nv :]
            zdot = np.concatenate([zdot, self._gain * (tau_cmd - tau_bar)])
        derivatives.get_mutable_vector().SetFromVector(zdot)

    def _calc_residual(self, context, output):
        output.SetFromVector(self._residual(context))

    def _calc_threshold(self, context, output):
        x = context.get_continuous_state_vector().CopyToVector()
        tau_bar = x[self._nv :] if self._filtered else np.zeros(len(self._coordinates))
        output.SetFromVector(
            _thresholds_now(
                self._thresholds, self._coordinates, tau_bar, np.zeros(self._nv), self._nv
            )
        )


class FailureSupervisor(LeafSystem):
    """Decides when the controller learns of a failure and which law runs.

    Modes: 0 while every actuator is believed healthy, k + 1 once actuator k
    is known to have failed. The mode is latched (a failed actuator is not
    trusted again). Two ways to learn of the failure:

    - ``told``: at a known time (e.g. the failure time plus a reporting
      delay), that actuator is declared failed.
    - ``observer``: every ``check_period`` seconds the supervisor reads a
      ``MomentumObserver`` residual; when |r| on some actuated coordinate
      exceeds ``threshold``, the actuator driving the coordinate with the
      largest |r| is declared failed (detection and isolation).

    .. pydrake_system::

        name: FailureSupervisor
        input_ports:
        - residual
        output_ports:
        - selector
        - active_mode

    Ports:
        residual: the observer's residual (nv); read in ``observer`` mode only.
        selector: InputPortIndex(1 + mode), for the ``port_selector`` input
            of a Drake PortSwitch whose inputs are declared in mode order
            (first the all-actuated law, then one law per failed actuator;
            a PortSwitch's selector is its input 0).
        active_mode: [mode] as a float, for logging and for ``JointBrake``.

    Discrete state: [mode, detection time (nan before)].

    Args:
        plant: the finalized plant (actuator names and coordinates).
        detection: ``told`` or ``observer``.
        actuator: with ``told``, the failed actuator's name.
        time: with ``told``, when the supervisor learns of it (s, >= 0;
            inf: never, for a run without failure).
        threshold: with ``observer``, the residual threshold (N m), > 0,
            the same for every actuator; None with ``threshold_input``.
        check_period: with ``observer``, seconds between checks.
        threshold_input: with ``observer``, declare an input ``threshold``
            (nv, a threshold per coordinate, e.g. an observer's ``threshold``
            output built from ``ResidualThresholds``) instead of the fixed
            ``threshold``; the actuator declared failed is then the one whose
            |r| is the largest multiple of its threshold.
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        *,
        detection: str = "told",
        actuator: str | None = None,
        time: float | None = None,
        threshold: float | None = None,
        check_period: float = DEFAULT_CHECK_PERIOD,
        threshold_input: bool = False,
    ):
        super().__init__()
        check_finalized(plant, "FailureSupervisor's plant")
        if detection not in DETECTION_METHODS:
            raise FreeswingError(
                f"unknown detection {detection!r}: use one of {', '.join(DETECTION_METHODS)}"
            )
        self._detection = detection
        period = check_period_s(check_period, "the check period")  # checked though "told"
        self._coordinates = actuator_coordinates(plant)
        self._names = actuator_names(plant)
        self._residual_port = self.DeclareVectorInputPort("residual", plant.num_velocities())
        self._state = self.DeclareDiscreteState(np.array([0.0, np.nan]))
        if detection == "told":
            self._told_index = actuator_index(plant, actuator)
            told_time = float("nan") if time is None else float(time)
            if told_time != np.inf:
                told_time = check_failure_time(time)
                self.DeclarePeriodicDiscreteUpdateEvent(_ONE_SHOT_PERIOD, told_time, self._told)
            self._threshold = None
        else:
            self._threshold_port = None
            if not isinstance(threshold_input, bool):
                raise FreeswingError(
                    f"threshold_input must be true or false, got {threshold_input!r}"
                )
            if threshold_input:
                self._threshold_port = self.DeclareVectorInputPort(
                    "threshold", plant.num_velocities()
                )
                self._threshold = None
            elif threshold is None:
                raise FreeswingError("observer detection needs a residual threshold (N m)")
            else:
                self._threshold = _check_positive("the residual threshold", threshold)
            self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._check)
        self.DeclareAbstractOutputPort(
            "selector",
            lambda: AbstractValue.Make(InputPortIndex(1)),
            self._calc_selector,
            prerequisites_of_calc={self.xd_ticket()},
        )
        self.DeclareVectorOutputPort(
            "active_mode", 1, self._calc_mode, prerequisites_of_calc={self.xd_ticket()}
        )

    @property
    def detection(self) -> str:
        return self._detection

    @property
    def threshold(self) -> float | None:
        return self._threshold

    def mode(self, context: Annotated[Context, Of("self")]) -> int:
        """The current mode (0 healthy, k + 1 actuator k failed) in this system's context."""
        return int(round(context.get_discrete_state(self._state).GetAtIndex(0)))

    def detection_time(self, context: Annotated[Context, Of("self")]) -> float:
        """When the failure became known (s), nan if it has not."""
        return float(context.get_discrete_state(self._state).GetAtIndex(1))

    def failed_actuator(self, context: Annotated[Context, Of("self")]) -> str | None:
        """The name of the actuator the supervisor declared failed, None before."""
        mode = _mode(self, context)
        return self._names[mode - 1] if mode > 0 else None

    def _declare(self, context, discrete_state, index: int):
        discrete_state.get_mutable_vector(self._state).SetFromVector(
            [index + 1.0, context.get_time()]
        )

    def _told(self, context, discrete_state):
        if _mode(self, context) != 0:
            return EventStatus.DidNothing()
        self._declare(context, discrete_state, self._told_index)
        return EventStatus.Succeeded()

    def _check(self, context, discrete_state):
        if _mode(self, context) != 0:
            return EventStatus.DidNothing()
        levels = np.abs(self._residual_port.Eval(context)[self._coordinates])
        if levels.size == 0:
            return EventStatus.DidNothing()
        if self._threshold_port is not None:
            levels = levels / self._threshold_port.Eval(context)[self._coordinates]
            if levels.max() <= 1.0:
                return EventStatus.DidNothing()
        elif levels.max() <= self._threshold:
            return EventStatus.DidNothing()
        self._declare(context, discrete_state, int(np.argmax(levels)))
        return EventStatus.Succeeded()

    def _calc_selector(self, context, output):
        output.set_value(InputPortIndex(1 + _mode(self, context)))

    def _calc_mode(self, context, output):
        output.SetAtIndex(0, float(_mode(self, context)))


class LockedJointController(LeafSystem):
    """Cartesian control of the arm with failed joints braked: the approach the paper avoids.

    Earlier fault-tolerant schemes lock a failed joint with a brake and go on
    controlling the remaining, fully actuated arm. This law models the locked
    joints as rigid (vdot_l = 0): with the other coordinates o,
    M_oo vdot_o + F_o = B_o tau and p_ddot = J_o vdot_o + Jdot v, so the
    locked arm's decoupling matrix and drift are eqs. (10)-(11) of that
    reduced model, D_L = J_o M_oo^-1 B_o and b_L = Jdot v - J_o M_oo^-1 F_o,
    computed by ``decoupling_matrix_and_drift`` from the terms of the
    ``DecouplingEvaluator`` (any task kind). The law is the paper's eq. (12)
    on them, with the outer loop of ``task_command`` (the controller's),

        v = a_ff + Kd e_dot + Kp e,   tau = D_L# (v - b_L),

    exact while the brake holds (a ``JointBrake`` is a stiff spring, so
    nearly). D_L loses rank where the locked arm does (the workspace of the
    locked arm is smaller); then it stops with DynamicSingularityError like
    the paper's controller, unless the config's damping is > 0.

    .. pydrake_system::

        name: LockedJointController
        input_ports:
        - estimated_state
        - desired_state
        - desired_acceleration
        output_ports:
        - actuation
        - singularity_measure

    Ports as CartesianUnderactuatedController's (their sizes follow the task
    kind); ``actuation`` is exactly 0 for the locked joints' actuators,
    ``singularity_measure`` is det(D_L D_L^T).

    Args:
        plant: the finalized plant.
        end_effector: the controlled point, axes and task kind.
        locked_joints: names of the braked joints (their actuators are dead).
        config: a ControllerConfig (gains, threshold, damping).
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        end_effector: Annotated[EndEffector, Of("plant")],
        locked_joints: str | Sequence[str],
        config: ControllerConfig | None = None,
    ):
        super().__init__()
        check_finalized(plant, "LockedJointController's plant")
        config = ControllerConfig() if config is None else config
        partition = actuation_partition(plant, locked_joints)
        check_assumption_1(partition, end_effector)
        self._plant = plant
        self._end_effector = end_effector
        self._partition = partition
        self._evaluator = DecouplingEvaluator(plant, end_effector, partition)
        self._kp, self._kd = config.gains(end_effector.m)
        self._threshold = config.singularity_threshold
        self._damping = config.damping
        locked = set()
        for name in [locked_joints] if isinstance(locked_joints, str) else locked_joints:
            joint = plant.GetJointByName(name)
            locked |= set(
                range(joint.velocity_start(), joint.velocity_start() + joint.num_velocities())
            )
        self._others = np.array([i for i in range(plant.num_velocities()) if i not in locked])
        self._B_others = partition.B[np.ix_(self._others, partition.live)]
        self._nq = plant.num_positions()
        nx = plant.num_positions() + plant.num_velocities()
        self._state_port = self.DeclareVectorInputPort("estimated_state", nx)
        self._desired_state_port = self.DeclareVectorInputPort(
            "desired_state", end_effector.desired_state_size
        )
        self._desired_acceleration_port = self.DeclareVectorInputPort(
            "desired_acceleration", end_effector.desired_acceleration_size
        )
        self._terms_cache = _declare_terms_cache(self, plant, self._state_port, self._calc_terms)
        self.DeclareVectorOutputPort(
            "actuation",
            plant.num_actuators(),
            self._calc_actuation,
            prerequisites_of_calc={
                self._terms_cache.ticket(),
                self._desired_state_port.ticket(),
                self._desired_acceleration_port.ticket(),
            },
        )
        self.DeclareVectorOutputPort(
            "singularity_measure",
            1,
            self._calc_measure,
            prerequisites_of_calc={self._terms_cache.ticket()},
        )

    def _calc_terms(self, context, abstract_value):
        scratch = abstract_value.get_mutable_value()
        x = self._state_port.Eval(context)
        self._plant.SetPositionsAndVelocities(scratch.plant_context, x)
        if scratch.forces is None:
            scratch.forces = self._evaluator.make_forces()
        evaluation = _evaluate_task(self._evaluator, scratch.plant_context, scratch.forces)
        o = self._others
        D, b = _decoupling_matrix_and_drift(
            evaluation.M[np.ix_(o, o)],
            evaluation.J[:, o],
            self._B_others,
            evaluation.F[o],
            evaluation.Jdot_v,
        )
        measured = _measure_task(self._end_effector, evaluation, x[self._nq :])
        scratch.value = (measured, D, b, float(_singularity_measure(D)))

    def _calc_actuation(self, context, output):
        measured, D, b, measure = self._terms_cache.Eval(context).value
        v = _task_command(
            self._end_effector,
            measured,
            self._desired_state_port.Eval(context),
            self._desired_acceleration_port.Eval(context),
            self._kp,
            self._kd,
        ).acceleration
        damping = 0.0
        if self._damping > 0.0:
            damping = _damping_schedule(D, self._damping)
        elif measure <= self._threshold:
            raise DynamicSingularityError(
                context.get_time(),
                self._state_port.Eval(context)[: self._nq],
                measure,
                self._threshold,
            )
        tau = np.zeros(self._plant.num_actuators())
        tau[self._partition.live] = _pseudoinverse_solve(D, v - b, damping)
        output.SetFromVector(tau)

    def _calc_measure(self, context, output):
        output.SetAtIndex(0, self._terms_cache.Eval(context).value[3])


check_arguments(globals())

# The per-step math calls the implementations, not the checked wrappers.
(
    _calc_nonactuation_forces,
    _decoupling_matrix_and_drift,
    _measure_task,
    _singularity_measure,
    _task_command,
    _damping_schedule,
    _pseudoinverse_solve,
) = map(
    unchecked,
    (
        calc_nonactuation_forces,
        decoupling_matrix_and_drift,
        measure_task,
        singularity_measure,
        task_command,
        damping_schedule,
        pseudoinverse_solve,
    ),
)
_evaluate_task, _mode, _torque, _thresholds_now, _noise_sigma = map(
    unchecked,
    (
        DecouplingEvaluator.evaluate_task,
        FailureSupervisor.mode,
        BrakeGains.torque,
        ResidualThresholds.evaluate,
        ResidualThresholds.noise_sigma,
    ),
)
