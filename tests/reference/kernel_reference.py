"""Slow, direct NumPy references for the two kernel solvers (every integral summed afresh).

Same discretisations as :mod:`beamrig.observer.kernel_march` and
:mod:`beamrig.observer.kernel_characteristics`, but the Volterra integrals are
explicit trapezoid sums with ``np.sinh`` (O(N) each, O(N³) overall) instead of
running exponential recursions.
"""

from __future__ import annotations

import numpy as np


def trapezoid(values: np.ndarray, h: float) -> float:
    """Trapezoid rule on equally spaced samples (0 for a single sample)."""
    if values.size < 2:
        return 0.0
    return h * (values.sum() - 0.5 * (values[0] + values[-1]))


def march_reference(b: float, nodes: int) -> tuple[np.ndarray, np.ndarray]:
    n = nodes - 1
    h = 1.0 / n
    x = np.linspace(0.0, 1.0, nodes)
    p = np.zeros((nodes, nodes))
    p[np.arange(nodes), np.arange(nodes)] = 0.5 * b * b * (x - 1.0)

    def integral(i: int, j: int) -> float:
        # b³ ∫_{y_j}^{x_i} p(ξ, y_j) sinh(b(x_i − ξ)) dξ
        return b**3 * trapezoid(p[j:i + 1, j] * np.sinh(b * (x[i] - x[j:i + 1])), h)

    def stencil(i: int, j: int) -> float:
        # (43) solved for p[i, j-1]
        return (p[i + 1, j] + p[i - 1, j] - p[i, j + 1]
                + h * h * (b * b * p[i, j] - b**3 * np.sinh(b * (x[i] - x[j])) + integral(i, j)))

    for j in range(n - 1, 0, -1):
        for i in range(j + 1, n):
            p[i, j - 1] = stencil(i, j)
        p[n, j - 1] = 0.0
        pyy = (p[j + 1, j + 1] - 2 * p[j + 1, j] + p[j + 1, j - 1]) / h**2
        p[j, j - 1] = p[j, j] - h * b**4 / 8 * (x[j] - 1.0) ** 2 + 0.5 * h * h * pyy
    py0 = np.zeros(nodes)
    py0[0] = b**4 / 8
    for i in range(1, n):
        ghost = stencil(i, 0)
        py0[i] = (p[i, 1] - ghost) / (2 * h)
    return p, py0


def characteristics_reference(b: float, nodes: int, sweeps: int) -> tuple[np.ndarray, np.ndarray]:
    """``sweeps`` successive approximations on the (ξ, η) lattice, then p and p_y(x, 0)."""
    n = nodes - 1
    h = 1.0 / n
    a_idx, c_idx = np.meshgrid(np.arange(2 * n + 1), np.arange(n + 1), indexing="ij")
    inside = (c_idx <= a_idx) & (a_idx <= 2 * n - c_idx)
    g0 = np.where(inside, -0.25 * b * b * (2.0 - (a_idx + c_idx) * h), 0.0)

    def source(g: np.ndarray) -> np.ndarray:
        f = np.zeros_like(g)
        for a in range(2 * n + 1):
            for c in range(min(a, 2 * n - a) + 1):
                m = a - c  # the line y = m h / 2: points (m + k, k), k = 0..c
                k = np.arange(c + 1)
                j = trapezoid(g[m + k, k] * np.sinh(b * (c - k) * h), h)
                f[a, c] = -0.25 * (b * b * g[a, c] - b**3 * np.sinh(b * c * h) + b**3 * j)
        return f

    def inner(f: np.ndarray) -> np.ndarray:
        hh = np.zeros_like(f)
        for a in range(2 * n + 1):
            for c in range(min(a, 2 * n - a) + 1):
                hh[a, c] = trapezoid(f[a, : c + 1], h)
        return hh

    g = g0.copy()
    for _ in range(sweeps):
        hh = inner(source(g))
        new = np.zeros_like(g)
        for c in range(n + 1):
            for a in range(c, 2 * n - c + 1):
                new[a, c] = g0[a, c] - trapezoid(hh[a: 2 * n - c + 1, c], h)
        g = new
    f = source(g)
    hh = inner(f)
    p = np.zeros((nodes, nodes))
    for i in range(nodes):
        for j in range(i + 1):
            p[i, j] = g[i + j, i - j]
    py0 = np.array([hh[i, i] - hh[2 * n - i, i] + trapezoid(f[i: 2 * n - i + 1, i], h)
                    for i in range(nodes)])
    return p, py0
