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
−c_v V − F_c tanh(V/v_s) at the base.  The step is :mod:`.energy_scheme`'s (one
stepper and kernel; its docstring gives the step's system) with these effects switched on.

Each step satisfies, to round-off (``docs/plant-model.md``),

.. math::

    E^{n+1} - E^n = \underbrace{\Delta t\,(\bar F + U_{law})\bar V}_{\text{work}}
     - \underbrace{\Delta t\,[\eta\,Q(\bar v, \bar\psi) + \bar v^T D \bar v]}_{\text{damping}}
     - \underbrace{\Delta t\,\bar V (c_v\bar V + F_c\tanh(\bar V/v_s))}_{\text{friction}},

Q the potential form; :attr:`NonIdealPlant.terms` holds the four numbers of the
last step (work, damping, friction, E^{n+1}).
"""

from __future__ import annotations

import numpy as np

from ..config import Config
from ..units import mass_from_si
from .actuator import Drive
from .energy_scheme import EnergyScheme, Effects
from .fem import BeamMatrices, assemble

__all__ = ["plant_matrices", "tip_mass", "modal_damping", "NonIdealPlant"]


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


class NonIdealPlant(EnergyScheme):
    """The energy scheme with ``cfg.plant``'s beam and drive effects, stepped one Δt at a time.

    The same stepper and kernel as :class:`beamrig.model.energy_scheme.EnergyScheme` (the
    plant node and the offline loop drive both), with :class:`~.energy_scheme.Effects`
    from ``cfg.plant``; ``step(force)`` takes the *commanded* force, which the drive
    (:class:`beamrig.model.actuator.Drive`) quantises, delays and lags.
    """

    def __init__(self, cfg: Config, base: str | None = None) -> None:
        p = cfg.plant
        scale = cfg.scaling
        matrices, self._rot, _ = plant_matrices(cfg)
        a = p.actuator
        tau = None if a.bandwidth_hz is None else scale.time_constant_from_bandwidth(a.bandwidth_hz)
        drive = Drive(cfg.time.dt, tau, scale.time_from_si(a.delay_s), scale.force_from_si(a.force_resolution))
        super().__init__(cfg, base, effects=Effects(
            matrices=matrices, rotary=self._rot, kelvin_voigt=scale.time_from_si(p.damping.kelvin_voigt),
            modal=modal_damping(cfg, matrices), viscous=scale.damping_from_si(p.friction.viscous_Ns_per_m),
            coulomb=scale.force_from_si(p.friction.coulomb_N),
            regularisation=scale.velocity_from_si(p.friction.regularisation_m_per_s), drive=drive))
