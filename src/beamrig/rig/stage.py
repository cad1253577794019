"""Where the stage is: the position reference W_ref and the base speed.

A real stage powers up wherever it was left, not at encoder zero.  With
``rig.reference: at_enable`` the reference W_ref is the first encoder reading of the
arming cycles (the force still zero: where the stage rests when the run starts), fixed
when the drive reports ENABLED; with ``absolute`` it is 0 (the encoder's zero).  The law,
the observer's W input and the travel limit act on W − W_ref.  Not the mean over the
arming: the stage is not held while arming, and a beam released from a deflected shape
(the paper's scenario) moves it — the mean then put the rest position millimetres off
and the 50 Hz demo's ‖w‖ never settled about it.  The arming's peak-to-peak travel is
measured all the same (``rig.start_window_m``).

:class:`StageReference` is shared by the live loop and replay (:mod:`beamrig.replay.run`),
so both compute the same W − W_ref from the same samples.  It also measures the base
speed for ``rig.speed_limit_m_per_s``: the drive's own velocity where it reports one
(CiA 402 0x606C), else the backward difference of the fresh encoder samples.
"""

from __future__ import annotations

import math

__all__ = ["StageReference"]


class StageReference:
    """The reference W_ref of one run (see the module docstring).

    Parameters
    ----------
    mode : ``at_enable`` or ``absolute`` (``rig.reference``)
    rate_hz : the loop rate (the speed's backward difference spans whole periods)
    """

    def __init__(self, mode: str, rate_hz: float) -> None:
        self.mode = mode
        self._at_enable = mode == "at_enable"
        self.rate_hz = rate_hz
        self.reference_m = 0.0  #: W_ref [m]: the first arming sample, fixed at enable
        self.fixed = False  #: True once the drive is enabled (or the arming ended)
        self.samples = 0  #: fresh encoder samples taken while arming
        self.low_m = math.inf  #: lowest and highest arming sample
        self.high_m = -math.inf
        self._last_m = math.nan  #: the previous fresh sample, for the speed
        self._last_cycle = 0

    @property
    def span_m(self) -> float:
        """Peak-to-peak travel of the stage over the arming samples (0 before two)."""
        return self.high_m - self.low_m if self.samples > 1 else 0.0

    def arming_sample(self, base_m: float) -> None:
        """A fresh encoder sample while arming (the force is zero): the first is W_ref; all
        go into the span."""
        if self.fixed:
            return
        self.samples += 1
        if base_m < self.low_m:
            self.low_m = base_m
        if base_m > self.high_m:
            self.high_m = base_m
        if self._at_enable and self.samples == 1:
            self.reference_m = base_m

    def fix(self) -> float:
        """The arming is over: W_ref stays what it is now; returns it."""
        self.fixed = True
        return self.reference_m

    def speed(self, cycle: int, base_m: float, drive_mps: float) -> float:
        """|W_t| [m/s] after a fresh encoder sample ``base_m`` at ``cycle``: ``drive_mps`` when
        finite (the drive measures it), else the backward difference to the previous fresh
        sample (0 for the first)."""
        last, last_cycle = self._last_m, self._last_cycle
        self._last_m, self._last_cycle = base_m, cycle
        if drive_mps == drive_mps:  # not NaN
            return abs(drive_mps)
        if last != last or cycle <= last_cycle:
            return 0.0
        return abs(base_m - last) * self.rate_hz / (cycle - last_cycle)

    def describe(self) -> str:
        """One line for the REFERENCE event and the start report."""
        if not self._at_enable:
            return "W_ref = 0 m (rig.reference: absolute: the encoder's zero)"
        spread = f", spread {self.span_m * 1e3:.3f} mm" if self.samples > 1 else ""
        return (f"W_ref = {self.reference_m:+.6f} m (rig.reference: at_enable: the first of "
                f"{self.samples} arming samples{spread})")
