r"""Structure-preserving plant: P1 elements (w–φ form) with implicit-midpoint stepping.

With the matrices of :mod:`beamrig.model.fem` the semi-discrete system is
:math:`M\ddot w + K w = e_N U`.  Implicit midpoint,

.. math::

    w^{n+1} - w^n = \tfrac{\Delta t}{2}(v^{n+1} + v^n),\qquad
    M(v^{n+1} - v^n) = -\tfrac{\Delta t}{2} K (w^{n+1} + w^n) + \Delta t\, e_N U^{n+1/2},

satisfies the discrete energy identity exactly (to round-off):
:math:`V_h^{n+1} - V_h^n = \Delta t\,U^{n+1/2} V^{n+1/2}` with V the base velocity.
For the collocated law evaluated at the midpoint,
:math:`U^{n+1/2} = -c_0 W^{n+1/2} - c_1 V^{n+1/2}`, this becomes
:math:`[V_h + c_0 W^2/2]^{n+1} - [\,\cdot\,]^n = -\Delta t\, c_1 (V^{n+1/2})^2 \le 0`.

The linear step is an affine map z ↦ A z + B U on z = (w, v), precomputed once;
each step is one matrix-vector product in a numba kernel (no solve, no allocation).
"""

from __future__ import annotations

import numba
import numpy as np

from ..config import Config
from .beam import initial_shape, initial_velocity
from .fem import BeamMatrices, assemble


@numba.njit(cache=True)
def _affine_step(a, bvec, z, force, out):
    """out = a @ z + bvec * force, written out so numba emits one tight loop."""
    n = z.shape[0]
    for i in range(n):
        acc = bvec[i] * force
        for k in range(n):
            acc += a[i, k] * z[k]
        out[i] = acc


def step_matrices(mats: BeamMatrices, dt: float, *, c0: float = 0.0, c1: float = 0.0,
                  clamped: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Affine midpoint map (A, B) for ``M ẅ + (K + c0 e eᵀ) w + c1 e eᵀ ẇ = e U``.

    With ``clamped`` the base node is removed (W ≡ 0); its rows and columns of A
    and B are zero so the state keeps its full size.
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
    a_red = np.linalg.solve(lhs, rhs)
    b_red = np.linalg.solve(lhs, np.concatenate([np.zeros(keep.size), dt * e]))
    full = np.concatenate([keep, keep + n])
    a = np.zeros((2 * n, 2 * n))
    b = np.zeros(2 * n)
    a[np.ix_(full, full)] = a_red
    b[full] = b_red
    return a, b


class EnergyScheme:
    """Energy-conserving plant stepped one Δt at a time.

    Parameters
    ----------
    cfg : Config
        Validated configuration.
    base : {"controlled", "free", "clamped"}, optional
        Overrides ``cfg.sim.base``.
    """

    scheme = "energy"

    def __init__(self, cfg: Config, base: str | None = None) -> None:
        self.base = base or cfg.sim.base
        self.dt = cfg.time.dt
        self.dx = cfg.grid.dx
        n = cfg.nodes
        self.matrices = assemble(cfg.model.eps, cfg.model.base_mass, n)
        self.x = self.matrices.x
        clamped = self.base == "clamped"
        self._a, self._b = step_matrices(self.matrices, self.dt, clamped=clamped)
        self._c0, self._c1 = cfg.control.c0, cfg.control.c1
        self._a_law, self._b_law = step_matrices(self.matrices, self.dt, c0=self._c0, c1=self._c1,
                                                 clamped=clamped)
        self._phi0_row = self.matrices.phi0_row.copy()
        self._z = np.zeros(2 * n)
        self._next = np.zeros(2 * n)
        self._z[:n] = initial_shape(self.x, cfg.initial.shape_amplitude)
        self._z[n:] = initial_velocity(cfg, self.x)
        if clamped:
            self._z[n - 1] = self._z[2 * n - 1] = 0.0
        self._n = n
        self.n = 0
        self.last_force = 0.0

    @property
    def t(self) -> float:
        return self.n * self.dt

    @property
    def w(self) -> np.ndarray:
        return self._z[: self._n]

    @property
    def wt(self) -> np.ndarray:
        return self._z[self._n:]

    @property
    def base_position(self) -> float:
        return float(self._z[self._n - 1])

    @property
    def base_velocity(self) -> float:
        return float(self._z[-1])

    @property
    def tip_displacement(self) -> float:
        return float(self._z[0])

    @property
    def tip_rotation(self) -> float:
        """φ(0) from the element solution of εφ_xx − φ + w_x = 0."""
        return float(self._phi0_row @ self._z[: self._n])

    @property
    def tip_velocity(self) -> float:
        return float(self._z[self._n])

    def storage(self) -> float:
        """Discrete storage function V_h of the current state."""
        w, wt = self.w, self.wt
        m = self.matrices
        return float(0.5 * wt @ m.mass @ wt + 0.5 * w @ m.stiffness @ w)

    def _advance(self, a: np.ndarray, b: np.ndarray, force: float) -> None:
        _affine_step(a, b, self._z, force, self._next)
        self._z, self._next = self._next, self._z
        self.n += 1

    def step(self, force: float) -> None:
        """Advance one Δt with the base force held at ``force`` over the step."""
        self.last_force = float(force)
        self._advance(self._a, self._b, self.last_force)

    def step_collocated(self, c0: float, c1: float, limit: float) -> float:
        """Advance one Δt under U = −c0 W − c1 W_t at the midpoint, saturated at ±limit.

        The unsaturated law is implicit (dissipation identity exact); when its
        midpoint force would exceed the limit, the step is redone with U = ±limit.
        Returns the force applied over the step.
        """
        if (c0, c1) != (self._c0, self._c1):
            raise ValueError("step_collocated gains differ from the config's control gains")
        w_old, v_old = self.base_position, self.base_velocity
        _affine_step(self._a_law, self._b_law, self._z, 0.0, self._next)
        n = self._n
        u = -c0 * 0.5 * (w_old + self._next[n - 1]) - c1 * 0.5 * (v_old + self._next[-1])
        if self.base == "clamped":
            u = 0.0
        if abs(u) <= limit:
            self._z, self._next = self._next, self._z
            self.n += 1
            self.last_force = u
            return u
        self.step(limit if u > 0 else -limit)
        return self.last_force
