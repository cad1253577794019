r"""The passivity-based law with the rig's actuator limits.

.. math::

    U = \operatorname{sat}_{F}\big(\operatorname{slew}_{R\,\Delta t}(-c_0\,\hat w(1) - c_1\,\hat w_t(1))\big)

Paper (22)/(38): with ŵ(1) ≡ W the observer-based law feeds back the same
signals as the collocated one.  Saturation at ±``force_limit`` and a slew-rate
limit of ``slew_limit`` per unit time (both model units) protect the stage; the
returned flags say which limit acted in this cycle.

The arithmetic is one numba kernel, :func:`passivity_law_kernel`, on a small state
array (its limits, :func:`limit_kernel`, are every law's: :mod:`beamrig.laws`), so
the live loop can call it from inside its fused control kernel
(:mod:`beamrig.rig.control_step`) and offline code through :class:`PassivityLaw`.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

# entries of the law's state array
C0, C1, FORCE_LIMIT, MAX_STEP, LAST, FLAGS = range(6)
LAW_STATE = 6
SATURATED = 1
SLEW_LIMITED = 2


@numba.njit(cache=True)
def passivity_law_kernel(state: NDArray[np.float64], position: float, velocity: float) -> float:
    """U for (ŵ(1), ŵ_t(1)); updates state[LAST] and state[FLAGS]."""
    return limit_kernel(state, -state[C0] * position - state[C1] * velocity)


@numba.njit(cache=True)
def limit_kernel(state, u):
    """``u`` slew-limited, then saturated (every law's limits); updates state[LAST], state[FLAGS]."""
    flags = 0
    low = state[LAST] - state[MAX_STEP]
    high = state[LAST] + state[MAX_STEP]
    if u < low:
        u = low
        flags |= SLEW_LIMITED
    elif u > high:
        u = high
        flags |= SLEW_LIMITED
    limit = state[FORCE_LIMIT]
    if u > limit:
        u = limit
        flags |= SATURATED
    elif u < -limit:
        u = -limit
        flags |= SATURATED
    state[LAST] = u
    state[FLAGS] = flags
    return u


class LimitedLaw:
    """What every law shares: the limiter's state array (``force_limit``, the slew limit's
    step, the last command and this cycle's flags), read and reset alike."""

    SATURATED = SATURATED
    SLEW_LIMITED = SLEW_LIMITED

    def __init__(self, force_limit: float, slew_limit: float = math.inf, dt: float = 1.0) -> None:
        self.state = np.zeros(LAW_STATE)
        self.state[FORCE_LIMIT] = force_limit
        self.state[MAX_STEP] = slew_limit * dt

    @property
    def last(self) -> float:
        return float(self.state[LAST])

    @property
    def flags(self) -> int:
        return int(self.state[FLAGS])

    def reset(self, last: float = 0.0) -> None:
        self.state[LAST] = last
        self.state[FLAGS] = 0


class PassivityLaw(LimitedLaw):
    """Stateful law: remembers the last command for the slew limit.

    Parameters
    ----------
    c0, c1 : float
        Spring and damper gains.
    force_limit : float
        Saturation |U| ≤ force_limit.
    slew_limit : float
        |U_k − U_{k−1}| ≤ slew_limit·dt (``inf`` disables it).
    dt : float
        Sample time (model units).
    """

    def __init__(self, c0: float, c1: float, force_limit: float, slew_limit: float = math.inf,
                 dt: float = 1.0) -> None:
        super().__init__(force_limit, slew_limit, dt)
        self.state[C0], self.state[C1] = c0, c1

    def set_gains(self, c0: float | None = None, c1: float | None = None) -> None:
        """New spring/damper gains for the next call (between calls, never inside one)."""
        if c0 is not None:
            self.state[C0] = c0
        if c1 is not None:
            self.state[C1] = c1

    def gain(self, name: str) -> float:
        """``c0`` or ``c1`` as the law uses it now."""
        return float(self.state[{"c0": C0, "c1": C1}[name]])

    def __call__(self, position: float, velocity: float) -> float:
        """Command for base position and velocity estimates; updates :attr:`flags`."""
        return float(passivity_law_kernel(self.state, position, velocity))
