"""beamrig's CiA 402 start-up alone (:class:`beamrig.cia402.master.Master`, as ``beamrig control
--drive cia402`` runs it before its loop), in a process that imports no numba: seconds in the
QEMU guest where ``beamrig control`` needs a minute.  For checks that end in the start-up
(a refusal) on the CANopenNode test drive.

usage: python -m tests.socketcan.cia402_startup IFACE [KEY=VALUE ...]   (config overrides)
Prints ``cia402-startup: ok: …`` (exit 0) or ``cia402-startup: refused: MESSAGE`` (exit 1) on
stderr.
"""

from __future__ import annotations

import sys

from beamrig import config
from beamrig.cia402.master import Master
from beamrig.cli.live import DEFAULT_RIG_CONFIG
from beamrig.errors import BeamrigError
from beamrig.protocol.bus import open_bus

PERIOD_US = 20000  #: the suite's 50 Hz
FORCE_LIMIT_N = 20.0


def main(iface: str, overrides: list[str]) -> int:
    settings = config.load(DEFAULT_RIG_CONFIG, ["rig.drive=cia402", *overrides]).rig.cia402
    with open_bus(iface, filters=None) as bus:
        master = Master(bus, settings)
        try:
            setup = master.configure(period_us=PERIOD_US, force_limit_N=FORCE_LIMIT_N)
        except BeamrigError as exc:
            print(f"cia402-startup: refused: {exc}", file=sys.stderr, flush=True)
            return 1
        finally:
            master.close()
    print("cia402-startup: ok: " + "; ".join(setup.lines), file=sys.stderr, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2:]))
