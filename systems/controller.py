"""The paper's Cartesian feedback-linearizing controller, eqs. (15)-(16), for every task kind."""

# No `from __future__ import annotations` here: pydrake's yaml_dump_typed
# reads ControllerConfig's field types, which must be types, not strings.

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import field
from typing import Annotated

import numpy as np
from numpy.typing import ArrayLike
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, Joint
from pydrake.systems.framework import Context, LeafSystem, ValueProducer

from freeswing.systems.arguments import Of, Range, check_arguments, unchecked
from freeswing.systems.dynamics import (
    DEFAULT_SINGULARITY_THRESHOLD,
    MAX_PERIOD_S,
    MIN_PERIOD_S,
    DecouplingEvaluator,
    DynamicSingularityError,
    EndEffector,
    FreeswingError,
    actuation_partition,
    check_assumption_1,
    check_number,
    damping_schedule,
    inverse,
    is_number,
    pseudoinverse,
    pseudoinverse_factors,
)
from freeswing.systems.tasks import measure_task, task_error

DEFAULT_KP = 1000.0
# The largest gain (kp in 1/s^2, kd in 1/s) and posture frequency (rad/s): a bandwidth of
# 1e6 rad/s is far past any robot's; beyond, the law's products leave the floats.
MAX_GAIN = 1e12
MAX_POSTURE_FREQUENCY = 1e6
# The largest posture damping ratio: 2 zeta w_n stays within MAX_GAIN's bandwidth.
MAX_DAMPING_RATIO = 1e6
DEFAULT_KD = 2.0 * np.sqrt(1000.0)


def _number_list(name: str, value) -> list[float]:
    """``value`` (a number or a flat sequence of numbers) as a list of Python floats;
    bools and text are not numbers (their range is checked by the caller)."""
    items = value.tolist() if isinstance(value, np.ndarray) and value.ndim <= 1 else value
    if not isinstance(items, list | tuple):
        items = [items]
    out = []
    for item in items:
        if not is_number(item):
            raise FreeswingError(f"{name} must be numbers, got {value!r}")
        try:
            out.append(float(item))
        except OverflowError:  # an int past the float range
            out.append(math.inf)
    return out


def _finite_number(name: str, value) -> float:
    return check_number(name, value, nonnegative=True)


@dataclasses.dataclass(frozen=True)
class ControllerConfig:
    """Settings of the CartesianUnderactuatedController, as plain data.

    Plain Python types only, so pydrake's ``yaml_dump_typed`` writes it and
    a scenario can carry it. Each value is checked once, here.

    Attributes:
        kp: proportional gain; one value for every controlled axis, or one
            per axis. Each > 0.
        kd: derivative gain, like kp.
        singularity_threshold: the paper's eps: the controller stops at
            det(D D^T) <= eps (unless damped). Finite, >= 0.
        damping: largest damping of the damped pseudoinverse, also the
            smallest singular value of D below which it acts; 0 = stop at a
            singularity instead. Finite, >= 0.
        torque_limits: |tau| bounds (N m or N), empty for none, one value
            for every actuator or one per actuator; each > 0. The controller
            does not saturate; a diagram applies them.
        null_space_damping: K_null >= 0 (N m s / rad). With more live
            actuators than controlled coordinates (r > m) the minimum-norm
            law leaves the self-motion free; the controller then adds
            (I - D# D) tau_0, tau_0 = -K_null qdot_live, which damps it and
            (with the exact inverse) changes no end-effector acceleration,
            since D (I - D# D) = 0 (Property 1). 0: the paper's law.
        posture_frequency: w_n (rad/s) of the null-space posture term, >= 0;
            0 (the default) = off. With r > m the controller adds a torque in
            the null space of D (so the task acceleration is unchanged) that
            makes the live joints' self-motion acceleration follow the
            joint-space PD a_0 = w_n^2 (q* - q) - 2 zeta w_n v (see
            CartesianUnderactuatedController): the self-motion is held at
            the posture q*, not only slowed. A frequency, so one value suits
            any arm; 5 rad/s holds the UR5's and the planar arms'.
        posture_damping_ratio: zeta of that PD, > 0; 1 (critical) by default.
        posture: q* (the plant's nq joint positions); empty (the default):
            the configuration at the start, latched from ``estimated_state``
            by an initialization event into the controller's Context.
        period: the sampling period (s) of a digital controller, >= 0; 0 (the
            default): the continuous law. With a period the controller
            samples its inputs every ``period`` s (first at initialization),
            computes tau and the measure, and holds them (zero-order hold).
        stop_at_singularity: True (the default): at det(D D^T) <= the
            threshold (undamped) the actuation output raises
            DynamicSingularityError, so a singularity is never silent in any
            diagram. False: the output stays finite there (the damped inverse
            with lambda^2 = the threshold), for a caller that stops the run
            itself on accepted steps, as ``freeswing.runner.run``'s monitor does.
    """

    kp: list[float] = field(default_factory=lambda: [DEFAULT_KP])
    kd: list[float] = field(default_factory=lambda: [DEFAULT_KD])
    singularity_threshold: float = DEFAULT_SINGULARITY_THRESHOLD
    damping: float = 0.0
    torque_limits: list[float] = field(default_factory=list)
    null_space_damping: float = 0.0
    stop_at_singularity: bool = True
    posture_frequency: float = 0.0
    posture_damping_ratio: float = 1.0
    posture: list[float] = field(default_factory=list)
    period: float = 0.0

    def __post_init__(self):
        for name in ("kp", "kd"):
            gains = _number_list(name, getattr(self, name))
            if not gains:
                raise FreeswingError(f"{name} needs at least one value, got []")
            if not all(math.isfinite(g) and g > 0.0 for g in gains):
                raise FreeswingError(
                    f"{name} must be positive and finite, got {getattr(self, name)!r}"
                )
            if max(gains) > MAX_GAIN:
                raise FreeswingError(
                    f"{name} must be at most {MAX_GAIN:g} (a bandwidth of 1e6 rad/s), got "
                    f"{getattr(self, name)!r}"
                )
            object.__setattr__(self, name, gains)
        threshold = check_number("singularity_threshold", self.singularity_threshold, positive=True)
        object.__setattr__(self, "singularity_threshold", threshold)
        damping = _finite_number("damping", self.damping)
        if not math.isfinite(damping * damping):
            raise FreeswingError(
                f"damping must be small enough that damping**2 is finite, got {self.damping!r}"
            )
        object.__setattr__(self, "damping", damping)
        limits = _number_list("torque_limits", self.torque_limits)
        if not all(math.isfinite(x) and x > 0.0 for x in limits):
            raise FreeswingError(
                f"torque_limits must be positive and finite, got {self.torque_limits!r}"
            )
        object.__setattr__(self, "torque_limits", limits)
        if not isinstance(self.stop_at_singularity, bool):
            raise FreeswingError(
                f"stop_at_singularity must be true or false, got {self.stop_at_singularity!r}"
            )
        null = _finite_number("null_space_damping", self.null_space_damping)
        if null > MAX_GAIN:
            raise FreeswingError(
                f"null_space_damping must be at most {MAX_GAIN:g} N m s/rad, got "
                f"{self.null_space_damping!r}"
            )
        object.__setattr__(self, "null_space_damping", null)
        frequency = _finite_number("posture_frequency", self.posture_frequency)
        if not 0.0 <= frequency <= MAX_POSTURE_FREQUENCY:
            raise FreeswingError(
                f"posture_frequency must lie within 0..{MAX_POSTURE_FREQUENCY:g} rad/s, got "
                f"{self.posture_frequency!r}"
            )
        object.__setattr__(self, "posture_frequency", frequency)
        ratio = check_number("posture_damping_ratio", self.posture_damping_ratio, positive=True)
        if ratio > MAX_DAMPING_RATIO:
            raise FreeswingError(
                f"posture_damping_ratio must be at most {MAX_DAMPING_RATIO:g}, got "
                f"{self.posture_damping_ratio!r}"
            )
        object.__setattr__(self, "posture_damping_ratio", ratio)
        posture = _number_list("posture", self.posture)
        if not all(math.isfinite(x) for x in posture):
            raise FreeswingError(f"posture must be finite joint positions, got {self.posture!r}")
        object.__setattr__(self, "posture", posture)
        period = _finite_number("period", self.period)
        if period != 0.0 and not MIN_PERIOD_S <= period <= MAX_PERIOD_S:
            raise FreeswingError(
                f"period must be 0 (continuous) or lie within {MIN_PERIOD_S:g} s (100 kHz).."
                f"{MAX_PERIOD_S:g} s, got {self.period!r}"
            )
        object.__setattr__(self, "period", period)

    def gains(self, m: Annotated[int, Range(1, 6)]) -> tuple[np.ndarray, np.ndarray]:
        """(kp, kd) as arrays of the m task coordinates."""
        return _per_axis(self.kp, "kp", m), _per_axis(self.kd, "kd", m)

    def torque_limit_vector(
        self, num_actuators: Annotated[int, Range(0, 10_000)]
    ) -> np.ndarray | None:
        """The limits as one value per actuator, or None when there are none."""
        if not self.torque_limits:
            return None
        limits = self.torque_limits
        if len(limits) == 1:
            return np.full(num_actuators, limits[0])
        if len(limits) != num_actuators:
            raise FreeswingError(
                f"torque_limits must be one value or {num_actuators} (one per actuator), "
                f"got {limits!r}"
            )
        return np.array(limits)


def _per_axis(values: list[float], name: str, m: int) -> np.ndarray:
    if len(values) == 1:
        return np.full(m, values[0])
    if len(values) != m:
        raise FreeswingError(
            f"{name} must be a scalar or {m} values (one per task coordinate), got {values!r}"
        )
    return np.array(values)


class _Scratch:
    """Per-Context work space and state-only results of the controller.

    With D# the pseudoinverse (exact or damped) of the live columns of D,
    the live actuators' torques are linear in the task error stack of
    ``task_error``,

        tau = D# (a_ff + Kd e_dot + Kp e - b) = gain [e; e_dot; a_ff - b],

    so everything but that product (and the posture term's product with
    q*) is computed once per state. "Once per state" is kept by the state's
    value: ``key`` holds the bytes of the [q; v] the terms were computed at,
    and the terms are recomputed when the input differs in any bit. So a
    time-only change (the loggers, the step monitor) and the integrator's
    next step from the state it just evaluated (Runge-Kutta 5's first stage
    is its last one's state) reuse them, which Drake's cache, notified of
    every write to the state, would recompute.

    Attributes:
        plant_context: the scratch plant context the state is written into.
        forces: a MultibodyForces work space for F.
        key: the bytes of the state the terms below hold (None before any).
        q: the state [q; v] the terms were computed at (for error messages).
        measure: det(D D^T).
        gain: D# [Kp Kd I] (r x 3m, live actuators), None at a singular
            state (undamped).
        measured: the TaskMeasurement at the state, carrying the drift b.
        position_state: [p; J v; b] (3m) of a position task without the
            posture term (the fast path; ``measured`` is None there), None
            otherwise.
        null: the null-space damping torque (I - D# D) tau_0 of the live
            actuators, None without it.
        posture: (P, D, G = W^-1 Pi, G W, c = B^T M^-1 F, B^T q, B^T v)
            for the posture term, None without it.
        tau, tau_key, inputs_key: the fast path's last torque, the ``key`` of
            the state and the bytes of the desired motion it was computed at
            (a step monitor's evaluation at the same time and state reuses it).
    """

    __slots__ = (
        "plant_context",
        "forces",
        "key",
        "q",
        "measure",
        "gain",
        "measured",
        "position_state",
        "null",
        "posture",
        "tau",
        "tau_key",
        "inputs_key",
    )

    def __init__(self, plant_context, forces):
        self.plant_context = plant_context
        self.forces = forces
        self.key = self.q = self.gain = self.measured = self.null = self.posture = None
        self.position_state = self.tau = self.tau_key = self.inputs_key = None
        self.measure = 0.0


def _keep(context, abstract_value):
    """The scratch cache entry's calc: nothing (its value is a work space, see _Scratch)."""


class CartesianUnderactuatedController(LeafSystem):
    """Cartesian control of an underactuated arm without braking its passive joints.

    Implements Shin & Lee's eqs. (15)-(16):

        v     = pddot_d - Kd (pdot_e - pdot_d) - Kp (p_e - p_d)
        tau_a = D#(q) (v - b(q, qdot)),   D = J M^-1 B,  D# = D^T (D D^T)^-1

    which gives the closed loop e_ddot + Kd e_dot + Kp e = 0 (eq. 17) while
    D has full row rank. The passive joints are the plant's joints without
    actuators, plus any listed in ``passive_joints``; nothing assumes a
    planar arm or a number of links. The task is the EndEffector's kind:
    the paper's position task, or with orientation rows (``pointing``,
    ``pose``), whose error and feed-forward ``freeswing.systems.tasks``
    defines; D, b and the measure are the same formulas on the task's J.

    .. pydrake_system::

        name: CartesianUnderactuatedController
        input_ports:
        - estimated_state
        - desired_state
        - desired_acceleration
        output_ports:
        - actuation
        - singularity_measure

    Ports:
        estimated_state: the plant state [q; v] (nq + nv).
        desired_state: position task: [p_d; pdot_d] (2m), the desired
            controlled coordinates of the end-effector and their rates.
            Pointing and pose: [p_d (k); quaternion_d (w, x, y, z) (4);
            pdot_d (k); w_d (3, world)] (2k + 7), k = len(axes); a pointing
            task points the tool axis along the quaternion's.
        desired_acceleration: position task: pddot_d (m); pointing and
            pose: [pddot_d (k); alpha_d (3, world)] (k + 3).
        actuation: tau_a (nu), in the order of the plant's ``actuation``
            input port, to which it connects directly; exactly 0 for the
            actuators of ``passive_joints``.
        singularity_measure: det(D D^T) (1), Assumption 2's monitor.

    When det(D D^T) <= ``singularity_threshold`` the actuation output raises
    DynamicSingularityError (time, q, measure), which stops a simulation,
    unless ``damping`` > 0: then the damped least-squares inverse
    D^T (D D^T + lambda^2 I)^-1 is used instead, with lambda rising smoothly
    from 0 as the smallest singular value of D falls below ``damping``
    (``damping_schedule``); it stays bounded at singular states and is the
    paper's exact inverse elsewhere.

    Null space (r > m). The minimum-norm law leaves the self-motion free;
    the controller adds (I - D# D) tau_0, which changes no task acceleration
    (D (I - D# D) = 0, Property 1), with tau_0 the sum of

    - ``null_space_damping`` K: tau_0 = -K B_live^T v (damps the self-motion);
    - the posture term (``posture_frequency`` w_n > 0). With W = B_live^T
      M^-1 B_live (the inverse of the live joints' effective inertia M~_aa,
      eq. 8), c = B_live^T M^-1 F, J~ = D W^-1 (eq. 9's J~_a, the task
      Jacobian of the live joints with the passive ones swinging), Pi =
      I - J~^+ J~ (the orthogonal projector onto the live joints'
      self-motion) and u = D# (v_cmd - b) the paper's torque:

          tau_0 = W^-1 Pi (a_0 + c - W u),
          a_0 = w_n^2 (q* - q) - 2 zeta w_n v   (live joints, B_live^T).

      tau_0 lies in the null space of D (J~ Pi = 0), and the live joints'
      acceleration B_live^T vdot = W tau - c becomes
      (I - Pi)(W u - c) + Pi a_0: its self-motion component is exactly
      Pi a_0, the PD, with gravity and the coupling to the passive joints
      compensated (c) and the self-motion that the minimum-norm torque u
      itself drives cancelled (-W u). That last part matters: u is small
      in torque, not in acceleration, so on a joint of small inertia (the
      UR5's wrist_3) it drives the self-motion fast. The inertia-scaled PD
      torque alone, tau_0 = W^-1 (B^T a_0 + c) (the collocated form of
      B^T M a_0 + F; tried first), leaves that drive, and wrist_3 drifted
      by 6-30 rad on the UR5 scenarios. Khatib's dynamically consistent
      null space projects in the kinetic-energy metric, in which such a
      joint weighs next to nothing; the projection here is orthogonal in
      joint space (rad, or m for prismatic joints), so the posture is held
      equally on every joint. On a fully actuated arm
      this is the resolved-acceleration law vdot = J^+ (v_cmd - Jdot v) +
      (I - J^+ J) a_0. A passive joint's own motion is not commanded (r - m
      of the n - m self-motion directions are); null_space_damping adds to
      the PD's damping.

    The posture q* lives in this system's Context (discrete state), latched
    from ``estimated_state`` by an initialization event unless the config
    gives it; until that event runs (``Simulator.Initialize``,
    ``ExecuteInitializationEvents``) it is the plant's default positions.

    Sampled law (``period`` > 0): a periodic discrete update (offset 0, and
    once at initialization) samples the three inputs, computes tau and the
    measure as the continuous law would at those inputs, and holds them in
    discrete state [tau (nu); measure]; both outputs read the held values.
    A singular state raises DynamicSingularityError at the update.

    Everything that depends on the state alone (the plant calls, D, b, the
    inverse and the measure) is computed once per state and kept, by the
    state's value, in a cache entry of this system's Context with its scratch
    plant context and MultibodyForces; both output ports read it, each in one
    Python call, and a new time at the same state (the loggers, a step
    monitor, the next integration step) recomputes only the product with the
    desired motion. One controller can serve several simulators at once.

    Args:
        plant: a finalized MultibodyPlant (float).
        end_effector: an EndEffector, or the Frame the end-effector point is
            fixed in (then ``point`` and ``axes`` complete it, a position
            task).
        config: a ControllerConfig (its defaults when omitted).
        point: position of the end-effector point in the frame; (0, 0, 0)
            by default.
        axes: which world coordinates of the point are controlled
            (0 = x, 1 = y, 2 = z); the paper's (0, 1) by default.
        kp, kd, singularity_threshold, damping: override the config's value
            (see ControllerConfig).
        passive_joints: names (or Joint objects) of joints to treat as
            passive although the plant has actuators on them (failed
            motors); their actuators get exactly zero torque.

    The older call form ``CartesianUnderactuatedController(plant, frame,
    point, axes, kp=..., kd=...)`` still works.
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        end_effector: EndEffector | Frame,
        config: ControllerConfig | ArrayLike | None = None,
        point: ArrayLike | Annotated[str, "the axes of the older call form"] | None = None,
        axes: str | Sequence[int] | None = None,
        *,
        kp: ArrayLike | None = None,
        kd: ArrayLike | None = None,
        singularity_threshold: float | None = None,
        damping: float | None = None,
        passive_joints: str | Joint | Sequence[str | Joint] | None = None,
    ):
        super().__init__()
        if config is not None and not isinstance(config, ControllerConfig):
            # The call form (plant, frame, point[, axes]): shift the positionals.
            if not isinstance(end_effector, Frame) or (point is not None and axes is not None):
                raise FreeswingError(
                    f"config must be a ControllerConfig, got {type(config).__name__} {config!r}"
                )
            config, point, axes = None, config, point if point is not None else axes
        if isinstance(point, str):
            raise FreeswingError(
                f"point must be finite numbers (x, y, z in the frame), got {point!r}; the axes "
                "go in axes="
            )
        end_effector = _make_end_effector(end_effector, point, axes)
        if end_effector.frame.GetParentPlant() is not plant:
            raise FreeswingError(
                f"the end effector's frame {end_effector.frame.name()!r} belongs to another "
                "plant than the controller's"
            )
        overrides = {
            name: value
            for name, value in (
                ("kp", kp),
                ("kd", kd),
                ("singularity_threshold", singularity_threshold),
                ("damping", damping),
            )
            if value is not None
        }
        config = dataclasses.replace(config or ControllerConfig(), **overrides)
        partition = actuation_partition(plant, passive_joints)
        check_assumption_1(partition, end_effector)
        m = end_effector.m
        kp_axes, kd_axes = config.gains(m)
        config.torque_limit_vector(partition.nu)  # checks their number
        nq, nv = plant.num_positions(), plant.num_velocities()
        if config.posture and len(config.posture) != nq:
            raise FreeswingError(
                f"posture must be {nq} joint positions (the plant's nq), got {config.posture!r}"
            )
        posture_on = config.posture_frequency > 0.0 and partition.r > m
        if posture_on and nq != nv:
            raise FreeswingError(
                f"the posture term needs as many positions as velocities; this plant has "
                f"nq = {nq}, nv = {nv} (a floating or ball joint): set posture_frequency to 0"
            )

        # Constant configuration, set once here and never mutated.
        self._plant = plant
        self._config = config
        self._end_effector = end_effector
        self._partition = partition
        self._evaluator = DecouplingEvaluator(plant, end_effector, partition)
        self._threshold = config.singularity_threshold
        self._damping = config.damping
        self._nq = nq
        self._m = m
        self._live = None if partition.r == partition.nu else partition.live
        self._nu = partition.nu
        self._feedback = np.hstack([np.diag(kp_axes), np.diag(kd_axes), np.eye(m)])
        # The live actuators' joint rates (B_live^T v), for the null-space term.
        self._null_gain = config.null_space_damping if partition.r > m else 0.0
        self._live_rates = partition.B[:, partition.live].T.copy()
        self._posture_gains = None
        self._fast_path = end_effector.kind == "position" and not posture_on
        self._eye_live = np.eye(partition.r)
        if posture_on:
            w_n, zeta = config.posture_frequency, config.posture_damping_ratio
            self._posture_gains = (w_n * w_n, 2.0 * zeta * w_n)

        nx = nq + nv
        self._state_port = self.DeclareVectorInputPort("estimated_state", nx)
        self._desired_state_port = self.DeclareVectorInputPort(
            "desired_state", end_effector.desired_state_size
        )
        self._desired_acceleration_port = self.DeclareVectorInputPort(
            "desired_acceleration", end_effector.desired_acceleration_size
        )

        # One cache entry holds the scratch plant context and forces, and the
        # state-only terms evaluated with them, kept by the state's value
        # (_Scratch); it depends on nothing, so Drake computes it once per
        # Context (its value is cloned, deep-copied, with each Context).
        scratch_model = AbstractValue.Make(
            _Scratch(plant.CreateDefaultContext(), self._evaluator.make_forces())
        )
        self._scratch_cache = self.DeclareCacheEntry(
            description="plant_context_and_decoupling_terms",
            value_producer=ValueProducer(allocate=scratch_model.Clone, calc=_keep),
            prerequisites_of_calc={self.nothing_ticket()},
        )
        inputs = {
            self._state_port.ticket(),
            self._desired_state_port.ticket(),
            self._desired_acceleration_port.ticket(),
        }

        # The posture q*: discrete state, latched at initialization unless given.
        self._posture_state = None
        latch = posture_on and not config.posture
        if posture_on:
            default = config.posture or plant.GetPositions(plant.CreateDefaultContext()).tolist()
            self._posture_state = self.DeclareDiscreteState(np.array(default, dtype=float))
            inputs.add(self.discrete_state_ticket(self._posture_state))

        self._period = config.period
        if self._period > 0.0:
            # [tau (nu); measure], sampled and held.
            self._held = self.DeclareDiscreteState(partition.nu + 1)
            held = {self.discrete_state_ticket(self._held)}
            self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._sample)
            self.DeclareInitializationDiscreteUpdateEvent(
                self._initialize_latch_and_sample if latch else self._sample
            )
            actuation_calc, measure_calc = self._output_held_actuation, self._output_held_measure
            actuation_prerequisites = measure_prerequisites = held
        else:
            if latch:
                self.DeclareInitializationDiscreteUpdateEvent(self._latch_posture)
            actuation_calc, measure_calc = self._calc_actuation, self._calc_measure
            actuation_prerequisites = inputs
            measure_prerequisites = {self._state_port.ticket()}

        self._actuation_port = self.DeclareVectorOutputPort(
            "actuation",
            partition.nu,
            actuation_calc,
            prerequisites_of_calc=actuation_prerequisites,
        )
        self._measure_port = self.DeclareVectorOutputPort(
            "singularity_measure",
            1,
            measure_calc,
            prerequisites_of_calc=measure_prerequisites,
        )

    @property
    def config(self) -> ControllerConfig:
        """The settings in use (the config with the keyword overrides applied)."""
        return self._config

    @property
    def end_effector(self) -> EndEffector:
        """The controlled point, axes and task kind."""
        return self._end_effector

    @property
    def partition(self):
        """The active/passive split the controller uses (dead actuators zeroed)."""
        return self._partition

    @property
    def singularity_threshold(self) -> float:
        return self._threshold

    @property
    def damping(self) -> float:
        return self._damping

    @property
    def period(self) -> float:
        """The sampling period (s); 0 for the continuous law."""
        return self._period

    def posture(self, context: Annotated[Context, Of("self")]) -> np.ndarray | None:
        """The posture q* held in this system's ``context``; None without the posture term."""
        if self._posture_state is None:
            return None
        return context.get_discrete_state(self._posture_state).CopyToVector()

    def _terms(self, context):
        """(scratch, x): the state-only terms at the state input, recomputed when it changed."""
        scratch = self._scratch_cache.Eval(context)
        x = self._state_port.Eval(context)
        key = x.tobytes()
        if key != scratch.key:
            self._calc_terms(context, scratch, x)
            scratch.key = key  # after the terms: a refused state is refused again
        return scratch, x

    def _calc_terms(self, context, scratch, x):
        # x.x is finite for finite entries (short of overflow): the cheap test first.
        if not math.isfinite(x.dot(x)) and not np.isfinite(x).all():
            raise FreeswingError(
                f"estimated_state holds a value that is not finite at t = "
                f"{context.get_time():.4f} s: {x.tolist()!r}"
            )
        nq = self._nq
        self._plant.SetPositionsAndVelocities(scratch.plant_context, x)
        posture = self._posture_gains is not None
        if self._fast_path:  # a position task without posture: the fewest calls
            v = x[nq:]
            D, scratch.position_state = _evaluate_position(
                self._evaluator, scratch.plant_context, scratch.forces, v
            )
        else:
            evaluation = _evaluate_task(
                self._evaluator, scratch.plant_context, scratch.forces, keep_inverse=posture
            )
            D = evaluation.D_live
        scratch.q = x
        measure, factor = _pseudoinverse_factors(D)
        scratch.measure = measure
        if self._damping > 0.0:
            lam = _damping_schedule(D, self._damping, measure)
        elif measure <= self._threshold and self._config.stop_at_singularity:
            scratch.gain = scratch.measured = None  # the actuation output raises
            return
        elif measure <= self._threshold:  # finite; the caller's monitor stops the run
            lam = float(np.sqrt(max(self._threshold, 1e-300)))
        else:
            lam = 0.0
        P = _pseudoinverse(D, lam, factor)
        scratch.gain = P.dot(self._feedback)
        if not self._fast_path:
            v = x[nq:]
            # The measurement carries b: task_error gives [e; e_dot; a_ff - b].
            scratch.measured = _measure_task(self._end_effector, evaluation, v, with_drift=True)
        if self._null_gain > 0.0:  # (I - D# D) tau_0, tau_0 = -K_null qdot_live
            tau_0 = -self._null_gain * self._live_rates.dot(v)
            scratch.null = tau_0 - P.dot(D.dot(tau_0))
        else:
            scratch.null = None
        if posture:
            scratch.posture = self._posture_terms(evaluation, P, D, lam, x)

    def _posture_terms(self, evaluation, P, D, lam, x):
        """The state-only factors of the posture term (see the class docstring)."""
        B = self._live_rates  # B_live^T
        M_inv_B = evaluation.M_inv.dot(B.T)
        W = B.dot(M_inv_B)
        W_inverse = _inverse(W)
        J_tilde = D.dot(W_inverse)
        gram = J_tilde.dot(J_tilde.T)
        if lam > 0.0:  # near a singularity: damped like D#, scaled to J~
            # lambda^2 in J~'s units; where D vanishes (a task row no joint moves) J~
            # does too, and lambda^2 itself keeps the inverse finite (the projector is I).
            trace_D = np.trace(D.dot(D.T))
            scale = np.trace(gram) / trace_D if trace_D > 0.0 else 1.0
            gram.flat[:: gram.shape[0] + 1] += lam * lam * (scale if scale > 0.0 else 1.0)
        projector = self._eye_live - J_tilde.T.dot(_inverse(gram).dot(J_tilde))
        G = W_inverse.dot(projector)
        c = M_inv_B.T.dot(evaluation.F)  # B^T M^-1 F
        nq = self._nq
        return (P, D, G, G.dot(W), c, B.dot(x[:nq]), B.dot(x[nq:]))

    def _torque(self, context, posture=None) -> np.ndarray:
        """tau (nu) at the context's inputs; ``posture`` overrides the Context's q*."""
        scratch, _ = self._terms(context)
        if scratch.gain is None:
            raise DynamicSingularityError(
                context.get_time(), scratch.q[: self._nq], scratch.measure, self._threshold
            )
        desired_state = self._desired_state_port.Eval(context)
        desired_acceleration = self._desired_acceleration_port.Eval(context)
        if scratch.position_state is not None:
            inputs = desired_state.tobytes() + desired_acceleration.tobytes()
            if scratch.tau_key is scratch.key and inputs == scratch.inputs_key:
                return scratch.tau  # the same state and desired motion: the same torque
            tau = self._position_torque(context, scratch, desired_state, desired_acceleration)
            scratch.tau, scratch.tau_key, scratch.inputs_key = tau, scratch.key, inputs
            return tau
        return self._general_torque(context, scratch, desired_state, desired_acceleration, posture)

    def _position_torque(self, context, scratch, desired_state, desired_acceleration):
        """tau of a position task without the posture term: D# ([p_d; pdot_d; pddot_d] - ...)."""
        # [p_d; pdot_d; pddot_d] - [p; pdot; b]: task_error's stack, element for element.
        stack = np.concatenate((desired_state, desired_acceleration))
        stack -= scratch.position_state
        tau = scratch.gain.dot(stack)  # u = D# (v_cmd - b)
        if scratch.null is not None:
            tau = tau + scratch.null
        return self._checked(context, tau, desired_state, desired_acceleration)

    def _general_torque(self, context, scratch, desired_state, desired_acceleration, posture):
        """tau of any task, with the null-space and posture terms."""
        # [e; e_dot; a_ff - b].
        stack = _task_error(
            self._end_effector, scratch.measured, desired_state, desired_acceleration
        )
        tau = scratch.gain.dot(stack)  # u = D# (v_cmd - b)
        if scratch.posture is not None:
            if posture is None:
                posture = context.get_discrete_state(self._posture_state).get_value()
            P, D, G, GW, c, Bq, Bv = scratch.posture
            stiffness, damping = self._posture_gains
            a_0 = stiffness * (self._live_rates.dot(posture) - Bq) - damping * Bv
            tau_0 = G.dot(a_0 + c) - GW.dot(tau)  # W^-1 Pi (a_0 + c - W u)
            tau_0 = tau_0 - P.dot(D.dot(tau_0))  # (I - D# D) tau_0: exact in the null space
        if scratch.null is not None:
            tau = tau + scratch.null
        if scratch.posture is not None:
            tau = tau + tau_0
        return self._checked(context, tau, desired_state, desired_acceleration)

    def _checked(self, context, tau, desired_state, desired_acceleration) -> np.ndarray:
        """tau of the live actuators, refused if not finite, as the nu actuators' torques."""
        # tau.tau is finite for finite entries (short of overflow): the cheap test first.
        # A non-finite desired input reaches tau (D# has no zero column), so it is named here.
        if not math.isfinite(tau.dot(tau)) and not np.isfinite(tau).all():
            desired = np.concatenate((desired_state, desired_acceleration))
            if not np.isfinite(desired).all():
                raise FreeswingError(
                    f"desired_state or desired_acceleration holds a value that is not finite at "
                    f"t = {context.get_time():.4f} s: {desired.tolist()!r}"
                )
            raise FreeswingError(
                f"the actuation overflowed at t = {context.get_time():.4f} s: "
                f"tau = {tau.tolist()!r} from finite inputs (the gains times the error, or the "
                f"velocity terms, pass the largest float)"
            )
        if self._live is not None:  # dead actuators get exactly zero
            live_tau, tau = tau, np.zeros(self._nu)
            tau[self._live] = live_tau
        return tau

    def _calc_actuation(self, context, output):
        output.SetFromVector(self._torque(context))

    def _calc_measure(self, context, output):
        output.SetAtIndex(0, self._terms(context)[0].measure)

    def _latch_posture(self, context, discrete_state):
        q = self._state_port.Eval(context)[: self._nq]
        discrete_state.get_mutable_vector(self._posture_state).SetFromVector(q)

    def _sample(self, context, discrete_state, posture=None):
        tau = self._torque(context, posture)
        held = discrete_state.get_mutable_vector(self._held)
        held.SetFromVector(np.append(tau, self._terms(context)[0].measure))

    def _initialize_latch_and_sample(self, context, discrete_state):
        # One handler: the sample must use the posture latched at the same instant.
        q = self._state_port.Eval(context)[: self._nq].copy()
        discrete_state.get_mutable_vector(self._posture_state).SetFromVector(q)
        self._sample(context, discrete_state, posture=q)

    def _output_held_actuation(self, context, output):
        output.SetFromVector(context.get_discrete_state(self._held).get_value()[: self._nu])

    def _output_held_measure(self, context, output):
        output.SetAtIndex(0, context.get_discrete_state(self._held).get_value()[self._nu])


def _make_end_effector(end_effector, point, axes) -> EndEffector:
    if isinstance(end_effector, EndEffector):
        if point is not None or axes is not None:
            raise FreeswingError(
                "point and axes come with the EndEffector; pass either an EndEffector "
                "or a Frame with point and axes"
            )
        return end_effector
    if not isinstance(end_effector, Frame):
        raise FreeswingError(
            f"end_effector must be an EndEffector or a Frame, got {type(end_effector).__name__}"
        )
    return EndEffector(
        frame=end_effector,
        p_FE=(0.0, 0.0, 0.0) if point is None else point,
        axes=(0, 1) if axes is None else axes,
    )


check_arguments(globals())

# The per-step math calls the implementations, not the checked wrappers.
_pseudoinverse_factors, _damping_schedule, _pseudoinverse, _measure_task, _task_error, _inverse = (
    map(
        unchecked,
        (pseudoinverse_factors, damping_schedule, pseudoinverse, measure_task, task_error, inverse),
    )
)
_evaluate_position, _evaluate_task = map(
    unchecked, (DecouplingEvaluator.evaluate_position, DecouplingEvaluator.evaluate_task)
)
