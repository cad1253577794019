"""The bench's measuring helpers: cyclictest's histogram parser, the allocation counter,
the machine-stall verdict of a faulted run."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parents[2] / "tools" / "benchmarks"
sys.path.insert(0, str(BENCHMARKS))

from _cyclictest import Cyclictest, parse_histogram  # noqa: E402


def _histogram(counts: dict[int, int], *, max_us: int, overflows: int = 0, buckets: int = 40) -> str:
    lines = ["# Histogram"]
    lines += [f"{b:06d} {counts.get(b, 0):06d}" for b in range(buckets)]
    lines += [f"# Total: {sum(counts.values()):09d}", "# Min Latencies: 00001", "# Avg Latencies: 00003",
              f"# Max Latencies: {max_us:05d}", f"# Histogram Overflows: {overflows:05d}",
              "# Histogram Overflow at cycle number:", "# Thread 0:"]
    return "\n".join(lines) + "\n"


def test_percentiles_are_the_smallest_bucket_covering_the_fraction():
    # 1000 samples: 989 at 2 µs, 10 at 7 µs, one at 30 µs
    result = parse_histogram(_histogram({2: 989, 7: 10, 30: 1}, max_us=30))
    assert result["samples"] == 1000
    assert result["p99_us"] == 7.0  # 999 ≥ 990 samples within 7 µs, 989 within 2 µs
    assert result["p999_us"] == 7.0  # exactly 999 samples within 7 µs
    assert result["max_us"] == 30.0


def test_overflows_count_as_samples_above_the_range():
    # 990 in range, 10 beyond it: the p99.9 lies among the overflows and is the max
    result = parse_histogram(_histogram({3: 990}, max_us=75_000, overflows=10))
    assert result["samples"] == 1000 and result["overflows"] == 10
    assert result["p99_us"] == 3.0
    assert result["p999_us"] == 75_000.0


def test_missed_fraction_counts_skipped_deadlines_as_the_loop_timer_does():
    text = _histogram({2: 990, 10: 6, 39: 2}, max_us=80, overflows=2)
    # P = 10: 6 wake-ups 10 µs late skip 2 deadlines each (the late one and the one that
    # passed meanwhile, unsampled), 2 at 39 µs skip 4, 2 overflows (≥ 50 000 µs) 5001
    skipped = 6 * 2 + 2 * 4 + 2 * 5001
    unsampled = 6 * 1 + 2 * 3 + 2 * 5000
    assert parse_histogram(text, period_us=10)["missed_fraction"] == skipped / (1000 + unsampled)
    short = _histogram({2: 998, 39: 2}, max_us=39)  # P = 40: nothing a period late
    assert parse_histogram(short, period_us=40)["missed_fraction"] == 0.0
    assert "missed_fraction" not in parse_histogram(text)


def test_an_empty_histogram_is_an_error():
    with pytest.raises(ValueError, match="empty"):
        parse_histogram(_histogram({}, max_us=0))


def test_cyclictest_arguments_follow_the_loop_settings():
    assert Cyclictest(1000).args == ["-q", "-t", "1", "-d", "0", "-i", "1000", "-h", "50000",
                                     "--policy=other", "--latency=0"]
    assert Cyclictest(1000, dma_latency_us=None).args[-1] == "--laptop"  # the loop holds no PM QoS
    rt = Cyclictest(2000, priority=80, cpus=[1], lock_memory=True).args
    assert rt[rt.index("-i") + 1] == "500"
    assert "--policy=fifo" in rt and rt[rt.index("-p") + 1] == "80"
    assert rt[rt.index("-a") + 1] == "1" and "-m" in rt
    # one thread on each CPU a node runs on, every one at the loop's interval (no -d spread)
    both = Cyclictest(1000, priority=80, cpus=[0, 1]).args
    assert both[both.index("-t") + 1] == "2" and both[both.index("-a") + 1] == "0,1"
    assert both[both.index("-d") + 1] == "0"


def test_the_bench_watches_every_cpu_a_node_may_run_on():
    import rig as bench_rig  # tools/benchmarks/rig.py

    assert bench_rig.node_cpus(1, 0) == [0, 1]  # the udp_rt pair: the controller's CPU and the plant's
    assert bench_rig.node_cpus(1, 1) == [1]
    assert bench_rig.node_cpus(1, None) == sorted(os.sched_getaffinity(0))  # a floating node: every CPU


def test_the_histogram_keeps_each_threads_worst_wake_up():
    text = _histogram({2: 990}, max_us=30).replace("# Max Latencies: 00030", "# Max Latencies: 00030 09400")
    result = parse_histogram(text)
    assert result["max_us_per_thread"] == [30.0, 9400.0] and result["max_us"] == 9400.0


@pytest.mark.skipif(shutil.which("cc") is None, reason="needs a C compiler")
def test_the_allocation_counter_sees_this_threads_allocations():
    """In a child process: the counter wraps the allocators of the whole interpreter."""
    code = textwrap.dedent("""
        from _allocations import thread_allocations
        thread_allocations()
        before = thread_allocations()
        kept = [object() for _ in range(1000)]  # each one an allocator call
        made = thread_allocations() - before
        before = thread_allocations()
        print(made, thread_allocations() - before)
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                         cwd=BENCHMARKS, check=True).stdout.split()
    made, reading = int(out[0]), int(out[1])
    assert made >= 1000
    assert reading <= 2  # reading it costs at most the int it returns


def _run(fault=None, ct_max_us=None):
    ct = None if ct_max_us is None else {"max_us": float(ct_max_us)}
    return {"fault": fault, "cyclictest": ct}


def test_a_faulted_1khz_run_is_the_machines_only_when_cyclictest_woke_past_the_watchdog():
    import rig as bench_rig  # tools/benchmarks/rig.py

    assert bench_rig.fault_cause(_run()) is None
    assert bench_rig.fault_cause(_run("SENSOR_TIMEOUT", 25_000)) == "machine"  # > 20 ms watchdog
    assert bench_rig.fault_cause(_run("SENSOR_TIMEOUT", 3_100)) == "rig"  # the case
    assert bench_rig.fault_cause(_run("SYNC_TIMEOUT")) == "rig"  # nothing excuses it
    # a watchdog times the gap between two cycles: one period plus the lateness (19.8 ms, measured)
    assert bench_rig.fault_cause(_run("SYNC_TIMEOUT", 19_800)) == "machine"
    assert bench_rig.fault_cause(_run("SYNC_TIMEOUT", 18_900)) == "rig"
    assert bench_rig.fault_cause({**_run("SYNC_TIMEOUT", 18_900), "rate_hz": 500.0}) == "machine"


def test_a_cia402_run_is_judged_against_the_drives_rpdo_deadline():
    """The simulated CiA 402 drive stops at its 5 ms RPDO deadline (0x1400 sub 5 at 1 kHz), not
    the native drive's 20 ms: cyclictest waking 6.6 ms late excuses a CiA 402 fault only."""
    import rig as bench_rig

    cia402 = {**_run("DRIVE_FAULT", 6_600), "drive": "cia402"}
    assert bench_rig.watchdog_us(cia402) == 5_000.0 and bench_rig.fault_cause(cia402) == "machine"
    assert bench_rig.fault_cause(_run("DRIVE_FAULT", 6_600)) == "rig"
    assert bench_rig.fault_cause({**_run("DRIVE_FAULT", 3_900), "drive": "cia402"}) == "rig"


def test_stall_lines_name_each_thread_and_its_longest_stalls():
    import rig as bench_rig

    stall = {"thread": "plant-serving", "gap_ms": 21.0, "cause": "thread plant-model ran (the GIL)",
             "cpu_ms": 0.1, "voluntary": 1, "involuntary": 0, "minor_faults": 0, "collections": 0}
    (line,) = bench_rig.stall_lines({"stalls": [], "plant_stalls": [stall, {**stall, "gap_ms": 3.0}]})
    assert line.startswith("plant-serving: 2 iterations > 2 ms late (2 thread plant-model ran (the GIL))")
    assert line.index("21.0 ms") < line.index("3.0 ms")


def test_faults_are_summed_over_repeats_and_kinds():
    import rig as bench_rig

    repeats = [{"virtual": _run("SYNC_TIMEOUT", 3_100), "udp": _run(), "cia402": _run("X", 40_000)},
               {"virtual": _run(), "udp": _run("SENSOR_TIMEOUT", 1_300), "cia402": _run()}]
    out = bench_rig.attribute_faults(repeats)
    assert out["rig_faults_1khz"] == 2 and out["machine_faults_1khz"] == 1
    assert out["rig_faults_1khz_virtual"] == 1 and out["rig_faults_1khz_udp"] == 1
    assert out["machine_faults_1khz_cia402"] == 1 and out["machine_faults_1khz_virtual"] == 0


def test_repeated_metrics_are_medians_and_fault_flags_counts():
    import rig as bench_rig

    out = bench_rig._median_over([{"compute_p99_us": 9.0, "faulted_1khz_udp": 1.0},
                                  {"compute_p99_us": 30.0, "faulted_1khz_udp": 0.0},
                                  {"compute_p99_us": 12.0, "faulted_1khz_udp": 1.0}])
    assert out == {"compute_p99_us": 12.0, "faulted_1khz_udp": 2.0}


def test_each_repeat_prints_its_targets_faults_and_late_samples():
    """``--repeat``: the targets are "in N consecutive runs", so each set's values are printed."""
    import rig as bench_rig  # tools/benchmarks/rig.py

    runs = {"virtual": {"fault": None, "sensor_misses": 3}, "udp": {"fault": "SENSOR_TIMEOUT", "sensor_misses": 40}}
    line = bench_rig._set_line(runs, {"loop_compute_p99_us": 17.12, "missed_cycle_fraction_1khz": 0.00013,
                                "cyclictest_max_us": 5.0})
    assert line.startswith("loop_compute_p99_us 17.12, missed_cycle_fraction_1khz 0.00013; faulted 1 of 2; "
                           "sensor misses virtual 3, udp 40; load ")
    assert "cyclictest" not in line
