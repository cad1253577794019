r"""The modal observer: a steady-state Kalman filter on the first K modes, for any ε.

The backstepping observer's gains grow like e^{1.9/√ε} (10^283 at ε = 4.3e-6);
this one needs no kernel.  It runs the plant's own element model
(:mod:`beamrig.model.fem`) reduced to K clamped-base modes with the encoder's W
as input, discretised exactly at the sample period, corrected by w(0), φ(0)
with the gain of one DARE solve at start-up (:mod:`.modal_design`; the step:
:mod:`.modal_step`).

It has the interface of :class:`beamrig.observer.Observer` (``step``,
``reset``, ``shape``, ``base_position``, ``base_velocity``, ``energy`` …) with
the same time levels: the first call after a reset primes (the estimate starts
at rest at the initial shape, projected on the K modes plus the static part),
every later call takes the measurements of the next sample.  ŵ(1) ≡ W, so the
law U = −c0 ŵ(1) − c1 ŵ_t(1) is the collocated one whichever observer runs.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ConfigError
from .modal_design import KalmanDesign, ModalModel, kalman_gain, modal_model, sensor_sigmas
from .modal_step import (V_MEAS_W0, V_MEAS_WT0, V_PRIMED, V_W_PREV, modal_step_kernel, allocate,
                         initial_slice)
from .outputs import EstimateOutputs


class ModalObserver(EstimateOutputs):
    """Kalman observer on K modes of the element model, stepped once per sample period.

    Parameters
    ----------
    eps : float
        Shear parameter ε > 0.
    nodes : int
        Grid nodes N (tip to base), the grid of the estimate.
    dt : float
        Sample period (model units), any size: the discretisation is exact.
    modes : int, optional
        K; default all modes below :data:`.modal_design.NYQUIST_FRACTION` of the
        Nyquist frequency.
    process_noise : float
        σ_p ≥ 0 of the white accelerations, on the modes normalised to unit ∫w², that
        the filter allows for (:func:`.modal_design.process_covariance`).
    noise, quantisation : (float, float, float)
        Sensor noise σ and quantisation steps of w(0), φ(0), W.
    initial_shape : array_like, optional
        ŵ at the initial level (at rest); default zeros.
    """

    kind = "modal"

    def __init__(self, *, eps: float, nodes: int, dt: float, modes: int | None = None,
                 process_noise: float, noise=(0.0, 0.0, 0.0), quantisation=(0.0, 0.0, 0.0),
                 initial_shape: np.ndarray | None = None) -> None:
        if not process_noise >= 0:
            raise ConfigError(f"observer.process_noise: must be >= 0, got {process_noise}")
        if not dt > 0:
            raise ConfigError(f"time.dt: must be > 0, got {dt}")
        if not (eps > 0 and math.isfinite(eps)):
            raise ConfigError(f"model.eps: must be a finite number > 0, got {eps}")
        if not nodes >= 5:
            raise ConfigError(f"grid.dx: the modal observer needs at least 5 nodes, got {nodes}")
        self.eps, self.dt, self.nodes = float(eps), float(dt), int(nodes)
        self.dx = 1.0 / (self.nodes - 1)
        self.model: ModalModel = modal_model(self.eps, self.nodes, self.dt, modes)
        self.sigmas = sensor_sigmas(noise, quantisation)
        self.design: KalmanDesign = kalman_gain(self.model, self.dt, float(process_noise), self.sigmas)
        self._grid, self._dyn, self._map, self._vec = allocate(self.design, self.model, self.dt)
        self._init, self._init_w = initial_slice(self.model.k)
        self._vec[self._init_w] = self.model.projection @ self.model.static
        self._x = np.linspace(0.0, 1.0, self.nodes)
        self._bind_rows(self._grid)
        self.reset(initial_shape)

    @classmethod
    def from_config(cls, cfg, initial_shape: np.ndarray | None = None) -> "ModalObserver":
        """Observer for a validated :class:`beamrig.config.Config` (Δt = ``time.dt``)."""
        o = cfg.observer
        return cls(eps=cfg.model.eps, nodes=cfg.nodes, dt=cfg.time.dt, modes=o.modes,
                   process_noise=o.process_noise,
                   noise=(o.noise.w0, o.noise.phi0, o.noise.W),
                   quantisation=(o.quantisation.w0, o.quantisation.phi0, o.quantisation.W),
                   initial_shape=initial_shape)

    @property
    def modes(self) -> int:
        """K, the number of modes in the filter."""
        return self.model.k

    @property
    def label(self) -> str:
        """``modal (K = 4)``, for start-up lines."""
        return f"{self.kind} (K = {self.modes})"

    @property
    def summary_keys(self) -> dict[str, object]:
        """What a run's summary says of this observer beyond ``observer_kind``: K."""
        return {"observer_modes": self.modes}

    def reset(self, initial_shape: np.ndarray | None = None) -> None:
        """Restart from ŵ = ``initial_shape`` (zeros if None) at rest; next call primes."""
        if initial_shape is None:
            shape = np.zeros(self.nodes)
        else:
            shape = np.asarray(initial_shape, dtype=float)
            if shape.shape != (self.nodes,):
                raise ConfigError(f"initial_shape: expected {self.nodes} nodes, got shape {shape.shape}")
            if not np.all(np.isfinite(shape)):
                raise ConfigError("initial_shape: must be finite")
        self._vec[self._init] = self.model.projection @ shape[:-1]
        self._grid[:] = shape
        self._vec[V_W_PREV] = self._vec[V_MEAS_W0] = self._vec[V_MEAS_WT0] = self._vec[V_PRIMED] = 0.0

    def step(self, w0: float, phi0: float, W: float, wt0: float = math.nan) -> None:
        """Take the measurements of the next sample and advance (see the module notes)."""
        modal_step_kernel(self._grid, self._dyn, self._map, self._vec, w0, phi0, W, wt0)

    @property
    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(grid, dyn, shape_map, vec) of :func:`.modal_step.modal_step_kernel`, for fused kernels."""
        return self._grid, self._dyn, self._map, self._vec

    @property
    def primed(self) -> bool:
        return self._vec[V_PRIMED] != 0.0

    @property
    def x(self) -> np.ndarray:
        return self._x

    @property
    def tip_velocity_measured(self) -> float:
        """w_t(0) at the current sample (passed, or the backward difference); reported only."""
        return float(self._vec[V_MEAS_WT0])

    def error_floor(self, sigmas: np.ndarray | None = None) -> np.ndarray:
        r"""Steady-state σ of the estimate's error ŵ − w at the nodes, from sensor noise alone.

        For an exact model the error e = x̂ − x obeys
        :math:`e_{k+1} = F e_k + h_0 v_k + h_1 v_{k+1} + L\nu_{k+1}` (F = (I − LC)A,
        h0, h1 the W columns of the step, ν the tip sensors' noise, v the encoder's);
        with (e_k, v_k) as state this is exact, and its covariance solves one discrete
        Lyapunov equation; ŵ_I − w_I = Φ_K e_q + d v.  ``sigmas`` (σ of w(0), φ(0), W)
        default to the design's.  Truncated modes and the plant scheme's dispersion
        come on top of this floor.
        """
        import scipy.linalg

        s = self.sigmas if sigmas is None else np.asarray(sigmas, dtype=float)
        n = self._dyn.shape[0]
        k = self.model.k
        f = np.zeros((n + 1, n + 1))
        f[:n, :n] = self._dyn[:, :n]
        f[:n, n] = self._dyn[:, n]  # h0 · v_k
        g = np.zeros((n + 1, 3))
        g[:n, 0] = self._dyn[:, n + 1]  # h1 · v_{k+1}
        g[n, 0] = 1.0
        g[:n, 1:] = self._dyn[:, n + 2:n + 4]  # L · ν
        noise = np.diag([s[2] ** 2, s[0] ** 2, s[1] ** 2])
        cov = scipy.linalg.solve_discrete_lyapunov(f, g @ noise @ g.T)
        out = np.column_stack([self.model.modes, np.zeros((self.nodes - 1, k)), self.model.static])
        shape_var = np.einsum("ij,jk,ik->i", out, cov, out)
        return np.sqrt(np.r_[shape_var, s[2] ** 2])


def build(cfg, initial_shape: np.ndarray | None, kernel: None = None) -> ModalObserver:
    """The observer factory of :data:`beamrig.observers.OBSERVER_KINDS` (no gain kernel)."""
    return ModalObserver.from_config(cfg, initial_shape=initial_shape)
