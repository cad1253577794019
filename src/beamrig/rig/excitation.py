r"""Identification experiments in the live loop: ``control --excite chirp:F0:F1:T:AMP | hold``.

With an excitation the passivity law is off; the controller commands instead

* ``hold`` — a stiff position hold of the base on the measured W (a tap test: the
  base stays put while the beam rings down);
* ``chirp:F0:F1:T:AMP`` — a linear base-force chirp
  :math:`F(t) = A\sin 2\pi(f_0 t + (f_1 - f_0)t^2/2T)` for T seconds on top of a soft
  centring spring, then the hold (the beam's free decay is the end of the log).

Why a hold law and not a protocol change: the drive is a force actuator (PROTOCOL.md
has no position mode), and a PD law on the encoder's W computed by the controller is a
position hold with gains chosen from the model.  Its stiffness aims at the total moving
mass (beam ε plus base m, model units) on a spring at ten times the first clamped-base
mode, so the base is a wall for the modes one identifies (their frequencies move by
≈ (Ω₁/Ω_h)² of themselves); its damper acts on the base node's own mass m, whose local
dynamics are the fast ones, at b = m/(2Δt) or less.  The sampled loop (force held over the
period, velocity by backward difference) is checked on the element model
(:func:`sampled_radius`), halving the stiffness until it is stable: on a light carriage
at a slow rate the hold is softer than 10 Ω₁: the start line of ``control`` prints the
hold's gains, and the log's metadata records them.  The chirp's centring spring sits at
a quarter of min(Ω₁, 2πF0), ζ = 0.7: it keeps the base from drifting (a sine force from
rest has a mean velocity) without masking the band.  Every command is saturated at
``control.force_limit``; the controller's supervision (travel limit, timeouts, drive
faults) stays active.  Units: F0, F1 in Hz, T in s, AMP in N; the
gains are converted through :class:`beamrig.units.Scaling`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..config import Config, resolved
from ..errors import ConfigError

__all__ = ["Excitation", "ExcitationSpec", "HoldGains", "hold_gains", "sampled_radius"]

HOLD_RATIO = 10.0  #: hold frequency / first clamped-base frequency
CENTRE_RATIO = 0.25  #: centring frequency / min(Ω₁, 2πF0)
ZETA = 0.7  #: damping ratio of the centring spring
HOLD_DAMPING = (0.5, 0.2, 0.1, 0.05)  #: the hold damper b = this · m/Δt, first that is stable
HALVINGS = 24  #: the stiffness is halved at most this often
MODEL_NODES = 41  #: most nodes of the stability check's model
#: The sampled collocated loop pushes the undamped model's modes near the Nyquist frequency
#: a hair outside the unit circle (|z| − 1 ≈ 3e-4 per step on the paper beam at 50 Hz,
#: whatever the gains); a growth rate below this fraction of Ω₁ counts as stable: any real
#: beam's material damping of those modes (ζω ≥ 0.1 % of 10 Ω₁) exceeds it.
GROWTH = 0.01


@dataclass(frozen=True)
class ExcitationSpec:
    """A parsed ``--excite`` value (SI)."""

    kind: str  #: "hold" or "chirp"
    f0_hz: float = 0.0
    f1_hz: float = 0.0
    duration_s: float = 0.0
    amplitude_n: float = 0.0

    @classmethod
    def parse(cls, text: str) -> "ExcitationSpec":
        """``hold`` or ``chirp:F0:F1:T:AMP``; a bad value is a ConfigError naming ``--excite``."""
        if text == "hold":
            return cls("hold")
        parts = text.split(":")
        if parts[0] != "chirp" or len(parts) != 5:
            raise ConfigError(f"--excite: {text[:80]!r} is neither 'hold' nor 'chirp:F0:F1:T:AMP'")
        try:
            f0, f1, dur, amp = (float(p) for p in parts[1:])
        except ValueError:
            raise ConfigError(f"--excite: {text[:80]!r}: F0, F1, T and AMP must be numbers") from None
        if not all(math.isfinite(v) for v in (f0, f1, dur, amp)):
            raise ConfigError(f"--excite: {text[:80]!r}: values must be finite")
        if not (0.0 < f0 < f1 and dur > 0.0 and amp > 0.0):
            raise ConfigError(f"--excite: {text[:80]!r}: need 0 < F0 < F1, T > 0 and AMP > 0")
        return cls("chirp", f0, f1, dur, amp)

    def __str__(self) -> str:
        if self.kind == "hold":
            return "hold"
        return f"chirp:{self.f0_hz:g}:{self.f1_hz:g}:{self.duration_s:g}:{self.amplitude_n:g}"


@dataclass(frozen=True)
class HoldGains:
    """PD gains in SI: the stiff hold (k, b) and the chirp's centring spring (k, b)."""

    hold_n_per_m: float
    hold_ns_per_m: float
    centre_n_per_m: float
    centre_ns_per_m: float


def hold_gains(cfg: Config, spec: ExcitationSpec) -> HoldGains:
    """The hold and centring gains for a rig config (``time.dt`` = one loop period).

    The stiffness starts at (ε + m)(10 Ω₁)² and is halved until, with one of the
    dampers b = ``HOLD_DAMPING``·m/Δt (m the base node's mass: it damps the base within a
    few periods), the sampled closed loop (:func:`sampled_radius`) is stable.
    """
    from ..model.modes import clamped_frequencies

    scale = cfg.scaling
    eps, m, dt = _model_numbers(cfg)
    mass = eps + m  # the moving mass in model units (beam ε·∫1, base m)
    omega1 = float(clamped_frequencies(eps, m, cfg.nodes)[0])
    base = max(m, eps / (cfg.nodes - 1)) / dt  # b·Δt/m: the damper's step on the base node
    stiffness = mass * (HOLD_RATIO * omega1) ** 2
    bound = 1.0 + GROWTH * omega1 * dt
    for _ in range(HALVINGS):
        damping = next((base * d for d in HOLD_DAMPING
                        if sampled_radius(cfg, stiffness, base * d) <= bound), None)
        if damping is not None:
            break
        stiffness *= 0.5
    else:
        raise ConfigError("--excite: no stable hold found for this beam at rig.rate_hz "
                          f"{cfg.rig.rate_hz:g} (raise the rate)")
    omega_c = CENTRE_RATIO * min(omega1, scale.angular_frequency_from_hz(spec.f0_hz or math.inf))
    return HoldGains(scale.stiffness_to_si(stiffness), scale.damping_to_si(damping),
                     scale.stiffness_to_si(mass * omega_c ** 2),
                     scale.damping_to_si(2.0 * ZETA * omega_c * mass))


def _model_numbers(cfg: Config) -> tuple[float, float, float]:
    """ε, m and Δt (one loop period) in model units."""
    return (resolved(cfg.model.eps, "model.eps"), resolved(cfg.model.base_mass, "model.base_mass"),
            resolved(cfg.time.dt, "time.dt"))


def sampled_radius(cfg: Config, stiffness: float, damping: float) -> float:
    r"""Spectral radius of the sampled hold loop on the element model (model units).

    :math:`M\ddot w + K w = e U` with U held over each period (exact discretisation,
    the live loop's timing: W_k measured, U_k sent, applied until t_{k+1}) and
    :math:`U_k = -k W_k - b (W_k - W_{k-1})/\Delta t`; state (w, w_t, W_{k-1}).  At most
    ``MODEL_NODES`` nodes: the base's local dynamics decide stability, not the fine modes.
    """
    import numpy as np
    from scipy.linalg import expm

    from ..model.fem import assemble

    nodes = min(cfg.nodes, MODEL_NODES)
    eps, m, dt = _model_numbers(cfg)
    mats = assemble(eps, m, nodes)
    n = nodes
    minv = np.linalg.inv(mats.mass)
    cont = np.zeros((2 * n + 1, 2 * n + 1))
    cont[:n, n:2 * n] = np.eye(n)
    cont[n:2 * n, :n] = -minv @ mats.stiffness
    cont[n:2 * n, 2 * n] = minv[:, -1]
    step = expm(cont * dt)
    ad, bd = step[:2 * n, :2 * n], step[:2 * n, 2 * n]
    gain = np.zeros(2 * n + 1)  # U_k as a row on (w, w_t, W_{k-1})
    gain[n - 1] = -stiffness - damping / dt
    gain[2 * n] = damping / dt
    loop = np.zeros((2 * n + 1, 2 * n + 1))
    loop[:2 * n, :] = np.hstack([ad, np.zeros((2 * n, 1))]) + np.outer(bd, gain)
    loop[2 * n, n - 1] = 1.0
    return float(np.max(np.abs(np.linalg.eigvals(loop))))


class Excitation:
    """The command of an identification run, one call per RUNNING cycle.

    ``excitation(k, base_m)`` → force in N for the k-th running cycle (k = 0 first)
    with the encoder's W in metres; saturated at ``control.force_limit``.  Built
    before the loop (the mode solve is here), plain float arithmetic on the loop.
    """

    def __init__(self, cfg: Config, spec: ExcitationSpec) -> None:
        self.spec = spec
        self.scale = cfg.scaling  #: the run's (its config's)
        self.gains = hold_gains(cfg, spec)
        self.period_s = 1.0 / cfg.rig.rate_hz
        self.limit_n = self.scale.force_to_si(resolved(cfg.control.force_limit, "control.force_limit"))
        self.chirp_cycles = round(spec.duration_s / self.period_s) if spec.kind == "chirp" else 0
        self.amplitude_n = spec.amplitude_n  #: the chirp's, live-tunable (rig/tuning.py)
        self._ref = self._last = math.nan

    def metadata(self) -> dict[str, str]:
        """What the log's ``beamrig`` metadata records about the experiment."""
        g = self.gains
        return {"excitation": str(self.spec), "excitation_hold_N_per_m": f"{g.hold_n_per_m:.12g}",
                "excitation_hold_Ns_per_m": f"{g.hold_ns_per_m:.12g}",
                "excitation_centre_N_per_m": f"{g.centre_n_per_m:.12g}",
                "excitation_centre_Ns_per_m": f"{g.centre_ns_per_m:.12g}"}

    def __call__(self, k: int, base_m: float) -> float:
        g, spec = self.gains, self.spec
        if k == 0 or self._ref != self._ref:
            self._ref = self._last = base_m
        velocity = (base_m - self._last) / self.period_s
        self._last = base_m
        if k < self.chirp_cycles:
            t = k * self.period_s
            phase = 2.0 * math.pi * (spec.f0_hz * t
                                     + 0.5 * (spec.f1_hz - spec.f0_hz) * t * t / spec.duration_s)
            u = (self.amplitude_n * math.sin(phase)
                 - g.centre_n_per_m * (base_m - self._ref) - g.centre_ns_per_m * velocity)
        else:
            if k == self.chirp_cycles and k > 0:
                self._ref = base_m  # the clamped hold starts where the chirp left the base
            u = -g.hold_n_per_m * (base_m - self._ref) - g.hold_ns_per_m * velocity
        return max(-self.limit_n, min(self.limit_n, u))
