"""Compile, on the host, every numba kernel the socketcan suite's processes use.

``python -m tests.socketcan.warm_cache`` with ``NUMBA_CACHE_DIR`` set and
``NUMBA_CPU_NAME=generic`` (tools/ci-socketcan does this) fills the cache that
the QEMU guest then loads: compiling there costs ≈ 20 s per process under TCG,
loading ≈ 11 s.  It also solves and caches the observer kernel the controller
loads.  The offline reference runs one short closed loop here, and the plant and the
controller one in this process on a virtual bus per drive (native and CiA 402), which
exercises exactly their kernels (the controller's compiled cycle decoder too: missing
from the cache, every ``beamrig control`` in the guest compiled it, minutes on a loaded
host).
"""

from __future__ import annotations

import numpy as np

from beamrig import config
from beamrig.drives import DRIVE_NAMES

from .offline_reference import offline_reference
from .test_lockstep_run import CONFIG, RATE_HZ


def main() -> None:
    from tests.cia402.helpers import run_loop
    from tests.rig.live import rig_cfg

    cycles = np.ones(3, dtype=bool)
    for through_codec in (True, False):
        offline_reference(config.load(CONFIG), RATE_HZ, cycles, through_codec=through_codec)
    for drive in DRIVE_NAMES:
        run_loop(rig_cfg(f"rig.drive={drive}"), duration_s=0.2)


if __name__ == "__main__":
    main()
