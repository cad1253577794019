"""Observer-based offline runs (paper (38)) and the paper's observer figures.

The plant is stepped as in :func:`beamrig.model.simulation.simulate`; the
controller sees only the tip measurements w(0), φ(0) and the encoder W (plus
optional Gaussian noise and quantisation, ``observer.noise`` and
``observer.quantisation``), feeds them to the backstepping observer, and applies
U = −c0 ŵ(1) − c1 ŵ_t(1).  Because ŵ(1) ≡ W, without noise this is exactly the
collocated law: the plant's trajectory, and its settling time, are the same with
and without the observer (the paper's 5.07 s is not the plant's settling time;
README "Reproduction").
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from .config import Config
from .control import PassivityLaw
from .model.beam import grid_norm, initial_shape, settling_time
from .model.simulation import SimulationResult, simulate
from .observer import Observer


class Sensors:
    """Measurement chain: w(0), φ(0), W with seeded Gaussian noise, then quantisation."""

    def __init__(self, cfg: Config) -> None:
        o = cfg.observer
        self.sigma = np.array([o.noise.w0, o.noise.phi0, o.noise.W])
        self.step = np.array([o.quantisation.w0, o.quantisation.phi0, o.quantisation.W])
        self.rng = np.random.default_rng(o.noise_seed)
        self.measured_velocity = o.tip_velocity == "measured"

    def read(self, plant) -> tuple[float, float, float, float]:
        values = np.array([plant.tip_displacement, plant.tip_rotation, plant.base_position])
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
    obs = Observer.from_config(cfg, initial_shape=cfg.observer.initial_scale
                               * initial_shape(x, cfg.initial.shape_amplitude))
    sensors = Sensors(cfg)
    c = cfg.control
    law = PassivityLaw(c.c0, c.c1, c.force_limit)
    w_hat = np.full((cfg.steps + 1, cfg.nodes), np.nan)
    energy_hat = np.full(cfg.steps + 1, np.nan)
    controlled = (base or cfg.sim.base) == "controlled"

    def record(plant) -> None:
        w_hat[plant.n] = obs.shape
        energy_hat[plant.n] = obs.energy

    def controller(plant) -> float:
        if not obs.primed:
            obs.step(*sensors.read(plant))
            record(plant)
        return law(obs.base_position, obs.base_velocity) if controlled else 0.0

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


def plot_observer(result: SimulationResult, outdir: str | Path) -> list[Path]:
    """The paper's figures 3, 4 and 7–16 around an observer-based run."""
    from .observer import solve_kernel
    from .plots import _pyplot, _save, plot_kernel, snapshots, surface

    cfg = result.config
    plt = _pyplot()
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    o = cfg.observer
    written = plot_kernel(solve_kernel(cfg.model.eps, cfg.grid.dx, o.kernel_method,
                                      max_gain=o.max_gain), out)
    plain_cfg = dataclasses.replace(cfg, observer=dataclasses.replace(o, enabled=False))
    collocated = simulate(plain_cfg)
    # "uncontrolled" in the paper: U = 0 with the base clamped (a free base drifts)
    free = simulate(plain_cfg, base="clamped")
    free_observed = simulate_observed(cfg, base="clamped")
    t, x = result.t, result.x
    every = max(1, t.size // 200)
    w_hat = result.extra["observer_w_hat"]

    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(x, initial_shape(x, cfg.initial.shape_amplitude), label="w(x,0) (44)")
    ax.plot(x, -initial_shape(x, cfg.initial.shape_amplitude), "--",
            label="(45): used as w_t(x,0) only with initial.velocity=paper_wt")
    ax.plot(x, w_hat[0], ":", label=f"observer start ({o.initial_scale:g}×)")
    ax.set_xlabel("x")
    ax.legend(fontsize=8)
    ax.set_title(f"Fig. 7: initial conditions (initial.velocity = {cfg.initial.velocity})")
    _save(fig, out, "fig07_initial_conditions.png", written)

    for name, title, data in (("fig08_surface_uncontrolled.png", "Fig. 8: beam without controller (clamped base)", free),
                              ("fig10_surface_controlled.png", "Fig. 10: beam with the controller", collocated),
                              ("fig12_surface_observer.png", "Fig. 12: beam with the observer-based controller", result)):
        fig = plt.figure(figsize=(7, 5))
        surface(fig.add_subplot(projection="3d"), x, t, data.w, title, every)
        _save(fig, out, name, written)

    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(t, free.tip)
    ax.set_xlabel("t")
    ax.set_ylabel("w(0,t)")
    ax.set_title("Fig. 9: tip displacement, uncontrolled (clamped base)")
    _save(fig, out, "fig09_tip_uncontrolled.png", written)

    fig, ax1 = plt.subplots(figsize=(7, 4))
    ax1.plot(t, result.tip, label="tip w(0,t)")
    ax2 = ax1.twinx()
    ax2.plot(t, result.force, color="C1", label="U(t)")
    ax1.set_xlabel("t")
    fig.legend(fontsize=8)
    ax1.set_title("Fig. 11: tip displacement and control action")
    _save(fig, out, "fig11_tip_and_control.png", written)

    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(t, collocated.norm, label=f"plant, collocated law (settles {collocated.settling_time:.2f})")
    ax.plot(t, result.norm, "--", label=f"plant, observer-based law (settles {result.settling_time:.2f})")
    ax.plot(t, grid_norm(w_hat), ":", label="estimate ŵ")
    ax.set_xlabel("t")
    ax.set_ylabel("‖w‖ (46)")
    ax.legend(fontsize=8)
    ax.set_title("Fig. 13: L2 norms with/without the observer")
    _save(fig, out, "fig13_norms.png", written)

    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(t, result.extra["observer_error_norm"],
            label=f"{o.variant} observer (settles {result.extra['observer_error_settling_time_s']:.2f})")
    ax.set_yscale("log")
    ax.set_xlabel("t")
    ax.set_ylabel("‖w − ŵ‖")
    ax.legend(fontsize=8)
    ax.set_title("Fig. 14: observer error")
    _save(fig, out, "fig14_observer_error.png", written)

    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    snapshots(axes[0], x, t, free.w, "Fig. 15: uncontrolled, without observer")
    snapshots(axes[1], x, t, free_observed.extra["observer_w_hat"], "uncontrolled, observer estimate")
    _save(fig, out, "fig15_snapshots_uncontrolled.png", written)

    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    snapshots(axes[0], x, t, collocated.w, "Fig. 16: controlled, collocated")
    snapshots(axes[1], x, t, result.w, "controlled, observer-based")
    _save(fig, out, "fig16_snapshots_controlled.png", written)
    plt.close("all")
    return written
