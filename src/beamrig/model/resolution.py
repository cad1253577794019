r"""Which modes a time step resolves: the warning that replaces the energy scheme's refusal.

The implicit midpoint rule is stable for every Δt: a mode of angular frequency ω
is mapped to the rotation :math:`(1 + i\omega h)/(1 - i\omega h)`, h = Δt/2, of
modulus one.  Its amplitude is exact; its phase is not.  The discrete frequency is

.. math::

    \omega_d = \frac{2}{\Delta t}\arctan\frac{\omega\Delta t}{2}
    = \omega\Big(1 - \frac{(\omega\Delta t)^2}{12} + \dots\Big),

so the relative frequency error grows with ωΔt alone.  A mode counts as
resolved when that error is at most :data:`PHASE_TOLERANCE` (1 %), i.e.
ωΔt ≤ :func:`omega_dt_bound` ≈ 0.349 (about 18 steps per period).  Beyond it the
plant still conserves the mode's energy but lags its phase: a simulation (or the
simulated plant) is faithful to the modes below the bound only.

The frequencies are the undamped ones of the configured base condition (the
law's spring c0 included, its damper left out: it changes |λ| of a lightly damped
mode by O(ζ²)).  The explicit ``paper`` scheme has its own bound Δt ≤ Δx√ε,
refused at start-up, and gets no warning here.
"""

from __future__ import annotations


import numpy as np

from ..config import Config
from ..errors import NumericsError
from .fem import assemble

__all__ = ["PHASE_TOLERANCE", "frequency_ratio", "omega_dt_bound", "undamped_frequencies",
           "under_resolved"]

PHASE_TOLERANCE = 0.01  #: largest relative frequency error of a mode counted as resolved


def frequency_ratio(omega_dt: np.ndarray | float) -> np.ndarray | float:
    r"""ω_d/ω of the implicit midpoint rule, :math:`\frac{2}{x}\arctan\frac{x}{2}` at x = ωΔt."""
    x = np.asarray(omega_dt, dtype=float)
    safe = np.where(x > 0, x, 1.0)
    return np.where(x > 0, 2.0 / safe * np.arctan(0.5 * safe), 1.0)


def omega_dt_bound(tolerance: float = PHASE_TOLERANCE) -> float:
    """The ωΔt at which the midpoint rule's frequency error reaches ``tolerance``."""
    from scipy.optimize import brentq  # here: the controller's start-up checks need no scipy

    return float(brentq(lambda x: 1.0 - float(frequency_ratio(x)) - tolerance, 1e-6, 1e3))


def undamped_frequencies(cfg: Config, base: str | None = None) -> np.ndarray:
    """ω_k (model units, ascending) of the grid model with the configured base condition.

    ``controlled`` adds the law's spring c0 at the base; ``free`` has a rigid-body
    mode at 0; ``clamped`` removes the base node.
    """
    from scipy.linalg import eigh

    base = base or cfg.sim.base
    mats = assemble(cfg.model.eps, cfg.model.base_mass, cfg.nodes)
    k, m = mats.stiffness.copy(), mats.mass
    if base == "clamped":
        k, m = k[:-1, :-1], m[:-1, :-1]
    elif base == "controlled":
        k[-1, -1] += cfg.control.c0
    try:
        omega2 = eigh(k, m, eigvals_only=True)
    except np.linalg.LinAlgError as exc:
        from .energy_scheme import ILL_CONDITIONED
        raise NumericsError(ILL_CONDITIONED.format(what="the mode solver", eps=cfg.model.eps)) from exc
    return np.sqrt(np.clip(omega2, 0.0, None))


def under_resolved(cfg: Config, base: str | None = None, scheme: str | None = None) -> list[str]:
    """Warnings (one line each; empty when none) for modes the energy scheme's Δt under-resolves.

    ``scheme``/``base`` override ``sim.scheme``/``sim.base`` (the plant node's
    ``--scheme``).  Returns ``[]`` for the paper scheme (its Δt is bounded at
    start-up).  The CLI prints each line as ``warning: …``; library code never prints.
    """
    if (scheme or cfg.sim.scheme) != "energy":
        return []
    dt = cfg.time.dt
    omega = undamped_frequencies(cfg, base)
    omega = omega[omega > 0]
    bound = omega_dt_bound()
    bad = np.nonzero(omega * dt > bound)[0]
    if bad.size == 0:
        return []
    scale = cfg.scaling
    physical = cfg.model.physical is not None

    def freq(w: float) -> str:
        return f"{scale.frequency_to_hz(w):.4g} Hz" if physical else f"omega {w:.4g}"

    first = int(bad[0])
    step = f"time.dt = {dt:.4g}" + (f" ({scale.time_to_si(dt) * 1e3:.4g} ms)" if physical else "")
    resolved = (f"resolves modes 1-{first} (up to {freq(omega[first - 1])})" if first > 0
                else "resolves no mode")
    worst = 1.0 - float(frequency_ratio(omega[-1] * dt))
    return [f"{step} {resolved}; modes {first + 1}-{omega.size} ({freq(omega[first])} to "
            f"{freq(omega[-1])}) have omega*dt > {bound:.3f} (from {omega[first] * dt:.3g} to "
            f"{omega[-1] * dt:.3g}), where the implicit midpoint rule's frequency error exceeds "
            f"{PHASE_TOLERANCE:.0%} (up to {worst:.0%}): the energy scheme keeps their energy, "
            f"not their phase"]
