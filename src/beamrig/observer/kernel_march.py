r"""Observer gain kernel by marching in y downward with the paper's stencil (43).

The kernel PDE (28)–(30) on the triangle 0 ≤ y ≤ x ≤ 1, grid x_i = y_i = i·h:

.. math::

    p_{yy} = p_{xx} + b^2 p - b^3\sinh(b(x-y)) + b^3\int_y^x p(\xi,y)\sinh(b(x-\xi))\,d\xi,
    \qquad p(x,x) = \tfrac{b^2}{2}(x-1),\qquad p(1,y) = 0.

With Δy = Δx = h the centred differences give (43), solved for the column below,

.. math::

    p_i^{j-1} = p_{i+1}^j + p_{i-1}^j - p_i^{j+1}
              + h^2\big(b^2 p_i^j - b^3\sinh(b(x_i-y_j)) + b^3 I_i^j\big),

with :math:`I_i^j` the trapezoid rule of the integral (the printed (43) repeats
:math:`p_i^j` in the first trapezoid term; it is :math:`p_j^j`).  Column j−1 then
needs three more values: the diagonal (29), the base p(1, y) = 0 (30) and the point
next to the diagonal, from the Taylor step

.. math::

    p(x_j, x_j - h) = p(x_j,x_j) - h\,p_y(x_j,x_j) + \tfrac{h^2}{2} p_{yy},
    \qquad p_y(x,x) = \tfrac{b^4}{8}(x-1)^2 \ \text{(exact)},

where p_yy comes from the column x_{j+1} just computed (an O(h) error there is an
O(h³) local error).  At CFL 1 the stencil is exact for the wave operator, so the
scheme is second order.  p_y(x, 0) is the centred difference with a ghost column
y = −h from the same stencil.

The integrals of all i in one column cost O(N) with the exponential recursion
:math:`E^\pm_i = e^{\pm bh}E^\pm_{i-1} + c_k p_k`, :math:`\sinh = (E^+ - E^-)/2`:
every term is bounded by :math:`e^{b}\max|p|`, nothing overflows for any b the
gain bound admits, and no sinh·cosh products cancel.
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True)
def _column_integral(p, j, n, b, h, grow, decay, out):
    """out[i] = b³·h·Σ_trap_{k=j..i} p[k, j] sinh(b(x_i − x_k)) for i = j..n (O(N))."""
    plus = 0.5 * p[j, j]
    minus = 0.5 * p[j, j]
    out[j] = 0.0
    for i in range(j + 1, n + 1):
        plus = grow * plus
        minus = decay * minus
        # the k = i term has sinh(0) = 0: add it after reading out[i]
        out[i] = b * b * b * h * 0.5 * (plus - minus)
        plus += p[i, j]
        minus += p[i, j]


@numba.njit(cache=True)
def _march(p, py0, b, h, integral):
    """Fill the lower triangle of ``p`` (N×N, p[i, j] = p(x_i, y_j)) and ``py0``.

    ``integral`` is N-element scratch.  Entries above the diagonal are set to 0.
    """
    n = p.shape[0] - 1
    b2 = b * b
    b3 = b2 * b
    h2 = h * h
    grow = math.exp(b * h)
    decay = math.exp(-b * h)
    for i in range(n + 1):
        for j in range(n + 1):
            p[i, j] = 0.0
        p[i, i] = 0.5 * b2 * (i * h - 1.0)
    # columns n and n−1 are the diagonal and the base p(1, y) = 0 only
    for j in range(n - 1, 0, -1):
        _column_integral(p, j, n, b, h, grow, decay, integral)
        for i in range(j + 1, n):
            p[i, j - 1] = (p[i + 1, j] + p[i - 1, j] - p[i, j + 1]
                           + h2 * (b2 * p[i, j] - b3 * math.sinh(b * (i - j) * h) + integral[i]))
        p[n, j - 1] = 0.0
        x = j * h
        pyy = (p[j + 1, j + 1] - 2.0 * p[j + 1, j] + p[j + 1, j - 1]) / h2
        p[j, j - 1] = (p[j, j] - h * 0.125 * b2 * b2 * (x - 1.0) ** 2 + 0.5 * h2 * pyy)
    # p_y(x, 0): centred difference with the ghost column y = −h from the stencil
    _column_integral(p, 0, n, b, h, grow, decay, integral)
    py0[0] = 0.125 * b2 * b2
    py0[n] = 0.0
    for i in range(1, n):
        ghost = (p[i + 1, 0] + p[i - 1, 0] - p[i, 1]
                 + h2 * (b2 * p[i, 0] - b3 * math.sinh(b * i * h) + integral[i]))
        py0[i] = (p[i, 1] - ghost) / (2.0 * h)


def march(b: float, nodes: int) -> tuple[np.ndarray, np.ndarray]:
    """Kernel table p[i, j] (j ≤ i, zeros above) and p_y(x_i, 0) on ``nodes`` nodes."""
    p = np.empty((nodes, nodes))
    py0 = np.empty(nodes)
    _march(p, py0, float(b), 1.0 / (nodes - 1), np.empty(nodes))
    return p, py0
