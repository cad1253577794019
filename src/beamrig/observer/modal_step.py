r"""One step of the modal observer: steady-state Kalman filter on K modes, then the shape.

With the design of :mod:`.modal_design` (x = (q, q̇), 2K states), prediction and
correction are folded into one affine map, precomputed at start-up:

.. math::

    x_{k+1} = (I - LC)A\,x_k + (I - LC)\Gamma_0 W_k + \big((I - LC)\Gamma_1 - LD\big) W_{k+1}
      + L z_{k+1},

then :math:`\hat w_I = \Phi_K q + dW`, :math:`\hat w(1) = W`.  O(K² + NK) per step,
no allocation.  The shape keeps two rows (current, previous) as the backstepping
observer does, so ŵ_t(1) and V̂ are the same backward differences.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numba
import numpy as np
from numpy.typing import NDArray

from .step import CUR, PREV  # the shape rows, at the same indices as the backstepping grid

if TYPE_CHECKING:
    from .modal_design import KalmanDesign, ModalModel

MODAL_GRID_ROWS = 2
#: extra columns of ``dyn`` after the 2K state columns: W_k, W_{k+1}, w(0), φ(0)
HOLD, RAMP, GAIN_W0, GAIN_PHI0 = range(4)
DYN_EXTRA = 4
# entries of ``vec``: scalars, then x (2K), the next x (2K), the initial q (K) and its W part (K)
V_DT, V_W_PREV, V_MEAS_W0, V_MEAS_WT0, V_PRIMED = range(5)
V_SCALARS = 5


@numba.njit(cache=True)
def modal_step_kernel(grid: NDArray[np.float64], dyn: NDArray[np.float64], shape_map: NDArray[np.float64],
                      vec: NDArray[np.float64], w0: float, phi0: float, base: float, wt0: float) -> None:
    """Advance x by one sample; write ŵ into grid[CUR] (old row into grid[PREV]).

    The first call after a reset starts x at rest at the initial shape (for this
    W; both rows, so ŵ_t = 0 as with the backstepping observer) and does not advance;
    ``wt0`` NaN means "estimate by backward difference"
    (it is reported, not used: the filter has no tip-velocity channel).
    """
    n = dyn.shape[0]
    k = n // 2
    nodes = grid.shape[1]
    x = vec[V_SCALARS:V_SCALARS + n]
    nxt = vec[V_SCALARS + n:V_SCALARS + 2 * n]
    cur = grid[CUR]
    prev = grid[PREV]
    priming = vec[V_PRIMED] == 0.0
    if priming:
        init = vec[V_SCALARS + 2 * n:V_SCALARS + 2 * n + k]
        init_w = vec[V_SCALARS + 2 * n + k:V_SCALARS + 2 * n + 2 * k]
        for j in range(k):
            x[j] = init[j] - init_w[j] * base
            x[k + j] = 0.0
        vec[V_MEAS_WT0] = 0.0 if math.isnan(wt0) else wt0
        vec[V_PRIMED] = 1.0
    else:
        w_prev = vec[V_W_PREV]
        for i in range(n):
            acc = (dyn[i, n + HOLD] * w_prev + dyn[i, n + RAMP] * base
                   + dyn[i, n + GAIN_W0] * w0 + dyn[i, n + GAIN_PHI0] * phi0)
            for j in range(n):
                acc += dyn[i, j] * x[j]
            nxt[i] = acc
        for i in range(n):
            x[i] = nxt[i]
        vec[V_MEAS_WT0] = (w0 - vec[V_MEAS_W0]) / vec[V_DT] if math.isnan(wt0) else wt0
    for i in range(nodes - 1):
        acc = shape_map[i, k] * base
        for j in range(k):
            acc += shape_map[i, j] * x[j]
        prev[i] = acc if priming else cur[i]  # primed: both rows, at rest (ŵ_t = 0)
        cur[i] = acc
    prev[nodes - 1] = base if priming else cur[nodes - 1]
    cur[nodes - 1] = base
    vec[V_W_PREV] = base
    vec[V_MEAS_W0] = w0


def allocate(design: "KalmanDesign", model: "ModalModel",
             dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``grid`` (2×N), ``dyn`` (2K × 2K+4), ``shape_map`` (N−1 × K+1), ``vec`` for :func:`modal_step_kernel`."""
    k = model.k
    n = 2 * k
    lc = np.eye(n) - design.gain @ design.c
    dyn = np.empty((n, n + DYN_EXTRA))
    dyn[:, :n] = lc @ design.a
    dyn[:, n + HOLD] = lc @ design.hold
    dyn[:, n + RAMP] = lc @ design.ramp - design.gain @ design.d
    dyn[:, n + GAIN_W0] = design.gain[:, 0]
    dyn[:, n + GAIN_PHI0] = design.gain[:, 1]
    shape_map = np.empty((model.modes.shape[0], k + 1))
    shape_map[:, :k] = model.modes
    shape_map[:, k] = model.static
    vec = np.zeros(V_SCALARS + 3 * n)
    vec[V_DT] = dt
    grid = np.zeros((MODAL_GRID_ROWS, model.modes.shape[0] + 1))
    return grid, dyn, shape_map, vec


def initial_slice(k: int) -> tuple[slice, slice]:
    """Where in ``vec`` the initial q (of the shape minus dW) and the q per unit W go."""
    start = V_SCALARS + 4 * k
    return slice(start, start + k), slice(start + k, start + 2 * k)
