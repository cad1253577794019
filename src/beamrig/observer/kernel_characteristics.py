r"""Observer gain kernel in characteristic coordinates, by successive approximation.

With ξ = x + y, η = x − y and G(ξ, η) = p(x, y), the kernel PDE (28) becomes
:math:`G_{\xi\eta} = F`, where

.. math::

    F = -\tfrac14\Big(b^2 G - b^3\sinh(b\eta) + b^3 J\Big),\qquad
    J(x,y) = \int_y^x p(s,y)\sinh(b(x-s))\,ds .

The domain is 0 ≤ η ≤ 1, η ≤ ξ ≤ 2 − η.  Integrating once in η from the diagonal
η = 0, where G_ξ = b²/4 by (29), and once in ξ from the base ξ = 2 − η, where G = 0
by (30), gives the integral equation

.. math::

    G(\xi,\eta) = -\tfrac{b^2}{4}(2-\xi-\eta) - \int_\xi^{2-\eta} H(\sigma,\eta)\,d\sigma,
    \qquad H(\sigma,\eta) = \int_0^\eta F(\sigma,s)\,ds,

solved by successive approximation from :math:`G^{(0)} = b^2(x-1)/2`; every
integral is the trapezoid rule on the lattice ξ_a = a·h, η_c = c·h (second order).
Lattice points with a + c even are the nodes (x_i, y_j); the others are the
cell centres.  The derivative at y = 0 (η = ξ = x) is exact in the same terms,

.. math::

    p_y(x,0) = G_\xi - G_\eta = H(x,x) - H(2-x,x) + \int_x^{2-x} F(\sigma,x)\,d\sigma .

J along each line y = const is an O(N) exponential recursion, so one sweep costs
O(N²); the iteration converges like a Volterra series (6–20 sweeps for b = 1…10).
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True)
def _source(g, f, b, h):
    """f[a, c] = F(ξ_a, η_c) from g on the lattice (J by exponential recursion)."""
    n = g.shape[1] - 1
    b2 = b * b
    b3 = b2 * b
    grow = math.exp(b * h)
    decay = math.exp(-b * h)
    for m in range(2 * n + 1):  # the line y = m·h/2: lattice points (m + c, c)
        top = min(n, (2 * n - m) // 2)
        plus = 0.5 * g[m, 0]
        minus = 0.5 * g[m, 0]
        f[m, 0] = -0.25 * b2 * g[m, 0]
        for c in range(1, top + 1):
            plus = grow * plus
            minus = decay * minus
            j = h * 0.5 * (plus - minus)  # the s = x end has sinh(0) = 0
            a = m + c
            f[a, c] = -0.25 * (b2 * g[a, c] - b3 * math.sinh(b * c * h) + b3 * j)
            plus += g[a, c]
            minus += g[a, c]


@numba.njit(cache=True)
def _inner(f, hh, h):
    """hh[a, c] = H(ξ_a, η_c) = ∫_0^η F(ξ_a, s) ds (cumulative trapezoid in c)."""
    n = f.shape[1] - 1
    for a in range(2 * n + 1):
        top = min(a, 2 * n - a)
        hh[a, 0] = 0.0
        for c in range(1, top + 1):
            hh[a, c] = hh[a, c - 1] + 0.5 * h * (f[a, c - 1] + f[a, c])


@numba.njit(cache=True)
def _update(hh, g, b, h):
    """g = G⁰ − ∫_ξ^{2−η} H dσ (cumulative trapezoid in a, from the base); returns max |Δg|."""
    n = g.shape[1] - 1
    change = 0.0
    for c in range(n + 1):
        end = 2 * n - c
        acc = 0.0
        new = -0.25 * b * b * (2.0 - (end + c) * h)
        change = max(change, abs(new - g[end, c]))
        g[end, c] = new
        for a in range(end - 1, c - 1, -1):
            acc += 0.5 * h * (hh[a, c] + hh[a + 1, c])
            new = -0.25 * b * b * (2.0 - (a + c) * h) - acc
            change = max(change, abs(new - g[a, c]))
            g[a, c] = new
    return change


@numba.njit(cache=True)
def _characteristics(g, f, hh, p, py0, b, h, tol, max_sweeps):
    """Iterate to ``max |ΔG| <= tol·max(1, max |G|)``; fill ``p``, ``py0``; return sweeps.

    g, f, hh are (2N−1)×N lattice scratch; a return of −1 means no convergence.
    """
    n = g.shape[1] - 1
    for a in range(2 * n + 1):
        for c in range(n + 1):
            g[a, c] = 0.0
            f[a, c] = 0.0
            hh[a, c] = 0.0
    for c in range(n + 1):
        for a in range(c, 2 * n - c + 1):
            g[a, c] = -0.25 * b * b * (2.0 - (a + c) * h)
    sweeps = -1
    for sweep in range(1, max_sweeps + 1):
        _source(g, f, b, h)
        _inner(f, hh, h)
        change = _update(hh, g, b, h)
        size = 1.0
        for c in range(n + 1):
            for a in range(c, 2 * n - c + 1):
                size = max(size, abs(g[a, c]))
        if change != change:  # NaN: overflowed, no point in sweeping on
            break
        if change <= tol * size:
            sweeps = sweep
            break
    _source(g, f, b, h)
    _inner(f, hh, h)
    for i in range(n + 1):
        for j in range(n + 1):
            p[i, j] = g[i + j, i - j] if j <= i else 0.0
    for i in range(n + 1):
        acc = 0.0
        for a in range(i, 2 * n - i):
            acc += 0.5 * h * (f[a, i] + f[a + 1, i])
        py0[i] = hh[i, i] - hh[2 * n - i, i] + acc
    return sweeps


def characteristics(b: float, nodes: int, *, tol: float = 1e-14,
                    max_sweeps: int = 500) -> tuple[np.ndarray, np.ndarray, int]:
    """Kernel table p[i, j] (zeros above the diagonal), p_y(x_i, 0), sweeps (−1: diverged)."""
    n = nodes - 1
    lattice = (2 * n + 1, n + 1)
    p = np.empty((nodes, nodes))
    py0 = np.empty(nodes)
    sweeps = _characteristics(np.empty(lattice), np.empty(lattice), np.empty(lattice),
                              p, py0, float(b), 1.0 / n, float(tol), int(max_sweeps))
    return p, py0, int(sweeps)
