"""SI ⇄ model units: the only place that converts.

The numerics run in the paper's nondimensional units (length L, time
T = L²√(ρA/EI), force κGA).  The CAN protocol carries SI (and a rotary CiA 402
drive motor torque: :func:`torque_to_force`).  Without a
``model.physical`` block the scale is the identity (1 m, 1 s, 1 N per unit), so a
purely numerical config still runs on the rig.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .config import Config, PhysicalConfig, PhysicalGains, resolved


# The conversions the control kernel needs, as plain functions of the scale constants:
# Scaling's methods call them, and rig/control_step.py compiles these very functions with
# numba (so the loop converts inside its one kernel call, by the same arithmetic).
def length_from_si(metres: float, length_m: float) -> float:
    return metres / length_m


def velocity_from_si(metres_per_s: float, length_m: float, time_s: float) -> float:
    return metres_per_s * time_s / length_m


def force_to_si(value: float, force_n: float) -> float:
    return value * force_n


def frequency_to_hz(omega: float, time_s: float) -> float:
    """An angular frequency in model units (per ``time_s`` seconds) → Hz."""
    return omega / (2.0 * math.pi * time_s)


# A rotary motor on a screw or belt (a CiA 402 drive's 0x6402): its "torque" objects are motor
# torques.  Lossless transmission, F·v = τ·ω with v = feed·ω / (2π·gear): ``gear_ratio`` motor
# revolutions per revolution of the driving shaft (0x6091), ``feed_m_per_rev`` travel per
# shaft revolution (0x6092, the screw's lead).
def force_per_torque(feed_m_per_rev: float, gear_ratio: float = 1.0) -> float:
    """Stage force in N per N·m of motor torque: 2π·gear/feed."""
    return 2.0 * math.pi * gear_ratio / feed_m_per_rev


def torque_to_force(torque_nm: float, feed_m_per_rev: float, gear_ratio: float = 1.0) -> float:
    return torque_nm * force_per_torque(feed_m_per_rev, gear_ratio)


def force_to_torque(force_n: float, feed_m_per_rev: float, gear_ratio: float = 1.0) -> float:
    return force_n / force_per_torque(feed_m_per_rev, gear_ratio)


#: w(0,0)/A of the initial shape of paper (44), w(x,0) = A (1−x)² sin(1.6π(1−x)), at the tip
TIP_SHAPE = math.sin(1.6 * math.pi)


@dataclass(frozen=True)
class Scaling:
    length_m: float = 1.0  #: one model length unit in metres
    time_s: float = 1.0  #: one model time unit in seconds
    force_n: float = 1.0  #: one model force unit in newtons

    @classmethod
    def from_config(cls, cfg: Config) -> "Scaling":
        p = cfg.model.physical
        return cls() if p is None else cls.from_physical(p)

    @classmethod
    def from_physical(cls, p: PhysicalConfig) -> "Scaling":
        # L·L, not L**2: a float power raises OverflowError where a product gives inf,
        # which the config's validation reports as an unusable unit naming the key
        return cls(length_m=p.length, time_s=p.length * p.length * math.sqrt(p.rho_A / p.EI),
                   force_n=p.kappa_G_A)

    # Displacements (w, W) are lengths; angles (φ) are already dimensionless.
    def length_to_si(self, value: float) -> float:
        return value * self.length_m

    def length_from_si(self, metres: float) -> float:
        return length_from_si(metres, self.length_m)

    def velocity_to_si(self, value: float) -> float:
        return value * self.length_m / self.time_s

    def velocity_from_si(self, metres_per_s: float) -> float:
        return velocity_from_si(metres_per_s, self.length_m, self.time_s)

    def force_to_si(self, value: float) -> float:
        return force_to_si(value, self.force_n)

    def force_from_si(self, newtons: float) -> float:
        return newtons / self.force_n

    def time_to_si(self, value: float) -> float:
        return value * self.time_s

    def time_from_si(self, seconds: float) -> float:
        return seconds / self.time_s

    def force_rate_from_si(self, newtons_per_s: float) -> float:
        """A force rate (the slew limit) in N/s → model force per model time."""
        return newtons_per_s * self.time_s / self.force_n

    def force_rate_to_si(self, value: float) -> float:
        return value * self.force_n / self.time_s

    def shape_amplitude_from_tip_m(self, tip_m: float) -> float:
        """The amplitude A of paper (44) whose tip deflection w(0,0) = A L sin(1.6π) is ``tip_m``."""
        return tip_m / (self.length_m * TIP_SHAPE)

    def shape_amplitude_to_tip_m(self, amplitude: float) -> float:
        return amplitude * self.length_m * TIP_SHAPE

    def frequency_to_hz(self, omega: float) -> float:
        """Angular frequency in model units → Hz."""
        return frequency_to_hz(omega, self.time_s)

    def time_constant_from_bandwidth(self, hz: float) -> float:
        """A first-order lag's time constant 1/(2π f) for a bandwidth in Hz, in model time."""
        return self.time_from_si(1.0 / (2.0 * math.pi * hz))

    def damping_from_si(self, ns_per_m: float) -> float:
        """A viscous coefficient in N s/m → model units (force per velocity)."""
        return ns_per_m * self.length_m / (self.force_n * self.time_s)

    # The law's gains: U = −c0 W − c1 W_t in model units is U_SI = −k W_SI − b W_t,SI with
    # k = c0 F/L and b = c1 F T/L (F, L, T the force, length and time units).
    def stiffness_to_si(self, c0: float) -> float:
        return c0 * self.force_n / self.length_m

    def damping_to_si(self, c1: float) -> float:
        return c1 * self.force_n * self.time_s / self.length_m

    def gains_from_si(self, gains: PhysicalGains) -> tuple[float, float, float]:
        """(c0, c1, force_limit) in model units from ``control.physical``."""
        return (gains.stiffness_N_per_m * self.length_m / self.force_n,
                gains.damping_Ns_per_m * self.length_m / (self.force_n * self.time_s),
                self.force_from_si(gains.force_limit_N))

    @classmethod
    def gains_summary(cls, cfg: Config, c0: float | None = None,
                      c1: float | None = None) -> dict[str, float]:
        """The law's gains in both forms (the config's, or ``c0``/``c1``), for summaries.

        Keys ``c0``, ``c1``, ``force_limit`` (model units) and ``stiffness_N_per_m``,
        ``damping_Ns_per_m``, ``force_limit_N`` (SI; equal to the model numbers
        without ``model.physical``, whose scale is the identity).
        """
        scale = cls.from_config(cfg)
        c0 = resolved(cfg.control.c0, "control.c0") if c0 is None else c0
        c1 = resolved(cfg.control.c1, "control.c1") if c1 is None else c1
        force_limit = resolved(cfg.control.force_limit, "control.force_limit")
        return {"c0": c0, "c1": c1, "force_limit": force_limit,
                "stiffness_N_per_m": scale.stiffness_to_si(c0),
                "damping_Ns_per_m": scale.damping_to_si(c1),
                "force_limit_N": scale.force_to_si(force_limit)}

    @classmethod
    def limits_summary(cls, cfg: Config) -> dict[str, float | None]:
        """The rig's safety limits in both forms, for summaries: ``travel_limit``,
        ``slew_limit`` (model units), ``travel_limit_m``, ``slew_limit_N_per_s``,
        ``speed_limit_m_per_s`` (None: none) and ``start_window_m`` (SI)."""
        scale, rig = cls.from_config(cfg), cfg.rig
        travel = resolved(rig.travel_limit, "rig.travel_limit")
        slew = resolved(rig.slew_limit, "rig.slew_limit")
        return {"travel_limit": travel, "travel_limit_m": scale.length_to_si(travel),
                "slew_limit": slew, "slew_limit_N_per_s": scale.force_rate_to_si(slew),
                "speed_limit_m_per_s": rig.speed_limit_m_per_s, "start_window_m": rig.start_window_m}

    @classmethod
    def run_summary(cls, cfg: Config) -> dict[str, float | None]:
        """An offline run's step, duration and initial shape in both forms, and the limits."""
        scale = cls.from_config(cfg)
        duration = resolved(cfg.time.duration, "time.duration")
        amplitude = resolved(cfg.initial.shape_amplitude, "initial.shape_amplitude")
        return {"dt_s": scale.time_to_si(resolved(cfg.time.dt, "time.dt")), "duration": duration,
                "duration_s": scale.time_to_si(duration), "shape_amplitude": amplitude,
                "tip_deflection_m": scale.shape_amplitude_to_tip_m(amplitude),
                **cls.limits_summary(cfg)}
