"""Re-run the observer and the law on a run log's measurements, and compare.

Each ``/step`` record holds the measurements the live loop decoded (SI) and its
phase.  :func:`replay` feeds them, cycle by cycle, to a fresh
:class:`~beamrig.rig.control_step.ControlStep` — the very computation the live
loop runs — with the law active exactly where the logged phase is ``running``.
With the logged config the recomputed commands equal the logged ones bit for bit.

With other settings (gains, observer variant, c̃0, grid …) the replay is a
*what-if* study, and an **open-loop** one: the plant's response to the new
commands is unknown, so the replayed observer still sees the logged
measurements, i.e. the plant as it moved under the *logged* commands.

Which settings a replay may change: :mod:`.what_if`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..config import Config, read_raw
from ..errors import LogFormatError
from ..log.reader import LogContents, read_log
from ..model.beam import settling_time
from ..rig.phase import Phase
from .consistency import Mismatch, log_mismatches, trace_mismatches
from .what_if import logged_config, loop_rate, what_if_config

#: The /step fields a replay needs (``wt0_mps`` is optional: NaN when absent).
REQUIRED_FIELDS = ("cycle", "t", "w0_m", "phi0_rad", "base_w_m", "phase", "u_n", "v_hat", "w_hat_1")


@dataclass(frozen=True)
class Trace:
    """One run's per-step signals (one entry per ``/step`` record)."""

    t: np.ndarray  #: s since the loop started
    u_n: np.ndarray  #: force command U [N]
    v_hat: np.ndarray  #: storage function V̂ of the estimate (model units)
    w_hat_1: np.ndarray  #: ŵ(1) (model units)
    #: grid norm ‖ŵ‖ (46) per step; None when the log has no shapes (may lack the last step)
    w_hat_norm: np.ndarray | None

    def summary(self) -> dict[str, float | None]:
        """max |U|, RMS U [N], settling time of ‖ŵ‖ [s] (None: not settled/unknown), final V̂."""
        return {
            "max_abs_u_n": float(np.max(np.abs(self.u_n))),
            "rms_u_n": float(np.sqrt(np.mean(np.square(self.u_n)))),
            "settling_time_s": self.settling_time_s,
            "final_v_hat": float(self.v_hat[-1]),
        }

    @property
    def settling_time_s(self) -> float | None:
        """Last time ‖ŵ‖ is above 2 % of its maximum (paper's definition)."""
        if self.w_hat_norm is None or self.w_hat_norm.size < 2:
            return None
        value = settling_time(self.t[:self.w_hat_norm.size], self.w_hat_norm)
        return value if math.isfinite(value) else None


@dataclass(frozen=True)
class ReplayResult:
    """The logged run and its replay, step for step."""

    path: Path
    clean: bool  #: the log was closed cleanly (else: truncated, replayed up to its end)
    stopped_because: str | None
    config: Config  #: the rig config the replay ran (``time.dt`` = one period)
    rate_hz: float
    #: ``config`` (the logged rig.rate_hz), ``time.dt`` (an offline run's step) or ``steps`` (their spacing)
    rate_source: str
    changed: dict[str, tuple[Any, Any]]  #: key → (logged, replayed) values; empty: exact replay
    logged: Trace
    replayed: Trace
    missing_cycles: int  #: gaps in the logged cycle counter (dropped records)
    replay_s: float  #: wall-clock time of the recomputation
    read_s: float  #: wall-clock time of reading the file
    #: how the log disagrees with itself, or (exact replays) with the replay: first step each
    mismatches: tuple[Mismatch, ...] = ()

    @property
    def consistent(self) -> bool:
        """No mismatch: an exact replay reproduced the log, a what-if had a consistent baseline."""
        return not self.mismatches

    @property
    def what_if(self) -> bool:
        return bool(self.changed)

    @property
    def steps(self) -> int:
        return int(self.replayed.t.size)

    @property
    def max_abs_command_diff(self) -> float:
        """max |U_replayed − U_logged| [N]; equal NaNs count as equal, a lone NaN as inf."""
        a, b = self.replayed.u_n, self.logged.u_n
        diff = np.abs(a - b)
        diff[np.isnan(a) & np.isnan(b)] = 0.0
        diff[np.isnan(diff)] = math.inf
        return float(diff.max())

    @property
    def replay_speed_x(self) -> float:
        """Seconds of log replayed per wall-clock second (recomputation only)."""
        span = self.steps / self.rate_hz
        return span / self.replay_s if self.replay_s > 0 else math.inf

    def summary(self) -> dict[str, Any]:
        """The JSON ``beamrig replay --json`` prints."""
        return {
            "file": str(self.path),
            "clean": self.clean,
            "stopped_because": self.stopped_because,
            "steps": self.steps,
            "missing_cycles": self.missing_cycles,
            "rate_hz": self.rate_hz,
            "rate_source": self.rate_source,
            "what_if": self.what_if,
            "open_loop": self.what_if,
            "changed": {k: {"logged": a, "replayed": b} for k, (a, b) in self.changed.items()},
            "max_abs_command_diff": self.max_abs_command_diff,
            "settling_time_s": self.replayed.settling_time_s,
            "logged_settling_time_s": self.logged.settling_time_s,
            "replay_speed_x": self.replay_speed_x,
            "replay_s": self.replay_s,
            "read_s": self.read_s,
            "consistent": self.consistent,
            "mismatches": [m.to_dict() for m in self.mismatches],
            "logged": self.logged.summary(),
            "replayed": self.replayed.summary(),
        }


# ------------------------------------------------------------------ replay

def replay(log: str | Path | LogContents, *, override: dict[str, Any] | str | Path | None = None,
           sets: list[str] | tuple[str, ...] = (), kernel_cache_dir=None) -> ReplayResult:
    """Re-run ControlStep on a log's measurements; compare with the logged commands.

    Parameters
    ----------
    log
        A log file (complete or truncated) or its :func:`~beamrig.log.reader.read_log` contents.
    override
        A partial config tree (or a YAML file holding one) merged over the logged config.
    sets
        ``key.path=value`` overrides, applied after ``override``.
    kernel_cache_dir
        Observer kernel cache (default: the usual one).

    Raises
    ------
    LogFormatError
        Not a beamrig log, no ``/config``, no ``/step`` records, or fields missing.
    ConfigError
        An override is invalid or changes a key a replay cannot change.
    """
    from ..rig.control_step import ControlStep  # numba: imported when a replay runs
    from ..rig.loop_config import rig_config

    if isinstance(log, LogContents):
        contents, read_s = log, 0.0
    else:
        t_read = time.perf_counter()
        contents = read_log(log)
        read_s = time.perf_counter() - t_read
    steps = _checked_steps(contents)
    if contents.config is None:
        raise LogFormatError(f"{contents.path}: no /config message (the log's head is missing)")
    logged_cfg = logged_config(contents.config, f"{contents.path}: the logged /config")
    if isinstance(override, (str, Path)):
        override = read_raw(override)
    cfg, changed = what_if_config(logged_cfg, override, sets)
    try:
        rate, source = loop_rate(logged_cfg, steps["t"])
    except LogFormatError as exc:
        raise LogFormatError(f"{contents.path}: {exc}") from exc
    if source != "time.dt":  # a live log: one loop period is the step
        cfg = rig_config(cfg, rate)
    compute = ControlStep(cfg, kernel_cache_dir=kernel_cache_dir, energy_every=1)

    tuning = _tuning(contents, changed)

    t0 = time.perf_counter()
    replayed = _recompute(compute, steps, tuning)
    replay_s = time.perf_counter() - t0

    missing = int(np.sum(np.maximum(np.diff(steps["cycle"].astype(np.int64)) - 1, 0)))
    logged_norms = _logged_norms(contents)
    mismatches = log_mismatches(contents, logged_cfg.nodes)
    if not changed:
        mismatches += trace_mismatches(steps, logged_norms, replayed)
    return ReplayResult(
        path=contents.path, clean=contents.clean, stopped_because=contents.stopped_because,
        config=cfg, rate_hz=rate, rate_source=source, changed=changed,
        logged=Trace(steps["t"].copy(), steps["u_n"].copy(), steps["v_hat"].copy(),
                     steps["w_hat_1"].copy(), logged_norms),
        replayed=replayed, missing_cycles=missing, replay_s=replay_s, read_s=read_s,
        mismatches=tuple(mismatches))


def _checked_steps(contents: LogContents) -> np.ndarray:
    steps = contents.steps.data
    if steps.size == 0:
        why = f" (reading stopped: {contents.stopped_because})" if contents.stopped_because else ""
        raise LogFormatError(f"{contents.path}: no /step records to replay{why}")
    missing = [f for f in REQUIRED_FIELDS if f not in steps.dtype.names]
    if missing:
        raise LogFormatError(f"{contents.path}: /step lacks {', '.join(missing)} (written by an "
                             f"older beamrig?); a replay needs {', '.join(REQUIRED_FIELDS)}")
    return steps


def _logged_norms(contents: LogContents) -> np.ndarray | None:
    """‖ŵ‖ of the logged ``/observer/shape`` records, if there is one per step.

    Each cycle logs its step, then its shape, so a truncated log may lack the last
    shape; decimated or dropped shapes cannot be matched to steps (None).
    """
    n = len(contents.steps)
    if len(contents.shapes) not in (n, n - 1) or not len(contents.shapes):
        return None
    # (46) as sqrt(ŵ·ŵ) with ``ndarray.dot``, the replay's own summation: equal ŵ, equal norms;
    # a corrupt shape overflows to inf, which the comparison reports (no warning line)
    with np.errstate(over="ignore", invalid="ignore"):
        return np.sqrt(np.array([row.dot(row) for row in contents.shapes.data]))


def _tuning(contents: LogContents, changed: dict) -> dict[int, list[tuple[Any, float]]]:
    """The run's live changes (``TUNED`` events) by cycle: applied before that cycle's
    step, as the loop did.  A what-if that sets the same key keeps its value throughout;
    a parameter replay does not recompute (the chirp's amplitude) is left out."""
    from ..rig.tuning import EVENT, TUNABLE, parse_tuned

    out: dict[int, list[tuple[Any, float]]] = {}
    for e in contents.events:
        if e.name == EVENT:
            key, value, cycle = parse_tuned(e.message)
            if key not in changed and TUNABLE[key].replayed:
                out.setdefault(cycle, []).append((TUNABLE[key], value))
    return out


@dataclass
class _Target:
    """What a logged change acts on in replay: the recomputation, no excitation."""

    compute: Any
    excitation: Any = None


def _recompute(compute, steps: np.ndarray, tuning: dict[int, list[tuple[Any, float]]] | None = None) -> Trace:
    """The hot loop: one ControlStep call per logged step, on Python floats; the logged
    live changes (``tuning``: cycle → (Tunable, value)) applied before their cycle.

    V̂ is recomputed every step (the live loop may refresh it less often: it does
    not feed the law, and the logged value is the last refresh).
    """
    n = steps.size
    wt0 = steps["wt0_mps"].tolist() if "wt0_mps" in steps.dtype.names else [math.nan] * n
    base = steps["base_w_m"]
    if "reference_m" in steps.dtype.names:  # the live loop's W − W_ref (rig/stage.py); older logs: W
        base = base - steps["reference_m"]
    inputs = zip(steps["w0_m"].tolist(), steps["phi0_rad"].tolist(), base.tolist(),
                 wt0, (steps["phase"] == Phase.RUNNING).tolist())
    u_n: list[float] = []
    v_hat: list[float] = []
    w_hat_1: list[float] = []
    norm2: list[float] = []
    shape = compute.observer.shape  # a view the observer updates in place
    dot = shape.dot  # bound: half the cost of ``shape @ shape`` on 41 nodes
    pending = sorted((tuning or {}).items(), key=lambda item: item[0])
    target = _Target(compute)
    cycles = steps["cycle"].tolist() if pending else ()
    for k, (w0, phi0, base, wt, active) in enumerate(inputs):
        while pending and cycles[k] >= pending[0][0]:  # a change before a dropped step too
            for tunable, value in pending.pop(0)[1]:
                tunable.set(target, value)
        u_n.append(compute(w0, phi0, base, wt, active))
        v_hat.append(compute.v_hat)
        w_hat_1.append(compute.position)
        norm2.append(dot(shape))
    return Trace(steps["t"].copy(), np.array(u_n), np.array(v_hat), np.array(w_hat_1),
                 np.sqrt(np.array(norm2)))


# ------------------------------------------------------------------ figures

def plot_replay(result: ReplayResult, outdir: str | Path) -> list[Path]:
    """U, V̂, ŵ(1) and ‖ŵ‖ against t, logged and replayed, in one figure."""
    from ..plots import pyplot, save

    plt = pyplot()
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    label = "replayed (open loop)" if result.what_if else "replayed"
    fig, axes = plt.subplots(4, 1, figsize=(8, 10), sharex=True)
    panels = (("u_n", "U [N]", False), ("v_hat", "V̂ (model)", True),
              ("w_hat_1", "ŵ(1) (model)", False), ("w_hat_norm", "‖ŵ‖ (46)", False))
    for ax, (name, ylabel, log_scale) in zip(axes, panels):
        for trace, style, text in ((result.logged, "-", "logged"), (result.replayed, "--", label)):
            values = getattr(trace, name)
            if values is None:
                continue
            if log_scale:  # the loop's V̂ is 0 until its first refresh: leave that out
                values = np.where(values > 0, values, np.nan)
            ax.plot(trace.t[:values.size], values, style, label=text)
        ax.set_ylabel(ylabel)
        if log_scale:
            ax.set_yscale("log")
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("t [s]")
    changes = ", ".join(f"{k}={b}" for k, (_, b) in result.changed.items())
    axes[0].set_title(f"What-if replay: {changes}" if changes
                      else f"Replay with the logged config (max |ΔU| = {result.max_abs_command_diff:.3g} N)")
    save(fig, out, "replay_compare.png", written)
    plt.close("all")
    return written
