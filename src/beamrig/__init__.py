"""beamrig: passivity-based boundary control of a flexible shear beam, on a CAN rig."""

from ._numba_cache import use_versioned_cache

__version__ = "0.1.0"

use_versioned_cache()  # before any module imports numba: no stale cached kernels after an edit
