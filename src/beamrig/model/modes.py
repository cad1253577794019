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
