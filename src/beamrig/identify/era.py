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
the tip displacement's periodogram (:func:`peaks`); the spread between two orders (n and n + 4) is the
confidence reported for each mode (the stabilisation-diagram criterion).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import BeamrigError

MAX_ZETA = 0.3  #: poles more damped than this are noise, not beam modes
#: poles this slightly growing still count: an undamped mode (the simulated plant) within noise
ZETA_FLOOR = -1e-3
MATCH = 0.05  #: a pole belongs to a periodogram peak within this relative distance (or 2 bins)
SAMPLES_PER_PERIOD = 6  #: decimate to at least this many samples per period of the top mode
MAX_ROWS = 240  #: most Hankel block rows (the SVD is (rows·outputs) × columns)
COLUMN_FACTOR = 20  #: Hankel columns per block row (averaging over the record)


@dataclass(frozen=True)
class Mode:
    hz: float
    zeta: float
    hz_std: float  #: spread between two model orders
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
    """The ``count`` lowest modes of a multi-output free decay ``y`` (outputs × samples)."""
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
    sets = [_matched(era(y, dt, o, rows, columns), targets, resolution) for o in (order, order + 4)]
    modes = []
    for (f, z), (f2, z2) in zip(*sets):
        if np.isfinite(f):
            spread_f = abs(f2 - f) if np.isfinite(f2) else abs(f) * MATCH
            spread_z = abs(z2 - z) if np.isfinite(z2) else abs(z)
            modes.append(Mode(float(f), float(z), float(spread_f), float(spread_z)))
    if not modes:
        raise BeamrigError("no stable mode found in the free decay")
    return modes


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
