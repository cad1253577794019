"""The ``plant:`` config block: what the simulated plant has that the controller's model lacks.

The observer and the law are designed on ``model:`` (an undamped shear beam, an
ideal force actuator, ideal sensors).  ``plant:`` gives the simulated plant — offline
``simulate``/``robustness``, ``beamrig plant``, ``demo`` — the non-idealities of a real
bench; the controller never reads it.  Without the block (or with an empty one) the
plant *is* the model and every result is bit-identical to a config without it.

Units: ``rotary_inertia`` and ``tip_mass`` are model units (μ = ε (r/L)², the tip mass
scaled like ``model.base_mass``); every key with a unit suffix is SI (``_hz``, ``_s``,
``_N``, ``_kg`` …) and converted by :class:`beamrig.units.Scaling` (without
``model.physical`` the scaling is the identity: SI = model units).  Derivations:
``docs/plant-model.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

from .errors import ConfigError


@dataclass(frozen=True)
class SensorChannels:
    """One value per measurement: w(0) [m], φ(0) [rad], W [m]; 0 = off."""

    w0: float = 0.0
    phi0: float = 0.0
    W: float = 0.0


@dataclass(frozen=True)
class PlantDamping:
    #: retardation time η [s] of Kelvin–Voigt (strain-rate) damping of shear and bending:
    #: stresses ∝ strain + η·strain rate; a mode of frequency ω gets ζ ≈ ηω/2
    kelvin_voigt: float = 0.0
    #: ζ added to every clamped-base mode of the plant (a damping matrix diagonal in them)
    modal_ratio: float = 0.0


@dataclass(frozen=True)
class PlantActuator:
    #: −3 dB bandwidth of the drive's force loop, a first-order lag τ Ḟ = U − F with
    #: τ = 1/(2π·bandwidth); absent: the force follows the command at once
    bandwidth_hz: float | None = None
    delay_s: float = 0.0  #: transport delay of the command
    force_resolution: float = 0.0  #: quantisation step of the commanded force [N]


@dataclass(frozen=True)
class PlantFriction:
    """Stage guide friction F = −c_v V − F_c tanh(V/v_s) (a regularised Coulomb law)."""

    coulomb_N: float = 0.0  #: F_c
    viscous_Ns_per_m: float = 0.0  #: c_v
    regularisation_m_per_s: float = 1.0e-4  #: v_s: below it the Coulomb force grows linearly


@dataclass(frozen=True)
class PlantSensor:
    """The tip sensor's and the encoder's errors, applied in this order: delay, bias, noise, quantisation."""

    noise: SensorChannels = field(default_factory=SensorChannels)  #: σ of white Gaussian noise
    bias: SensorChannels = field(default_factory=SensorChannels)  #: constant offset (any sign)
    quantisation: SensorChannels = field(default_factory=SensorChannels)  #: step (round to nearest)
    delay_s: float = 0.0  #: the measurement is this old when it is read (linear interpolation)
    seed: int = 0  #: noise generator seed


@dataclass(frozen=True)
class PlantConfig:
    rotary_inertia: float = 0.0  #: μ of μ φ_tt = ε φ_xx − φ + w_x (Timoshenko), model units
    tip_mass: float | None = None  #: point mass at the free end, model units (as model.base_mass)
    tip_mass_kg: float | None = None  #: or in kg (needs model.physical)
    damping: PlantDamping = field(default_factory=PlantDamping)
    actuator: PlantActuator = field(default_factory=PlantActuator)
    friction: PlantFriction = field(default_factory=PlantFriction)
    sensor: PlantSensor = field(default_factory=PlantSensor)
    #: the live plant's encoder reads W + this [m] (a stage that powers up off encoder zero;
    #: ``rig.reference`` finds it); offline runs have no encoder zero and ignore it
    encoder_offset_m: float = 0.0

    def __post_init__(self) -> None:
        if self.tip_mass is not None and self.tip_mass_kg is not None:
            raise ConfigError("tip_mass: give tip_mass (model units) or tip_mass_kg, not both")

    @property
    def beam_keys(self) -> list[str]:
        """The set keys that change the beam or the drive (not the sensors)."""
        keys = [f"plant.{k}" for k in ("rotary_inertia", "tip_mass", "tip_mass_kg")
                if getattr(self, k) not in (None, 0.0)]
        for section in ("damping", "actuator", "friction"):
            block = getattr(self, section)
            keys += [f"plant.{section}.{f.name}" for f in fields(block)
                     if f.name != "regularisation_m_per_s" and getattr(block, f.name) not in (None, 0.0)]
        return keys

    @property
    def sensor_keys(self) -> list[str]:
        s = self.sensor
        keys = [f"plant.sensor.{kind}.{f.name}" for kind in ("noise", "bias", "quantisation")
                for f in fields(SensorChannels) if getattr(getattr(s, kind), f.name) != 0.0]
        return keys + (["plant.sensor.delay_s"] if s.delay_s else [])


#: keys that must be ≥ 0, and those that must be > 0 when given
_NON_NEGATIVE = ("rotary_inertia", "tip_mass", "tip_mass_kg", "damping.kelvin_voigt",
                 "damping.modal_ratio", "actuator.delay_s", "actuator.force_resolution",
                 "friction.coulomb_N", "friction.viscous_Ns_per_m", "sensor.delay_s", "sensor.seed",
                 *(f"sensor.{k}.{c}" for k in ("noise", "quantisation") for c in ("w0", "phi0", "W")))
_POSITIVE = ("actuator.bandwidth_hz", "friction.regularisation_m_per_s")
#: ζ of a mode beyond this is overdamped nonsense for a structure (and the decay test's model)
MAX_MODAL_RATIO = 1.0


def _get(plant: PlantConfig, dotted: str):
    value = plant
    for part in dotted.split("."):
        value = getattr(value, part)
    return value


def refuse_paper_scheme(plant) -> None:
    """The paper scheme takes ``plant.sensor`` only: a beam or drive effect is an error
    (the config's ``sim.scheme``, or a plant node's ``--scheme paper``)."""
    if plant is not None and plant.beam_keys:
        raise ConfigError(f"{plant.beam_keys[0]}: the paper scheme cannot represent it "
                          "(use sim.scheme: energy; the paper scheme takes plant.sensor only)")


def validate(cfg) -> None:
    """Check ``cfg.plant`` against the rest of ``cfg`` (called by :func:`beamrig.config.from_dict`).

    Every error names its key: bounds, ``tip_mass_kg`` without ``model.physical``,
    and keys the paper scheme cannot represent (it takes ``plant.sensor`` only).
    """
    plant = cfg.plant
    if plant is None:
        return
    for key in _NON_NEGATIVE:
        value = _get(plant, key)
        if value is not None and not value >= 0:
            raise ConfigError(f"plant.{key}: must be >= 0, got {value}")
    for key in _POSITIVE:
        value = _get(plant, key)
        if value is not None and not value > 0:
            raise ConfigError(f"plant.{key}: must be > 0, got {value}")
    if plant.damping.modal_ratio > MAX_MODAL_RATIO:
        raise ConfigError(f"plant.damping.modal_ratio: must be <= {MAX_MODAL_RATIO:g} "
                          f"(a damping ratio), got {plant.damping.modal_ratio}")
    if plant.tip_mass_kg is not None and cfg.model.physical is None:
        raise ConfigError("plant.tip_mass_kg: needs model.physical (or give plant.tip_mass in model units)")
    if cfg.sim.scheme == "paper":
        refuse_paper_scheme(plant)
    step_s = min(1.0 / cfg.rig.rate_hz, cfg.scaling.time_to_si(cfg.time.dt))
    for key in ("actuator.delay_s", "sensor.delay_s"):  # the plant keeps this much history
        value = _get(plant, key)
        if value / step_s > MAX_DELAY_STEPS:
            raise ConfigError(f"plant.{key}: {value:g} s is more than {MAX_DELAY_STEPS} steps "
                              "of history")
    if not math.isfinite(plant.rotary_inertia):
        raise ConfigError("plant.rotary_inertia: must be finite")


#: Longest delay, in steps of the plant (offline Δt or the loop period), kept as history.
MAX_DELAY_STEPS = 100_000
