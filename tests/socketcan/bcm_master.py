"""A CiA 402 controller at 1 kHz whose cycle the kernel keeps: beamrig's start-up, then SYNC,
RPDO1 and the CiA 301 heartbeat as SocketCAN broadcast-manager (can_bcm) cyclic jobs,
SIGKILLed again and again.

The drive's reaction to a dead controller at the loop rate the README states (1 kHz) cannot
be measured with ``beamrig control`` in the QEMU guest (under TCG its loop takes tens of ms a
cycle); here the start-up is beamrig's own (:class:`beamrig.cia402.master.Master`, at a
1000 us cycle: 0x1006, 0x1016, 0x1400 sub 5, …) and the kernel sends the cycle's frames
every 1 ms.  Each attempt is a forked child that opens its own socket, starts the cyclic
jobs and walks the drive to OPERATION ENABLED; the parent SIGKILLs it, which closes the
child's socket and so ends the cyclic jobs at once: from the drive's side, a controller that
died.  One start-up (imports and SDO: tens of seconds in the guest) serves every attempt.

usage: python -m tests.socketcan.bcm_master IFACE [ATTEMPTS]
On stderr, per attempt: ``bcm-master: killed K WALL MONO START`` (time.time() and
time.monotonic() at the SIGKILL, the drive's event clock being CLOCK_MONOTONIC too; START:
the attempt's fork), then ``bcm-master: done``.
"""

from __future__ import annotations

import os
import select
import signal
import sys
import time

import can

from beamrig import config
from beamrig.cia402 import objects as O
from beamrig.cia402 import pdo as P
from beamrig.cia402.master import Master
from beamrig.cia402.state import CW_ENABLE_OPERATION, CW_SHUTDOWN, CW_SWITCH_ON
from beamrig.cli.live import DEFAULT_RIG_CONFIG
from beamrig.protocol.bus import open_bus

DONE_LINE = "bcm-master: done"
KILLED = "bcm-master: killed "
PERIOD_US = 1000
FORCE_LIMIT_N = 20.0
STEP_S = 0.1  #: each enable command this long (100 cycles)
ENABLED_S = 0.5  #: commands in OPERATION ENABLED before the kill
ENABLE_TIMEOUT_S = 30.0  #: the child's enable sequence, at most
#: after the kill: the RPDO deadline (5 ms), the quick stop and the heartbeat consumer
#: (heartbeat_ms, default 250 ms) all done before the next attempt
AFTER_KILL_S = 1.0


def _frame(can_id: int, data: bytes) -> can.Message:
    return can.Message(arbitration_id=can_id, data=data, is_extended_id=False)


def _say(line: str) -> None:
    print(f"bcm-master: {line}", file=sys.stderr, flush=True)


def _controller(iface: str, rpdo1: int, ready: int) -> None:
    """The child: the cycle's frames as kernel jobs, the enable sequence, a byte on the
    ``ready`` pipe, then wait to die."""
    with open_bus(iface, filters=None) as bus:
        command = _frame(rpdo1, P.pack_rpdo1(CW_SHUTDOWN, 0))
        jobs = [bus.send_periodic(_frame(O.SYNC_ID, b""), PERIOD_US * 1e-6),
                bus.send_periodic(command, PERIOD_US * 1e-6),
                # the CiA 301 heartbeat (DLC 1, OPERATIONAL), as a CiA 402 controller sends it
                bus.send_periodic(_frame(O.HEARTBEAT_BASE + O.CONTROLLER_NODE, b"\x05"),
                                  O.HEARTBEAT_PERIOD_MS / 1e3)]
        for controlword in (CW_SHUTDOWN, CW_SWITCH_ON, CW_ENABLE_OPERATION):
            jobs[1].modify_data(_frame(rpdo1, P.pack_rpdo1(controlword, 0)))
            time.sleep(STEP_S)
        os.write(ready, b"e")
        while True:
            time.sleep(1.0)


def main(iface: str, attempts: int) -> int:
    settings = config.load(DEFAULT_RIG_CONFIG, ["rig.drive=cia402"]).rig.cia402
    rpdo1 = O.RPDO1_BASE + settings.node_id
    with open_bus(iface, filters=None) as bus:
        master = Master(bus, settings)
        setup = master.configure(period_us=PERIOD_US, force_limit_N=FORCE_LIMIT_N)
        master.close()
    _say("; ".join(setup.lines))
    for attempt in range(attempts):
        started = time.monotonic()
        ready_r, ready_w = os.pipe()
        child = os.fork()
        if child == 0:  # no thread runs in the parent: the start-up's bus is closed
            try:
                os.close(ready_r)
                _controller(iface, rpdo1, ready_w)
            finally:
                os._exit(0)
        os.close(ready_w)
        # the enable sequence sent (a loaded guest may take seconds to run the child)
        select.select([ready_r], [], [], ENABLE_TIMEOUT_S)
        os.close(ready_r)
        time.sleep(ENABLED_S)
        wall, mono = time.time(), time.monotonic()
        os.kill(child, signal.SIGKILL)
        os.waitpid(child, 0)
        _say(f"killed {attempt} {wall:.6f} {mono:.6f} {started:.6f}")
        time.sleep(AFTER_KILL_S)
    _say("done")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 3))
