"""The stage drives beamrig can run, one table (``rig.drive``; python-can's ``BACKENDS`` is the model).

Each :class:`DriveKind` names what the drive supplies, as ``"module:attribute"``
references imported only when that drive is used (so ``config.py`` and ``--help`` stay
free of canopen and numba):

* ``backend``: the controller's drive seam (:class:`~beamrig.rig.drive_backend.DriveBackend`);
* ``controller_filters`` / ``plant_filters``: ``f(cfg)`` → the extra receive filters of
  the controller's and the simulated plant's bus for the drive's own frames (None: none);
* ``plant_drive``: the simulated drive of the plant node, ``f(node)`` →
  :class:`~beamrig.rig.plant_drive.PlantDrive` (``beamrig plant``, ``demo``);
* ``master_ids``: ``f(cfg)`` → the drive's frames only a master sends (a second
  master's show up there; None: the native FORCE_COMMAND and DRIVE_CONTROL);
* ``config_block``: the ``rig.`` block its settings live in (None: none);
* ``applies``: when the drive applies a command, for the start report (None: as
  ``drive.apply`` says, the native drive's setting).

``rig.drive``'s choices (config and ``--drive``) are this table's keys.  A new drive is
one entry here and its package (see docs/architecture.md, "A new drive backend").
Imports nothing of beamrig.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Any

__all__ = ["DRIVE_KINDS", "DRIVE_NAMES", "DriveKind", "drive_kind", "load"]


@dataclass(frozen=True)
class DriveKind:
    """One row of :data:`DRIVE_KINDS` (see the module docstring)."""

    name: str
    help: str  #: for ``--drive``'s help
    backend: str
    plant_drive: str
    controller_filters: str | None = None
    plant_filters: str | None = None
    master_ids: str | None = None
    config_block: str | None = None
    applies: str | None = None

    @property
    def needs_every_id(self) -> bool:
        """The drive's frames are beyond beamrig's table: a shared virtual bus must pass every ID."""
        return self.controller_filters is not None


DRIVE_KINDS: dict[str, DriveKind] = {
    "beamrig": DriveKind(
        "beamrig", "native frames (firmware-protocol/PROTOCOL.md)",
        backend="beamrig.rig.drive_backend:BeamrigDrive",
        plant_drive="beamrig.rig.native_drive:NativePlantDrive"),
    "cia402": DriveKind(
        "cia402", "CANopen CiA 402, cyclic synchronous torque",
        backend="beamrig.cia402.drive:Cia402Drive",
        plant_drive="beamrig.cia402.plant:Cia402PlantDrive",
        controller_filters="beamrig.cia402.drive:cia402_filters",
        plant_filters="beamrig.cia402.plant:plant_filters",
        master_ids="beamrig.cia402.drive:master_ids",
        config_block="rig.cia402",
        applies="synchronous (CiA 402: RPDO1 acts at the next SYNC; drive.apply is the native drive's)"),
}
DRIVE_NAMES: tuple[str, ...] = tuple(DRIVE_KINDS)


def drive_kind(name: str) -> DriveKind:
    """The row of ``rig.drive`` ``name`` (config validation guarantees it exists)."""
    return DRIVE_KINDS[name]


def load(reference: str) -> Any:
    """``"package.module:attribute"`` → the attribute (imported now)."""
    module, _, attribute = reference.partition(":")
    return getattr(importlib.import_module(module), attribute)
