"""Lockstep time: SYNC cycles, and bus silence beyond a stall limit, not the host's clock.

A lockstep run (a simulated plant stepping one period per SYNC, a controller waiting for
each cycle's replies) is a simulation on a general-purpose OS: either process may be
descheduled for tens of milliseconds (hundreds in a QEMU guest on a loaded host).  On
the wall clock such a stall looks like a dead peer and trips the 20 ms watchdogs; in
lockstep it is only a pause of the simulation.  So in lockstep:

* the plant's drive (:class:`beamrig.protocol.drive.DriveStateMachine`) is fed the time
  of :class:`SyncClock`: each usable SYNC advances it by the period it carries, and it
  stands still between SYNCs — its timeouts count cycles;
* a SYNC-less bus is a stalled controller for up to :data:`LOCKSTEP_STALL_S` of wall time;
  beyond that the clock runs with the wall clock, so a dead controller still faults the
  drive, after ``LOCKSTEP_STALL_S`` + the timeout (0.06 s at 50 Hz);
* the controller (``rig.lockstep``) waits for a cycle's replies up to the same limit
  (:meth:`beamrig.rig.intake.Intake.collect`).

Realtime mode (the bench rig, ``tools/bench``) keeps the wall clock: there a stall *is*
a fault.
"""

from __future__ import annotations

__all__ = ["LOCKSTEP_STALL_S", "SyncClock"]

#: Longest host stall a lockstep run rides through: 2 s, ≈ 30× the stalls measured on the
#: loaded 2-core host (2–70 ms) and ≈ 5× those in the QEMU guest of the SocketCAN suite.
LOCKSTEP_STALL_S = 2.0


class SyncClock:
    """Time in seconds: the sum of the SYNC periods seen, plus silence beyond the limit.

    Parameters
    ----------
    stall_s : float
        Wall time without a SYNC that is still a stall, not silence.

    Notes
    -----
    With SYNCs at wall times s_1 < s_2 < … carrying periods T_k, the clock reads

    .. math:: c(t) = \\sum_{k \\le n} (T_k + e_k) + e(t), \\quad
              e_k = \\max(0, s_k - s_{k-1} - L), \\quad e(t) = \\max(0, t - s_n - L)

    for s_n ≤ t < s_{n+1} (c = 0 before the second SYNC; L the stall limit): monotonic,
    constant between SYNCs that come within L, and the wall clock's rate in a silence
    longer than L.
    """

    def __init__(self, stall_s: float = LOCKSTEP_STALL_S) -> None:
        self.stall_s = stall_s
        self._t = 0.0  #: clock time of the last SYNC
        self._last_sync: float | None = None  #: wall time of the last SYNC

    def _silence(self, wall_s: float) -> float:
        if self._last_sync is None:
            return 0.0
        return max(0.0, wall_s - self._last_sync - self.stall_s)

    def sync(self, wall_s: float, period_s: float) -> float:
        """A usable SYNC at ``wall_s`` carrying ``period_s``; returns the clock time."""
        if self._last_sync is not None:
            self._t += period_s + self._silence(wall_s)
        self._last_sync = wall_s
        return self._t

    def now(self, wall_s: float) -> float:
        """The clock time at wall time ``wall_s`` (≥ the last SYNC's)."""
        return self._t + self._silence(wall_s)
