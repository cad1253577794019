"""Compile, on the host, every numba kernel the socketcan suite's processes use.

``python -m tests.socketcan.warm_cache`` with ``NUMBA_CACHE_DIR`` set and
``NUMBA_CPU_NAME=generic`` (tools/ci-socketcan does this) fills the cache that
the QEMU guest then loads: compiling there costs ≈ 20 s per process under TCG,
loading ≈ 11 s.  It also solves and caches the observer kernel the controller
loads.  The plant, the controller and the offline reference all run one short
closed loop here, which exercises exactly their kernels.
"""

from __future__ import annotations

import numpy as np

from beamrig import config

from .offline_reference import offline_reference
from .test_lockstep_run import CONFIG, RATE_HZ


def main() -> None:
    cycles = np.ones(3, dtype=bool)
    for through_codec in (True, False):
        offline_reference(config.load(CONFIG), RATE_HZ, cycles, through_codec=through_codec)


if __name__ == "__main__":
    main()
