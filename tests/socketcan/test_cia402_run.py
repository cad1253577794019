"""One lockstep run over SocketCAN through the simulated CiA 402 drive (two processes).

``beamrig plant --drive cia402`` serves the beam and the CANopen drive, ``beamrig control
--drive cia402 --lockstep`` configures it over SDO, enables it through the 402 state
machine and runs the loop on CANopen SYNC + PDOs, the tip sensor on beamrig's frames.
The run must end cleanly (drive back to SWITCH ON DISABLED / quick stop, no fault), log
one ``/step`` per cycle, and stay within the 0x6071 quantisation of its commands.
"""

from __future__ import annotations

import subprocess

import numpy as np
import pytest

from .rig_processes import (LOOP_LINE, STARTUP_TIMEOUT_S, PlantProcess, _beamrig, _env, _finished, _Lines,
                            assert_no_fault_but_timing)

pytestmark = [pytest.mark.socketcan, pytest.mark.slow]

RATE_HZ = 50.0
DURATION_S = 4.0
DRIVE = ("--drive", "cia402")


def run_cia402(iface: str, log) -> tuple:
    """Plant (paused until the controller's loop starts, as ``started_rig`` does), then control."""
    with PlantProcess(iface, RATE_HZ, extra=DRIVE) as plant:
        plant.wait_ready()
        plant.pause()
        process = subprocess.Popen(
            _beamrig("control", "--bus", iface, "--rate", f"{RATE_HZ:g}", "--duration", f"{DURATION_S:g}",
                     "--log", str(log), "--json", "--lockstep", *DRIVE,
                     "--set", "rig.max_missed_fraction=0.5"),  # a guest's stalls: not a timing test
            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env())
        stdout, stderr = _Lines(process.stdout), _Lines(process.stderr)
        try:
            started = stderr.wait_for(LOOP_LINE, STARTUP_TIMEOUT_S)
        finally:
            plant.resume()  # the SDO start-up needs the drive: it follows the loop line
        try:
            process.wait(DURATION_S * 10 + 120 if started else 1)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
        control = _finished(process, stdout.text(), stderr.text())
        return control, plant.stop()


@pytest.fixture(scope="module")
def cia402_run(can_interface, tmp_path_factory):
    log = tmp_path_factory.mktemp("cia402") / "run.mcap"
    control, plant = run_cia402(can_interface, log)
    return control, plant, log


def test_cia402_lockstep_run_over_socketcan(cia402_run):
    from beamrig.log.reader import read_log

    control, plant, log = cia402_run
    summary = assert_no_fault_but_timing(control)
    assert summary["drive"] == "cia402" and summary["frames_lost"] == 0
    assert any("DRIVE" in e and "OPERATIONAL" in e for e in summary["events"])
    assert 0.0 < summary["cia402_quantisation_max_N"] <= summary["cia402_quantisation_step_N"] / 2 + 1e-12
    assert plant.returncode == 0 and plant.summary is not None, plant.describe()
    assert plant.summary["cia402_state"] in ("SWITCH_ON_DISABLED", "QUICK_STOP_ACTIVE")
    assert plant.summary["cia402_nmt"] == "PRE-OPERATIONAL"  # the controller's tidy end: no PDOs expected
    contents = read_log(log)
    assert contents.clean and contents.dropped == 0
    np.testing.assert_array_equal(contents.steps.data["cycle"], np.arange(1, summary["cycles"] + 1))
