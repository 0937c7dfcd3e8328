"""The paper's desired paths (Section 5.1) as Drake trajectory sources.

Both paths are timed by a rest-to-rest quintic: a path parameter goes from its
start to its end value in t_final seconds with zero velocity and acceleration
at both ends, and holds its end value afterwards. The straight line is
parameterized by the point's coordinates (the paper's y_d(t), with
x_d = alpha y_d + beta), the circle by its angle theta_d(t).
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem, ValueProducer

from freeswing.systems.dynamics import FreeswingError


def quintic_coefficients(start, end, t_final: float) -> np.ndarray:
    """Coefficients c0..c5 of the rest-to-rest quintic from start to end.

    For each component, c(t) = c0 + c1 t + ... + c5 t^5 with c(0) = start,
    c(t_final) = end and zero first and second derivatives at both ends:
    c3 = 10 d / tf^3, c4 = -15 d / tf^4, c5 = 6 d / tf^5, d = end - start.
    Returns shape (..., 6) for array-valued start and end.
    """
    start = np.asarray(start, dtype=float)
    delta = np.asarray(end, dtype=float) - start
    tf = float(t_final)
    zeros = np.zeros_like(delta)
    return np.stack(
        [
            start,
            zeros,
            zeros,
            10 * delta / tf**3,
            -15 * delta / tf**4,
            6 * delta / tf**5,
        ],
        axis=-1,
    )


def quintic_blend(times, t_final: float):
    """s(t), sdot(t), sddot(t) of the 0 -> 1 rest-to-rest quintic, held after t_final.

    ``times`` may be a float or an array; the results have its shape.
    """
    if isinstance(times, float):  # the ports' scalar path: no array overhead
        t = min(max(times, 0.0), t_final)
    else:
        t = np.clip(times, 0.0, t_final)
    tau = t / t_final
    s = tau**3 * (10 - 15 * tau + 6 * tau**2)
    sdot = 30 * tau**2 * (1 - tau) ** 2 / t_final
    sddot = 60 * tau * (1 - tau) * (1 - 2 * tau) / t_final**2
    return s, sdot, sddot


def _check_t_final(t_final) -> float:
    t_final = float(t_final)
    if not np.isfinite(t_final) or t_final <= 0.0:
        raise FreeswingError(f"t_final must be a positive number of seconds, got {t_final!r}")
    return t_final


def _check_point(name: str, value, m: int | None = None) -> np.ndarray:
    point = np.asarray(value, dtype=float).reshape(-1)
    if not np.all(np.isfinite(point)) or (m is not None and point.size != m):
        size = f"{m} " if m is not None else ""
        raise FreeswingError(f"{name} must be {size}finite coordinates, got {value!r}")
    return point


class CartesianPathSource(LeafSystem):
    """Base of the path sources: outputs a desired end-effector motion in time.

    .. pydrake_system::

        name: CartesianPathSource
        output_ports:
        - desired_state
        - desired_acceleration

    Ports:
        desired_state: [p_d; pdot_d] (2m).
        desired_acceleration: pddot_d (m).

    Subclasses implement ``_evaluate(t)``, which returns p, pdot, pddot as
    lists of m coordinates, each a float for a float ``t`` or an array for an
    array of times; the ports evaluate it at the context's time and
    ``sample`` (what path certification reads) on many times at once.
    """

    def __init__(self, m: int, t_final: float):
        super().__init__()
        self._m = int(m)
        self._t_final = _check_t_final(t_final)
        # Both ports read one evaluation of the path per time.
        self._sample_cache = self.DeclareCacheEntry(
            description="path_sample",
            value_producer=ValueProducer(
                allocate=AbstractValue.Make(None).Clone, calc=self._calc_sample
            ),
            prerequisites_of_calc={self.time_ticket()},
        )
        self.DeclareVectorOutputPort(
            "desired_state",
            2 * self._m,
            self._calc_desired_state,
            prerequisites_of_calc={self._sample_cache.ticket()},
        )
        self.DeclareVectorOutputPort(
            "desired_acceleration",
            self._m,
            self._calc_desired_acceleration,
            prerequisites_of_calc={self._sample_cache.ticket()},
        )

    @property
    def m(self) -> int:
        """Number of coordinates of the path."""
        return self._m

    @property
    def t_final(self) -> float:
        """Time at which the path reaches its end point (held afterwards)."""
        return self._t_final

    def _evaluate(self, t):
        raise NotImplementedError

    def sample(self, times):
        """Returns p, pdot, pddot, each of shape (len(times), m)."""
        t = np.asarray(times, dtype=float).reshape(-1)
        return tuple(np.column_stack(part) for part in self._evaluate(t))

    def start_point(self) -> np.ndarray:
        return self.sample([0.0])[0][0]

    def _calc_sample(self, context, abstract_value):
        p, pdot, pddot = self._evaluate(context.get_time())
        abstract_value.set_value(np.array(p + pdot + pddot, dtype=float))

    def _calc_desired_state(self, context, output):
        output.SetFromVector(self._sample_cache.Eval(context)[: 2 * self._m])

    def _calc_desired_acceleration(self, context, output):
        output.SetFromVector(self._sample_cache.Eval(context)[2 * self._m :])


class StraightLineSource(CartesianPathSource):
    """A straight line from ``start`` to ``end`` with a quintic time law.

    The paper's line (Section 5.1.1) is x_d = alpha y_d + beta with
    y_d(t) the quintic -0.5 -> 0.5 in 5 s; its end points (0.5, -0.5) and
    (-0.5, 0.5) give alpha = -1, beta = 0 (the paper prints alpha = 1, an
    erratum: see the README).

    .. pydrake_system::

        name: StraightLineSource
        output_ports:
        - desired_state
        - desired_acceleration

    Args:
        start: the initial point (m coordinates).
        end: the final point (m coordinates).
        t_final: duration of the motion in seconds.
    """

    def __init__(self, start, end, t_final: float):
        start = _check_point("start", start)
        end = _check_point("end", end, start.size)
        super().__init__(start.size, t_final)
        self._start = start
        self._end = end

    @property
    def coefficients(self) -> np.ndarray:
        """Quintic coefficients (m, 6) of each coordinate, c0 first."""
        return quintic_coefficients(self._start, self._end, self.t_final)

    def _evaluate(self, t):
        s, sdot, sddot = quintic_blend(t, self.t_final)
        pairs = list(zip(self._start.tolist(), (self._end - self._start).tolist()))
        return (
            [a + s * d for a, d in pairs],
            [sdot * d for _, d in pairs],
            [sddot * d for _, d in pairs],
        )


class CircleSource(CartesianPathSource):
    """A circle (or arc) in the plane with a quintic time law on its angle.

    x_d = R cos(theta_d) + x_c, y_d = R sin(theta_d) + y_c, theta_d(t) the
    rest-to-rest quintic from ``theta_start`` to ``theta_end`` (Section
    5.1.1: R = 0.5, centre (0, 0), 0 -> 2 pi in 5 s).

    .. pydrake_system::

        name: CircleSource
        output_ports:
        - desired_state
        - desired_acceleration

    Args:
        center: (x_c, y_c).
        radius: R > 0.
        t_final: duration of the motion in seconds.
        theta_start: initial angle (rad).
        theta_end: final angle (rad); one full turn by default.
    """

    def __init__(
        self,
        center,
        radius: float,
        t_final: float,
        theta_start: float = 0.0,
        theta_end: float = 2 * np.pi,
    ):
        center = _check_point("center", center, 2)
        radius = float(radius)
        if not np.isfinite(radius) or radius <= 0.0:
            raise FreeswingError(f"radius must be a positive length, got {radius!r}")
        super().__init__(2, t_final)
        self._center = center
        self._radius = radius
        self._theta = (float(theta_start), float(theta_end))

    @property
    def angle_coefficients(self) -> np.ndarray:
        """Quintic coefficients b0..b5 of theta_d(t)."""
        return quintic_coefficients(*self._theta, self.t_final)

    def _evaluate(self, t):
        s, sdot, sddot = quintic_blend(t, self.t_final)
        sweep = self._theta[1] - self._theta[0]
        theta = self._theta[0] + s * sweep
        w = sdot * sweep
        w_dot = sddot * sweep
        c, si = np.cos(theta), np.sin(theta)
        R = self._radius
        xc, yc = self._center.tolist()
        return (
            [xc + R * c, yc + R * si],
            [-R * w * si, R * w * c],
            [R * (-w_dot * si - w**2 * c), R * (w_dot * c - w**2 * si)],
        )


def paper_line(t_final: float = 5.0) -> StraightLineSource:
    """The paper's straight line (0.5, -0.5) -> (-0.5, 0.5) in 5 s."""
    return StraightLineSource(start=(0.5, -0.5), end=(-0.5, 0.5), t_final=t_final)


def paper_circle(t_final: float = 5.0) -> CircleSource:
    """The paper's circle, R = 0.5 about (0, 0), one turn from (0.5, 0) in 5 s."""
    return CircleSource(center=(0.0, 0.0), radius=0.5, t_final=t_final)
