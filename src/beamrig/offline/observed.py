"""Observer-based offline runs (paper (38)).

The plant is stepped as in :func:`beamrig.model.simulation.simulate`; the
controller sees only the tip measurements w(0), φ(0) and the encoder W (plus
optional Gaussian noise and quantisation, ``observer.noise`` and
``observer.quantisation``), feeds them to the observer (``observer.kind``:
backstepping or modal, :mod:`beamrig.observer.select`), and applies
U = −c0 ŵ(1) − c1 ŵ_t(1).  Because ŵ(1) ≡ W, without noise this is exactly the
collocated law: the plant's trajectory, and its settling time, are the same with
and without the observer (the paper's 5.07 s is not the plant's settling time;
README "Reproduction").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..config import Config, replaced
from ..laws import make_law, offline_command
from ..model.beam import grid_norm, initial_shape, settling_time
from ..model.simulation import SimulationResult, check_finite, simulate
from ..model.sensors import sensor_chain
from ..observer import make_observer
from ..observer.kernel import Kernel
from ..observers import observer_row


class Sensors:
    """Measurement chain: w(0), φ(0), W through ``plant.sensor`` (:mod:`beamrig.model.sensors`),
    then ``observer.noise`` (seeded Gaussian) and ``observer.quantisation``."""

    def __init__(self, cfg: Config) -> None:
        o = cfg.observer
        self.sigma = np.array([o.noise.w0, o.noise.phi0, o.noise.W])
        self.step = np.array([o.quantisation.w0, o.quantisation.phi0, o.quantisation.W])
        self.rng = np.random.default_rng(o.noise_seed)
        self.measured_velocity = o.tip_velocity == "measured"
        self.chain = sensor_chain(cfg)  #: ``plant.sensor`` (the plant's truth), applied first

    def read(self, plant) -> tuple[float, float, float, float]:
        values = np.array([plant.tip_displacement, plant.tip_rotation, plant.base_position])
        if self.chain is not None:
            values = self.chain.read(*values)
        if self.sigma.any():
            values = values + self.sigma * self.rng.standard_normal(3)
        q = self.step
        if q.any():
            values = np.where(q > 0, np.round(values / np.where(q > 0, q, 1.0)) * q, values)
        wt0 = plant.tip_velocity if self.measured_velocity else np.nan
        return float(values[0]), float(values[1]), float(values[2]), wt0


def simulate_observed(cfg: Config, *, base: str | None = None) -> SimulationResult:
    """Run ``cfg`` with the controller fed by the observer; traces go in ``result.extra``."""
    x = np.linspace(0.0, 1.0, cfg.nodes)
    obs = make_observer(cfg, initial_shape=cfg.observer.initial_scale
                        * initial_shape(x, cfg.initial.shape_amplitude))
    sensors = Sensors(cfg)
    law = make_law(cfg, obs)  # control.law; no slew limit offline (the saturation only)
    command = offline_command(law, obs)
    w_hat = np.full((cfg.steps + 1, cfg.nodes), np.nan)
    energy_hat = np.full(cfg.steps + 1, np.nan)
    controlled = (base or cfg.sim.base) == "controlled"

    def record(plant) -> None:
        w_hat[plant.n] = obs.shape
        energy_hat[plant.n] = obs.energy
        check_finite(plant.n, cfg.time.dt, [("estimate ŵ", w_hat[plant.n])])

    def controller(plant) -> float:
        if not obs.primed:
            obs.step(*sensors.read(plant))
            record(plant)
        return command() if controlled else 0.0

    def after_step(plant) -> None:
        obs.step(*sensors.read(plant))
        record(plant)

    result = simulate(cfg, base=base, controller=controller, after_step=after_step)
    first = np.argmax(~np.isnan(w_hat[:, 0]))
    w_hat[:first] = w_hat[first]  # the rows before priming are the initial estimate
    energy_hat[:first] = energy_hat[first]
    error = result.w - w_hat
    error_norm = grid_norm(error)
    result.extra.update({
        "observer_variant": cfg.observer.variant,
        "observer_kind": obs.kind,  # observer.kind resolved (auto → backstepping or modal)
        "law": cfg.control.law,
        **({"lqr_modes": law.k} if cfg.control.law == "lqr" else {}),
        **obs.summary_keys,
        "observer_error_settling_time_s": round(settling_time(result.t, error_norm), 10),
        "observer_error_final": float(error_norm[-1]),
        "observer_error_initial": float(error_norm[0]),
        "estimate_settling_time_s": round(settling_time(result.t, grid_norm(w_hat)), 10),
        "estimated_energy_final": float(energy_hat[-1]),
        "observer_w_hat": w_hat,
        "observer_error_norm": error_norm,
        "observer_energy": energy_hat,
    })
    return result


@dataclass(frozen=True)
class CompanionRuns:
    """What the paper's observer figures compare an observer-based run with."""

    collocated: SimulationResult  #: the collocated law (22), no observer
    free: SimulationResult  #: U = 0, base clamped ("uncontrolled" in the paper)
    free_observed: SimulationResult  #: the same, with the observer watching
    kernel: Kernel | None  #: the backstepping gain kernel (None: the modal observer)


def companion_runs(result: SimulationResult) -> CompanionRuns:
    """The companion runs of ``result`` (an observer-based run) for its figures.

    "Uncontrolled" in the paper is U = 0 with the base clamped: a free base drifts
    with nonzero momentum.
    """
    cfg = result.config
    plain = replaced(cfg, {"observer.enabled": False})
    kernel = observer_row(result.extra["observer_kind"]).kernel_for(cfg)
    return CompanionRuns(collocated=simulate(plain), free=simulate(plain, base="clamped"),
                         free_observed=simulate_observed(cfg, base="clamped"), kernel=kernel)
