r"""Start-up design of the LQR law: the controller's model, its weights, one DARE.

Model.  The element model (:mod:`beamrig.model.fem`, base mass included) on the
coordinates of the modal observer (:mod:`beamrig.observer.modal_design`): the first
K clamped-base modes q (``ŵ_I = Φ_K q + d W``, q̈ = −Ω_K² q + Φ_Kᵀg W) and the base,
whose row of :math:`M\ddot w + Kw = e_N U` with :math:`\ddot w_I = \Phi_K\ddot q + d\ddot W` gives

.. math::

    (M_{bI}d + M_{bb})\,\ddot W = U - M_{bI}\Phi_K(-\Omega_K^2 q + \Phi_K^Tg\,W)
        - K_{bI}\Phi_K q - (K_{bI}d + K_{bb})\,W .

State x = (q, q̇, W, W_t), 2K + 2 entries; with every mode kept this is the element
model exactly.  It is discretised at the loop's Δt with the force held over the
period (zero-order hold, as the loop applies it).

Weights (the cost Σ xᵀQx + R U² per sample).  Energy weighting, normalised by a
reference energy E_ref (the config's initial shape, or a base excursion of
``rig.travel_limit`` against the reference spring when the shape is zero):

.. math::

    x^TQx = \frac{q_{modes}\tfrac12\sum_j(\dot q_j^2 + \omega_j^2q_j^2)
            + q_{base}\tfrac12(m_b W_t^2 + k_{ref}W^2)}{E_{ref}},\qquad
    R = \frac{r}{F_{max}^2},

so with the defaults (1, 1, 1) a state holding the initial energy costs as much as
a command at the force limit F_max (``control.force_limit``; Bryson's rule in energy).
k_ref = (ε + m) ω_1² is :func:`beamrig.model.tuning.reference_gains`' spring: without
a cost on W the rigid base mode would sit on the unit circle, undetectable.

The DARE is solved as the modal observer's (balanced coordinates (q, q̇/ω, W, W_t/ω_1),
Q and R scaled by R; the structured doubling algorithm when scipy's Schur method fails
or leaves a poor residual), in its dual (filter) form with (Aᵀ, Bᵀ).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ..errors import ConfigError, NumericsError
from ..model.beam import initial_shape
from ..model.fem import assemble
from ..observer.modal_design import (ModalModel, doubling, riccati_residual, default_mode_count,
                                     modal_model)

__all__ = ["LqrModel", "LqrDesign", "lqr_model", "weights", "reference_energy", "design",
           "design_from_config", "projection_rows", "DEFAULT_MODES",
           "reference_scales"]


@dataclass(frozen=True)
class LqrModel:
    """The controller's continuous model ẋ = A x + B U and its discretisation at ``dt``."""

    modal: ModalModel  #: the K clamped-base modes (the modal observer's coordinates)
    a: np.ndarray  #: continuous A, (2K+2)²
    b: np.ndarray  #: continuous B, (2K+2,)
    ad: np.ndarray  #: e^{AΔt}
    bd: np.ndarray  #: ∫₀^Δt e^{As} ds B
    base_inertia: float  #: m_b = M_bI d + M_bb, the base's effective mass
    dt: float

    @property
    def k(self) -> int:
        return self.modal.k


def lqr_model(eps: float, base_mass: float, nodes: int, dt: float, modes: int | None) -> LqrModel:
    """The reduced model on ``modes`` clamped-base modes (default: the modal observer's default)."""
    modal = modal_model(eps, nodes, dt, modes)
    mats = assemble(eps, base_mass, nodes)
    k = modal.k
    m_bi, m_bb = mats.mass[-1, :-1], mats.mass[-1, -1]
    k_bi, k_bb = mats.stiffness[-1, :-1], mats.stiffness[-1, -1]
    inertia = float(m_bi @ modal.static + m_bb)
    coupling = m_bi @ modal.modes  # M_bI Φ_K, (K,)
    n = 2 * k + 2
    a = np.zeros((n, n))
    a[:k, k:2 * k] = np.eye(k)
    a[k:2 * k, :k] = -np.diag(modal.omega**2)
    a[k:2 * k, 2 * k] = modal.forcing
    a[2 * k, 2 * k + 1] = 1.0
    a[2 * k + 1, :k] = (coupling * modal.omega**2 - k_bi @ modal.modes) / inertia
    a[2 * k + 1, 2 * k] = -(coupling @ modal.forcing + k_bi @ modal.static + k_bb) / inertia
    b = np.zeros(n)
    b[2 * k + 1] = 1.0 / inertia
    aug = np.zeros((n + 1, n + 1))  # expm([[A, B], [0, 0]] Δt) = [[A_d, B_d], [0, 1]]
    aug[:n, :n], aug[:n, n] = a, b
    e = scipy.linalg.expm(aug * dt)
    return LqrModel(modal=modal, a=a, b=b, ad=e[:n, :n], bd=e[:n, n], base_inertia=inertia, dt=dt)


def reference_energy(eps: float, base_mass: float, nodes: int, amplitude: float,
                     travel_limit: float, k_ref: float) -> float:
    """E_ref: the strain energy of the initial shape, or ½ k_ref travel² if that is zero."""
    mats = assemble(eps, base_mass, nodes)
    w = initial_shape(np.linspace(0.0, 1.0, nodes), amplitude)
    energy = 0.5 * float(w @ mats.stiffness @ w)
    return energy if energy > 0.0 else 0.5 * k_ref * travel_limit**2


def weights(model: LqrModel, q_modes: float, q_base: float, r: float, force_limit: float,
            e_ref: float, k_ref: float) -> tuple[np.ndarray, float]:
    """(Q, R) of the module notes."""
    k = model.k
    diag = np.r_[q_modes * 0.5 * model.modal.omega**2, q_modes * 0.5 * np.ones(k),
                 q_base * 0.5 * k_ref, q_base * 0.5 * model.base_inertia] / e_ref
    return np.diag(diag), r / force_limit**2


@dataclass(frozen=True)
class LqrDesign:
    """The gain U = −G x of one DARE, and what it was designed on."""

    model: LqrModel
    q: np.ndarray
    r: float
    gain: np.ndarray  #: G, (2K+2,)
    riccati: np.ndarray  #: P of the DARE
    spectral_radius: float  #: max |z| of A_d − B_d G on the design model

    @property
    def k(self) -> int:
        return self.model.k


def design(model: LqrModel, q: np.ndarray, r: float) -> LqrDesign:
    """Solve the DARE and return the gain.

    Raises
    ------
    NumericsError
        The DARE has no stabilising solution (names ``control.lqr``).
    """
    k = model.k
    omega1 = float(model.modal.omega[0])
    t = np.r_[np.ones(k), 1.0 / model.modal.omega, 1.0, 1.0 / omega1]  # x' = T x
    a_b = model.ad * t[:, None] / t[None, :]
    b_b = (model.bd * t)[:, None]
    q_b = q / np.outer(t, t) / r
    r_b = np.ones((1, 1))
    try:
        p_b = scipy.linalg.solve_discrete_are(a_b, b_b, q_b, r_b)
    except (ValueError, np.linalg.LinAlgError):
        p_b = None
    if p_b is None or riccati_residual(a_b.T, b_b.T, q_b, r_b, p_b) > 1e-8:
        try:
            p_b = doubling(a_b.T, b_b.T, q_b, r_b, k)
        except NumericsError as exc:
            raise NumericsError(f"control.lqr: the LQR design (K = {k}) did not converge; "
                                "change control.lqr.q_modes, q_base, r or modes") from exc
    p_b = 0.5 * (p_b + p_b.T)
    p = r * p_b * np.outer(t, t)  # P = Tᵀ P' T, scaled back
    bd = model.bd
    gain = (bd @ p @ model.ad) / (r + bd @ p @ bd)
    radius = float(np.max(np.abs(np.linalg.eigvals(model.ad - np.outer(bd, gain)))))
    if not (np.all(np.isfinite(gain)) and radius < 1.0):
        raise NumericsError(f"control.lqr: the LQR design (K = {k}) is not stable on its own "
                            f"model (spectral radius {radius:.6g}); change control.lqr.*")
    return LqrDesign(model=model, q=q, r=r, gain=gain, riccati=p, spectral_radius=radius)


#: K when neither ``control.lqr.modes`` nor a modal observer gives it: at most this many
#: modes (fewer when fewer lie below the modal observer's Nyquist fraction).
DEFAULT_MODES = 8


def design_from_config(cfg, observer_modes: int | None = None) -> LqrDesign:
    """The LQR of ``cfg`` (``control.lqr``) at Δt = ``time.dt``.

    K is ``control.lqr.modes``, else ``observer_modes`` (the modal observer's K), else
    the modal observer's default count capped at :data:`DEFAULT_MODES`.
    """
    lq = cfg.control.lqr
    k = lq.modes if lq.modes is not None else observer_modes
    if k is None:
        omega = modal_model(cfg.model.eps, cfg.nodes, cfg.time.dt, 1).all_omega
        k = max(1, min(DEFAULT_MODES, default_mode_count(omega, cfg.time.dt)))
    try:
        model = lqr_model(cfg.model.eps, cfg.model.base_mass, cfg.nodes, cfg.time.dt, k)
    except ConfigError as exc:  # modal_model names observer.modes; here it is control.lqr.modes
        raise ConfigError(str(exc).replace("observer.modes", "control.lqr.modes")) from exc
    k_ref, e_ref = reference_scales(cfg)
    q, r = weights(model, lq.q_modes, lq.q_base, lq.r, cfg.control.force_limit, e_ref, k_ref)
    return design(model, q, r)


def reference_scales(cfg) -> tuple[float, float]:
    """(k_ref, E_ref) of the weights (module notes)."""
    from ..model.tuning import reference_gains

    k_ref, _ = reference_gains(cfg)
    e_ref = reference_energy(cfg.model.eps, cfg.model.base_mass, cfg.nodes,
                             cfg.initial.shape_amplitude, cfg.rig.travel_limit, k_ref)
    if not (math.isfinite(e_ref) and e_ref > 0):
        raise ConfigError(f"control.lqr: the reference energy is {e_ref:g}; give "
                          "initial.shape_amplitude or rig.travel_limit")
    return k_ref, e_ref


def projection_rows(model: ModalModel) -> np.ndarray:
    """(K, N): q = rows @ ŵ over all N nodes, i.e. Φ_Kᵀ M_II (ŵ_I − d W) (ŵ_N = W)."""
    k, n1 = model.projection.shape
    rows = np.empty((k, n1 + 1))
    rows[:, :n1] = model.projection
    rows[:, n1] = -model.projection @ model.static
    return rows
