"""One control computation: SI measurements → observer → limited law → SI command.

The live loop (:mod:`beamrig.rig.controller`) and offline replay
(:mod:`beamrig.replay`) both call :class:`ControlStep`, so a replay with the
logged config recomputes the logged commands bit for bit.  Units are converted
inside the kernel by :mod:`beamrig.units`' own conversion functions, compiled, with
:class:`~beamrig.units.Scaling`'s constants (the config's ``model.physical``).

The observer step and the law run as one numba call, the ``fused_step`` of the observer's
row in :data:`beamrig.observers.OBSERVER_KINDS` (:func:`backstepping_control_kernel`,
:func:`modal_control_kernel`; ``observer.kind``, see :mod:`beamrig.observer.select`):
after the loop has slept, each extra Python-level
call costs microseconds on cold caches (measured: observer step 0.5 µs hot, 3.9 µs
at the median after a 1 ms sleep).  Both observers keep ŵ in rows CUR/PREV with
ŵ(1) ≡ W, so the law's inputs are computed the same way.  ``control.law: lqr`` runs
:data:`LQR_FUSED_STEPS` instead (the same observer steps, then x̂ and U = −G x̂,
:mod:`beamrig.laws.lqr_step`), with the same limits, wire clamp and finiteness test.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from pathlib import Path

import numba
import numpy as np
from numpy.typing import NDArray

from ..config import Config, resolved
from ..control import FLAGS, LAST, PassivityLaw, passivity_law_kernel
from ..laws import law_arrays, make_law
from ..laws.loop import check_stable
from ..laws.lqr_step import LqrLaw, lqr_command_kernel, picked_estimate_kernel, projected_estimate_kernel
from ..model.beam import initial_shape
from ..observer import make_observer
from ..observers import load, observer_row
from ..observer.modal_step import V_DT
from ..observer.modal_step import modal_step_kernel
from ..observer.step import CUR, DT, PREV, observer_step_kernel
from ..protocol import frames as F
from .. import units

__all__ = ["POSITION", "VELOCITY", "FORCE", "FORCE_N", "FINITE", "LENGTH_M", "TIME_S", "NEWTONS",
           "WIRE_LIMIT_N", "ControlStep", "backstepping_control_kernel", "modal_control_kernel",
           "backstepping_lqr_control_kernel", "modal_lqr_control_kernel", "LQR_FUSED_STEPS"]

#: entries of the kernels' in/out array: outputs first, then the constants of the SI conversion
POSITION, VELOCITY, FORCE, FORCE_N, FINITE, LENGTH_M, TIME_S, NEWTONS, WIRE_LIMIT_N = range(9)
_Array = NDArray[np.float64]


@numba.njit(cache=True)
def backstepping_control_kernel(grid: _Array, scalars: _Array, law: _Array, io: _Array, w0_m: float,
                                phi0: float, base_m: float, wt0_mps: float, active: bool) -> float:
    """Observer step, then U from ŵ(1), ŵ_t(1) (0 when not ``active``): returns U in N."""
    w0, base, wt0 = _from_si(io, w0_m, base_m, wt0_mps)
    observer_step_kernel(grid, scalars, w0, phi0, base, wt0)
    return _law_output(grid, scalars[DT], law, io, active)


@numba.njit(cache=True)
def modal_control_kernel(grid: _Array, dyn: _Array, shape_map: _Array, vec: _Array, law: _Array, io: _Array,
                         w0_m: float, phi0: float, base_m: float, wt0_mps: float, active: bool) -> float:
    """As :func:`backstepping_control_kernel` with the modal observer's step."""
    w0, base, wt0 = _from_si(io, w0_m, base_m, wt0_mps)
    modal_step_kernel(grid, dyn, shape_map, vec, w0, phi0, base, wt0)
    return _law_output(grid, vec[V_DT], law, io, active)


@numba.njit(cache=True)
def backstepping_lqr_control_kernel(grid: _Array, scalars: _Array, law: _Array, gain: _Array, proj: _Array,
                                    xhat: _Array, io: _Array, w0_m: float, phi0: float, base_m: float,
                                    wt0_mps: float, active: bool) -> float:
    """Observer step, then the LQR law on the estimate projected on its modes: U in N."""
    w0, base, wt0 = _from_si(io, w0_m, base_m, wt0_mps)
    observer_step_kernel(grid, scalars, w0, phi0, base, wt0)
    projected_estimate_kernel(grid, scalars[DT], proj, xhat)
    return _lqr_output(grid, scalars[DT], law, gain, xhat, io, active)


@numba.njit(cache=True)
def modal_lqr_control_kernel(grid: _Array, dyn: _Array, shape_map: _Array, vec: _Array, law: _Array, gain: _Array,
                             pick: NDArray[np.int64], xhat: _Array, io: _Array, w0_m: float, phi0: float,
                             base_m: float, wt0_mps: float, active: bool) -> float:
    """The modal observer's step, then the LQR law on its own states: U in N."""
    w0, base, wt0 = _from_si(io, w0_m, base_m, wt0_mps)
    modal_step_kernel(grid, dyn, shape_map, vec, w0, phi0, base, wt0)
    picked_estimate_kernel(grid, vec, vec[V_DT], pick, xhat)
    return _lqr_output(grid, vec[V_DT], law, gain, xhat, io, active)


#: ``control.law: lqr``'s fused kernels by observer kind (the passivity law's are the
#: ``fused_step`` of :data:`beamrig.observers.OBSERVER_KINDS`); called as
#: ``f(*observer.arrays, *law.fused_arrays, io, …)``
LQR_FUSED_STEPS: dict[str, Callable[..., float]] = {"backstepping": backstepping_lqr_control_kernel,
                                                    "modal": modal_lqr_control_kernel}


_length_from_si = numba.njit(cache=True)(units.length_from_si)
_velocity_from_si = numba.njit(cache=True)(units.velocity_from_si)
_force_to_si = numba.njit(cache=True)(units.force_to_si)


@numba.njit(cache=True)
def _from_si(io: _Array, w0_m: float, base_m: float, wt0_mps: float) -> tuple[float, float, float]:
    """w(0), W and w_t(0) in model units (a NaN w_t(0), not measured, stays NaN)."""
    length = io[LENGTH_M]
    wt0 = _velocity_from_si(wt0_mps, length, io[TIME_S]) if wt0_mps == wt0_mps else math.nan
    return _length_from_si(w0_m, length), _length_from_si(base_m, length), wt0


@numba.njit(cache=True)
def _law_output(grid: _Array, dt: float, law: _Array, io: _Array, active: bool) -> float:
    """U from ŵ(1) and its backward difference (0 when not ``active``) into ``io``; U in N."""
    n = grid.shape[1] - 1
    position = grid[CUR, n]
    velocity = (grid[CUR, n] - grid[PREV, n]) / dt
    if active:
        u = passivity_law_kernel(law, position, velocity)
    else:
        u = 0.0
        law[LAST] = 0.0
        law[FLAGS] = 0.0
    return _command_out(io, position, velocity, u, math.isfinite(position) and math.isfinite(velocity))


@numba.njit(cache=True)
def _lqr_output(grid: _Array, dt: float, law: _Array, gain: _Array, xhat: _Array, io: _Array,
                active: bool) -> float:
    """U = −G x̂, limited (0 when not ``active``), into ``io``; ŵ(1), ŵ_t(1) logged as for
    the passivity law; finite only if x̂'s command is."""
    n = grid.shape[1] - 1
    position = grid[CUR, n]
    velocity = (grid[CUR, n] - grid[PREV, n]) / dt
    if active:
        u = lqr_command_kernel(gain, xhat, law)
        raw = u
    else:
        raw = 0.0
        for i in range(gain.shape[0]):
            raw -= gain[i] * xhat[i]
        u = 0.0
        law[LAST] = 0.0
        law[FLAGS] = 0.0
    return _command_out(io, position, velocity, u, math.isfinite(position) and math.isfinite(velocity)
                        and math.isfinite(raw))


@numba.njit(cache=True)
def _command_out(io: _Array, position: float, velocity: float, u: float, finite: bool) -> float:
    """U (model units) to N within the wire range, and this cycle's outputs into ``io``."""
    u_n = _force_to_si(u, io[NEWTONS])
    limit = io[WIRE_LIMIT_N]
    if not -limit <= u_n <= limit:  # the wire range; config limits are tighter
        u_n = math.copysign(limit, u_n)
    io[POSITION] = position
    io[VELOCITY] = velocity
    io[FORCE] = u
    io[FORCE_N] = u_n
    io[FINITE] = 1.0 if finite else 0.0
    return u_n


class ControlStep:
    """Observer and law for a rig config (``time.dt`` = one loop period, see ``rig_config``).

    After each call ``u_n`` (N), ``u`` (model units), ``position`` (ŵ(1)), ``velocity``
    (ŵ_t(1)) and ``flags`` (law limits) are this cycle's values.  ``v_hat`` (V̂, which the
    law does not use) is refreshed by :meth:`update_energy` every ``energy_every``
    calls: by each call itself, or, with ``deferred_energy``, when the owner calls it
    (the live loop does, after the command is on the bus).  ``kind`` says which observer
    runs (``backstepping`` or ``modal``).

    One numba call per cycle (``__call__``): after the loop has slept, every further
    Python-level step costs far more than on warm caches, so the SI conversion, the
    wire-range clamp and the finiteness test run inside the kernel.
    """

    def __init__(self, cfg: Config, *, kernel_cache_dir: str | Path | None = None, energy_every: int = 1,
                 deferred_energy: bool = False) -> None:
        self.cfg = cfg
        self.scale = cfg.scaling  #: the run's
        x = np.linspace(0.0, 1.0, cfg.nodes)
        self.initial = cfg.observer.initial_scale * initial_shape(
            x, resolved(cfg.initial.shape_amplitude, "initial.shape_amplitude"))
        self.observer = make_observer(cfg, initial_shape=self.initial, cache_dir=kernel_cache_dir)
        self.kind = self.observer.kind
        #: the law (``control.law``, :data:`beamrig.laws.LAWS`) and its fused numba kernel
        self.law: PassivityLaw | LqrLaw = make_law(cfg, self.observer, resolved(cfg.rig.slew_limit, "rig.slew_limit"),
                                                   resolved(cfg.time.dt, "time.dt"))
        self.law_name = cfg.control.law
        if self.law_name == "lqr":
            check_stable(cfg)  # refused at start-up: an LQG loop that grows on the plant's model
            self._step: Callable[..., float] = LQR_FUSED_STEPS[self.kind]
        else:
            self._step = load(observer_row(self.kind).fused_step)
        self._law_arrays = law_arrays(self.law)
        self.v_hat = 0.0
        self.energy_every = energy_every  #: V̂ is recomputed every this many calls
        self._deferred = deferred_energy
        self._calls = 0
        self._arrays = self.observer.arrays
        s = self.scale
        io = np.zeros(9)
        io[LENGTH_M], io[TIME_S], io[NEWTONS] = s.length_m, s.time_s, s.force_N
        io[WIRE_LIMIT_N] = F.FORCE_LIMIT_N
        io[FINITE] = 1.0
        self._io = io
        #: the fused kernel with this step's arrays bound (they never change: reset and live
        #: tuning write into them): ``fused(w0_m, phi0_rad, base_m, wt0_mps, active)`` → U in N,
        #: the call the live loop makes (a C-level partial: no Python frame of its own)
        self.fused: Callable[[float, float, float, float, bool], float] = functools.partial(
            self._step, *self._arrays, *self._law_arrays, io)
        self._warm_up()

    def _warm_up(self) -> None:
        """JIT-compile (or load) the kernels now, not in the first cycle."""
        for active in (False, True, True):
            self(0.0, 0.0, 0.0, math.nan, active)
            self(0.0, 0.0, 0.0, 0.0, active)
        _ = self.observer.energy
        self.reset()

    def reset(self) -> None:
        self.observer.reset(self.initial)
        self.law.reset()
        self._io[:FINITE] = 0.0
        self._io[FINITE] = 1.0
        self.v_hat = 0.0
        self._calls = self.energy_every - 1  # the first call after a reset refreshes V̂

    def __call__(self, w0_m: float, phi0_rad: float, base_m: float, wt0_mps: float,
                 active: bool) -> float:
        """Step the observer with this cycle's measurements; return the command in newtons.

        ``wt0_mps`` is NaN unless the tip velocity is measured; ``active`` False
        (drive not enabled, or stopping) commands exactly 0 and resets the slew limit.
        """
        u_n = self.fused(w0_m, phi0_rad, base_m, wt0_mps, active)
        if not self._deferred:
            self.update_energy()
        return u_n

    def update_energy(self) -> None:
        """Count a call; every ``energy_every``-th refreshes :attr:`v_hat` (one O(N) kernel)."""
        self._calls += 1
        if self._calls >= self.energy_every:
            self._calls = 0
            self.v_hat = self.observer.energy

    def override(self, u_n: float) -> None:
        """Replace this cycle's command (N; an excitation, or 0 on a fault), kept in range."""
        io = self._io
        io[FORCE_N] = u_n
        io[FORCE] = self.scale.force_from_si(u_n)

    @property
    def u_n(self) -> float:
        """This cycle's command in newtons."""
        return self._io.item(FORCE_N)

    @property
    def u(self) -> float:
        """This cycle's command in model units."""
        return self._io.item(FORCE)

    @property
    def position(self) -> float:
        """ŵ(1)."""
        return self._io.item(POSITION)

    @property
    def velocity(self) -> float:
        """ŵ_t(1), the backward difference."""
        return self._io.item(VELOCITY)

    @property
    def flags(self) -> int:
        """The law's limit flags of this cycle (:class:`~beamrig.control.PassivityLaw`'s, either law)."""
        return self.law.flags

    @property
    def law_label(self) -> str:
        """``passivity`` or ``lqr (K = 4)``, for start-up lines."""
        return f"lqr (K = {self.law.k})" if isinstance(self.law, LqrLaw) else self.law_name

    @property
    def observer_label(self) -> str:
        """``backstepping (complete)`` or ``modal (K = 4)``, for start-up lines."""
        return self.observer.label

    @property
    def finite(self) -> bool:
        """ŵ(1), ŵ_t(1) and the last V̂ are finite."""
        return self._io.item(FINITE) == 1.0 and math.isfinite(self.v_hat)  # .item: no NumPy scalar per cycle
