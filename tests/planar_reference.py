"""Closed-form dynamics of a planar chain of uniform thin rods (test reference).

Derived by hand, independently of Drake: absolute angles phi_i = q_1 + ... + q_i,
link i a rod of length L_i and mass m_i with its centre at L_i / 2 and
I_i = m_i L_i^2 / 12. Coriolis terms come from the Christoffel symbols of M,
whose derivatives are taken by complex-step differentiation (exact to
round-off, since M is analytic in q).
"""

import numpy as np


def _u(phi):
    return np.stack([np.cos(phi), np.sin(phi)])


def _du(phi):
    return np.stack([-np.sin(phi), np.cos(phi)])


def com_jacobians(L, q):
    """Jacobians (2 x n) of each link centre, and of each link angle (n,)."""
    n = len(L)
    phi = np.cumsum(q)
    Jc, Jw = [], []
    for i in range(n):
        J = np.zeros((2, n), dtype=np.result_type(q, float))
        for j in range(i + 1):
            col = sum(L[k] * _du(phi[k]) for k in range(j, i)) if j < i else 0.0
            J[:, j] = col + 0.5 * L[i] * _du(phi[i])
        Jc.append(J)
        Jw.append(np.array([1.0 if j <= i else 0.0 for j in range(n)]))
    return Jc, Jw


def mass_matrix(L, m, q):
    Jc, Jw = com_jacobians(L, q)
    n = len(L)
    M = np.zeros((n, n), dtype=np.result_type(q, float))
    for i in range(n):
        M = M + m[i] * Jc[i].T @ Jc[i] + (m[i] * L[i] ** 2 / 12) * np.outer(Jw[i], Jw[i])
    return M


def coriolis(L, m, q, v):
    """C(q, v) v from the Christoffel symbols of M."""
    n = len(L)
    h = 1e-30
    dM = np.array(
        [mass_matrix(L, m, q + 1j * h * np.eye(n)[k]).imag / h for k in range(n)]
    )  # dM[k] = dM/dq_k
    c = np.zeros(n)
    for i in range(n):
        for j in range(n):
            for k in range(n):
                gamma = 0.5 * (dM[k][i, j] + dM[j][i, k] - dM[i][j, k])
                c[i] += gamma * v[j] * v[k]
    return c


def gravity(L, m, q, g_vec):
    """G(q) = dV/dq with V = -sum m_i g . p_ci (g_vec in the plane, 2-vector)."""
    Jc, _ = com_jacobians(L, q)
    return -sum(m[i] * Jc[i].T @ np.asarray(g_vec) for i in range(len(L)))


def tip(L, q):
    phi = np.cumsum(q)
    return sum(L[k] * _u(phi[k]) for k in range(len(L)))


def tip_jacobian(L, q):
    n = len(L)
    phi = np.cumsum(q)
    J = np.zeros((2, n))
    for j in range(n):
        J[:, j] = sum(L[k] * _du(phi[k]) for k in range(j, n))
    return J


def tip_bias(L, q, v):
    """Jdot v = -sum_k L_k u(phi_k) phidot_k^2."""
    phi = np.cumsum(q)
    phidot = np.cumsum(v)
    return -sum(L[k] * _u(phi[k]) * phidot[k] ** 2 for k in range(len(L)))
