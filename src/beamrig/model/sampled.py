r"""The closed loop as the rig runs it: sampled at ``rig.rate_hz``, force held over the period.

The live loop measures W, W_t at each sample and holds U = −c0 W − c1 W_t until the
next one (zero-order hold), so its modes are those of the discretised system

.. math::

    x_{k+1} = (A_d − B_d K)\,x_k,\quad A_d = e^{AT},\quad B_d = \int_0^T e^{As}\,ds\,B,

with A, B the beam's open loop (base free, :mod:`beamrig.model.fem`) and
K = (c0 e^T, c1 e^T).  An eigenvalue z gives the continuous-equivalent λ = ln z / T
(decay rate −ln|z|/T exactly).  Each z is matched to the continuous closed-loop
eigenvalue whose e^{λT} is nearest (a one-to-one assignment), so the modes keep the
names of :func:`beamrig.model.modes.closed_loop_eigenvalues` even where sampling moved
them.  A beam mode above the loop's Nyquist frequency π/T cannot be controlled by
the sampled loop (it aliases); :func:`above_nyquist` names them.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import expm
from scipy.optimize import linear_sum_assignment

from .fem import assemble
from .modes import clamped_frequencies, closed_loop_eigenvalues, closed_loop_matrix

__all__ = ["SampledLoop", "above_nyquist", "base_mode_index"]


class SampledLoop:
    """The beam's ZOH discretisation at period ``period`` (model time), for any gains."""

    def __init__(self, eps: float, base_mass: float, nodes: int, period: float) -> None:
        if not period > 0:
            raise ValueError(f"period must be > 0, got {period}")
        mats = assemble(eps, base_mass, nodes)
        n = nodes
        minv = np.linalg.inv(mats.mass)
        a = np.block([[np.zeros((n, n)), np.eye(n)], [-minv @ mats.stiffness, np.zeros((n, n))]])
        b = np.concatenate([np.zeros(n), minv[:, -1]])
        # one exponential gives both: expm([[A, B], [0, 0]] T) = [[A_d, B_d], [0, 1]]
        aug = np.zeros((2 * n + 1, 2 * n + 1))
        aug[: 2 * n, : 2 * n] = a
        aug[: 2 * n, -1] = b
        phi = expm(aug * period)
        self.ad, self.bd = phi[: 2 * n, : 2 * n], phi[: 2 * n, -1]
        self.eps, self.base_mass, self.nodes, self.period = eps, base_mass, nodes, period

    def z(self, c0: float, c1: float) -> np.ndarray:
        """Eigenvalues of A_d − B_d K."""
        n = self.nodes
        gain = np.zeros(2 * n)
        gain[n - 1], gain[2 * n - 1] = c0, c1
        return np.linalg.eigvals(self.ad - np.outer(self.bd, gain))

    @property
    def nyquist(self) -> float:
        """π/T: the highest angular frequency (model units) the sampled loop resolves."""
        return np.pi / self.period

    def modes(self, c0: float, c1: float) -> tuple[np.ndarray, np.ndarray]:
        """(sampled λ, continuous λ) per mode, Im λ_c ≥ 0, in the order of
        :func:`~beamrig.model.modes.mode_list` of the continuous closed loop."""
        lam_s, lam_c = self.paired(c0, c1)
        keep = lam_c.imag >= 0.0
        lam_s, lam_c = lam_s[keep], lam_c[keep]
        order = np.lexsort((-lam_c.real, lam_c.imag))
        return lam_s[order], lam_c[order]

    def paired(self, c0: float, c1: float) -> tuple[np.ndarray, np.ndarray]:
        """Continuous-equivalent λ = ln z / T and the continuous closed loop's eigenvalues
        (:func:`~beamrig.model.modes.closed_loop_eigenvalues`), entry i the sampled
        version of entry i."""
        z = self.z(c0, c1)
        lam_c = closed_loop_eigenvalues(self.eps, self.base_mass, self.nodes, c0, c1)
        with np.errstate(over="ignore", invalid="ignore"):
            target = np.exp(lam_c * self.period)
        cost = np.abs(target[:, None] - z[None, :])
        rows, cols = linear_sum_assignment(np.nan_to_num(cost, nan=1e300, posinf=1e300))
        matched = np.empty_like(z)
        matched[rows] = z[cols]
        lam = np.log(matched.astype(complex)) / self.period
        # keep each λ on the branch of its continuous mode (the aliased frequency is not the mode's)
        nyquist = np.pi / self.period
        fold = np.round((lam_c.imag - lam.imag) / (2 * nyquist))
        return lam + 2j * nyquist * fold, lam_c

    def spectral_radius(self, c0: float, c1: float) -> float:
        """max |z|: below 1 is a stable sampled loop (every mode, also the aliased ones)."""
        return float(np.max(np.abs(self.z(c0, c1))))


def above_nyquist(eps: float, base_mass: float, nodes: int, period: float) -> np.ndarray:
    """1-based numbers of the clamped-base beam modes above the Nyquist frequency π/T."""
    omega = clamped_frequencies(eps, base_mass, nodes)
    return np.nonzero(omega > np.pi / period)[0] + 1


def base_mode_index(eps: float, base_mass: float, nodes: int, c0: float, c1: float,
                    modes: np.ndarray) -> int:
    """Which of ``modes`` (closed-loop eigenvalues, Im ≥ 0) is the base's own mode: the one
    whose eigenvector puts the largest share of its kinetic energy into the base mass."""
    n = nodes
    mass = assemble(eps, base_mass, nodes).mass
    lam, vec = np.linalg.eig(closed_loop_matrix(eps, base_mass, nodes, c0, c1))
    shares = []
    for mode in modes:
        v = vec[:, int(np.argmin(np.abs(lam - mode)))][:n]
        total = float(np.real(np.conj(v) @ mass @ v))
        shares.append(base_mass * abs(v[-1]) ** 2 / total if total > 0 else 0.0)
    return int(np.argmax(shares))
