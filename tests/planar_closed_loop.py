"""The paper's closed loop on a planar thin-rod chain, in closed form (test reference).

Independent of Drake and of scipy: the dynamics in absolute link angles
phi_i = q_1 + ... + q_i, where a chain of uniform rods has

    M_phi = H o cos(phi_j - phi_k) + diag(I),
    M_phi phi_ddot + (H o sin(phi_j - phi_k)) phi_dot^2 + G_phi = tau_phi,

with H_jk = sum_i m_i a_ij a_ik (a_ij = L_j for j < i, L_i / 2 for j = i)
and G_phi,j = -(sum_i m_i a_ij) g . (-sin phi_j, cos phi_j); joint space
follows from phi = T q (T lower-triangular ones): M = T^T M_phi T,
F = T^T (...) + damping v. The controller is the paper's eqs. (15)-(16)
with r = m = 2, and the paths are the quintic-timed line and circle, all
written here from their formulas. ``planar_reference.py`` (Christoffel
symbols by complex-step) checks these terms in test_accuracy.py.

``rk4`` integrates with the classical fixed-step Runge-Kutta method; at
0.5 ms it agrees with scipy's DOP853 at rtol 1e-12 to 1.1e-6 rad on the
hardest paper scenario (the vertical line) and to < 1e-8 rad on the others.
"""

import numpy as np


def quintic(t, t_final):
    """s, sdot, sddot of the 0 -> 1 rest-to-rest quintic, held after t_final."""
    tau = min(max(t, 0.0), t_final) / t_final
    s = tau**3 * (10 - 15 * tau + 6 * tau**2)
    sdot = 30 * tau**2 * (1 - tau) ** 2 / t_final
    sddot = 60 * tau * (1 - tau) * (1 - 2 * tau) / t_final**2
    return s, sdot, sddot


def line_path(start, end, t_final):
    start, delta = np.asarray(start, float), np.asarray(end, float) - np.asarray(start, float)

    def path(t):
        s, sdot, sddot = quintic(t, t_final)
        return start + s * delta, sdot * delta, sddot * delta

    return path


def circle_path(center, radius, t_final, theta_start=0.0, theta_end=2 * np.pi):
    center = np.asarray(center, float)
    sweep = theta_end - theta_start

    def path(t):
        s, sdot, sddot = quintic(t, t_final)
        theta, w, a = theta_start + sweep * s, sweep * sdot, sweep * sddot
        c, si = np.cos(theta), np.sin(theta)
        radial, tangent = np.array([c, si]), np.array([-si, c])
        return (
            center + radius * radial,
            radius * w * tangent,
            radius * (a * tangent - w * w * radial),
        )

    return path


class PlanarClosedLoop:
    """x = [q; v] -> x_dot of the arm under the paper's controller."""

    def __init__(self, lengths, masses, passive, gravity_xy, kp, kd, path, damping=0.0):
        L = np.asarray(lengths, float)
        m = np.asarray(masses, float)
        n = L.size
        lever = np.zeros((n, n))  # lever[i, j]: a_ij, centre of link i on link j's angle
        for i in range(n):
            lever[i, :i] = L[:i]
            lever[i, i] = L[i] / 2
        self.n = n
        self.L = L
        self.H = (lever * m[:, None]).T @ lever
        self.gamma = m @ lever
        self.inertia = np.diag(m * L**2 / 12)
        self.T = np.tril(np.ones((n, n)))
        self.B = np.eye(n)[:, [j for j in range(n) if j + 1 not in passive]]
        self.g = np.asarray(gravity_xy, float)
        self.damping = np.broadcast_to(np.asarray(damping, float), (n,))
        self.kp, self.kd = kp, kd
        self.path = path

    def terms(self, q, v):
        """p, pdot, M, F (= C v + G + damping v), J, Jdot v."""
        T = self.T
        phi, w = np.cumsum(q), np.cumsum(v)
        C, S = np.cos(phi), np.sin(phi)
        diff = phi[:, None] - phi[None, :]  # phi_j - phi_k
        M = T.T @ (self.H * np.cos(diff) + self.inertia) @ T
        F_phi = (self.H * np.sin(diff)) @ (w * w) - self.gamma * (self.g[1] * C - self.g[0] * S)
        F = T.T @ F_phi + self.damping * v
        LC, LS = self.L * C, self.L * S
        J = np.vstack([-LS, LC]) @ T
        Jdot_v = -np.array([LC @ (w * w), LS @ (w * w)])
        return np.array([LC.sum(), LS.sum()]), J @ v, M, F, J, Jdot_v

    def __call__(self, t, x):
        n = self.n
        q, v = x[:n], x[n:]
        p, pdot, M, F, J, Jdot_v = self.terms(q, v)
        p_d, pdot_d, pddot_d = self.path(t)
        v_cmd = pddot_d - self.kd * (pdot - pdot_d) - self.kp * (p - p_d)
        X = np.linalg.solve(M, np.column_stack([self.B, F]))  # M^-1 [B F]
        JX = J @ X
        tau = np.linalg.solve(JX[:, :-1], v_cmd - (Jdot_v - JX[:, -1]))  # D^-1 (v - b)
        return np.concatenate([v, X[:, :-1] @ tau - X[:, -1]])


def rk4(f, x0, t_final, step, sample_period):
    """Classical RK4 with a fixed step; the states every sample_period, t = 0 first."""
    steps = int(round(t_final / step))
    every = int(round(sample_period / step))
    x, samples = np.array(x0, float), [np.array(x0, float)]
    for i in range(steps):
        t = i * step
        k1 = f(t, x)
        k2 = f(t + step / 2, x + step / 2 * k1)
        k3 = f(t + step / 2, x + step / 2 * k2)
        k4 = f(t + step, x + step * k3)
        x = x + step / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        if (i + 1) % every == 0:
            samples.append(x.copy())
    return np.array(samples)
