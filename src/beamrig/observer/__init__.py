"""Observers: the backstepping observer (gain kernel p(x, y), solved once, cached; JIT step)
and the modal observer (Kalman filter on the first K modes, any ε).

Public API: :func:`solve_kernel` → :class:`Kernel`; :class:`Observer`;
:class:`ModalObserver`; :func:`make_observer` / :func:`observer_kind` (``observer.kind``).
"""

from .kernel import Kernel, solve_kernel
from .modal import ModalObserver
from .observer import Observer
from .select import make_observer, observer_kind

__all__ = ["Kernel", "ModalObserver", "Observer", "make_observer", "observer_kind", "solve_kernel"]
