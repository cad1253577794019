"""A lockstep closed loop through the simulated CiA 402 drive equals the native-protocol run
within the 0x6071 quantisation.

The two runs differ in one thing only: the force the drive applies.  Native: U at 1 mN;
CiA 402: U as per mille of the rated force F_r, a step q = F_r/1000, so the applied force
is off by at most q/2 per cycle (W travels at 1 µm both ways: 0x6064 at 1e6 counts/m).
That error is a bounded force disturbance of a stable linear loop, so the command
difference scales with q: |U_cia402(k) − U_native(k)| ≤ B·q.  Measured on this loop
(paper-observer, 50 Hz, 4 s, controlled from the same cycle): 0.66 q at F_r = 2 N and
0.42 q at 20 N (the native run's own 1 mN rounding is part of it at 2 N); the bound is
B = 1.  The plant's grid norm differs by 1.5e-4 and 3.0e-3 (model units): ≤ 0.5·q per N.
"""

import numpy as np
import pytest

from tests.cia402.helpers import run_loop
from tests.rig.live import rig_cfg

BOUND_STEPS = 1.0  #: B: the command difference in units of the 0x6071 step q
NORM_BOUND_PER_N = 0.5  #: |‖w‖_cia402 − ‖w‖_native| ≤ this × q (q in N)
ENABLE_LAG = 3  #: cycles from the first ENABLE request to OPERATION ENABLED in the statusword
#: the enable is timed by the drive's "armed" alone (armed_from), not by rig.arming_s's samples
ARMING = "rig.arming_s=0"


@pytest.fixture(scope="module")
def native():
    summary, node, plant, commands = run_loop(rig_cfg(ARMING), duration_s=4.0)
    assert summary["fault"] is None, summary["fault_message"]
    return commands, plant, node.run_start_cycle


@pytest.mark.parametrize("rated_n", [2.0, 20.0])
def test_cia402_run_equals_native_within_the_quantisation(native, rated_n):
    native_commands, native_plant, native_start = native
    cfg = rig_cfg(ARMING, "rig.drive=cia402", f"rig.cia402.rated_force_N={rated_n}")
    # the enable sequence (shutdown, switch on, enable operation) takes ENABLE_LAG cycles
    # after "armed": start controlling at the native run's cycle, on the same beam state
    summary, node, plant, commands = run_loop(cfg, duration_s=4.0, armed_from=native_start - ENABLE_LAG)
    assert summary["fault"] is None, summary["fault_message"]
    assert node.run_start_cycle == native_start
    assert summary["frames_lost"] == 0 and summary["cia402_limited_commands"] == 0
    q = rated_n / 1000.0
    assert summary["cia402_quantisation_step_N"] == pytest.approx(q)
    assert 0.0 < summary["cia402_quantisation_max_N"] <= q / 2 + 1e-12
    cycles = sorted(set(commands) & set(native_commands))
    assert len(cycles) >= 195  # 4 s at 50 Hz
    diff = np.array([commands[k] - native_commands[k] for k in cycles])
    scale = np.max(np.abs([native_commands[k] for k in cycles]))
    assert np.max(np.abs(diff)) <= BOUND_STEPS * q
    assert np.max(np.abs(diff)) > 0.0  # the quantisation is there: not the native path twice
    assert scale > 10 * q  # the loop did work against the quantisation
    # the plant behind the drive is the same beam: its norms agree to the same order
    n = min(len(plant.norms), len(native_plant.norms))
    assert np.max(np.abs(np.subtract(plant.norms[:n], native_plant.norms[:n]))) <= NORM_BOUND_PER_N * q
    assert plant.drive.sim.state.name in ("SWITCH_ON_DISABLED", "QUICK_STOP_ACTIVE")


@pytest.mark.quiet  # wall-clock timing: runs alone under -n 2 (tests/conftest.py)
def test_realtime_mode_runs_the_loop_on_the_plants_own_clock():
    """The realtime plant steps on its own timer (SYNC only samples) behind the same drive."""
    import threading

    from beamrig.rig.plant_node import PlantNode
    from beamrig.protocol.bus import open_bus
    from beamrig.rig.controller import ControllerNode
    from tests.rig.live import StallMeter, realtime_cfg, unique_bus

    cfg = realtime_cfg("rig.drive=cia402")
    bus = unique_bus()
    with open_bus(bus, filters=None) as plant_bus, open_bus(bus, filters=None) as control_bus, \
            StallMeter() as meter:
        plant = PlantNode(cfg, plant_bus, mode="realtime")
        thread = threading.Thread(target=plant.run, daemon=True)
        thread.start()
        summary = ControllerNode(cfg, control_bus, duration_s=1.0).run().to_json()
        plant.stop()
        thread.join(5.0)
    if summary["fault"] is not None:  # wall-clock watchdogs (the RPDO deadline: 5 T = 100 ms)
        meter.skip_if_stalled(0.05, f"a realtime run's watchdog: {summary['fault_message']}")
    assert summary["fault"] is None, summary["fault_message"]
    assert summary["drive"] == "cia402" and plant.stats.cycles > 0
    assert plant.drive.sim.state.name in ("SWITCH_ON_DISABLED", "QUICK_STOP_ACTIVE") and plant.drive.sim.force_n == 0.0
