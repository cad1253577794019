r"""The storage function of a displacement field, as the observer reports it (V̂).

.. math::

    V = \frac{\varepsilon}{2}\int_0^1 w_t^2 + \frac{\varepsilon}{2}\int_0^1\varphi_x^2
        + \frac12\int_0^1(\varphi - w_x)^2,

where φ solves εφ_xx − φ + w_x = 0, φ_x(0) = 0, φ(1) = 0.  That ODE is the
Euler–Lagrange equation of the last two terms, so they equal their minimum over
φ with φ(1) = 0.  Discretised with P1 elements (w_x constant per cell g_e, φ
piecewise linear): :math:`(\varepsilon A + M)\varphi = r`, :math:`r_i = \int g\,\psi_i`,
and the potential part is :math:`\tfrac h2\sum_e g_e^2 - \tfrac12 r^\top\varphi`,
a tridiagonal solve whose factorisation is precomputed, O(N) per evaluation.
w_t is the backward difference, integrated by the trapezoid rule.
"""

from __future__ import annotations

import numba
import numpy as np


def factorise(nodes: int, dx: float, eps: float) -> np.ndarray:
    """Thomas factors of εA + M on the free φ nodes 0…N−2: rows (c', 1/m), plus the off-diagonal."""
    free = nodes - 1
    diag = np.full(free, 2.0 * eps / dx + 2.0 * dx / 3.0)
    diag[0] = eps / dx + dx / 3.0
    off = -eps / dx + dx / 6.0
    factors = np.empty((3, free))
    factors[2] = off
    upper = 0.0
    for i in range(free):
        m = diag[i] - (off * upper if i else 0.0)
        factors[1, i] = 1.0 / m
        upper = off / m
        factors[0, i] = upper
    return factors


@numba.njit(cache=True)
def storage_energy_kernel(cur, prev, factors, dt, dx, eps, scratch):
    """V of the field ``cur`` with w_t = (cur − prev)/Δt; ``scratch`` has N−1 entries."""
    n = cur.shape[0] - 1
    kinetic = 0.0
    for i in range(n + 1):
        v = (cur[i] - prev[i]) / dt
        kinetic += (0.5 if i == 0 or i == n else 1.0) * v * v
    kinetic *= 0.5 * eps * dx
    shear = 0.0
    for e in range(n):
        g = (cur[e + 1] - cur[e]) / dx
        shear += g * g
    shear *= 0.5 * dx
    # forward sweep: scratch = d' with r_i = (h/2)(g_{i-1} + g_i), node 0 has only cell 0
    off = factors[2, 0]
    for i in range(n):
        r = 0.5 * (cur[i + 1] - cur[i])
        if i > 0:
            r += 0.5 * (cur[i] - cur[i - 1])
        if i > 0:
            r -= off * scratch[i - 1]
        scratch[i] = r * factors[1, i]
    # back substitution (φ into scratch) and rᵀφ
    rphi = 0.0
    for i in range(n - 1, -1, -1):
        if i < n - 1:
            scratch[i] -= factors[0, i] * scratch[i + 1]
        r = 0.5 * (cur[i + 1] - cur[i])
        if i > 0:
            r += 0.5 * (cur[i] - cur[i - 1])
        rphi += r * scratch[i]
    return kinetic + shear - 0.5 * rphi
