"""The paper's quantities (Shin & Lee, Section 2) computed from a MultibodyPlant.

This module is the one implementation of the paper's math. Everything that
needs the decoupling matrix D, the drift b or the singularity measure
det(D D^T) -- the controller, the singularity monitor, the singularity maps --
calls the functions here.

Notation (paper -> code):

- q = (q_a, q_p), generalized velocities v (for revolute joints v = qdot).
- M(q) mass matrix; F(q, v) = C(q, v) v + G(q), here generalized to every
  generalized force that is not actuation: Coriolis/centrifugal terms, gravity,
  joint damping and other force elements. Drake returns gravity as a force
  on the right-hand side (-G), so F = C v - tau_g - tau_elements.
- B: the plant's actuation matrix (nv x nu). A joint without an actuator is
  passive; its rows of B are zero. tau_a is ordered like the plant's
  ``actuation`` input port.
- F covers what the plant's force elements and joint damping apply; it does
  not see the plant's applied-force input ports or joint-limit penalty forces
  (a plant that uses those is not exactly linearized).
- J = [J_a J_p]: Jacobian of the controlled coordinates (a subset of the
  world position of an end-effector point) with respect to v.
- M~_aa = M_aa - M_ap M_pp^-1 M_pa (eq. 8), J~_a = J_a - J_p M_pp^-1 M_pa
  (eq. 9), D = J M^-1 B = J~_a M~_aa^-1 (eq. 10),
  b = Jdot v - J M^-1 F (eq. 11).

The array functions (``decoupling_matrix``, ``singularity_measure``, ...)
accept stacks of matrices (leading batch dimensions), so the singularity maps
evaluate many configurations with the same code the controller runs.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, JacobianWrtVariable, MultibodyForces

# The paper's default singularity criterion |det(D D^T)| <= eps (Section 5.1).
DEFAULT_SINGULARITY_THRESHOLD = 1e-7

_AXIS_NAMES = "xyz"


class FreeswingError(ValueError):
    """Bad input or an impossible request, stated in one sentence."""


class DynamicSingularityError(RuntimeError):
    """The decoupling matrix D lost rank during a simulation (Assumption 2)."""

    def __init__(self, time: float, q: np.ndarray, measure: float, threshold: float):
        self.time = float(time)
        self.q = np.array(q, dtype=float)
        self.measure = float(measure)
        self.threshold = float(threshold)
        q_text = ", ".join(f"{x:.4f}" for x in self.q)
        super().__init__(
            f"dynamic singularity at t = {self.time:.4f} s: det(D D^T) = "
            f"{self.measure:.3e} <= {self.threshold:.1e} at q = [{q_text}] rad"
        )


@dataclass(frozen=True)
class ActuationPartition:
    """Which generalized velocities are active (actuated) and which passive.

    Attributes:
        B: the plant's actuation matrix, nv x nu (eq. 3).
        active: indices into v of the actuated coordinates (rows of B that
            are not zero), in increasing order.
        passive: indices into v of the passive coordinates.
    """

    B: np.ndarray
    active: np.ndarray
    passive: np.ndarray

    @property
    def r(self) -> int:
        """Number of actuators (the paper's r)."""
        return self.B.shape[1]

    @property
    def n(self) -> int:
        """Number of generalized velocities (the paper's n)."""
        return self.B.shape[0]


def actuation_partition(plant: MultibodyPlant) -> ActuationPartition:
    """Reads the active/passive split from a finalized plant's actuators."""
    if not plant.is_finalized():
        raise FreeswingError(
            "the MultibodyPlant must be finalized (call plant.Finalize()) before "
            "the controller or the analysis can read its actuators"
        )
    B = np.asarray(plant.MakeActuationMatrix(), dtype=float)
    actuated = np.any(B != 0.0, axis=1)
    active = np.flatnonzero(actuated)
    passive = np.flatnonzero(~actuated)
    if active.size != B.shape[1]:
        raise FreeswingError(
            "each actuator must drive its own generalized velocity; this plant has "
            f"{B.shape[1]} actuators on {active.size} coordinates"
        )
    return ActuationPartition(B=B, active=active, passive=passive)


@dataclass(frozen=True)
class EndEffector:
    """The controlled point and which of its world coordinates are controlled.

    Attributes:
        frame: the frame F the point is fixed in.
        p_FE: position of the end-effector point E in F (3-vector).
        axes: indices (0 = x, 1 = y, 2 = z) of the world coordinates of E
            that are controlled; m = len(axes).
    """

    frame: Frame
    p_FE: np.ndarray
    axes: tuple[int, ...] = (0, 1)

    def __post_init__(self):
        p = np.asarray(self.p_FE, dtype=float).reshape(-1)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise FreeswingError(
                f"the end-effector point must be 3 finite numbers, got {self.p_FE!r}"
            )
        axes = tuple(int(a) for a in self.axes)
        if not axes or len(set(axes)) != len(axes) or any(a not in (0, 1, 2) for a in axes):
            raise FreeswingError(
                "axes must be distinct world coordinates among 0 (x), 1 (y), 2 (z), "
                f"got {self.axes!r}"
            )
        object.__setattr__(self, "p_FE", p)
        object.__setattr__(self, "axes", axes)

    @property
    def m(self) -> int:
        """Number of controlled coordinates (the paper's m)."""
        return len(self.axes)

    @property
    def axis_names(self) -> str:
        return "".join(_AXIS_NAMES[a] for a in self.axes)


def check_assumption_1(partition: ActuationPartition, end_effector: EndEffector):
    """Raises FreeswingError unless r >= m (the paper's Assumption 1)."""
    if partition.r < end_effector.m:
        raise FreeswingError(
            f"the plant has r = {partition.r} actuated joints but {end_effector.m} "
            f"controlled coordinates ({end_effector.axis_names}); Cartesian control "
            "needs r >= m (Assumption 1)"
        )


# ---------------------------------------------------------------------------
# Array math (batched over leading dimensions).
# ---------------------------------------------------------------------------


def decoupling_matrix_and_drift(M, J, B, F=None, Jdot_v=None):
    """D = J M^-1 B (eq. 10) and, given F and Jdot_v, b = Jdot v - J M^-1 F (eq. 11).

    Batched: M (..., n, n), J (..., m, n), B (n, r), F (..., n), Jdot_v (..., m).
    Returns (D, b), b None when F is not given. One factorization of M
    serves both.
    """
    if F is None:
        return J @ np.linalg.solve(M, B), None
    if M.ndim == 2:
        rhs = np.column_stack((B, F))
    else:
        B_stack = np.broadcast_to(B, M.shape[:-1] + B.shape[-1:])
        rhs = np.concatenate([B_stack, F[..., None]], axis=-1)
    X = J @ np.linalg.solve(M, rhs)
    return X[..., :-1], Jdot_v - X[..., -1]


def decoupling_matrix(M: np.ndarray, J: np.ndarray, B: np.ndarray) -> np.ndarray:
    """D = J M^-1 B (eq. 10); M (..., n, n), J (..., m, n), B (n, r)."""
    return decoupling_matrix_and_drift(M, J, B)[0]


def singularity_measure(D: np.ndarray) -> np.ndarray:
    """det(D D^T), the paper's measure (Remark 2, Section 4); >= 0."""
    return np.linalg.det(D @ np.swapaxes(D, -1, -2))


def signed_singularity_measure(D: np.ndarray) -> np.ndarray:
    """A measure whose sign changes across the singular set where it can.

    With r = m, det(D D^T) = det(D)^2 touches zero without changing sign, so a
    sampled map cannot see it cross; det(D) does change sign across the
    (generic) singular set. With r > m rank loss is not a sign change; the
    measure det(D D^T) itself is returned.
    """
    if D.shape[-1] == D.shape[-2]:
        return np.linalg.det(D)
    return singularity_measure(D)


def effective_inertia(M: np.ndarray, partition: ActuationPartition) -> np.ndarray:
    """M~_aa = M_aa - M_ap M_pp^-1 M_pa (eq. 8), in the active-coordinate order.

    The order is that of v (``partition.active``), while D's columns follow the
    actuation port: D = J~_a M~_aa^-1 B_a with B_a = B[active, :] (the paper
    numbers actuators like joints, so there B_a = I).
    """
    a, p = partition.active, partition.passive
    M_aa = M[..., a[:, None], a]
    if p.size == 0:
        return M_aa
    M_ap = M[..., a[:, None], p]
    M_pa = M[..., p[:, None], a]
    M_pp = M[..., p[:, None], p]
    return M_aa - M_ap @ np.linalg.solve(M_pp, M_pa)


def effective_jacobian(M: np.ndarray, J: np.ndarray, partition: ActuationPartition) -> np.ndarray:
    """J~_a = J_a - J_p M_pp^-1 M_pa (eq. 9), in the active-coordinate order."""
    a, p = partition.active, partition.passive
    J_a = J[..., :, a]
    if p.size == 0:
        return J_a
    J_p = J[..., :, p]
    M_pa = M[..., p[:, None], a]
    M_pp = M[..., p[:, None], p]
    return J_a - J_p @ np.linalg.solve(M_pp, M_pa)


def pseudoinverse_solve(D: np.ndarray, rhs: np.ndarray, damping: float = 0.0) -> np.ndarray:
    """D# rhs with D# = D^T (D D^T + damping^2 I)^-1 (Property 1, r >= m).

    With damping = 0 this is the paper's pseudoinverse (eq. 12); a positive
    damping gives the damped least-squares inverse, which stays bounded at
    dynamic singularities at the price of exact decoupling.
    """
    if damping == 0.0 and D.shape[0] == D.shape[1]:
        return np.linalg.solve(D, rhs)  # r = m: D# = D^-1 (Property 1, case 3)
    DDt = D @ D.T
    if damping > 0.0:
        DDt = DDt + damping**2 * np.eye(DDt.shape[0])
    return D.T @ np.linalg.solve(DDt, rhs)


def damping_schedule(D: np.ndarray, damping: float) -> float:
    """The damping lambda of the damped least-squares inverse at D.

    Zero while the smallest singular value sigma of D is at least
    ``damping``, then rising continuously as sigma falls:
    lambda^2 = damping^2 (1 - (sigma / damping)^2) (Maciejewski and Klein's
    schedule, with the window equal to the largest damping). Continuous (and
    Lipschitz, though not smooth at sigma = damping) in the state, so an
    error-controlled integrator can cross the band where damping switches on;
    away from the singular set the paper's exact inverse is used.
    """
    if damping <= 0.0:
        return 0.0
    sigma = float(np.linalg.svd(D, compute_uv=False)[-1])
    if sigma >= damping:
        return 0.0
    return damping * float(np.sqrt(1.0 - (sigma / damping) ** 2))


# ---------------------------------------------------------------------------
# Plant evaluation.
# ---------------------------------------------------------------------------


def calc_task_jacobian(plant: MultibodyPlant, context, end_effector: EndEffector):
    """J (m x nv) of the controlled coordinates with respect to v."""
    Jv = plant.CalcJacobianTranslationalVelocity(
        context,
        JacobianWrtVariable.kV,
        end_effector.frame,
        end_effector.p_FE,
        plant.world_frame(),
        plant.world_frame(),
    )
    return Jv[list(end_effector.axes), :]


def calc_task_position(plant: MultibodyPlant, context, end_effector: EndEffector):
    """The controlled coordinates p_e (m,) of the end-effector point in world."""
    p_WE = plant.CalcPointsPositions(
        context, end_effector.frame, end_effector.p_FE, plant.world_frame()
    )
    return p_WE[list(end_effector.axes), 0]


def calc_nonactuation_forces(plant: MultibodyPlant, context) -> np.ndarray:
    """F = C(q, v) v + G(q) + (damping and other force elements), eq. (4).

    Computed as the inverse dynamics at zero acceleration with the plant's
    force elements (gravity, joint damping, ...) as the applied forces, so
    that M vdot + F = B u holds for the plant as Drake simulates it.
    """
    forces = MultibodyForces(plant)
    plant.CalcForceElementsContribution(context, forces)
    return plant.CalcInverseDynamics(context, np.zeros(plant.num_velocities()), forces)


@dataclass(frozen=True)
class DecouplingTerms:
    """The paper's quantities at one state; see the module docstring.

    Attributes:
        p: controlled coordinates of the end-effector (m,).
        pdot: their velocity J v (m,).
        M: mass matrix (n x n).
        F: non-actuation generalized forces C v + G (+ damping) (n,).
        J: task Jacobian (m x n).
        Jdot_v: Jdot v (m,).
        D: decoupling matrix J M^-1 B (m x r), eq. (10).
        b: drift Jdot v - J M^-1 F (m,), eq. (11).
        partition: the active/passive split and B.
    """

    p: np.ndarray
    pdot: np.ndarray
    M: np.ndarray
    F: np.ndarray
    J: np.ndarray
    Jdot_v: np.ndarray
    D: np.ndarray
    b: np.ndarray
    partition: ActuationPartition

    @cached_property
    def measure(self) -> float:
        """det(D D^T), the singularity measure."""
        return float(singularity_measure(self.D))

    @cached_property
    def signed_measure(self) -> float:
        """det(D) when r = m, else det(D D^T); see signed_singularity_measure."""
        return float(signed_singularity_measure(self.D))

    @cached_property
    def effective_inertia(self) -> np.ndarray:
        """M~_aa, eq. (8)."""
        return effective_inertia(self.M, self.partition)

    @cached_property
    def effective_jacobian(self) -> np.ndarray:
        """J~_a, eq. (9)."""
        return effective_jacobian(self.M, self.J, self.partition)


def calc_decoupling_terms(
    plant: MultibodyPlant,
    context,
    end_effector: EndEffector,
    partition: ActuationPartition | None = None,
) -> DecouplingTerms:
    """Evaluates eqs. (4)-(11) at the state held in the plant ``context``.

    Args:
        plant: a finalized MultibodyPlant.
        context: a context of ``plant`` (positions and velocities are read).
        end_effector: the controlled point and coordinates.
        partition: the plant's actuation partition; computed when omitted
            (pass it in hot loops).
    """
    if partition is None:
        partition = actuation_partition(plant)
    axes = list(end_effector.axes)
    world = plant.world_frame()
    M = plant.CalcMassMatrix(context)
    F = calc_nonactuation_forces(plant, context)
    J = calc_task_jacobian(plant, context, end_effector)
    Jdot_v = plant.CalcBiasTranslationalAcceleration(
        context,
        JacobianWrtVariable.kV,
        end_effector.frame,
        end_effector.p_FE,
        world,
        world,
    )[axes, 0]
    p = calc_task_position(plant, context, end_effector)
    v = plant.GetVelocities(context)
    D, b = decoupling_matrix_and_drift(M, J, partition.B, F, Jdot_v)
    return DecouplingTerms(
        p=p, pdot=J @ v, M=M, F=F, J=J, Jdot_v=Jdot_v, D=D, b=b, partition=partition
    )
