"""Tests for ``tools/vcan-up`` and ``tools/vcan-vm``.

The fast tests run everywhere.  The VM tests boot a QEMU/TCG guest (≈ 7 s per
boot, Python 10-20x slower inside) and run only with ``BEAMRIG_TEST_VCAN_VM=1``;
they do not need vcan0 on the host, so they are not marked ``socketcan``.
"""

from __future__ import annotations

import importlib.machinery
import importlib.util
import lzma
import os
import platform
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

TOOLS = Path(__file__).resolve().parents[2] / "tools"
VCAN_UP = TOOLS / "vcan-up"
VCAN_VM = TOOLS / "vcan-vm"
# The host's real interpreter: the guest chroots into the host filesystem, so
# the same path works there (and skips pyenv's shell shims, slow under TCG).
PYTHON = sys.executable

needs_vm = pytest.mark.skipif(os.environ.get("BEAMRIG_TEST_VCAN_VM") != "1",
                              reason="boots a QEMU guest; set BEAMRIG_TEST_VCAN_VM=1 to run")


def _host_has_vcan() -> bool:
    modules = Path("/lib/modules") / platform.release()
    return Path("/sys/module/vcan").exists() or any(modules.rglob("vcan.ko*"))


def _load_vcan_vm():
    """Import the extensionless ``tools/vcan-vm`` script as a module."""
    loader = importlib.machinery.SourceFileLoader("vcan_vm", str(VCAN_VM))
    spec = importlib.util.spec_from_loader("vcan_vm", loader)
    module = importlib.util.module_from_spec(spec)
    loader.exec_module(module)
    return module


def _vcan_vm(*command: str, options: tuple[str, ...] = (), cwd: Path | None = None,
             env: dict[str, str] | None = None, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([str(VCAN_VM), *options, "--", *command], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=timeout)


# --- fast -----------------------------------------------------------------

@pytest.mark.skipif(_host_has_vcan(), reason="this host's kernel has vcan")
def test_vcan_up_without_vcan_fails_with_one_clear_line():
    result = subprocess.run([str(VCAN_UP)], capture_output=True, text=True, timeout=30)
    assert result.returncode == 1
    assert result.stdout == ""
    lines = result.stderr.splitlines()
    assert len(lines) == 1
    assert lines[0].startswith("vcan-up: this kernel has no vcan module (modprobe vcan: ")
    assert lines[0].endswith("; use tools/vcan-vm")


def test_vcan_vm_without_command_is_a_usage_error():
    result = subprocess.run([str(VCAN_VM), "--"], capture_output=True, text=True, timeout=30)
    assert result.returncode == 2
    assert "no COMMAND given" in result.stderr


def _fake_module(path: Path, depends: str, compress: bool = False) -> None:
    # Just enough of a .ko for the staging code: a .modinfo-style NUL-separated record.
    image = b"\x7fELF\0license=GPL\0depends=" + depends.encode() + b"\0vermagic=6.1\0"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(lzma.compress(image) if compress else image)


def test_stage_modules_orders_dependencies_first(tmp_path, monkeypatch):
    vcan_vm = _load_vcan_vm()
    root = tmp_path / "lib" / "modules" / "6.1.0-test"
    kernel = root / "kernel"
    _fake_module(kernel / "drivers" / "vcan.ko", "can-dev")
    _fake_module(kernel / "drivers" / "can-dev.ko.xz", "", compress=True)
    _fake_module(kernel / "net" / "can-raw.ko", "can")
    _fake_module(kernel / "net" / "can.ko", "")
    _fake_module(kernel / "fs" / "9p.ko", "9pnet,netfs")
    _fake_module(kernel / "net" / "9pnet.ko", "")
    # netfs is built in here, so it must be skipped rather than reported missing.
    (root / "modules.builtin").write_text("kernel/fs/netfs/netfs.ko\n")
    monkeypatch.setattr(vcan_vm, "GUEST_MODULES", ("9p", "can_raw", "vcan"))

    dest = tmp_path / "staged"
    dest.mkdir()
    vcan_vm._stage_modules(root, dest)

    staged = sorted(path.name for path in dest.iterdir())
    assert staged == ["01-9pnet.ko", "02-9p.ko", "03-can.ko", "04-can_raw.ko",
                      "05-can_dev.ko", "06-vcan.ko"]
    # Compressed modules are stored plain, because busybox insmod wants an ELF.
    assert (dest / "05-can_dev.ko").read_bytes().startswith(b"\x7fELF")


def test_stage_modules_reports_a_missing_module(tmp_path, monkeypatch):
    vcan_vm = _load_vcan_vm()
    root = tmp_path / "modules"
    _fake_module(root / "vcan.ko", "can-dev")
    monkeypatch.setattr(vcan_vm, "GUEST_MODULES", ("vcan",))
    with pytest.raises(vcan_vm.VmError, match="no module can_dev"):
        vcan_vm._stage_modules(root, tmp_path)


# --- in the VM ------------------------------------------------------------

@pytest.mark.slow
@needs_vm
def test_guest_binds_raw_can_sockets_and_output_is_only_the_commands():
    script = textwrap.dedent("""
        import socket, tempfile
        for iface in ("vcan0", "vcan1"):
            s = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
            s.bind((iface,))
            s.close()
        # An open, unlinked, truncated file (pytest's capture) fails on 9p;
        # TMPDIR must point at the guest's tmpfs.
        with tempfile.TemporaryFile() as scratch:
            scratch.write(b"x")
            scratch.truncate(0)
        print("ok")
        """)
    result = _vcan_vm(PYTHON, "-c", script)
    assert (result.returncode, result.stdout) == (0, "ok\n"), result.stderr


@pytest.mark.slow
@needs_vm
def test_vcan_up_in_the_guest_creates_and_repairs_interfaces():
    # vcan1 starts classic-CAN sized and down; vcan2 does not exist yet.
    script = (f"ip link set vcan1 down && ip link set vcan1 mtu 16 && {VCAN_UP} vcan2 && "
              f"{VCAN_UP} vcan2 vcan1 && for i in vcan1 vcan2; do "
              "echo $i $(cat /sys/class/net/$i/mtu) $(( $(cat /sys/class/net/$i/flags) & 1 )); done; "
              f"{VCAN_UP} lo")
    result = _vcan_vm("sh", "-c", script)
    assert result.returncode == 1  # lo is refused
    assert result.stdout.splitlines() == [
        "vcan-up: vcan2 up (mtu 72)", "vcan-up: vcan2 up (mtu 72)", "vcan-up: vcan1 up (mtu 72)",
        "vcan1 72 1", "vcan2 72 1"]
    assert result.stderr == "vcan-up: lo exists but is not a CAN interface\n"


@pytest.mark.slow
@needs_vm
def test_exit_status_cwd_stderr_and_env_reach_the_host(tmp_path):
    env = dict(os.environ, BEAMRIG_PROBE="passed in", BEAMRIG_NOT_PASSED="leaked")
    result = _vcan_vm("sh", "-c", 'pwd; echo "$BEAMRIG_PROBE|$BEAMRIG_NOT_PASSED|$NUMBA_CPU_NAME";'
                      ' echo to-stderr >&2; exit 3',
                      options=("--env", "BEAMRIG_PROBE"), cwd=tmp_path, env=env)
    assert result.returncode == 3
    assert result.stdout == f"{tmp_path}\npassed in||generic\n"
    assert result.stderr == "to-stderr\n"


@pytest.mark.slow
@needs_vm
def test_python_can_fd_round_trip_on_vcan0():
    script = textwrap.dedent("""
        import can
        with can.Bus(interface="socketcan", channel="vcan0", fd=True) as tx, \\
                can.Bus(interface="socketcan", channel="vcan0", fd=True) as rx:
            tx.send(can.Message(arbitration_id=0x123, data=bytes(range(12)),
                                is_extended_id=False, is_fd=True))
            got = rx.recv(timeout=10)
        print(got.arbitration_id, got.data.hex(), got.is_fd)
        """)
    result = _vcan_vm(PYTHON, "-c", script)
    assert result.returncode == 0, result.stderr
    assert result.stdout == f"291 {bytes(range(12)).hex()} True\n"


@pytest.mark.slow
@needs_vm
def test_timeout_kills_the_vm():
    result = _vcan_vm("sleep", "600", options=("--timeout", "10"))
    assert result.returncode == 124
    assert "timed out after 10 s" in result.stderr


@pytest.mark.slow
@needs_vm
def test_guest_reuses_numba_cache_compiled_on_the_host(tmp_path):
    (tmp_path / "kernel_module.py").write_text(textwrap.dedent("""
        import numba

        @numba.njit(cache=True)
        def _scale(a, x, out):
            for i in range(x.shape[0]):
                out[i] = a * x[i]
        """))
    probe = textwrap.dedent(f"""
        import sys
        import numpy as np
        sys.path.insert(0, {str(tmp_path)!r})
        import kernel_module
        kernel_module._scale(2.0, np.ones(3), np.empty(3))
        stats = kernel_module._scale.stats
        print(sum(stats.cache_hits.values()), sum(stats.cache_misses.values()))
        """)
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba-cache"), NUMBA_CPU_NAME="generic")
    on_host = subprocess.run([PYTHON, "-c", probe], env=env, capture_output=True, text=True, timeout=120)
    assert on_host.stdout == "0 1\n", on_host.stderr  # compiled and stored on the host
    in_guest = _vcan_vm(PYTHON, "-c", probe, env=env)
    assert in_guest.returncode == 0, in_guest.stderr
    assert in_guest.stdout == "1 0\n"  # loaded from the host's cache, not recompiled
