"""Offline closed-loop simulation: a plant scheme, the control law, the quantities.

The plant classes (:class:`PaperScheme`, :class:`EnergyScheme`,
:class:`~beamrig.model.plant.NonIdealPlant`) share one stepping interface,
:class:`PlantModel`, so the simulated plant node and replay drive them the same
way: read ``tip_displacement``, ``tip_rotation``, ``base_position``,
``base_velocity``; call ``step(force)`` once per Δt.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from ..config import Config
from ..errors import DivergenceError
from ..plant_config import refuse_paper_scheme
from .beam import grid_norm, scaled_norm, settling_time
from .energy_scheme import EnergyScheme
from .fem import assemble, storage
from .paper_scheme import PaperScheme
from .plant import NonIdealPlant

__all__ = ["PlantModel", "make_plant", "SimulationResult", "DIVERGED", "check_finite", "simulate"]


class PlantModel(Protocol):
    """What every plant discretisation offers (the offline loop and the plant node use only this)."""

    scheme: str  #: ``paper`` or ``energy``
    base: str  #: ``controlled``, ``free`` or ``clamped``
    n: int  #: steps taken

    @property
    def w(self) -> np.ndarray: ...
    @property
    def tip_displacement(self) -> float: ...
    @property
    def tip_rotation(self) -> float: ...
    @property
    def tip_velocity(self) -> float: ...
    @property
    def base_position(self) -> float: ...
    @property
    def base_velocity(self) -> float: ...
    def step(self, force: float) -> None: ...
    def step_collocated(self, c0: float, c1: float, limit: float) -> float: ...


def make_plant(cfg: Config, base: str | None = None, scheme: str | None = None) -> PlantModel:
    """The plant for ``sim.scheme`` (or ``scheme``), with ``sim.base`` (or ``base``).

    A ``plant:`` block with beam or drive effects gives the energy scheme's
    :class:`~beamrig.model.plant.NonIdealPlant` (the paper scheme refuses them);
    without one, or with sensor effects only, the plant is the model's own scheme.
    """
    kind = scheme or cfg.sim.scheme
    if kind == "paper":
        refuse_paper_scheme(cfg.plant)
    elif cfg.plant is not None and cfg.plant.beam_keys:
        return NonIdealPlant(cfg, base=base)
    return (PaperScheme if kind == "paper" else EnergyScheme)(cfg, base=base)


@dataclass
class SimulationResult:
    """Histories (rows = time levels t_j = jΔt) and the derived quantities."""

    config: Config
    scheme: str
    base: str
    t: np.ndarray
    w: np.ndarray  #: displacement, (levels, N)
    wt: np.ndarray  #: velocity, (levels, N)
    force: np.ndarray  #: force applied over [t_j, t_{j+1}); last entry repeats
    extra: dict = field(default_factory=dict)  #: observer traces etc.

    @property
    def x(self) -> np.ndarray:
        return np.linspace(0.0, 1.0, self.w.shape[1])

    @property
    def tip(self) -> np.ndarray:
        return self.w[:, 0]

    @property
    def base_position(self) -> np.ndarray:
        return self.w[:, -1]

    @property
    def base_velocity(self) -> np.ndarray:
        return self.wt[:, -1]

    @property
    def storage(self) -> np.ndarray:
        """Storage function V (paper (9)) on the element energy of :mod:`.fem`.

        A non-ideal plant's own energy (rotary inertia and tip mass included) when it ran one.
        """
        if "plant_energy" in self.extra:
            return self.extra["plant_energy"]
        cfg = self.config
        mats = assemble(cfg.model.eps, cfg.model.base_mass, self.w.shape[1])
        return storage(mats, self.w, self.wt)

    @property
    def lyapunov(self) -> np.ndarray:
        """V + c0 W²/2, non-increasing under the passivity law."""
        return self.storage + 0.5 * self.config.control.c0 * self.base_position**2

    @property
    def norm(self) -> np.ndarray:
        return grid_norm(self.w)

    @property
    def scaled_norm(self) -> np.ndarray:
        return scaled_norm(self.w, self.config.grid.dx)

    @property
    def settling_time(self) -> float:
        return round(settling_time(self.t, self.norm), 10)

    def summary(self) -> dict:
        """The JSON summary ``beamrig simulate --json`` prints."""
        energy = self.storage
        lyap = self.lyapunov
        out = {
            "scheme": self.scheme,
            "base": self.base,
            "steps": int(self.t.size - 1),
            "nodes": int(self.w.shape[1]),
            "dt": self.config.time.dt,
            "dx": self.config.grid.dx,
            "settling_time_s": _finite_or_none(self.settling_time),
            "final_l2_norm": float(self.norm[-1]),
            "final_scaled_l2_norm": float(self.scaled_norm[-1]),
            "max_l2_norm": float(self.norm.max()),
            "max_abs_force": float(np.max(np.abs(self.force))),
            "max_abs_tip": float(np.max(np.abs(self.tip))),
            "energy_initial": float(energy[0]),
            "energy_final": float(energy[-1]),
            "lyapunov_initial": float(lyap[0]),
            "lyapunov_final": float(lyap[-1]),
        }
        out.update({k: v for k, v in self.extra.items() if not isinstance(v, np.ndarray)})
        return out


def _finite_or_none(value: float) -> float | None:
    return float(value) if np.isfinite(value) else None


#: A state beyond this magnitude has diverged (its energy, a sum of squares, would overflow).
DIVERGED = 1e100


def check_finite(step: int, dt: float, quantities) -> None:
    """Raise :class:`DivergenceError` naming the step and the quantity if a run blew up.

    ``quantities``: ``(name, 1-D array)`` pairs; any entry beyond :data:`DIVERGED` (or
    NaN) is diverged.  Detection is one dot product per array (Σv² ≤ DIVERGED², false
    for NaN and on overflow), so it costs ~1 µs a step.
    """
    for name, values in quantities:
        if not values @ values <= DIVERGED * DIVERGED:
            peak = np.max(np.abs(values))
            raise DivergenceError(f"simulation diverged at step {step} (t = {step * dt:g}): "
                                  f"max |{name}| = {peak:.3g} (limit {DIVERGED:g})")


def _check_plant(plant: PlantModel, force: float, dt: float) -> None:
    if not abs(force) <= DIVERGED:
        check_finite(plant.n, dt, [("force U", np.array([force]))])
    check_finite(plant.n, dt, [("displacement w", plant.w)])
    if plant.scheme == "energy":
        check_finite(plant.n, dt, [("velocity w_t", plant.wt)])


def simulate(cfg: Config, *, base: str | None = None, scheme: str | None = None,
             controller=None, after_step=None) -> SimulationResult:
    """Run the configured scenario for ``time.duration``.

    Parameters
    ----------
    controller : callable, optional
        ``controller(plant) -> force``, called before each step instead of the
        collocated law (the observer-based runs of :mod:`beamrig.offline.observed`).
    after_step : callable, optional
        ``after_step(plant)``, called after each step.
    """
    plant = make_plant(cfg, base=base, scheme=scheme)
    steps = cfg.steps
    n_nodes = cfg.nodes
    w = np.empty((steps + 1, n_nodes))
    wt = np.full((steps + 1, n_nodes), np.nan)
    force = np.zeros(steps + 1)
    has_velocity = plant.scheme == "energy"
    terms = None
    if isinstance(plant, NonIdealPlant):  # per step: work, damping loss, friction loss, E
        terms = np.zeros((steps + 1, 4))
        terms[0, 3] = plant.terms[3]
        plant.track_energy = True
    if isinstance(plant, PaperScheme):
        w[0] = plant.w_previous
    w[plant.n] = plant.w
    if has_velocity:
        wt[plant.n] = plant.wt
    c = cfg.control
    # A blow-up is reported by the checks (DivergenceError), not as overflow warnings.
    with np.errstate(over="ignore", invalid="ignore"):
        _check_plant(plant, 0.0, cfg.time.dt)
        while plant.n < steps:
            j = plant.n
            if controller is not None:
                u = controller(plant)
                plant.step(u)
            elif plant.base == "controlled":
                u = plant.step_collocated(c.c0, c.c1, c.force_limit)
            else:
                u = 0.0
                plant.step(0.0)
            force[j] = u
            if terms is not None:
                terms[plant.n] = plant.terms
            _check_plant(plant, u, cfg.time.dt)
            if after_step is not None:
                after_step(plant)
            w[plant.n] = plant.w
            if has_velocity:
                wt[plant.n] = plant.wt
    force[-1] = force[-2]
    if not has_velocity:
        wt = np.gradient(w, cfg.time.dt, axis=0)  # second order inside, first at the ends
    t = np.arange(steps + 1) * cfg.time.dt
    result = SimulationResult(config=cfg, scheme=plant.scheme, base=plant.base, t=t, w=w, wt=wt,
                              force=force)
    if terms is not None:
        # entry j > 0: the step from t_{j-1} to t_j (entry 0: zeros and the initial energy)
        result.extra.update({"plant_work": terms[:, 0], "plant_damping_loss": terms[:, 1],
                             "plant_friction_loss": terms[:, 2], "plant_energy": terms[:, 3],
                             "plant_effects": ", ".join(cfg.plant.beam_keys)})
    return result
