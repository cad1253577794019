r"""Start-up design of the modal observer: reduced model, exact discretisation, Kalman gain.

Model (the plant's ``energy`` scheme, :mod:`beamrig.model.fem`): nodes 0…N−1, tip
to base; split into the N−1 non-base nodes I and the base node b, whose position W
the encoder measures and the observer takes as a prescribed input.  The rows I of
:math:`M\ddot w + Kw = e_N U` do not involve U or the base mass:

.. math::

    M_{II}\ddot w_I + M_{Ib}\ddot W + K_{II} w_I + K_{Ib} W = 0 .

The consistent mass couples the base through :math:`M_{Ib}` (one entry, εΔx/6), so
the shifted coordinates :math:`y = w_I + sW`, :math:`s = M_{II}^{-1}M_{Ib}` (zero
for a lumped mass), remove Ẅ:

.. math::

    M_{II}\ddot y + K_{II} y = g\,W,\qquad g = K_{II}s - K_{Ib}.

With the clamped-base modes :math:`K_{II}\Phi = M_{II}\Phi\Omega^2`,
:math:`\Phi^T M_{II}\Phi = I`, the first K of them, q = Φ_Kᵀ M_II y:
:math:`\ddot q = -\Omega_K^2 q + \Phi_K^T g\,W`.  The discarded modes respond
quasi-statically (residual flexibility, :math:`(K_{II}^{-1} - \Phi_K\Omega_K^{-2}\Phi_K^T)gW`);
since a rigid translation costs no strain (:math:`K_{II}\mathbf 1 = -K_{Ib}`),
:math:`K_{II}^{-1}g = s + \mathbf 1` and the shape becomes

.. math::

    \hat w_I = \Phi_K q + d\,W,\qquad d = \mathbf 1 - \Phi_K\Omega_K^{-2}\Phi_K^T g,

which reproduces w ≡ W exactly (q at its static value Ω⁻²Φᵀg W).

Discretisation at the loop period T, exact for W linear between samples
(first-order hold, which both samples allow: W_{k+1} arrives with the tip sample
it is used with; a zero-order hold would delay the input by T/2):
:math:`x_{k+1} = A x_k + \Gamma_0 W_k + \Gamma_1 W_{k+1}`, x = (q, q̇), from one
matrix exponential.  Measurements z = (w(0), φ(0)) = C x + D W.

Noise (:func:`kalman_gain`): white modal accelerations of spectral density σ_p²
(``observer.process_noise``) on the modes normalised to unit ∫₀¹w² dx — so that σ_p
means the same at any ε (the M_II-normalised q is √ε times that coordinate) —
discretised by Van Loan's method; sensor variances σ² + q²/12 (noise and quantisation) plus
:data:`NOISE_FLOOR`² so that a noise-free configuration still gives a regular
DARE; the encoder's noise enters through Γ0, Γ1 and D (its correlation between
the process and measurement noise is neglected).  Derivation, defaults and measured
behaviour: ``docs/modal-observer.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError, NumericsError
from ..model.fem import assemble

#: Modes used by default: those with ω·T below this fraction of π (the Nyquist
#: frequency).  0.5 means at least four samples per period; the faster ones have
#: more than 90° of phase per sample, where one sample of delay or the plant
#: scheme's dispersion (implicit midpoint: −15 % in frequency at ω·T = π/2)
#: decides their phase, so a gain on them mostly injects sensor noise.
NYQUIST_FRACTION = 0.5
#: σ added in quadrature to every sensor's noise (model units; ≈ the protocol's
#: 1 µm, 1 µrad resolution): keeps R positive definite when the config gives 0.
NOISE_FLOOR = 1.0e-6


@dataclass(frozen=True)
class ModalModel:
    """The reduced continuous model on the first K clamped-base modes."""

    eps: float  #: ε of the model (M = ε M1 + …)
    omega: np.ndarray  #: ω_1…ω_K (model units)
    modes: np.ndarray  #: Φ_K at the non-base nodes, (N−1, K), M_II-orthonormal
    forcing: np.ndarray  #: Φ_Kᵀ g, (K,)
    static: np.ndarray  #: d, (N−1,): ŵ_I = Φ_K q + d W
    projection: np.ndarray  #: Φ_Kᵀ M_II, (K, N−1): q of a shape (with d W removed)
    phi0_row: np.ndarray  #: φ(0) from all N nodal displacements
    all_omega: np.ndarray  #: every clamped-base ω of the grid (N−1)

    @property
    def k(self) -> int:
        return self.omega.size

    def output(self) -> tuple[np.ndarray, np.ndarray]:
        """(C, D): z = (w(0), φ(0)) = C (q, q̇) + D W."""
        k = self.k
        c = np.zeros((2, 2 * k))
        c[0, :k] = self.modes[0]
        c[1, :k] = self.phi0_row[:-1] @ self.modes
        d = np.array([self.static[0], self.phi0_row[:-1] @ self.static + self.phi0_row[-1]])
        return c, d


def default_mode_count(omega: np.ndarray, dt: float) -> int:
    """How many of the ascending ``omega`` lie below NYQUIST_FRACTION·π/Δt."""
    return int(np.count_nonzero(omega * dt < NYQUIST_FRACTION * math.pi))


def _linalg():
    """scipy.linalg, imported on first use: a controller with the backstepping observer
    imports this module but needs none of it (scipy.linalg costs ≈ 20 s in the QEMU guest)."""
    import scipy.linalg

    return scipy.linalg


def modal_model(eps: float, nodes: int, dt: float, modes: int | None = None) -> ModalModel:
    """Reduced model with ``modes`` modes (default: those below the Nyquist fraction).

    Raises
    ------
    ConfigError
        ``observer.modes`` out of range, or no mode below the Nyquist fraction.
    """
    mats = assemble(eps, 0.0, nodes)  # the base mass does not enter the rows I
    m_ii, m_ib = mats.mass[:-1, :-1], mats.mass[:-1, -1]
    k_ii, k_ib = mats.stiffness[:-1, :-1], mats.stiffness[:-1, -1]
    omega2, phi = _linalg().eigh(k_ii, m_ii)
    omega = np.sqrt(np.clip(omega2, 0.0, None))
    nyquist = math.pi / dt
    if modes is None:
        k = default_mode_count(omega, dt)
        if k == 0:
            raise ConfigError(
                f"observer.modes: no clamped-base mode below {NYQUIST_FRACTION:g} x the loop's "
                f"Nyquist frequency (pi/dt = {nyquist:.4g} model units at dt = {dt:.4g}; the "
                f"lowest mode has omega = {omega[0]:.4g}); shorten time.dt (offline) or raise "
                "rig.rate_hz (live)")
    else:
        k = modes
        if not 1 <= k <= omega.size:
            raise ConfigError(f"observer.modes: must be in 1..{omega.size} (the grid's "
                              f"clamped-base modes), got {k}")
        if omega[k - 1] >= nyquist:
            raise ConfigError(
                f"observer.modes: mode {k} (omega = {omega[k - 1]:.4g}) is above the loop's "
                f"Nyquist frequency pi/dt = {nyquist:.4g}; at most "
                f"{int(np.count_nonzero(omega < nyquist))} modes at dt = {dt:.4g}")
    phi_k = phi[:, :k]
    s = np.linalg.solve(m_ii, m_ib)
    g = k_ii @ s - k_ib
    forcing = phi_k.T @ g
    static = 1.0 - phi_k @ (forcing / omega2[:k])
    return ModalModel(eps=eps, omega=omega[:k], modes=phi_k, forcing=forcing, static=static,
                      projection=phi_k.T @ m_ii, phi0_row=mats.phi0_row.copy(), all_omega=omega)


def discretise(model: ModalModel, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, Γ0, Γ1) of x_{k+1} = A x_k + Γ0 W_k + Γ1 W_{k+1}, exact for W linear over a step."""
    k = model.k
    n = 2 * k
    big = np.zeros((n + 2, n + 2))
    big[:k, k:n] = np.eye(k)
    big[k:n, :k] = -np.diag(model.omega**2)
    big[k:n, n] = model.forcing
    big *= dt
    # inputs: W (column n) and the ramp r = W_{k+1} − W_k (column n+1), W(τ) = W_k + r τ/Δt
    big[n, n + 1] = 1.0
    e = _linalg().expm(big)
    a, hold, ramp = e[:n, :n], e[:n, n], e[:n, n + 1]
    return a, hold - ramp, ramp


def process_covariance(model: ModalModel, dt: float, sigma: float) -> np.ndarray:
    """Van Loan: ∫₀ᵀ e^{Aτ} G G^T e^{Aᵀτ} dτ, G = (0, σ√ε I): white accelerations of density
    σ² on the modes normalised to unit ∫w² (q = √ε × that coordinate, since M = εM1)."""
    k = model.k
    n = 2 * k
    a = np.zeros((n, n))
    a[:k, k:] = np.eye(k)
    a[k:, :k] = -np.diag(model.omega**2)
    gq = np.zeros((n, n))
    gq[k:, k:] = model.eps * sigma**2 * np.eye(k)
    big = np.block([[-a, gq], [np.zeros((n, n)), a.T]]) * dt
    e = _linalg().expm(big)
    q = e[n:, n:].T @ e[:n, n:]
    return 0.5 * (q + q.T)


def sensor_sigmas(noise: tuple[float, float, float],
                  quantisation: tuple[float, float, float]) -> np.ndarray:
    """σ of w(0), φ(0), W: noise, quantisation (step²/12) and the floor in quadrature."""
    return np.sqrt(np.square(noise) + np.square(quantisation) / 12.0 + NOISE_FLOOR**2)


@dataclass(frozen=True)
class KalmanDesign:
    """The steady-state filter: discrete model, gain and the covariances behind it."""

    a: np.ndarray
    hold: np.ndarray  #: Γ0
    ramp: np.ndarray  #: Γ1
    c: np.ndarray
    d: np.ndarray
    gain: np.ndarray  #: L, (2K, 2): x⁺ = x⁻ + L (z − C x⁻ − D W)
    prior: np.ndarray  #: P⁻ of the DARE
    measurement: np.ndarray  #: R (2×2)


def kalman_gain(model: ModalModel, dt: float, process_noise: float,
                sigmas: np.ndarray) -> KalmanDesign:
    """Steady-state (filter-form) Kalman gain from one DARE solve.

    ``sigmas`` are the σ of w(0), φ(0), W (:func:`sensor_sigmas`).
    """
    a, hold, ramp = discretise(model, dt)
    c, d = model.output()
    sw = sigmas[2]
    q = (process_covariance(model, dt, process_noise)
         + sw**2 * (np.outer(hold, hold) + np.outer(ramp, ramp)))
    r = np.diag(sigmas[:2] ** 2) + sw**2 * np.outer(d, d)
    p = _solve_dare(a, c, q, r, model)
    gain = np.linalg.solve(c @ p @ c.T + r, c @ p).T
    radius = float(np.max(np.abs(np.linalg.eigvals((np.eye(a.shape[0]) - gain @ c) @ a))))
    if not (np.all(np.isfinite(gain)) and radius < 1.0):
        raise NumericsError(
            f"observer.process_noise: the modal observer's Kalman design (K = {model.k}) is "
            f"not stable (spectral radius {radius:.6g}); change observer.process_noise, "
            "observer.noise.* or observer.modes")
    return KalmanDesign(a=a, hold=hold, ramp=ramp, c=c, d=d, gain=gain, prior=p, measurement=r)


def _solve_dare(a: np.ndarray, c: np.ndarray, q: np.ndarray, r: np.ndarray,
                model: ModalModel) -> np.ndarray:
    """P = A P Aᵀ − A P Cᵀ (C P Cᵀ + R)⁻¹ C P Aᵀ + Q, the filter's stabilising solution.

    Solved in balanced coordinates, (q, q̇/ω) — where the undamped modes' A is a rotation —
    and with Q, R divided by max |R| (P scales alike, the gain not at all): unbalanced,
    ``scipy.linalg.solve_discrete_are`` failed its Schur reordering for some (ε, Δt, K,
    σ_p).  If it still fails, or its residual is poor, the structured doubling algorithm
    (:func:`doubling`) solves the same equation.
    """
    k = model.k
    t = np.r_[np.ones(k), 1.0 / model.omega]  # x' = T x, T = diag(t)
    a_b = a * t[:, None] / t[None, :]
    c_b = c / t[None, :]
    scale = float(np.max(np.abs(r)))
    q_b = q * np.outer(t, t) / scale
    r_b = r / scale
    try:
        p_b = _linalg().solve_discrete_are(a_b.T, c_b.T, q_b, r_b)
    except (ValueError, np.linalg.LinAlgError):
        p_b = None
    if p_b is None or riccati_residual(a_b, c_b, q_b, r_b, p_b) > 1e-8:
        p_b = doubling(a_b, c_b, q_b, r_b, model.k)
    p_b = 0.5 * (p_b + p_b.T)
    return scale * p_b / np.outer(t, t)


def riccati_residual(a, c, q, r, p) -> float:
    s = c @ p @ c.T + r
    rhs = a @ p @ a.T - a @ p @ c.T @ np.linalg.solve(s, c @ p @ a.T) + q
    return float(np.max(np.abs(rhs - p)) / max(np.max(np.abs(p)), np.max(np.abs(q)), 1e-300))


def doubling(a, c, q, r, k: int, iterations: int = 200) -> np.ndarray:
    """Structured doubling (Chu, Fan, Lin 2005) for the filter DARE; converges quadratically.

    With F = Aᵀ, G = Cᵀ R⁻¹ C, H = Q: F ← F (I + G H)⁻¹ F, G ← G + F (I + G H)⁻¹ G Fᵀ,
    H ← H + Fᵀ H (I + G H)⁻¹ F; H tends to P.
    """
    f = a.T.copy()
    g = c.T @ np.linalg.solve(r, c)
    h = q.copy()
    eye = np.eye(a.shape[0])
    for _ in range(iterations):
        w = eye + g @ h
        wf = np.linalg.solve(w, f)
        f_new = f @ wf
        g_new = g + f @ np.linalg.solve(w, g) @ f.T
        h_new = h + f.T @ h @ wf
        done = np.max(np.abs(h_new - h)) <= 1e-14 * max(np.max(np.abs(h_new)), 1e-300)
        f, g, h = f_new, 0.5 * (g_new + g_new.T), 0.5 * (h_new + h_new.T)
        if done:
            return h
    raise NumericsError(
        f"observer.process_noise: the modal observer's Kalman design (DARE, K = {k}) did not "
        "converge; change observer.process_noise, observer.noise.* or observer.modes")
