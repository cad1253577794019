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

Any Δt is stable (the map is a Cayley transform: energy is conserved exactly,
whatever ωΔt); a large Δt only gets the fast modes' phase wrong, which
:mod:`beamrig.model.resolution` reports.

Cost per step is O(N): φ is kept as an unknown instead of being eliminated (the
eliminated stiffness K is dense), so with v̄ = (v^n + v^{n+1})/2, φ̄ the
midpoint rotation, h = Δt/2 and :math:`K_c = K_1 + c_0 e e^T`,

.. math::

    \begin{pmatrix} M + h c_1 e e^T + h^2 K_c & -h G^T \\ -h G & A \end{pmatrix}
    \begin{pmatrix} \bar v \\ \bar\varphi \end{pmatrix} =
    \begin{pmatrix} M v^n + h e\,U - h K_c w^n \\ G w^n \end{pmatrix},\qquad
    w^{n+1} = w^n + \Delta t\,\bar v,\quad v^{n+1} = 2\bar v - v^n,

(K1, G, A the tridiagonal pieces of :mod:`beamrig.model.fem`; the second row is
A φ̄ = G w̄).  The matrix is symmetric positive definite (congruent to the mass
plus h² times the potential-energy form) and, with w and φ interleaved node by
node, banded with half-bandwidth 3: it is Cholesky-factorised once, and each
step is three tridiagonal products and two banded triangular solves in one
numba kernel (no allocation).
"""

from __future__ import annotations

import numba
import numpy as np
from scipy.linalg import cholesky_banded

from ..config import Config
from ..errors import NumericsError
from .beam import initial_shape, initial_velocity
from .fem import BeamMatrices, assemble

__all__ = ["M_D", "M_O", "K_D", "K_O", "G_D", "G_U", "G_L", "A_D", "A_O", "R_D", "R_O", "LOAD", "FREE_V",
           "FREE_PHI", "OPS_ROWS", "BANDWIDTH", "ILL_CONDITIONED", "banded_solve_kernel", "free_masks",
           "factor_step_matrix", "band_rows", "fill_ops", "step_operators", "StateViews", "EnergyScheme"]

# rows of the ``ops`` array of both energy steppers (this one and model/plant.py's): tridiagonal
# bands (``_O``/``_U``: entry (i, i+1); ``_L``: (i+1, i)) of M, K1, G, A (the φ stiffness) and
# R (rotary inertia; the ideal beam has none), the load vector e, and 1/0 masks of the
# unknowns that are free (φ(1) = 0; clamped W ≡ 0)
(M_D, M_O, K_D, K_O, G_D, G_U, G_L, A_D, A_O, R_D, R_O, LOAD, FREE_V, FREE_PHI) = range(14)
OPS_ROWS = 14
BANDWIDTH = 3  # interleaved (v̄_0, φ̄_0, v̄_1, φ̄_1, …): node i couples to node i+1 only
#: In model units the shear term (φ − w_x)² and the bending term ε φ_x² of a slender beam
#: cancel to O(ε): the element matrices keep ~16 + log10(ε) digits (6e-11 relative at
#: ε = 1e-6, 2e-10 at 1e-7, 1e-6 at 1e-10 against the dense reference step).
ILL_CONDITIONED = ("model.eps: {eps:.3g} (or model.base_mass, control.c0, control.c1) is too extreme "
                   "for {what} in double precision: the shear and bending terms cancel to ~1e-16/eps")


@numba.njit(cache=True)
def banded_solve_kernel(chol, rhs):
    """rhs ← (L Lᵀ)⁻¹ rhs for the banded factor ``chol`` (reciprocal diagonal, see below)."""
    m = rhs.size
    for j in range(m):  # L y = rhs
        acc = rhs[j]
        for k in range(1, min(j, BANDWIDTH) + 1):
            acc -= chol[k, j - k] * rhs[j - k]
        rhs[j] = acc * chol[0, j]
    for j in range(m - 1, -1, -1):  # Lᵀ x = y
        acc = rhs[j]
        for k in range(1, min(m - 1 - j, BANDWIDTH) + 1):
            acc -= chol[k, j] * rhs[j + k]
        rhs[j] = acc * chol[0, j]


@numba.njit(cache=True)
def _midpoint_step(ops, chol, z, force, h, rhs, out):
    """out = one midpoint step of z = (w, v) under ``force``; ``rhs`` (2N) is scratch.

    ``chol`` is the lower banded Cholesky factor in LAPACK layout,
    chol[k, j] = L[j + k, j], except chol[0, j] = 1/L[j, j] (a multiply in the
    solves' dependency chain instead of a divide).
    """
    n = ops.shape[1]
    for i in range(n):
        mv = ops[M_D, i] * z[n + i]
        kw = ops[K_D, i] * z[i]
        gw = ops[G_D, i] * z[i]
        if i > 0:
            mv += ops[M_O, i - 1] * z[n + i - 1]
            kw += ops[K_O, i - 1] * z[i - 1]
            gw += ops[G_L, i - 1] * z[i - 1]
        if i < n - 1:
            mv += ops[M_O, i] * z[n + i + 1]
            kw += ops[K_O, i] * z[i + 1]
            gw += ops[G_U, i] * z[i + 1]
        rhs[2 * i] = ops[FREE_V, i] * (mv - h * kw + h * ops[LOAD, i] * force)
        rhs[2 * i + 1] = ops[FREE_PHI, i] * gw
    banded_solve_kernel(chol, rhs)
    for i in range(n):
        v_mid = rhs[2 * i]
        out[i] = z[i] + 2.0 * h * v_mid
        out[n + i] = 2.0 * v_mid - z[n + i]


def free_masks(n: int, clamped: bool) -> tuple[np.ndarray, np.ndarray]:
    """1/0 masks of the free v̄ and φ̄ unknowns: φ(1) = 0 always, W ≡ 0 when ``clamped``."""
    free_v, free_phi = np.ones(n), np.ones(n)
    free_phi[-1] = 0.0  # φ(1) = 0 is essential
    if clamped:
        free_v[-1] = 0.0
    return free_v, free_phi


def band_rows(matrix: np.ndarray) -> np.ndarray:
    """The lower bands of ``matrix`` in LAPACK layout (row k: the k-th subdiagonal)."""
    bands = np.zeros((BANDWIDTH + 1, matrix.shape[0]))
    for k in range(BANDWIDTH + 1):
        bands[k, : matrix.shape[0] - k] = np.diagonal(matrix, -k)
    return bands


def factor_step_matrix(s_vv: np.ndarray, g: np.ndarray, s_pp: np.ndarray, h: float, free_v: np.ndarray,
                       free_phi: np.ndarray, *, what: str, eps: float) -> np.ndarray:
    """The lower banded Cholesky factor of both steppers' matrix [[S_vv, −hGᵀ], [−hG, S_φφ]].

    w and φ interleave node by node (half-bandwidth 3); fixed unknowns (the masks) get
    identity rows.  NumericsError (:data:`ILL_CONDITIONED`, naming ``what``) when it is not
    positive definite in double precision.
    """
    n = free_v.size
    big = np.zeros((2 * n, 2 * n))
    v, p = slice(0, 2 * n, 2), slice(1, 2 * n, 2)
    big[v, v] = s_vv
    big[v, p] = -h * g.T
    big[p, v] = -h * g
    big[p, p] = s_pp
    mask = np.empty(2 * n)
    mask[v], mask[p] = free_v, free_phi
    big *= np.outer(mask, mask)
    big[np.diag_indices(2 * n)] += 1.0 - mask  # fixed unknowns: identity rows
    try:
        return cholesky_banded(band_rows(big), lower=True)
    except np.linalg.LinAlgError as exc:
        raise NumericsError(ILL_CONDITIONED.format(what=what, eps=eps)) from exc


def fill_ops(ops: np.ndarray, tridiagonals: dict[int, np.ndarray], g: np.ndarray, free_v: np.ndarray,
             free_phi: np.ndarray, clamped: bool) -> np.ndarray:
    """``ops`` with the bands of ``{diagonal row: symmetric tridiagonal matrix}`` (its ``_O`` row
    next), G's three bands, the load e (none on a clamped base) and the masks."""
    for row, matrix in tridiagonals.items():
        ops[row], ops[row + 1, :-1] = np.diagonal(matrix), np.diagonal(matrix, 1)
    ops[G_D], ops[G_U, :-1], ops[G_L, :-1] = np.diagonal(g), np.diagonal(g, 1), np.diagonal(g, -1)
    ops[LOAD, -1] = 0.0 if clamped else 1.0
    ops[FREE_V], ops[FREE_PHI] = free_v, free_phi
    return ops


def step_operators(mats: BeamMatrices, dt: float, *, c0: float = 0.0, c1: float = 0.0,
                   clamped: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """``(ops, chol)`` for ``M ẅ + (K + c0 e eᵀ) w + c1 e eᵀ ẇ = e U`` stepped by Δt.

    With ``clamped`` the base node's unknown is fixed (W ≡ 0) and the law's gains
    are ignored.  The factorisation is O(N) (banded); the dense assembly below
    is O(N²) memory once at start-up, not per step.
    """
    n = mats.x.size
    h = 0.5 * dt
    kc = mats.k1.copy()
    d = np.zeros(n)
    if not clamped:
        kc[-1, -1] += c0
        d[-1] = c1
    free_v, free_phi = free_masks(n, clamped)
    a_phi = np.zeros((n, n))
    a_phi[:-1, :-1] = mats.phi_stiffness
    g = mats.coupling
    s_vv = mats.mass + np.diag(h * d) + h * h * kc
    chol = factor_step_matrix(s_vv, g, a_phi, h, free_v, free_phi, what="the energy scheme's step matrix",
                              eps=mats.eps)
    chol[0] = 1.0 / chol[0]  # the kernel multiplies by the reciprocal diagonal
    ops = fill_ops(np.zeros((OPS_ROWS, n)), {M_D: mats.mass, K_D: kc}, g, free_v, free_phi, clamped)
    return ops, np.ascontiguousarray(chol)


class StateViews:
    """w, w_t and their end values of a state vector z = [w (n), w_t (n), …] after ``n`` steps
    of ``dt``; shared by :class:`EnergyScheme` and :class:`~beamrig.model.plant.NonIdealPlant`
    (which add φ(0) their own way)."""

    _z: np.ndarray
    _n: int
    n: int
    dt: float

    @property
    def t(self) -> float:
        return self.n * self.dt

    @property
    def w(self) -> np.ndarray:
        return self._z[: self._n]

    @property
    def wt(self) -> np.ndarray:
        return self._z[self._n: 2 * self._n]

    @property
    def base_position(self) -> float:
        return float(self._z[self._n - 1])

    @property
    def base_velocity(self) -> float:
        return float(self._z[2 * self._n - 1])

    @property
    def tip_displacement(self) -> float:
        return float(self._z[0])

    @property
    def tip_velocity(self) -> float:
        return float(self._z[self._n])


class EnergyScheme(StateViews):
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
        self._free = step_operators(self.matrices, self.dt, clamped=clamped)
        self._c0, self._c1 = cfg.control.c0, cfg.control.c1
        self._law = step_operators(self.matrices, self.dt, c0=self._c0, c1=self._c1, clamped=clamped)
        self._h = 0.5 * self.dt
        self._rhs = np.zeros(2 * n)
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
    def tip_rotation(self) -> float:
        """φ(0) from the element solution of εφ_xx − φ + w_x = 0."""
        return float(self._phi0_row @ self._z[: self._n])

    def storage(self) -> float:
        """Discrete storage function V_h of the current state."""
        w, wt = self.w, self.wt
        m = self.matrices
        return float(0.5 * wt @ m.mass @ wt + 0.5 * w @ m.stiffness @ w)

    def step(self, force: float) -> None:
        """Advance one Δt with the base force held at ``force`` over the step."""
        self.last_force = float(force)
        ops, chol = self._free
        _midpoint_step(ops, chol, self._z, self.last_force, self._h, self._rhs, self._next)
        self._z, self._next = self._next, self._z
        self.n += 1

    def step_collocated(self, c0: float, c1: float, limit: float) -> float:
        """Advance one Δt under U = −c0 W − c1 W_t at the midpoint, saturated at ±limit.

        The unsaturated law is implicit (dissipation identity exact); when its
        midpoint force would exceed the limit, the step is redone with U = ±limit.
        Returns the force applied over the step.
        """
        if (c0, c1) != (self._c0, self._c1):
            raise ValueError("step_collocated gains differ from the config's control gains")
        w_old, v_old = self.base_position, self.base_velocity
        ops, chol = self._law
        _midpoint_step(ops, chol, self._z, 0.0, self._h, self._rhs, self._next)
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
