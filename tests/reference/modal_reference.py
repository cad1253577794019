"""Slow NumPy references for the modal observer: the filter step written as predict/correct,
and the exact discretisation by brute-force time integration (RK4, many substeps)."""

from __future__ import annotations

import numpy as np


class ReferenceModalObserver:
    """Predict x⁻ = A x + Γ0 W_k + Γ1 W_{k+1}, correct x = x⁻ + L (z − C x⁻ − D W_{k+1}),
    shape ŵ_I = Φ q + d W, ŵ(1) = W — the textbook form of what the kernel folds together."""

    def __init__(self, design, model, initial_shape: np.ndarray) -> None:
        self.d, self.m = design, model
        k = model.k
        shape = np.asarray(initial_shape, dtype=float)
        self.q0 = model.projection @ shape[:-1]
        self.x = None
        self.w_prev = None
        self.shape = shape.copy()
        self.k = k

    def step(self, w0: float, phi0: float, base: float) -> np.ndarray:
        d, m, k = self.d, self.m, self.k
        if self.x is None:
            q = self.q0 - (m.projection @ m.static) * base
            self.x = np.concatenate([q, np.zeros(k)])
        else:
            prior = d.a @ self.x + d.hold * self.w_prev + d.ramp * base
            innovation = np.array([w0, phi0]) - d.c @ prior - d.d * base
            self.x = prior + d.gain @ innovation
        self.w_prev = base
        self.shape = np.concatenate([m.modes @ self.x[:k] + m.static * base, [base]])
        return self.shape


def integrate_step(omega: np.ndarray, forcing: np.ndarray, dt: float, x0: np.ndarray,
                   w_start: float, w_end: float, substeps: int = 4000) -> np.ndarray:
    """x(Δt) of q̈ = −ω² q + forcing·W(t), W linear from ``w_start`` to ``w_end``, by RK4."""
    k = omega.size

    def rhs(t, x):
        w = w_start + (w_end - w_start) * t / dt
        return np.concatenate([x[k:], -omega**2 * x[:k] + forcing * w])

    x = np.array(x0, dtype=float)
    h = dt / substeps
    for i in range(substeps):
        t = i * h
        k1 = rhs(t, x)
        k2 = rhs(t + h / 2, x + h / 2 * k1)
        k3 = rhs(t + h / 2, x + h / 2 * k2)
        k4 = rhs(t + h, x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x
