r"""The LQR law per cycle: the state estimate x̂ from the observer, then U = −G x̂, limited.

x̂ = (q, q̇, W, W_t) on the design's K modes (:mod:`.lqr_design`):

* the modal observer: q and q̇ are its own filter states (the first K of them);
* the backstepping observer: its estimate projected on the same modes,
  q = Φ_Kᵀ M_II (ŵ_I − d W), and q̇ the backward difference of that projection
  between the two shape rows (the observer has no velocity state).

W = ŵ(1) and W_t its backward difference, as the passivity law reads them.  The
command goes through the passivity law's limits (:func:`beamrig.control.limit_kernel`:
slew limit, then saturation), on a state array of the same layout, so flags, reset
and the supervision read it alike.  Kernels on preallocated arrays, O(K N) per step
(backstepping) or O(K) (modal); no allocation.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

from ..control import LimitedLaw, limit_kernel
from ..errors import ConfigError
from ..observer.modal_step import V_SCALARS as MODAL_SCALARS
from ..observer.step import CUR, PREV
from .lqr_design import LqrDesign, projection_rows

__all__ = ["LqrLaw", "lqr_command_kernel", "projected_estimate_kernel", "picked_estimate_kernel"]


@numba.njit(cache=True)
def projected_estimate_kernel(grid: NDArray[np.float64], dt: float, proj: NDArray[np.float64],
                              xhat: NDArray[np.float64]) -> None:
    """x̂ from the shape rows: q = proj·ŵ, q̇ its backward difference, W, W_t."""
    k = proj.shape[0]
    nodes = grid.shape[1]
    for j in range(k):
        now = 0.0
        before = 0.0
        for i in range(nodes):
            now += proj[j, i] * grid[CUR, i]
            before += proj[j, i] * grid[PREV, i]
        xhat[j] = now
        xhat[k + j] = (now - before) / dt
    base = grid[CUR, nodes - 1]
    xhat[2 * k] = base
    xhat[2 * k + 1] = (base - grid[PREV, nodes - 1]) / dt


@numba.njit(cache=True)
def picked_estimate_kernel(grid: NDArray[np.float64], vec: NDArray[np.float64], dt: float,
                           pick: NDArray[np.int64], xhat: NDArray[np.float64]) -> None:
    """x̂ from the modal observer: q, q̇ = vec[pick], then W and W_t from the shape rows."""
    m = pick.shape[0]
    for i in range(m):
        xhat[i] = vec[pick[i]]
    nodes = grid.shape[1]
    base = grid[CUR, nodes - 1]
    xhat[m] = base
    xhat[m + 1] = (base - grid[PREV, nodes - 1]) / dt


@numba.njit(cache=True)
def lqr_command_kernel(gain: NDArray[np.float64], xhat: NDArray[np.float64],
                       law: NDArray[np.float64]) -> float:
    """U = −G x̂, limited (updates law[LAST], law[FLAGS])."""
    u = 0.0
    for i in range(gain.shape[0]):
        u -= gain[i] * xhat[i]
    return limit_kernel(law, u)


class LqrLaw(LimitedLaw):
    """The LQR law bound to one observer (its kind decides how x̂ is read).

    Parameters
    ----------
    design : LqrDesign
        The gain and the model it was designed on (:func:`.lqr_design.design_from_config`).
    observer
        The run's observer (``kind`` ``modal`` or ``backstepping``) on the design's grid.
    force_limit, slew_limit, dt : float
        As :class:`beamrig.control.PassivityLaw`.
    """

    name = "lqr"

    def __init__(self, design: LqrDesign, observer, force_limit: float,
                 slew_limit: float = math.inf, dt: float = 1.0) -> None:
        super().__init__(force_limit, slew_limit, dt)
        self.design = design
        k = design.k
        self.feedback = np.ascontiguousarray(design.gain, dtype=float)  #: G (U = −G x̂)
        self.xhat = np.zeros(2 * k + 2)  #: this cycle's estimate (q, q̇, W, W_t)
        self.dt = float(observer.dt)
        self.kind = observer.kind
        grid = observer.arrays[0]
        if grid.shape[1] != design.model.modal.modes.shape[0] + 1:
            raise ConfigError(f"control.lqr: the design has {design.model.modal.modes.shape[0] + 1} "
                              f"nodes, the observer {grid.shape[1]}")
        self.proj = projection_rows(design.model.modal)
        if self.kind == "modal":
            k_obs = observer.modes
            if k > k_obs:
                raise ConfigError(f"control.lqr.modes: {k} modes, but the modal observer has "
                                  f"{k_obs} (observer.modes): the law reads the observer's states")
            self.pick = np.r_[MODAL_SCALARS + np.arange(k), MODAL_SCALARS + k_obs + np.arange(k)]
        else:
            self.pick = np.zeros(0, dtype=np.int64)
        self.pick = self.pick.astype(np.int64)
        self._arrays = observer.arrays

    @property
    def k(self) -> int:
        return self.design.k

    @property
    def fused_arrays(self) -> tuple[np.ndarray, ...]:
        """(state, gain, proj or pick, x̂): what the fused kernels of
        :data:`beamrig.rig.control_step.LQR_FUSED_STEPS` take after the observer's arrays."""
        return (self.state, self.feedback, self.pick if self.kind == "modal" else self.proj, self.xhat)

    def gain(self, name: str) -> float:
        """The passivity law's ``c0``/``c1``: none here (NaN; live tuning of them is refused)."""
        return math.nan

    def set_gains(self, c0: float | None = None, c1: float | None = None) -> None:
        raise ConfigError("rig.tuning: live tuning sets the passivity law's c0/c1; control.law is lqr")

    def reset(self, last: float = 0.0) -> None:
        super().reset(last)
        self.xhat[:] = 0.0

    def estimate(self) -> np.ndarray:
        """Fill :attr:`xhat` from the observer's current arrays; return it."""
        if self.kind == "modal":
            grid, _, _, vec = self._arrays
            picked_estimate_kernel(grid, vec, self.dt, self.pick, self.xhat)
        else:
            projected_estimate_kernel(self._arrays[0], self.dt, self.proj, self.xhat)
        return self.xhat

    def __call__(self) -> float:
        """The command for the observer's current estimate; updates :attr:`flags`."""
        self.estimate()
        return float(lqr_command_kernel(self.feedback, self.xhat, self.state))
