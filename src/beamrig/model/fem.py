r"""P1 finite elements of the shear beam in its coupled w–φ form (paper (1)–(7)).

Both w and φ are piecewise linear on the uniform grid x_i = iΔx, i = 0…N−1
(tip x = 0, base x = 1).  The discrete storage function (paper (9), absolute
coordinates) is the quadratic form

.. math::

    V_h = \tfrac12 \dot w^T M \dot w + \tfrac12 w^T K w,\qquad
    M = \varepsilon M_1 + m\, e_N e_N^T,

where :math:`K` is the Schur complement of the potential energy
:math:`\tfrac12\int \varepsilon\varphi_x^2 + (\varphi - w_x)^2` after
minimising over φ (the φ equation εφ_xx − φ + w_x = 0 has no inertia, so φ is
eliminated exactly, with φ(1) = 0 essential and φ_x(0) = 0 natural).  The shear
term uses one-point (midpoint) quadrature, the standard cure for shear locking
when ε is small; the form stays symmetric positive semi-definite.

These matrices are assembled once with NumPy; the time steppers and the mode
solver use them.  They are not on any real-time path.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["BeamMatrices", "assemble", "storage"]


@dataclass(frozen=True)
class BeamMatrices:
    """Assembled discrete operators for one (ε, m, N)."""

    eps: float  #: ε the matrices were assembled for
    x: np.ndarray  #: node coordinates, tip to base
    mass: np.ndarray  #: M = ε M1 + m e_N e_Nᵀ  (N × N)
    stiffness: np.ndarray  #: K, φ eliminated  (N × N)
    phi_of_w: np.ndarray  #: φ = phi_of_w @ w at all nodes (φ_N = 0)  (N × N)
    #: the tridiagonal pieces before φ is eliminated (the banded stepper keeps φ):
    #: 2·Epot = wᵀ K1 w − 2 φᵀ G w + φᵀ A φ over the free φ (nodes 0…N−2)
    k1: np.ndarray  #: ∫ w_x v_x  (N × N)
    coupling: np.ndarray  #: G, coefficient of φ_a w_b  (N × N; row N−1 unused)
    phi_stiffness: np.ndarray  #: A = ε K1 + P on the free φ  ((N−1) × (N−1))

    @property
    def phi0_row(self) -> np.ndarray:
        """Row giving φ(0) from the nodal displacements."""
        return self.phi_of_w[0]


def assemble(eps: float, base_mass: float, nodes: int) -> BeamMatrices:
    """Assemble M, K and the φ-from-w operator on ``nodes`` equally spaced nodes.

    Parameters
    ----------
    eps : float
        Shear parameter ε > 0.
    base_mass : float
        Moving-base mass m ≥ 0, lumped on the base node.
    nodes : int
        Number of nodes N ≥ 3.
    """
    n = nodes
    h = 1.0 / (n - 1)
    x = np.linspace(0.0, 1.0, n)
    m1 = np.zeros((n, n))  # ∫ u v
    k1 = np.zeros((n, n))  # ∫ u_x v_x
    g = np.zeros((n, n))  # ∫ φ_mid w_x:  g[a, b] = coefficient of φ_a w_b
    p = np.zeros((n, n))  # ∫ φ_mid² (one-point rule)
    for e in range(n - 1):
        idx = np.ix_([e, e + 1], [e, e + 1])
        m1[idx] += h / 6.0 * np.array([[2.0, 1.0], [1.0, 2.0]])
        k1[idx] += 1.0 / h * np.array([[1.0, -1.0], [-1.0, 1.0]])
        g[idx] += 0.5 * np.array([[-1.0, 1.0], [-1.0, 1.0]])
        p[idx] += h / 4.0 * np.ones((2, 2))
    # Potential 2·Epot = wᵀ K1 w − 2 φᵀ G w + φᵀ (ε K1 + P) φ, with φ_{N-1} = 0 removed.
    free = slice(0, n - 1)
    a_phi = eps * k1[free, free] + p[free, free]
    g_f = g[free, :]
    phi_of_w = np.zeros((n, n))
    phi_of_w[free, :] = np.linalg.solve(a_phi, g_f)
    stiffness = k1 - g_f.T @ phi_of_w[free, :]
    stiffness = 0.5 * (stiffness + stiffness.T)  # symmetric to round-off
    mass = eps * m1
    mass[-1, -1] += base_mass
    return BeamMatrices(eps=eps, x=x, mass=mass, stiffness=stiffness, phi_of_w=phi_of_w, k1=k1, coupling=g,
                        phi_stiffness=a_phi)


def storage(mats: BeamMatrices, w: np.ndarray, wt: np.ndarray) -> np.ndarray:
    """Discrete storage function V_h for one state or a history (rows = time levels)."""
    w = np.atleast_2d(w)
    wt = np.atleast_2d(wt)
    kinetic = 0.5 * np.einsum("ti,ij,tj->t", wt, mats.mass, wt)
    potential = 0.5 * np.einsum("ti,ij,tj->t", w, mats.stiffness, w)
    return kinetic + potential
