r"""The paper's explicit finite-difference scheme (39)–(41), tip equation corrected.

Three time rows w^{j−1}, w^j → w^{j+1}, nodes i = 0…N−1 (tip x = 0, base x = 1):

* base (41), with an external force U^j:
  :math:`W^{j+1} = 2W^j - W^{j-1} + \frac{\Delta t^2}{m}\big(-\frac{W^j - w^j_{N-2}}{\Delta x} + U^j\big)`;
* interior (39), the integro-differential form (23) with the Volterra term
  :math:`b^3\int_0^x \sinh(b(x-y)) w\,dy` by the trapezoid rule and φ(0) by
  :math:`(w_1 - w_0)/\Delta x`;
* tip: :math:`(w_1 - w_0)/\Delta x = \varphi(0)` with φ(0) from (B5), trapezoid
  rule, all at the new level (the printed (40) is garbled; derivation in
  ``docs/model-and-observer.md`` §2):
  :math:`w_0(-1/\Delta x + b\tanh b - \tfrac12 b^2\Delta x) = b^2\Delta x\, S/\cosh b - w_1/\Delta x`.

The Volterra sum is O(N) with exponential running sums
(:math:`\sinh(b(x_i-y_k)) = (e^{b(x_i-y_k)} - e^{-b(x_i-y_k)})/2`), whose terms never exceed e^b,
so nothing overflows or cancels catastrophically.  ``cosh(b(1−y))/cosh b`` is
evaluated in the scaled form :math:`e^{-by}(1+e^{-2b(1-y)})/(1+e^{-2b})`.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..config import Config
from ..errors import NumericsError
from ..stability import cfl_bound, within_cfl
from .beam import initial_rows

__all__ = ["MAX_B", "tip_weights", "PaperScheme"]

#: Beyond this b the integro-differential form (23) loses more than ~1e-5 of its
#: digits to cancellation (e^25 · 1e-16 ≈ 7e-6); the energy scheme has no such terms.
MAX_B = 25.0


@numba.njit(cache=True)
def _paper_step(w_prev, w_cur, w_next, dt, dx, eps, mass, force, clamped,
                sinh_bx, cosh_bx, tip_weights, tip_coef):
    """One step of (39)–(41) into ``w_next``; pure arithmetic, no allocation."""
    n = w_cur.shape[0]
    b = 1.0 / math.sqrt(eps)
    q = dt * dt / (dx * dx * eps)
    s = dt * dt / eps
    # base node (41)
    if clamped:
        w_next[n - 1] = 0.0
    else:
        shear = (w_cur[n - 1] - w_cur[n - 2]) / dx
        w_next[n - 1] = 2.0 * w_cur[n - 1] - w_prev[n - 1] + dt * dt / mass * (force - shear)
    # interior (39); a_sum, b_sum = Σ_{k<i} c_k e^{±b(x_i − y_k)} w_k (trapezoid weights c_k)
    grow = math.exp(b * dx)
    decay = math.exp(-b * dx)
    a_sum = grow * 0.5 * w_cur[0]
    b_sum = decay * 0.5 * w_cur[0]
    phi0 = (w_cur[1] - w_cur[0]) / dx
    for i in range(1, n - 1):
        volterra = dx * 0.5 * (a_sum - b_sum)
        w_next[i] = ((2.0 - 2.0 * q + s * b * b) * w_cur[i] - w_prev[i]
                     + q * (w_cur[i + 1] + w_cur[i - 1])
                     + s * b * b * b * volterra
                     - s * b * b * cosh_bx[i] * w_cur[0]
                     - s * b * sinh_bx[i] * phi0)
        a_sum = grow * (a_sum + w_cur[i])
        b_sum = decay * (b_sum + w_cur[i])
    # tip, from (w_1 − w_0)/Δx = φ(0) at the new level
    acc = 0.0
    for k in range(1, n):
        acc += tip_weights[k] * w_next[k]
    w_next[0] = (b * b * dx * acc - w_next[1] / dx) / tip_coef


def tip_weights(x: np.ndarray, b: float) -> np.ndarray:
    r"""Trapezoid weights of :math:`\int_0^1 \cosh(b(1-y)) w\,dy / \cosh b` at nodes 1…N−1.

    Node 0 is excluded (its term sits on the left-hand side of the tip equation).
    """
    w = np.exp(-b * x) * (1.0 + np.exp(-2.0 * b * (1.0 - x))) / (1.0 + np.exp(-2.0 * b))
    w[0] = 0.0
    w[-1] *= 0.5
    return w


class PaperScheme:
    """The paper's FD plant, stepped one Δt at a time with an external base force.

    Parameters
    ----------
    cfg : Config
        Validated configuration (ε, m, Δx, Δt, initial data, ``sim.base``).
    base : {"controlled", "free", "clamped"}, optional
        Overrides ``cfg.sim.base``.  ``clamped`` holds W ≡ 0 and ignores the force.
    """

    scheme = "paper"

    def __init__(self, cfg: Config, base: str | None = None) -> None:
        self.base = base or cfg.sim.base
        self.eps = cfg.model.eps
        self.mass = cfg.model.base_mass
        self.dt = cfg.time.dt
        self.dx = cfg.grid.dx
        n = cfg.nodes
        self.x = np.linspace(0.0, 1.0, n)
        b = 1.0 / math.sqrt(self.eps)
        if b > MAX_B:
            raise NumericsError(
                f"sim.scheme: paper: eps = {self.eps:g} gives b = 1/sqrt(eps) = {b:.3g} > {MAX_B:g}; "
                f"(23) subtracts terms of size cosh(b) ~ {math.exp(min(b, 700)) / 2:.2g}, which "
                "cancel to noise; use sim.scheme: energy")
        if not within_cfl(self.dt, self.dx, self.eps):  # config checks sim.scheme; a plant node may pick paper
            raise NumericsError(
                f"time.dt: {self.dt:.6g} exceeds the paper scheme's stability bound dx*sqrt(eps) = "
                f"{cfl_bound(self.dx, self.eps):.6g}; use the energy scheme "
                "(sim.scheme: energy, plant --scheme energy)")
        self._sinh_bx = np.sinh(b * self.x)
        self._cosh_bx = np.cosh(b * self.x)
        self._tip_weights = tip_weights(self.x, b)
        self._tip_coef = -1.0 / self.dx + b * math.tanh(b) - 0.5 * b * b * self.dx
        self._clamped = self.base == "clamped"
        self._rows = [np.empty(n), np.empty(n), np.empty(n)]
        first, second = initial_rows(cfg, self.x)
        if self._clamped:
            first[-1] = second[-1] = 0.0
        self._rows[0][:] = first
        self._rows[1][:] = second
        self.n = 1  # index of the current row: rows 0 (t=0) and 1 (t=Δt) come from the data

    @property
    def t(self) -> float:
        return self.n * self.dt

    @property
    def w(self) -> np.ndarray:
        """Current displacement row (a view; copy it to keep it)."""
        return self._rows[1]

    @property
    def w_previous(self) -> np.ndarray:
        return self._rows[0]

    @property
    def base_position(self) -> float:
        return float(self._rows[1][-1])

    @property
    def base_velocity(self) -> float:
        """Backward difference (W^j − W^{j−1})/Δt, the velocity the law (41) feeds back."""
        return float((self._rows[1][-1] - self._rows[0][-1]) / self.dt)

    @property
    def tip_displacement(self) -> float:
        return float(self._rows[1][0])

    @property
    def tip_rotation(self) -> float:
        """φ(0) = w_x(0), the scheme's own tip relation."""
        return float((self._rows[1][1] - self._rows[1][0]) / self.dx)

    @property
    def tip_velocity(self) -> float:
        return float((self._rows[1][0] - self._rows[0][0]) / self.dt)

    def step_collocated(self, c0: float, c1: float, limit: float) -> float:
        """Advance under U^j = −c0 W^j − c1 (W^j − W^{j−1})/Δt, saturated (paper (41)).

        Returns the force applied over the step (0 for a clamped base).
        """
        u = 0.0
        if not self._clamped:
            u = -c0 * self.base_position - c1 * self.base_velocity
            u = min(max(u, -limit), limit)
        self.step(u)
        return u

    def step(self, force: float) -> None:
        """Advance one Δt with base force ``force`` (model units) held over the step."""
        prev, cur, nxt = self._rows
        _paper_step(prev, cur, nxt, self.dt, self.dx, self.eps, self.mass, float(force),
                    self._clamped, self._sinh_bx, self._cosh_bx, self._tip_weights, self._tip_coef)
        self._rows = [cur, nxt, prev]
        self.n += 1
