"""Backstepping observer: gain kernel p(x, y) (solved once, cached) and the JIT observer step.

Public API: :func:`solve_kernel` → :class:`Kernel`; :class:`Observer`.
"""

from .kernel import Kernel, solve_kernel
from .observer import Observer

__all__ = ["Kernel", "Observer", "solve_kernel"]
