r"""The backstepping observer: tip measurements in, the whole beam's estimate out.

The complete observer (``docs/model-and-observer.md`` §3; the paper's (25)
lacks the last term, ``variant="paper"`` omits it):

.. math::

    \varepsilon\hat w_{tt} = \hat w_{xx} + b^2\hat w + b^3\int_0^x\sinh(b(x-y))\hat w\,dy
      - b^2\cosh(bx)\,w(0) - b\sinh(bx)\,\varphi(0)
      + p_y(x,0)\,\tilde w(0) - \tilde c_0\,p(x,0)\,\tilde w_t(0),

    \hat w_x(0) = \varphi(0) + p(0,0)\,\tilde w(0) - \tilde c_0\,\tilde w_t(0),\qquad
    \hat w(1) = W,

with w̃ = w − ŵ.  Discretisation: :mod:`.step` (explicit, CFL Δt ≤ Δx√ε).

Time levels
-----------
The observer holds two rows, ŵ^{j−1} and ŵ^j, and the measurements of level j.
``step(w0, phi0, W, wt0)`` takes the measurements of the *next* level j+1 —
w(0, t_{j+1}), φ(0, t_{j+1}) (for the paper plant: (w_1 − w_0)/Δx of the row
w^{j+1}), W = w(1, t_{j+1}) and optionally w_t(0, t_{j+1}) — and advances to
ŵ^{j+1}: the interior from ŵ^j, ŵ^{j−1} and the level-j measurements (remembered
from the previous call), the tip and base from the new ones.  So after every call
``shape`` is the estimate at the time of the measurements just passed.

The initial condition is two equal rows (zero velocity), ``initial_shape``.  The
first call after construction or :meth:`Observer.reset` passes the measurements
*at that initial level*: it records them, sets ŵ(1) = W, and does not advance.
With the paper plant (rows w^0 = w^1 from the data, current row w^1) prime with
the plant's current row, then call once after every plant step.

The law U = −c0 ŵ(1) − c1 ŵ_t(1) equals the collocated law because ŵ(1) ≡ W.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np

from ..errors import ConfigError
from ..stability import cfl_bound, within_cfl
from .kernel import Kernel, solve_kernel
from .step import CUR, MEAS_W0, MEAS_WT0, NEXT, PREV, PRIMED, observer_step_kernel, allocate, set_boundary_gain
from .outputs import EstimateOutputs

Variant = Literal["complete", "paper"]
VARIANTS: tuple[str, ...] = ("complete", "paper")


class Observer(EstimateOutputs):
    """Backstepping observer on the kernel's grid, stepped once per sample period.

    Parameters
    ----------
    kernel : Kernel
        Gains from :func:`beamrig.observer.kernel.solve_kernel` (same ε and Δx).
    eps : float
        Shear parameter ε of the plant model.
    dt, dx : float
        Sample period and grid spacing; Δt ≤ Δx√ε.
    c0_tilde : float
        Output-injection gain c̃0 > 0 (the target's boundary damping).
    variant : {"complete", "paper"}
        ``complete`` (default) includes the tip-velocity injection −c̃0 p(x,0) w̃_t(0);
        ``paper`` is the paper's literal (25).
    initial_shape : array_like, optional
        ŵ at the initial level (both rows); default zeros.

    Notes
    -----
    :meth:`step` allocates nothing and makes one numba call.  ``energy`` is
    computed when read (O(N), no allocation), not every step.

    Examples
    --------
    With the paper plant (:class:`beamrig.model.paper_scheme.PaperScheme`)::

        obs = Observer.from_config(cfg, initial_shape=1.5 * plant.w)
        obs.step(plant.tip_displacement, plant.tip_rotation, plant.base_position)  # prime
        for _ in range(cfg.steps):
            plant.step(-c0 * obs.base_position - c1 * obs.base_velocity)
            obs.step(plant.tip_displacement, plant.tip_rotation, plant.base_position)
    """

    kind = "backstepping"

    def __init__(self, kernel: Kernel, *, eps: float, dt: float, dx: float, c0_tilde: float,
                 variant: Variant = "complete", initial_shape: np.ndarray | None = None) -> None:
        if variant not in VARIANTS:
            raise ConfigError(f"observer.variant: must be one of {', '.join(VARIANTS)}; got {variant!r}")
        if not (eps > 0 and math.isclose(eps, kernel.eps, rel_tol=1e-12)):
            raise ConfigError(f"model.eps: {eps} does not match the kernel's eps = {kernel.eps}")
        if not math.isclose(dx, kernel.dx, rel_tol=1e-9):
            raise ConfigError(f"grid.dx: {dx} does not match the kernel's dx = {kernel.dx}")
        if not c0_tilde > 0:
            raise ConfigError(f"observer.c0_tilde: must be > 0, got {c0_tilde}")
        if not within_cfl(dt, dx, eps):
            raise ConfigError(f"time.dt: {dt} must be in (0, dx*sqrt(eps) = {cfl_bound(dx, eps):.6g}] for the "
                              "backstepping observer's explicit step (in a live run one loop "
                              "period: raise rig.rate_hz); observer.kind: modal or auto takes any step")
        self.kernel = kernel
        self.variant = variant
        self.eps, self.dt, self.dx, self.c0_tilde = float(eps), float(dt), float(dx), float(c0_tilde)
        self._grid, self._scalars = allocate(
            kernel.x, kernel.p_x0, kernel.py_x0, kernel.p00, eps=self.eps, dt=self.dt,
            dx=self.dx, c0_tilde=self.c0_tilde, complete=variant == "complete")
        self._bind_rows(self._grid)
        self.reset(initial_shape)

    @classmethod
    def from_config(cls, cfg, initial_shape: np.ndarray | None = None, *,
                    kernel: Kernel | None = None, cache_dir=None) -> "Observer":
        """Observer for a validated :class:`beamrig.config.Config` (kernel solved or cached)."""
        if kernel is None:
            kernel = solve_kernel(cfg.model.eps, cfg.grid.dx, cfg.observer.kernel_method,
                                  max_gain=cfg.observer.max_gain, cache_dir=cache_dir)
        return cls(kernel, eps=cfg.model.eps, dt=cfg.time.dt, dx=cfg.grid.dx,
                   c0_tilde=cfg.observer.c0_tilde, variant=cfg.observer.variant,
                   initial_shape=initial_shape)

    def reset(self, initial_shape: np.ndarray | None = None) -> None:
        """Restart from ŵ = ``initial_shape`` (zeros if None) at rest; next call primes."""
        levels = self._grid[CUR:NEXT + 1]
        if initial_shape is None:
            levels[:] = 0.0
        else:
            shape = np.asarray(initial_shape, dtype=float)
            if shape.shape != (self.kernel.nodes,):
                raise ConfigError(f"initial_shape: expected {self.kernel.nodes} nodes, got shape {shape.shape}")
            if not np.all(np.isfinite(shape)):
                raise ConfigError("initial_shape: must be finite")
            levels[CUR] = shape
            levels[PREV] = shape
            levels[NEXT] = 0.0
        self._scalars[MEAS_W0:PRIMED + 1] = 0.0

    def set_c0_tilde(self, c0_tilde: float) -> None:
        """A new boundary gain c̃0 for the next step (live tuning: between steps, never
        inside one); the state ŵ is kept."""
        if not c0_tilde > 0:
            raise ConfigError(f"observer.c0_tilde: must be > 0, got {c0_tilde}")
        self.c0_tilde = float(c0_tilde)
        set_boundary_gain(self._grid, self._scalars, self.kernel.p_x0, self.c0_tilde, eps=self.eps,
                          complete=self.variant == "complete")

    def step(self, w0: float, phi0: float, W: float, wt0: float = math.nan) -> None:
        """Take the measurements of the next level (see the module notes) and advance.

        Parameters
        ----------
        w0, phi0, W : float
            Tip displacement w(0), tip rotation φ(0), base position W = w(1).
        wt0 : float, optional
            Measured tip velocity w_t(0); NaN (default) estimates it as
            (w0 − previous w0)/Δt.
        """
        observer_step_kernel(self._grid, self._scalars, w0, phi0, W, wt0)

    @property
    def label(self) -> str:
        """``backstepping (complete)``: the kind and its variant, for start-up lines."""
        return f"{self.kind} ({self.variant})"

    @property
    def summary_keys(self) -> dict[str, object]:
        """What a run's summary says of this observer beyond ``observer_kind``: nothing."""
        return {}

    @property
    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """(grid, scalars) of :func:`beamrig.observer.step.observer_step_kernel`, for callers that
        fuse the step into a numba kernel of their own (the live loop's control step)."""
        return self._grid, self._scalars

    @property
    def primed(self) -> bool:
        """True once the first measurement after a reset has been taken."""
        return self._scalars[PRIMED] != 0.0

    @property
    def x(self) -> np.ndarray:
        return self.kernel.x

    @property
    def tip_velocity_measured(self) -> float:
        """The tip velocity w_t(0) used at the current level (estimated or passed)."""
        return float(self._scalars[MEAS_WT0])


def gain_kernel(cfg, cache_dir=None) -> Kernel:
    """The kernel of ``cfg`` (solved or cached): NumericsError beyond ``observer.max_gain``."""
    o = cfg.observer
    return solve_kernel(cfg.model.eps, cfg.grid.dx, o.kernel_method, max_gain=o.max_gain, cache_dir=cache_dir)


def step_is_stable(cfg) -> bool:
    """Whether the explicit step is stable at ``time.dt`` (Δt ≤ Δx·√ε): ``observer.kind: auto``
    takes this observer only then (given explicitly, :class:`Observer` refuses the step)."""
    return within_cfl(cfg.time.dt, cfg.grid.dx, cfg.model.eps)


def build(cfg, initial_shape: np.ndarray | None, kernel: Kernel | None) -> Observer:
    """The observer factory of :data:`beamrig.observers.OBSERVER_KINDS`."""
    return Observer.from_config(cfg, initial_shape=initial_shape, kernel=kernel)
