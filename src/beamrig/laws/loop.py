r"""The sampled loop as the rig runs it, linear: plant, observer, law; its modes and margins.

Plant.  The plant's linear model at the loop period Δt with the force held over each
period (zero-order hold): the element model (:mod:`beamrig.model.fem`) without a
``plant:`` block, else :func:`beamrig.model.modes.plant_system` with its effects
(drive bandwidth, damping, rotary inertia, tip mass; Coulomb friction and quantisation
are not linear and are left out) and the actuator's and sensor's delays exactly, as a
split hold and a register of past commands (:func:`plant_discrete`).
Measurements z = (w(0), φ(0), W) at the samples.

Controller.  The observer step and the law are linear in the observer's state o and
the measurements, so their matrices are read off the very kernels the loop runs, one
unit vector at a time (limits off): o_k = F o_{k−1} + H z_k, U_k = L o_k.  Nothing is
re-derived, so the model is the code (and the measured tip velocity, when configured,
is left out: ``wt0`` is taken as estimated).

Closed loop, state (x_k, o_k):

.. math::

    \begin{pmatrix}x_{k+1}\\ o_{k+1}\end{pmatrix} =
    \begin{pmatrix}A_d & B_d L\\ HCA_d & F + HCB_dL\end{pmatrix}
    \begin{pmatrix}x_k\\ o_k\end{pmatrix}.

Margins at the actuator.  Broken at the command, the loop's transfer
T(e^{jωΔt}) = U_out/U_in (the closed loop is U_in = T U_in).  The gain margins are the
factors k on the command, below and above 1, at which the loop k·T turns unstable
(bisection on the spectral radius, exact for the sampled loop); the delay margin is the
smallest extra delay τ at the actuator with e^{−jωτ}T = 1 at a crossover |T| = 1:
τ = (∠T mod 2π)/ω (from the frequency response on a dense grid up to π/Δt).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ..errors import ConfigError

__all__ = ["LinearLoop", "Margins", "linear_loop", "linear_controller", "state_map", "plant_discrete", "check_stable",
           "STABILITY_TOLERANCE", "GAIN_SEARCH", "margins_summary",
           "margins_or_reason"]

#: |z| above 1 + this is unstable (an undamped model's modes sit on the unit circle).
STABILITY_TOLERANCE = 1e-9
#: The gain margins are searched within [1/GAIN_SEARCH, GAIN_SEARCH].
GAIN_SEARCH = 1.0e3


@dataclass(frozen=True)
class Margins:
    """Gain margins (factors; None: beyond the search) and the delay margin (model time; None: no crossover)."""

    gain_upper: float | None
    gain_lower: float | None
    delay: float | None
    crossover: float | None  #: ω of the crossover that sets the delay margin (model units)

    @property
    def gain_upper_db(self) -> float | None:
        return None if self.gain_upper is None else 20.0 * math.log10(self.gain_upper)


@dataclass(frozen=True)
class LinearLoop:
    """The linear sampled loop of one config (module notes)."""

    ad: np.ndarray
    bd: np.ndarray
    c: np.ndarray  #: (3, n_x): z = (w(0), φ(0), W)
    f: np.ndarray
    h: np.ndarray
    law: np.ndarray  #: L: U = L o
    dt: float
    plant_states: int

    def closed(self, gain: float = 1.0) -> np.ndarray:
        """The closed loop's matrix with the command scaled by ``gain``."""
        bl = gain * np.outer(self.bd, self.law)
        hc = self.h @ self.c
        return np.block([[self.ad, bl], [hc @ self.ad, self.f + hc @ bl]])

    def delayed(self, samples: int) -> np.ndarray:
        """The closed loop with the command applied ``samples`` periods late (exact: a shift
        register u_{k−1} … u_{k−d} appended to the state)."""
        if samples == 0:
            return self.closed()
        n_x, n_o, d = self.ad.shape[0], self.f.shape[0], samples
        hc = self.h @ self.c
        a = np.zeros((n_x + n_o + d, n_x + n_o + d))
        a[:n_x, :n_x] = self.ad
        a[:n_x, n_x + n_o + d - 1] = self.bd  # x_{k+1} = A_d x_k + B_d u_{k−d}
        a[n_x:n_x + n_o, :n_x] = hc @ self.ad
        a[n_x:n_x + n_o, n_x:n_x + n_o] = self.f
        a[n_x:n_x + n_o, n_x + n_o + d - 1] = hc @ self.bd
        a[n_x + n_o, n_x:n_x + n_o] = self.law  # u_k = L o_k enters the register
        for i in range(1, d):
            a[n_x + n_o + i, n_x + n_o + i - 1] = 1.0
        return a

    def eigenvalues(self, gain: float = 1.0) -> np.ndarray:
        return np.linalg.eigvals(self.closed(gain))

    def spectral_radius(self, gain: float = 1.0) -> float:
        return float(np.max(np.abs(self.eigenvalues(gain))))

    def continuous(self, gain: float = 1.0) -> np.ndarray:
        """λ = ln z / Δt of the closed loop's eigenvalues (z = 0, a pure delay state, left out)."""
        z = self.eigenvalues(gain)
        z = z[np.abs(z) > 1e-12]
        return np.log(z.astype(complex)) / self.dt

    def open_loop(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(A, B, C) of U_in → U_out."""
        hc = self.h @ self.c
        n_x, n_o = self.ad.shape[0], self.f.shape[0]
        a = np.block([[self.ad, np.zeros((n_x, n_o))], [hc @ self.ad, self.f]])
        b = np.r_[self.bd, hc @ self.bd]
        c = np.r_[np.zeros(n_x), self.law]
        return a, b, c

    def transfer(self, omega: np.ndarray) -> np.ndarray:
        """T(e^{jωΔt}) at angular frequencies ``omega`` (model units)."""
        a, b, c = self.open_loop()
        # complex Schur form A = Z T Z*: one triangular solve per frequency (an eigenbasis
        # would be singular at the base's rigid mode, a Jordan block at z = 1)
        t, zmat = scipy.linalg.schur(a.astype(complex), output="complex")
        right = zmat.conj().T @ b
        left = c @ zmat
        eye = np.eye(t.shape[0])
        out = np.empty(len(omega), dtype=complex)
        for i, z in enumerate(np.exp(1j * np.asarray(omega) * self.dt)):
            out[i] = left @ scipy.linalg.solve_triangular(z * eye - t, right)
        return out

    def margins(self, points: int = 20000) -> Margins:
        return Margins(*self._gain_margins(), *self._delay_margin(points))

    def _stable(self, gain: float) -> bool:
        return self.spectral_radius(gain) <= 1.0 + STABILITY_TOLERANCE

    def _gain_margins(self) -> tuple[float | None, float | None]:
        if not self._stable(1.0):
            return None, None
        out: list[float | None] = []
        for far in (GAIN_SEARCH, 1.0 / GAIN_SEARCH):
            if self._stable(far):
                out.append(None)
                continue
            lo, hi = 0.0, math.log(far)  # log k: stable at lo, unstable at hi
            for _ in range(24):  # k to 2^-24 of the log range
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if self._stable(math.exp(mid)) else (lo, mid)
            out.append(math.exp(hi))
        return out[0], out[1]

    def _delay_margin(self, points: int) -> tuple[float | None, float | None]:
        nyquist = math.pi / self.dt
        omega = np.unique(np.r_[np.geomspace(nyquist * 1e-5, nyquist, points // 2),
                                np.linspace(nyquist / points, nyquist, points // 2)])
        t = self.transfer(omega)
        mag = np.abs(t) - 1.0
        best: tuple[float | None, float | None] = (None, None)
        for i in np.nonzero(np.sign(mag[:-1]) != np.sign(mag[1:]))[0]:
            s = mag[i] / (mag[i] - mag[i + 1])
            w = omega[i] + s * (omega[i + 1] - omega[i])
            step = np.angle(t[i + 1] / t[i])  # the phase between neighbours, unwrapped
            theta = (np.angle(t[i]) + s * step) % (2.0 * math.pi)
            tau = theta / w
            if best[0] is None or tau < best[0]:
                best = (float(tau), float(w))
        return best


def _zoh(a: np.ndarray, b: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
    """(e^{At}, ∫₀ᵗ e^{As} ds B): one exponential of [[A, B], [0, 0]] t."""
    size = a.shape[0]
    aug = np.zeros((size + 1, size + 1))
    aug[:size, :size], aug[:size, size] = a, b
    e = scipy.linalg.expm(aug * t)
    return e[:size, :size], e[:size, size]


def plant_discrete(cfg) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A_d, B_d, C) of the plant's linear model at Δt = ``time.dt`` (module notes).

    The loop's delay d (``plant.actuator.delay_s`` + ``plant.sensor.delay_s``: in a loop
    one delay wherever it sits) is exact here, not a Padé approximant (whose companion
    form is too stiff for the matrix exponential at delays far below Δt): with
    d = jΔt + δ the force is U_{k−j−1} for the first δ of each period and U_{k−j} after,
    the past commands a shift register appended to the state.
    """
    from ..model.fem import assemble
    from ..model.modes import plant_system
    from ..model.plant import plant_matrices

    n = cfg.nodes
    delay = 0.0
    if cfg.plant is None:
        mats = assemble(cfg.model.eps, cfg.model.base_mass, n)
        minv = np.linalg.inv(mats.mass)
        a = np.block([[np.zeros((n, n)), np.eye(n)], [-minv @ mats.stiffness, np.zeros((n, n))]])
        b = np.r_[np.zeros(n), minv[:, -1]]
        phi0 = np.r_[mats.phi0_row, np.zeros(n)]
    else:
        a = plant_system(cfg, 0.0, 0.0, delay=0.0)
        b = -(plant_system(cfg, 1.0, 0.0, delay=0.0) - a)[:, n - 1]  # the law enters as outer(b, −c0 e_W)
        phi0 = np.zeros(a.shape[0])
        if cfg.plant.rotary_inertia > 0.0:
            phi0[n] = 1.0  # the first free φ is φ(0)
        else:
            phi0[:n] = plant_matrices(cfg)[0].phi0_row
        p = cfg.plant
        delay = cfg.scaling.time_from_si(p.actuator.delay_s + p.sensor.delay_s)
    size = a.shape[0]
    c = np.zeros((3, size))
    c[0, 0], c[1], c[2, n - 1] = 1.0, phi0, 1.0
    dt = cfg.time.dt
    ad, bd = _zoh(a, b, dt)
    if delay <= 0.0:
        return ad, bd, c
    j = int(delay // dt)
    frac = delay - j * dt
    late, first = _zoh(a, b, dt - frac)  # U_{k−j} over the last Δt − δ …
    new = first
    old = late @ _zoh(a, b, frac)[1]  # … after U_{k−j−1} over the first δ
    m = j + 1  # the register: u_{k−1} … u_{k−m}
    big = np.zeros((size + m, size + m))
    big[:size, :size] = ad
    b_aug = np.zeros(size + m)
    if j == 0:
        b_aug[:size] = new
    else:
        big[:size, size + j - 1] = new
    big[:size, size + j] = old
    b_aug[size] = 1.0  # u_k enters the register
    for i in range(1, m):
        big[size + i, size + i - 1] = 1.0
    return big, b_aug, np.hstack([c, np.zeros((3, m))])


def _slots(observer) -> list[tuple[np.ndarray, object]]:
    """The observer's state: (array, index) pairs of its mutable entries (two shape rows and
    the remembered measurements; the modal filter's states)."""
    from ..observer import modal_step as MS
    from ..observer import step as S

    grid = observer.arrays[0]
    rows = [(grid[S.CUR], slice(None)), (grid[S.PREV], slice(None))]
    if observer.kind == "modal":
        vec = observer.arrays[3]
        n = 2 * observer.modes
        return rows + [(vec, slice(MS.V_SCALARS, MS.V_SCALARS + n)),
                       (vec, np.array([MS.V_W_PREV, MS.V_MEAS_W0, MS.V_MEAS_WT0]))]
    scalars = observer.arrays[-1]
    return rows + [(scalars, np.array([S.MEAS_W0, S.MEAS_PHI0, S.MEAS_WT0]))]


def _probe(observer, command) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(F, H, L) of the observer step and the law, read off the kernels (module notes)."""
    slots = _slots(observer)
    sizes = [len(idx) if isinstance(idx, np.ndarray) else arr[idx].size for arr, idx in slots]
    total = sum(sizes)

    def put(v: np.ndarray) -> None:
        at = 0
        for (arr, idx), size in zip(slots, sizes):
            arr[idx] = v[at:at + size]
            at += size

    def get() -> np.ndarray:
        return np.concatenate([np.atleast_1d(arr[idx]) for arr, idx in slots])

    f = np.empty((total, total))
    h = np.empty((total, 3))
    law = np.empty(total)
    eye = np.eye(total)
    for i in range(total):
        put(eye[i])
        law[i] = command()
        put(eye[i])
        observer.step(0.0, 0.0, 0.0)
        f[:, i] = get()
    for j, z in enumerate(np.eye(3)):
        put(np.zeros(total))
        observer.step(*z)
        h[:, j] = get()
    return f, h, law


def linear_loop(cfg, *, cache_dir=None) -> LinearLoop:
    """The linear sampled loop of ``cfg`` (its observer and law, Δt = ``time.dt``)."""
    return linear_controller(cfg, cache_dir=cache_dir)[0]


def linear_controller(cfg, *, cache_dir=None):
    """(loop, observer, law, slots): :func:`linear_loop` and the primed observer and law it was
    read from (limits off), with the observer's state slots (for :func:`state_map`)."""
    from ..control import FORCE_LIMIT, MAX_STEP
    from ..observer import make_observer
    from . import make_law, offline_command

    observer = make_observer(cfg, cache_dir=cache_dir)
    law = make_law(cfg, observer)
    law.state[FORCE_LIMIT] = law.state[MAX_STEP] = math.inf
    observer.reset()
    observer.step(0.0, 0.0, 0.0)  # primed: every later call is the linear step
    f, h, gains = _probe(observer, offline_command(law, observer))
    ad, bd, c = plant_discrete(cfg)
    loop = LinearLoop(ad=ad, bd=bd, c=c, f=f, h=h, law=gains, dt=cfg.time.dt, plant_states=ad.shape[0])
    return loop, observer, law, _slots(observer)


def state_map(observer, law, slots) -> np.ndarray:
    """E with x̂ = E o for an :class:`~.lqr_step.LqrLaw` (so U = −G E o for any gain G)."""
    sizes = [len(idx) if isinstance(idx, np.ndarray) else arr[idx].size for arr, idx in slots]
    total = sum(sizes)
    out = np.empty((law.xhat.size, total))
    for i, unit in enumerate(np.eye(total)):
        at = 0
        for (arr, idx), size in zip(slots, sizes):
            arr[idx] = unit[at:at + size]
            at += size
        out[:, i] = law.estimate()
    return out


def check_stable(cfg, loop: LinearLoop | None = None) -> LinearLoop:
    """Refuse a ``control.law: lqr`` loop that is unstable on the plant's model.

    Raises
    ------
    ConfigError
        Naming the closed-loop eigenvalue of largest |z| (and its λ = ln z/Δt).
    """
    loop = linear_loop(cfg) if loop is None else loop
    z = loop.eigenvalues()
    worst = z[int(np.argmax(np.abs(z)))]
    if abs(worst) > 1.0 + STABILITY_TOLERANCE:
        lam = complex(np.log(complex(worst)) / loop.dt)
        scale = cfg.scaling
        model = "plant's model (the plant: block)" if cfg.plant is not None else "element model"
        raise ConfigError(
            f"control.lqr: the LQG loop is not stable on the {model}: closed-loop eigenvalue "
            f"z = {worst.real:.6g}{worst.imag:+.6g}j (|z| = {abs(worst):.6g}; λ = ln z/Δt = "
            f"{lam.real:.4g}{lam.imag:+.4g}j model units, "
            f"{scale.frequency_to_hz(abs(lam.imag)):.4g} Hz growing at "
            f"{scale.rate_to_si(lam.real):.4g}/s; modes above the design's K grow: spillover); give the "
            "plant's damping (plant.damping.*), fewer control.lqr.modes or a larger control.lqr.r")
    return loop


def margins_summary(loop: LinearLoop, margins: Margins, scale) -> dict:
    """The JSON block ``modes`` and ``tune`` print (``scale``: the run's :class:`~beamrig.units.Scaling`)."""
    return {
        "gain_margin": margins.gain_upper,  #: factor on the command (None: beyond GAIN_SEARCH)
        "gain_margin_db": margins.gain_upper_db,
        "gain_margin_lower": margins.gain_lower,
        "delay_margin_s": None if margins.delay is None else scale.time_to_si(margins.delay),
        "delay_margin_model": margins.delay,
        "crossover_hz": None if margins.crossover is None else scale.frequency_to_hz(margins.crossover),
        "loop_spectral_radius": (radius := loop.spectral_radius()),
        "loop_stable": radius <= 1.0 + STABILITY_TOLERANCE,  #: else no gain margin (None)
        "gain_search": [1.0 / GAIN_SEARCH, GAIN_SEARCH],
    }


def margins_or_reason(cfg) -> tuple[LinearLoop | None, dict]:
    """(loop, :func:`margins_summary`) of ``cfg`` (at the loop's Δt, in its ``scaling``'s SI), or (None, {"error": why})
    when its observer cannot run at that Δt (the passivity law's reports go on without them)."""
    from ..errors import BeamrigError

    try:
        loop = linear_loop(cfg)
    except BeamrigError as exc:
        return None, {"error": str(exc)}
    return loop, margins_summary(loop, loop.margins(), cfg.scaling)
