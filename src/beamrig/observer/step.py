r"""One explicit time step of the backstepping observer, in the style of the paper's (39).

Grid x_i = i·h (h = Δx), i = 0…n, r = Δt/h, q = r²/ε, s = Δt²/ε.  Interior
i = 1…n−1, the observer PDE at level j (``variant="paper"`` drops the last term):

.. math::

    \hat w_i^{j+1} = (2-2q+sb^2)\hat w_i^j - \hat w_i^{j-1} + q(\hat w_{i+1}^j + \hat w_{i-1}^j)
      + s b^3 h \textstyle\sum^{\rm trap}_{k\le i}\sinh(b(x_i-x_k))\hat w_k^j
      - s b^2\cosh(bx_i)\, w_0^j - s b\sinh(bx_i)\,\varphi_0^j \\
      + s\,p_y(x_i,0)\,(w_0^j - \hat w_0^j) - s\,\tilde c_0\, p(x_i,0)\,(w_{t,0}^j - \hat w_{t,0}^j),

with :math:`\hat w_{t,0}^j = (\hat w_0^j - \hat w_0^{j-1})/\Delta t`.  Base (27):
:math:`\hat w_n^{j+1} = W^{j+1}`.  Tip (26) at the new level, backward differences:

.. math::

    \frac{\hat w_1^{j+1} - \hat w_0^{j+1}}{h} = \varphi_0^{j+1} + p(0,0)(w_0^{j+1} - \hat w_0^{j+1})
      - \tilde c_0\Big(w_{t,0}^{j+1} - \frac{\hat w_0^{j+1} - \hat w_0^j}{\Delta t}\Big),

which is the paper's (42) with φ(0) measured instead of the plant's (w_2 − w_1)/Δx.
The Volterra sum is the O(N) exponential recursion of the plant scheme.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

# Two arrays only, because numba's dispatch costs ~60 ns per array argument (a
# quarter of a 41-node step).  Rows of ``grid`` (N each): three time levels, then
# per-node coefficients premultiplied by s.
CUR, PREV, NEXT, COSH, SINH, GAIN_W, GAIN_WT = range(7)
GRID_ROWS = 7
# entries of ``scalars``: constants, then the measurements at the current level j
# and whether there is one (the only mutable entries)
Q, CENTRE, VOLTERRA, GROW, DECAY, DT, DX, P00, GAMMA, TIP_DENOM = range(10)
MEAS_W0, MEAS_PHI0, MEAS_WT0, PRIMED = range(10, 14)
SCALARS = 14


@numba.njit(cache=True)
def observer_step_kernel(grid: NDArray[np.float64], scalars: NDArray[np.float64],
                         w0: float, phi0: float, base: float, wt0: float) -> None:
    """Advance grid[CUR] = ŵ^j, grid[PREV] = ŵ^{j−1} by one level (grid[NEXT] is scratch).

    The first call after a reset only records the measurements of level j and
    imposes ŵ(1) = W on both rows.  ``wt0`` NaN means "estimate by backward
    difference" (0 on the first call: the tip assumed at rest before it).
    """
    n = grid.shape[1] - 1
    cur = grid[CUR]
    prev = grid[PREV]
    nxt = grid[NEXT]
    dt = scalars[DT]
    if scalars[PRIMED] == 0.0:
        cur[n] = base
        prev[n] = base
        scalars[MEAS_W0] = w0
        scalars[MEAS_PHI0] = phi0
        scalars[MEAS_WT0] = 0.0 if math.isnan(wt0) else wt0
        scalars[PRIMED] = 1.0
        return
    wt_new = (w0 - scalars[MEAS_W0]) / dt if math.isnan(wt0) else wt0
    w0_j = scalars[MEAS_W0]
    phi0_j = scalars[MEAS_PHI0]
    err_w = w0_j - cur[0]
    err_wt = scalars[MEAS_WT0] - (cur[0] - prev[0]) / dt
    q = scalars[Q]
    centre = scalars[CENTRE]
    volterra = scalars[VOLTERRA]
    grow = scalars[GROW]
    decay = scalars[DECAY]
    plus = grow * 0.5 * cur[0]
    minus = decay * 0.5 * cur[0]
    for i in range(1, n):
        nxt[i] = (centre * cur[i] - prev[i] + q * (cur[i + 1] + cur[i - 1])
                  + volterra * (plus - minus)
                  - grid[COSH, i] * w0_j - grid[SINH, i] * phi0_j
                  + grid[GAIN_W, i] * err_w - grid[GAIN_WT, i] * err_wt)
        plus = grow * (plus + cur[i])
        minus = decay * (minus + cur[i])
    nxt[n] = base
    h = scalars[DX]
    gamma = scalars[GAMMA]
    nxt[0] = (nxt[1] - h * phi0 - h * scalars[P00] * w0 + gamma * dt * wt_new
              + gamma * cur[0]) / scalars[TIP_DENOM]
    for i in range(n + 1):
        prev[i] = cur[i]
        cur[i] = nxt[i]
    scalars[MEAS_W0] = w0
    scalars[MEAS_PHI0] = phi0
    scalars[MEAS_WT0] = wt_new


def allocate(x: np.ndarray, p_x0: np.ndarray, py_x0: np.ndarray, p00: float, *,
             eps: float, dt: float, dx: float, c0_tilde: float,
             complete: bool) -> tuple[np.ndarray, np.ndarray]:
    """``grid`` (7×N, levels zeroed) and ``scalars`` (14, unprimed) for :func:`observer_step_kernel`."""
    b = 1.0 / math.sqrt(eps)
    s = dt * dt / eps
    q = s / (dx * dx)
    grid = np.zeros((GRID_ROWS, x.size))
    grid[COSH] = s * b * b * np.cosh(b * x)
    grid[SINH] = s * b * np.sinh(b * x)
    grid[GAIN_W] = s * py_x0
    scalars = np.zeros(SCALARS)
    scalars[Q] = q
    scalars[CENTRE] = 2.0 - 2.0 * q + s * b * b
    scalars[VOLTERRA] = 0.5 * s * b**3 * dx
    scalars[GROW] = math.exp(b * dx)
    scalars[DECAY] = math.exp(-b * dx)
    scalars[DT] = dt
    scalars[DX] = dx
    scalars[P00] = p00
    set_boundary_gain(grid, scalars, p_x0, c0_tilde, eps=eps, complete=complete)
    return grid, scalars


def set_boundary_gain(grid: np.ndarray, scalars: np.ndarray, p_x0: np.ndarray, c0_tilde: float, *,
                      eps: float, complete: bool) -> None:
    """Write c̃0's terms (the w_t(0) injection and the tip row) into allocated arrays: at
    start-up and for live tuning between two steps, so a tuned observer equals one built
    with that c̃0 from the start."""
    dt, dx = scalars[DT], scalars[DX]
    s = dt * dt / eps
    grid[GAIN_WT] = s * c0_tilde * p_x0 if complete else 0.0
    gamma = c0_tilde * dx / dt
    scalars[GAMMA] = gamma
    scalars[TIP_DENOM] = 1.0 - dx * scalars[P00] + gamma
