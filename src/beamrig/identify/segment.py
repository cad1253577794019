r"""Where the free decay is: the release, and what a segment holds that a free decay does not.

A free decay starts when the last external force stops: the release of a held tip, or the
end of a tap's contact.  Either way the tip then swings through its rest position for the
first time within a quarter period, and it never again comes as far from rest as it was at
release (a free beam only loses energy; the static shape of a held tip projects on every
mode with the same sign at the tip, so the modal sum after release stays below the held
deflection).  So, on r = w(0) − W about its rest (the median of the record's last quarter):

* the first swing through rest after the largest excursion is found;
* the start is the last sample before that swing within ``RELEASE_DROP`` of the largest
  excursion: on a held tip the end of the plateau (the first ~2 % of a period after the
  release), after a tap the crest of the first swing (the contact is over by then).

Inside a segment (chosen so, or by ``--start``/``--end``) three things are looked for and
reported: a **plateau** (the tip still or slowly moving away from rest for at least half a
period of the lowest mode: a hand on the beam), a **second tap** (the envelope, the largest
excursion per period, rising by ``TAP_RISE`` over its smallest value so far) and a
**clipped sensor** (three or more samples at the record's extreme value).  The chosen
segment avoids them (it ends before a second tap, starts after the last clipped sample);
a segment with no oscillation above the noise, or one that grows, is not a free decay and
is an error naming what was found.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import BeamrigError
from .era import noise_of

RELEASE_DROP = 0.1  #: the start is the last sample this close (relative) to the largest excursion
TAP_RISE = 1.5  #: an envelope this many times its smallest value so far is a second tap
CLIP_RUN = 3  #: this many samples at the record's extreme value are a clipped sensor
NOISE_FACTOR = 8.0  #: a plateau's range and an oscillation's threshold, in noise σ
SETTLE_SAMPLES = 2  #: samples after the chosen start (a finger's last contact)


class NotAFreeDecay(BeamrigError):
    """The segment holds no free decay; the message names what it holds."""


@dataclass(frozen=True)
class Finding:
    kind: str  #: "plateau", "second tap" or "clipped"
    start_s: float
    end_s: float
    detail: str

    def text(self) -> str:
        return f"{self.kind} at {self.start_s:.3f}–{self.end_s:.3f} s ({self.detail})"


@dataclass(frozen=True)
class Segment:
    """Samples [start, end) of the running records, t from the first of them."""

    start: int
    end: int
    start_s: float
    end_s: float
    why: str
    found: tuple[Finding, ...] = field(default=())  #: inside the segment (a chosen one: a warning)
    avoided: tuple[Finding, ...] = field(default=())  #: outside it, why the segment stops there

    def summary(self) -> dict[str, Any]:
        return {"start": self.start_s, "end": self.end_s, "why": self.why,
                "found": [f.text() for f in self.found], "avoided": [f.text() for f in self.avoided]}


class _Signal:
    """The tip signal of one record, its rest, noise and lowest half period."""

    def __init__(self, rel: np.ndarray, raw: list[np.ndarray], dt: float):
        self.rel, self.raw, self.dt = rel, raw, dt
        n = rel.size
        self.rest = float(np.median(rel[3 * n // 4:]))
        self.x = rel - self.rest
        self.sigma = max(noise_of(rel), 1e-300)
        self.mag = np.abs(self.x)

    def t(self, k: int) -> float:
        return k * self.dt

    def crossing(self, k: int) -> int | None:
        """The first sample after ``k`` on the other side of rest (beyond the noise)."""
        side = np.sign(self.x[k])
        far = NOISE_FACTOR * self.sigma
        other = np.nonzero((np.sign(self.x[k:]) == -side) & (self.mag[k:] > far))[0]
        return None if other.size == 0 else k + int(other[0])

    def half_period(self, k: int) -> int:
        """Samples between the first two swings through rest after ``k`` (≈ half the lowest period)."""
        a = self.crossing(k)
        b = None if a is None else self.crossing(a)
        return max(8, (b - a) if b is not None else 8)


def choose(rel: np.ndarray, raw: list[np.ndarray], dt: float, *, first: int = 0,
           start_s: float | None = None, end_s: float | None = None,
           context: str = "") -> Segment:
    """The free decay of ``rel`` (w(0) − W) from ``first`` on, or the one a person chose.

    ``raw``: the sensor channels as read (w(0), φ(0)), where clipping shows.
    """
    sig = _Signal(rel, raw, dt)
    n = rel.size
    chosen = start_s is not None or end_s is not None
    lo = first if start_s is None else _index(start_s, dt, n, "--start")
    hi = n if end_s is None else _index(end_s, dt, n, "--end") + 1
    if hi - lo < 2:
        raise BeamrigError(f"--start/--end: the segment {lo * dt:.3f}–{hi * dt:.3f} s is empty")
    if chosen and start_s is not None:
        why = f"--start {start_s:g} s" + (f", --end {end_s:g} s" if end_s is not None else ", to the end")
        seg = Segment(lo, hi, lo * dt, (hi - 1) * dt, why)
        return _checked(sig, seg, chosen=True, context=context)
    start, why = _release(sig, lo, hi, context)
    avoided = []
    clips = _clipped(sig, lo, hi)
    if clips:
        avoided += clips
        after = round(clips[-1].end_s / dt) + 1 + SETTLE_SAMPLES
        if after > start:
            start = after
            why += f"; after the last clipped sample ({clips[-1].end_s:.3f} s)"
    half = sig.half_period(start) if start < n else 8
    taps = _second_taps(sig, start, hi, half)
    if taps:
        avoided.append(taps[0])
        hi = round(taps[0].start_s / dt)
        why += f"; ends before a second tap at {taps[0].start_s:.3f} s"
    if end_s is not None:
        why += f"; --end {end_s:g} s"
    seg = Segment(start, hi, start * dt, (hi - 1) * dt, why, avoided=tuple(avoided))
    return _checked(sig, seg, chosen=False, context=context)


def _index(s: float, dt: float, n: int, flag: str) -> int:
    k = round(s / dt) if math.isfinite(s) else -1
    if not 0 <= k < n:
        raise BeamrigError(f"{flag} {s:g} s: outside the record (0–{(n - 1) * dt:.3f} s of RUNNING cycles)")
    return k


def _release(sig: _Signal, lo: int, hi: int, context: str) -> tuple[int, str]:
    _held_to_the_end(sig, lo, hi, context)
    mag = sig.mag[lo:hi]
    peak_at = lo + int(np.argmax(mag))
    peak = float(sig.mag[peak_at])
    if peak <= NOISE_FACTOR * sig.sigma:
        raise NotAFreeDecay(f"{context}no free decay: |w(0) − W| stays within the sensor noise "
                            f"(largest {peak * 1e3:.3g} mm, noise σ {sig.sigma * 1e6:.2g} µm): no tap?")
    cross = sig.crossing(peak_at)
    if cross is None or cross >= hi:
        raise NotAFreeDecay(f"{context}no free decay: the tip goes {peak * 1e3:.3g} mm from rest at "
                            f"{peak_at * sig.dt:.3f} s and never swings back through rest (held to the end?)")
    near = np.nonzero(sig.mag[peak_at:cross] >= (1 - RELEASE_DROP) * peak)[0]
    start = peak_at + int(near[-1])
    # how long it was held there: the run of samples near the largest excursion before the start
    held = start
    while held > lo and sig.mag[held - 1] >= (1 - 2 * RELEASE_DROP) * peak and sig.x[held - 1] * sig.x[start] > 0:
        held -= 1
    held_s = (start - held) * sig.dt
    quarter = sig.half_period(start) / 2
    if start - held > quarter:
        why = (f"released at {start * sig.dt:.3f} s from a deflection of {peak * 1e3:.3g} mm "
               f"held {held_s:.3g} s")
    elif start == lo:
        why = f"in motion from {lo * sig.dt:.3f} s (the largest excursion there)"
    else:
        why = (f"the crest of the first swing ({peak * 1e3:.3g} mm) at {start * sig.dt:.3f} s, "
               f"after a tap")
    return min(start + SETTLE_SAMPLES, hi), why


def _held_to_the_end(sig: _Signal, lo: int, hi: int, context: str) -> None:
    """A record that starts at rest and ends still but elsewhere: the tip is held at the end
    (the "rest" there is the hand's), or the sensor's zero moved."""
    n = min(max(20, (hi - lo) // 20), round(0.2 / sig.dt))
    head = sig.x[lo:lo + n]
    band = max(NOISE_FACTOR * sig.sigma, 0.01 * float(np.max(sig.mag[lo:hi])))
    if head.size == n and np.ptp(head) <= 2 * band and abs(float(np.median(head))) > 3 * band:
        raise NotAFreeDecay(f"{context}no free decay: the tip is still at {-np.median(head) * 1e3:+.3g} mm "
                            f"from where it ends, at the start and at the end: held to the end "
                            f"(no release), or the sensor's zero moved")


def _plateaus(sig: _Signal, lo: int, hi: int, window: int) -> list[Finding]:
    """Runs of ≥ ``window`` samples whose range is within the noise band, away from rest."""
    x = sig.x[lo:hi]
    if x.size < window:
        return []
    from numpy.lib.stride_tricks import sliding_window_view

    win = sliding_window_view(x, window)
    band = max(NOISE_FACTOR * sig.sigma, 0.01 * float(np.max(np.abs(x))))
    flat = (win.max(axis=1) - win.min(axis=1) <= 2 * band) & (np.abs(np.median(win, axis=1)) > 3 * band)
    out = []
    for a, b in _runs(flat):
        level = float(np.median(x[a:b + window]))
        out.append(Finding("plateau", (lo + a) * sig.dt, (lo + b + window - 1) * sig.dt,
                           f"held at {level * 1e3:+.3g} mm from rest"))
    return out


def _second_taps(sig: _Signal, lo: int, hi: int, half: int) -> list[Finding]:
    """Blocks of one lowest period whose largest excursion rises ``TAP_RISE``× over the smallest before."""
    block = 2 * half
    count = (hi - lo) // block
    if count < 2:
        return []
    env = sig.mag[lo:lo + count * block].reshape(count, block).max(axis=1)
    floor = np.minimum.accumulate(env)
    rise = np.nonzero(env[1:] > TAP_RISE * floor[:-1] + NOISE_FACTOR * sig.sigma)[0]
    out = []
    for b in rise[:1] + 1:  # the tap is in block b or, early in its motion, at the end of b − 1
        a = lo + (b - 1) * block
        out.append(Finding("second tap", a * sig.dt, (a + 2 * block - 1) * sig.dt,
                           f"the envelope {env[b] * 1e3:.3g} mm after {floor[b - 1] * 1e3:.3g} mm"))
    return out


def _clipped(sig: _Signal, lo: int, hi: int) -> list[Finding]:
    out = []
    for name, channel in zip(("w(0)", "φ(0)"), sig.raw):
        seg = channel[lo:hi]
        if seg.size == 0:
            continue
        span = float(seg.max() - seg.min())
        for value, label in ((float(channel.max()), "largest"), (float(channel.min()), "smallest")):
            at = np.nonzero(np.abs(seg - value) <= 1e-9 * span)[0]
            if at.size >= CLIP_RUN:
                out.append(Finding("clipped", (lo + at[0]) * sig.dt, (lo + at[-1]) * sig.dt,
                                   f"{name} at its {label} value {value:.6g} in {at.size} samples"))
    return sorted(out, key=lambda f: f.end_s)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) index of each run of True."""
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0] - 1))


def _checked(sig: _Signal, seg: Segment, *, chosen: bool, context: str) -> Segment:
    """Findings inside ``seg``; an error when it holds no free decay."""
    lo, hi = seg.start, seg.end
    where = f"{context}{seg.start_s:.3f}–{seg.end_s:.3f} s ({seg.why})"
    x = sig.x[lo:hi]
    peak = float(np.max(np.abs(x)))
    half = sig.half_period(lo + int(np.argmax(np.abs(x))))
    found = _plateaus(sig, lo, hi, max(half, 8))
    if chosen:
        found += _clipped(sig, lo, hi) + _second_taps(sig, lo, hi, half)
    listed = "; ".join(f.text() for f in found) or "nothing else"
    if peak <= NOISE_FACTOR * sig.sigma:
        raise NotAFreeDecay(f"{where} is not a free decay: no oscillation above the sensor noise "
                            f"(largest {peak * 1e3:.3g} mm, σ {sig.sigma * 1e6:.2g} µm); found {listed}")
    held = sum(f.end_s - f.start_s for f in found if f.kind == "plateau")
    if held > 0.5 * (seg.end_s - seg.start_s):
        raise NotAFreeDecay(f"{where} is not a free decay: the tip is held for {held:.3g} s of it; "
                            f"found {listed}")
    quarter = max((hi - lo) // 4, 1)
    first, last = float(np.max(np.abs(x[:quarter]))), float(np.max(np.abs(x[-quarter:])))
    if last > TAP_RISE * first + NOISE_FACTOR * sig.sigma:
        raise NotAFreeDecay(f"{where} is not a free decay: the oscillation grows ({first * 1e3:.3g} mm "
                            f"in its first quarter, {last * 1e3:.3g} mm in its last); found {listed}")
    return Segment(seg.start, seg.end, seg.start_s, seg.end_s, seg.why, tuple(found), seg.avoided)
