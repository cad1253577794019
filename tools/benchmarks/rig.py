"""The live loop against the simulated plant: timing at 1 kHz and the highest clean rate.

Runs the controller in this process against (1) a plant thread on a virtual bus
and (2) a plant process on udp_multicast, each for ``BEAMRIG_BENCH_SECONDS``
(default 60) at 1 kHz, (3) the same with the bench rig's real-time settings
(SCHED_FIFO 80 and a CPU of its own, the plant process SCHED_FIFO 70 on the other CPU;
applied only where permitted — no busy poll: a FIFO thread that polls trips the
kernel's RT throttling); then sweeps the rate on the virtual bus (5 s each) for the
highest one with < 0.1 % missed cycles and no fault (the sweep ends after two failed
rates in a row: one host stall fails a 5 s run at any rate), each rate after cyclictest
alone at the same settings for as long (``missed_cycle_fraction_<rate>hz_cyclictest``:
the deadlines it had to skip, counted as the loop's timer counts them;
``max_rate_limited_by_machine`` 1 when at the first rate above the best cyclictest
missed ≥ 0.1 % too).  Beside them: the CAN wire
time of one cycle at 1 Mbit/s (the bench rig's own limit, which no software
speed-up can beat).

Each 1 kHz run has ``cyclictest`` beside it (``_cyclictest.py``: same rate, priority,
CPU and mlockall, same duration): ``cyclictest_*`` is what the machine gives any
periodic thread, ``loop_vs_cyclictest_p999_ratio*`` how much the loop adds to it.  The
plant's drive keeps its 20 ms wall-clock watchdog here (``watchdog="wall"``: realtime
semantics); a run it faults is reported with the cause and, when cyclictest in the
same run woke later than that watchdog, as a machine stall
(``faulted_1khz_*_machine_stall``).  ``tools/bench --repeat N`` runs the 1 kHz set
(virtual, udp, udp_rt, cia402) N times: its metrics are medians over the repeats
(``faulted_*`` counts), and every faulted run is attributed (:func:`fault_cause`):
``rig_faults_1khz`` and ``machine_faults_1khz``, summed over runs and kinds, and per kind.
"""

from __future__ import annotations

import collections
import json
import os
import random
import subprocess
import sys
import tempfile
import threading
import time

from _allocations import thread_allocations
from _cyclictest import Cyclictest

from beamrig import config
from beamrig.cia402.master import command_timeout_ms
from beamrig.protocol import frames as F
from beamrig.protocol.bus import open_bus
from beamrig.rig.controller import ControllerNode
from beamrig.rig.plant_node import PlantNode

SECONDS = float(os.environ.get("BEAMRIG_BENCH_SECONDS", "60"))
STALL_MS = 2.0  #: a 1 kHz iteration this much later than due is recorded (issue 23)
CONFIG = "embedded:paper-observer"
SWEEP_HZ = (250, 500, 1000, 1500, 2000, 2500, 3000, 4000, 5000)

TARGETS = {
    "loop_vs_cyclictest_p999_ratio": ("<=", 2.0),
    "loop_compute_p99_us": ("<=", 15.0),
    "sensor_to_command_p99_us": ("<=", 200.0),
    "cia402_vs_native_sensor_to_command_p99_ratio": ("<=", 1.5),  # issue 14: ≤ 1.5× the native
    "missed_cycle_fraction_1khz": ("<", 0.001),
    "max_rate_hz": (">=", 2000.0),
    "rig_faults_1khz": ("<=", 0.0),  # issue 23: no 1 kHz fault the machine did not cause
}


def node_cpus(*pinned: int | None) -> list[int]:
    """The CPUs the rig's nodes may run on: their ``rig.cpu``s, every CPU when one floats."""
    if None in pinned:
        return sorted(os.sched_getaffinity(0))
    return sorted({cpu for cpu in pinned if cpu is not None})


def _run_beside_cyclictest(node: ControllerNode, cyclictest: bool, plant_cpu: int | None = None) -> dict:
    """``node.run()``, with cyclictest at the loop's settings for exactly as long, one thread on
    each CPU the controller and the plant (``plant_cpu``) may run on (:func:`node_cpus`)."""
    if not cyclictest:
        return node.run().to_json()
    rt = node.cfg.rig
    with Cyclictest(node.rate_hz, rt.realtime_priority, node_cpus(rt.cpu, plant_cpu), rt.lock_memory,
                    rt.cpu_dma_latency_us) as ct:
        summary = node.run().to_json()
    summary["cyclictest"] = ct.result
    if ct.problem:
        print(f"bench: {ct.problem}", file=sys.stderr)
    return summary


def _cyclictest_alone(rate_hz: float, seconds: float) -> dict | None:
    """cyclictest by itself at the sweep's loop settings: the machine without the rig.

    Not beside the loop: at 1.5 kHz and more the loop's spin and the plant thread keep
    both cores busy, and a SCHED_OTHER cyclictest beside them measures that contention.
    """
    rt = config.load(CONFIG).rig
    with Cyclictest(rate_hz, rt.realtime_priority, node_cpus(rt.cpu, None), rt.lock_memory,
                    rt.cpu_dma_latency_us) as ct:
        time.sleep(seconds)
    if ct.problem:
        print(f"bench: {ct.problem}", file=sys.stderr)
    return ct.result


#: issue 26: the same loop under ``control.law: lqr`` (K = 2 projected modes of the backstepping
#: estimate; the plant with 0.5 % modal damping, without which the LQG loop's first mode above K
#: grows and the loop is refused at start-up)
LQR_SETS = ["control.law=lqr", "control.lqr.modes=2", "plant.damping.modal_ratio=0.005", "sim.scheme=energy"]


#: every 1 kHz run records its threads' late iterations (rig/stall_recorder.py): what a faulted
#: run's stalls were is printed beside the fault
STALL_SET = f"rig.stall_record_ms={STALL_MS}"


def stall_lines(s: dict, most: int = 4) -> list[str]:
    """The longest recorded stalls of a run's threads (controller ``stalls``, ``plant_stalls``)."""
    stalls = [*s.get("stalls", []), *s.get("plant_stalls", [])]
    lines = []
    for thread in dict.fromkeys(st["thread"] for st in stalls):
        mine = sorted((st for st in stalls if st["thread"] == thread), key=lambda st: -st["gap_ms"])
        causes = collections.Counter(st["cause"] for st in mine)
        lines.append(f"{thread}: {len(mine)} iterations > {STALL_MS:g} ms late ("
                     + ", ".join(f"{n} {cause}" for cause, n in causes.most_common()) + "); longest: "
                     + "; ".join(f"{st['gap_ms']:.1f} ms {st['cause']} (cpu {st['cpu_ms']:.1f} ms, "
                                 f"{st['voluntary']} vol/{st['involuntary']} invol switches, "
                                 f"{st['minor_faults']} faults, {st['collections']} gc"
                                 + ("" if st.get("items") is None else f", {st['items']} handled") + ")"
                                 for st in mine[:most]))
    return lines


def _virtual_run(rate_hz: float, seconds: float, cyclictest: bool = False, drive: str = "beamrig",
                 sets: list[str] | tuple[str, ...] = ()) -> dict:
    stalls = [STALL_SET] if rate_hz == 1000 else []
    cfg = config.load(CONFIG, [f"rig.rate_hz={rate_hz}", f"rig.drive={drive}", *stalls, *sets])
    bus = f"virtual:bench-{os.getpid()}-{rate_hz}-{random.random()}"
    # the simulated CiA 402 drive's CANopen IDs pass no default filter
    filters = {"filters": None} if drive == "cia402" else {}
    with open_bus(bus, **filters) as plant_bus, open_bus(bus, **filters) as control_bus:
        plant = PlantNode(cfg, plant_bus, watchdog="wall")  # realtime semantics: a stall is a fault
        thread = threading.Thread(target=plant.run, daemon=True)
        thread.start()
        plant.serving.wait(10.0)  # past its real-time entry: no SENSOR_TIMEOUT at start
        try:
            summary = _run_beside_cyclictest(ControllerNode(cfg, control_bus, duration_s=seconds), cyclictest)
        finally:
            plant.stop()
            thread.join(5)
        summary["plant_stalls"] = plant.stall_report()
        return summary


#: the optional real-time settings of the bench rig (reported in the summary's ``realtime``)
RT_SETS = ["rig.realtime_priority=80", "rig.cpu=1"]
#: the plant process of the real-time run: a drive is a real-time node too (SCHED_FIFO 70, CPU 0)
PLANT_RT_SETS = ["rig.realtime_priority=70", "rig.cpu=0"]


def _udp_run(seconds: float, extra: list[str] = (), plant_extra: list[str] = ()) -> dict:
    bus = f"udp_multicast:{random.randrange(20000, 60000)}"
    sets = [arg for item in (STALL_SET, *plant_extra) for arg in ("--set", item)]
    with tempfile.TemporaryFile("w+") as plant_json:
        # stderr to a file, not a pipe nobody reads after "ready": a full pipe would block the plant
        with tempfile.TemporaryFile("w+") as plant_err:
            plant = subprocess.Popen([sys.executable, "-m", "beamrig", "plant", "--bus", bus, "--config",
                                      CONFIG, "--watchdog", "wall", "--json", *sets],
                                     stderr=plant_err, stdout=plant_json, text=True)
            try:
                _wait_ready(plant, plant_err)
                cfg = config.load(CONFIG, ["rig.rate_hz=1000", STALL_SET, *extra])
                plant_cpu = config.load(CONFIG, list(plant_extra)).rig.cpu
                with open_bus(bus) as control_bus:
                    summary = _run_beside_cyclictest(ControllerNode(cfg, control_bus, duration_s=seconds), True,
                                                     plant_cpu)
            finally:
                plant.terminate()
                plant.wait(10)
        plant_json.seek(0)
        try:
            summary["plant_stalls"] = json.loads(plant_json.read()).get("stalls", [])
        except ValueError:
            summary["plant_stalls"] = []
    return summary


def _wait_ready(plant: subprocess.Popen, err) -> None:
    """Until the plant process said ``plant: ready`` on its stderr (a file)."""
    deadline = time.monotonic() + 120.0
    while time.monotonic() < deadline:
        err.seek(0)
        if any(line.startswith("plant: ready") for line in err):
            return
        if plant.poll() is not None:
            err.seek(0)
            raise RuntimeError(f"the plant process ended before it was ready: {err.read()[-2000:]}")
        time.sleep(0.05)
    raise RuntimeError("the plant process was not ready within 120 s")


class _CountingController(ControllerNode):
    """Reads the loop thread's allocator-call counter at two cycles while RUNNING."""

    window = (1000, 3000)  #: cycles counted: after ARMING, before the end of a 4 s run
    allocations = None

    def _cycle_once(self) -> bool:
        cycle = self._cycle + 1
        if cycle == self.window[0]:
            self.allocations = thread_allocations()
        elif cycle == self.window[1]:
            self.allocations = thread_allocations() - self.allocations
        return super()._cycle_once()


def _allocations() -> dict[str, float]:
    """Allocator calls per 1 kHz cycle on the loop thread (virtual bus), and of one send."""
    thread_allocations()  # build and install the counter before anything is measured
    cfg = config.load(CONFIG, ["rig.rate_hz=1000", "rig.lockstep=true"])  # no fault on a stall
    bus = f"virtual:bench-alloc-{os.getpid()}-{random.random()}"
    with open_bus(bus) as plant_bus, open_bus(bus) as control_bus:
        plant = PlantNode(cfg, plant_bus)
        thread = threading.Thread(target=plant.run, daemon=True)
        thread.start()
        try:
            node = _CountingController(cfg, control_bus, duration_s=4.0)
            summary = node.run().to_json()
        finally:
            plant.stop()
            thread.join(5)
        cycles = node.window[1] - node.window[0]
        # one send as the loop does it: python-can's Message, and the virtual bus's copy of it
        payload = node.encoder.encode_sync(1, 1000)
        node._send(F.SYNC.can_id, payload)
        before = thread_allocations()
        for _ in range(1000):
            node._send(F.SYNC.can_id, payload)
        per_send = (thread_allocations() - before) / 1000
    sends = 2 + 1 / node._heartbeat_every  # SYNC, FORCE_COMMAND, a heartbeat every 100 ms
    if summary["fault"] is not None or summary["cycles"] < node.window[1]:
        print(f"bench: allocation run ended early: {summary['fault_message']}", file=sys.stderr)
        return {}
    per_cycle = node.allocations / cycles
    return {"allocations_per_cycle": per_cycle, "allocations_per_send": per_send,
            "allocations_per_cycle_beyond_messages": per_cycle - sends * per_send}


def _stall_recorder_cost() -> dict[str, float]:
    """What ``rig.stall_record_ms`` adds to each iteration: one tick, alone in its process and
    watching two other threads (the realtime plant's serving thread has one, the virtual bench
    run's controller none)."""
    from beamrig.rig.stall_recorder import StallRecorder

    out = {}
    stop = threading.Event()
    others = [threading.Thread(target=stop.wait, daemon=True) for _ in range(2)]
    for label, threads in (("", []), ("_2_threads", others)):
        for thread in threads:
            thread.start()
        recorder = StallRecorder("bench", 1e6)  # a threshold no tick reaches: the common path
        recorder.start()
        samples = []
        for _ in range(21):
            t0 = time.perf_counter_ns()
            for _ in range(1000):
                recorder.tick()
            samples.append((time.perf_counter_ns() - t0) / 1000 / 1e3)
        out[f"stall_recorder_tick_us{label}"] = sorted(samples)[len(samples) // 2]
    stop.set()
    return out


def fault_cause(s: dict) -> str | None:
    """Who caused a faulted run: ``machine`` when cyclictest in the same run woke so late that
    the gap between two of its cycles, one period plus that lateness, exceeded the drive's
    watchdog (:func:`watchdog_us`: any periodic thread at this rate would have missed it),
    ``rig`` when it did not (the rig's own processes were late), None for a clean run.
    A faulted run without cyclictest beside it counts as ``rig``: nothing excuses it."""
    if s["fault"] is None:
        return None
    ct = s.get("cyclictest")
    return "machine" if ct is not None and worst_gap_us(s) > watchdog_us(s) else "rig"


def worst_gap_us(s: dict) -> float:
    """cyclictest's longest gap between two cycles in the run ``s``: its period plus its worst
    wake-up (a watchdog times the gap between frames, not the lateness)."""
    return 1e6 / s.get("rate_hz", 1000.0) + s["cyclictest"]["max_us"]


def watchdog_us(s: dict) -> float:
    """The drive's command watchdog in the run ``s`` at 1 kHz: the native drive's max(3 T, 20 ms)
    (PROTOCOL.md §7), a CiA 402 drive's RPDO deadline (0x1400 sub 5: max(5 T, 5 ms) = 5 ms)."""
    if s.get("drive") == "cia402":
        return command_timeout_ms(config.load(CONFIG, ["rig.drive=cia402"]).rig.cia402, 1000) * 1e3
    return F.timeout_s(F.COMMAND_TIMEOUT_CYCLES, 1e-3) * 1e6


def _machine(out: dict, name: str, s: dict) -> None:
    """cyclictest's figures of the run ``name`` beside the loop's; a fault explained or not."""
    suffix = "" if name == "virtual" else f"_{name}"
    ct = s.get("cyclictest")
    if ct is not None:
        for key in ("p99_us", "p999_us", "max_us"):
            out[f"cyclictest_{key}{suffix}"] = ct[key]
        out[f"missed_cycle_fraction_1khz_{name}_cyclictest"] = ct["missed_fraction"]
        out[f"loop_vs_cyclictest_p999_ratio{suffix}"] = s["lateness_p999_us"] / max(ct["p999_us"], 1.0)
    cause = fault_cause(s)
    if cause is None:
        return
    out[f"faulted_1khz_{name}_machine_stall"] = float(cause == "machine")
    limit_ms = watchdog_us(s) / 1e3
    gap = "" if ct is None else f" (a {worst_gap_us(s) / 1e3:.1f} ms gap between two of its cycles)"
    why = (f"cyclictest in the same run woke {ct['max_us'] / 1e3:.1f} ms late{gap}, beyond the {limit_ms:g} ms "
           "watchdog: the machine stalled" if cause == "machine" else
           "cyclictest " + ("unavailable" if ct is None else
                            f"max {ct['max_us'] / 1e3:.1f} ms{gap}, within the {limit_ms:g} ms watchdog: not "
                            "the machine's wake-up latency, the rig's own processes were late"))
    print(f"bench: 1 kHz {name} run faulted: {s['fault']}: {s['fault_message']}; {why}", file=sys.stderr)
    for line in stall_lines(s):
        print(f"bench:   {line}", file=sys.stderr)


def _one_khz_set() -> dict[str, dict]:
    """The 1 kHz runs of one repeat, each with cyclictest beside it, by kind."""
    runs = {"virtual": _virtual_run(1000, SECONDS, cyclictest=True), "udp": _udp_run(SECONDS)}
    runs["udp_rt"] = _udp_run(SECONDS, RT_SETS, PLANT_RT_SETS)  # SCHED_FIFO + own CPU, where permitted
    # the same loop through the simulated CiA 402 drive (SYNC + PDOs), right after it
    runs["cia402"] = _virtual_run(1000, SECONDS, cyclictest=True, drive="cia402")
    runs["lqr"] = _virtual_run(1000, SECONDS, cyclictest=True, sets=LQR_SETS)  # the LQR beside the passivity law
    return runs


def _one_khz_metrics(runs: dict[str, dict]) -> dict[str, float]:
    out: dict[str, float] = {}
    for name, s in runs.items():  # cycles whose own replies came late: samples held, no fault (rig/intake.py)
        out[f"sensor_misses_1khz_{name}"] = float(s["sensor_misses"])
    udp_rt = runs["udp_rt"]
    out["udp_rt_settings_applied"] = float(sum("set" in line.split(":")[-1] for line in udp_rt["realtime"]))
    for name in ("virtual", "udp", "udp_rt"):
        s = runs[name]
        for key in ("lateness_p50_us", "lateness_p99_us", "lateness_p999_us", "lateness_max_us",
                    "latency_p50_us", "latency_p99_us", "compute_p50_us", "compute_p99_us"):
            out[f"{key}_1khz_{name}"] = s[key]
        out[f"missed_cycle_fraction_1khz_{name}"] = s["missed_cycle_fraction"]
        out[f"faulted_1khz_{name}"] = float(s["fault"] is not None)
        _machine(out, name, s)
    virtual, cia402 = runs["virtual"], runs["cia402"]
    out["loop_compute_p99_us"] = virtual["compute_p99_us"]
    out["sensor_to_command_p99_us"] = virtual["latency_p99_us"]
    out["cia402_sensor_to_command_p99_us"] = cia402["latency_p99_us"]
    out["cia402_vs_native_sensor_to_command_p99_ratio"] = cia402["latency_p99_us"] / virtual["latency_p99_us"]
    out["faulted_1khz_cia402"] = float(cia402["fault"] is not None)
    _machine(out, "cia402", cia402)
    out["missed_cycle_fraction_1khz"] = virtual["missed_cycle_fraction"]
    lqr = runs["lqr"]
    out["loop_compute_p99_us_lqr"] = lqr["compute_p99_us"]
    out["loop_compute_p50_us_lqr"] = lqr["compute_p50_us"]
    out["lqr_vs_passivity_compute_p99_ratio"] = lqr["compute_p99_us"] / virtual["compute_p99_us"]
    out["faulted_1khz_lqr"] = float(lqr["fault"] is not None)
    _machine(out, "lqr", lqr)
    return out


def attribute_faults(repeats: list[dict[str, dict]]) -> dict[str, float]:
    """Faulted 1 kHz runs over all repeats, by cause (:func:`fault_cause`) and run kind:
    ``rig_faults_1khz`` (the target: 0), ``machine_faults_1khz``, and per kind
    ``rig_faults_1khz_<kind>``, ``machine_faults_1khz_<kind>``."""
    out: dict[str, float] = {"rig_faults_1khz": 0.0, "machine_faults_1khz": 0.0}
    for runs in repeats:
        for kind, s in runs.items():
            for cause in ("rig", "machine"):
                out.setdefault(f"{cause}_faults_1khz_{kind}", 0.0)
            cause = fault_cause(s)
            if cause is not None:
                out[f"{cause}_faults_1khz"] += 1
                out[f"{cause}_faults_1khz_{kind}"] += 1
    return out


#: the 1 kHz set's target metrics printed per set under ``--repeat``
PER_SET = ("loop_compute_p99_us", "missed_cycle_fraction_1khz", "sensor_to_command_p99_us")


def _set_line(runs: dict[str, dict], metrics: dict[str, float]) -> str:
    """One repeat's target metrics, faults, late-sample cycles and the load, for ``--repeat``."""
    values = ", ".join(f"{key} {metrics[key]:.4g}" for key in PER_SET if key in metrics)
    faulted = sum(s["fault"] is not None for s in runs.values())
    misses = ", ".join(f"{kind} {s['sensor_misses']}" for kind, s in runs.items())
    return (f"{values}; faulted {faulted} of {len(runs)}; sensor misses {misses}; "
            f"load {os.getloadavg()[0]:.2f}")


def _median_over(repeats: list[dict[str, float]]) -> dict[str, float]:
    """Each metric's median over the repeats that have it; ``faulted_*`` summed (a count)."""
    import statistics

    keys = dict.fromkeys(k for r in repeats for k in r)
    return {k: (sum if k.startswith("faulted_") else statistics.median)([r[k] for r in repeats if k in r])
            for k in keys}


def run(repeat: int = 1) -> dict[str, float]:
    """The 1 kHz set ``repeat`` times (medians of its metrics, faults counted and attributed),
    then the rate sweep, the allocation counts and the wire time once."""
    repeats, metrics = [], []
    for index in range(repeat):
        if repeat > 1:
            print(f"bench: rig: 1 kHz set {index + 1} of {repeat}", file=sys.stderr, flush=True)
        repeats.append(_one_khz_set())
        metrics.append(_one_khz_metrics(repeats[-1]))
        if repeat > 1:  # the targets are "in N consecutive runs": each run's, beside the medians
            print(f"bench: rig: set {index + 1}: {_set_line(repeats[-1], metrics[-1])}", file=sys.stderr, flush=True)
    out = _median_over(metrics)
    out.update(attribute_faults(repeats))
    best, failed_in_a_row, machine = 0.0, 0, {}
    for rate in SWEEP_HZ:  # each rate after cyclictest alone: would the machine itself miss as many?
        ct = _cyclictest_alone(rate, min(5.0, SECONDS))
        s = _virtual_run(rate, min(5.0, SECONDS))
        out[f"missed_cycle_fraction_{rate}hz_virtual"] = s["missed_cycle_fraction"]
        if ct is not None:
            out[f"missed_cycle_fraction_{rate}hz_cyclictest"] = ct["missed_fraction"]
            machine[rate] = float(ct["missed_fraction"] >= 0.001)
        if s["fault"] is None and s["missed_cycle_fraction"] < 0.001:
            best, failed_in_a_row = float(rate), 0
        else:
            # one host stall of a few periods fails a 5 s run at any rate (at 250 Hz a
            # single 4 ms stall is 0.08 %): only two failed rates in a row end the sweep
            failed_in_a_row += 1
            if failed_in_a_row == 2:
                break
    out["max_rate_hz"] = best
    above = [rate for rate in machine if rate > best]
    if above:  # 1: at the first rate above the best, cyclictest missed >= 0.1 % too
        out["max_rate_limited_by_machine"] = machine[above[0]]
    out.update(_allocations())
    out.update(_stall_recorder_cost())
    wire = F.cycle_wire_time_s(1e-3)
    out["can_cycle_wire_time_us_1mbit"] = wire * 1e6
    out["can_max_rate_hz_1mbit"] = 1.0 / F.cycle_wire_time_s(1e-3, worst_case=True)
    return out
