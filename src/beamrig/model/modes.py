r"""Natural frequencies and closed-loop eigenvalues of the discretised beam.

Both come from the element matrices of :mod:`beamrig.model.fem`:

* clamped base (W ≡ 0): :math:`K\phi = \omega^2 M\phi` on the nodes 0…N−2;
* closed loop: the eigenvalues λ of
  :math:`\begin{pmatrix}0 & I\\ -M^{-1}(K + c_0 e e^T) & -M^{-1} c_1 e e^T\end{pmatrix}`,
  i.e. :math:`M\ddot w + K w = e\,U` under U = −c0 W − c1 W_t.

A rig user reads these to choose the loop rate (the sampled loop must resolve
the modes it controls) and the grid (the modes one trusts are the ones that
have converged).
"""

from __future__ import annotations

import numpy as np

from ..units import MODEL_UNITS, Scaling
from .fem import assemble

__all__ = ["clamped_frequencies", "closed_loop_eigenvalues", "closed_loop_matrix", "DECAY_FRACTION",
           "CONVERGENCE_TOLERANCE", "mode_list", "decay_rates", "damping_ratios", "decay_times",
           "refined_nodes", "converged", "describe", "PADE_ORDER", "pade", "plant_system",
           "plant_eigenvalues", "plant_clamped_frequencies", "spectral_abscissa"]


def clamped_frequencies(eps: float, base_mass: float, nodes: int) -> np.ndarray:
    """Angular natural frequencies ω_k (model units), ascending, with the base clamped."""
    mats = assemble(eps, base_mass, nodes)
    k = mats.stiffness[:-1, :-1]
    m = mats.mass[:-1, :-1]
    chol = np.linalg.cholesky(m)
    inv = np.linalg.inv(chol)
    omega2 = np.linalg.eigvalsh(inv @ k @ inv.T)
    return np.sqrt(np.clip(omega2, 0.0, None))


def closed_loop_matrix(eps: float, base_mass: float, nodes: int, c0: float, c1: float) -> np.ndarray:
    """The closed loop's first-order system matrix A (state: the node displacements, then
    their velocities): the base spring c0 and damper c1 on the last node."""
    mats = assemble(eps, base_mass, nodes)
    n = nodes
    k = mats.stiffness.copy()
    k[-1, -1] += c0
    d = np.zeros((n, n))
    d[-1, -1] = c1
    minv = np.linalg.inv(mats.mass)
    return np.block([[np.zeros((n, n)), np.eye(n)], [-minv @ k, -minv @ d]])


def closed_loop_eigenvalues(eps: float, base_mass: float, nodes: int, c0: float,
                            c1: float) -> np.ndarray:
    """Eigenvalues of the closed loop, sorted by |Im| then Re; conjugate pairs kept."""
    lam = np.linalg.eigvals(closed_loop_matrix(eps, base_mass, nodes, c0, c1))
    return lam[np.lexsort((lam.real, np.abs(lam.imag)))]


#: Decay to this fraction of the initial amplitude defines the decay (settling) time.
DECAY_FRACTION = 0.02
#: A closed-loop mode counts as converged in the grid when its eigenvalue on this grid
#: and on the grid of half the spacing differ by at most this fraction of |λ|.  P1
#: elements converge at second order, so the error on this grid is about 4/3 of that
#: difference: 1 % ≈ a 1.3 % error in frequency and in decay rate relative to |λ|.
CONVERGENCE_TOLERANCE = 0.01


def mode_list(lam: np.ndarray) -> np.ndarray:
    """One eigenvalue per mode: Im λ ≥ 0 (real ones included), by ascending Im λ."""
    upper = lam[lam.imag >= 0.0]
    return upper[np.lexsort((-upper.real, upper.imag))]


def decay_rates(modes: np.ndarray) -> np.ndarray:
    """σ = −Re λ: the amplitude of a mode decays like e^{−σ t}."""
    return -modes.real


def damping_ratios(modes: np.ndarray) -> np.ndarray:
    r"""ζ = −Re λ/|λ| (a real, overdamped eigenvalue gives ζ = 1)."""
    return -modes.real / np.abs(modes)


def decay_times(modes: np.ndarray, fraction: float = DECAY_FRACTION) -> np.ndarray:
    r"""Time to decay to ``fraction`` of the amplitude, :math:`\ln(1/f)/\sigma` (inf if σ ≤ 0)."""
    sigma = decay_rates(modes)
    with np.errstate(divide="ignore"):
        return np.where(sigma > 0, np.log(1.0 / fraction) / np.where(sigma > 0, sigma, 1.0), np.inf)


def refined_nodes(nodes: int) -> int:
    """Nodes of the grid with half the spacing."""
    return 2 * nodes - 1


def converged(eps: float, base_mass: float, nodes: int, c0: float, c1: float,
              modes: np.ndarray | None = None) -> np.ndarray:
    """Per mode of :func:`mode_list`: does it agree with the half-spacing grid (``CONVERGENCE_TOLERANCE``)?"""
    if modes is None:
        modes = mode_list(closed_loop_eigenvalues(eps, base_mass, nodes, c0, c1))
    fine = mode_list(closed_loop_eigenvalues(eps, base_mass, refined_nodes(nodes), c0, c1))
    count = min(modes.size, fine.size)
    ok = np.zeros(modes.size, dtype=bool)
    ok[:count] = np.abs(modes[:count] - fine[:count]) <= CONVERGENCE_TOLERANCE * np.abs(fine[:count])
    return ok


def describe(modes: np.ndarray, scale: Scaling | None = None) -> list[dict]:
    """One row per mode: ``hz`` (damped, Im λ/2π), ``zeta``, ``decay_rate_per_s``, ``decay_time_s``.

    ``scale``: the run's :class:`beamrig.units.Scaling` (``cfg.scaling``); None gives model
    units.  ``decay_time_s`` is the 2 % time (None if not decaying).
    """
    scale = MODEL_UNITS if scale is None else scale
    zeta, sigma, times = damping_ratios(modes), decay_rates(modes), decay_times(modes)
    return [{"hz": float(scale.frequency_to_hz(z.imag)), "zeta": float(zt),
             "decay_rate_per_s": float(scale.rate_to_si(s)),
             "decay_time_s": float(scale.time_to_si(t)) if np.isfinite(t) else None}
            for z, zt, s, t in zip(modes, zeta, sigma, times)]


# ---------------------------------------------------------------- the plant (``plant:`` block)

#: Order of the Padé approximant e^{-sd} ≈ P(−sd)/P(sd) that puts a delay into the plant's
#: linear model (its phase is within 1 % of the exact −ωd for ωd ≲ 4.5).
PADE_ORDER = 4


def pade(delay: float, order: int = PADE_ORDER) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    r"""State space (A, B, C, D) of the [p/p] Padé approximant of :math:`e^{-s d}`.

    :math:`P(x) = \sum_k \frac{(2p-k)!\,p!}{(2p)!\,k!\,(p-k)!} x^k`, approximant
    P(−sd)/P(sd); d = 0 gives the identity (no states).
    """
    from math import factorial

    from scipy.signal import tf2ss

    if delay <= 0.0:
        return np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.ones((1, 1))
    p = order
    coef = np.array([factorial(2 * p - k) * factorial(p) / (factorial(2 * p) * factorial(k) * factorial(p - k))
                     * delay**k for k in range(p + 1)])
    num = (coef * (-1.0) ** np.arange(p + 1))[::-1]  # highest power first
    den = coef[::-1]
    return tf2ss(num, den)


def plant_system(cfg, c0: float, c1: float, *, clamped: bool = False, delay: float | None = None) -> np.ndarray:
    r"""State matrix of the plant's linear model under U = −c0 W − c1 W_t (model units).

    States: w, w_t (φ eliminated when μ = 0; else φ, φ_t on the free nodes too), the
    drive's force F (τ Ḟ = U_d − F, with ``plant.actuator.bandwidth_hz``) and the
    Padé states of the loop's delay U_d(t) = U(t − d), d = actuator + sensor delay
    (:func:`pade`).  Damping: Kelvin–Voigt, modal, the stage's viscous friction.
    Coulomb friction and quantisation are not linear and are left out.
    ``clamped``: the base held (W ≡ 0), no law, no drive.
    """
    from .plant import modal_damping, plant_matrices

    scale = cfg.scaling
    p = cfg.plant
    mats, rot, _ = plant_matrices(cfg)
    n = cfg.nodes
    eta = scale.time_from_si(p.damping.kelvin_voigt)
    cv = scale.damping_from_si(p.friction.viscous_Ns_per_m)
    u, cm = modal_damping(cfg, mats)
    damp = (u * cm) @ u.T
    rotary = p.rotary_inertia > 0.0
    if rotary:  # (w, φ_free) second-order system, potential [[K1, −Gᵀ], [−G, A]]
        g = mats.coupling[:-1, :]
        k = np.block([[mats.k1, -g.T], [-g, mats.phi_stiffness]])
        mass = np.block([[mats.mass, np.zeros((n, n - 1))], [np.zeros((n - 1, n)), rot[:-1, :-1]]])
        dmat = np.zeros_like(k)
        dmat[:n, :n] = damp
    else:
        k, mass, dmat = mats.stiffness.copy(), mats.mass.copy(), damp.copy()
    dmat += eta * k
    dof = k.shape[0]
    base = n - 1
    keep = [i for i in range(dof) if not (clamped and i == base)]
    k, mass, dmat = k[np.ix_(keep, keep)], mass[np.ix_(keep, keep)], dmat[np.ix_(keep, keep)]
    dof = len(keep)
    minv = np.linalg.inv(mass)
    second = np.block([[np.zeros((dof, dof)), np.eye(dof)], [-minv @ k, -minv @ dmat]])
    if clamped:
        return second
    dmat_b = dmat.copy()
    dmat_b[base, base] += cv
    second[dof:, dof:] = -minv @ dmat_b
    load = np.zeros(2 * dof)
    load[dof:] = minv[:, base]  # ẍ gets M⁻¹ e F
    law = np.zeros(2 * dof)  # U = law · x
    law[base], law[dof + base] = -c0, -c1
    a = p.actuator
    d = (scale.time_from_si(a.delay_s + p.sensor.delay_s)) if delay is None else delay
    pa, pb, pc, pd = pade(d)
    tau = None if a.bandwidth_hz is None else scale.time_constant_from_bandwidth(a.bandwidth_hz)
    s = 2 * dof
    q = pa.shape[0]
    size = s + q + (1 if tau is not None else 0)
    out = np.zeros((size, size))
    out[:s, :s] = second
    out[s:s + q, :s] = np.outer(pb[:, 0], law)  # Padé states driven by U
    out[s:s + q, s:s + q] = pa
    ud_x = pd[0, 0] * law  # U_d = C x_p + D U
    ud_p = pc[0]
    if tau is None:  # F = U_d
        out[:s, :s] += np.outer(load, ud_x)
        out[:s, s:s + q] += np.outer(load, ud_p)
    else:
        f = s + q
        out[:s, f] = load
        out[f, :s] = ud_x / tau
        out[f, s:s + q] = ud_p / tau
        out[f, f] = -1.0 / tau
    return out


def plant_eigenvalues(cfg, c0: float, c1: float) -> np.ndarray:
    """Closed-loop eigenvalues of the plant (:func:`plant_system`), sorted as :func:`closed_loop_eigenvalues`."""
    lam = np.linalg.eigvals(plant_system(cfg, c0, c1))
    return lam[np.lexsort((lam.real, np.abs(lam.imag)))]


def plant_clamped_frequencies(cfg) -> np.ndarray:
    """Damped angular frequencies Im λ ≥ 0 of the plant with the base held, ascending."""
    lam = np.linalg.eigvals(plant_system(cfg, 0.0, 0.0, clamped=True))
    return np.sort(np.abs(lam[lam.imag > 0].imag)) if np.any(lam.imag > 0) else np.zeros(0)


def spectral_abscissa(cfg, c0: float, c1: float) -> float | None:
    """max Re λ of the plant's closed loop; None where it is not linear (Coulomb friction)."""
    if cfg.plant is not None and cfg.plant.friction.coulomb_N > 0.0:
        return None
    if cfg.plant is None:
        lam = closed_loop_eigenvalues(cfg.model.eps, cfg.model.base_mass, cfg.nodes, c0, c1)
    else:
        lam = plant_eigenvalues(cfg, c0, c1)
    return float(lam.real.max())
