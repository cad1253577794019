r"""The passivity-based law with the rig's actuator limits.

.. math::

    U = \operatorname{sat}_{F}\big(\operatorname{slew}_{R\,\Delta t}(-c_0\,\hat w(1) - c_1\,\hat w_t(1))\big)

Paper (22)/(38): with ŵ(1) ≡ W the observer-based law feeds back the same
signals as the collocated one.  Saturation at ±``force_limit`` and a slew-rate
limit of ``slew_limit`` per unit time (both model units) protect the stage; the
returned flags say which limit acted in this cycle.
"""

from __future__ import annotations

import math


class PassivityLaw:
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

    SATURATED = 1
    SLEW_LIMITED = 2

    def __init__(self, c0: float, c1: float, force_limit: float, slew_limit: float = math.inf,
                 dt: float = 1.0) -> None:
        self.c0, self.c1 = c0, c1
        self.force_limit = force_limit
        self.max_step = slew_limit * dt
        self.last = 0.0
        self.flags = 0

    def reset(self, last: float = 0.0) -> None:
        self.last = last
        self.flags = 0

    def __call__(self, position: float, velocity: float) -> float:
        """Command for base position and velocity estimates; updates :attr:`flags`."""
        u = -self.c0 * position - self.c1 * velocity
        flags = 0
        low, high = self.last - self.max_step, self.last + self.max_step
        if u < low or u > high:
            u = low if u < low else high
            flags |= self.SLEW_LIMITED
        if abs(u) > self.force_limit:
            u = math.copysign(self.force_limit, u)
            flags |= self.SATURATED
        self.flags = flags
        self.last = u
        return u
