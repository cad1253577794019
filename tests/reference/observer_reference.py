"""Slow NumPy references for the observer tests: a plant, an observer step, V̂, the Volterra map.

Everything here is written directly from the formulas (dense sums with
``np.sinh``/``np.cosh``, dense linear solves), independent of ``beamrig.model``
and of the numba kernels it checks.
"""

from __future__ import annotations

import math

import numpy as np


def trapezoid_weights(nodes: int, h: float) -> np.ndarray:
    w = np.full(nodes, h)
    w[0] = w[-1] = 0.5 * h
    return w


def volterra_sinh_matrix(x: np.ndarray, b: float) -> np.ndarray:
    """S[i, k] with (S w)_i = ∫_0^{x_i} sinh(b(x_i − y)) w(y) dy by the trapezoid rule."""
    h = x[1] - x[0]
    s = np.zeros((x.size, x.size))
    for i in range(1, x.size):
        s[i, : i + 1] = np.sinh(b * (x[i] - x[: i + 1])) * trapezoid_weights(i + 1, h)
    return s


class ReferencePlant:
    """The paper's FD scheme (39), tip from (w_1 − w_0)/Δx = φ(0) via (B5), base (41) or clamped.

    Rows w^0 = w^1 = ``shape`` (zero initial velocity); :attr:`w` is the current row.
    """

    def __init__(self, shape: np.ndarray, *, eps: float, dt: float, mass: float = 0.05,
                 c0: float = 1.0, c1: float = 1.75, clamped: bool = False) -> None:
        self.x = np.linspace(0.0, 1.0, shape.size)
        self.h = self.x[1] - self.x[0]
        self.eps, self.dt, self.mass, self.c0, self.c1, self.clamped = eps, dt, mass, c0, c1, clamped
        self.b = 1.0 / math.sqrt(eps)
        self.sinh_matrix = volterra_sinh_matrix(self.x, self.b)
        self.prev = shape.astype(float).copy()
        self.w = shape.astype(float).copy()
        if clamped:
            self.prev[-1] = self.w[-1] = 0.0

    @property
    def phi0(self) -> float:
        return (self.w[1] - self.w[0]) / self.h

    def step(self) -> None:
        b, h, dt, eps, x = self.b, self.h, self.dt, self.eps, self.x
        s = dt * dt / eps
        q = s / (h * h)
        w, prev = self.w, self.prev
        new = np.empty_like(w)
        i = slice(1, -1)
        new[i] = ((2 - 2 * q + s * b * b) * w[i] - prev[i] + q * (w[2:] + w[:-2])
                  + s * b**3 * (self.sinh_matrix @ w)[i]
                  - s * b * b * np.cosh(b * x[i]) * w[0] - s * b * np.sinh(b * x[i]) * self.phi0)
        if self.clamped:
            new[-1] = 0.0
        else:
            force = -self.c0 * w[-1] - self.c1 * (w[-1] - prev[-1]) / dt
            new[-1] = 2 * w[-1] - prev[-1] + dt * dt / self.mass * (-(w[-1] - w[-2]) / h + force)
        big_s = np.sum(np.cosh(b * (1 - x[1:-1])) * new[1:-1]) + 0.5 * new[-1]
        new[0] = ((b * b * h / np.cosh(b)) * big_s - new[1] / h) / (-1 / h + b * np.tanh(b) - 0.5 * b * b * h)
        self.prev, self.w = w, new


class ReferenceObserver:
    """The observer of :mod:`beamrig.observer.step`, written as dense NumPy per step."""

    def __init__(self, kernel, *, eps: float, dt: float, c0_tilde: float, variant: str,
                 initial_shape: np.ndarray) -> None:
        self.x = np.asarray(kernel.x)
        self.h = self.x[1] - self.x[0]
        self.eps, self.dt, self.c0_tilde = eps, dt, c0_tilde
        self.b = 1.0 / math.sqrt(eps)
        self.p_x0 = np.asarray(kernel.p_x0)
        self.py_x0 = np.asarray(kernel.py_x0)
        self.p00 = kernel.p00
        self.complete = variant == "complete"
        self.sinh_matrix = volterra_sinh_matrix(self.x, self.b)
        self.cur = np.array(initial_shape, dtype=float)
        self.prev = self.cur.copy()
        self.meas = None  # (w0, phi0, wt0) at the current level

    def step(self, w0: float, phi0: float, W: float, wt0: float = math.nan) -> None:
        if self.meas is None:
            self.cur[-1] = self.prev[-1] = W
            self.meas = (w0, phi0, 0.0 if math.isnan(wt0) else wt0)
            return
        b, h, dt, eps, x, c0t = self.b, self.h, self.dt, self.eps, self.x, self.c0_tilde
        s = dt * dt / eps
        q = s / (h * h)
        w0_j, phi0_j, wt0_j = self.meas
        wt_new = (w0 - w0_j) / dt if math.isnan(wt0) else wt0
        cur, prev = self.cur, self.prev
        err_w = w0_j - cur[0]
        err_wt = wt0_j - (cur[0] - prev[0]) / dt
        new = np.empty_like(cur)
        i = slice(1, -1)
        new[i] = ((2 - 2 * q + s * b * b) * cur[i] - prev[i] + q * (cur[2:] + cur[:-2])
                  + s * b**3 * (self.sinh_matrix @ cur)[i]
                  - s * b * b * np.cosh(b * x[i]) * w0_j - s * b * np.sinh(b * x[i]) * phi0_j
                  + s * self.py_x0[i] * err_w)
        if self.complete:
            new[i] -= s * c0t * self.p_x0[i] * err_wt
        new[-1] = W
        # tip (26) at the new level, solved for ŵ_0 (paper (42) with φ(0) measured)
        gamma = c0t * h / dt
        new[0] = (new[1] - h * phi0 - h * self.p00 * w0 + c0t * h * wt_new + gamma * cur[0]) / (
            1 - h * self.p00 + gamma)
        self.prev, self.cur = cur, new
        self.meas = (w0, phi0, wt_new)


def storage_energy_reference(cur: np.ndarray, prev: np.ndarray, dt: float, eps: float) -> float:
    """V with P1 elements: kinetic (trapezoid) + min over P1 φ (φ(1) = 0), by a dense solve."""
    nodes = cur.size
    h = 1.0 / (nodes - 1)
    kinetic = 0.5 * eps * np.sum(trapezoid_weights(nodes, h) * ((cur - prev) / dt) ** 2)
    g = np.diff(cur) / h  # w_x per cell
    stiffness = np.zeros((nodes, nodes))
    mass = np.zeros((nodes, nodes))
    load = np.zeros(nodes)
    for e in range(nodes - 1):
        idx = [e, e + 1]
        stiffness[np.ix_(idx, idx)] += np.array([[1, -1], [-1, 1]]) / h
        mass[np.ix_(idx, idx)] += np.array([[2, 1], [1, 2]]) * h / 6
        load[idx] += g[e] * h / 2
    free = slice(0, nodes - 1)  # φ(1) = 0
    phi = np.linalg.solve((eps * stiffness + mass)[free, free], load[free])
    full = np.append(phi, 0.0)
    potential = (0.5 * eps * full @ stiffness @ full + 0.5 * full @ mass @ full
                 - load @ full + 0.5 * h * np.sum(g**2))
    return kinetic + potential


def volterra_matrix(p_table: np.ndarray) -> np.ndarray:
    """P with (P v)_i = ∫_0^{x_i} p(x_i, y) v(y) dy, trapezoid rule (row 0 is zero)."""
    nodes = p_table.shape[0]
    h = 1.0 / (nodes - 1)
    out = np.zeros((nodes, nodes))
    for i in range(1, nodes):
        out[i, : i + 1] = p_table[i, : i + 1] * trapezoid_weights(i + 1, h)
    return out


def target_energy(v: np.ndarray, v_prev: np.ndarray, dt: float, eps: float) -> float:
    """E = ε/2 ∫ v_t² + 1/2 ∫ v_x² at t_{j−½}, in the leapfrog scheme's own form.

    v_t = (v^j − v^{j−1})/Δt and v_x² = (D v^j)(D v^{j−1}) per cell: the discrete
    energy that the explicit wave scheme conserves exactly (for Δt ≤ Δx√ε it is
    positive), so drifts seen in it are the boundary's and the map's, not the
    time stepping's.
    """
    h = 1.0 / (v.size - 1)
    kinetic = 0.5 * eps * np.sum(trapezoid_weights(v.size, h) * ((v - v_prev) / dt) ** 2)
    return kinetic + 0.5 * h * np.sum((np.diff(v) / h) * (np.diff(v_prev) / h))
