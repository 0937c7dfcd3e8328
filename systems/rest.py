"""After the path: bring the passive link to rest with a small, bounded motion of the tip.

While the tip is held, the Cartesian law leaves the passive link free: its
swing (the internal dynamics) goes on forever. The link is, about the held
tip, a pendulum whose pivot the controller can move, as a crane's trolley
moves its load. This module holds that pendulum's model and the system that
moves the pivot.

The passive link (a rigid body whose passive joint J is its only joint, the
controlled tip T a point of it) has, in the plane of the two controlled
axes, the absolute angle theta of T - J. With no moment at J and the
tip's acceleration a_T given, its angular momentum about J gives

    theta'' = kappa e x (a_T - g),   kappa = m l_c / (m l_c L - I_J)

(e = (cos theta, sin theta), u x w = u_1 w_2 - u_2 w_1, g gravity in the
plane, L = |T - J|, l_c the centre of mass's distance from J along e, I_J
the inertia about J); for a uniform thin rod kappa = 3 / L, and with the tip
held (a_T = 0) theta'' = 3 g cos(theta) / L: a pendulum hanging from the tip
(rest at theta = pi / 2 in the vertical plane; in the horizontal plane
g = 0 and the link turns at a constant rate).

``RestShaper`` sits between the path source and the controller; after the
path it adds an offset d to the desired tip (the one controller, the paper's
law, tracks it exactly). d follows a reference r through a critically damped
filter, d'' = w_f^2 (r - d) - 2 w_f d'; its impulse response is positive with
unit area, so d is an average of past r and |d| <= max |r|: keeping
|r| <= the excursion bound keeps the tip within it, whatever the link does.
The reference comes from the link's *momentum rate* h = theta' - kappa
e x v_T (theta' less the part the tip's own velocity causes):

- with gravity in the plane, r = c h e_perp (saturated at the bound), the
  crane's energy-based anti-sway law: the tip moves against the swing, and
  the swing's energy 1/2 theta'^2 - kappa g_y sin(theta) ... decreases
  (c = 2 zeta / (kappa Omega), Omega^2 = kappa |g|: a damping ratio zeta of
  the linearized swing);
- without gravity (the horizontal plane) no restoring moment exists, and a
  tip motion that ends where it began changes the rate only at second
  order: h' = kappa theta' (e . v_T). A small oscillation of the tip along a
  line at 45 degrees to the link rectifies that term (its mean is
  kappa^2 |v_T|^2 / 4 per unit time, of either sign by the choice of
  +-45 degrees), so r = A sin(nu t) u, u at -sign(h) 45 degrees from e, with
  an amplitude A that shrinks as sqrt(|h|) near rest, drains the rate.

Both references vanish as the link comes to rest, so the phase ends in a
hold: the link still, the tip back at the path's end.
"""

# No `from __future__ import annotations` here: pydrake's yaml_dump_typed
# reads HoldSettings' field types, which must be types, not strings.

import dataclasses
import math
from typing import Annotated

import numpy as np
from numpy.typing import ArrayLike
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable, Joint
from pydrake.systems.framework import Context, DiagramBuilder, LeafSystem, ValueProducer

from freeswing.systems.arguments import Array, Of, Range, check_arguments, check_vector
from freeswing.systems.dynamics import EndEffector, FreeswingError, check_number
from freeswing.systems.trajectories import MAX_T_FINAL_S, CartesianPathSource

HOLD_MODES = ("hold", "rest")

# The rest phase's defaults: the tip stays within 5 cm of the path's end; the link is
# at rest when its absolute rate stays below 1e-3 rad/s.
DEFAULT_MAX_TIP_EXCURSION_M = 0.05
DEFAULT_REST_TOLERANCE = 1e-3
DEFAULT_DAMPING_RATIO = 0.7
DEFAULT_SHAKE_FREQUENCY_HZ = 3.0
# The reference keeps this fraction of the bound free for the tracking error
# (1e-9 m on the paper's paths) and the integrator's error in d.
EXCURSION_MARGIN = 0.98
# Seconds over which the law fades in after the path (a smooth step).
ONSET_SECONDS = 0.5
# Near rest the shake's amplitude is b sqrt(|h| / h_s), which makes |h| decay
# at this rate per shake period (in radians of the shake's phase).
SHAKE_DECAY_PER_RADIAN = 0.12


def _number(key: str, value, *, positive=False, nonnegative=False) -> float:
    return check_number(key, value, positive=positive, nonnegative=nonnegative)


@dataclasses.dataclass(frozen=True)
class HoldSettings:
    """What the arm does after its path (during the scenario's ``hold_time``).

    Plain data (a scenario's ``hold:`` section; ``hold: rest`` is short for
    ``hold: {mode: rest}``).

    Attributes:
        mode: "hold" (the tip held at the path's end, the passive link left
            swinging: the paper's law alone) or "rest" (the passive link
            brought to rest by a bounded motion of the tip, then held).
        max_tip_excursion_m: rest: the tip stays within this distance of the
            path's end (m), > 0.
        rest_tolerance_rad_per_s: rest: the passive link is at rest when its
            absolute angular rate stays below this (rad/s), > 0.
        damping_ratio: rest, gravity in the plane: the anti-sway law's
            damping ratio of the linearized swing, > 0.
        shake_frequency_hz: rest, no gravity in the plane: the frequency of
            the tip's rectifying oscillation (Hz), > 0.
    """

    mode: str = "hold"
    max_tip_excursion_m: float = DEFAULT_MAX_TIP_EXCURSION_M
    rest_tolerance_rad_per_s: float = DEFAULT_REST_TOLERANCE
    damping_ratio: float = DEFAULT_DAMPING_RATIO
    shake_frequency_hz: float = DEFAULT_SHAKE_FREQUENCY_HZ

    def __post_init__(self):
        if self.mode not in HOLD_MODES:
            raise FreeswingError(f"hold.mode must be one of hold, rest, got {self.mode!r}")
        for name in (
            "max_tip_excursion_m",
            "rest_tolerance_rad_per_s",
            "damping_ratio",
            "shake_frequency_hz",
        ):
            object.__setattr__(
                self, name, _number(f"hold.{name}", getattr(self, name), positive=True)
            )

    @classmethod
    def from_text(cls, text: str) -> "HoldSettings":
        """``hold: rest`` in a scenario: the mode alone, every other field at its default."""
        if text not in HOLD_MODES:
            raise FreeswingError(f"hold must be one of hold, rest (or a mapping), got {text!r}")
        return cls(mode=text)


def _plane_normal(axes) -> np.ndarray:
    """The unit normal n = e_a x e_b of the plane of two controlled world axes (a, b)."""
    basis = np.eye(3)
    return np.cross(basis[axes[0]], basis[axes[1]])


@dataclasses.dataclass(frozen=True)
class PassiveLink:
    """The passive link of a planar task, as the rest phase sees it.

    Attributes:
        joint: the passive joint's name.
        axes: the two controlled world axes (the plane).
        normal: the plane's unit normal (3,).
        length_m: L = |T - J|, the tip's distance from the joint in the plane.
        kappa: m l_c / (m l_c L - I_J) (1/m): theta'' = kappa e x (a_T - g).
        gravity: gravity's components in the plane (2,), m/s^2.
    """

    joint: str
    axes: tuple
    normal: np.ndarray
    length_m: float
    kappa: float
    gravity: np.ndarray

    @property
    def swing_frequency(self) -> float:
        """Omega = sqrt(kappa |g|) (rad/s): the small swing about rest with the tip held."""
        return float(math.sqrt(abs(self.kappa) * float(np.linalg.norm(self.gravity))))


def passive_link(
    plant: MultibodyPlant, end_effector: Annotated[EndEffector, Of("plant")], joint_name: str
) -> PassiveLink:
    """The rigid-body constants of the passive link ``joint_name`` that carries the tip.

    Raises:
        FreeswingError: the task is not planar (two controlled axes), the
            joint is unknown or not revolute about the plane's normal, or the
            tip is not on the joint's child body (one sentence each).
    """
    if end_effector.m != 2:
        raise FreeswingError(
            f"the rest phase needs a planar task (2 controlled axes), this one controls "
            f"{end_effector.m} ({end_effector.axis_names})"
        )
    if not plant.HasJointNamed(joint_name):
        raise FreeswingError(f"the rest phase's passive joint {joint_name!r} is not in the model")
    joint = plant.GetJointByName(joint_name)
    body = joint.child_body()
    if end_effector.frame.body().index() != body.index():
        raise FreeswingError(
            f"the rest phase damps the link that carries the tip; the passive joint "
            f"{joint_name} moves {body.name()}, the tip is on {end_effector.frame.body().name()}"
        )
    normal = _plane_normal(end_effector.axes)
    context = plant.CreateDefaultContext()
    world = plant.world_frame()
    if joint.num_velocities() != 1:
        raise FreeswingError(f"the rest phase's passive joint {joint_name} must be revolute")
    plant.SetVelocities(context, np.zeros(plant.num_velocities()))
    w = np.zeros(plant.num_velocities())
    w[joint.velocity_start()] = 1.0
    plant.SetVelocities(context, w)
    omega = plant.EvalBodySpatialVelocityInWorld(context, body).rotational()
    if abs(abs(float(omega @ normal)) - 1.0) > 1e-9 or np.linalg.norm(omega) > 1.0 + 1e-9:
        raise FreeswingError(
            f"the rest phase's passive joint {joint_name} must turn about the normal of the "
            f"controlled plane ({end_effector.axis_names})"
        )
    p_WJ = plant.CalcPointsPositions(context, joint.frame_on_child(), np.zeros(3), world)[:, 0]
    p_WT = plant.CalcPointsPositions(context, end_effector.frame, end_effector.p_FE, world)[:, 0]
    axes = list(end_effector.axes)
    along = (p_WT - p_WJ)[axes]
    length = float(np.linalg.norm(along))
    if length <= 0.0:
        raise FreeswingError(f"the tip lies on the passive joint {joint_name}'s axis")
    e = along / length
    X_WB = plant.EvalBodyPoseInWorld(context, body)
    M_BBo_B = body.CalcSpatialInertiaInBodyFrame(context)
    p_BoJ_B = X_WB.inverse().multiply(p_WJ)
    M_BJ_W = M_BBo_B.Shift(p_BoJ_B).ReExpress(X_WB.rotation())
    mass = float(M_BJ_W.get_mass())
    l_c = float(np.asarray(M_BJ_W.get_com())[axes] @ e)
    inertia = float(normal @ M_BJ_W.CalcRotationalInertia().CopyToFullMatrix3() @ normal)
    denominator = mass * l_c * length - inertia
    if abs(denominator) <= 1e-9 * max(inertia, 1e-300):
        raise FreeswingError(
            f"the tip is at the passive link's centre of percussion: its motion cannot move "
            f"the link {body.name()}"
        )
    gravity = np.asarray(plant.gravity_field().gravity_vector())[axes]
    return PassiveLink(
        joint=joint_name,
        axes=tuple(axes),
        normal=normal,
        length_m=length,
        kappa=mass * l_c / denominator,
        gravity=np.where(np.abs(gravity) < 1e-12, 0.0, gravity),
    )


def link_angle_and_rate(
    plant: MultibodyPlant,
    context: Annotated[Context, Of("plant")],
    link: PassiveLink,
    end_effector: Annotated[EndEffector, Of("plant")],
):
    """(theta, theta', v_T) at the plant ``context``: the link's absolute angle and rate in
    the plane (rad, rad/s) and the tip's velocity in it (m/s, 2)."""
    if not plant.HasJointNamed(link.joint):
        raise FreeswingError(
            f"link_angle_and_rate(): link is of a joint {link.joint!r} the plant does not have"
        )
    joint = plant.GetJointByName(link.joint)
    world = plant.world_frame()
    axes = list(link.axes)
    p_WJ = plant.CalcPointsPositions(context, joint.frame_on_child(), np.zeros(3), world)[:, 0]
    p_WT = plant.CalcPointsPositions(context, end_effector.frame, end_effector.p_FE, world)[:, 0]
    along = (p_WT - p_WJ)[axes]
    omega = plant.EvalBodySpatialVelocityInWorld(context, joint.child_body()).rotational()
    J = plant.CalcJacobianTranslationalVelocity(
        context, JacobianWrtVariable.kV, end_effector.frame, end_effector.p_FE, world, world
    )
    v_T = (J @ plant.GetVelocities(context))[axes]
    return math.atan2(along[1], along[0]), float(omega @ link.normal), v_T


def link_motion(
    plant: MultibodyPlant,
    link: PassiveLink,
    end_effector: Annotated[EndEffector, Of("plant")],
    q: Array("N", "nq"),
    v: Array("N", "nv"),
):
    """The link's absolute angle (unwrapped) and rate at each logged state, (N,) each."""
    if q.shape[1] != plant.num_positions() or v.shape[1] != plant.num_velocities():
        raise FreeswingError(
            f"link_motion(): q and v must be rows of the plant's {plant.num_positions()} "
            f"positions and {plant.num_velocities()} velocities, got shapes {q.shape} and "
            f"{v.shape}"
        )
    context = plant.CreateDefaultContext()
    angle, rate = np.empty(len(q)), np.empty(len(q))
    for k, (q_k, v_k) in enumerate(zip(q, v)):
        plant.SetPositionsAndVelocities(context, np.concatenate([q_k, v_k]))
        angle[k], rate[k], _ = link_angle_and_rate(plant, context, link, end_effector)
    return np.unwrap(angle), rate


def _hermite_root(t0, t1, y0, y1, s0, s1) -> float:
    """The root in [t0, t1] of the cubic through (t0, y0, slope s0) and (t1, y1, s1).

    y0 and y1 have opposite signs (or one is 0); bisection on the cubic.
    """
    h = t1 - t0

    def cubic(t):
        u = (t - t0) / h
        return (
            (2 * u**3 - 3 * u**2 + 1) * y0
            + (u**3 - 2 * u**2 + u) * h * s0
            + (-2 * u**3 + 3 * u**2) * y1
            + (u**3 - u**2) * h * s1
        )

    lo, hi, f_lo = t0, t1, y0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        f_mid = cubic(mid)
        if (f_mid <= 0.0) == (f_lo <= 0.0):
            lo, f_lo = mid, f_mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def _upward_crossings(times, values, rates) -> np.ndarray:
    """Times where ``values`` crosses 0 upwards, each refined on the Hermite cubic."""
    k = np.flatnonzero((values[:-1] < 0.0) & (values[1:] >= 0.0))
    return np.array(
        [
            _hermite_root(times[i], times[i + 1], values[i], values[i + 1], rates[i], rates[i + 1])
            for i in k
        ]
    )


def swing_period(times: ArrayLike, angle: ArrayLike, rate: ArrayLike) -> float | None:
    """The period (s) of the passive link's motion, from its absolute angle and rate.

    A link that turns over (its unwrapped angle spans more than a turn) has
    the period of one turn: the mean time between the angle's passages
    through its start value plus whole turns. A link that swings to and fro
    has the mean time between its upward passages through the middle of its
    range. Crossing times are refined on the cubic through the neighbouring
    samples' angles and rates. None with fewer than two crossings.
    """
    times, angle, rate = (
        check_vector(n, x) for n, x in (("times", times), ("angle", angle), ("rate", rate))
    )
    if np.any(np.diff(times) < 0.0):
        raise FreeswingError("swing_period(): times must not decrease")
    if not times.size == angle.size == rate.size:
        raise FreeswingError(
            f"times, angle and rate must be as long, got {times.size}, {angle.size} and {rate.size}"
        )
    times, angle, rate = (np.asarray(a, dtype=float) for a in (times, angle, rate))
    if len(times) < 3:
        return None
    turns = (angle - angle[0]) / (2 * np.pi)
    if np.ptp(turns) > 1.0:  # turning over: one passage per whole turn
        sign = 1.0 if turns[-1] > turns[0] else -1.0
        crossings = []
        for n in range(1, int(np.floor(np.abs(turns).max())) + 1):
            values = sign * (angle - angle[0]) - 2 * np.pi * n
            crossings.extend(_upward_crossings(times, values, sign * rate)[:1])
        crossings = np.array(crossings)
    else:
        middle = 0.5 * (angle.max() + angle.min())
        crossings = _upward_crossings(times, angle - middle, rate)
    if crossings.size < 2:
        return None
    return float((crossings[-1] - crossings[0]) / (crossings.size - 1))


def _smooth_step(x: float) -> float:
    x = min(max(x, 0.0), 1.0)
    return x * x * (3.0 - 2.0 * x)


class _Scratch:
    """Per-Context work space and result: the scratch plant context and the reference r."""

    __slots__ = ("plant_context", "reference")

    def __init__(self, plant_context):
        self.plant_context = plant_context
        self.reference = np.zeros(2)


class RestShaper(LeafSystem):
    """Shifts the desired tip after the path so that the passive link comes to rest.

    Until ``t_start`` (the path's end) it passes the path through. From then
    on it adds the offset d (its continuous state [d; d']) to the desired tip:
    d'' = w_f^2 (r - d) - 2 w_f d', with the reference r of the module
    docstring (the crane's anti-sway law with gravity in the plane, the
    rectifying shake without), |r| <= EXCURSION_MARGIN times the bound, faded
    in over ONSET_SECONDS. The controller downstream is the paper's law,
    unchanged: it tracks the shifted tip.

    .. pydrake_system::

        name: RestShaper
        input_ports:
        - path_state
        - path_acceleration
        - estimated_state
        output_ports:
        - desired_state
        - desired_acceleration

    Ports:
        path_state: the path's [p_d; pdot_d] (4).
        path_acceleration: the path's pddot_d (2).
        estimated_state: the plant state [q; v].
        desired_state: [p_d + d; pdot_d + d'] (4), for the controller.
        desired_acceleration: pddot_d + d'' (2).

    Args:
        plant: the finalized plant (float) the state comes from.
        end_effector: the controlled point (2 axes).
        passive_joint: the name of the passive joint whose link carries the tip.
        t_start: when the path ends and the phase begins (s).
        settings: a HoldSettings (its excursion bound, damping ratio, shake
            frequency).
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        end_effector: Annotated[EndEffector, Of("plant")],
        passive_joint: str,
        t_start: Annotated[float, Range(0.0, MAX_T_FINAL_S)],
        settings: HoldSettings | None = None,
    ):
        super().__init__()
        settings = HoldSettings(mode="rest") if settings is None else settings
        if not isinstance(settings, HoldSettings):
            raise FreeswingError(f"settings must be a HoldSettings, got {settings!r}")
        self._plant = plant
        self._end_effector = end_effector
        self._link = passive_link(plant, end_effector, passive_joint)
        self._t_start = _number("t_start", t_start, nonnegative=True)
        self._reach = EXCURSION_MARGIN * settings.max_tip_excursion_m
        self._gravity = bool(np.any(self._link.gravity != 0.0))
        link = self._link
        if self._gravity:
            # The linearized swing about rest: damping ratio zeta with r = c h e_perp.
            self._gain = 2.0 * settings.damping_ratio / (abs(link.kappa) * link.swing_frequency)
            self._bandwidth = max(40.0, 8.0 * link.swing_frequency)
        else:
            self._nu = 2.0 * np.pi * settings.shake_frequency_hz
            # The mean rate of change of h at full amplitude b, kappa^2 nu^2 b^2 / 4; below
            # h_s the amplitude follows sqrt(|h| / h_s): |h| decays at a fixed rate.
            drain = 0.25 * link.kappa**2 * self._nu**2 * self._reach**2
            self._h_scale = drain / (SHAKE_DECAY_PER_RADIAN * self._nu)
            self._bandwidth = 3.0 * self._nu

        nx = plant.num_positions() + plant.num_velocities()
        self._path_state_port = self.DeclareVectorInputPort("path_state", 4)
        self._path_acceleration_port = self.DeclareVectorInputPort("path_acceleration", 2)
        self._state_port = self.DeclareVectorInputPort("estimated_state", nx)
        self._offset_state = self.DeclareContinuousState(4)  # [d; d']
        # The scratch plant context and the reference computed with it, cloned (deep-copied)
        # with each Context.
        scratch = AbstractValue.Make(_Scratch(plant.CreateDefaultContext()))
        self._reference_cache = self.DeclareCacheEntry(
            description="plant_context_and_rest_reference",
            value_producer=ValueProducer(allocate=scratch.Clone, calc=self._calc_reference),
            prerequisites_of_calc={self._state_port.ticket(), self.time_ticket()},
        )
        self.DeclareVectorOutputPort(
            "desired_state",
            4,
            self._calc_desired_state,
            prerequisites_of_calc={self._path_state_port.ticket(), self.xc_ticket()},
        )
        self.DeclareVectorOutputPort(
            "desired_acceleration",
            2,
            self._calc_desired_acceleration,
            prerequisites_of_calc={
                self._path_acceleration_port.ticket(),
                self.xc_ticket(),
                self._reference_cache.ticket(),
            },
        )

    @property
    def passive_link(self) -> PassiveLink:
        return self._link

    @property
    def t_start(self) -> float:
        return self._t_start

    def _momentum_rate(self, theta: float, rate: float, v_T) -> float:
        """h = theta' - kappa e x v_T: the link's rate less the part the tip's motion causes."""
        e = (math.cos(theta), math.sin(theta))
        return rate - self._link.kappa * (e[0] * v_T[1] - e[1] * v_T[0])

    def _calc_reference(self, context, abstract_value):
        scratch = abstract_value.get_mutable_value()
        t = context.get_time() - self._t_start
        if t <= 0.0:
            scratch.reference = np.zeros(2)
            return
        plant_context = scratch.plant_context
        self._plant.SetPositionsAndVelocities(plant_context, self._state_port.Eval(context))
        theta, rate, v_T = link_angle_and_rate(
            self._plant, plant_context, self._link, self._end_effector
        )
        h = self._momentum_rate(theta, rate, v_T)
        e = np.array([math.cos(theta), math.sin(theta)])
        e_perp = np.array([-e[1], e[0]])
        if self._gravity:
            r = self._gain * h * e_perp
        else:
            amplitude = self._reach * min(1.0, math.sqrt(abs(h) / self._h_scale))
            angle = -math.copysign(math.pi / 4, h)
            direction = math.cos(angle) * e + math.sin(angle) * e_perp
            r = amplitude * math.sin(self._nu * t) * direction
        size = float(np.linalg.norm(r))
        if size > self._reach:
            r = r * (self._reach / size)
        scratch.reference = _smooth_step(t / ONSET_SECONDS) * r

    def _offset_acceleration(self, context) -> np.ndarray:
        x = context.get_continuous_state_vector().CopyToVector()
        if context.get_time() <= self._t_start:
            return np.zeros(2)
        r = self._reference_cache.Eval(context).reference
        w = self._bandwidth
        return w * w * (r - x[:2]) - 2.0 * w * x[2:]

    def DoCalcTimeDerivatives(self, context, derivatives):
        x = context.get_continuous_state_vector().CopyToVector()
        derivatives.get_mutable_vector().SetFromVector(
            np.concatenate([x[2:], self._offset_acceleration(context)])
        )

    def _calc_desired_state(self, context, output):
        x = context.get_continuous_state_vector().CopyToVector()
        output.SetFromVector(self._path_state_port.Eval(context) + x)

    def _calc_desired_acceleration(self, context, output):
        output.SetFromVector(
            self._path_acceleration_port.Eval(context) + self._offset_acceleration(context)
        )


class RestPathSource(CartesianPathSource):
    """A path source followed by a ``RestShaper``: the path, then the rest phase.

    To the rest of a diagram it is the path source (``sample`` and
    ``start_point`` give the path itself, without the rest phase's offset),
    with one more input: the plant state.

    .. pydrake_system::

        name: RestPathSource
        input_ports:
        - estimated_state
        output_ports:
        - desired_state
        - desired_acceleration

    Args:
        path: the CartesianPathSource of the path (2 coordinates).
        plant, end_effector, passive_joint, settings: as for RestShaper; the
            phase starts at the path's ``t_final``.
    """

    def __init__(
        self,
        path: CartesianPathSource,
        plant: MultibodyPlant,
        end_effector: Annotated[EndEffector, Of("plant")],
        passive_joint: str | Joint,
        settings: HoldSettings,
    ):
        if not isinstance(path, CartesianPathSource) or path.m != 2:
            raise FreeswingError("the rest phase needs a planar path (2 coordinates)")
        super().__init__(path.m, path.t_final)
        self._path = path
        builder = DiagramBuilder()
        builder.AddNamedSystem("path", path)
        shaper = builder.AddNamedSystem(
            "rest_shaper", RestShaper(plant, end_effector, passive_joint, path.t_final, settings)
        )
        builder.Connect(path.GetOutputPort("desired_state"), shaper.GetInputPort("path_state"))
        builder.Connect(
            path.GetOutputPort("desired_acceleration"), shaper.GetInputPort("path_acceleration")
        )
        builder.ExportInput(shaper.GetInputPort("estimated_state"), "estimated_state")
        self._shaper = shaper
        self._export_and_build(
            builder,
            shaper.GetOutputPort("desired_state"),
            shaper.GetOutputPort("desired_acceleration"),
        )

    @property
    def path(self) -> CartesianPathSource:
        return self._path

    @property
    def shaper(self) -> RestShaper:
        return self._shaper

    def sample(self, times: ArrayLike):
        """The path's p, pdot, pddot (without the rest phase's offset)."""
        return self._path.sample(times)


__all__ = [
    "HOLD_MODES",
    "HoldSettings",
    "PassiveLink",
    "RestPathSource",
    "RestShaper",
    "link_angle_and_rate",
    "link_motion",
    "passive_link",
    "swing_period",
]


check_arguments(globals())
