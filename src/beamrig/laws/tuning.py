r"""``beamrig tune --law lqr``: the LQR weights that make the slowest controlled mode decay fastest.

Objective (as :mod:`beamrig.model.tuning` for the passivity gains): the smallest decay
rate σ = −Re λ of the closed loop's modes in the band of the first K beam modes
(|Im λ| below the midpoint between ω_K and ω_{K+1}, the base's mode included), on the
linear sampled loop the rig runs (:mod:`.loop`: the plant's model with its ``plant:``
effects, the observer, the law, at ``rig.rate_hz``).  A design whose loop has any
growing mode (spillover into the modes above the design's, aliased ones included) is
inadmissible, and so is one whose unsaturated command from the config's initial
condition exceeds ``control.force_limit`` within ``time.duration`` (the linear loop
run from the initial shape, the estimate started as the loop starts it).

Search.  Only the ratios of the weights matter, so q_modes stays as configured and
(log r, log q_base) are searched: a grid of ±:data:`R_DECADES` and ±:data:`Q_DECADES`
decades around the configured values, then Nelder–Mead from the best admissible point.
The design's K (``control.lqr.modes``) is the config's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from ..config import Config
from ..errors import ConfigError
from .loop import STABILITY_TOLERANCE, LinearLoop, Margins, linear_controller, state_map

__all__ = ["LqrTuneResult", "tune_lqr", "band_decay", "initial_state", "max_force", "R_DECADES",
           "Q_DECADES"]

R_DECADES = 6.0  #: the grid spans r × 10^{±this}
Q_DECADES = 2.0  #: and q_base × 10^{±this}
GRID_R, GRID_Q = 9, 5  #: grid points per axis


def band_decay(loop: LinearLoop, band: float) -> float:
    """The smallest decay rate of the closed loop's modes with |Im λ| ≤ ``band`` (model units)."""
    return _band_decay_of(loop.eigenvalues(), loop.dt, band)


def _band_decay_of(z: np.ndarray, dt: float, band: float) -> float:
    z = z[np.abs(z) > 1e-12]
    lam = np.log(z.astype(complex)) / dt
    inside = lam[np.abs(lam.imag) <= band]
    return float(-inside.real.max()) if inside.size else -math.inf


def initial_state(cfg: Config, loop: LinearLoop, observer, slots) -> np.ndarray:
    """(x_0, o_0): the plant at the initial shape and velocity, the observer primed on it."""
    from ..model.beam import initial_shape, initial_velocity

    n = cfg.nodes
    x = np.linspace(0.0, 1.0, n)
    size = loop.plant_states
    dof = n + (n - 1 if cfg.plant is not None and cfg.plant.rotary_inertia > 0.0 else 0)
    plant = np.zeros(size)
    plant[:n] = initial_shape(x, cfg.initial.shape_amplitude)
    plant[dof:dof + n] = initial_velocity(cfg, x)
    observer.reset(cfg.observer.initial_scale * initial_shape(x, cfg.initial.shape_amplitude))
    observer.step(*(loop.c @ plant))  # the first cycle primes
    state = np.concatenate([np.atleast_1d(arr[idx]) for arr, idx in slots])
    return np.r_[plant, state]


def max_force(loop: LinearLoop, start: np.ndarray, steps: int) -> float:
    """max |U| of the unsaturated linear loop over ``steps`` cycles from ``start`` (a stable
    loop is followed until its state is 10⁻⁹ of the start's)."""
    a = loop.closed()
    row = np.r_[np.zeros(loop.plant_states), loop.law]
    s = start.copy()
    small = 1e-18 * float(start @ start)
    worst = 0.0
    for j in range(steps + 1):
        worst = max(worst, abs(float(row @ s)))
        s = a @ s
        if j % 100 == 0 and float(s @ s) < small:
            break
    return worst


@dataclass(frozen=True)
class LqrTuneResult:
    q_modes: float
    q_base: float
    r: float
    decay_rate: float  #: the objective at the tuned weights (model units)
    decay_rate_before: float  #: at the config's weights (−inf: that loop grows)
    max_abs_force: float  #: unsaturated, from the initial condition, over time.duration
    modes: int  #: K of the objective
    lqr_modes: int  #: K of the design
    spectral_radius: float
    margins: Margins
    loop: LinearLoop
    evaluations: int


def tune_lqr(cfg: Config, modes: int = 2) -> LqrTuneResult:
    """The weights for ``cfg`` (already at the loop's Δt: :func:`beamrig.rig.loop_config.rig_config`).

    Raises
    ------
    ConfigError
        ``--modes`` out of range, or no admissible weights in the search.
    """
    from .lqr_design import design, reference_scales, weights

    base_loop, observer, law, slots = linear_controller(cfg)
    k = law.k
    model = law.design.model
    omega = model.modal.all_omega
    if not 1 <= modes < omega.size:
        raise ConfigError(f"--modes: must be in 1..{omega.size - 1}, got {modes}")
    band = 0.5 * (omega[modes - 1] + omega[modes])
    emap = state_map(observer, law, slots)
    start_state = initial_state(cfg, base_loop, observer, slots)
    steps = round(cfg.time.duration / cfg.time.dt)
    lq = cfg.control.lqr
    k_ref, e_ref = reference_scales(cfg)

    def loop_for(p: np.ndarray) -> LinearLoop:
        q, r = weights(model, lq.q_modes, lq.q_base * 10 ** p[1], lq.r * 10 ** p[0],
                       cfg.control.force_limit, e_ref, k_ref)
        gain = design(model, q, r).gain
        return LinearLoop(ad=base_loop.ad, bd=base_loop.bd, c=base_loop.c, f=base_loop.f,
                          h=base_loop.h, law=-gain @ emap, dt=base_loop.dt,
                          plant_states=base_loop.plant_states)

    cache: dict[tuple[float, float], float] = {}

    def cost(p: np.ndarray) -> float:
        key = (round(float(p[0]), 9), round(float(p[1]), 9))
        if key in cache:
            return cache[key]
        cache[key] = math.inf
        if abs(p[0]) > R_DECADES or abs(p[1]) > Q_DECADES:
            return math.inf  # the search's box
        try:
            loop = loop_for(p)
        except Exception:  # noqa: BLE001 - a DARE that fails is an inadmissible point
            return math.inf
        lam_z = loop.eigenvalues()
        if np.max(np.abs(lam_z)) > 1.0 + STABILITY_TOLERANCE:
            return math.inf
        if max_force(loop, start_state, steps) > cfg.control.force_limit:
            return math.inf
        cache[key] = -_band_decay_of(lam_z, loop.dt, band)
        return cache[key]

    grid = [np.array([a, b]) for a in np.linspace(-R_DECADES, R_DECADES, GRID_R)
            for b in np.linspace(-Q_DECADES, Q_DECADES, GRID_Q)]
    costs = [cost(p) for p in grid]
    best_i = int(np.argmin(costs))
    if not math.isfinite(costs[best_i]):
        raise ConfigError(
            f"tune --law lqr: no admissible weights: for every r in {lq.r:g} x 10^±{R_DECADES:g} and "
            f"q_base in {lq.q_base:g} x 10^±{Q_DECADES:g} (K = {k}) the loop on the plant's model "
            "has a growing mode (spillover above the design's modes) or needs more than "
            "control.force_limit; give the plant's damping (plant.damping.*), fewer "
            "control.lqr.modes or a larger force limit")
    start = grid[best_i]
    found = minimize(cost, start, method="Nelder-Mead",
                     options={"xatol": 1e-2, "fatol": 1e-9, "maxiter": 60,
                              "initial_simplex": [start, start + [0.5, 0.0], start + [0.0, 0.5]]})
    p = found.x if np.isfinite(found.fun) and found.fun <= costs[best_i] else start
    loop = loop_for(p)
    before = base_loop
    before_decay = (band_decay(before, band)
                    if before.spectral_radius() <= 1.0 + STABILITY_TOLERANCE else -math.inf)
    return LqrTuneResult(q_modes=lq.q_modes, q_base=lq.q_base * 10 ** float(p[1]),
                         r=lq.r * 10 ** float(p[0]), decay_rate=band_decay(loop, band),
                         decay_rate_before=before_decay,
                         max_abs_force=max_force(loop, start_state, steps), modes=modes, lqr_modes=k,
                         spectral_radius=loop.spectral_radius(), margins=loop.margins(), loop=loop,
                         evaluations=len(cache))
