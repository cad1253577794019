r"""Modal parameters of a free decay: the Eigensystem Realization Algorithm (ERA).

Why ERA (Juang & Pappa 1985): a free decay of a linear structure is an impulse response,
:math:`y_k = C A^k x_0`; ERA recovers (A, C) from the block-Hankel matrix of the samples
by one SVD (here through its Gram matrix), for all outputs at once (w(0) and φ(0) see every mode, with different
weights), and gives each mode's frequency and damping from the eigenvalues of A,
:math:`\lambda = \ln z/\Delta t`, f = |λ|/2π, ζ = −Re λ/|λ|.  An FFT with half-power
fits needs ≳ 1/(ζ f) seconds of record per mode and is biased by leakage for the light
damping of a metal beam; Prony is the single-output, noise-sensitive ancestor of ERA.

Noise shows up as extra singular values, so the model order is over-specified
(4K states for K modes) and the physical poles are the ones that match the peaks of
the tip displacement's periodogram (:func:`peaks`).

**Refinement and uncertainty** (:func:`refine`).  ERA's poles start a nonlinear least-squares
fit of the decay itself, y_p(t) = Σ_k e^{−σ_k t}(a_pk cos ω_k t + b_pk sin ω_k t) + c_p on the
samples ERA used (decimated by a zero-phase FIR filter, which keeps the poles; variable
projection: the amplitudes are solved linearly for each (σ, ω), a few Gauss–Newton steps with
Kaufman's Jacobian;
ERA's other lightly damped poles are fitted along, so that they do not bias the modes),
the maximum-likelihood estimate for white sensor noise.  Its 1-σ uncertainties are the
Gauss–Newton covariance (JᵀWJ)⁻¹ of (σ_k, ω_k) with, for mode k, each output weighted by
the residual's power spectral density *near f_k* (Welch, the mean over f_k ± 15 % or ± 8
bins, without the notch the fit leaves at f_k): the noise that competes with that mode, not
the unmodelled higher modes elsewhere in the band.
(f, ζ) and their σ follow from λ = −σ + iω by first-order propagation.  Measured coverage
(``tests/identify/test_uncertainty.py``): over seeded synthetic decays of a known beam the
truth lies within ±1 σ in the fraction the test reports (nominal 68 %).  The spread between
two ERA orders (the stabilisation-diagram criterion), which this replaces, understated
the error up to 90-fold.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import BeamrigError

MAX_ZETA = 0.3  #: poles more damped than this are noise, not beam modes
#: poles this slightly growing still count: an undamped mode (the simulated plant) within noise
ZETA_FLOOR = -1e-3
NUISANCE_ZETA = 0.05  #: other ERA poles at most this damped are fitted along (:func:`_nuisance`)
WELCH_SEGMENT = 1024  #: samples per Welch segment of the residual's density
NOISE_BAND = 0.15  #: the residual's density is taken within ± this fraction of a mode's frequency
NOISE_BINS = 8  #: or ± this many Welch bins, whichever is wider
GN_STEPS = 8  #: most Gauss–Newton steps of the refinement
MATCH = 0.05  #: a pole belongs to a periodogram peak within this relative distance (or 2 bins)
SAMPLES_PER_PERIOD = 6  #: decimate to at least this many samples per period of the top mode
MAX_ROWS = 240  #: most Hankel block rows (the SVD is (rows·outputs) × columns)
COLUMN_FACTOR = 20  #: Hankel columns per block row (averaging over the record)


@dataclass(frozen=True)
class Mode:
    hz: float
    zeta: float
    hz_std: float  #: 1-σ (least-squares covariance with the local noise density, :func:`refine`)
    zeta_std: float


def peaks(y: np.ndarray, dt: float, count: int) -> tuple[np.ndarray, float]:
    """Frequencies (Hz) of the ``count`` lowest periodogram peaks of ``y[0]`` (Welch) that stand
    out of their neighbourhood by a factor e² in power, and the periodogram's resolution (Hz)."""
    from scipy.signal import find_peaks, welch

    n = y.shape[1]
    freq, power = welch(y[0], fs=1.0 / dt, nperseg=min(n, 1 << int(np.log2(max(n // 4, 16)))))
    log_power = np.log(power[1:] + 1e-300)
    found, _ = find_peaks(log_power, prominence=2.0)  # e² ≈ 7× above the neighbours
    if found.size == 0:
        raise BeamrigError("no resonance in the tip signal: no free decay in the log?")
    return freq[1:][np.sort(found)[:count]], float(freq[1] - freq[0])


def era(y: np.ndarray, dt: float, order: int, rows: int, columns: int) -> np.ndarray:
    r"""Continuous-time eigenvalues λ (1/s) of an ``order``-state ERA realisation of ``y``.

    :math:`H_0 = [y_{i+j}]`, :math:`H_1 = [y_{i+j+1}]` (``rows`` block rows of the p outputs,
    ``columns`` columns); with :math:`H_0 \approx U_n S_n V_n^T`,
    :math:`A = S_n^{-1/2} U_n^T H_1 V_n S_n^{-1/2}` and :math:`\lambda = \ln z(A)/\Delta t`.
    """
    p = y.shape[0]
    h0 = np.empty((rows * p, columns))
    h1 = np.empty((rows * p, columns))
    for i in range(rows):
        h0[i * p:(i + 1) * p] = y[:, i:i + columns]
        h1[i * p:(i + 1) * p] = y[:, i + 1:i + 1 + columns]
    # the SVD of H0 through its Gram matrix, H0 H0ᵀ = U S² Uᵀ (rows·p square: ~10× cheaper
    # than an SVD of the wide H0), and A = S^-1/2 Uᵀ H1 V S^-1/2 with V = H0ᵀ U S⁻¹
    from scipy.linalg import eigh

    size = rows * p
    s2, u = eigh(h0 @ h0.T, subset_by_index=[max(0, size - order), size - 1])
    s2, u = s2[::-1], u[:, ::-1]
    order = min(order, int(np.sum(s2 > s2[0] * 1e-20)))
    s = np.sqrt(s2[:order])
    un = u[:, :order]
    a = (un.T @ (h1 @ h0.T) @ un) / (np.sqrt(s)[:, None] * (s ** 1.5)[None, :])
    z = np.linalg.eigvals(a).astype(complex)
    return np.log(z[np.abs(z) > 0]) / dt


def free_decay_modes(y: np.ndarray, dt: float, count: int) -> list[Mode]:
    """The ``count`` lowest modes of a multi-output free decay ``y`` (outputs × samples).

    On one BLAS thread (see :func:`beamrig.identify.identify`: small matrices, threads that
    spin against each other on a busy host)."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1):
        return _free_decay_modes(y, dt, count)


def _free_decay_modes(y: np.ndarray, dt: float, count: int) -> list[Mode]:
    from scipy.signal import decimate

    y = np.asarray(y, float)
    y = (y - y.mean(axis=1, keepdims=True))
    y /= np.maximum(y.std(axis=1, keepdims=True), 1e-300)  # w and φ on one footing
    targets, resolution = peaks(y, dt, count)
    q = max(1, int(1.0 / (dt * SAMPLES_PER_PERIOD * targets[-1])))
    if q > 1:  # zero-phase FIR filter: decay rates below the cut-off are kept
        y = decimate(y, q, ftype="fir", zero_phase=True, axis=1)
        dt *= q
    n = y.shape[1]
    rows = int(min(MAX_ROWS, max(4 * count, np.ceil(2.0 / (targets[0] * dt)))))
    columns = min(n - rows - 1, COLUMN_FACTOR * rows)
    if columns < rows:
        raise BeamrigError(f"free decay too short: {n} samples after decimation for "
                           f"{rows} Hankel rows")
    order = 4 * count
    lam = era(y, dt, order, rows, columns)
    poles = [(f, z) for f, z in _matched(lam, targets, resolution) if np.isfinite(f)]
    if not poles:
        raise BeamrigError("no stable mode found in the free decay")
    return refine(y, dt, poles, _nuisance(lam, poles))[:len(poles)]


def _nuisance(lam: np.ndarray, poles: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """ERA's other lightly damped poles (a mode not asked for, the hold's base mode): fitted
    along with the modes, so that they do not bias them."""
    lam = lam[lam.imag > 0]
    hz, zeta = np.abs(lam) / (2 * np.pi), -lam.real / np.abs(lam)
    taken = np.array([p[0] for p in poles])
    keep = (zeta > ZETA_FLOOR) & (zeta < NUISANCE_ZETA)
    keep &= np.array([np.all(np.abs(f - taken) > MATCH * taken) for f in hz], dtype=bool)
    return [(float(f), float(z)) for f, z in zip(hz[keep], zeta[keep])]


def _basis(t: np.ndarray, sigma: np.ndarray, omega: np.ndarray) -> np.ndarray:
    env = np.exp(-np.outer(t, sigma))
    phase = np.outer(t, omega)
    return np.hstack([env * np.cos(phase), env * np.sin(phase), np.ones((t.size, 1))])


def _parts(params: np.ndarray, t: np.ndarray, y: np.ndarray):
    """For the poles in ``params`` (σ…, ω…): the basis, its orthonormal Q, the best amplitudes
    and the residuals (samples × outputs)."""
    k = params.size // 2
    basis = _basis(t, params[:k], params[k:])
    q, _ = np.linalg.qr(basis)
    coef, *_ = np.linalg.lstsq(basis, y.T, rcond=None)
    return basis, q, coef, y.T - basis @ coef


def _jacobian(params: np.ndarray, t: np.ndarray, parts) -> np.ndarray:
    """Kaufman's Jacobian of the projected residuals, −P⊥ (∂Φ/∂θ_j) c, rows as the residuals
    are raveled (outputs × samples); with it (JᵀJ)⁻¹ is the Gauss–Newton covariance of the poles
    with the amplitudes marginalised out."""
    basis, q, coef, _ = parts
    k = params.size // 2
    outputs = coef.shape[1]
    jac = np.empty((outputs, t.size, 2 * k))
    for j in range(k):
        ec, es = basis[:, j] * t, basis[:, k + j] * t  # t e^{−σt} cos, t e^{−σt} sin
        a, b = coef[j], coef[k + j]
        for col, d in ((j, -np.outer(ec, a) - np.outer(es, b)),  # ∂/∂σ
                       (k + j, -np.outer(es, a) + np.outer(ec, b))):  # ∂/∂ω
            jac[:, :, col] = -(d - q @ (q.T @ d)).T
    return jac


def refine(y: np.ndarray, dt: float, poles: list[tuple[float, float]],
           nuisance: list[tuple[float, float]] = ()) -> list[Mode]:
    """Modes from a least-squares fit of the decay ``y`` started at ERA's ``poles`` (Hz, ζ),
    with their 1-σ uncertainties (the module docstring); ``nuisance`` poles are fitted too
    and returned after them."""
    from scipy.signal import welch

    poles = [*poles, *nuisance]
    t = np.arange(y.shape[1]) * dt
    hz = np.array([p[0] for p in poles])
    zeta = np.array([p[1] for p in poles])
    w = 2 * np.pi * hz
    x0 = np.concatenate([zeta * w, w * np.sqrt(np.maximum(1 - zeta ** 2, 0.0))])
    k = hz.size
    scale = np.maximum(np.array([noise_of(row) for row in y]), 1e-12 * np.abs(y).max())
    ys = y / scale[:, None]
    lower = np.concatenate([np.full(k, -1e-3) * w, x0[k:] * (1 - MATCH)])
    upper = np.concatenate([MAX_ZETA * w, x0[k:] * (1 + MATCH)])
    p = _gauss_newton(np.clip(x0, lower, upper), t, ys, lower, upper)
    final = _parts(p, t, ys)
    resid = final[3].T
    jac = _jacobian(p, t, final)
    freq, power = welch(resid, fs=1.0 / dt, nperseg=min(t.size, WELCH_SEGMENT), axis=1)
    bin_hz = freq[1] - freq[0]
    modes = []
    for i in range(k):
        sigma, omega = p[i], p[k + i]
        lam = float(np.hypot(sigma, omega))
        # the band around the mode, without the notch the fit leaves at its own frequency
        offset = np.abs(freq - omega / (2 * np.pi))
        band = max(NOISE_BAND * omega / (2 * np.pi), NOISE_BINS * bin_hz)
        near = (offset <= band) & (offset > 2 * bin_hz) & (freq > 0)
        # white-noise variance equivalent to the residual's density near this mode (the mean:
        # Welch's estimate is unbiased, its median is not)
        var = np.mean(power[:, near], axis=1) / (2 * dt) if near.any() else resid.var(axis=1)
        info = sum(jac[o].T @ jac[o] / max(var[o], 1e-300) for o in range(y.shape[0]))
        try:
            cov = np.linalg.inv(info)
        except np.linalg.LinAlgError:
            cov = np.full((2 * k, 2 * k), np.inf)
        c = cov[np.ix_([i, k + i], [i, k + i])]
        d_f = np.array([sigma, omega]) / (2 * np.pi * lam)
        d_z = np.array([omega * omega, -sigma * omega]) / lam ** 3
        modes.append(Mode(lam / (2 * np.pi), sigma / lam, float(np.sqrt(max(d_f @ c @ d_f, 0.0))),
                          float(np.sqrt(max(d_z @ c @ d_z, 0.0)))))
    return modes


def _gauss_newton(p: np.ndarray, t: np.ndarray, y: np.ndarray, lower: np.ndarray,
                  upper: np.ndarray) -> np.ndarray:
    """Damped Gauss–Newton on the projected residuals from ERA's poles (already close: a few
    steps), each step halved until the cost falls, kept within the bounds."""
    parts = _parts(p, t, y)
    cost = float(np.sum(parts[3] ** 2))
    for _ in range(GN_STEPS):
        jac = _jacobian(p, t, parts).reshape(-1, p.size)
        step = np.linalg.lstsq(jac, -parts[3].T.ravel(), rcond=None)[0]
        for _ in range(20):
            trial = np.clip(p + step, lower, upper)
            trial_parts = _parts(trial, t, y)
            trial_cost = float(np.sum(trial_parts[3] ** 2))
            if trial_cost <= cost:
                break
            step /= 2
        else:
            return p
        converged = np.max(np.abs(trial - p) / np.maximum(np.abs(p), 1e-12)) < 1e-9
        p, parts, cost = trial, trial_parts, trial_cost
        if converged:
            break
    return p


def noise_of(row: np.ndarray) -> float:
    """σ of white noise on a smooth signal, from the third difference (√20 σ for white noise)."""
    d3 = np.diff(row, 3)
    return float(1.4826 * np.median(np.abs(d3 - np.median(d3))) / np.sqrt(20.0)) if d3.size else 0.0


def _matched(lam: np.ndarray, targets: np.ndarray, resolution: float) -> list[tuple[float, float]]:
    """For each target peak, the nearest physical pole (f, ζ) within ``MATCH`` of it or two
    periodogram bins, whichever is wider; else (nan, nan)."""
    lam = lam[lam.imag > 0]
    hz = np.abs(lam) / (2 * np.pi)
    zeta = -lam.real / np.abs(lam)
    ok = (zeta > ZETA_FLOOR) & (zeta < MAX_ZETA)
    out = []
    for f in targets:
        dist = np.where(ok, np.abs(hz - f), np.inf)
        i = int(np.argmin(dist)) if dist.size else -1
        near = i >= 0 and dist[i] < max(MATCH * f, 2.0 * resolution)
        out.append((hz[i], zeta[i]) if near else (np.nan, np.nan))
    return out
