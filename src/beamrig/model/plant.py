r"""The non-ideal plant: the energy scheme with rotary inertia, a tip mass, damping, stage friction and a drive.

Used whenever ``cfg.plant`` sets a beam or drive key (:func:`make_plant`); the controller's
model stays ``model:``.  Unknowns per node: w, v = w_t, φ and ψ = φ_t.  Energy

.. math::

    E = \tfrac12 v^T M v + \tfrac12 \psi^T R \psi
        + \tfrac12\bigl(w^T K_1 w - 2\varphi^T G w + \varphi^T A \varphi\bigr),
    \qquad M = \varepsilon M_1 + m e_N e_N^T + m_{tip} e_1 e_1^T,\quad R = \mu M_1,

(K1, G, A = εK1 + P the tridiagonal pieces of :mod:`beamrig.model.fem`).  Forces: the
drive's mean force F̄ and the law (when stepped implicitly) at the base; Kelvin–Voigt
damping η (the potential's gradient at the rates); modal damping D = U C Uᵀ (C = 2ζω
of the clamped-base modes, acting on the velocity relative to the base); friction
−c_v V − F_c tanh(V/v_s) at the base.  Implicit midpoint with h = Δt/2, unknowns the
midpoint velocity v̄ and ξ = (h + η) ψ̄:

.. math::

    \begin{pmatrix} M + h(h+\eta)K_1 + h^2 c_0 ee^T + h(c_1 + c_v) ee^T + hD & -hG^T\\
                    -hG & R/(h+\eta)^2 + hA/(h+\eta)\end{pmatrix}
    \begin{pmatrix}\bar v\\ \xi\end{pmatrix} =
    \begin{pmatrix} Mv^n - hK_1w^n + hG^T\varphi^n - hc_0 e W^n + he(\bar F + F_f)\\
                    (R\psi^n - hA\varphi^n + hGw^n)/(h+\eta)\end{pmatrix}

Symmetric positive definite and banded (half-bandwidth 3, w and φ interleaved) for
every μ ≥ 0 (μ = 0: the φ row is the constraint Aφ̄ = Gw̄, kept exactly because it is
linear); D is a rank-r term, applied by Woodbury with precomputed S⁻¹U.  Friction is
the only nonlinearity and acts on the base velocity alone: with g = (S⁻¹e)_base the
base's midpoint velocity solves the scalar equation V̄ = y − h g F_c tanh(V̄/v_s)
(strictly monotone: one root, safeguarded Newton), then x = y − hF_c tanh(V̄/v_s) S⁻¹e.

Each step satisfies, to round-off (``docs/plant-model.md``),

.. math::

    E^{n+1} - E^n = \underbrace{\Delta t\,(\bar F + U_{law})\bar V}_{\text{work}}
     - \underbrace{\Delta t\,[\eta\,Q(\bar v, \bar\psi) + \bar v^T D \bar v]}_{\text{damping}}
     - \underbrace{\Delta t\,\bar V (c_v\bar V + F_c\tanh(\bar V/v_s))}_{\text{friction}},

Q the potential form; :attr:`NonIdealPlant.terms` holds the four numbers of the
last step (work, damping, friction, E^{n+1}).
"""

from __future__ import annotations

import numba
import numpy as np
from scipy.linalg import cho_solve_banded

from ..config import Config
from ..units import mass_from_si
from .actuator import D_ACTIVE, D_MEAN, Drive, drive_mean_kernel
from .beam import initial_shape, initial_velocity
from .energy_scheme import (A_D, A_O, FREE_PHI, FREE_V, G_D, G_L, G_U, K_D, K_O, LOAD, M_D, M_O, OPS_ROWS,
                            R_D, R_O, StateViews, banded_solve_kernel, factor_step_matrix, fill_ops,
                            free_masks)
from .fem import BeamMatrices, assemble

__all__ = ["P_H", "P_CP", "P_ETA", "P_C0", "P_C1", "P_CV", "P_FC", "P_VS", "P_ENERGY", "P_TERMS",
           "NEWTON_ITERATIONS", "plant_matrices", "tip_mass", "modal_damping", "NonIdealPlant"]

#: ``par`` entries of the kernel (its ``ops`` rows are :mod:`.energy_scheme`'s, shared)
(P_H, P_CP, P_ETA, P_C0, P_C1, P_CV, P_FC, P_VS, P_ENERGY, P_TERMS) = range(10)
NEWTON_ITERATIONS = 60


@numba.njit(cache=True)
def _plant_step(ops, chol, vec, modal, par, drive, z, out, command):
    """One midpoint step of z = (w, v, φ, ψ) (4N) into ``out`` with ``command`` given to the drive.

    ``drive``: the drive's state (:mod:`beamrig.model.actuator`), advanced here; its mean
    force over the step is the load (``command`` itself when the drive is ideal).

    ``chol``: banded Cholesky factor with reciprocal diagonal (as in energy_scheme);
    ``vec``: rows S⁻¹e and scratch (2 × 2N); ``modal`` (r × (3N + 2)): the modal damping's
    Woodbury pieces, columns Ũᵀ (N), (S⁻¹Ũ·cap)ᵀ (2N), c, scratch (r = 0: none);
    ``par``: the parameters (P_*) then the terms (work, damping loss, friction loss,
    E^{n+1}) from :data:`P_TERMS`; E only when par[P_ENERGY].  Few arguments: each
    costs the call ~60 ns.
    Tridiagonal products index i−1 and min(i+1, N−1) without branches: the off-diagonal
    rows are 0 in their last entry, which is also what index −1 reads at i = 0.
    """
    n = ops.shape[1]
    h, cp, eta, c0, c1 = par[P_H], par[P_CP], par[P_ETA], par[P_C0], par[P_C1]
    cv, fc, vs = par[P_CV], par[P_FC], par[P_VS]
    wo, vo, po, so = 0, n, 2 * n, 3 * n  # offsets of w, v, φ, ψ in z
    col, rhs = vec[0], vec[1]
    force = drive_mean_kernel(drive, command) if drive[D_ACTIVE] != 0.0 else command
    drive[D_MEAN] = force
    mc, mt = 3 * n, 3 * n + 1  # modal: c, scratch columns
    for i in range(n):
        a, b = i - 1 if i > 0 else n - 1, i + 1 if i < n - 1 else n - 1
        gtp = ops[G_D, i] * z[po + i] + ops[G_U, a] * z[po + a] + ops[G_L, i] * z[po + b]
        gw = ops[G_D, i] * z[wo + i] + ops[G_L, a] * z[wo + a] + ops[G_U, i] * z[wo + b]
        mv = ops[M_D, i] * z[vo + i] + ops[M_O, a] * z[vo + a] + ops[M_O, i] * z[vo + b]
        kw = ops[K_D, i] * z[wo + i] + ops[K_O, a] * z[wo + a] + ops[K_O, i] * z[wo + b]
        rpsi = ops[R_D, i] * z[so + i] + ops[R_O, a] * z[so + a] + ops[R_O, i] * z[so + b]
        aphi = ops[A_D, i] * z[po + i] + ops[A_O, a] * z[po + a] + ops[A_O, i] * z[po + b]
        rhs[2 * i] = ops[FREE_V, i] * (mv - h * kw + h * gtp + h * ops[LOAD, i] * force)
        rhs[2 * i + 1] = ops[FREE_PHI, i] * (rpsi - h * aphi + h * gw) * cp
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
            kv = ops[K_D, i] * vi + ops[K_O, a] * rhs[2 * a] + ops[K_O, i] * rhs[2 * b]
            gv = ops[G_D, i] * vi + ops[G_L, a] * rhs[2 * a] + ops[G_U, i] * rhs[2 * b]
            ap = (ops[A_D, i] * rhs[2 * i + 1] + ops[A_O, a] * rhs[2 * a + 1] + ops[A_O, i] * rhs[2 * b + 1]) * cp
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
    """E of the state z (module docstring)."""
    wo, vo, po, so = 0, n, 2 * n, 3 * n
    e = 0.0
    for i in range(n):
        a, b = i - 1 if i > 0 else n - 1, i + 1 if i < n - 1 else n - 1
        mv = ops[M_D, i] * z[vo + i] + ops[M_O, a] * z[vo + a] + ops[M_O, i] * z[vo + b]
        rpsi = ops[R_D, i] * z[so + i] + ops[R_O, a] * z[so + a] + ops[R_O, i] * z[so + b]
        kw = ops[K_D, i] * z[wo + i] + ops[K_O, a] * z[wo + a] + ops[K_O, i] * z[wo + b]
        gw = ops[G_D, i] * z[wo + i] + ops[G_L, a] * z[wo + a] + ops[G_U, i] * z[wo + b]
        aphi = ops[A_D, i] * z[po + i] + ops[A_O, a] * z[po + a] + ops[A_O, i] * z[po + b]
        e += z[vo + i] * mv + z[so + i] * rpsi + z[wo + i] * kw - 2.0 * z[po + i] * gw + z[po + i] * aphi
    return 0.5 * e


def plant_matrices(cfg: Config) -> tuple[BeamMatrices, np.ndarray, np.ndarray]:
    """(beam matrices with the tip mass in M, R = μM1 on the free φ, M1) of the plant."""
    mats = assemble(cfg.model.eps, cfg.model.base_mass, cfg.nodes)
    n = cfg.nodes
    p = cfg.plant
    mass = mats.mass.copy()
    mass[0, 0] += tip_mass(cfg)
    m1 = mats.mass.copy()
    m1[-1, -1] -= cfg.model.base_mass
    m1 /= cfg.model.eps
    rot = np.zeros((n, n))
    rot[:-1, :-1] = p.rotary_inertia * m1[:-1, :-1]
    return BeamMatrices(eps=mats.eps, x=mats.x, mass=mass, stiffness=mats.stiffness,
                        phi_of_w=mats.phi_of_w, k1=mats.k1, coupling=mats.coupling,
                        phi_stiffness=mats.phi_stiffness), rot, m1


def tip_mass(cfg: Config) -> float:
    """The plant's tip mass in model units (``plant.tip_mass`` or ``plant.tip_mass_kg``)."""
    p = cfg.plant
    if p.tip_mass is not None:
        return p.tip_mass
    if p.tip_mass_kg is not None:
        return mass_from_si(p.tip_mass_kg, cfg.model.physical)
    return 0.0


def modal_damping(cfg: Config, mats: BeamMatrices, eta: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """(U, c): D = U diag(c) Uᵀ, c = 2ζω of the plant's clamped-base modes (w part, φ eliminated).

    U = Tᵀ M Φ with T v = v − V·1 (relative to the base), Φ mass-normalised on nodes 0…N−2.
    """
    zeta = cfg.plant.damping.modal_ratio
    n = mats.x.size
    if zeta == 0.0:
        return np.zeros((n, 0)), np.zeros(0)
    k, mm = mats.stiffness[:-1, :-1], mats.mass[:-1, :-1]
    chol = np.linalg.cholesky(mm)
    inv = np.linalg.inv(chol)
    omega2, vecs = np.linalg.eigh(inv @ k @ inv.T)
    phi = np.zeros((n, n - 1))
    phi[:-1] = inv.T @ vecs  # Φᵀ M Φ = I on the free nodes
    u = mats.mass @ phi
    u[-1] = -u[:-1].sum(axis=0)  # Tᵀ = I − e_N 1ᵀ: row N of MΦ − Σ_i (MΦ)_i
    return u, 2.0 * zeta * np.sqrt(np.clip(omega2, 0.0, None))


class NonIdealPlant(StateViews):
    """The energy scheme with ``cfg.plant``'s beam and drive effects, stepped one Δt at a time.

    Same interface as :class:`beamrig.model.energy_scheme.EnergyScheme` (the plant node and
    the offline loop drive both); ``step(force)`` takes the *commanded* force, which the
    drive (:class:`beamrig.model.actuator.Drive`) quantises, delays and lags.
    """

    scheme = "energy"

    def __init__(self, cfg: Config, base: str | None = None) -> None:
        self.base = base or cfg.sim.base
        self.dt = cfg.time.dt
        self.dx = cfg.grid.dx
        p = cfg.plant
        scale = cfg.scaling
        n = self._n = cfg.nodes
        self.matrices, self._rot, _ = plant_matrices(cfg)
        self.x = self.matrices.x
        self._eta = scale.time_from_si(p.damping.kelvin_voigt)
        self._cv = scale.damping_from_si(p.friction.viscous_Ns_per_m)
        self._fc = scale.force_from_si(p.friction.coulomb_N)
        self._vs = scale.velocity_from_si(p.friction.regularisation_m_per_s)
        a = p.actuator
        tau = None if a.bandwidth_hz is None else scale.time_constant_from_bandwidth(a.bandwidth_hz)
        self.actuator = Drive(self.dt, tau, scale.time_from_si(a.delay_s),
                              scale.force_from_si(a.force_resolution))
        self._idle = Drive(self.dt, None, 0.0, 0.0).state  # a clamped base and the implicit law
        self._modal = modal_damping(cfg, self.matrices)
        clamped = self.base == "clamped"
        self._c0, self._c1 = cfg.control.c0, cfg.control.c1
        self._free = self._operators(0.0, 0.0, clamped)
        # the law is implicit at the midpoint (exact dissipation) only with an ideal drive
        self._law = self._operators(self._c0, self._c1, clamped) if self.actuator.ideal else None
        z = np.zeros(4 * n)
        z[:n] = initial_shape(self.x, cfg.initial.shape_amplitude)
        z[n:2 * n] = initial_velocity(cfg, self.x)
        if clamped:
            z[n - 1] = z[2 * n - 1] = 0.0
        z[2 * n:3 * n] = self.matrices.phi_of_w @ z[:n]  # the static rotation of the shape
        z[3 * n:] = self.matrices.phi_of_w @ z[n:2 * n]
        self._z, self._next = z, np.zeros(4 * n)
        self._terms = np.array([0.0, 0.0, 0.0, self.storage()])
        self.track_energy = False  #: compute E^{n+1} in every step (the offline loop sets it)
        self.n = 0
        self.last_force = 0.0  #: the drive's mean force over the last step
        self.last_command = 0.0

    def _operators(self, c0: float, c1: float, clamped: bool):
        mats, n, h, eta = self.matrices, self._n, 0.5 * self.dt, self._eta
        cp = 1.0 / (h + eta)
        d = np.zeros(n)
        if not clamped:
            d[-1] = c1 + self._cv
        free_v, free_phi = free_masks(n, clamped)
        a_phi = np.zeros((n, n))
        a_phi[:-1, :-1] = mats.phi_stiffness
        g = mats.coupling
        s_vv = mats.mass + np.diag(h * d) + h * (h + eta) * mats.k1
        s_vv[-1, -1] += h * h * (0.0 if clamped else c0)
        u, cm = self._modal
        if clamped:
            u = u.copy()
            u[-1] = 0.0
        chol = factor_step_matrix(s_vv, g, self._rot * cp * cp + h * cp * a_phi, h, free_v, free_phi,
                                  what="the plant's step matrix", eps=mats.eps)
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
        chol[0] = 1.0 / chol[0]
        ops = fill_ops(np.zeros((OPS_ROWS, n)), {M_D: mats.mass, K_D: mats.k1, A_D: a_phi, R_D: self._rot},
                       g, free_v, free_phi, clamped)
        par = np.zeros(P_TERMS + 4)
        par[:P_TERMS] = h, cp, eta, c0, c1, self._cv, self._fc, self._vs, 0.0
        vec = np.zeros((2, 2 * n))
        vec[0] = col
        modal = np.zeros((cm.size, 3 * n + 2))
        modal[:, :n] = u.T * free_v
        modal[:, n:3 * n] = wy.T
        modal[:, 3 * n] = cm
        return ops, chol, vec, modal, par

    # ------------------------------------------------------------------ state

    @property
    def phi(self) -> np.ndarray:
        return self._z[2 * self._n: 3 * self._n]

    @property
    def tip_rotation(self) -> float:
        return float(self._z[2 * self._n])

    @property
    def drive_force(self) -> float:
        """The drive's force F at the current time (after its lag)."""
        return self.actuator.force

    def storage(self) -> float:
        """The plant's energy E (kinetic incl. rotary and tip mass, shear and bending)."""
        return float(_energy(self._free[0], self._z, self._n))

    # ------------------------------------------------------------------ stepping

    @property
    def terms(self) -> np.ndarray:
        """The last step's work, damping loss, friction loss and E^{n+1} (E: with ``track_energy``)."""
        return self._terms

    def _advance(self, operators, command: float, drive: np.ndarray) -> None:
        ops, chol, vec, modal, par = operators
        par[P_ENERGY] = 1.0 if self.track_energy else 0.0
        _plant_step(ops, chol, vec, modal, par, drive, self._z, self._next, command)
        self._terms = par[P_TERMS:]
        self._z, self._next = self._next, self._z
        self.n += 1

    def step(self, force: float) -> None:
        """Advance one Δt with ``force`` commanded (held) over the step."""
        self.last_command = force
        drive = self._idle if self.base == "clamped" else self.actuator.state
        self._advance(self._free, force, drive)
        self.last_force = float(drive[D_MEAN]) if self.base != "clamped" else 0.0

    def step_collocated(self, c0: float, c1: float, limit: float) -> float:
        """U = −c0 W − c1 W_t: implicit at the midpoint with an ideal drive, else sampled and held.

        A drive with lag, delay or quantisation sits between the law and the beam, so the
        law is evaluated on the state at the start of the step, as a digital controller does.
        """
        if (c0, c1) != (self._c0, self._c1):
            raise ValueError("step_collocated gains differ from the config's control gains")
        if self._law is None or self.base == "clamped":
            u = 0.0 if self.base == "clamped" else -c0 * self.base_position - c1 * self.base_velocity
            u = min(max(u, -limit), limit)
            self.step(u)
            return u
        w_old, v_old = self.base_position, self.base_velocity
        saved = self._z.copy()
        self._advance(self._law, 0.0, self._idle)
        u = -c0 * 0.5 * (w_old + self.base_position) - c1 * 0.5 * (v_old + self.base_velocity)
        if abs(u) <= limit:
            self.last_force = self.last_command = u
            return u
        self._z[:] = saved  # redo the step with the saturated force
        self.n -= 1
        self.step(limit if u > 0 else -limit)
        return self.last_force
