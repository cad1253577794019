r"""Tap tests of a beam that beamrig did not simulate: the analytic shear beam with a tip mass.

The beam of the paper's model without rotary inertia, in model units (tip x = 0, base
x = 1), solved in closed form rather than by beamrig's elements:

.. math::

    \varepsilon w_{tt} = (w_x - \varphi)_x,\qquad \varepsilon\varphi_{xx} + w_x - \varphi = 0,

clamped at the base (w(1) = φ(1) = 0), free at the tip but for a point mass εμ
(μ = M_tip/(ρA L)): φ_x(0) = 0, (w_x − φ)(0) = εμ w_tt(0).  A mode e^{iΩt} is a sum of
e^{λx} with λ⁴ + εΩ²λ² − Ω² = 0 (λ = ±a, ±ib); Ω_k are the roots of the 4 × 4
boundary determinant, the shapes mass-normalised by quadrature
(ε∫W² dx + εμ W(0)² = 1).  For ε → 0 and μ = 0 these are Euler–Bernoulli's
(β_k L)² = 3.5160, 22.034, 61.697 (a test checks it).

The tip's response is a modal sum with a known ζ per mode, written into a log in the
documented format (``docs/log-format.md``) by :func:`tests.identify.simulated.write_log`:

* a tap: an impulse at the tip, q̇_k = W_k(0) I;
* a hold and a release: a tip force P held (q_k = W_k(0) P/Ω_k²), then let go;
* a second tap later, a sensor that clips at a displacement (the samples held at it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.integrate import simpson
from scipy.optimize import brentq

from beamrig.config import Config
from beamrig.rig.loop_config import rig_config

from .simulated import PHI_NOISE_RAD, W_NOISE_M, write_log

QUADRATURE = 4001  #: points of the normalisation integral


@dataclass(frozen=True)
class Beam:
    """Model-unit modes Ω_k, W_k(0) and Φ_k(0) of the analytic shear beam with a tip mass."""

    eps: float
    tip: float  #: μ = M_tip/(ρA L)
    omega: np.ndarray
    w_tip: np.ndarray  #: mass-normalised W_k(0)
    phi_tip: np.ndarray  #: Φ_k(0)


def _roots(eps: float, omega: float) -> tuple[float, float]:
    disc = math.sqrt(eps * eps * omega ** 4 + 4 * omega * omega)
    return math.sqrt((disc - eps * omega * omega) / 2), math.sqrt((disc + eps * omega * omega) / 2)


def _basis(eps: float, omega: float, x: np.ndarray):
    """W, Φ, Φ_x and W_x − Φ of the four solutions (rows) at ``x``: e^{−ax}, e^{a(x−1)}, cos bx, sin bx."""
    a, b = _roots(eps, omega)
    x = np.asarray(x, float)
    c = 1.0 / (1.0 + eps * b * b)
    out = []
    for lam, g in ((-a, np.exp(-a * x)), (a, np.exp(a * (x - 1.0)))):
        r = lam / (1.0 - eps * lam * lam)
        out.append((g, r * g, r * lam * g, (lam - r) * g))
    cb, sb = np.cos(b * x), np.sin(b * x)
    out.append((cb, -b * c * sb, -b * b * c * cb, -b * (1 - c) * sb))
    out.append((sb, b * c * cb, -b * b * c * sb, b * (1 - c) * cb))
    return [np.array(q) for q in zip(*out)]  # W, Φ, Φx, shear: each (4, len(x))


def _boundary(eps: float, tip: float, omega: float) -> np.ndarray:
    w1, phi1, _, _ = _basis(eps, omega, np.array([1.0]))
    w0, _, phix0, shear0 = _basis(eps, omega, np.array([0.0]))
    return np.vstack([w1[:, 0], phi1[:, 0], phix0[:, 0], shear0[:, 0] + eps * tip * omega ** 2 * w0[:, 0]])


def _det(eps, tip, omega):
    m = _boundary(eps, tip, omega)
    return np.linalg.det(m / np.linalg.norm(m, axis=0))


def beam(eps: float, tip: float = 0.0, count: int = 8) -> Beam:
    """The lowest ``count`` modes (a scan of the determinant's sign, then Brent)."""
    # roots of a clamped–free beam lie ≈ π apart in √Ω (Euler–Bernoulli: (k − ½)π): 60 points per π
    grid = np.linspace(0.5, math.pi * (count + 1.5), 60 * (count + 2)) ** 2
    values = np.array([_det(eps, tip, g) for g in grid])
    omegas = []
    for lo, hi, vlo, vhi in zip(grid[:-1], grid[1:], values[:-1], values[1:]):
        if vlo * vhi < 0:
            root = brentq(lambda g: _det(eps, tip, g), lo, hi, xtol=1e-13)
            if np.linalg.svd(_boundary(eps, tip, root) / np.linalg.norm(_boundary(eps, tip, root), axis=0),
                             compute_uv=False)[-1] < 1e-6:  # a root, not a pole's sign flip
                omegas.append(root)
        if len(omegas) == count:
            break
    x = np.linspace(0.0, 1.0, QUADRATURE)
    w_tip, phi_tip = [], []
    for om in omegas:
        m = _boundary(eps, tip, om)
        coef = np.linalg.svd(m)[2][-1]  # the null vector
        w, phi, _, _ = _basis(eps, om, x)
        shape, rot = coef @ w, coef @ phi
        norm = math.sqrt(eps * simpson(shape * shape, x=x) + eps * tip * shape[0] ** 2)
        w_tip.append(shape[0] / norm)
        phi_tip.append(rot[0] / norm)
    return Beam(eps, tip, np.array(omegas), np.array(w_tip), np.array(phi_tip))


@lru_cache(maxsize=16)
def cached_beam(eps: float, tip: float, count: int) -> Beam:
    return beam(eps, tip, count)


def tip_mass_ratio(cfg: Config, kg: float) -> float:
    p = cfg.model.physical
    return kg / (p.rho_A * p.length)


def tap_log(path, cfg: Config, *, zetas, seconds: float, tip_kg: float = 0.0, hold_s: float = 0.0,
            rest_s: float = 0.5, tip_mm: float = 5.0, second_tap_s: float | None = None,
            clip_mm: float | None = None, seed: int = 1, modes: int = 8, silent: tuple[int, ...] = (),
            w_noise_m: float = W_NOISE_M, phi_noise_rad: float = PHI_NOISE_RAD) -> dict:
    """A tap-test log of the analytic beam; returns the truth (Hz, ζ, release time).

    ``hold_s`` = 0: at rest for ``rest_s``, then a tap (the largest tip excursion ≈ ``tip_mm``).
    ``hold_s`` > 0: at rest, the tip pushed to ``tip_mm`` over 0.2 s, held ``hold_s``
    (with a hand's slight tremor), then released.  ζ beyond the given ones are the last one's.
    ``silent``: mode numbers (1-based) the sensor does not see (at a node of theirs).
    """
    cfg = rig_config(cfg)
    scale = cfg.scaling
    b = cached_beam(cfg.model.eps, tip_mass_ratio(cfg, tip_kg) if tip_kg else 0.0, modes)
    seen = np.ones(b.omega.size)
    seen[[k - 1 for k in silent]] = 0.0
    zeta = np.full(b.omega.size, zetas[-1])
    zeta[:len(zetas)] = zetas[:b.omega.size]
    n = round(seconds * cfg.rig.rate_hz)
    dt_s = 1.0 / cfg.rig.rate_hz
    t_s = np.arange(n) * dt_s
    t = scale.time_from_si(1.0) * t_s  # model time
    rng = np.random.default_rng(seed)
    static = float(np.sum(b.w_tip ** 2 / b.omega ** 2))  # tip deflection per unit tip force
    amp_model = scale.length_from_si(tip_mm * 1e-3)

    def free(t0, q0, v0):
        """w(0), φ(0) of the free decay from modal state (q0, v0) at time t0 (zero before)."""
        tau = np.maximum(t - t0, 0.0)
        wd = b.omega * np.sqrt(1 - zeta ** 2)
        env = np.exp(-(zeta * b.omega)[:, None] * tau)
        c, s = np.cos(wd[:, None] * tau), np.sin(wd[:, None] * tau)
        q = env * (q0[:, None] * (c + (zeta * b.omega / wd)[:, None] * s) + (v0 / wd)[:, None] * s)
        q[:, t < t0] = 0.0
        return (seen * b.w_tip) @ q, (seen * b.phi_tip) @ q

    if hold_s > 0:
        release = rest_s + 0.2 + hold_s
        push = np.clip((t_s - rest_s) / 0.2, 0.0, 1.0)
        ramp = 0.5 - 0.5 * np.cos(math.pi * push)
        tremor = 1.0 + 0.003 * np.sin(2 * math.pi * 9.0 * t_s) * (push > 0)
        force = amp_model / static * ramp * tremor
        held = t_s < release
        w = np.where(held, force * static, 0.0)
        phi = np.where(held, force * float(np.sum(b.w_tip * b.phi_tip / b.omega ** 2)), 0.0)
        p_release = amp_model / static * float(tremor[np.argmax(~held)])
        dw, dphi = free(scale.time_from_si(release), b.w_tip * p_release / b.omega ** 2, np.zeros(b.omega.size))
        w, phi = w + dw, phi + dphi
    else:
        release = rest_s
        peak = float(np.sum(np.abs(b.w_tip ** 2 / b.omega)))  # bound on the first swing per unit impulse
        impulse = amp_model / peak
        w, phi = free(scale.time_from_si(release), np.zeros(b.omega.size), b.w_tip * impulse)
    if second_tap_s is not None:
        dw, dphi = free(scale.time_from_si(second_tap_s), np.zeros(b.omega.size),
                        b.w_tip * 0.8 * amp_model / float(np.sum(np.abs(b.w_tip ** 2 / b.omega))))
        w, phi = w + dw, phi + dphi
    w0_m = scale.length_to_si(w) + w_noise_m * rng.standard_normal(n)
    phi0 = phi + phi_noise_rad * rng.standard_normal(n)
    if clip_mm is not None:
        w0_m = np.clip(w0_m, -clip_mm * 1e-3, clip_mm * 1e-3)
    base_m = w_noise_m * rng.standard_normal(n)
    write_log(path, cfg, t, w0_m, phi0, base_m, np.zeros(n), {"excitation": "hold"})
    hz = np.array([scale.frequency_to_hz(o) for o in b.omega])
    return {"hz": hz, "zeta": zeta, "release_s": release, "beam": b}
