"""Slow, obviously-correct NumPy step of the non-ideal plant (model/plant.py), tests only.

The (v̄, ψ̄) midpoint system is assembled dense and solved with ``numpy.linalg.solve``;
modal damping is the dense D = Tᵀ M Φ C Φᵀ M T from ``scipy.linalg.eigh``; Coulomb
friction's midpoint base velocity is found by ``scipy.optimize.brentq``.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import eigh
from scipy.optimize import brentq


class PlantReference:
    """``step(force)`` with the mean drive force given (the drive is tested on its own)."""

    def __init__(self, mats, rot, *, dt, eta, zeta, cv, fc, vs, clamped=False):
        n = mats.x.size
        self.n, self.h, self.eta, self.cv, self.fc, self.vs = n, 0.5 * dt, eta, cv, fc, vs
        self.mats, self.clamped = mats, clamped
        self.r = rot[:-1, :-1]
        self.g = mats.coupling[:-1, :]
        self.a = mats.phi_stiffness
        d = np.zeros((n, n))
        if zeta > 0:
            w2, phi = eigh(mats.stiffness[:-1, :-1], mats.mass[:-1, :-1])  # Φᵀ M Φ = I
            full = np.zeros((n, n - 1))
            full[:-1] = phi
            t = np.eye(n)
            t[:, -1] -= 1.0  # T v = v − V·1
            u = t.T @ mats.mass @ full
            d = u @ np.diag(2 * zeta * np.sqrt(w2)) @ u.T
        self.d = d
        self.w = np.zeros(n)
        self.v = np.zeros(n)
        self.phi = np.zeros(n - 1)
        self.psi = np.zeros(n - 1)

    def step(self, force: float) -> None:
        n, h, eta = self.n, self.h, self.eta
        m, k1, g, a, r = self.mats.mass, self.mats.k1, self.g, self.a, self.r
        s_vv = m + h * self.d + h * (h + eta) * k1
        s_vv[-1, -1] += h * self.cv
        big = np.block([[s_vv, -h * (h + eta) * g.T], [-h * (h + eta) * g, r + h * (h + eta) * a]])
        rhs = np.concatenate([m @ self.v - h * k1 @ self.w + h * g.T @ self.phi,
                              r @ self.psi - h * a @ self.phi + h * g @ self.w])
        load = np.zeros(2 * n - 1)
        load[n - 1] = h
        keep = np.ones(2 * n - 1, dtype=bool)
        if self.clamped:
            keep[n - 1] = False
            force = 0.0
        big, rhs, load = big[np.ix_(keep, keep)], rhs[keep], load[keep]
        x0 = np.linalg.solve(big, rhs + load * force)
        x = x0
        if self.fc > 0 and not self.clamped:
            col = np.linalg.solve(big, load)
            fric = lambda vb: -self.fc * np.tanh(vb / self.vs)  # noqa: E731
            y = x0[n - 1]
            span = abs(col[n - 1]) * self.fc + 1.0
            vb = brentq(lambda vb: vb - y - fric(vb) * col[n - 1], y - span, y + span, xtol=1e-17, rtol=1e-15)
            x = x0 + fric(vb) * col
        full = np.zeros(2 * n - 1)
        full[keep] = x
        vbar, psibar = full[:n], full[n:]
        self.w = self.w + 2 * h * vbar
        self.v = 2 * vbar - self.v
        self.phi = self.phi + 2 * h * psibar
        self.psi = 2 * psibar - self.psi
