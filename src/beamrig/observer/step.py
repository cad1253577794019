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

# rows of ``coef`` (per-node coefficients, all premultiplied by s)
COSH, SINH, GAIN_W, GAIN_WT = 0, 1, 2, 3
# entries of ``consts``
Q, CENTRE, VOLTERRA, GROW, DECAY, DT, DX, P00, GAMMA, TIP_DENOM = range(10)
# entries of ``memory``: the measurements at the current level j, and whether there is one
MEAS_W0, MEAS_PHI0, MEAS_WT0, PRIMED = range(4)


@numba.njit(cache=True)
def _observer_step(rows, coef, consts, memory, w0, phi0, base, wt0):
    """Advance rows[0] = ŵ^j, rows[1] = ŵ^{j−1} by one level (rows[2] is scratch).

    The first call after a reset only records the measurements of level j and
    imposes ŵ(1) = W on both rows.  ``wt0`` NaN means "estimate by backward
    difference" (0 on the first call: the tip assumed at rest before it).
    """
    n = rows.shape[1] - 1
    cur = rows[0]
    prev = rows[1]
    nxt = rows[2]
    dt = consts[DT]
    if memory[PRIMED] == 0.0:
        cur[n] = base
        prev[n] = base
        memory[MEAS_W0] = w0
        memory[MEAS_PHI0] = phi0
        memory[MEAS_WT0] = 0.0 if math.isnan(wt0) else wt0
        memory[PRIMED] = 1.0
        return
    wt_new = (w0 - memory[MEAS_W0]) / dt if math.isnan(wt0) else wt0
    w0_j = memory[MEAS_W0]
    phi0_j = memory[MEAS_PHI0]
    err_w = w0_j - cur[0]
    err_wt = memory[MEAS_WT0] - (cur[0] - prev[0]) / dt
    q = consts[Q]
    centre = consts[CENTRE]
    volterra = consts[VOLTERRA]
    grow = consts[GROW]
    decay = consts[DECAY]
    plus = grow * 0.5 * cur[0]
    minus = decay * 0.5 * cur[0]
    for i in range(1, n):
        nxt[i] = (centre * cur[i] - prev[i] + q * (cur[i + 1] + cur[i - 1])
                  + volterra * (plus - minus)
                  - coef[COSH, i] * w0_j - coef[SINH, i] * phi0_j
                  + coef[GAIN_W, i] * err_w - coef[GAIN_WT, i] * err_wt)
        plus = grow * (plus + cur[i])
        minus = decay * (minus + cur[i])
    nxt[n] = base
    h = consts[DX]
    gamma = consts[GAMMA]
    nxt[0] = (nxt[1] - h * phi0 - h * consts[P00] * w0 + gamma * dt * wt_new
              + gamma * cur[0]) / consts[TIP_DENOM]
    for i in range(n + 1):
        prev[i] = cur[i]
        cur[i] = nxt[i]
    memory[MEAS_W0] = w0
    memory[MEAS_PHI0] = phi0
    memory[MEAS_WT0] = wt_new


def coefficients(x: np.ndarray, p_x0: np.ndarray, py_x0: np.ndarray, p00: float, *,
                 eps: float, dt: float, dx: float, c0_tilde: float,
                 complete: bool) -> tuple[np.ndarray, np.ndarray]:
    """Per-node ``coef`` (4×N) and scalar ``consts`` for :func:`_observer_step`."""
    b = 1.0 / math.sqrt(eps)
    s = dt * dt / eps
    q = s / (dx * dx)
    coef = np.empty((4, x.size))
    coef[COSH] = s * b * b * np.cosh(b * x)
    coef[SINH] = s * b * np.sinh(b * x)
    coef[GAIN_W] = s * py_x0
    coef[GAIN_WT] = s * c0_tilde * p_x0 if complete else 0.0
    gamma = c0_tilde * dx / dt
    consts = np.empty(10)
    consts[Q] = q
    consts[CENTRE] = 2.0 - 2.0 * q + s * b * b
    consts[VOLTERRA] = 0.5 * s * b**3 * dx
    consts[GROW] = math.exp(b * dx)
    consts[DECAY] = math.exp(-b * dx)
    consts[DT] = dt
    consts[DX] = dx
    consts[P00] = p00
    consts[GAMMA] = gamma
    consts[TIP_DENOM] = 1.0 - dx * p00 + gamma
    return coef, consts
