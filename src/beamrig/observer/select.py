r"""Which observer a run uses: ``observer.kind`` = ``backstepping``, ``modal`` or ``auto``.

``auto`` takes the backstepping observer when it is admissible — its kernel's
largest gain within ``observer.max_gain`` (gains grow like e^{1.9/√ε}: 0.5 at
ε = 1, ≈ 1e3 at ε ≈ 0.04, 1e283 at 4.3e-6) and its explicit step stable,
Δt ≤ Δx√ε — and the modal observer (:mod:`.modal`) otherwise.  The paper's
configs (ε = 1, Δt = 0.01 ≤ 0.025) therefore run the backstepping observer
exactly as before.  ``backstepping`` given explicitly keeps the refusals as errors.
"""

from __future__ import annotations


from ..errors import NumericsError
from ..stability import within_cfl
from .kernel import Kernel, solve_kernel
from .modal import ModalObserver
from .observer import Observer

KINDS: tuple[str, ...] = ("backstepping", "modal")


def resolve(cfg, *, cache_dir=None) -> tuple[str, Kernel | None]:
    """(kind, kernel): the observer ``cfg`` runs, and the backstepping kernel if that one.

    Raises
    ------
    ConfigError, NumericsError
        ``kind: backstepping`` with an inadmissible kernel or step (the kernel's
        ``observer.max_gain`` error, the observer's ``time.dt`` error).
    """
    o = cfg.observer
    if o.kind == "modal":
        return "modal", None
    if o.kind == "auto":
        if not within_cfl(cfg.time.dt, cfg.grid.dx, cfg.model.eps):
            return "modal", None
        try:
            kernel = solve_kernel(cfg.model.eps, cfg.grid.dx, o.kernel_method,
                                  max_gain=o.max_gain, cache_dir=cache_dir)
        except NumericsError:
            return "modal", None
        return "backstepping", kernel
    return "backstepping", solve_kernel(cfg.model.eps, cfg.grid.dx, o.kernel_method,
                                        max_gain=o.max_gain, cache_dir=cache_dir)


def observer_kind(cfg, *, cache_dir=None) -> str:
    """``backstepping`` or ``modal``: what :func:`make_observer` builds for ``cfg``."""
    return resolve(cfg, cache_dir=cache_dir)[0]


def make_observer(cfg, initial_shape=None, *, cache_dir=None) -> Observer | ModalObserver:
    """The observer of ``cfg`` (kind resolved as above) starting at ``initial_shape``."""
    kind, kernel = resolve(cfg, cache_dir=cache_dir)
    if kind == "modal":
        return ModalObserver.from_config(cfg, initial_shape=initial_shape)
    return Observer.from_config(cfg, initial_shape=initial_shape, kernel=kernel)
