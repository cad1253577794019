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

import numpy as np

from ..errors import BeamrigError
from ..model.fem import assemble

FIT_NODES = 161  #: nodes of the model the frequencies are fitted on
EPS_RANGE = (1e-7, 10.0)  #: the ε searched
SCAN = 33  #: log-spaced ε of the first scan
BANDS = 40  #: log-spaced frequency bands of the chirp's FRF
ROBUST_SCALE = 0.05  #: log-magnitude residual beyond which a band counts as an outlier


@dataclass(frozen=True)
class BeamFit:
    eps: float
    time_unit_s: float
    eps_std: float  #: 1-σ from the frequencies' uncertainty (inf: not determined)
    time_unit_std_s: float
    residual: float  #: RMS relative frequency residual of the fit
    model_hz: tuple[float, ...]  #: the fitted model's clamped frequencies


def _log_omegas(eps: float, count: int) -> np.ndarray:
    """log Ω_1…Ω_count of the clamped beam: :func:`~beamrig.model.modes.clamped_frequencies`'s
    problem, solved for the lowest ``count`` eigenvalues only (a fit evaluates it ~50 times)."""
    from scipy.linalg import eigh

    mats = assemble(eps, 0.0, FIT_NODES)
    omega2 = eigh(mats.stiffness[:-1, :-1], mats.mass[:-1, :-1], eigvals_only=True,
                  subset_by_index=[0, count - 1])
    return 0.5 * np.log(omega2)


def fit_eps_time(hz: np.ndarray, hz_std: np.ndarray, eps_guess: float) -> BeamFit:
    """ε and T from clamped-base frequencies (Hz) and their 1-σ uncertainties."""
    from scipy.optimize import minimize_scalar

    hz = np.asarray(hz, float)
    k = hz.size
    rel = np.maximum(np.asarray(hz_std, float) / hz, 1e-6)  # relative σ, floored at 1 ppm
    weight = 1.0 / rel ** 2
    log_f = np.log(hz)

    def residual(log_eps: float) -> tuple[float, np.ndarray, float]:
        lo = _log_omegas(math.exp(log_eps), k)
        log_2pit = np.sum(weight * (lo - log_f)) / np.sum(weight)
        r = lo - log_2pit - log_f
        return float(np.sum(weight * r * r)), r, log_2pit

    if k == 1:
        eps = eps_guess
        _, r, log_2pit = residual(math.log(eps))
        eps_std = math.inf
    else:
        grid = np.linspace(math.log(EPS_RANGE[0]), math.log(EPS_RANGE[1]), SCAN)
        costs = [residual(g)[0] for g in grid]
        i = int(np.argmin(costs))
        lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, SCAN - 1)]
        best = minimize_scalar(lambda g: residual(g)[0], bounds=(lo, hi), method="bounded",
                               options={"xatol": 1e-6})
        log_eps = float(best.x)
        eps = math.exp(log_eps)
        _, r, log_2pit = residual(log_eps)
        # Gauss–Newton covariance of (log ε, log 2πT): J = [d log Ω_k/d log ε, −1]
        h = 1e-4
        slope = (_log_omegas(math.exp(log_eps + h), k) - _log_omegas(math.exp(log_eps - h), k)) / (2 * h)
        jac = np.column_stack([slope, -np.ones(k)])
        info = jac.T @ (weight[:, None] * jac)
        dof = k - 2
        scale = max(1.0, float(np.sum(weight * r * r)) / dof) if dof > 0 else 1.0
        try:
            cov = np.linalg.inv(info) * scale
            eps_std = eps * math.sqrt(max(cov[0, 0], 0.0))
        except np.linalg.LinAlgError:
            eps_std = math.inf
    time_unit = math.exp(log_2pit) / (2 * math.pi)
    t_rel = math.sqrt(1.0 / float(np.sum(weight)))  # the mean's σ, relative
    model = np.exp(_log_omegas(eps, k)) / (2 * math.pi * time_unit)
    return BeamFit(eps=eps, time_unit_s=time_unit, eps_std=eps_std,
                   time_unit_std_s=time_unit * t_rel, residual=float(np.sqrt(np.mean(r * r))),
                   model_hz=tuple(float(v) for v in model))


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


def base_compliance(eps: float, base_mass: float, omega: np.ndarray, zeta: float) -> np.ndarray:
    """|G(Ω)| = |e^T (K(1 + 2iζ) − Ω² M(m))^{-1} e| in model units, per Ω."""
    mats = assemble(eps, 0.0, FIT_NODES)
    e = np.zeros(FIT_NODES)
    e[-1] = 1.0
    out = np.empty(omega.size)
    k = mats.stiffness * (1.0 + 2j * zeta)
    for i, om in enumerate(omega):
        g0 = np.linalg.solve(k - om * om * mats.mass, e)[-1]
        out[i] = abs(g0 / (1.0 - om * om * base_mass * g0))  # Sherman–Morrison for m e eᵀ
    return out


def fit_base_mass(hz: np.ndarray, mag: np.ndarray, eps: float, time_unit_s: float, zeta: float,
                  compliance_unit: float | None, m_guess: float) -> MassFit:
    """m (and s when ``compliance_unit`` is None) from the band magnitudes |W/U|."""
    from scipy.optimize import least_squares

    omega = 2 * math.pi * hz * time_unit_s
    log_mag = np.log(mag)
    fixed = compliance_unit is not None

    def resid(p: np.ndarray) -> np.ndarray:
        m = math.exp(p[0])
        s = compliance_unit if fixed else math.exp(p[1])
        return np.log(s * base_compliance(eps, m, omega, zeta)) - log_mag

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
