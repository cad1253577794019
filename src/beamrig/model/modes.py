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

from .fem import assemble


def clamped_frequencies(eps: float, base_mass: float, nodes: int) -> np.ndarray:
    """Angular natural frequencies ω_k (model units), ascending, with the base clamped."""
    mats = assemble(eps, base_mass, nodes)
    k = mats.stiffness[:-1, :-1]
    m = mats.mass[:-1, :-1]
    chol = np.linalg.cholesky(m)
    inv = np.linalg.inv(chol)
    omega2 = np.linalg.eigvalsh(inv @ k @ inv.T)
    return np.sqrt(np.clip(omega2, 0.0, None))


def closed_loop_eigenvalues(eps: float, base_mass: float, nodes: int, c0: float,
                            c1: float) -> np.ndarray:
    """Eigenvalues of the closed loop, sorted by |Im| then Re; conjugate pairs kept."""
    mats = assemble(eps, base_mass, nodes)
    n = nodes
    k = mats.stiffness.copy()
    k[-1, -1] += c0
    d = np.zeros((n, n))
    d[-1, -1] = c1
    minv = np.linalg.inv(mats.mass)
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-minv @ k, -minv @ d]])
    lam = np.linalg.eigvals(a)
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


def describe(modes: np.ndarray, time_unit_s: float = 1.0) -> list[dict]:
    """One row per mode: ``hz`` (damped, Im λ/2π), ``zeta``, ``decay_rate_per_s``, ``decay_time_s``.

    ``time_unit_s`` is one model time unit in seconds (:class:`beamrig.units.Scaling`);
    1 gives model units.  ``decay_time_s`` is the 2 % time (None if not decaying).
    """
    zeta, sigma, times = damping_ratios(modes), decay_rates(modes), decay_times(modes)
    return [{"hz": float(z.imag / (2.0 * np.pi * time_unit_s)), "zeta": float(zt),
             "decay_rate_per_s": float(s / time_unit_s),
             "decay_time_s": float(t * time_unit_s) if np.isfinite(t) else None}
            for z, zt, s, t in zip(modes, zeta, sigma, times)]
