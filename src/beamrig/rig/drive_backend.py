"""The controller's drive seam: beamrig's native drive frames or a CiA 402 drive.

:class:`~beamrig.rig.controller.ControllerNode` talks to the stage drive only through a
backend (``rig.drive``):

* start-up configuration (:meth:`start`; CiA 402: SDO, may block — before the loop);
* per-cycle dispatch of the backend's received frames (:meth:`dispatch`, returning which
  of the cycle's frames they completed: ``STATUS``, and ``BASE`` when the drive supplies
  W, as a CiA 402 drive does from 0x6064);
* :meth:`sync` at the start of each cycle (CANopen SYNC 0x080), :meth:`command` with the
  force, :meth:`request` for ENABLE / DISABLE, :meth:`safe_stop` from the loop's guard;
* the supervised state: :attr:`state` (a :class:`~beamrig.protocol.frames.DriveState`),
  :attr:`fault`, :attr:`armed`, and :attr:`base_m`, :attr:`base_mps`.

:class:`BeamrigDrive` is the native protocol (PROTOCOL.md §3–7: its DRIVE_STATUS and
BASE_ENCODER stay on the controller's E2E-checked decoder path); a CiA 402 drive in
cyclic synchronous torque mode is :class:`beamrig.cia402.drive.Cia402Drive`.  Which
backend a run uses is ``beamrig/drives.py``'s table, so this module imports no backend
package.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import Protocol

import can
from can.typechecking import CanFilter

from ..config import Config
from ..drives import drive_kind, load
from ..protocol import frames as F
from ..protocol.codec import Encoder
from ..units import Scaling
from .events import EventName
from .intake import BASE, STATUS, Counters
from .summary import DriveSummary

__all__ = ["BeamrigDrive", "DriveBackend", "DriveHost", "drive_filters", "make_drive", "master_ids",
           "STATUS", "BASE"]


class DriveHost(Protocol):
    """What a drive backend may ask of its controller (all of it public on
    :class:`~beamrig.rig.controller.ControllerNode`)."""

    cfg: Config  #: the run's config (at the loop's rate)
    bus: can.BusABC  #: the controller's bus (a CiA 402 master's SDO start-up uses it)
    encoder: Encoder  #: the controller's own frames
    scale: Scaling  #: the run's SI ↔ model scaling
    counters: Counters  #: the cycle's frame counts (a backend counts its bad frames)
    rate_hz: float
    period_us: int

    @property
    def stop_requested(self) -> bool:
        """A stop was asked for (Ctrl-C): a start-up that waits on the drive (homing) polls it."""
        ...

    def send(self, can_id: int, data: bytes) -> bool:
        """Send one frame (counted and reported on failure, never raised)."""
        ...

    def event(self, level: str, name: str | EventName, message: str) -> object:
        """Record an event of the run."""
        ...


class DriveBackend(ABC):
    """The interface (and the native defaults) of a drive backend: a backend implements
    :meth:`command` and :meth:`request` at least (an abstract base: one that does not
    cannot be built)."""

    ids: frozenset[int] = frozenset()  #: frames :meth:`dispatch` takes (beyond the native table)
    #: frames only the master sends to the drive (beyond beamrig's SYNC): one it did not
    #: send is a second master's (rig/masters.py)
    master_ids: frozenset[int] = frozenset((F.FORCE_COMMAND.can_id, F.DRIVE_CONTROL.can_id))
    state: F.DriveState | None = None  #: None: nothing heard yet
    fault: F.FaultCode = F.FaultCode.NONE
    armed: bool = False
    base_m: float = 0.0
    base_mps: float = math.nan

    def __init__(self, node: DriveHost) -> None:
        self.node = node

    def start(self) -> list[str]:
        """Configure the drive before the loop; return report lines."""
        return []

    def dispatch(self, can_id: int, data: bytes | bytearray, timestamp: float) -> int:
        return 0

    def sync(self, cycle: int) -> None:
        """Start of a cycle, before beamrig's SYNC."""
        return None  # a hook: the native drive has no SYNC of its own

    def heartbeat(self) -> None:
        """The controller's heartbeat (every HEARTBEAT_PERIOD_S): beamrig's own, 3 bytes
        (NMT state, protocol version, counter: PROTOCOL.md §4), which the native drive consumes."""
        encoder = self.node.encoder
        self.node.send(encoder.heartbeat_id, encoder.encode_heartbeat(F.NmtState.OPERATIONAL))

    @abstractmethod
    def command(self, force_n: float, cycle: int) -> None:
        """Send the cycle's force (N)."""

    @abstractmethod
    def request(self, request: F.DriveRequest) -> None:
        """ENABLE or DISABLE (the drive confirms with its state)."""

    def safe_stop(self, cycle: int) -> None:
        """Zero force and disable, each send on its own (the loop's guard calls this)."""
        actions: tuple[Callable[[], None], ...] = (lambda: self.command(0.0, cycle),
                                                   lambda: self.request(F.DriveRequest.DISABLE))
        for action in actions:
            try:
                action()
            except Exception:  # noqa: BLE001 - keep trying the other frame
                pass

    def estop(self, reason: F.FaultCode) -> bool:
        """beamrig's ESTOP frame (PROTOCOL.md §4: every node stops on its ID alone, the
        simulated CiA 402 drive too), for a drive the loop cannot stop by disabling it;
        False: the send failed."""
        return self.node.send(F.ESTOP.can_id, self.node.encoder.encode_estop(reason))

    def fault_detail(self) -> str:
        """More on the drive's fault for the stop message ("" when there is nothing more)."""
        return ""

    def finish(self) -> None:
        """After the last cycle (the drive is stopped): leave the drive tidy; never raises."""
        return None  # a hook: nothing to tidy for the native drive

    def summary(self) -> DriveSummary:
        return DriveSummary()

    def close(self) -> None:
        """Release what :meth:`start` opened."""
        return None  # a hook: the native drive opens nothing


class BeamrigDrive(DriveBackend):
    """The native drive: FORCE_COMMAND and DRIVE_CONTROL out (its status: the controller's decoder)."""

    def __init__(self, node: DriveHost, clear_fault: bool = False) -> None:
        super().__init__(node)
        self.clear_fault = clear_fault
        self._encoder = node.encoder

    def start(self) -> list[str]:
        if not self.clear_fault:
            return []
        # acted on only in FAULT and once the cause is gone (PROTOCOL.md §7); a person asked
        self.node.send(F.DRIVE_CONTROL.can_id, self._encoder.encode_drive_control(F.DriveRequest.CLEAR_FAULT))
        return ["CLEAR_FAULT sent (--clear-fault)"]

    def command(self, force_n: float, cycle: int) -> None:
        self.node.send(F.FORCE_COMMAND.can_id, self._encoder.encode_force_command(force_n, cycle))

    def request(self, request: F.DriveRequest) -> None:
        self.node.send(F.DRIVE_CONTROL.can_id, self._encoder.encode_drive_control(request))


def make_drive(node: DriveHost, clear_fault: bool = False) -> DriveBackend:
    """The backend ``rig.drive`` names (``beamrig/drives.py``'s table), for controller ``node``."""
    backend: DriveBackend = load(drive_kind(node.cfg.rig.drive).backend)(node, clear_fault)
    return backend


def master_ids(cfg: Config) -> frozenset[int]:
    """The IDs only a master sends (beamrig's SYNC and the drive's command frames): a
    controller receives them to see a second master's."""
    reference = drive_kind(cfg.rig.drive).master_ids
    drive_ids = DriveBackend.master_ids if reference is None else load(reference)(cfg)
    return frozenset((F.SYNC.can_id,)) | drive_ids


def drive_filters(cfg: Config) -> list[CanFilter]:
    """Bus receive filters for the drive backend's own frames (none for the native drive)."""
    reference = drive_kind(cfg.rig.drive).controller_filters
    return [] if reference is None else list(load(reference)(cfg))
