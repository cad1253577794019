"""The seam between the simulated plant node and the stage drive it simulates.

:class:`~beamrig.rig.plant_node.PlantNode` owns the beam model, the tip sensor, beamrig's
SYNC, the node guard and the run; the stage drive — beamrig's native drive
(:class:`~beamrig.rig.native_drive.NativePlantDrive`) or the simulated CiA 402 drive
(:class:`~beamrig.cia402.plant.Cia402PlantDrive`) — owns everything of the stage: its
frames, its state, the force it applies, its faults and how it reports them.  The node
holds one :class:`PlantDrive`, built by the ``plant_drive`` factory of the ``rig.drive``
row in :data:`beamrig.drives.DRIVE_KINDS`, and the drive reaches back only through
:class:`PlantHost`.  A new drive is a new class of this Protocol, never a node subclass.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

from ..config import Config
from ..protocol import frames as F
from ..protocol.e2e import FrameStatus

__all__ = ["PlantDrive", "PlantHost"]


@runtime_checkable
class PlantHost(Protocol):
    """What a plant-side drive may ask of its node (all of it public on PlantNode)."""

    mode: str  #: ``lockstep`` or ``realtime``
    cfg: Config  #: the node's config (at the model's period)

    def send(self, can_id: int, data: bytes) -> bool:
        """Send one frame (counted, through the node's fault injection)."""
        ...

    def event(self, level: str, name: str, message: str) -> object:
        """Record an event of the node."""
        ...

    def drive_time(self, wall_s: float, sync_period_s: float = 0.0) -> float:
        """The drive's clock at ``wall_s``; a SYNC of period ``sync_period_s`` advances it."""
        ...

    def accepts_period(self, period_us: int) -> bool:
        """Lockstep: whether the model steps at ``period_us`` (adopting it before the first step);
        False after raising ``PERIOD_MISMATCH`` on the drive."""
        ...

    def step_model(self) -> None:
        """One model period with the drive's applied force."""
        ...

    def stage_si(self) -> tuple[float, float]:
        """The stage's position [m] and velocity [m/s] now."""
        ...

    def check_travel(self) -> None:
        """Fault the drive if the stage is beyond its travel limit; then :meth:`PlantDrive.flush`."""
        ...

    def count_command(self, ok: bool) -> None:
        """One force command the drive received (``commands_ok`` / ``commands_bad``)."""
        ...


@runtime_checkable
class PlantDrive(Protocol):
    """The stage drive a :class:`~beamrig.rig.plant_node.PlantNode` simulates.

    The node decodes beamrig's frames (its tip sensor speaks that protocol) and hands the
    drive the ones addressed to it; frames of the drive's own protocol (:attr:`own_ids`)
    reach it raw.
    """

    own_ids: frozenset[int]  #: CAN IDs of the drive's own protocol, handed to :meth:`on_raw`

    @property
    def state(self) -> F.DriveState:
        """The drive's state in beamrig's terms (only ENABLED applies force)."""
        ...

    @property
    def fault(self) -> F.FaultCode:
        """The fault it is in (or was last; NONE: none)."""
        ...

    @property
    def force_n(self) -> float:
        """The force it applies now [N]."""
        ...

    def on_frame(self, kind: F.FrameKind, values: Any, status: FrameStatus, now: float) -> None:
        """A beamrig frame for the drive other than SYNC (ESTOP whatever its status; FORCE_COMMAND
        with its status; usable DRIVE_CONTROL and controller HEARTBEAT); ``now``: drive time."""

    def on_raw(self, can_id: int, data: bytes, wall_s: float) -> None:
        """A frame of :attr:`own_ids` at wall time ``wall_s``."""

    def on_sync(self, wall_s: float, cycle: int, period_us: int) -> bool:
        """beamrig's SYNC (usable, of the followed master), before the tip sensor samples;
        False: the model is not on the SYNC's clock (lockstep period refused): no measurements."""
        ...

    def sync_reply(self, cycle: int, encoder: tuple[float, float] | None) -> None:
        """What the drive sends in beamrig frames after the tip sensor's reply to SYNC ``cycle``;
        ``encoder``: the measured stage (position m, velocity m/s), None when not measured."""

    def heartbeat(self) -> None:
        """The node's heartbeat time has come (the drive sends its own if it is beamrig's)."""

    def poll(self, now: float) -> None:
        """Timeouts and the drive's own periodic work, at drive time ``now``; at least once a cycle."""

    def raise_fault(self, fault: F.FaultCode, detail: int = 0) -> None:
        """A local fault (travel limit, second master, period mismatch, internal error): into
        FAULT unless there already, zero force either way."""

    def flush(self) -> None:
        """Report on the bus and as node events what the drive raised since the last flush."""

    def disable(self) -> None:
        """The node stops serving: an enabled drive is disabled (zero force), as at power-off."""

    def summary(self) -> dict[str, Any]:
        """Summary keys of this drive beyond ``drive_state`` and ``drive_fault``."""
        ...
