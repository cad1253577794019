"""What every observer kind supplies from its two shape rows, ŵ now and one sample earlier.

The loop, the logs and replay read only these, so a new observer kind that keeps
``_shape``/``_previous`` rows on the observer grid (and the storage factors) plugs in
unchanged.
"""

from __future__ import annotations

import numpy as np

from .step import CUR, PREV
from .storage import storage_energy_kernel, factorise


class EstimateOutputs:
    """ŵ(x), ŵ(1), ŵ_t(1) and V̂ of an observer's two shape rows.

    Subclasses set ``dt``, ``dx``, ``eps`` and call :meth:`_bind_rows` with their grid
    (rows CUR and PREV hold ŵ now and one sample earlier).
    """

    _shape: np.ndarray
    _previous: np.ndarray
    dt: float
    dx: float
    eps: float

    def _bind_rows(self, grid: np.ndarray) -> None:
        """Read-only views of ``grid``'s CUR/PREV rows and the storage function's factors."""
        nodes = grid.shape[1]
        self._factors = factorise(nodes, self.dx, self.eps)
        self._scratch = np.empty(nodes - 1)
        self._shape = grid[CUR].view()
        self._shape.flags.writeable = False
        self._previous = grid[PREV].view()
        self._previous.flags.writeable = False

    @property
    def shape(self) -> np.ndarray:
        """ŵ(x) at the current sample (read-only view; it changes with every step)."""
        return self._shape

    @property
    def previous_shape(self) -> np.ndarray:
        """ŵ(x) one sample earlier (read-only view)."""
        return self._previous

    @property
    def base_position(self) -> float:
        """ŵ(1) (≡ W, the encoder)."""
        return float(self._shape[-1])

    @property
    def base_velocity(self) -> float:
        """ŵ_t(1) = (ŵ_n^j − ŵ_n^{j−1})/Δt, the backward difference of the paper's base law."""
        return float((self._shape[-1] - self._previous[-1]) / self.dt)

    @property
    def energy(self) -> float:
        """V̂: storage function of the estimate (ŵ_t by backward difference); O(N) per read."""
        return float(storage_energy_kernel(self._shape, self._previous, self._factors,
                                     self.dt, self.dx, self.eps, self._scratch))
