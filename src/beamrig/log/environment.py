"""The host facts that decide a real-time run's timing, recorded in every log.

A lateness histogram means little without the kernel it ran on: whether it is
PREEMPT_RT, which CPUs are isolated from the scheduler (``isolcpus``) or from the tick
(``nohz_full``), the CPU frequency governor, and what the process was allowed to ask
for (``RLIMIT_RTPRIO``, ``RLIMIT_MEMLOCK``, the RT throttling budget).  The settings a
controller was actually granted (SCHED_FIFO, affinity, mlockall, cpu_dma_latency) are
its ``REALTIME`` event; ``beamrig log info`` shows both.

Everything is read from ``/proc`` and ``/sys`` (paths relative to ``root`` so a test
can give a fake tree); a fact the host does not expose is ``unavailable``, never a guess.
"""

from __future__ import annotations

import importlib.metadata
import platform
import re
import resource
from pathlib import Path

UNAVAILABLE = "unavailable"
#: Runtime dependencies recorded even when beamrig's own metadata cannot be read (they
#: mirror pyproject's ``dependencies``), and optional ones recorded when installed.
RUNTIME = ("numpy", "numba", "python-can", "pyyaml", "mcap", "scipy", "threadpoolctl",
           "canopen", "foxglove-sdk")
OPTIONAL = ("matplotlib", "dask", "distributed", "pyarrow", "cantools")
_NAME = re.compile(r"^\s*([A-Za-z0-9][A-Za-z0-9._-]*)")


def _read(root: Path, path: str) -> str | None:
    try:
        return (root / path.lstrip("/")).read_text().strip()
    except OSError:
        return None


def dependency_names() -> list[str]:
    """beamrig's runtime requirements (no extras), then :data:`RUNTIME`'s others."""
    names: list[str] = []
    try:
        requires = importlib.metadata.requires("beamrig") or []
    except importlib.metadata.PackageNotFoundError:
        requires = []
    for req in requires:
        m = _NAME.match(req)
        if m and "extra ==" not in req.replace('"', "").replace("'", ""):
            names.append(m.group(1).lower())
    return list(dict.fromkeys([*names, *RUNTIME]))


def versions() -> dict[str, str]:
    """``version.NAME`` of every runtime dependency ("" if absent) and of the optional
    ones that are installed."""
    out = {}
    for name in dependency_names() + list(OPTIONAL):
        try:
            out[f"version.{name}"] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            if name not in OPTIONAL:
                out[f"version.{name}"] = ""
    return out


def _cmdline_param(cmdline: str | None, name: str) -> str:
    if cmdline is None:
        return UNAVAILABLE
    values = [arg.split("=", 1)[1] for arg in cmdline.split() if arg.startswith(name + "=")]
    return values[-1] if values else ""


def _governors(root: Path) -> str:
    """The scaling governor (one word if every CPU has the same, else ``cpuN=…`` pairs)."""
    found = {}
    for path in sorted((root / "sys/devices/system/cpu").glob("cpu[0-9]*/cpufreq/scaling_governor"),
                       key=lambda p: int(p.parent.parent.name[3:])):
        try:
            found[path.parent.parent.name] = path.read_text().strip()
        except OSError:
            continue
    if not found:
        return UNAVAILABLE
    if len(set(found.values())) == 1:
        return next(iter(found.values()))
    return ",".join(f"{cpu}={gov}" for cpu, gov in found.items())


def _limit(which: int) -> str:
    soft, _ = resource.getrlimit(which)
    return "unlimited" if soft == resource.RLIM_INFINITY else str(soft)


def host_facts(root: str | Path = "/", uname_version: str | None = None,
               release: str | None = None) -> dict[str, str]:
    """Kernel, CPU and limit facts as ``beamrig`` metadata (strings)."""
    root = Path(root)
    uname_version = platform.version() if uname_version is None else uname_version
    realtime_flag = _read(root, "/sys/kernel/realtime")
    preempt_rt = realtime_flag == "1" or "PREEMPT_RT" in uname_version.split()
    cmdline = _read(root, "/proc/cmdline")
    rt_runtime = _read(root, "/proc/sys/kernel/sched_rt_runtime_us")
    cpus = len(list((root / "sys/devices/system/cpu").glob("cpu[0-9]*")))
    return {
        "kernel.release": platform.release() if release is None else release,
        "kernel.version": uname_version,
        "kernel.preempt_rt": "yes" if preempt_rt else "no",
        "kernel.sched_rt_runtime_us": UNAVAILABLE if rt_runtime is None else rt_runtime,
        "cpu.count": str(cpus) if cpus else UNAVAILABLE,
        "cpu.governor": _governors(root),
        "cpu.isolated": _read(root, "/sys/devices/system/cpu/isolated") or "",
        "cpu.nohz_full": _read(root, "/sys/devices/system/cpu/nohz_full") or "",
        "kernel.cmdline.isolcpus": _cmdline_param(cmdline, "isolcpus"),
        "limits.rtprio": _limit(resource.RLIMIT_RTPRIO),
        "limits.memlock_bytes": _limit(resource.RLIMIT_MEMLOCK),
    }


def environment() -> dict[str, str]:
    """Versions and host facts: what :func:`~.metadata.run_metadata` adds to every log."""
    return {**versions(), **host_facts()}


#: The ``beamrig`` metadata keys of :func:`host_facts`, in the order ``log info`` shows them.
HOST_KEYS = ("kernel.release", "kernel.preempt_rt", "kernel.version", "kernel.sched_rt_runtime_us",
             "cpu.count", "cpu.governor", "cpu.isolated", "kernel.cmdline.isolcpus", "cpu.nohz_full",
             "limits.rtprio", "limits.memlock_bytes")
