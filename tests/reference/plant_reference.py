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


def midpoint_step(mats, dt, z, force, *, c0=0.0, c1=0.0, clamped=False):
    """Implicit midpoint for M ẅ + (K + c0 e eᵀ) w + c1 e eᵀ ẇ = e U, written densely.

    K is the eliminated (dense) stiffness; the 2N × 2N system in (w, v) of the
    two midpoint equations is solved with ``np.linalg.solve``.  ``clamped`` drops
    the base node (W ≡ 0).
    """
    n = mats.x.size
    keep = np.arange(n - 1) if clamped else np.arange(n)
    k = mats.stiffness[np.ix_(keep, keep)].copy()
    m = mats.mass[np.ix_(keep, keep)].copy()
    d = np.zeros_like(k)
    e = np.zeros(keep.size)
    if not clamped:
        k[-1, -1] += c0
        d[-1, -1] += c1
        e[-1] = 1.0
    eye = np.eye(keep.size)
    h = 0.5 * dt
    lhs = np.block([[eye, -h * eye], [h * k, m + h * d]])
    rhs = np.block([[eye, h * eye], [-h * k, m - h * d]])
    full = np.concatenate([keep, keep + n])
    out = np.zeros(2 * n)
    out[full] = np.linalg.solve(lhs, rhs @ z[full] + np.concatenate([np.zeros(keep.size), dt * e]) * force)
    return out
