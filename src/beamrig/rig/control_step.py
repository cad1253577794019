"""One control computation: SI measurements → observer → limited passivity law → SI command.

The live loop (:mod:`beamrig.rig.controller`) and offline replay
(:mod:`beamrig.replay`) both call :class:`ControlStep`, so a replay with the
logged config recomputes the logged commands bit for bit.  Units are converted
here through :class:`beamrig.units.Scaling` (the config's ``model.physical``).

The observer step and the law run as one numba call (:func:`_control_step`, or
:func:`_modal_control_step` for the modal observer; ``observer.kind``, see
:mod:`beamrig.observer.select`): after the loop has slept, each extra Python-level
call costs microseconds on cold caches (measured: observer step 0.5 µs hot, 3.9 µs
at the median after a 1 ms sleep).  Both observers keep ŵ in rows CUR/PREV with
ŵ(1) ≡ W, so the law's inputs are computed the same way.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..config import Config
from ..control import FLAGS, LAST, PassivityLaw, _passivity_law
from ..model.beam import initial_shape
from ..observer import make_observer
from ..observer.modal_step import DT as MODAL_DT
from ..observer.modal_step import _modal_step
from ..observer.step import CUR, DT, PREV, _observer_step
from ..protocol import frames as F
from ..units import Scaling

POSITION, VELOCITY, FORCE = range(3)  #: entries of the output array


@numba.njit(cache=True)
def _control_step(grid, scalars, law, out, w0, phi0, base, wt0, active):
    """Observer step, then U from ŵ(1), ŵ_t(1) (0 when not ``active``), into ``out``."""
    _observer_step(grid, scalars, w0, phi0, base, wt0)
    _law_output(grid, scalars[DT], law, out, active)


@numba.njit(cache=True)
def _modal_control_step(grid, dyn, shape_map, vec, law, out, w0, phi0, base, wt0, active):
    """As :func:`_control_step` with the modal observer's step."""
    _modal_step(grid, dyn, shape_map, vec, w0, phi0, base, wt0)
    _law_output(grid, vec[MODAL_DT], law, out, active)


@numba.njit(cache=True)
def _law_output(grid, dt, law, out, active):
    """U from ŵ(1) and its backward difference (0 when not ``active``), into ``out``."""
    n = grid.shape[1] - 1
    position = grid[CUR, n]
    velocity = (grid[CUR, n] - grid[PREV, n]) / dt
    if active:
        u = _passivity_law(law, position, velocity)
    else:
        u = 0.0
        law[LAST] = 0.0
        law[FLAGS] = 0.0
    out[POSITION] = position
    out[VELOCITY] = velocity
    out[FORCE] = u


class ControlStep:
    """Observer and law for a rig config (``time.dt`` = one loop period, see ``rig_config``).

    After each call the attributes ``u`` (model units), ``u_n`` (N), ``position``
    (ŵ(1)), ``velocity`` (ŵ_t(1)) and ``flags`` (law limits) hold this cycle's
    values; ``v_hat`` (V̂, which the law does not use) is refreshed every
    ``energy_every`` calls.  ``kind`` says which observer runs (``backstepping``
    or ``modal``).
    """

    def __init__(self, cfg: Config, *, kernel_cache_dir=None, energy_every: int = 1) -> None:
        self.cfg = cfg
        self.scale = Scaling.from_config(cfg)
        x = np.linspace(0.0, 1.0, cfg.nodes)
        self.initial = cfg.observer.initial_scale * initial_shape(x, cfg.initial.shape_amplitude)
        self.observer = make_observer(cfg, initial_shape=self.initial, cache_dir=kernel_cache_dir)
        self.kind = self.observer.kind
        self._modal = self.kind == "modal"
        c = cfg.control
        self.law = PassivityLaw(c.c0, c.c1, c.force_limit, cfg.rig.slew_limit, cfg.time.dt)
        self.u = self.u_n = self.position = self.velocity = self.v_hat = 0.0
        self.flags = 0
        self.energy_every = energy_every  #: V̂ is recomputed every this many calls
        self._calls = 0
        self._arrays = self.observer.arrays
        self._grid, self._scalars = self._arrays[0], self._arrays[-1]
        self._out = np.zeros(3)
        self._warm_up()

    def _warm_up(self) -> None:
        """JIT-compile (or load) the kernels now, not in the first cycle."""
        for active in (False, True, True):
            self(0.0, 0.0, 0.0, math.nan, active)
        _ = self.observer.energy
        self.reset()

    def reset(self) -> None:
        self.observer.reset(self.initial)
        self.law.reset()
        self.u = self.u_n = self.position = self.velocity = self.v_hat = 0.0
        self._calls = self.energy_every - 1  # the first call after a reset refreshes V̂

    def __call__(self, w0_m: float, phi0_rad: float, base_m: float, wt0_mps: float,
                 active: bool) -> float:
        """Step the observer with this cycle's measurements; return the command in newtons.

        ``wt0_mps`` is NaN unless the tip velocity is measured; ``active`` False
        (drive not enabled, or stopping) commands exactly 0 and resets the slew limit.
        """
        s = self.scale
        wt0 = s.velocity_from_si(wt0_mps) if wt0_mps == wt0_mps else math.nan
        out = self._out
        if self._modal:
            grid, dyn, shape_map, vec = self._arrays
            _modal_control_step(grid, dyn, shape_map, vec, self.law.state, out,
                                s.length_from_si(w0_m), phi0_rad, s.length_from_si(base_m), wt0,
                                active)
        else:
            _control_step(self._grid, self._scalars, self.law.state, out, s.length_from_si(w0_m),
                          phi0_rad, s.length_from_si(base_m), wt0, active)
        self.position, self.velocity, self.u = out[POSITION], out[VELOCITY], out[FORCE]
        self._calls += 1
        if self._calls >= self.energy_every:
            self._calls = 0
            self.v_hat = self.observer.energy
        self.flags = self.law.flags
        u_n = s.force_to_si(self.u)
        if not -F.FORCE_LIMIT_N <= u_n <= F.FORCE_LIMIT_N:  # the wire range; config limits are tighter
            u_n = math.copysign(F.FORCE_LIMIT_N, u_n)
        self.u_n = u_n
        return u_n

    @property
    def observer_label(self) -> str:
        """``backstepping (complete)`` or ``modal (K = 4)``, for start-up lines."""
        if self._modal:
            return f"modal (K = {self.observer.modes})"
        return f"backstepping ({self.observer.variant})"

    @property
    def finite(self) -> bool:
        return math.isfinite(self.position) and math.isfinite(self.velocity) and math.isfinite(self.v_hat)
