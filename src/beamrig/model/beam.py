r"""Grid, initial data and the quantities every run reports.

Coordinates: x ∈ [0, 1], the free tip (sensors) at x = 0, the moving base
(actuator, encoder) at x = 1; w is the absolute displacement, W = w(1).
"""

from __future__ import annotations

import numpy as np

from ..config import Config

__all__ = ["initial_shape", "initial_velocity", "initial_rows", "grid_norm", "scaled_norm",
           "settling_time"]


def initial_shape(x: np.ndarray, amplitude: float) -> np.ndarray:
    r"""Paper (44): :math:`w(x,0) = A(1-x)^2\sin(1.6\pi(1-x))`."""
    return amplitude * (1.0 - x) ** 2 * np.sin(1.6 * np.pi * (1.0 - x))


def initial_velocity(cfg: Config, x: np.ndarray) -> np.ndarray:
    """Initial w_t: zero, or paper (45) read as w_t(x,0) = −A(1−x)² sin(1.6π(1−x))."""
    if cfg.initial.velocity == "paper_wt":
        return -initial_shape(x, cfg.initial.shape_amplitude)
    return np.zeros_like(x)


def initial_rows(cfg: Config, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The first two time rows of a three-level scheme (t = 0 and t = Δt).

    ``initial.velocity: zero`` starts both rows from the displacement, which is
    what reproduces the paper's 6.42 s; ``paper_wt`` adds Δt·w_t to the second.
    """
    first = initial_shape(x, cfg.initial.shape_amplitude)
    second = first + cfg.time.dt * initial_velocity(cfg, x)
    return first, second


def grid_norm(w: np.ndarray) -> np.ndarray:
    r"""Paper (46): :math:`\|w\|_2 = \sqrt{\sum_i w_i^2}` over all nodes (depends on Δx)."""
    return np.sqrt(np.sum(np.square(w), axis=-1))


def scaled_norm(w: np.ndarray, dx: float) -> np.ndarray:
    r""":math:`\sqrt{\Delta x}\,\|w\|_2`, the grid-independent L² norm."""
    return np.sqrt(dx) * grid_norm(w)


#: What every settling time beamrig prints means (console, report, README).
SETTLING_DEFINITION = "the last time the norm is above 2 % of its maximum"


def describe_settling(what: str, value: float | None, within_s: float | None = None) -> str:
    """``plant ‖w‖ settles (2 %) at 7.92 s`` or ``… not settled within 5 s``: a settling
    time in words, naming whose norm it is (the plant's ‖w‖ or the estimate's ‖ŵ‖)."""
    if value is None or not np.isfinite(value):
        return f"{what} not settled" + ("" if within_s is None else f" within {within_s:.3g} s")
    return f"{what} settles (2 %) at {value:.3g} s"


def settling_time(t: np.ndarray, norm: np.ndarray, fraction: float = 0.02) -> float:
    """Paper's definition: the last time the norm is above ``fraction`` of its maximum.

    Returns 0.0 if the norm never exceeds the threshold after the start and
    ``nan`` if it is still above it at the end (the run did not settle).
    """
    above = np.nonzero(norm > fraction * np.max(norm))[0]
    if above.size == 0:
        return 0.0
    if above[-1] == norm.size - 1:
        return float("nan")
    return float(t[above[-1]])
