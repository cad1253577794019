"""Slow, obviously-correct NumPy versions of the plant kernels (tests only)."""

from __future__ import annotations

import numpy as np


def paper_step(w_prev, w_cur, *, dt, dx, eps, mass, force, clamped):
    """Paper (39)–(41) written out literally: O(N²) trapezoid sums, plain sinh/cosh."""
    n = w_cur.size
    b = 1.0 / np.sqrt(eps)
    x = np.linspace(0.0, 1.0, n)
    q = (dt / dx) ** 2 / eps
    s = dt**2 / eps
    w_next = np.empty(n)
    if clamped:
        w_next[-1] = 0.0
    else:
        w_next[-1] = (2 * w_cur[-1] - w_prev[-1]
                      + dt**2 / mass * (-(w_cur[-1] - w_cur[-2]) / dx + force))
    for i in range(1, n - 1):
        f = np.sinh(b * (x[i] - x[: i + 1])) * w_cur[: i + 1]
        integral = dx * (f.sum() - 0.5 * f[0] - 0.5 * f[-1])
        w_next[i] = ((2 - 2 * q + s * b * b) * w_cur[i] - w_prev[i]
                     + q * (w_cur[i + 1] + w_cur[i - 1]) + s * b**3 * integral
                     - s * b * b * np.cosh(b * x[i]) * w_cur[0]
                     - s * b / dx * np.sinh(b * x[i]) * (w_cur[1] - w_cur[0]))
    big_s = np.sum(np.cosh(b * (1 - x[1:-1])) * w_next[1:-1]) + 0.5 * w_next[-1]
    w_next[0] = ((b * b * dx / np.cosh(b)) * big_s - w_next[1] / dx) / (
        -1 / dx + b * np.tanh(b) - 0.5 * b * b * dx)
    return w_next


def affine_step(a, bvec, z, force):
    return a @ z + bvec * force
