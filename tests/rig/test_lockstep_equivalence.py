"""(a) The lockstep closed loop over a bus is the offline observer-based simulation.

Through the protocol every measurement is quantised (1 µm, 1 µrad) and every
force to 1 mN.  An offline replica that applies exactly these quantisations to
the same plant, observer and law reproduces the rig's commands to round-off; the
unquantised offline run differs from the rig by less than the bound below.
"""

import math

import numpy as np
import pytest

from beamrig.log.reader import read_log
from beamrig.model.energy_scheme import EnergyScheme
from beamrig.rig.control_step import ControlStep
from beamrig.rig.controller import open_controller_log
from beamrig.rig.loop_config import rig_config
from tests.rig.live import rig_cfg, run_pair

#: |U_rig − U_offline| bound (N) against the *unquantised* offline run.  Per cycle
#: the force is off by ≤ 0.5 mN (1 mN resolution) and ŵ_t(1) by ≤ 1 µm/Δt (encoder
#: resolution; c1 · 5e-5 = 0.09 mN at 50 Hz); the closed loop carries these along.
#: Measured 0.49 mN at 50 Hz and 0.37 mN at 100 Hz over 4 s (max |U| 214 mN); the
#: bound allows 4×.
UNQUANTISED_BOUND_N = 2e-3


def _quantise(value: float, step: float) -> float:
    return round(value / step) * step


def offline(cfg, phases: np.ndarray, quantised: bool, references: np.ndarray) -> np.ndarray:
    """Commands of the same loop offline, in lockstep order: sample, compute, send;
    the next SYNC steps the plant with the force the drive received."""
    plant = EnergyScheme(cfg, base="controlled")
    step = ControlStep(cfg)
    commands = np.empty(phases.size)
    q = _quantise if quantised else (lambda v, s: v)
    applied = 0.0
    for k, (phase, reference) in enumerate(zip(phases, references)):  # the loop's W_ref (rig/stage.py)
        if k:
            plant.step(applied)  # identity scaling: N are model force units
        commands[k] = step(q(plant.tip_displacement, 1e-6), q(plant.tip_rotation, 1e-6),
                           q(plant.base_position, 1e-6) - reference, math.nan, phase == 1)
        applied = q(commands[k], 1e-3)
    return commands


@pytest.fixture(scope="module")
def lockstep_run(tmp_path_factory):
    cfg = rig_config(rig_cfg())
    path = tmp_path_factory.mktemp("lockstep") / "run.mcap"
    with open_controller_log(path, cfg, "virtual") as log:
        summary, node, plant = run_pair(cfg, duration_s=4.0, log=log)
    return cfg, summary, read_log(path), plant


def test_run_completes_without_loss(lockstep_run):
    _, summary, contents, plant = lockstep_run
    assert summary["fault"] is None, summary["fault_message"]
    assert summary["frames_lost"] == 0 and summary["frames_bad"] == 0
    assert contents.clean and len(contents.steps) == summary["cycles"]
    assert plant.summary()["drive_state"] == "DISABLED"  # disabled at the end, not faulted


def test_rig_equals_quantised_offline_replica(lockstep_run):
    cfg, _, contents, _ = lockstep_run
    steps = contents.steps.data
    replica = offline(cfg, steps["phase"], quantised=True, references=steps["reference_m"])
    np.testing.assert_array_equal(steps["u_n"], replica)  # bit for bit
    assert np.abs(steps["u_n"]).max() > 0.01  # the law did act


def test_rig_within_quantisation_bound_of_unquantised_offline(lockstep_run):
    cfg, _, contents, _ = lockstep_run
    steps = contents.steps.data
    exact = offline(cfg, steps["phase"], quantised=False, references=steps["reference_m"])
    diff = np.abs(steps["u_n"] - exact).max()
    assert 0 < diff < UNQUANTISED_BOUND_N
