"""Every log records the versions of every runtime dependency and the host's real-time
facts (kernel, PREEMPT_RT, governor, isolcpus, limits); ``log info`` shows them."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from beamrig.cli.main import main
from beamrig.log.environment import HOST_KEYS, UNAVAILABLE, dependency_names, host_facts
from beamrig.log.reader import read_log

PYPROJECT = Path(__file__).resolve().parents[2] / "pyproject.toml"


def _fake_host(root: Path, *, governors: list[str], isolated: str, cmdline: str, realtime: bool) -> Path:
    cpu = root / "sys/devices/system/cpu"
    for i, gov in enumerate(governors):
        (cpu / f"cpu{i}/cpufreq").mkdir(parents=True)
        (cpu / f"cpu{i}/cpufreq/scaling_governor").write_text(gov + "\n")
    (cpu / "isolated").write_text(isolated + "\n")
    (cpu / "nohz_full").write_text(isolated + "\n")
    (root / "proc/sys/kernel").mkdir(parents=True)
    (root / "proc/cmdline").write_text(cmdline + "\n")
    (root / "proc/sys/kernel/sched_rt_runtime_us").write_text("-1\n")
    if realtime:
        (root / "sys/kernel").mkdir(parents=True)
        (root / "sys/kernel/realtime").write_text("1\n")
    return root


def test_a_preempt_rt_host_with_isolated_cpus(tmp_path):
    root = _fake_host(tmp_path, governors=["performance"] * 4, isolated="2-3",
                      cmdline="BOOT_IMAGE=/vmlinuz isolcpus=nohz,domain,2-3 quiet", realtime=True)
    facts = host_facts(root, uname_version="#1 SMP PREEMPT_RT Thu", release="6.6.30-rt30")
    assert facts["kernel.release"] == "6.6.30-rt30" and facts["kernel.preempt_rt"] == "yes"
    assert facts["cpu.governor"] == "performance" and facts["cpu.count"] == "4"
    assert facts["cpu.isolated"] == "2-3" and facts["cpu.nohz_full"] == "2-3"
    assert facts["kernel.cmdline.isolcpus"] == "nohz,domain,2-3"
    assert facts["kernel.sched_rt_runtime_us"] == "-1"
    assert set(facts) == set(HOST_KEYS)


def test_a_desktop_kernel_with_mixed_governors_and_nothing_isolated(tmp_path):
    root = _fake_host(tmp_path, governors=["powersave", "performance"], isolated="",
                      cmdline="quiet splash", realtime=False)
    facts = host_facts(root, uname_version="#1 SMP PREEMPT_DYNAMIC", release="6.8.0")
    assert facts["kernel.preempt_rt"] == "no"
    assert facts["cpu.governor"] == "cpu0=powersave,cpu1=performance"
    assert facts["cpu.isolated"] == "" and facts["kernel.cmdline.isolcpus"] == ""


def test_a_host_without_sysfs_says_unavailable(tmp_path):
    facts = host_facts(tmp_path, uname_version="#1 SMP", release="x")
    assert facts["cpu.governor"] == facts["cpu.count"] == facts["kernel.cmdline.isolcpus"] == UNAVAILABLE
    assert facts["kernel.preempt_rt"] == "no"


def test_every_pyproject_runtime_dependency_is_recorded():
    tomllib = pytest.importorskip("tomllib")
    deps = tomllib.loads(PYPROJECT.read_text())["project"]["dependencies"]
    names = {re.match(r"[A-Za-z0-9._-]+", d).group(0).lower() for d in deps}
    assert {"scipy", "canopen", "foxglove-sdk"} <= names <= set(dependency_names())


def test_a_log_records_the_environment_and_log_info_prints_it(written_log, capsys):
    meta = read_log(written_log.path).metadata["beamrig"]
    for name in ("scipy", "canopen", "foxglove-sdk", "numpy", "numba", "python-can", "mcap"):
        assert meta[f"version.{name}"], name  # installed here, so a version, never ""
    assert set(HOST_KEYS) <= set(meta)
    assert meta["kernel.preempt_rt"] in ("yes", "no")
    assert main(["log", "info", str(written_log.path), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["versions"]["foxglove-sdk"] == meta["version.foxglove-sdk"]
    assert info["environment"]["kernel.release"] == meta["kernel.release"]
    assert main(["log", "info", str(written_log.path)]) == 0
    text = capsys.readouterr().out
    assert f"scipy {meta['version.scipy']}" in text and "kernel.preempt_rt:" in text
    assert "cpu.governor:" in text and "real-time settings:" in text


def test_the_granted_real_time_settings_come_from_the_runs_realtime_event():
    from types import SimpleNamespace

    from beamrig.log.info import realtime_granted
    from beamrig.log.reader import Event

    events = [Event(1, "info", "REALTIME", "timer slack 1 ns: set; SCHED_FIFO 80: refused "
                                           "(Operation not permitted); mlockall: set"),
              Event(2, "info", "ENABLED", "drive enabled")]
    assert realtime_granted(SimpleNamespace(events=events)) == [
        "timer slack 1 ns: set", "SCHED_FIFO 80: refused (Operation not permitted)", "mlockall: set"]
    assert realtime_granted(SimpleNamespace(events=events[1:])) == []
