"""The observers beamrig can run, one table (``observer.kind``; as :mod:`beamrig.drives` for drives).

Each :class:`ObserverKind` names what the observer supplies, as ``"module:attribute"``
references imported only when that observer is used (so ``config.py`` and ``--help``
stay free of numba):

* ``observer``: the factory ``f(cfg, initial_shape, kernel)`` → the observer
  (``kernel``: the row's gain kernel, None for a kind without one);
* ``fused_step``: the numba kernel of one live cycle, observer step and law in one call
  (:class:`~beamrig.rig.control_step.ControlStep`, the live loop and replay), called as
  ``f(*observer.arrays, law, io, w0_m, phi0, base_m, wt0_mps, active)`` → U in N;
* ``gain_kernel``: ``f(cfg, cache_dir=None)`` → the gain kernel the observer is built on,
  raising NumericsError when it is inadmissible (the paper's figures 3–4 draw it); None:
  the kind has none;
* ``usable``: ``f(cfg)`` → whether ``observer.kind: auto`` may take it, checked before
  its gain kernel is solved (None: always);
* ``figure_label``: its name in the figures' legends, formatted with the config's
  ``observer`` block.

``observer.kind`` is ``auto`` or one of this table's keys; ``auto`` takes the first row,
in the table's order, that is usable and whose gain kernel is admissible.  A new observer
kind is one row here and its modules (docs/architecture.md, "A new observer kind").
Imports nothing of beamrig but :func:`beamrig.drives.load`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from .drives import load

__all__ = ["AUTO", "OBSERVER_KINDS", "OBSERVER_NAMES", "ObserverKind", "load", "observer_row"]

AUTO = "auto"  #: ``observer.kind``'s choice of the first admissible row


@dataclass(frozen=True)
class ObserverKind:
    """One row of :data:`OBSERVER_KINDS` (see the module docstring)."""

    name: str
    help: str
    observer: str
    fused_step: str
    figure_label: str
    gain_kernel: str | None = None
    usable: str | None = None

    def is_usable(self, cfg: Any) -> bool:
        """Whether ``auto`` may take this kind for ``cfg`` (before its kernel is solved)."""
        return self.usable is None or bool(load(self.usable)(cfg))

    def kernel_for(self, cfg: Any, cache_dir: Any = None) -> Any:
        """The gain kernel of ``cfg`` (NumericsError: inadmissible), None for a kind without one."""
        return None if self.gain_kernel is None else load(self.gain_kernel)(cfg, cache_dir=cache_dir)


OBSERVER_KINDS: dict[str, ObserverKind] = {
    "backstepping": ObserverKind(
        "backstepping", "the paper's kernel observer (explicit step, Δt ≤ Δx·√ε)",
        observer="beamrig.observer.observer:build",
        fused_step="beamrig.rig.control_step:backstepping_control_kernel",
        figure_label="{observer.variant}",
        gain_kernel="beamrig.observer.observer:gain_kernel",
        usable="beamrig.observer.observer:step_is_stable"),
    "modal": ObserverKind(
        "modal", "Kalman filter on the first observer.modes modes (any ε and Δt)",
        observer="beamrig.observer.modal:build",
        fused_step="beamrig.rig.control_step:modal_control_kernel",
        figure_label="modal"),
}
OBSERVER_NAMES: tuple[str, ...] = tuple(OBSERVER_KINDS)


def observer_row(name: str) -> ObserverKind:
    """The row of a resolved ``observer.kind`` (not ``auto``: see :mod:`beamrig.observer.select`)."""
    return OBSERVER_KINDS[name]
