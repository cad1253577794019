"""The lockstep rig over a virtual bus with a non-ideal plant is the offline non-ideal run.

The plant node steps the same :class:`~beamrig.model.plant.NonIdealPlant` (drive lag and
delay, friction, damping, rotary inertia, tip mass) and reads its sensors through the
same :class:`~beamrig.model.sensors.SensorChain` (delay, bias, seeded noise); the protocol
then quantises measurements to 1 µm / 1 µrad and forces to 1 mN.  An offline replica with
exactly these quantisations reproduces the rig's commands bit for bit; the unquantised
offline run is within the protocol's quantisation bound.
"""

import math

import numpy as np
import pytest

from beamrig.log.reader import read_log
from beamrig.model.plant import NonIdealPlant
from beamrig.model.sensors import sensor_chain
from beamrig.rig.control_step import ControlStep
from beamrig.rig.controller import open_controller_log
from beamrig.rig.loop_config import rig_config
from tests.rig.live import rig_cfg, run_pair
from tests.rig.test_lockstep_equivalence import UNQUANTISED_BOUND_N, _quantise

NON_IDEAL = ["sim.scheme=energy", "plant.rotary_inertia=0.01", "plant.tip_mass=0.01",
             "plant.damping.kelvin_voigt=0.002", "plant.actuator.bandwidth_hz=5",
             "plant.actuator.delay_s=0.01", "plant.friction.coulomb_N=0.002",
             "plant.friction.viscous_Ns_per_m=0.05", "plant.sensor.delay_s=0.02",
             "plant.sensor.bias.w0=2e-5", "plant.sensor.noise.phi0=1e-5", "plant.sensor.seed=3"]


def offline(cfg, phases: np.ndarray, quantised: bool, references: np.ndarray) -> np.ndarray:
    plant, step, chain = NonIdealPlant(cfg, base="controlled"), ControlStep(cfg), sensor_chain(cfg)
    q = _quantise if quantised else (lambda v, s: v)
    commands = np.empty(phases.size)
    applied = 0.0
    for k, (phase, reference) in enumerate(zip(phases, references)):  # the loop's W_ref (rig/stage.py)
        if k:
            plant.step(applied)
        w0, phi0, base = chain.read(plant.tip_displacement, plant.tip_rotation, plant.base_position)
        commands[k] = step(q(w0, 1e-6), q(phi0, 1e-6), q(base, 1e-6) - reference, math.nan, phase == 1)
        applied = q(commands[k], 1e-3)
    return commands


@pytest.fixture(scope="module")
def lockstep_run(tmp_path_factory):
    cfg = rig_config(rig_cfg(*NON_IDEAL))
    path = tmp_path_factory.mktemp("plant-lockstep") / "run.mcap"
    with open_controller_log(path, cfg, "virtual") as log:
        summary, _, plant = run_pair(cfg, duration_s=3.0, log=log)
    return cfg, summary, read_log(path), plant


def test_the_node_runs_the_non_ideal_plant(lockstep_run):
    cfg, summary, contents, plant = lockstep_run
    assert summary["fault"] is None, summary["fault_message"]
    assert isinstance(plant.plant, NonIdealPlant) and plant.sensors is not None
    assert len(contents.steps) == summary["cycles"]


def test_rig_equals_the_quantised_offline_non_ideal_replica(lockstep_run):
    cfg, _, contents, _ = lockstep_run
    steps = contents.steps.data
    replica = offline(cfg, steps["phase"], quantised=True, references=steps["reference_m"])
    np.testing.assert_array_equal(steps["u_n"], replica)
    assert np.abs(steps["u_n"]).max() > 0.01


def test_rig_within_the_quantisation_bound_of_the_offline_non_ideal_run(lockstep_run):
    cfg, _, contents, _ = lockstep_run
    steps = contents.steps.data
    diff = np.abs(steps["u_n"] - offline(cfg, steps["phase"], quantised=False, references=steps["reference_m"])).max()
    assert 0 < diff < UNQUANTISED_BOUND_N
