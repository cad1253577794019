"""SI ⇄ model units: the only place that converts.

The numerics run in the paper's nondimensional units (length L, time
T = L²√(ρA/EI), force κGA).  The CAN protocol carries SI (and a rotary CiA 402
drive motor torque: :func:`torque_to_force`).  Without a
``model.physical`` block the scale is the identity (1 m, 1 s, 1 N per unit), so a
purely numerical config still runs on the rig.  A run's :class:`Scaling` is its
config's ``cfg.scaling``, computed once with the config; every other module converts
by calling this one (tests/test_architecture.py checks that none reads the unit sizes).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .config import Config, PhysicalConfig, PhysicalGains, resolved
from .errors import ConfigError


# The conversions the control kernel needs, as plain functions of the scale constants:
# Scaling's methods call them, and rig/control_step.py compiles these very functions with
# numba (so the loop converts inside its one kernel call, by the same arithmetic).
def length_from_si(metres: float, length_m: float) -> float:
    return metres / length_m


def velocity_from_si(metres_per_s: float, length_m: float, time_s: float) -> float:
    return metres_per_s * time_s / length_m


def force_to_si(value: float, force_N: float) -> float:
    return value * force_N


def frequency_to_hz(omega: float, time_s: float) -> float:
    """An angular frequency in model units (per ``time_s`` seconds) → Hz."""
    return omega / (2.0 * math.pi * time_s)


def angular_frequency_from_hz(hz: float, time_s: float) -> float:
    """A frequency in Hz → angular frequency in model units (per ``time_s`` seconds), 2π f T.

    Rounded as (2π f) T; :meth:`Scaling.angular_frequency_from_hz` rounds 2π (f T).  Each
    is the order its caller always had: identify's least-squares fits move by up to 1e-6
    with the last bit of their band frequencies, and the live loop's hold gains stay bit for bit.
    """
    return 2.0 * math.pi * hz * time_s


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


# The beam's nondimensional parameters from its SI data (model.physical): the shear
# parameter ε and masses in model units, ε M/(ρA L) (the base's m, a tip mass's μ).
def shear_parameter(p: PhysicalConfig) -> float:
    """ε = EI/(κGA L²)."""
    return p.EI / (p.kappa_G_A * p.length**2)


def mass_from_si(kg: float, p: PhysicalConfig) -> float:
    """A mass in kg → model units: ε M/(ρA L)."""
    return shear_parameter(p) * kg / (p.rho_A * p.length)


# Identification (identify/): the SI data from a fitted ε and time unit T with the logged
# L and ρA, the inverses of shear_parameter, Scaling.from_physical and mass_from_si.
def stiffnesses_from_fit(length: float, rho_A: float, eps: float, time_s: float) -> tuple[float, float]:
    """(EI, κGA): EI = ρA L⁴/T², κGA = EI/(ε L²)."""
    ei = rho_A * length ** 4 / time_s ** 2
    return ei, ei / (eps * length ** 2)


def kg_per_mass_unit(length: float, rho_A: float, eps: float) -> float:
    """One model mass unit in kg: ρA L/ε."""
    return rho_A * length / eps


def beam_masses(kg: float, length: float, rho_A: float) -> float:
    """A mass in beam masses ρA L (the fit's tip mass, independent of ε)."""
    return kg / (rho_A * length)


def compliance_unit(length: float, rho_A: float, eps: float, time_s: float) -> float:
    """One model compliance unit L/F in m/N: ε T²/(ρA L) (F = κGA = ρA L²/(ε T²))."""
    return eps * time_s ** 2 / (rho_A * length)


#: w(0,0)/A of the initial shape of paper (44), w(x,0) = A (1−x)² sin(1.6π(1−x)), at the tip
TIP_SHAPE = math.sin(1.6 * math.pi)


@dataclass(frozen=True)
class Scaling:
    length_m: float = 1.0  #: one model length unit in metres
    time_s: float = 1.0  #: one model time unit in seconds
    force_N: float = 1.0  #: one model force unit in newtons

    # A run's Scaling is its config's ``cfg.scaling`` (computed once, with the config):
    # only config.py builds one (or takes MODEL_UNITS).
    @classmethod
    def from_physical(cls, p: PhysicalConfig) -> "Scaling":
        # L·L, not L**2: a float power raises OverflowError where a product gives inf,
        # which check() reports as an unusable unit naming the key
        return cls(length_m=p.length, time_s=p.length * p.length * math.sqrt(p.rho_A / p.EI),
                   force_N=p.kappa_G_A)

    def check(self) -> None:
        """Refuse a unit of 0, inf or NaN size (extreme ``model.physical`` data), naming the
        key that fixes it."""
        for key, name, unit in (("length", "length unit L", self.length_m),
                                ("EI", "time unit L²√(ρA/EI)", self.time_s),
                                ("kappa_G_A", "force unit κGA", self.force_N)):
            if not (0 < unit < math.inf and 0 < 1 / unit < math.inf):
                raise ConfigError(f"{key}: gives a {name} of {unit:g}, not a usable scale")

    # Displacements (w, W) are lengths; angles (φ) are already dimensionless.
    def length_to_si(self, value: float) -> float:
        return value * self.length_m

    def length_from_si(self, metres: float) -> float:
        return length_from_si(metres, self.length_m)

    def length_per_metre(self) -> float:
        """1/L: the factor that takes an array of lengths in metres to model units."""
        return 1.0 / self.length_m

    def velocity_to_si(self, value: float) -> float:
        return value * self.length_m / self.time_s

    def velocity_from_si(self, metres_per_s: float) -> float:
        return velocity_from_si(metres_per_s, self.length_m, self.time_s)

    def force_to_si(self, value: float) -> float:
        return force_to_si(value, self.force_N)

    def force_from_si(self, newtons: float) -> float:
        return newtons / self.force_N

    def time_to_si(self, value: float) -> float:
        return value * self.time_s

    def time_from_si(self, seconds: float) -> float:
        return seconds / self.time_s

    def rate_to_si(self, value: float) -> float:
        """A rate per model time unit (a decay rate σ, Re λ) → per second."""
        return value / self.time_s

    def force_rate_from_si(self, newtons_per_s: float) -> float:
        """A force rate (the slew limit) in N/s → model force per model time."""
        return newtons_per_s * self.time_s / self.force_N

    def force_rate_to_si(self, value: float) -> float:
        return value * self.force_N / self.time_s

    def shape_amplitude_from_tip_m(self, tip_m: float) -> float:
        """The amplitude A of paper (44) whose tip deflection w(0,0) = A L sin(1.6π) is ``tip_m``."""
        return tip_m / (self.length_m * TIP_SHAPE)

    def shape_amplitude_to_tip_m(self, amplitude: float) -> float:
        return amplitude * self.length_m * TIP_SHAPE

    def frequency_to_hz(self, omega: float) -> float:
        """Angular frequency in model units → Hz."""
        return frequency_to_hz(omega, self.time_s)

    def angular_frequency_from_hz(self, hz: float) -> float:
        """A frequency in Hz → angular frequency in model units, 2π (f T) (cycles per model
        time unit, times 2π; see the module function :func:`angular_frequency_from_hz`)."""
        return 2.0 * math.pi * self.time_to_si(hz)

    def time_constant_from_bandwidth(self, hz: float) -> float:
        """A first-order lag's time constant 1/(2π f) for a bandwidth in Hz, in model time."""
        return self.time_from_si(1.0 / (2.0 * math.pi * hz))

    def damping_from_si(self, ns_per_m: float) -> float:
        """A viscous coefficient in N s/m → model units (force per velocity)."""
        return ns_per_m * self.length_m / (self.force_N * self.time_s)

    # The law's gains: U = −c0 W − c1 W_t in model units is U_SI = −k W_SI − b W_t,SI with
    # k = c0 F/L and b = c1 F T/L (F, L, T the force, length and time units).
    def stiffness_to_si(self, c0: float) -> float:
        return c0 * self.force_N / self.length_m

    def damping_to_si(self, c1: float) -> float:
        return c1 * self.force_N * self.time_s / self.length_m

    def gains_from_si(self, gains: PhysicalGains) -> tuple[float, float, float]:
        """(c0, c1, force_limit) in model units from ``control.physical``."""
        return (gains.stiffness_N_per_m * self.length_m / self.force_N,
                gains.damping_Ns_per_m * self.length_m / (self.force_N * self.time_s),
                self.force_from_si(gains.force_limit_N))

    @classmethod
    def gains_summary(cls, cfg: Config, c0: float | None = None,
                      c1: float | None = None) -> dict[str, float]:
        """The law's gains in both forms (the config's, or ``c0``/``c1``), for summaries.

        Keys ``c0``, ``c1``, ``force_limit`` (model units) and ``stiffness_N_per_m``,
        ``damping_Ns_per_m``, ``force_limit_N`` (SI; equal to the model numbers
        without ``model.physical``, whose scale is the identity).
        """
        scale = cfg.scaling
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
        scale, rig = cfg.scaling, cfg.rig
        travel = resolved(rig.travel_limit, "rig.travel_limit")
        slew = resolved(rig.slew_limit, "rig.slew_limit")
        return {"travel_limit": travel, "travel_limit_m": scale.length_to_si(travel),
                "slew_limit": slew, "slew_limit_N_per_s": scale.force_rate_to_si(slew),
                "speed_limit_m_per_s": rig.speed_limit_m_per_s, "start_window_m": rig.start_window_m}

    @classmethod
    def run_summary(cls, cfg: Config) -> dict[str, float | None]:
        """An offline run's step, duration and initial shape in both forms, and the limits."""
        scale = cfg.scaling
        duration = resolved(cfg.time.duration, "time.duration")
        amplitude = resolved(cfg.initial.shape_amplitude, "initial.shape_amplitude")
        return {"dt_s": scale.time_to_si(resolved(cfg.time.dt, "time.dt")), "duration": duration,
                "duration_s": scale.time_to_si(duration), "shape_amplitude": amplitude,
                "tip_deflection_m": scale.shape_amplitude_to_tip_m(amplitude),
                **cls.limits_summary(cfg)}


#: The identity scale (1 m, 1 s, 1 N per model unit): a config without ``model.physical``.
MODEL_UNITS = Scaling()
