r"""Fit the beam model to identified modes: ε and the time unit, then the carriage mass.

**ε and T.**  The clamped-base frequencies of the model are :math:`f_k = \Omega_k(\varepsilon)
/(2\pi T)` (Ω_k from :func:`beamrig.model.modes.clamped_frequencies`, model units, on
``FIT_NODES`` nodes: P1 elements converge at second order, the first four modes are
within 0.06 % of the converged ones there, at any ε).  In logarithms :math:`\log f_k = \log\Omega_k(\varepsilon) -
\log 2\pi T`: for a given ε the best T is explicit (the mean), so the fit is a 1-D
search in log ε (a scan, then a bounded Brent refinement), weighted by each mode's
frequency uncertainty.  The *ratios* f_k/f_1 carry ε: for a slender beam (ε ≲ 1e-3)
they tend to the Euler–Bernoulli ones and ε is poorly determined — ``eps_std`` says so.
With one mode ε cannot be fitted; it is kept from the log's config.

**Base mass.**  Under a base force U the base moves by :math:`W = G(\omega)U` with
:math:`G = e^T(K - \Omega^2 M(m))^{-1}e\cdot s` (s the compliance unit L/κGA, Ω = ωT);
the chirp's measured :math:`|W/U|` (FFT of the chirp segment, averaged over log-spaced
bands) is fitted in log magnitude (soft-L1 loss) for m, and for s too when the log has no
``model.physical`` block (with L and ρA known, s = εT²/(ρA L)).  The structure gets the
identified mean ζ as hysteretic damping (K(1 + 2iζ̄)) so that resonances and
antiresonances stay finite.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..errors import BeamrigError
from ..model.fem import assemble
from ..units import angular_frequency_from_hz, frequency_to_hz

FIT_NODES = 161  #: nodes of the model the frequencies are fitted on (and 81, extrapolated)
EPS_RANGE = (1e-7, 10.0)  #: the ε searched
SCAN = 25  #: log-spaced ε of the first scan (on the coarser model)
SCAN_NODES = 81
BANDS = 40  #: log-spaced frequency bands of the chirp's FRF
ROBUST_SCALE = 0.05  #: log-magnitude residual beyond which a band counts as an outlier
EXTRA_MODES = 3  #: model modes beyond the identified ones a found mode may be matched to
MATCH_FLOOR = 0.01  #: relative σ floor of the matching cost (model error: tip mass, hold, grid)
GAP_COST = 0.1  #: a skipped model mode costs this (in floored σ²): with equal fits, no gap
#: relative σ floor of a frequency in the fit: what the model itself is worth for a real
#: beam (the extrapolated elements are within 3e-6 of the analytic beam for five modes; a
#: clamp is not perfectly rigid): a slender beam's ε, which moves f_k/f_1 by < 1e-6, is
#: then honestly undetermined instead of fitted to the model's own error
MODEL_FLOOR = 1e-5
DETERMINED = 3.0  #: a parameter is determined when its value exceeds this many σ
BOUND_MARGIN = 0.05  #: log ε this close to a bound of EPS_RANGE is "at the bound"
#: Euler–Bernoulli clamped–free f2/f1 ((4.6941/1.8751)²): shear lowers it, a tip mass raises it
EULER_BERNOULLI_RATIO = 6.2669


@dataclass(frozen=True)
class BeamFit:
    eps: float
    time_unit_s: float
    eps_std: float  #: 1-σ from the frequencies' uncertainty (inf: not determined)
    time_unit_std_s: float
    residual: float  #: RMS relative frequency residual of the fit (matched modes)
    model_hz: tuple[float, ...]  #: the fitted model's frequency of each identified mode
    numbers: tuple[int, ...] = ()  #: the model mode (1, 2, …) each identified mode is matched to
    eps_at_bound: bool = False  #: the best ε is at an end of ``EPS_RANGE``
    tip_mass: float = 0.0  #: μ = tip mass / (ρA L) the model had

    @property
    def gaps(self) -> list[int]:
        """Model modes below the highest matched one that were not found."""
        return sorted(set(range(1, max(self.numbers, default=0) + 1)) - set(self.numbers))

    @property
    def eps_determined(self) -> bool:
        return (not self.eps_at_bound and math.isfinite(self.eps_std)
                and self.eps > DETERMINED * self.eps_std)

    @property
    def eps_why(self) -> str:
        if len(self.numbers) < 2:
            return "one mode: its ratios to others fix eps, there are none"
        if self.eps_at_bound:
            return (f"the best eps is at the end of the searched range {EPS_RANGE[0]:g}–{EPS_RANGE[1]:g}"
                    " (no model beam has these frequency ratios)")
        if not self.eps_determined:
            return (f"eps_std {self.eps_std:.2g} is not well below eps {self.eps:.2g}: the frequency "
                    "ratios are Euler–Bernoulli's whatever eps (a slender beam)")
        return f"eps {self.eps:.4g} ± {self.eps_std:.2g}"


@lru_cache(maxsize=4)
def _pieces(nodes: int):
    """ε-independent sparse pieces of :func:`~beamrig.model.fem.assemble` on the free dofs
    (w and φ at nodes 0…N−2): M1, K1, G (φ rows, w columns), P (the shear's φ²)."""
    from scipy.sparse import csc_matrix

    mats = assemble(1.0, 0.0, nodes)
    free = slice(0, nodes - 1)
    k1 = mats.k1[free, free]
    return (csc_matrix(mats.mass[free, free]), csc_matrix(k1), csc_matrix(mats.coupling[free, free]),
            csc_matrix(mats.phi_stiffness - k1))


def _omegas(eps: float, tip: float, count: int, nodes: int) -> np.ndarray:
    """Ω_1…Ω_count of the clamped beam with φ kept (the banded form of the potential,
    2E = wᵀK1w − 2φᵀGw + φᵀ(εK1 + P)φ, φ carries no inertia): shift-invert Lanczos at 0
    instead of a dense eigensolve of the Schur complement (~50× faster at 161 nodes)."""
    from scipy.sparse import bmat, csc_matrix
    from scipy.sparse.linalg import eigsh

    m1, k1, g, p = _pieces(nodes)
    n = nodes - 1
    mass_w = (m1 * eps).tolil()
    mass_w[0, 0] += eps * tip  # the tip mass at x = 0, in model units (as plant.tip_mass)
    stiff = bmat([[k1, -g.T], [-g, k1 * eps + p]], format="csc")
    mass = bmat([[mass_w.tocsc(), None], [None, csc_matrix((n, n))]], format="csc")
    nu = eigsh(stiff, k=count, M=mass, sigma=0.0, which="LM", return_eigenvectors=False, tol=1e-9)
    return np.sqrt(np.sort(nu))


def _log_omegas(eps: float, count: int, tip: float = 0.0, nodes: int = FIT_NODES) -> np.ndarray:
    """log Ω_1…Ω_count of the clamped beam with a tip mass εμ at x = 0: P1 elements on 161 and 81
    nodes, Richardson-extrapolated (the error is O(h²): the extrapolation leaves < 1e-6 for
    the first six modes at ε = 0.2, where 161 nodes alone are 6e-4 off for mode 4).  The scan
    uses 81 and 41 (≈ 1e-5)."""
    fine = _omegas(eps, tip, count, nodes)
    coarse = _omegas(eps, tip, count, (nodes + 1) // 2)
    return np.log((4.0 * fine - coarse) / 3.0)


def _assignment(log_f: np.ndarray, lo: np.ndarray) -> tuple[tuple[int, ...], float]:
    """The model modes (0-based, increasing, gaps allowed) that fit log f best up to a common
    offset, with ``MATCH_FLOOR`` as each mode's σ, and that cost."""
    from itertools import combinations

    best, best_cost = tuple(range(log_f.size)), math.inf
    for combo in combinations(range(lo.size), log_f.size):
        r = lo[list(combo)] - log_f
        cost = float(np.sum((r - r.mean()) ** 2)) / MATCH_FLOOR ** 2
        cost += GAP_COST * (combo[-1] + 1 - log_f.size)
        if cost < best_cost:
            best, best_cost = combo, cost
    return best, best_cost


def _chi2_quantile(dof: int) -> float:
    from scipy.stats import chi2

    return float(chi2.ppf(0.95, dof))


def fit_eps_time(hz: np.ndarray, hz_std: np.ndarray, eps_guess: float, tip_mass: float = 0.0) -> BeamFit:
    """ε and T from clamped-base frequencies (Hz, ascending) and their 1-σ uncertainties, each
    mode matched to a model mode number by its frequency ratios (:func:`_assignment`: a mode
    the experiment missed is a gap); ``tip_mass`` μ = M_tip/(ρA L)."""
    from scipy.optimize import minimize_scalar

    hz = np.asarray(hz, float)
    k = hz.size
    n_model = k + EXTRA_MODES
    rel = np.maximum(np.asarray(hz_std, float) / hz, MODEL_FLOOR)
    weight = 1.0 / rel ** 2
    log_f = np.log(hz)

    def residual(log_eps: float, combo, nodes: int = FIT_NODES) -> tuple[float, np.ndarray, float]:
        lo = _log_omegas(math.exp(log_eps), n_model, tip_mass, nodes)[list(combo)]
        log_2pit = np.sum(weight * (lo - log_f)) / np.sum(weight)
        r = lo - log_2pit - log_f
        return float(np.sum(weight * r * r)), r, log_2pit

    at_bound = False
    if k == 1:
        eps = eps_guess
        combo = (0,)
        _, r, log_2pit = residual(math.log(eps), combo)
        eps_std = math.inf
    else:
        grid = np.linspace(math.log(EPS_RANGE[0]), math.log(EPS_RANGE[1]), SCAN)
        models = [_log_omegas(math.exp(g), n_model, tip_mass, SCAN_NODES) for g in grid]
        combos = [_assignment(log_f, lo) for lo in models]
        # the assignment by the floored cost, then the weighted fit among the best assignments
        floor_best = min(c for _, c in combos)
        costs = [residual(g, c, SCAN_NODES)[0] if cost <= floor_best + 10.0 else math.inf
                 for g, (c, cost) in zip(grid, combos)]
        i = int(np.argmin(costs))
        combo = combos[i][0]
        lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, SCAN - 1)]
        best = minimize_scalar(lambda g: residual(g, combo)[0], bounds=(lo, hi), method="bounded",
                               options={"xatol": 1e-4})
        log_eps = float(best.x)
        at_bound = (log_eps - grid[0] < BOUND_MARGIN) or (grid[-1] - log_eps < BOUND_MARGIN)
        eps = math.exp(log_eps)
        _, r, log_2pit = residual(log_eps, combo)
        # Gauss–Newton covariance of (log ε, log 2πT): J = [d log Ω_k/d log ε, −1]
        h = 1e-4
        slope = (_log_omegas(math.exp(log_eps + h), n_model, tip_mass)
                 - _log_omegas(math.exp(log_eps - h), n_model, tip_mass))[list(combo)] / (2 * h)
        jac = np.column_stack([slope, -np.ones(k)])
        info = jac.T @ (weight[:, None] * jac)
        # the frequencies' σ are calibrated (``era.refine``): the covariance is scaled by the
        # misfit only when the model evidently does not fit them (χ² beyond its 95 % quantile:
        # a tip mass not given, a clamp that is not rigid), then by χ²/dof
        dof = k - 2
        chi2 = float(np.sum(weight * r * r))
        scale = chi2 / dof if dof > 0 and chi2 > _chi2_quantile(dof) else 1.0
        try:
            cov = np.linalg.inv(info) * scale
            eps_std = eps * math.sqrt(cov[0, 0]) if cov[0, 0] >= 0 else math.inf
        except np.linalg.LinAlgError:
            eps_std = math.inf
    time_unit = math.exp(log_2pit) / (2 * math.pi)
    t_rel = math.sqrt(1.0 / float(np.sum(weight)))  # the mean's σ, relative
    if k > 1 and math.isfinite(eps_std):  # T shares the fit with ε: its marginal σ
        t_rel = math.sqrt(max(cov[1, 1], t_rel ** 2))
    model = frequency_to_hz(np.exp(_log_omegas(eps, n_model, tip_mass)[list(combo)]), time_unit)
    return BeamFit(eps=eps, time_unit_s=time_unit, eps_std=eps_std,
                   time_unit_std_s=time_unit * t_rel, residual=float(np.sqrt(np.mean(r * r))),
                   model_hz=tuple(float(v) for v in model), numbers=tuple(c + 1 for c in combo),
                   eps_at_bound=at_bound, tip_mass=tip_mass)


@dataclass(frozen=True)
class MassFit:
    base_mass: float  #: m, model units
    base_mass_std: float  #: its 1-σ (Gauss–Newton at the solution, robust residual scale)
    compliance_unit: float  #: s = L/κGA in m/N
    residual: float  #: median absolute log-magnitude residual of |W/U| over the bands
    bands: int


def frf_bands(w: np.ndarray, u: np.ndarray, dt: float, f0: float, f1: float) -> tuple[np.ndarray, np.ndarray]:
    """Band-averaged |W/U| of a chirp segment: (centre frequencies Hz, magnitudes)."""
    n = w.size
    fw, fu = np.fft.rfft(w - w.mean()), np.fft.rfft(u - u.mean())
    freq = np.fft.rfftfreq(n, dt)
    edges = np.geomspace(f0 * 1.1, f1 * 0.9, BANDS + 1)
    centres, mags = [], []
    for a, b in zip(edges[:-1], edges[1:]):
        sel = (freq >= a) & (freq < b)
        if np.count_nonzero(sel) and np.sum(np.abs(fu[sel]) ** 2) > 0:
            h = np.sum(fw[sel] * np.conj(fu[sel])) / np.sum(np.abs(fu[sel]) ** 2)  # H1 estimate
            centres.append(math.sqrt(a * b))
            mags.append(abs(h))
    if len(centres) < 3:
        raise BeamrigError(f"chirp {f0:g}–{f1:g} Hz too short for a frequency response")
    return np.array(centres), np.array(mags)


def base_compliance(eps: float, base_mass: float, omega: np.ndarray, zeta: float,
                    tip_mass: float = 0.0) -> np.ndarray:
    """|G(Ω)| = |e^T (K(1 + 2iζ) − Ω² M(m))^{-1} e| in model units, per Ω (a tip mass εμ at x = 0)."""
    mats = assemble(eps, 0.0, FIT_NODES)
    mats.mass[0, 0] += eps * tip_mass
    e = np.zeros(FIT_NODES)
    e[-1] = 1.0
    out = np.empty(omega.size)
    k = mats.stiffness * (1.0 + 2j * zeta)
    for i, om in enumerate(omega):
        g0 = np.linalg.solve(k - om * om * mats.mass, e)[-1]
        out[i] = abs(g0 / (1.0 - om * om * base_mass * g0))  # Sherman–Morrison for m e eᵀ
    return out


def fit_base_mass(hz: np.ndarray, mag: np.ndarray, eps: float, time_unit_s: float, zeta: float,
                  compliance_unit: float | None, m_guess: float, tip_mass: float = 0.0) -> MassFit:
    """m (and s when ``compliance_unit`` is None) from the band magnitudes |W/U|."""
    from scipy.optimize import least_squares

    omega = angular_frequency_from_hz(hz, time_unit_s)
    log_mag = np.log(mag)
    fixed = compliance_unit is not None

    def resid(p: np.ndarray) -> np.ndarray:
        m = math.exp(p[0])
        s = compliance_unit if fixed else math.exp(p[1])
        return np.log(s * base_compliance(eps, m, omega, zeta, tip_mass)) - log_mag

    # start s from the rigid-body line |W/U| ≈ s/((ε + m)Ω²) at the lowest band
    s0 = compliance_unit if fixed else mag[0] * (eps + m_guess) * omega[0] ** 2
    p0 = np.array([math.log(max(m_guess, 1e-12))] + ([] if fixed else [math.log(s0)]))
    # robust (soft-L1) loss: a band that holds a resonance or an antiresonance averages
    # the measured |W/U| over a peak the model evaluates at one frequency
    sol = least_squares(resid, p0, method="trf", loss="soft_l1", f_scale=ROBUST_SCALE)
    m = math.exp(sol.x[0])
    s = compliance_unit if fixed else math.exp(sol.x[1])
    # σ of log m from JᵀJ and a robust residual scale (1.4826 × median |r|: the outlier
    # bands the soft-L1 loss discounts do not inflate it); m·σ is the 1-σ of m
    scale = 1.4826 * float(np.median(np.abs(sol.fun)))
    try:
        cov = np.linalg.inv(sol.jac.T @ sol.jac) * scale * scale
        m_std = m * math.sqrt(max(cov[0, 0], 0.0))
    except np.linalg.LinAlgError:
        m_std = math.inf
    return MassFit(base_mass=m, base_mass_std=m_std, compliance_unit=s, residual=float(np.median(np.abs(sol.fun))),
                   bands=int(hz.size))
