"""The paper's Cartesian feedback-linearizing controller, eqs. (15)-(16)."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame
from pydrake.systems.framework import LeafSystem, ValueProducer

from freeswing.systems.dynamics import (
    DEFAULT_SINGULARITY_THRESHOLD,
    DynamicSingularityError,
    EndEffector,
    FreeswingError,
    actuation_partition,
    calc_decoupling_terms,
    check_assumption_1,
    damping_schedule,
    pseudoinverse_solve,
)

DEFAULT_KP = 1000.0
DEFAULT_KD = 2.0 * np.sqrt(1000.0)


def _per_axis_gain(name: str, value, m: int) -> np.ndarray:
    gain = np.asarray(value, dtype=float).reshape(-1)
    if gain.size == 1:
        gain = np.full(m, gain.item())
    if gain.size != m:
        raise FreeswingError(
            f"{name} must be a scalar or {m} values (one per controlled axis), got {value!r}"
        )
    if not np.all(np.isfinite(gain)) or np.any(gain <= 0.0):
        raise FreeswingError(f"{name} must be positive and finite, got {value!r}")
    return gain


class _Scratch:
    """Per-Context scratch of the controller: a plant context and its terms."""

    __slots__ = ("plant_context", "terms")

    def __init__(self, plant_context):
        self.plant_context = plant_context
        self.terms = None


class CartesianUnderactuatedController(LeafSystem):
    """Cartesian control of an underactuated arm without braking its passive joints.

    Implements Shin & Lee's eqs. (15)-(16):

        v     = pddot_d - Kd (pdot_e - pdot_d) - Kp (p_e - p_d)
        tau_a = D#(q) (v - b(q, qdot)),   D = J M^-1 B,  D# = D^T (D D^T)^-1

    which gives the closed loop e_ddot + Kd e_dot + Kp e = 0 (eq. 17) while
    D has full row rank. The passive joints are the plant's joints without
    actuators; nothing assumes a planar arm or a number of links.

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
        desired_state: [p_d; pdot_d] (2m), the desired controlled
            coordinates of the end-effector and their rates.
        desired_acceleration: pddot_d (m).
        actuation: tau_a (nu), in the order of the plant's ``actuation``
            input port, to which it connects directly.
        singularity_measure: det(D D^T) (1), Assumption 2's monitor.

    When det(D D^T) <= ``singularity_threshold`` the actuation output raises
    DynamicSingularityError (time, q, measure), which stops a simulation,
    unless ``damping`` > 0: then the damped least-squares inverse
    D^T (D D^T + lambda^2 I)^-1 is used instead, with lambda rising smoothly
    from 0 as the smallest singular value of D falls below ``damping``
    (``damping_schedule``); it stays bounded at singular states and is the
    paper's exact inverse elsewhere.

    The scratch plant context and the evaluated terms live in cache entries
    of this system's Context, so one controller can serve several
    simulators at once.

    Args:
        plant: a finalized MultibodyPlant (float).
        frame: the frame the end-effector point is fixed in.
        point: position of the end-effector point in ``frame``.
        axes: which world coordinates of the point are controlled
            (0 = x, 1 = y, 2 = z); the paper uses (0, 1).
        kp: proportional gain, a scalar or one value per axis.
        kd: derivative gain, a scalar or one value per axis.
        singularity_threshold: the paper's eps (Remark 4).
        damping: largest damping of the pseudoinverse near singular states,
            also the singular value below which it acts (0 = stop instead).
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        frame: Frame,
        point=(0.0, 0.0, 0.0),
        axes=(0, 1),
        kp=DEFAULT_KP,
        kd=DEFAULT_KD,
        singularity_threshold: float = DEFAULT_SINGULARITY_THRESHOLD,
        damping: float = 0.0,
    ):
        super().__init__()
        partition = actuation_partition(plant)
        end_effector = EndEffector(frame=frame, p_FE=point, axes=axes)
        check_assumption_1(partition, end_effector)
        m = end_effector.m
        if not np.isfinite(singularity_threshold) or singularity_threshold < 0.0:
            raise FreeswingError(
                f"singularity_threshold must be a finite number >= 0, got {singularity_threshold!r}"
            )
        if not np.isfinite(damping) or damping < 0.0:
            raise FreeswingError(f"damping must be finite and >= 0, got {damping!r}")

        # Constant configuration, set once here and never mutated.
        self._plant = plant
        self._end_effector = end_effector
        self._partition = partition
        self._kp = _per_axis_gain("kp", kp, m)
        self._kd = _per_axis_gain("kd", kd, m)
        self._threshold = float(singularity_threshold)
        self._damping = float(damping)
        self._nq = plant.num_positions()

        nx = plant.num_positions() + plant.num_velocities()
        self._state_port = self.DeclareVectorInputPort("estimated_state", nx)
        self._desired_state_port = self.DeclareVectorInputPort("desired_state", 2 * m)
        self._desired_acceleration_port = self.DeclareVectorInputPort("desired_acceleration", m)

        # One cache entry holds the scratch plant context and the paper's terms
        # evaluated in it; it is cloned (deep-copied) with each Context.
        scratch_model = AbstractValue.Make(_Scratch(plant.CreateDefaultContext()))
        self._terms_cache = self.DeclareCacheEntry(
            description="plant_context_and_decoupling_terms",
            value_producer=ValueProducer(allocate=scratch_model.Clone, calc=self._calc_terms),
            prerequisites_of_calc={self._state_port.ticket()},
        )

        self._actuation_port = self.DeclareVectorOutputPort(
            "actuation",
            plant.num_actuators(),
            self._calc_actuation,
            prerequisites_of_calc={
                self._terms_cache.ticket(),
                self._desired_state_port.ticket(),
                self._desired_acceleration_port.ticket(),
            },
        )
        self._measure_port = self.DeclareVectorOutputPort(
            "singularity_measure",
            1,
            self._calc_measure,
            prerequisites_of_calc={self._terms_cache.ticket()},
        )

    @property
    def end_effector(self) -> EndEffector:
        """The controlled point and axes."""
        return self._end_effector

    @property
    def singularity_threshold(self) -> float:
        return self._threshold

    @property
    def damping(self) -> float:
        return self._damping

    def _calc_terms(self, context, abstract_value):
        scratch = abstract_value.get_mutable_value()
        self._plant.SetPositionsAndVelocities(scratch.plant_context, self._state_port.Eval(context))
        scratch.terms = calc_decoupling_terms(
            self._plant, scratch.plant_context, self._end_effector, self._partition
        )

    def _calc_actuation(self, context, output):
        terms = self._terms_cache.Eval(context).terms
        m = self._end_effector.m
        desired = self._desired_state_port.Eval(context)
        pddot_d = self._desired_acceleration_port.Eval(context)
        e = terms.p - desired[:m]
        e_dot = terms.pdot - desired[m:]
        v = pddot_d - self._kd * e_dot - self._kp * e
        if self._damping > 0.0:
            damping = damping_schedule(terms.D, self._damping)
        elif terms.measure <= self._threshold:
            raise DynamicSingularityError(
                context.get_time(),
                self._state_port.Eval(context)[: self._nq],
                terms.measure,
                self._threshold,
            )
        else:
            damping = 0.0
        output.SetFromVector(pseudoinverse_solve(terms.D, v - terms.b, damping))

    def _calc_measure(self, context, output):
        output.SetAtIndex(0, self._terms_cache.Eval(context).terms.measure)
