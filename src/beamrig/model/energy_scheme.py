r"""Structure-preserving plant: P1 elements (w–φ form) with implicit-midpoint stepping; the one energy stepper.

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

One stepper, :class:`EnergyScheme`, and one kernel, ``_energy_step``: the non-ideal plant
(:class:`beamrig.model.plant.NonIdealPlant`: rotary inertia R = μM1, a tip mass in M,
Kelvin–Voigt damping η, modal damping D, friction c_v, F_c, a drive between command and
force) is this stepper with its :class:`Effects` switched on; the ideal beam has them all
off (R = 0, η = 0, D = 0, no friction, an ideal drive, no tip mass).

Cost per step is O(N): φ is kept as an unknown instead of being eliminated (the
eliminated stiffness K is dense).  The state is z = (w, v, φ, ψ) (4N; ψ = φ_t), the
unknowns the midpoint velocity v̄ and ξ = (h + η) ψ̄, h = Δt/2, and with
:math:`K_c = K_1 + c_0 e e^T`, :math:`c = c_1 + c_v`

.. math::

    \begin{pmatrix} M + h(h+\eta)K_1 + h^2 c_0 ee^T + h c\, ee^T + hD & -hG^T\\
                    -hG & R/(h+\eta)^2 + hA/(h+\eta)\end{pmatrix}
    \begin{pmatrix}\bar v\\ \xi\end{pmatrix} =
    \begin{pmatrix} Mv^n - hK_c w^n + hG^T\varphi^n + he(\bar F + F_f)\\
                    (R\psi^n - hA\varphi^n + hGw^n)/(h+\eta)\end{pmatrix},

:math:`w^{n+1} = w^n + \Delta t\,\bar v`, :math:`v^{n+1} = 2\bar v - v^n`,
:math:`\varphi^{n+1} = \varphi^n + \Delta t\,\bar\psi`, :math:`\psi^{n+1} = 2\bar\psi - \psi^n`
(K1, G, A the tridiagonal pieces of :mod:`beamrig.model.fem`; F̄ the drive's mean
force, F_f friction, both zero-cost when off).  The matrix is symmetric positive
definite and, with w and φ interleaved node by node, banded with half-bandwidth 3: it
is Cholesky-factorised once, and each step is tridiagonal products and two banded
triangular solves in one numba kernel (no allocation).  D is a rank-r term, applied by
Woodbury with precomputed S⁻¹U.  Friction is the only nonlinearity and acts on the base
velocity alone: with g = (S⁻¹e)_base the base's midpoint velocity solves the scalar
equation V̄ = y − h g F_c tanh(V̄/v_s) (strictly monotone: one root, safeguarded Newton),
then x = y − hF_c tanh(V̄/v_s) S⁻¹e.

The ideal case (R = 0, η = 0): ξ = φ̄ − φⁿ and the second row is the constraint
A φ̄ = G w̄ (no rotary inertia: φ follows w), kept exactly because it is linear; so
φⁿ = A⁻¹G wⁿ at every level when it holds initially (φ⁰ = ``phi_of_w`` w⁰; 7e-15 off
after 4000 paper steps), ``tip_rotation`` is the element solution's φ(0), and the
energy E = ½vᵀMv + ½(wᵀK1w − 2φᵀGw + φᵀAφ) (:meth:`EnergyScheme.storage`) is V_h
to round-off (2e-14 of ½vᵀMv + ½wᵀK1w).  ψ is not physical then: it follows A⁻¹G vⁿ
only to the solve's round-off over h (1e-8 relative after 4000 paper steps), and
nothing reads it (the kernel skips R ψ when R = 0, ½ψᵀRψ is 0).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from scipy.linalg import cho_solve_banded, cholesky_banded

from ..config import Config
from ..errors import NumericsError
from .actuator import D_ACTIVE, D_MEAN, Drive, drive_mean_kernel
from .beam import initial_shape, initial_velocity
from .fem import BeamMatrices, assemble

__all__ = ["M_D", "M_O", "K_D", "K_O", "G_D", "G_U", "G_L", "A_D", "A_O", "R_D", "R_O", "LOAD", "FREE_V",
           "FREE_PHI", "OPS_ROWS", "BANDWIDTH", "ILL_CONDITIONED", "banded_solve_kernel", "free_masks",
           "factor_step_matrix", "band_rows", "fill_ops", "P_H", "P_CP", "P_ETA", "P_C0", "P_C1", "P_CV", "P_FC",
           "P_VS", "P_ENERGY", "P_ROTARY", "P_TERMS", "NEWTON_ITERATIONS", "Effects", "step_operators",
           "EnergyScheme"]

# rows of the ``ops`` array of the stepper: tridiagonal
# bands (``_O``/``_U``: entry (i, i+1); ``_L``: (i+1, i)) of M, K1, G, A (the φ stiffness) and
# R (rotary inertia; the ideal beam has none), the load vector e, and 1/0 masks of the
# unknowns that are free (φ(1) = 0; clamped W ≡ 0)
(M_D, M_O, K_D, K_O, G_D, G_U, G_L, A_D, A_O, R_D, R_O, LOAD, FREE_V, FREE_PHI) = range(14)
OPS_ROWS = 14
#: ``par`` entries of the kernel: step, 1/(h + η), η, the law's gains, friction (c_v, F_c, v_s),
#: flags (compute E^{n+1}; R ≠ 0), then the terms of the last step from P_TERMS on
(P_H, P_CP, P_ETA, P_C0, P_C1, P_CV, P_FC, P_VS, P_ENERGY, P_ROTARY, P_TERMS) = range(11)
NEWTON_ITERATIONS = 60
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
def _band(ops, diag, left, right, x, offset, stride, i, a, b):
    """Entry i of the tridiagonal product with bands ``ops[diag]``, ``ops[left]`` (entry (i, i−1),
    read at a = i − 1) and ``ops[right]`` (entry (i, i+1)) on x[offset + stride·j]."""
    return (ops[diag, i] * x[offset + stride * i] + ops[left, a] * x[offset + stride * a]
            + ops[right, i] * x[offset + stride * b])


@numba.njit(cache=True, inline="always")
def _products(ops, z, n, i):
    """Entry i of Mv, K1w, Gw, Gᵀφ and Aφ for the state z = (w, v, φ, ψ): what the step and E read."""
    a, b = i - 1 if i > 0 else n - 1, i + 1 if i < n - 1 else n - 1
    return (_band(ops, M_D, M_O, M_O, z, n, 1, i, a, b), _band(ops, K_D, K_O, K_O, z, 0, 1, i, a, b),
            _band(ops, G_D, G_L, G_U, z, 0, 1, i, a, b), _band(ops, G_D, G_U, G_L, z, 2 * n, 1, i, a, b),
            _band(ops, A_D, A_O, A_O, z, 2 * n, 1, i, a, b))


@numba.njit(cache=True)
def _energy_step(ops, chol, vec, modal, par, drive, z, out, command):
    """One midpoint step of z = (w, v, φ, ψ) (4N) into ``out`` with ``command`` given to the drive.

    ``drive``: the drive's state (:mod:`beamrig.model.actuator`), advanced here; its mean
    force over the step is the load (``command`` itself when the drive is ideal).

    ``chol``: the lower banded Cholesky factor in LAPACK layout, chol[k, j] = L[j + k, j],
    except chol[0, j] = 1/L[j, j] (a multiply in the solves' dependency chain instead of a
    divide); ``vec``: rows S⁻¹e and scratch (2 × 2N); ``modal`` (r × (3N + 2)): the modal
    damping's Woodbury pieces, columns Ũᵀ (N), (S⁻¹Ũ·cap)ᵀ (2N), c, scratch (r = 0: none);
    ``par``: the parameters (P_*) then the terms (work, damping loss, friction loss,
    E^{n+1}) from :data:`P_TERMS`; E only when par[P_ENERGY].  Each effect that is off
    costs a branch (R ψ: par[P_ROTARY] = 0).  Few arguments: each costs the call ~60 ns.
    Tridiagonal products index i−1 and min(i+1, N−1) without branches: the off-diagonal
    rows are 0 in their last entry, which is also what index −1 reads at i = 0.
    """
    n = ops.shape[1]
    h, cp, eta, c0, c1 = par[P_H], par[P_CP], par[P_ETA], par[P_C0], par[P_C1]
    cv, fc, vs = par[P_CV], par[P_FC], par[P_VS]
    rotary = par[P_ROTARY] != 0.0
    wo, vo, po, so = 0, n, 2 * n, 3 * n  # offsets of w, v, φ, ψ in z
    col, rhs = vec[0], vec[1]
    force = drive_mean_kernel(drive, command) if drive[D_ACTIVE] != 0.0 else command
    drive[D_MEAN] = force
    mc, mt = 3 * n, 3 * n + 1  # modal: c, scratch columns
    for i in range(n):
        mv, kw, gw, gtp, aphi = _products(ops, z, n, i)
        rhs[2 * i] = ops[FREE_V, i] * (mv - h * kw + h * gtp + h * ops[LOAD, i] * force)
        if rotary:
            rpsi = _band(ops, R_D, R_O, R_O, z, so, 1, i, i - 1 if i > 0 else n - 1, i + 1 if i < n - 1 else n - 1)
            rhs[2 * i + 1] = ops[FREE_PHI, i] * (rpsi - h * aphi + h * gw) * cp
        else:
            rhs[2 * i + 1] = ops[FREE_PHI, i] * (-h * aphi + h * gw) * cp
    base = 2 * (n - 1)
    rhs[base] -= ops[FREE_V, n - 1] * h * c0 * z[wo + n - 1]
    m = 2 * n
    banded_solve_kernel(chol, rhs)
    r = modal.shape[0]
    if r > 0:  # Woodbury: x = y − wy (Ũᵀ y)
        for k in range(r):
            acc = 0.0
            for i in range(n):
                acc += modal[k, i] * rhs[2 * i]
            modal[k, mt] = acc
        for k in range(r):
            t = modal[k, mt]
            for j in range(m):
                rhs[j] -= modal[k, n + j] * t
    friction = 0.0
    if fc > 0.0:  # scalar Newton on the base's midpoint velocity, bracketed
        y, g = rhs[base], col[base]
        other = y - h * g * fc * np.sign(y)
        lo, hi = min(y, other), max(y, other)
        vb = y
        for _ in range(NEWTON_ITERATIONS):
            t = np.tanh(vb / vs)
            res = vb - y + h * g * fc * t
            if res > 0.0:
                hi = vb
            else:
                lo = vb
            nxt = vb - res / (1.0 + h * g * fc * (1.0 - t * t) / vs)
            if not lo <= nxt <= hi:
                nxt = 0.5 * (lo + hi)
            done = abs(nxt - vb) <= 1e-15 * (abs(vb) + vs)
            vb = nxt
            if done:
                break
        friction = -fc * np.tanh(vb / vs)
        for j in range(m):
            rhs[j] += h * friction * col[j]
    vbar = rhs[base]
    damping = 0.0
    if eta > 0.0:  # η Q(v̄, ψ̄), Q the potential form, ψ̄ = cp ξ
        for i in range(n):
            a, b = i - 1 if i > 0 else n - 1, i + 1 if i < n - 1 else n - 1
            vi, pi = rhs[2 * i], rhs[2 * i + 1] * cp
            kv = _band(ops, K_D, K_O, K_O, rhs, 0, 2, i, a, b)
            gv = _band(ops, G_D, G_L, G_U, rhs, 0, 2, i, a, b)
            ap = _band(ops, A_D, A_O, A_O, rhs, 1, 2, i, a, b) * cp
            damping += vi * kv - 2.0 * pi * gv + pi * ap
        damping *= eta
    for k in range(r):
        acc = 0.0
        for i in range(n):
            acc += modal[k, i] * rhs[2 * i]
        damping += modal[k, mc] * acc * acc
    for i in range(n):
        vm, xi = rhs[2 * i], rhs[2 * i + 1]
        out[wo + i] = z[wo + i] + 2.0 * h * vm
        out[vo + i] = 2.0 * vm - z[vo + i]
        out[po + i] = z[po + i] + 2.0 * h * cp * xi
        out[so + i] = 2.0 * cp * xi - z[so + i]
    load = ops[LOAD, n - 1]
    wbar = z[wo + n - 1] + h * vbar
    par[P_TERMS] = 2.0 * h * load * (force - c0 * wbar - c1 * vbar) * vbar
    par[P_TERMS + 1] = 2.0 * h * damping
    par[P_TERMS + 2] = 2.0 * h * ops[FREE_V, n - 1] * vbar * (cv * vbar - friction)
    if par[P_ENERGY] != 0.0:
        par[P_TERMS + 3] = _energy(ops, out, n)


@numba.njit(cache=True)
def _energy(ops, z, n):
    """E of the state z (module docstring; ½ψᵀRψ is 0 for the ideal beam, R = 0)."""
    wo, vo, po, so = 0, n, 2 * n, 3 * n
    e = 0.0
    for i in range(n):
        mv, kw, gw, _, aphi = _products(ops, z, n, i)
        rpsi = _band(ops, R_D, R_O, R_O, z, so, 1, i, i - 1 if i > 0 else n - 1, i + 1 if i < n - 1 else n - 1)
        e += z[vo + i] * mv + z[so + i] * rpsi + z[wo + i] * kw - 2.0 * z[po + i] * gw + z[po + i] * aphi
    return 0.5 * e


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
    """The lower banded Cholesky factor of the step matrix [[S_vv, −hGᵀ], [−hG, S_φφ]].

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


@dataclass(frozen=True)
class Effects:
    """What the plant adds to the ideal beam, in model units; the defaults: nothing (the ideal scheme)."""

    matrices: BeamMatrices | None = None  #: with a tip mass in M (None: the model's matrices)
    rotary: np.ndarray | None = None  #: R = μ M1 on the free φ, N × N (None: R = 0)
    kelvin_voigt: float = 0.0  #: η
    modal: tuple[np.ndarray, np.ndarray] | None = None  #: (U, c) of D = U diag(c) Uᵀ (None: D = 0)
    viscous: float = 0.0  #: c_v
    coulomb: float = 0.0  #: F_c
    regularisation: float = 1.0  #: v_s of F_c tanh(V/v_s)
    drive: Drive | None = None  #: between command and force (None: ideal)


def step_operators(mats: BeamMatrices, dt: float, *, c0: float = 0.0, c1: float = 0.0, clamped: bool = False,
                   effects: Effects | None = None) -> tuple[np.ndarray, ...]:
    """``(ops, chol, vec, modal, par)`` of :func:`_energy_step` for ``mats`` stepped by Δt under the
    law's gains (stepped implicitly; 0: none) with ``effects``.

    With ``clamped`` the base node's unknown is fixed (W ≡ 0) and the law's gains are
    ignored.  The factorisation is O(N) (banded); the dense assembly below is O(N²) memory
    once at start-up, not per step.
    """
    effects = effects or Effects()
    n, h, eta = mats.x.size, 0.5 * dt, effects.kelvin_voigt
    rot = np.zeros((n, n)) if effects.rotary is None else effects.rotary
    u, cm = effects.modal if effects.modal is not None else (np.zeros((n, 0)), np.zeros(0))
    cp = 1.0 / (h + eta)
    d = np.zeros(n)
    if not clamped:
        d[-1] = c1 + effects.viscous
    free_v, free_phi = free_masks(n, clamped)
    a_phi = np.zeros((n, n))
    a_phi[:-1, :-1] = mats.phi_stiffness
    g = mats.coupling
    s_vv = mats.mass + np.diag(h * d) + h * (h + eta) * mats.k1
    s_vv[-1, -1] += h * h * (0.0 if clamped else c0)
    if clamped:
        u = u.copy()
        u[-1] = 0.0
    chol = factor_step_matrix(s_vv, g, rot * cp * cp + h * cp * a_phi, h, free_v, free_phi,
                              what="the energy scheme's step matrix", eps=mats.eps)
    v = slice(0, 2 * n, 2)
    ut_full = np.zeros((2 * n, cm.size))
    ut_full[v] = u * free_v[:, None]
    if cm.size:
        z = cho_solve_banded((chol, True), ut_full)
        cap = np.linalg.inv(np.diag(1.0 / (h * cm)) + ut_full.T @ z)
        wy = np.ascontiguousarray(z @ cap)
    else:
        wy = np.zeros((2 * n, 0))
    load = np.zeros(2 * n)
    load[2 * (n - 1)] = 0.0 if clamped else 1.0
    col = cho_solve_banded((chol, True), load)
    if cm.size:
        col = col - wy @ (ut_full.T @ col)
    chol = np.ascontiguousarray(chol)
    chol[0] = 1.0 / chol[0]  # the kernel multiplies by the reciprocal diagonal
    ops = fill_ops(np.zeros((OPS_ROWS, n)), {M_D: mats.mass, K_D: mats.k1, A_D: a_phi, R_D: rot},
                   g, free_v, free_phi, clamped)
    par = np.zeros(P_TERMS + 4)
    par[:P_TERMS] = (h, cp, eta, c0, c1, effects.viscous, effects.coulomb, effects.regularisation, 0.0,
                     1.0 if np.any(rot) else 0.0)
    vec = np.zeros((2, 2 * n))
    vec[0] = col
    modal = np.zeros((cm.size, 3 * n + 2))
    modal[:, :n] = u.T * free_v
    modal[:, n:3 * n] = wy.T
    modal[:, 3 * n] = cm
    return ops, chol, vec, modal, par


class EnergyScheme:
    """Energy-conserving plant stepped one Δt at a time; with ``effects``, the non-ideal plant.

    Parameters
    ----------
    cfg : Config
        Validated configuration.
    base : {"controlled", "free", "clamped"}, optional
        Overrides ``cfg.sim.base``.
    effects : Effects, optional
        The plant's effects (:class:`beamrig.model.plant.NonIdealPlant` passes
        ``cfg.plant``'s); the default, none, is the ideal beam of ``model:``.

    ``step(force)`` takes the *commanded* force, which a non-ideal drive quantises, delays
    and lags; ``last_force`` is the drive's mean force over the last step.
    """

    scheme = "energy"

    def __init__(self, cfg: Config, base: str | None = None, *, effects: Effects | None = None) -> None:
        effects = effects or Effects()
        self.base = base or cfg.sim.base
        self.dt = cfg.time.dt
        self.dx = cfg.grid.dx
        n = self._n = cfg.nodes
        self.matrices = (assemble(cfg.model.eps, cfg.model.base_mass, n) if effects.matrices is None
                         else effects.matrices)
        self.x = self.matrices.x
        self.actuator = effects.drive or Drive(self.dt, None, 0.0, 0.0)
        self._idle = Drive(self.dt, None, 0.0, 0.0).state  # a clamped base and the implicit law
        clamped = self.base == "clamped"
        self._c0, self._c1 = cfg.control.c0, cfg.control.c1
        self._free = step_operators(self.matrices, self.dt, clamped=clamped, effects=effects)
        # the law is implicit at the midpoint (exact dissipation) only with an ideal drive
        self._law = (step_operators(self.matrices, self.dt, c0=self._c0, c1=self._c1, clamped=clamped,
                                    effects=effects) if self.actuator.ideal else None)
        z = np.zeros(4 * n)
        z[:n] = initial_shape(self.x, cfg.initial.shape_amplitude)
        z[n:2 * n] = initial_velocity(cfg, self.x)
        if clamped:
            z[n - 1] = z[2 * n - 1] = 0.0
        z[2 * n:3 * n] = self.matrices.phi_of_w @ z[:n]  # the static rotation of the shape
        z[3 * n:] = self.matrices.phi_of_w @ z[n:2 * n]
        self._z, self._next = z, np.zeros(4 * n)
        self._last = np.zeros(P_TERMS + 4)  # the accepted step's par (initially: E only)
        self._last[P_TERMS + 3] = self.storage()
        self._clamped = clamped
        self.n = 0
        self.last_force = 0.0  #: the drive's mean force over the last step
        self.last_command = 0.0

    # ------------------------------------------------------------------ state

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
    def phi(self) -> np.ndarray:
        """The nodal rotations φ (with R = 0 the element solution of εφ_xx − φ + w_x = 0)."""
        return self._z[2 * self._n: 3 * self._n]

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

    @property
    def tip_rotation(self) -> float:
        """φ(0)."""
        return float(self._z[2 * self._n])

    @property
    def drive_force(self) -> float:
        """The drive's force F at the current time (after its lag)."""
        return self.actuator.force

    def storage(self) -> float:
        """The energy E (kinetic incl. rotary and tip mass, shear and bending); V_h for the ideal beam."""
        return float(_energy(self._free[0], self._z, self._n))

    # ------------------------------------------------------------------ stepping

    @property
    def terms(self) -> np.ndarray:
        """The last step's work, damping loss, friction loss and E^{n+1} (E: with ``track_energy``)."""
        return self._last[P_TERMS:]

    @property
    def track_energy(self) -> bool:
        """Compute E^{n+1} in every step (the offline loop sets it; :attr:`terms`)."""
        return bool(self._free[4][P_ENERGY])

    @track_energy.setter
    def track_energy(self, on: bool) -> None:
        for operators in (self._free, self._law):
            if operators is not None:
                operators[4][P_ENERGY] = 1.0 if on else 0.0

    def step(self, force: float) -> None:
        """Advance one Δt with ``force`` commanded (held) over the step."""
        self.last_command = force
        drive = self._idle if self._clamped else self.actuator.state
        ops, chol, vec, modal, par = self._free
        _energy_step(ops, chol, vec, modal, par, drive, self._z, self._next, force)
        self._z, self._next, self._last = self._next, self._z, par
        self.n += 1
        self.last_force = 0.0 if self._clamped else float(drive[D_MEAN])

    def step_collocated(self, c0: float, c1: float, limit: float) -> float:
        """U = −c0 W − c1 W_t: implicit at the midpoint with an ideal drive, else sampled and held.

        Implicit, the dissipation identity is exact; when the midpoint force would exceed the
        limit, the step is redone with U = ±limit.  A drive with lag, delay or quantisation
        sits between the law and the beam, so there the law is evaluated on the state at the
        start of the step, as a digital controller does.  Returns the force applied over the step.
        """
        if (c0, c1) != (self._c0, self._c1):
            raise ValueError("step_collocated gains differ from the config's control gains")
        if self._law is None or self._clamped:
            u = 0.0 if self._clamped else -c0 * self.base_position - c1 * self.base_velocity
            u = min(max(u, -limit), limit)
            self.step(u)
            return u
        z, n = self._z, self._n
        ops, chol, vec, modal, par = self._law
        _energy_step(ops, chol, vec, modal, par, self._idle, z, self._next, 0.0)
        u = float(-c0 * 0.5 * (z[n - 1] + self._next[n - 1]) - c1 * 0.5 * (z[2 * n - 1] + self._next[2 * n - 1]))
        if abs(u) <= limit:
            self._z, self._next, self._last = self._next, z, par
            self.n += 1
            self.last_force = self.last_command = u
            return u
        self.step(limit if u > 0 else -limit)  # redo the step with the saturated force
        return self.last_force
