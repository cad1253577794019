"""``tools/check-bench-pc`` on fake /proc and /sys trees: each check passes on a tuned
bench PC and fails, saying what to change, on an untuned one."""

from __future__ import annotations

import importlib.machinery
import importlib.util
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "tools" / "check-bench-pc"
_loader = importlib.machinery.SourceFileLoader("check_bench_pc", str(SCRIPT))
_spec = importlib.util.spec_from_loader("check_bench_pc", _loader)
cbp = importlib.util.module_from_spec(_spec)
sys.modules["check_bench_pc"] = cbp  # dataclasses look their module up
_loader.exec_module(cbp)

WANTED = cbp.Wanted(rate_hz=1000.0, cpu=1, priority=80, lock_memory=True, dma_latency_us=None)


def _tree(root: Path, files: dict[str, str]) -> Path:
    for path, text in files.items():
        target = root / path.lstrip("/")
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(text + "\n")
    return root


def _idle(cpu: int, states: list[tuple[str, int, int]]) -> dict[str, str]:
    files = {}
    for i, (name, latency, disabled) in enumerate(states):
        base = f"/sys/devices/system/cpu/cpu{cpu}/cpuidle/state{i}"
        files |= {f"{base}/name": name, f"{base}/latency": str(latency), f"{base}/disable": str(disabled)}
    return files


TUNED = {
    "/sys/kernel/realtime": "1",
    "/proc/version": "Linux version 6.12.0-rt-amd64 #1 SMP PREEMPT_RT Debian",
    "/proc/sys/kernel/osrelease": "6.12.0-rt-amd64",
    "/proc/cmdline": "BOOT_IMAGE=/vmlinuz isolcpus=managed_irq,domain,1 nohz_full=1 rcu_nocbs=1 quiet",
    "/sys/devices/system/cpu/isolated": "1",
    "/sys/devices/system/cpu/nohz_full": "1",
    "/sys/devices/system/cpu/cpu1/cpufreq/scaling_governor": "performance",
    "/proc/interrupts": "           CPU0       CPU1\n 45:          0      12345   PCI-MSI  can0\n"
                        " 46:        100          0   PCI-MSI  eth0",
    "/proc/irq/45/smp_affinity_list": "1",
    "/proc/sys/kernel/sched_rt_runtime_us": "950000",
    **_idle(1, [("POLL", 0, 0), ("C1", 1, 0), ("C6", 133, 1)]),
}


def test_a_tuned_bench_pc_passes_every_static_check(tmp_path):
    root = _tree(tmp_path, TUNED)
    wanted = cbp.Wanted(1000.0, 1, 80, True, dma_latency_us=1)
    checks = cbp.static_checks(root, wanted, "can0")
    assert [c.status for c in checks] == [cbp.PASS] * len(checks), [c.line() for c in checks]


@pytest.mark.parametrize("broken, name, says", [
    ({"/sys/kernel/realtime": "0", "/proc/version": "Linux version 6.12 #1 SMP PREEMPT_DYNAMIC"},
     "kernel", "linux-image-rt-amd64"),
    ({"/sys/devices/system/cpu/isolated": "", "/proc/cmdline": "quiet nohz_full=1 rcu_nocbs=1"},
     "isolcpus", "isolcpus=1"),
    ({"/sys/devices/system/cpu/nohz_full": "", "/proc/cmdline": "isolcpus=1 rcu_nocbs=1"},
     "nohz_full", "nohz_full=1"),
    ({"/proc/cmdline": "isolcpus=1 nohz_full=1 rcu_nocbs=0"}, "rcu_nocbs", "rcu_nocbs=1"),
    ({"/sys/devices/system/cpu/cpu1/cpufreq/scaling_governor": "powersave"}, "CPU governor", "performance"),
    (_idle(1, [("POLL", 0, 0), ("C6", 133, 0)]), "idle states", "rig.cpu_dma_latency_us: 0"),
    ({"/proc/irq/45/smp_affinity_list": "0-1"}, "can0 IRQ", "echo 1 > /proc/irq/45/smp_affinity_list"),
])
def test_each_untuned_setting_fails_and_says_what_to_change(tmp_path, broken, name, says):
    root = _tree(tmp_path, {**TUNED, **broken})
    checks = {c.name: c for c in cbp.static_checks(root, WANTED, "can0")}
    assert checks[name].status == cbp.FAIL
    assert says in checks[name].change
    others = [c for c in checks.values() if c.name != name]
    assert all(c.status == cbp.PASS for c in others), [c.line() for c in others]


def test_the_rigs_own_pm_qos_request_covers_deep_idle_states(tmp_path):
    root = _tree(tmp_path, {**TUNED, **_idle(1, [("POLL", 0, 0), ("C6", 133, 0)])})
    check = cbp.check_idle_states(root, 1, dma_latency_us=0)
    assert check.status == cbp.PASS and "PM QoS" in check.found


def test_what_the_machine_does_not_expose_is_not_applicable(tmp_path):
    root = _tree(tmp_path, {"/proc/interrupts": "           CPU0\n  1:   9   IO-APIC  i8042"})
    assert cbp.check_governor(root, 1).status == cbp.NA
    assert cbp.check_idle_states(root, 1, None).status == cbp.NA
    assert cbp.check_can_irq(root, "can0", 1).status == cbp.NA


def test_no_loop_cpu_is_a_failure():
    [check] = cbp.check_isolation(Path("/nonexistent"), None)
    assert check.status == cbp.FAIL and "rig.cpu" in check.change


def test_cpu_lists_parse_as_the_kernel_writes_them():
    assert cbp.parse_cpu_list("1,3-5\n") == {1, 3, 4, 5}
    assert cbp.parse_cpu_list("") == set()
    assert cbp._cmdline_cpus("a isolcpus=nohz,domain,2-3 b", "isolcpus") == {2, 3}


def test_cyclictest_within_half_a_period_passes_and_a_late_wake_up_fails():
    good = {"p99_us": 8.0, "p999_us": 15.0, "max_us": 40.0, "overflows": 0.0}
    late = dict(good, max_us=3100.0)
    assert cbp.check_cyclictest(good, None, WANTED, 60).status == cbp.PASS
    failed = cbp.check_cyclictest(late, None, WANTED, 60)
    assert failed.status == cbp.FAIL and "max 3100 µs" in failed.found
    missing = cbp.check_cyclictest(None, "cyclictest not installed", WANTED, 60)
    assert missing.status == cbp.FAIL and "rt-tests" in missing.change


def test_the_command_exits_1_on_a_failure_and_names_it(tmp_path, capsys):
    root = _tree(tmp_path, {**TUNED, "/sys/devices/system/cpu/cpu1/cpufreq/scaling_governor": "ondemand"})
    code = cbp.main(["--root", str(root), "--no-cyclictest"])
    out = capsys.readouterr().out
    assert code == 1
    assert "FAIL CPU governor: CPU 1: ondemand" in out and "checks failed: CPU governor" in out


def test_a_bad_config_is_one_error_line(tmp_path, capsys):
    assert cbp.main(["--config", str(tmp_path / "missing.yaml"), "--no-cyclictest"]) == 2
    assert capsys.readouterr().err.startswith("error: ")
