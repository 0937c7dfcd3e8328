"""The passive link about a held tip as a pendulum: its period in closed form.

With the tip of a uniform thin rod of length L held still and no moment at
its joint, the rod's absolute angle obeys theta'' = 3 g cos(theta) / L
(g = 0 in the horizontal plane). Its energy per unit inertia,
E = 1/2 theta'^2 - (3 g / L) sin(theta), is constant, and the period follows
by quadrature from any one state: 2 pi / |theta'| without gravity; for a link
that turns over, the integral of dtheta / |theta'| over a turn (the
trapezoidal rule, exact to rounding for a smooth periodic integrand); for a
swing about theta = pi / 2, 4 K(m) / sqrt(3 g / L) with m = sin^2(phi0 / 2)
and K by the arithmetic-geometric mean. Written here, apart from the code
under test (which measures the period from crossings of the logged angle).
"""

import math

import numpy as np


def link_energy(theta, rate, g: float, length: float):
    """1/2 theta'^2 - (3 g / L) sin(theta) (rad^2 / s^2)."""
    return 0.5 * np.asarray(rate) ** 2 - 3.0 * g / length * np.sin(theta)


def _elliptic_k(m: float) -> float:
    """The complete elliptic integral of the first kind K(m), by the AGM."""
    a, b = 1.0, math.sqrt(1.0 - m)
    for _ in range(60):
        a, b = 0.5 * (a + b), math.sqrt(a * b)
    return math.pi / (2.0 * a)


def pendulum_period(theta: float, rate: float, g: float, length: float) -> float:
    """The period (s) of theta'' = 3 g cos(theta) / L through the state (theta, rate)."""
    if g == 0.0:
        return 2.0 * math.pi / abs(rate)
    k = 3.0 * g / length
    energy = float(link_energy(theta, rate, g, length))
    if energy > k:  # over the top: the time of one turn
        angles = np.linspace(0.0, 2.0 * math.pi, 20001)
        slowness = 1.0 / np.sqrt(2.0 * (energy + k * np.sin(angles)))
        return float(0.5 * (slowness[:-1] + slowness[1:]).sum() * (angles[1] - angles[0]))
    # A swing about pi / 2 (phi = theta - pi / 2): E = 1/2 theta'^2 - k cos(phi).
    phi0 = math.acos(-energy / k)
    return 4.0 * _elliptic_k(math.sin(phi0 / 2.0) ** 2) / math.sqrt(k)
