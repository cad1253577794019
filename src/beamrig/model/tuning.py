r"""Choosing the passivity gains (c0, c1): the slowest decay of the first K modes, fastest.

Objective.  For U = −c0 W − c1 W_t the closed loop's eigenvalues λ
(:func:`beamrig.model.modes.closed_loop_eigenvalues`) give each mode's decay
rate σ = −Re λ.  :func:`tune` maximises

.. math::

    f(c_0, c_1) = \min\{\sigma_k : \text{the first K beam modes and the base's mode}\},

the decay rate of the slowest of them (:func:`tuned_modes`; the base's mode
counts: a base ringing, or creeping back when overdamped, is a slow decay too).
The decay *rate*, not the damping ratio ζ, because what a rig user sees is the
2 % decay time ln(50)/σ of the slowest mode; maximising the smallest ζ would
favour the fast modes (a high mode reaches a given ζ with a much larger σ) and
leave the first mode, the one that rings longest, slow.

Constraint.  The unsaturated law must keep |U| ≤ ``control.force_limit`` for
the config's initial condition.  Along the law's trajectories
L = V + c0 W²/2 never increases (the energy scheme keeps this exactly), and
m W_t²/2 ≤ V, so for all t

.. math::

    |U| \le c_0|W| + c_1|W_t| \le \sqrt{2 c_0 L_0} + c_1\sqrt{2 L_0/m} =: B(L_0).

Gains with B(L_0) within the limit are admissible at once.  Otherwise the
energy scheme runs the unsaturated law from the initial condition (as
``beamrig simulate`` does, step ``time.dt``) until B(L_n) of the current L_n
falls below the largest |U| seen — later forces cannot exceed it, so that is the
exact maximum of the discrete run — or until ``time.duration``.

The sampled loop.  The rig runs the law at ``rig.rate_hz``, the force held over each
period, so the decay rates are those of the discretised closed loop
(:mod:`beamrig.model.sampled`), not of the continuous one: at 10 Hz the same gains damp
quite differently than at 1 kHz.  Beam modes above the loop's Nyquist frequency
cannot be damped by it (they alias) and are left out of the objective
(:attr:`TuneResult.excluded_modes` names them).

Search.  Gains are scaled by the beam's own units, c0_ref = (ε + m) ω1² and
c1_ref = (ε + m) ω1 (ω1 the first clamped-base frequency: the gains that make
the base a spring and a damper of the beam's size); a grid of 10^{±3} around
them, then Nelder–Mead in (log c0, log c1) from the best admissible grid point,
with the eigenproblems on at most :data:`SEARCH_NODES` nodes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from ..config import Config, replaced
from ..errors import ConfigError, NumericsError
from .energy_scheme import EnergyScheme
from .modes import clamped_frequencies
from .sampled import SampledLoop, above_nyquist

__all__ = ["SEARCH_DECADES", "GRID_POINTS", "CHECK_EVERY", "SEARCH_NODES", "tuned_modes",
           "slowest_decay", "reference_gains", "ForceCheck", "force_check", "TuneResult", "tune"]

SEARCH_DECADES = 3.0  #: grid ± this many decades around the reference gains
GRID_POINTS = 9  #: per axis
CHECK_EVERY = 25  #: steps between evaluations of the energy bound in the force run
#: The search solves its eigenproblems on at most this many nodes (a dense 2N eigenproblem
#: each: 4 ms at 41 nodes, 0.2 s at 161); the low modes it optimises have converged there
#: (aluminium strip: the first 5 within 1 %).  Decay rates are reported on the config's grid.
SEARCH_NODES = 41


def tuned_modes(modes: np.ndarray, count: int) -> np.ndarray:
    """The eigenvalues of the first ``count`` beam modes and the base's own mode.

    By interlacing (adding the base's degree of freedom to the clamped beam), the
    first K clamped-base modes and the base mode are the first K + 1 modes of the
    closed loop; an overdamped mode is a pair of real eigenvalues (both kept).
    ``modes`` is :func:`beamrig.model.modes.mode_list` (real ones first).
    """
    real = modes[modes.imag == 0.0]
    oscillatory = modes[modes.imag > 0.0][: max(count + 1 - real.size // 2, 0)]
    return np.concatenate([real, oscillatory])


def slowest_decay(modes: np.ndarray, count: int) -> float:
    """f: the smallest decay rate σ = −Re λ of :func:`tuned_modes`."""
    return float(-tuned_modes(modes, count).real.max())


def tuned_sampled(loop: SampledLoop, c0: float, c1: float, count: int) -> tuple[np.ndarray, np.ndarray]:
    """:func:`tuned_modes` of the sampled loop: (sampled λ, continuous λ) of the first
    ``count`` beam modes and the base's, those above the loop's Nyquist frequency left out."""
    lam_s, lam_c = loop.modes(c0, c1)
    real = np.nonzero(lam_c.imag == 0.0)[0]
    oscillatory = np.nonzero(lam_c.imag > 0.0)[0][: max(count + 1 - real.size // 2, 0)]
    index = np.concatenate([real, oscillatory])
    index = index[lam_c[index].imag < loop.nyquist]
    return lam_s[index], lam_c[index]


def sampled_decay(loop: SampledLoop, c0: float, c1: float, count: int) -> float:
    """f of the sampled loop: the smallest decay rate of :func:`tuned_sampled`."""
    lam_s, _ = tuned_sampled(loop, c0, c1, count)
    return float(-lam_s.real.max()) if lam_s.size else -math.inf


def loop_period(cfg: Config) -> float:
    """The rig's period 1/``rig.rate_hz`` in model time."""
    return cfg.scaling.time_from_si(1.0 / cfg.rig.rate_hz)


def reference_gains(cfg: Config) -> tuple[float, float]:
    """(c0_ref, c1_ref) = ((ε + m) ω1², (ε + m) ω1)."""
    eps, m = cfg.model.eps, cfg.model.base_mass
    omega1 = float(clamped_frequencies(eps, m, cfg.nodes)[0])
    mass = eps + m
    return mass * omega1**2, mass * omega1


@dataclass(frozen=True)
class ForceCheck:
    """max |U| of the unsaturated law from the initial condition, and how it was found."""

    max_abs_force: float
    bound: float  #: B(L_0), the energy bound
    simulated: bool  #: False when the bound alone showed the gains admissible
    exact: bool  #: the run reached the point where later forces cannot exceed the maximum


def force_check(cfg: Config, c0: float, c1: float, *, simulate: bool = False) -> ForceCheck:
    """max |U| for gains (c0, c1) from ``cfg``'s initial condition (see the module notes).

    Without ``simulate`` gains whose energy bound is within the limit are not
    simulated (``max_abs_force`` is then the bound).
    """
    run_cfg = replaced(cfg, {"control.c0": c0, "control.c1": c1, "sim.scheme": "energy",
                             "sim.base": "controlled"})
    plant = EnergyScheme(run_cfg)
    m = run_cfg.model.base_mass

    def bound() -> float:
        lyap = plant.storage() + 0.5 * c0 * plant.base_position**2
        return math.sqrt(2.0 * c0 * lyap) + c1 * math.sqrt(2.0 * lyap / m)

    initial = bound()
    limit = cfg.control.force_limit
    if initial <= limit and not simulate:
        return ForceCheck(max_abs_force=initial, bound=initial, simulated=False, exact=False)
    worst = 0.0
    for j in range(run_cfg.steps):
        worst = max(worst, abs(plant.step_collocated(c0, c1, math.inf)))
        if j % CHECK_EVERY == 0 and bound() <= worst:
            return ForceCheck(max_abs_force=worst, bound=initial, simulated=True, exact=True)
    return ForceCheck(max_abs_force=worst, bound=initial, simulated=True, exact=False)


@dataclass(frozen=True)
class TuneResult:
    c0: float
    c1: float
    decay_rate: float  #: f at the tuned gains (model units, 1/time)
    decay_rate_before: float  #: f at the config's gains
    force: ForceCheck  #: at the tuned gains
    modes: int  #: K
    evaluations: int  #: eigenvalue problems solved
    rate_hz: float = 0.0  #: the loop rate designed for (``rig.rate_hz``)
    period: float = 0.0  #: its period in model time
    #: beam modes (1-based) among the first K above the loop's Nyquist frequency: not tuned
    excluded_modes: tuple[int, ...] = ()


def tune(cfg: Config, modes: int = 2) -> TuneResult:
    """See :func:`_tune`; an eigenvalue problem that fails is a :class:`NumericsError`."""
    try:
        with np.errstate(over="ignore", invalid="ignore"):
            return _tune(cfg, modes)
    except np.linalg.LinAlgError as exc:
        raise NumericsError(f"tune: {exc}: model.eps, model.base_mass or the gains are too extreme "
                            "for the model matrices") from exc


def _tune(cfg: Config, modes: int) -> TuneResult:
    """(c0, c1) maximising :func:`sampled_decay` over the first ``modes`` modes, |U| within the limit.

    Raises
    ------
    ConfigError
        No admissible gains: even the smallest gains searched need more force than
        ``control.force_limit`` for this initial condition.
    """
    if modes < 1:
        raise ConfigError(f"--modes: must be >= 1, got {modes}")
    eps, m = cfg.model.eps, cfg.model.base_mass
    n = min(cfg.nodes, SEARCH_NODES)
    ref0, ref1 = reference_gains(cfg)
    period = loop_period(cfg)
    loop = SampledLoop(eps, m, n, period)
    excluded = tuple(int(k) for k in above_nyquist(eps, m, cfg.nodes, period) if k <= modes)
    cache: dict[tuple[float, float], float] = {}
    feasible: dict[tuple[float, float], ForceCheck] = {}

    def decay(p: np.ndarray) -> float:
        key = (float(p[0]), float(p[1]))
        if key not in cache:
            cache[key] = sampled_decay(loop, ref0 * 10 ** key[0], ref1 * 10 ** key[1], modes)
        return cache[key]

    def admissible(p: np.ndarray) -> bool:
        key = (float(p[0]), float(p[1]))
        if key not in feasible:
            feasible[key] = force_check(cfg, ref0 * 10 ** key[0], ref1 * 10 ** key[1])
        return feasible[key].max_abs_force <= cfg.control.force_limit

    axis = np.linspace(-SEARCH_DECADES, SEARCH_DECADES, GRID_POINTS)
    grid = [np.array([a, b]) for a in axis for b in axis]
    lowest = np.array([-SEARCH_DECADES, -SEARCH_DECADES])
    if not admissible(lowest):
        check = feasible[tuple(lowest)]
        raise ConfigError(
            f"tune: no admissible gains: even {_gains_text(cfg, ref0 * 10 ** lowest[0], ref1 * 10 ** lowest[1])} "
            f"({SEARCH_DECADES:g} decades below the beam's reference gains) need max |U| = "
            f"{_force_text(cfg, check.max_abs_force)} > {_limit_key(cfg)} = "
            f"{_force_text(cfg, cfg.control.force_limit)} for initial.shape_amplitude = "
            f"{cfg.initial.shape_amplitude:g}; raise the force limit or lower the amplitude")
    start = lowest
    for p in sorted(grid, key=decay, reverse=True):
        if decay(p) > 0 and admissible(p):
            start = p
            break

    if not decay(start) > -math.inf:
        raise ConfigError(f"rig.rate_hz: {cfg.rig.rate_hz:g} Hz resolves none of the modes to tune "
                          "for any gains searched (all above its Nyquist frequency); raise the loop rate")

    def cost(p: np.ndarray) -> float:
        return -decay(p) if admissible(p) else math.inf

    best = minimize(cost, start, method="Nelder-Mead",
                    options={"xatol": 1e-3, "fatol": 1e-12, "maxiter": 200,
                             "initial_simplex": [start, start + [0.25, 0.0], start + [0.0, 0.25]]})
    p = best.x if np.isfinite(best.fun) and -best.fun >= decay(start) else start
    c0, c1 = ref0 * 10 ** p[0], ref1 * 10 ** p[1]

    full = loop if n == cfg.nodes else SampledLoop(eps, m, cfg.nodes, period)  # the config's own grid

    return TuneResult(c0=float(c0), c1=float(c1), decay_rate=sampled_decay(full, c0, c1, modes),
                      decay_rate_before=sampled_decay(full, cfg.control.c0, cfg.control.c1, modes),
                      force=force_check(cfg, c0, c1, simulate=True), modes=modes, evaluations=len(cache),
                      rate_hz=cfg.rig.rate_hz, period=period, excluded_modes=excluded)


def _gains_text(cfg: Config, c0: float, c1: float) -> str:
    """Gains as the config gives them: N/m and N s/m for a physical config."""
    if cfg.model.physical is None:
        return f"c0 = {c0:.3g}, c1 = {c1:.3g}"
    scale = cfg.scaling
    return f"{scale.stiffness_to_si(c0):.3g} N/m, {scale.damping_to_si(c1):.3g} N s/m"


def _force_text(cfg: Config, force: float) -> str:
    if cfg.model.physical is None:
        return f"{force:.3g}"
    return f"{cfg.scaling.force_to_si(force):.3g} N"


def _limit_key(cfg: Config) -> str:
    return "control.physical.force_limit_N" if cfg.control.physical is not None else "control.force_limit"
