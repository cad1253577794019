r"""Which observer a run uses: ``observer.kind`` = ``auto`` or a row of :data:`beamrig.observers.OBSERVER_KINDS`.

``auto`` takes the first row, in the table's order, that is usable at the config's step
and whose gain kernel (if it has one) is admissible: the backstepping observer when its
kernel's largest gain is within ``observer.max_gain`` (gains grow like e^{1.9/√ε}: 0.5
at ε = 1, ≈ 1e3 at ε ≈ 0.04, 1e283 at 4.3e-6) and its explicit step stable, Δt ≤ Δx√ε —
and the modal observer (:mod:`.modal`) otherwise.  The paper's configs (ε = 1, Δt = 0.01
≤ 0.025) therefore run the backstepping observer exactly as before.  A kind given
explicitly keeps the refusals as errors.
"""

from __future__ import annotations

from ..errors import NumericsError
from ..observers import AUTO, OBSERVER_KINDS, load, observer_row
from .kernel import Kernel
from .modal import ModalObserver
from .observer import Observer

__all__ = ["make_observer", "observer_kind", "resolve"]


def resolve(cfg, *, cache_dir=None) -> tuple[str, Kernel | None]:
    """(kind, kernel): the observer ``cfg`` runs, and its gain kernel if it has one.

    Raises
    ------
    ConfigError, NumericsError
        An explicit kind whose gain kernel is inadmissible (the kernel's
        ``observer.max_gain`` error); its step's refusal comes when it is built.
    """
    if cfg.observer.kind != AUTO:
        row = observer_row(cfg.observer.kind)
        return row.name, row.kernel_for(cfg, cache_dir)
    for row in OBSERVER_KINDS.values():
        if not row.is_usable(cfg):
            continue
        try:
            return row.name, row.kernel_for(cfg, cache_dir)
        except NumericsError:
            continue
    raise NumericsError("observer.kind: auto found no admissible observer kind")  # the table ends in one


def observer_kind(cfg, *, cache_dir=None) -> str:
    """A row of the table: what :func:`make_observer` builds for ``cfg``."""
    return resolve(cfg, cache_dir=cache_dir)[0]


def make_observer(cfg, initial_shape=None, *, cache_dir=None) -> Observer | ModalObserver:
    """The observer of ``cfg`` (kind resolved as above) starting at ``initial_shape``."""
    kind, kernel = resolve(cfg, cache_dir=cache_dir)
    return load(observer_row(kind).observer)(cfg, initial_shape, kernel)
