r"""The backstepping observer's gain kernel p(x, y), solved once and cached on disk.

The kernel solves (paper (28)–(30), b = 1/√ε, 0 ≤ y ≤ x ≤ 1)

.. math::

    p_{yy} = p_{xx} + b^2 p - b^3\sinh(b(x-y)) + b^3\int_y^x p(\xi,y)\sinh(b(x-\xi))\,d\xi,
    \qquad p(x,x) = \tfrac{b^2}{2}(x-1),\qquad p(1,y) = 0,

and the observer needs p(x, 0), p_y(x, 0) and p(0, 0) = −b²/2.  Two independent
second-order methods: ``march`` (:mod:`.kernel_march`, the paper's stencil (43))
and ``characteristics`` (:mod:`.kernel_characteristics`, integral equation by
successive approximation).

The gains grow roughly like e^{1.9 b} (max |p| ≈ 0.5 at ε = 1, 17 at 0.1, 520 at
0.04): an observer with huge gains amplifies sensor noise beyond use, so
:func:`solve_kernel` refuses kernels whose largest gain exceeds ``max_gain``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from ..errors import ConfigError, NumericsError
from . import kernel_cache
from .kernel_characteristics import characteristics
from .kernel_march import march

Method = Literal["march", "characteristics"]
METHODS: tuple[str, ...] = ("march", "characteristics")
DEFAULT_MAX_GAIN = 1.0e3


@dataclass(frozen=True)
class Kernel:
    """A solved kernel on the observer grid x_i = i·Δx (arrays are read-only).

    Attributes
    ----------
    x : ndarray, shape (N,)
        Nodes, tip (0) to base (1).
    p_x0, py_x0 : ndarray, shape (N,)
        p(x_i, 0) and p_y(x_i, 0), the observer's output-injection gains.
    p00 : float
        p(0, 0) = −b²/2, the tip gain of (26).
    p : ndarray, shape (N, N)
        The whole table p[i, j] = p(x_i, y_j) for j ≤ i; entries above the
        diagonal (outside the domain) are 0, so ``p`` is also the lower-triangular
        matrix of the Volterra operator before quadrature weights.
    gain : float
        max(max |p|, max |p_y(x, 0)|), the number checked against ``max_gain``.
    """

    x: np.ndarray
    p_x0: np.ndarray
    py_x0: np.ndarray
    p00: float
    p: np.ndarray
    method: str
    eps: float
    dx: float
    max_gain: float
    gain: float

    @property
    def nodes(self) -> int:
        return self.x.size


def nodes_for(dx: float) -> int:
    """Number of nodes N = 1/Δx + 1; 1/Δx must be an integer ≥ 4."""
    cells = 1.0 / dx if dx > 0 else math.inf
    if not math.isfinite(cells) or abs(cells - round(cells)) > 1e-9 * cells or round(cells) < 4:
        raise ConfigError(f"grid.dx: 1/dx must be an integer >= 4, got dx = {dx}")
    return round(cells) + 1


def solve_kernel(eps: float, dx: float, method: Method = "march", *,
                 max_gain: float = DEFAULT_MAX_GAIN, cache_dir: str | Path | None = None,
                 cache: bool = True) -> Kernel:
    """Solve (or load from the cache) the observer kernel for ε on the grid Δx.

    Parameters
    ----------
    eps : float
        Shear parameter ε > 0 (b = 1/√ε).
    dx : float
        Grid spacing; 1/Δx must be an integer ≥ 4.
    method : {"march", "characteristics"}
        Solver; both are second order and agree to O(Δx²).
    max_gain : float
        Refuse the kernel if max |p| or max |p_y(x, 0)| exceeds this
        (config ``observer.max_gain``).
    cache_dir : path, optional
        Cache directory; default :func:`.kernel_cache.default_dir`
        (``$BEAMRIG_CACHE_DIR`` or ``~/.cache/beamrig/kernels``).
    cache : bool
        False solves afresh and neither reads nor writes the cache.

    Raises
    ------
    ConfigError
        Bad ε, Δx, method or bound.
    NumericsError
        The gains exceed ``max_gain`` (or overflowed), or the successive
        approximation did not converge.
    """
    if not (isinstance(eps, (int, float)) and math.isfinite(eps) and eps > 0):
        raise ConfigError(f"model.eps: must be a finite number > 0, got {eps!r}")
    if method not in METHODS:
        raise ConfigError(f"observer.kernel_method: must be one of {', '.join(METHODS)}; got {method!r}")
    if not max_gain > 0:
        raise ConfigError(f"observer.max_gain: must be > 0, got {max_gain!r}")
    nodes = nodes_for(dx)
    eps = float(eps)
    if not cache:
        return _checked_kernel(_solve(eps, nodes, method), eps, nodes, method, float(max_gain))
    path = kernel_cache.entry_path(Path(cache_dir) if cache_dir else kernel_cache.default_dir(),
                                   eps, nodes, method)
    arrays = kernel_cache.load(path)
    if arrays is None:
        arrays = _solve(eps, nodes, method)
        if all(np.all(np.isfinite(a)) for a in arrays.values()):  # overflowed: refused below
            kernel_cache.store(path, arrays)
    return _checked_kernel(arrays, eps, nodes, method, float(max_gain))


def _solve(eps: float, nodes: int, method: str) -> dict[str, np.ndarray]:
    b = 1.0 / math.sqrt(eps)
    if method == "march":
        p, py0 = march(b, nodes)
    else:
        p, py0, sweeps = characteristics(b, nodes)
        if sweeps < 0 and np.all(np.isfinite(p)):
            raise NumericsError(
                f"observer kernel (characteristics, eps={eps:g}, N={nodes}): successive "
                "approximation did not converge; use observer.kernel_method=march")
    return {"p": p, "py_x0": py0}


def _checked_kernel(arrays: dict[str, np.ndarray], eps: float, nodes: int, method: str,
                    max_gain: float) -> Kernel:
    p, py0 = arrays["p"], arrays["py_x0"]
    gain_p, gain_py = float(np.max(np.abs(p))), float(np.max(np.abs(py0)))
    gain = max(gain_p, gain_py) if not math.isnan(gain_p + gain_py) else math.nan
    if not gain <= max_gain:  # NaN (overflow) is refused too
        raise NumericsError(
            f"observer kernel gain {gain:.4g} (max |p| = {gain_p:.4g}, max |p_y(x,0)| = "
            f"{gain_py:.4g}) at eps = {eps:g} exceeds observer.max_gain = {max_gain:g}; the "
            "gains grow like exp(1.9/sqrt(eps)) and amplify sensor noise as much: increase "
            "eps, or raise observer.max_gain if the measurements are that clean")
    x = np.linspace(0.0, 1.0, nodes)
    table = np.array(p)
    p_x0 = table[:, 0].copy()
    py_x0 = np.array(py0)
    for array in (x, table, p_x0, py_x0):
        array.flags.writeable = False
    return Kernel(x=x, p_x0=p_x0, py_x0=py_x0, p00=float(table[0, 0]), p=table, method=method,
                  eps=eps, dx=1.0 / (nodes - 1), max_gain=max_gain, gain=gain)
