"""The numba cache is keyed by the kernels' sources: an edited callee never runs stale."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from beamrig import _numba_cache
from beamrig._numba_cache import KEEP, source_key, versioned_dir


def _package(tmp_path: Path) -> Path:
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "kernel.py").write_text("import numba\n@numba.njit(cache=True)\ndef f(x):\n    return x\n")
    (pkg / "sub" / "caller.py").write_text("import numba\nfrom ..kernel import f\n")
    (pkg / "plain.py").write_text("X = 1\n")
    return pkg


def test_key_follows_every_kernel_module_and_nothing_else(tmp_path):
    pkg = _package(tmp_path)
    key = source_key(pkg)
    (pkg / "plain.py").write_text("X = 2\n")  # no numba: same cache
    assert source_key(pkg) == key
    (pkg / "kernel.py").write_text((pkg / "kernel.py").read_text() + "# callee changed\n")
    assert source_key(pkg) != key  # the caller's cached machine code would be stale


def test_old_versions_are_pruned(tmp_path):
    pkg = _package(tmp_path)
    base = tmp_path / "cache"
    for i in range(KEEP + 3):
        (base / f"old{i}").mkdir(parents=True)
        os.utime(base / f"old{i}", (i, i))
    target = versioned_dir(base, pkg)
    left = sorted(d.name for d in base.iterdir())
    assert target == base / source_key(pkg) and target.name in left and len(left) == KEEP
    assert f"old{KEEP + 2}" in left and "old0" not in left  # the most recently used stay
    assert versioned_dir(base, pkg) == target  # the same sources: the same cache


def test_a_process_gets_the_versioned_directory_unless_one_is_chosen(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["XDG_CACHE_HOME"] = str(tmp_path)
    code = "import beamrig, os; print(os.environ['NUMBA_CACHE_DIR'])"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True).stdout.strip()
    key = source_key(Path(_numba_cache.__file__).parent)
    assert out == str(tmp_path / "beamrig" / "numba" / key)
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "mine")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == str(tmp_path / "mine")
