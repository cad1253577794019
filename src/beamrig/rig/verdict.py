"""A run's verdict: ``ok`` only when nothing went wrong, else ``degraded`` with the reasons.

A fault is not the only way a run fails: a loop that missed or overran more than
``rig.max_missed_fraction`` of its cycles did not run at its rate (nor did one whose
samples came late in as many), a plant whose
energy grew was not damped, a log that failed lost the run's record.  Each rule below
reads the run's summary (the dict ``beamrig control``/``demo``/``simulate`` print) and returns a
reason, or None; rules are registered with :func:`rule`, so a new way to fail is one
function, not another branch.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

__all__ = ["Verdict", "judge", "judge_into", "rule", "ENERGY_GROWTH_TOLERANCE"]

#: The plant's energy may end this much (relative) above its start and still count as
#: not grown: rounding, and a run too short for the law to act, are not a failure.
ENERGY_GROWTH_TOLERANCE = 0.01

Rule = Callable[[Mapping[str, Any], float], "str | None"]
_RULES: list[Rule] = []


def rule(fn: Rule) -> Rule:
    """Register a verdict rule: ``fn(summary, max_missed_fraction) -> reason | None``."""
    _RULES.append(fn)
    return fn


@dataclass(frozen=True)
class Verdict:
    """``ok`` when no rule found a reason; the reasons in rule order otherwise."""

    reasons: tuple[str, ...]

    @property
    def ok(self) -> bool:
        return not self.reasons

    @property
    def result(self) -> str:
        """The JSON ``result``: ``ok`` or ``degraded``."""
        return "ok" if self.ok else "degraded"

    def line(self) -> str:
        """The console's last line."""
        return "result: " + ("ok" if self.ok else "degraded: " + "; ".join(self.reasons))

    @property
    def exit_status(self) -> int:
        return 0 if self.ok else 1


def judge(summary: Mapping[str, Any], max_missed_fraction: float) -> Verdict:
    """Apply every registered rule to a run's summary."""
    return Verdict(tuple(r for fn in _RULES if (r := fn(summary, max_missed_fraction))))


def judge_into(summary: dict[str, Any], max_missed_fraction: float) -> Verdict:
    """:func:`judge`, and set the summary's ``result`` (``ok``/``degraded``) and
    ``degraded_reasons`` (the JSON keys of ``control``, ``demo`` and ``simulate``)."""
    verdict = judge(summary, max_missed_fraction)
    summary["result"], summary["degraded_reasons"] = verdict.result, list(verdict.reasons)
    return verdict


@rule
def _fault(summary: Mapping[str, Any], _limit: float) -> str | None:
    if summary.get("fault") is not None:
        return f"FAULT {summary['fault']}: {summary.get('fault_message')}"
    return None


@rule
def _missed(summary: Mapping[str, Any], limit: float) -> str | None:
    fraction = summary.get("missed_cycle_fraction", 0.0)
    if fraction >= limit:
        return (f"missed {summary.get('missed_cycles')} cycles ({fraction:.2%}, "
                f"rig.max_missed_fraction {limit:.2%})")
    return None


def _cycles_that(summary: Mapping[str, Any], key: str, limit: float, what: str) -> str | None:
    """A reason when the count ``key`` is at least ``limit`` of the run's cycles."""
    cycles = summary.get("cycles", 0)
    fraction = summary.get(key, 0) / cycles if cycles else 0.0
    if fraction >= limit:
        return f"{summary[key]} of {cycles} cycles {what} ({fraction:.2%}, rig.max_missed_fraction {limit:.2%})"
    return None


@rule
def _overruns(summary: Mapping[str, Any], limit: float) -> str | None:
    return _cycles_that(summary, "overruns", limit, "overran")


@rule
def _held_samples(summary: Mapping[str, Any], limit: float) -> str | None:
    # a late reply keeps the sensor timeout from counting (rig/intake.py, LATE_REPLY_CYCLES),
    # so a sensor or plant that answers late for good is no fault: it is this
    return _cycles_that(summary, "held_samples", limit,
                        "ran on a held sample, their tip and encoder replies late or lost")


@rule
def _energy(summary: Mapping[str, Any], _limit: float) -> str | None:
    # a live run's simulated plant ("plant"), or the offline simulation itself (its summary):
    # a closed loop (sim.base: controlled) on the energy-exact scheme, where growth is the
    # loop's; the paper's scheme gains energy by itself (+3.9 % in its first 0.3 time units,
    # +5.6 % in 10 s in open loop: docs/model-and-observer.md §2), which is not the law's
    offline = summary.get("base") == "controlled" and summary.get("scheme") == "energy"
    plant = summary.get("plant") or (summary if offline else {})
    start, end = plant.get("energy_initial"), plant.get("energy_final")
    if start is None or end is None:
        return None  # no plant known (a bench run): nothing to judge
    if not end <= start * (1.0 + ENERGY_GROWTH_TOLERANCE):
        return f"the plant's energy grew: {start:.4g} -> {end:.4g}"
    return None


@rule
def _log(summary: Mapping[str, Any], _limit: float) -> str | None:
    if summary.get("log_failure"):
        return f"log failed: {summary['log_failure']}"
    return None
