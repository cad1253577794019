"""The offline counterpart of a lockstep run: same plant, same control computation, no bus.

A lockstep run differs from :func:`beamrig.model.simulation.simulate` in two ways
only, and this reference reproduces both, so what remains is the bus itself:

* the law is active only in the cycles the controller logged as ``running``
  (arming takes ~10-20 cycles before the drive is enabled, and the run ends with
  zero-force ``stopping`` cycles);
* optionally (``through_codec=True``) every measurement and command passes through
  the protocol's frame codec, i.e. is quantised exactly as on the wire
  (1 µm, 1 µrad, 1 mN; ``firmware-protocol/PROTOCOL.md``).

Cycle k of the live loop (k = 1, 2, ...) samples the plant after k-1 steps and its
command is applied over step k-1 → k (the plant advances on the next SYNC), which
is :func:`simulate`'s ``controller(plant)`` call at ``plant.n = k-1``.
"""

from __future__ import annotations

import math

import numpy as np

from beamrig import config
from beamrig.config import Config
from beamrig.model.simulation import SimulationResult, simulate
from beamrig.protocol import frames as F
from beamrig.protocol.codec import Decoder, Encoder
from beamrig.rig.control_step import ControlStep
from beamrig.rig.loop_config import rig_config

#: The simulated plant's default discretisation (``beamrig plant --scheme``).
PLANT_SCHEME = "energy"


def reference_config(cfg: Config, rate_hz: float, steps: int) -> Config:
    """``cfg`` as the rig runs it at ``rate_hz`` (Δt = one period), lasting ``steps`` steps."""
    rig = rig_config(cfg, rate_hz)
    data = rig.to_dict()
    data["time"]["duration"] = steps * rig.time.dt
    data["model"] = {k: v for k, v in data["model"].items() if v is not None}
    return config.from_dict(data)


class _Wire:
    """Measurements and commands through the frame codec, as the nodes exchange them."""

    def __init__(self) -> None:
        self.tip = Encoder(F.Node.TIP_SENSOR)
        self.drive = Encoder(F.Node.DRIVE)
        self.controller = Encoder(F.Node.CONTROLLER)
        self.at_controller = Decoder()
        self.at_drive = Decoder()

    def measurements(self, w0_m: float, phi0: float, base_m: float) -> tuple[float, float, float]:
        _, tip, _ = self.at_controller.decode(F.TIP_SENSOR.can_id, self.tip.encode_tip_sensor(w0_m, phi0))
        _, enc, _ = self.at_controller.decode(F.BASE_ENCODER.can_id,
                                              self.drive.encode_base_encoder(base_m, 0.0))
        return tip[0], tip[1], enc[0]

    def command(self, force_n: float, cycle: int) -> float:
        _, values, _ = self.at_drive.decode(F.FORCE_COMMAND.can_id,
                                            self.controller.encode_force_command(force_n, cycle))
        return values[0]


def offline_reference(cfg: Config, rate_hz: float, active: np.ndarray, *,
                      through_codec: bool, references: np.ndarray | None = None) -> SimulationResult:
    """Simulate the lockstep run whose cycle k had the law active iff ``active[k-1]``.

    Parameters
    ----------
    cfg : Config
        The run's config (as passed to ``beamrig control``/``plant``).
    rate_hz : float
        Loop rate; the model step is Δt = 1/rate_hz (model time = SI time / time scale).
    active : ndarray of bool, shape (cycles,)
        Per controller cycle, whether the law was applied (logged ``phase == running``).
        The plant takes ``cycles - 1`` steps: the last command is never applied.
    through_codec : bool
        Quantise measurements and commands exactly as the frames do.
    references : ndarray, shape (cycles,), optional
        The loop's W_ref per cycle (the logged ``reference_m``, rig/stage.py): the law and
        the observer see W − W_ref (None: 0).

    Returns
    -------
    SimulationResult
        ``w[j]`` is the plant after j steps, i.e. what cycle j+1 sampled.
    """
    steps = len(active) - 1
    rig = reference_config(cfg, rate_hz, steps)
    scale = rig.scaling
    compute = ControlStep(rig)
    wire = _Wire() if through_codec else None

    def controller(plant) -> float:
        cycle = plant.n + 1
        w0_m = scale.length_to_si(plant.tip_displacement)
        base_m = scale.length_to_si(plant.base_position)
        phi0 = plant.tip_rotation
        if wire is not None:
            w0_m, phi0, base_m = wire.measurements(w0_m, phi0, base_m)
        if references is not None:
            base_m -= float(references[cycle - 1])
        force_n = compute(w0_m, phi0, base_m, math.nan, bool(active[cycle - 1]))
        if wire is not None:
            force_n = wire.command(force_n, cycle)
        return scale.force_from_si(force_n)

    return simulate(rig, base="controlled", scheme=PLANT_SCHEME, controller=controller)


def replay_commands(cfg: Config, rate_hz: float, commands_n: np.ndarray) -> SimulationResult:
    """The plant driven open loop by a run's logged commands, as the drive applied them.

    ``commands_n[k-1]`` is cycle k's FORCE_COMMAND (N); it passes through the codec
    (1 mN) and is applied over step k-1 → k.  With every command delivered in
    order, this *is* the plant of the lockstep run, whatever the controller did.
    """
    steps = len(commands_n) - 1
    rig = reference_config(cfg, rate_hz, steps)
    scale = rig.scaling
    wire = _Wire()

    def controller(plant) -> float:
        cycle = plant.n + 1
        return scale.force_from_si(wire.command(float(commands_n[cycle - 1]), cycle))

    return simulate(rig, base="controlled", scheme=PLANT_SCHEME, controller=controller)
