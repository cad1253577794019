r"""The stage drive's force loop: command quantisation, transport delay, first-order lag.

The controller commands U_n, held over [t_n, t_n + Δt).  The drive rounds it to
its force resolution q, delays it by d and follows it with the first-order lag
τ Ḟ = U(t − d) − F (τ = 1/(2π f_a), f_a the −3 dB bandwidth).  With d = (k + f)Δt
(k whole steps, 0 ≤ f < 1) the delayed command over step n is U_{n−k−1} for the
first fΔt and U_{n−k} after it; the lag is integrated exactly over each piece:

.. math::

    F(s) = u + (F_0 - u)\,e^{-s/\tau},\qquad
    \int_0^s F = u s + (F_0 - u)\,\tau\bigl(1 - e^{-s/\tau}\bigr).

The beam is stepped with the step's mean force F̄ (the implicit midpoint rule's
load), so the work the drive does on the stage is exactly Δt F̄ V̄.  The state is one
array (:func:`drive_state`) that the plant's step kernel advances in the same call
(:func:`drive_mean_kernel`); :class:`Drive` is the validating wrapper.
"""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["D_ACTIVE", "D_RES", "D_K", "D_F", "D_DT", "D_TAU", "D_HEAD", "D_FORCE", "D_MEAN",
           "D_HISTORY", "drive_state", "drive_mean_kernel", "Drive"]

#: ``state`` layout: parameters, then the ring buffer of commands U_{n-k-1} … U_n
(D_ACTIVE, D_RES, D_K, D_F, D_DT, D_TAU, D_HEAD, D_FORCE, D_MEAN) = range(9)
D_HISTORY = 9


def drive_state(dt: float, tau: float | None, delay: float, resolution: float) -> np.ndarray:
    """The state array of a drive with step ``dt``, lag ``tau`` (None: none), ``delay``, ``resolution``."""
    if not (dt > 0 and delay >= 0 and resolution >= 0 and (tau is None or tau > 0)):
        raise ValueError(f"drive: bad parameters dt={dt}, tau={tau}, delay={delay}, resolution={resolution}")
    steps = delay / dt
    k = int(math.floor(steps + 1e-12))
    f = steps - k if steps - k > 1e-12 else 0.0
    state = np.zeros(D_HISTORY + k + 2)
    ideal = tau is None and k == 0 and f == 0.0 and resolution == 0.0
    state[:D_HISTORY] = (0.0 if ideal else 1.0, resolution, k, f, dt, 0.0 if tau is None else tau, 0, 0.0, 0.0)
    return state


@numba.njit(cache=True)
def _piece(state, u, span):
    """Advance F over ``span`` under the constant input ``u``; returns ∫F over it."""
    tau = state[D_TAU]
    if tau == 0.0:
        state[D_FORCE] = u
        return u * span
    decay = math.exp(-span / tau)
    f0 = state[D_FORCE]
    state[D_FORCE] = u + (f0 - u) * decay
    return u * span + (f0 - u) * tau * (1.0 - decay)


@numba.njit(cache=True)
def drive_mean_kernel(state, command):
    """The mean force over this step for ``command`` (held over it); advances ``state``."""
    q = state[D_RES]
    if q > 0.0:
        command = np.round(command / q) * q
    size = state.size - D_HISTORY
    k, f, dt = int(state[D_K]), state[D_F], state[D_DT]
    head = (int(state[D_HEAD]) + 1) % size
    state[D_HEAD] = head
    state[D_HISTORY + head] = command
    now = state[D_HISTORY + (head - k) % size]
    if f == 0.0:
        mean = _piece(state, now, dt) / dt
    else:
        before = state[D_HISTORY + (head - k - 1) % size]
        mean = (_piece(state, before, f * dt) + _piece(state, now, (1.0 - f) * dt)) / dt
    state[D_MEAN] = mean
    return mean


class Drive:
    """Quantise → delay → lag, in model units (see the module notes).

    Parameters
    ----------
    dt : float
        The plant step (model time).
    tau : float or None
        Lag time constant (model time); None: no lag.
    delay : float
        Transport delay (model time), ≥ 0.
    resolution : float
        Force quantisation step (model force); 0: none.
    """

    def __init__(self, dt: float, tau: float | None, delay: float, resolution: float) -> None:
        self.state = drive_state(dt, tau, delay, resolution)

    @property
    def ideal(self) -> bool:
        """The force follows the command exactly."""
        return self.state[D_ACTIVE] == 0.0

    @property
    def force(self) -> float:
        """F at the start of the next step."""
        return float(self.state[D_FORCE])

    def mean_force(self, command: float) -> float:
        """F̄ over this step for ``command`` (a finite number) held over it."""
        if not math.isfinite(command):
            raise ValueError(f"drive: command must be finite, got {command}")
        if self.ideal:
            return float(command)
        return float(drive_mean_kernel(self.state, float(command)))
