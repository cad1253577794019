"""Run configuration: YAML → typed, frozen dataclasses, validated once at start-up.

Every key is checked when the file is loaded: unknown keys, missing keys, wrong
types, non-finite numbers, non-positive parameters, an unstable time step and a
grid or history beyond :data:`MAX_NODES` / :data:`MAX_HISTORY` are errors that name
the key (``grid.dx``, ``time.dt`` …) and, where there is one, the bound.  Nothing
downstream re-validates.  The YAML is read without anchors and aliases, and error
messages quote at most :data:`QUOTE_CHARS` characters of a value, so hostile input
costs neither memory nor screenfuls.  :func:`replaced` is the one way to derive a
config from another (``{"rig.rate_hz": 500.0}``).

All numbers are in the paper's nondimensional model units; ``model.physical``
(optional) ties them to SI, see :mod:`beamrig.units`.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import math
import types
import typing
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, Literal, Mapping, TypeVar, Union, get_args, get_origin

import yaml

from .drives import DRIVE_NAMES
from .observers import AUTO, OBSERVER_NAMES
from .config_version import CONFIG_VERSION, migrate
from .errors import ConfigError
from .stability import cfl_bound, within_cfl
from .plant_config import PlantConfig, validate as _validate_plant

if TYPE_CHECKING:
    from _typeshed import DataclassInstance

    from .units import Scaling


@dataclass(frozen=True)
class PhysicalConfig:
    """SI beam and stage data; they fix ε, m and the time/force/length units."""

    length: float  #: L [m]
    rho_A: float  #: mass per length ρA [kg/m]
    kappa_G_A: float  #: shear stiffness κGA [N]
    EI: float  #: bending stiffness EI [N m²]
    base_mass: float  #: moving-stage mass M [kg]

    def __post_init__(self) -> None:
        # Checked here, not in _validate: ε, m, the units and SI gains are derived from
        # these while the tree is built.
        for f in dataclasses.fields(self):
            if not getattr(self, f.name) > 0:
                raise ConfigError(f"{f.name}: must be > 0, got {getattr(self, f.name)}")
        self.scaling.check()

    @functools.cached_property
    def scaling(self) -> Scaling:
        """The units these data fix (:class:`beamrig.units.Scaling`), computed once."""
        from .units import Scaling  # units imports this module

        return Scaling.from_physical(self)


@dataclass(frozen=True)
class ModelConfig:
    """Give either ``eps`` and ``base_mass`` or a ``physical`` block."""

    eps: float | None = None
    base_mass: float | None = None
    physical: PhysicalConfig | None = None

    def __post_init__(self) -> None:
        if self.physical is None:
            for key in ("eps", "base_mass"):
                if getattr(self, key) is None:
                    raise ConfigError(f"model.{key}: missing (or give a model.physical block)")
            return
        if self.eps is not None or self.base_mass is not None:
            raise ConfigError("model: give either eps/base_mass or physical, not both")
        from .units import mass_from_si, shear_parameter  # units imports this module

        p = self.physical
        try:
            eps = shear_parameter(p)
            base_mass = mass_from_si(p.base_mass, p)
        except (ZeroDivisionError, OverflowError):  # extreme data: refused by the validation
            eps = base_mass = math.inf
        object.__setattr__(self, "eps", eps)
        object.__setattr__(self, "base_mass", base_mass)


@dataclass(frozen=True)
class GridConfig:
    dx: float  #: node spacing Δx; 1/Δx must be an integer


@dataclass(frozen=True)
class TimeConfig:
    """Give ``dt`` and ``duration`` in model units, or (with ``model.physical``) ``dt_s`` and
    ``duration_s`` in seconds; one form per key, the model-unit one is then derived."""

    dt: float | None = None  #: time step Δt (CFL: Δt ≤ Δx·√ε)
    duration: float | None = None  #: simulated time T
    dt_s: float | None = None  #: Δt in seconds (needs model.physical)
    duration_s: float | None = None  #: T in seconds (needs model.physical)


@dataclass(frozen=True)
class PhysicalGains:
    """The law's gains in SI at the stage: U [N] = −k W [m] − b W_t [m/s] (needs model.physical)."""

    stiffness_N_per_m: float  #: k
    damping_Ns_per_m: float  #: b
    force_limit_N: float  #: |U| ≤ this [N]


@dataclass(frozen=True)
class LqrConfig:
    """``control.law: lqr``: the weights of its cost (beamrig/laws/lqr_design.py); the
    defaults weigh the modes' and the base's energy against a command at the force limit."""

    #: K, the clamped-base modes of the controller's model (default: the modal observer's K)
    modes: int | None = None
    q_modes: float = 1.0  #: weight of the K modes' energy, per reference energy
    q_base: float = 1.0  #: weight of the base's energy (its mass and the reference spring)
    r: float = 1.0  #: weight of U², per force_limit²


@dataclass(frozen=True)
class ControlConfig:
    """Passivity law U = −c0·W − c1·W_t, saturated at ±force_limit (model units).

    Give either ``c0``, ``c1``, ``force_limit`` or a ``physical`` block (SI), not
    both; with ``physical`` the model-unit gains are derived from it
    (:meth:`beamrig.units.Scaling.gains_from_si`) and filled in.
    """

    c0: float | None = None
    c1: float | None = None
    force_limit: float | None = None
    physical: PhysicalGains | None = None
    #: the law: passivity (U = −c0·ŵ(1) − c1·ŵ_t(1)) or lqr (full-state feedback on the
    #: observer's estimate, control.lqr); both saturate and slew-limit alike
    law: Literal["passivity", "lqr"] = "passivity"
    lqr: LqrConfig = field(default_factory=LqrConfig)

    def __post_init__(self) -> None:
        given = [k for k in ("c0", "c1", "force_limit") if getattr(self, k) is not None]
        if self.physical is not None:
            if given:
                raise ConfigError(f"control: give either c0/c1/force_limit or physical, not both "
                                  f"(got physical and {', '.join(given)})")
            return
        for key in ("c0", "c1", "force_limit"):
            if key not in given:
                raise ConfigError(f"control.{key}: missing (or give a control.physical block)")


@dataclass(frozen=True)
class ChannelNoise:
    """Per-measurement values (σ of Gaussian noise, or quantisation step); 0 = off."""

    w0: float = 0.0
    phi0: float = 0.0
    W: float = 0.0


_OBSERVER_CHOICES = (AUTO, *OBSERVER_NAMES)  #: observer.kind's (a name: Literal[(a, *b)] is 3.11 syntax)


@dataclass(frozen=True)
class ObserverConfig:
    c0_tilde: float
    enabled: bool = False  #: run the controller on the observer's estimate
    variant: Literal["complete", "paper"] = "complete"
    kernel_method: Literal["march", "characteristics"] = "march"
    initial_scale: float = 1.5  #: observer starts at this × the plant's initial shape
    tip_velocity: Literal["estimated", "measured"] = "estimated"
    max_gain: float = 1.0e3  #: refuse kernels with max |p|, |p_y| above this
    noise: ChannelNoise = field(default_factory=ChannelNoise)
    quantisation: ChannelNoise = field(default_factory=ChannelNoise)
    noise_seed: int = 0
    #: ``backstepping`` (the kernel observer), ``modal`` (Kalman filter on the first
    #: ``modes`` modes, any ε) or ``auto``: backstepping when its kernel is admissible
    #: under ``max_gain`` and Δt ≤ Δx√ε, else modal (:mod:`beamrig.observer.select`);
    #: the choices are observers.py's table and ``auto``
    kind: Literal[_OBSERVER_CHOICES] = "auto"  # type: ignore[valid-type]  # (from a table: mypy reads no such Literal)
    modes: int | None = None  #: modal: K; default all modes below half the Nyquist frequency
    process_noise: float = 1.0e-5  #: modal: σ of white accelerations of the unit-L² modes (model units)


@dataclass(frozen=True)
class InitialConfig:
    """The initial shape: ``shape_amplitude`` (model units) or ``tip_deflection_m``, one of them."""

    #: ``zero``: both first time rows from the displacement (reproduces the paper);
    #: ``paper_wt``: paper (45) read as w_t(x,0) = −A (1−x)² sin(1.6π(1−x)).
    velocity: Literal["zero", "paper_wt"]
    shape_amplitude: float | None = None  #: A in w(x,0) = A (1−x)² sin(1.6π(1−x)) (model units)
    #: or the initial tip deflection w(0,0) in metres (needs model.physical): A = w(0,0)/(L sin 1.6π)
    tip_deflection_m: float | None = None


@dataclass(frozen=True)
class SimConfig:
    scheme: Literal["paper", "energy"]
    base: Literal["controlled", "free", "clamped"]


@dataclass(frozen=True)
class Cia402Config:
    """A CiA 402 (CANopen) drive in cyclic synchronous torque mode (:mod:`beamrig.cia402`)."""

    node_id: int = 16  #: 4..127 (1..3: its EMCY/heartbeat on beamrig's IDs; 4..15 reserved for beamrig nodes)
    mode: Literal["cst"] = "cst"  #: 0x6060 = 10
    rated_force_N: float | None = None  #: 0x6076 in N (None: read it from the drive, in mN)
    counts_per_m: float = 1.0e6  #: 0x6064 position counts per metre of base travel
    velocity_units_per_mps: float = 1.0e6  #: 0x606C units per m/s
    heartbeat_ms: int = 250  #: heartbeat consumer time, both ways (producers every 100 ms)
    #: the drive's RPDO deadline (0x1400 sub 5, ms): no command for this long → the 0x6007
    #: reaction (None: max(5 T, 5 ms), T the loop period; rounded up to whole ms)
    command_timeout_ms: int | None = None
    #: start-up limit: the controller waits this long for the drive (its boot-up or heartbeat,
    #: else an SDO answer) and retries unanswered SDO requests within it; generous for a drive
    #: that is still booting, or a simulated one in an emulated guest
    boot_timeout_s: float = 120.0
    #: the motor: ``auto`` (0x6402 decides: a rotating-machine code is rotary; none, 0 or a
    #: manufacturer code: rotary if ``feed_m_per_rev`` is set, else linear), ``linear``
    #: (torque objects are forces, 0x6076 in mN) or ``rotary`` (torques, 0x6076 in mN·m)
    motor: Literal["auto", "linear", "rotary"] = "auto"
    feed_m_per_rev: float | None = None  #: rotary: travel per revolution of the screw/pulley (0x6092), m
    gear_ratio: float = 1.0  #: rotary: motor revolutions per screw revolution (0x6091)
    #: 0x6007: what the drive does when the controller's heartbeat is lost
    abort_connection: Literal["quick_stop", "fault", "disable_voltage"] = "quick_stop"
    max_force_N: float | None = None  #: 0x6072 in N (None: control.force_limit in SI)
    max_speed: int | None = None  #: 0x6080 in velocity units (None: the drive's own)
    eds: str | None = None  #: the drive's EDS (None: the simulated drive's)
    #: run the drive's homing before CST (0x6098 = this method, 0x6060 = 6; e.g. 37: the current
    #: position is home, so 0x6064 reads 0 there); None: no homing (the simulated drive has 35, 37)
    homing_method: int | None = None

    def __post_init__(self) -> None:
        from .cia402.objects import HEARTBEAT_PERIOD_MS, check_node_id

        check_node_id(self.node_id)
        for key in ("rated_force_N", "counts_per_m", "velocity_units_per_mps", "max_force_N", "max_speed",
                    "feed_m_per_rev", "gear_ratio"):
            value = getattr(self, key)
            if value is not None and not value > 0:
                raise ConfigError(f"{key}: must be > 0, got {value}")
        if not 2 * HEARTBEAT_PERIOD_MS <= self.heartbeat_ms <= 0xFFFF:
            raise ConfigError(f"heartbeat_ms: must be in {2 * HEARTBEAT_PERIOD_MS}..65535 (two "
                              f"{HEARTBEAT_PERIOD_MS} ms heartbeat periods at least), got {self.heartbeat_ms}")
        if self.motor == "rotary" and self.feed_m_per_rev is None:
            raise ConfigError("feed_m_per_rev: a rotary motor needs it (travel per screw revolution, m; "
                              "and gear_ratio, motor revolutions per screw revolution)")
        if self.motor == "linear" and self.feed_m_per_rev is not None:
            raise ConfigError("feed_m_per_rev: set for a motor declared linear (motor: linear): "
                              "remove one of the two")
        if not 0 < self.boot_timeout_s <= 3600:
            raise ConfigError(f"boot_timeout_s: must be in (0, 3600] s, got {self.boot_timeout_s}")
        if self.command_timeout_ms is not None and not 1 <= self.command_timeout_ms <= 0xFFFF:
            raise ConfigError(f"command_timeout_ms: 0x1400 sub 5 is 1..65535 ms, got {self.command_timeout_ms}")
        if self.homing_method is not None and not -128 <= self.homing_method <= 127:
            raise ConfigError(f"homing_method: 0x6098 is INTEGER8 (-128..127), got {self.homing_method}")
        if self.max_speed is not None and self.max_speed > 0xFFFFFFFF:
            raise ConfigError(f"max_speed: 0x6080 is 32 bits, got {self.max_speed}")
        if (self.rated_force_N is not None and self.max_force_N is not None
                and self.max_force_N > 65.535 * self.rated_force_N):
            raise ConfigError(f"max_force_N: {self.max_force_N:g} N exceeds 0x6072's 65535 per mille "
                              f"of rated_force_N {self.rated_force_N:g} N")


@dataclass(frozen=True)
class TuningConfig:
    """``control --live … --allow-tuning``: what a Foxglove client may set, each within
    [min, max]; a parameter without bounds is not tunable (``rig/tuning.py``)."""

    c0: tuple[float, float] | None = None  #: [min, max] of control.c0 (the spring gain, model units)
    c1: tuple[float, float] | None = None  #: [min, max] of control.c1 (the damper gain, model units)
    c0_tilde: tuple[float, float] | None = None  #: [min, max] of observer.c0_tilde (backstepping observer)
    #: [min, max] of the chirp's amplitude in N (``control --excite chirp:…``)
    excite_amplitude_N: tuple[float, float] | None = None


@dataclass(frozen=True)
class RigConfig:
    """The live loop (``beamrig control``/``plant``/``demo``); all optional."""

    rate_hz: float = 1000.0  #: loop rate; the rig's observer/plant step is 1/rate in model time
    collect_window: float = 0.6  #: sensor frames are awaited until this fraction of T (PROTOCOL.md §5 COLLECT_DEADLINE)
    spin_us: float = 300.0  #: busy-wait before each deadline (sleep-then-spin)
    #: poll the bus without blocking while collecting a cycle's frames: lower and steadier
    #: latency and compute time (the core and its caches stay ours), at the cost of a busy
    #: core for the collect window; use with ``cpu`` on a core of its own
    busy_poll: bool = False
    sensor_timeout_cycles: int = 5  #: no valid tip or encoder frame for this many cycles → fault
    #: max |dU/dt| of the command, model force per model time (unset: 1e3 in a model-unit
    #: config; with model.physical the SI default of slew_limit_N_per_s)
    slew_limit: float | None = None
    #: |W − W_ref| beyond this (model length) → fault (unset: 0.5 in a model-unit config;
    #: with model.physical the SI default of travel_limit_m)
    travel_limit: float | None = None
    #: the same limits in SI (needs model.physical; one form per limit): they keep their
    #: meaning when EI or κGA change (``identify --write-config``), the model-unit ones do not.
    #: With model.physical and neither form given: 1e4 N/s (10 N per cycle at 1 kHz) and
    #: 0.02 m, a warning in the start report, and ``control``/``plant`` refuse a hardware bus
    slew_limit_N_per_s: float | None = None
    travel_limit_m: float | None = None  #: |W − W_ref| beyond this [m] → fault
    speed_limit_m_per_s: float | None = None  #: |W_t| beyond this [m/s] → fault (None: no speed limit)
    #: the position W_ref the law, the observer's W and the travel limit act from: ``at_enable``
    #: (the first encoder reading of the arming cycles) or ``absolute`` (encoder zero)
    reference: Literal["at_enable", "absolute"] = "at_enable"
    #: enabling is refused when the stage moves more than this [m] while arming (peak to peak)
    start_window_m: float = 0.005
    #: with ``at_enable``: enabling is refused when W_ref itself is farther than this [m] from
    #: encoder zero, so the stage stays within reference_limit_m + travel_limit_m of it (null:
    #: the travel limit in m: at most twice the travel limit from encoder zero)
    reference_limit_m: float | None = None
    #: arming (zero force, the stage watched, W_ref taken) lasts at least this long [s], so the
    #: start window judges that long a stretch at any rate (0: the drive's arming cycles only,
    #: 12 ms at 1 kHz); the enable timeout is never shorter than it
    arming_s: float = 0.2
    realtime_priority: int | None = None  #: SCHED_FIFO priority of the loop thread (needs root)
    cpu: int | None = None  #: pin the loop thread to this CPU
    lock_memory: bool = False  #: mlockall before the loop starts
    #: hold the kernel's PM QoS request (/dev/cpu_dma_latency, needs root) at this bound in µs
    #: while a node runs: no deep idle states, so a core wakes into the cycle with warm caches
    #: (rig/scheduler.py's CpuLatencyHold; docs/timing.md); null leaves the idle states alone
    cpu_dma_latency_us: int | None = 0
    #: refuse to start (exit 2, each refusal named) unless every requested setting above
    #: (priority, CPU, mlockall, PM QoS) is granted; off: a refused setting is only reported
    require_realtime: bool = False
    #: diagnostics: record each loop iteration of the controller and plant threads that comes
    #: more than this many ms late, with what the kernel counted over it (rig/stall_recorder.py;
    #: ≈ 1.7–3.8 µs a cycle, tools/bench's stall_recorder_tick_us); 0: off
    stall_record_ms: float = 0.0
    #: controller: wait for each cycle's replies (up to rig/sync_clock.py's stall limit) instead
    #: of the collect window, for runs against a lockstep plant (tests, CI, demo)
    lockstep: bool = False
    #: a run whose missed-cycle or overrun fraction reaches this is ``degraded``, not ``ok``
    #: (rig/verdict.py)
    max_missed_fraction: float = 0.01
    #: the stage drive: ``beamrig`` (PROTOCOL.md's native frames) or ``cia402`` (CANopen, ``cia402``);
    #: the choices are drives.py's table
    drive: Literal[DRIVE_NAMES] = "beamrig"  # type: ignore[valid-type]  # (from a table: mypy reads no such Literal)
    cia402: Cia402Config | None = None  #: with ``drive: cia402`` (default settings if absent)
    #: live tuning bounds (``--allow-tuning``): ``rig.tuning.c0: [min, max]``
    tuning: TuningConfig = field(default_factory=TuningConfig)

    def __post_init__(self) -> None:
        cia402 = self.cia402
        if self.drive == "cia402" and cia402 is None:
            cia402 = Cia402Config()
            object.__setattr__(self, "cia402", cia402)
        timeout_ms = None if cia402 is None else cia402.command_timeout_ms
        if self.drive == "cia402" and timeout_ms is not None:
            period_ms = 1000.0 / self.rate_hz
            if timeout_ms < 2 * period_ms:  # one late command must not stop the drive
                raise ConfigError(f"cia402.command_timeout_ms: {timeout_ms} ms is "
                                  f"shorter than two loop periods ({2 * period_ms:g} ms at rate_hz "
                                  f"{self.rate_hz:g})")
        elif self.drive == "beamrig" and cia402 is not None:
            raise ConfigError("cia402: settings for a CiA 402 drive, but rig.drive is beamrig "
                              "(set rig.drive: cia402, or remove rig.cia402)")


@dataclass(frozen=True)
class DriveConfig:
    """The native stage drive's own settings (``firmware-protocol/PROTOCOL.md`` §7)."""

    #: when a usable FORCE_COMMAND acts: ``on_arrival`` (at once: the sample-to-force delay is
    #: the loop's latency, which varies) or ``on_sync`` (the latest one at the next SYNC: a fixed
    #: one-period delay, as a synchronous CANopen RPDO); the simulated native drive obeys it, a
    #: bench drive must be set the same way (a CiA 402 drive's synchronous RPDO is ``on_sync``)
    apply: Literal["on_arrival", "on_sync"] = "on_arrival"


@dataclass(frozen=True)
class Config:
    model: ModelConfig
    grid: GridConfig
    time: TimeConfig
    control: ControlConfig
    observer: ObserverConfig
    initial: InitialConfig
    sim: SimConfig
    rig: RigConfig = field(default_factory=RigConfig)
    #: the simulated plant's non-idealities (:mod:`beamrig.plant_config`); None: plant = model
    plant: PlantConfig | None = None
    drive: DriveConfig = field(default_factory=DriveConfig)  #: the native stage drive
    #: the config format's version (:mod:`beamrig.config_version`: older ones are migrated)
    config_version: int = CONFIG_VERSION
    #: the SI limit keys that took their default (:data:`LIMIT_DEFAULTS`; not a config key)
    si_defaults: ClassVar[tuple[str, ...]] = ()

    def __post_init__(self) -> None:
        self._derive_si_forms()
        gains = self.control.physical
        if gains is None:
            return
        if self.model.physical is None:
            raise ConfigError("control.physical: SI gains need model.physical (the beam's units); "
                              "without it give control.c0, c1, force_limit in model units")
        c0, c1, limit = self.scaling.gains_from_si(gains)
        control = copy.copy(self.control)  # own copy: the derived gains belong to this model
        for key, value in (("c0", c0), ("c1", c1), ("force_limit", limit)):
            object.__setattr__(control, key, value)
        object.__setattr__(self, "control", control)

    def _derive_si_forms(self) -> None:
        """The model-unit value of each key given in its SI form (:data:`SI_FORMS`); the
        required ones, given in neither form, are missing; a limit given in neither form
        takes its default (:data:`LIMIT_DEFAULTS`: with model.physical the SI one, recorded
        in :attr:`si_defaults`)."""
        scale = None if self.model.physical is None else self.scaling
        copies: dict[str, Any] = {}
        defaulted: list[str] = []
        for model_key, si_key in SI_FORMS:
            section, name = model_key.split(".")
            si_name = si_key.split(".")[1]
            block = copies.get(section, getattr(self, section))
            si_value = getattr(block, si_name)
            if si_value is None and getattr(block, name) is None and model_key in LIMIT_DEFAULTS:
                model_default, si_value = LIMIT_DEFAULTS[model_key]
                if section not in copies:
                    block = copies[section] = copy.copy(block)
                if scale is None:  # a model-unit config: the model-unit default
                    object.__setattr__(block, name, model_default)
                    continue
                object.__setattr__(block, si_name, si_value)  # its SI default, in the tree too
                defaulted.append(si_key)
            if si_value is None:
                if getattr(block, name) is None:
                    raise ConfigError(f"{model_key}: missing (or give {si_key} in SI, with model.physical)")
                continue
            if scale is None:
                raise ConfigError(f"{si_key}: an SI value needs model.physical (the beam's units); "
                                  f"without it give {model_key} in model units")
            if section not in copies:  # own copy: the derived value belongs to this model
                block = copies[section] = copy.copy(block)
            object.__setattr__(block, name, getattr(scale, _FROM_SI[si_key])(si_value))
        for section, block in copies.items():
            object.__setattr__(self, section, block)
        object.__setattr__(self, "si_defaults", tuple(defaulted))

    @functools.cached_property
    def scaling(self) -> Scaling:
        """The run's SI ⇄ model-unit scale (:class:`beamrig.units.Scaling`): ``model.physical``'s,
        computed once with it, or the identity.  Every part of a run takes this one."""
        from .units import MODEL_UNITS  # units imports this module

        p = self.model.physical
        return MODEL_UNITS if p is None else p.scaling

    @property
    def nodes(self) -> int:
        """Number of grid nodes, tip (x=0) to base (x=1) inclusive."""
        return round(1.0 / self.grid.dx) + 1

    @property
    def steps(self) -> int:
        return round(resolved(self.time.duration, "time.duration") / resolved(self.time.dt, "time.dt"))

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


_T = TypeVar("_T")


def resolved(value: _T | None, key: str) -> _T:
    """``value`` of a key every validated config has where it is read, though its field is
    typed ``X | None``: it may be given in another form (``model.eps`` or ``model.physical``,
    ``time.dt`` or ``time.dt_s``, ``control.force_limit`` or ``control.physical``, a limit
    ``rig.travel_limit`` / ``rig.slew_limit`` or its SI form or its default), or it
    comes with another key (``rig.cia402`` with ``rig.drive: cia402``); the validation fills
    it in.  For typed code; a None here is a config built around the checks."""
    if value is None:
        raise ConfigError(key, "missing (a config that was not validated)")
    return value


#: Keys a person may give in model units or in SI (with ``model.physical``), exactly one
#: form: (model-unit key, SI key).  The model-unit value of an SI one is derived
#: (:class:`beamrig.units.Scaling`); a config's tree (:func:`to_tree`) keeps the form given.
SI_FORMS = (("time.dt", "time.dt_s"), ("time.duration", "time.duration_s"),
            ("initial.shape_amplitude", "initial.tip_deflection_m"),
            ("rig.travel_limit", "rig.travel_limit_m"), ("rig.slew_limit", "rig.slew_limit_N_per_s"))
#: The limits a config may leave out: model-unit key → (its default in a model-unit config,
#: the SI default with model.physical).  The model-unit default's meaning changes with EI
#: and κGA, so a physical config never takes it: it takes the SI one, and says so
#: (:func:`si_default_warnings`; on a hardware bus ``control`` and ``plant`` refuse it).
LIMIT_DEFAULTS = {"rig.travel_limit": (0.5, 0.02), "rig.slew_limit": (1.0e3, 1.0e4)}

#: The Scaling method that converts each SI form.
_FROM_SI = {"time.dt_s": "time_from_si", "time.duration_s": "time_from_si",
            "initial.tip_deflection_m": "shape_amplitude_from_tip_m",
            "rig.travel_limit_m": "length_from_si", "rig.slew_limit_N_per_s": "force_rate_from_si"}

#: Largest grid: 1/dx ≤ MAX_NODES − 1.  At 1281 nodes the kernel table is 13 MB (on disk
#: too), the characteristics solver takes ≈ 0.7 s and ``beamrig modes`` ≈ 5 s; both
#: grow like N² and N³, so 2561 nodes would already be 52 MB and ≈ 3.5 s / 40 s.
MAX_NODES = 1281
#: Most values of one stored history (time levels × nodes): an offline run keeps a
#: few such arrays (w, w_t, ŵ …), 160 MB each at this bound.
MAX_HISTORY = 20_000_000
#: Most characters of a value quoted in an error message.
QUOTE_CHARS = 80


def cut(text: str) -> str:
    """``text`` cut to :data:`QUOTE_CHARS` characters, for error messages."""
    return text if len(text) <= QUOTE_CHARS else text[: QUOTE_CHARS - 1] + "…"


def quote(value: Any) -> str:
    """``repr(value)``, cut (see :func:`cut`)."""
    return cut(repr(value))


# Keys whose value must be > 0 (checked after the tree is built).
_POSITIVE = (
    "control.physical.stiffness_N_per_m", "control.physical.damping_Ns_per_m",
    "control.physical.force_limit_N",  # before control.c0 …: the error names what was given
    "time.dt_s", "time.duration_s", "rig.travel_limit_m", "rig.slew_limit_N_per_s",
    "rig.speed_limit_m_per_s", "rig.start_window_m", "rig.reference_limit_m",
    "grid.dx", "time.dt", "time.duration", "control.c0", "control.c1",
    "control.force_limit", "observer.c0_tilde",
    "observer.max_gain", "observer.modes", "rig.rate_hz", "rig.collect_window", "rig.sensor_timeout_cycles",
    "rig.slew_limit", "rig.travel_limit", "control.lqr.modes", "control.lqr.q_modes",
    "control.lqr.q_base", "control.lqr.r",
    "model.physical.length", "model.physical.rho_A", "model.physical.kappa_G_A",
    "model.physical.EI", "model.physical.base_mass",
)
_NON_NEGATIVE = (
    "rig.spin_us", "observer.initial_scale",
    "observer.noise.w0", "observer.noise.phi0", "observer.noise.W",
    "observer.quantisation.w0", "observer.quantisation.phi0", "observer.quantisation.W",
    "observer.noise_seed", "rig.cpu", "observer.process_noise", "rig.cpu_dma_latency_us",
    "rig.stall_record_ms", "rig.arming_s",
)
# Integer keys with an upper bound (beyond it the OS call or the RNG refuses).
_AT_MOST = {"rig.cpu": 1023, "rig.realtime_priority": 99, "rig.cpu_dma_latency_us": 1_000_000,
            "rig.arming_s": 60.0}  # arming: a person waits for it


def _lookup(cfg: Any, dotted: str) -> Any:
    for part in dotted.split("."):
        if cfg is None:
            return None
        cfg = getattr(cfg, part)
    return cfg


def _validate(cfg: Config) -> None:
    for key in ("model.eps", "model.base_mass"):  # derived from model.physical: may overflow
        value = _lookup(cfg, key)
        if not (value > 0 and math.isfinite(value)):
            raise ConfigError(f"{key}: must be a finite number > 0, got {value}")
    for key in _POSITIVE:
        value = _lookup(cfg, key)
        if value is not None and not value > 0:
            raise ConfigError(f"{key}: must be > 0, got {value}")
        if value is not None and not math.isfinite(value):  # derived (SI gains) may overflow
            raise ConfigError(f"{key}: must be a finite number, got {value}")
    for key in _NON_NEGATIVE:
        value = _lookup(cfg, key)
        if value is not None and not value >= 0:
            raise ConfigError(f"{key}: must be >= 0, got {value}")
    for key, bound in _AT_MOST.items():
        value = _lookup(cfg, key)
        if value is not None and value > bound:
            raise ConfigError(f"{key}: must be <= {bound}, got {value}")
    if cfg.rig.realtime_priority is not None and cfg.rig.realtime_priority < 1:
        raise ConfigError(f"rig.realtime_priority: must be >= 1 (SCHED_FIFO), got {cfg.rig.realtime_priority}")
    cells = 1.0 / cfg.grid.dx
    if cells > MAX_NODES - 1 + 1e-6:
        raise ConfigError(f"grid.dx: {cfg.grid.dx} gives {cells:.4g} cells, beyond the limit of "
                          f"{MAX_NODES} nodes (dx >= 1/{MAX_NODES - 1})")
    if abs(cells - round(cells)) > 1e-9 * cells or round(cells) < 4:
        raise ConfigError(f"grid.dx: 1/dx must be an integer >= 4, got 1/{cfg.grid.dx} = {cells:g}")
    # Only the explicit paper scheme has a stability bound; the implicit energy scheme
    # takes any Δt (model.resolution reports the modes a large one under-resolves).
    dt, duration = resolved(cfg.time.dt, "time.dt"), resolved(cfg.time.duration, "time.duration")
    eps = resolved(cfg.model.eps, "model.eps")
    if cfg.sim.scheme == "paper" and not within_cfl(dt, cfg.grid.dx, eps):
        raise ConfigError(
            f"time.dt: {dt} exceeds the paper scheme's stability bound "
            f"dx*sqrt(eps) = {cfl_bound(cfg.grid.dx, eps):.6g} (sim.scheme: energy takes any time.dt)"
        )
    for key, modes in (("observer.modes", cfg.observer.modes), ("control.lqr.modes", cfg.control.lqr.modes)):
        if modes is not None and modes > cfg.nodes - 1:
            raise ConfigError(f"{key}: {modes} exceeds the {cfg.nodes - 1} "
                              "clamped-base modes of the grid (grid.dx)")
    if not 0.0 < cfg.rig.max_missed_fraction <= 1.0:
        raise ConfigError("rig.max_missed_fraction: must be in (0, 1] (a fraction of the cycles), "
                          f"got {cfg.rig.max_missed_fraction}")
    if cfg.rig.collect_window >= 1.0:
        raise ConfigError(f"rig.collect_window: must be < 1 (a fraction of the period), got {cfg.rig.collect_window}")
    if duration < dt:
        raise ConfigError(f"time.duration: must be >= time.dt ({dt}), got {duration}")
    values = (duration / dt + 1) * cfg.nodes
    if values > MAX_HISTORY:
        raise ConfigError(f"time.duration: {duration:g} / time.dt {dt:g} steps × "
                          f"{cfg.nodes} nodes = {values:.3g} values per history, more than "
                          f"{MAX_HISTORY:.3g}: shorten time.duration or coarsen grid.dx")
    _validate_plant(cfg)
    for name, value in (("c0", resolved(cfg.control.c0, "control.c0")),
                        ("c1", resolved(cfg.control.c1, "control.c1")), ("c0_tilde", cfg.observer.c0_tilde)):
        bounds = getattr(cfg.rig.tuning, name)
        key = "observer.c0_tilde" if name == "c0_tilde" else f"control.{name}"
        if bounds is not None and not (bounds[0] > 0 and bounds[0] <= value <= bounds[1]):
            raise ConfigError(f"rig.tuning.{name}: [{bounds[0]:g}, {bounds[1]:g}] must be > 0 and "
                              f"hold {key} = {value:g}")
    amplitude = cfg.rig.tuning.excite_amplitude_N
    if amplitude is not None and not amplitude[0] >= 0:  # the excitation saturates at the force limit
        raise ConfigError(f"rig.tuning.excite_amplitude_N: [{amplitude[0]:g}, {amplitude[1]:g}] must be >= 0")
    shape = abs(resolved(cfg.initial.shape_amplitude, "initial.shape_amplitude")) * max(1.0, cfg.observer.initial_scale)
    if not math.isfinite(shape):
        raise ConfigError("initial.shape_amplitude: times observer.initial_scale "
                          f"({cfg.observer.initial_scale}) overflows")


# ---------------------------------------------------------------- tree building

def _build(tp: Any, value: Any, key: str) -> Any:
    origin = get_origin(tp)
    if origin in (Union, types.UnionType):
        options = [a for a in get_args(tp) if a is not type(None)]
        if value is None:
            if len(options) < len(get_args(tp)):
                return None
            raise ConfigError(f"{key}: must not be empty")
        return _build(options[0], value, key)
    if origin is tuple:  # [min, max] bounds: two finite numbers, min <= max
        if not isinstance(value, (list, tuple)) or len(value) != len(get_args(tp)):
            raise ConfigError(f"{key}: must be a list [min, max], got {quote(value)}")
        items = tuple(_build(t, v, key) for t, v in zip(get_args(tp), value))
        if items[0] > items[1]:
            raise ConfigError(f"{key}: min {items[0]} exceeds max {items[1]}")
        return items
    if origin is Literal:
        choices = get_args(tp)
        if value not in choices:
            raise ConfigError(f"{key}: must be one of {', '.join(map(str, choices))}; got {quote(value)}")
        return value
    if isinstance(tp, type) and dataclasses.is_dataclass(tp):
        return _build_dataclass(tp, value, key)
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{key}: must be true or false, got {quote(value)}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{key}: must be an integer, got {quote(value)}")
        if abs(value) >= 2**63:
            raise ConfigError(f"{key}: must fit in 64 bits, got {quote(value)}")
        return value
    if tp is float:
        if isinstance(value, str):  # YAML 1.1 reads 1e-6 (no dot) as a string
            try:
                value = float(value)
            except ValueError:
                pass
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{key}: must be a number, got {quote(value)}")
        try:
            value = float(value)
        except OverflowError:  # an integer beyond the float range
            value = math.inf
        if not math.isfinite(value):
            raise ConfigError(f"{key}: must be a finite number, got {value}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{key}: must be a string, got {quote(value)}")
        return value
    raise TypeError(f"config type {tp!r} at {key} is not supported")  # programming error


_Section = TypeVar("_Section", bound="DataclassInstance")


def _build_dataclass(cls: type[_Section], data: Any, key: str) -> _Section:
    where = f"{key}: " if key else ""
    if not isinstance(data, dict):
        raise ConfigError(f"{where}must be a mapping, got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    for name in data:
        if name not in fields:
            full = f"{key}.{name}" if key else str(name)
            raise ConfigError(f"{cut(full)}: unknown key (known here: {', '.join(fields)})")
    kwargs = {}
    for name, f in fields.items():
        full = f"{key}.{name}" if key else name
        if name in data:
            kwargs[name] = _build(hints[name], data[name], full)
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise ConfigError(f"{full}: missing")
    try:
        return cls(**kwargs)
    except ConfigError as exc:
        if key and not exc.key.startswith(key):
            raise exc.within(key) from None
        raise


# ---------------------------------------------------------------- YAML

#: Largest config text read: a real one is a few kB, and the pure-Python parser (the
#: one that can refuse aliases) takes ≈ 1 s for 64 kB of YAML, ≈ 15 s for 1 MB.
MAX_CONFIG_BYTES = 1 << 16


class _TreeLoader(yaml.SafeLoader):  # type: ignore[misc]  # PyYAML ships no types (Any)
    """SafeLoader without anchors and aliases.

    A config is a plain tree; aliases would let a few hundred bytes expand to
    gigabytes (the "billion laughs"), so they are refused where they appear.
    """

    def compose_node(self, parent: Any, index: Any) -> Any:
        event = self.peek_event()
        if isinstance(event, yaml.AliasEvent) or getattr(event, "anchor", None) is not None:
            raise yaml.composer.ComposerError(
                None, None, "YAML anchors and aliases (&name, *name) are not allowed in a config",
                event.start_mark)
        return super().compose_node(parent, index)

    def construct_mapping(self, node: Any, deep: bool = False) -> Any:
        """A key given twice is an error (YAML's default keeps the last one, silently)."""
        if isinstance(node, yaml.MappingNode):
            seen: dict[Any, Any] = {}
            for key_node, _ in node.value:
                key = self.construct_object(key_node, deep=True)
                if isinstance(key, (str, int, float, bool)) and key in seen:
                    raise yaml.constructor.ConstructorError(
                        "while reading a mapping", node.start_mark,
                        f"duplicate key {key!r} (first at line {seen[key].line + 1})",
                        key_node.start_mark)
                seen[key] = key_node.start_mark
        return super().construct_mapping(node, deep)


def parse_yaml(text: str, where: str) -> Any:
    """Parse YAML text (no anchors/aliases); errors are one line with ``line:column``."""
    if len(text) > MAX_CONFIG_BYTES:
        raise ConfigError(f"{where}: {len(text)} characters, more than a config may have "
                          f"({MAX_CONFIG_BYTES})")
    try:
        return yaml.load(text, Loader=_TreeLoader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        at = f":{mark.line + 1}:{mark.column + 1}" if mark is not None else ""
        problem = " ".join(str(exc.problem or exc.context or "syntax error").split())
        raise ConfigError(f"{where}{at}: not valid YAML: {cut(problem)}") from exc
    except yaml.YAMLError as exc:
        raise ConfigError(f"{where}: not valid YAML: {cut(' '.join(str(exc).split()))}") from exc
    except RecursionError as exc:
        raise ConfigError(f"{where}: not valid YAML: nested too deeply") from exc


# ---------------------------------------------------------------- public API

def _assign(tree: dict[str, Any], path: str, value: Any, label: str) -> None:
    """Set the dotted ``path`` of a raw tree, creating missing sections."""
    node = tree
    parts = path.split(".")
    for i, part in enumerate(parts[:-1]):
        child = node.get(part)
        if child is None:
            child = node[part] = {}
        if not isinstance(child, dict):
            raise ConfigError(f"{label}{path}: {'.'.join(parts[: i + 1])} is not a section")
        node = child
    node[parts[-1]] = value


def parse_sets(overrides: list[str] | tuple[str, ...]) -> dict[str, Any]:
    """``key.path=value`` strings (value parsed as YAML) as ``{dotted key: value}``."""
    out: dict[str, Any] = {}
    for item in overrides:
        path, sep, raw = item.partition("=")
        if not sep or not all(path.split(".")):
            raise ConfigError(f"--set {quote(item)}: expected key.path=value")
        out[path] = parse_yaml(raw, f"--set {cut(path)}")
    return out


def apply_overrides(data: dict[str, Any], overrides: list[str] | tuple[str, ...]) -> dict[str, Any]:
    """Apply ``key.path=value`` strings (value parsed as YAML) to a raw config tree."""
    twins = {**dict(SI_FORMS), **{si: model for model, si in SI_FORMS}}
    sets = parse_sets(overrides)
    for path in sets:
        if twins.get(path) in sets:  # one --set list giving both forms: which was meant?
            model_key = path if path in dict(SI_FORMS) else twins[path]
            si_key = twins[model_key]
            raise ConfigError(si_key, f"--set gives both {model_key} (model units) and {si_key} (SI): "
                                      "give one")
    for path, value in sets.items():
        if path in twins:  # a value in one form replaces the config's in the other
            section = data.get(path.split(".")[0])
            if isinstance(section, dict):
                section.pop(twins[path].split(".")[1], None)
        _assign(data, path, value, "--set ")
    return data


def to_tree(cfg: Config) -> dict[str, Any]:
    """A config as a raw tree :func:`from_dict` accepts again.

    ``to_dict`` writes the ε and m a ``model.physical`` block implies next to it; a
    config gives one or the other, so the derived ones are left out.
    """
    tree = cfg.to_dict()
    if tree["model"]["physical"] is not None:
        del tree["model"]["eps"], tree["model"]["base_mass"]
    else:
        del tree["model"]["physical"]
    if tree["control"]["physical"] is not None:  # likewise c0, c1, force_limit
        del tree["control"]["c0"], tree["control"]["c1"], tree["control"]["force_limit"]
    else:
        del tree["control"]["physical"]
    for model_key, si_key in SI_FORMS:  # and the model-unit values of the SI forms given
        section, name = model_key.split(".")
        si_name = si_key.split(".")[1]
        del tree[section][name if tree[section][si_name] is not None else si_name]
    return tree


def replaced(cfg: Config, overrides: Mapping[str, Any]) -> Config:
    """``cfg`` with dotted keys replaced (``{"rig.rate_hz": 500.0}``), validated again.

    Values are raw (as YAML would give them) and checked like any config value.
    Giving ``model.eps``/``model.base_mass`` replaces a ``model.physical`` block
    and giving ``model.physical`` replaces ε and m.

    Raises
    ------
    ConfigError
        An unknown key or an invalid result, naming the key.
    """
    tree = to_tree(cfg)
    model = tree["model"]
    keys = {k.split(".")[1] for k in overrides if k.startswith("model.") and k.count(".") >= 1}
    if keys & {"eps", "base_mass"}:
        model.pop("physical", None)
        model.setdefault("eps", cfg.model.eps)
        model.setdefault("base_mass", cfg.model.base_mass)
    if "physical" in keys and overrides.get("model.physical", {}) is not None:
        model.pop("eps", None)
        model.pop("base_mass", None)
    control = tree["control"]  # likewise model-unit gains and control.physical
    keys = {k.split(".")[1] for k in overrides if k.startswith("control.") and k.count(".") >= 1}
    if keys & {"c0", "c1", "force_limit"}:
        control.pop("physical", None)
        control.update({k: v for k, v in dataclasses.asdict(cfg.control).items()
                        if k != "physical" and k not in control})
    if "physical" in keys and overrides.get("control.physical", {}) is not None:
        for key in ("c0", "c1", "force_limit"):
            control.pop(key, None)
    for model_key, si_key in SI_FORMS:  # one form per key: the one given replaces the other
        section, name = model_key.split(".")
        si_name = si_key.split(".")[1]
        if model_key in overrides:
            tree[section].pop(si_name, None)
        elif si_key in overrides:
            tree[section].pop(name, None)
    for path, value in overrides.items():
        _assign(tree, path, copy.deepcopy(value), "")
    if cfg.model.physical is not None and model.get("physical") is None:  # the SI forms went
        # with model.physical: keep the same values, in model units
        for model_key, si_key in SI_FORMS:
            section, name = model_key.split(".")
            si_name = si_key.split(".")[1]
            if tree[section].get(si_name) is not None and si_key not in overrides:
                del tree[section][si_name]
                tree[section][name] = _lookup(cfg, model_key)
    if model.get("physical", ...) is None and "eps" not in model:  # physical dropped: keep ε, m
        model.update(eps=cfg.model.eps, base_mass=cfg.model.base_mass)
    gains = cfg.control.physical
    if (model.get("physical") is None and gains is not None
            and tree["control"].get("physical") == dataclasses.asdict(gains)):
        # the SI units went with model.physical: keep the same law, in model units
        tree["control"] = {**{k: getattr(cfg.control, k) for k in ("c0", "c1", "force_limit")},
                           "law": cfg.control.law, "lqr": dataclasses.asdict(cfg.control.lqr)}
    new = from_dict(tree)
    # the tree gives a defaulted SI limit as a value: it stays a default unless overridden
    given = {si_key for model_key, si_key in SI_FORMS if model_key in overrides or si_key in overrides}
    kept = tuple(k for k in cfg.si_defaults if k not in given and new.model.physical is not None)
    object.__setattr__(new, "si_defaults", tuple(dict.fromkeys((*new.si_defaults, *kept))))
    return new


def _refuse_both_forms(tree: dict[str, Any]) -> None:
    """A key of :data:`SI_FORMS` given in both its forms is an error naming both."""
    for model_key, si_key in SI_FORMS:
        section = tree.get(model_key.split(".")[0])
        if not isinstance(section, dict):
            continue
        given = [k for k in (model_key, si_key) if section.get(k.split(".")[1]) is not None]
        if len(given) == 2:
            raise ConfigError(f"{si_key}: give either {model_key} (model units) or {si_key} (SI), not both")


def from_dict(data: Any) -> Config:
    """Build and validate a :class:`Config` from a raw (already parsed) tree, migrated
    from an older ``config_version`` first."""
    if isinstance(data, dict):
        data, _ = migrate(data)
    cfg = _build_dataclass(Config, data, "")
    _refuse_both_forms(data)  # after the build: a bad value is named as such first
    _validate(cfg)
    return cfg


def read_raw(path: str | Path) -> dict[str, Any]:
    """Parse a YAML file into a raw tree; ``embedded:NAME`` reads a shipped config."""
    data = parse_yaml(_read_text(path), str(path))
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: top level must be a mapping")
    return data


def load(path: str | Path, overrides: list[str] | tuple[str, ...] = ()) -> Config:
    """Read, override and validate a config file (see :func:`read_raw`)."""
    data = apply_overrides(read_raw(path), overrides)
    try:
        return from_dict(data)
    except ConfigError as exc:
        raise ConfigError(exc.key, exc.message, where=str(path)) from None


def embedded_names() -> list[str]:
    return sorted(p.name[:-5] for p in resources.files("beamrig").joinpath("configs").iterdir()
                  if p.name.endswith(".yaml"))


def _read_text(path: str | Path) -> str:
    name = str(path)
    if name.startswith("embedded:"):
        res = resources.files("beamrig").joinpath("configs").joinpath(name[len("embedded:"):] + ".yaml")
        if not res.is_file():
            raise ConfigError(f"{cut(name)}: no such embedded config (have: {', '.join(embedded_names())})")
        return res.read_text()
    try:
        with open(path, "rb") as handle:
            raw = handle.read(MAX_CONFIG_BYTES + 1)
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read config: {exc.strerror}") from exc
    if len(raw) > MAX_CONFIG_BYTES:
        raise ConfigError(f"{path}: larger than a config may be ({MAX_CONFIG_BYTES} bytes)")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: not a text (UTF-8) config: byte {exc.start} is {raw[exc.start]:#04x}") from exc


def si_default_warnings(cfg: Config) -> list[str]:
    """One line per safety limit a ``model.physical`` config left out, which took its SI
    default (:data:`LIMIT_DEFAULTS`) — for the start report, or a refusal on a real stage."""
    units = {"rig.travel_limit_m": "m", "rig.slew_limit_N_per_s": "N/s"}
    return [f"{si_key}: not given (nor {model_key} in model units): its SI default "
            f"{LIMIT_DEFAULTS[model_key][1]:g} {units[si_key]} applies (model.physical)"
            for model_key, si_key in SI_FORMS if si_key in cfg.si_defaults]
