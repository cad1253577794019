"""Allocator calls of the calling thread (``_alloc_counter.c``, compiled on first use)."""

from __future__ import annotations

import ctypes
import shutil
import subprocess
import sysconfig
import tempfile
from pathlib import Path

_SOURCE = Path(__file__).with_name("_alloc_counter.c")
_lib = None


def _load():
    global _lib
    if _lib is None:
        cc = shutil.which("cc") or shutil.which("gcc")
        if cc is None:
            raise RuntimeError("no C compiler (cc) to build the allocation counter")
        out = Path(tempfile.mkdtemp(prefix="beamrig-alloc-")) / "alloc_counter.so"
        subprocess.run([cc, "-O2", "-shared", "-fPIC", f"-I{sysconfig.get_paths()['include']}",
                        str(_SOURCE), "-o", str(out)], check=True, capture_output=True, timeout=120)
        _lib = ctypes.PyDLL(str(out))  # PyDLL: called with the GIL held
        _lib.beamrig_thread_allocations.restype = ctypes.c_ulonglong
        _lib.beamrig_install()
    return _lib


def thread_allocations() -> int:
    """Allocator calls (malloc, calloc, realloc; object and mem domains) of this thread
    since the counter was installed (the first call installs it and returns ~0)."""
    return _load().beamrig_thread_allocations()
