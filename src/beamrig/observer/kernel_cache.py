"""On-disk cache of solved kernels, so a live loop starts without solving.

One ``.npz`` per key (ε, nodes, method, code version).  The code version is a hash
of the solver modules' source, so editing a solver invalidates its old entries.
Writes are atomic (temporary file in the same directory, then :func:`os.replace`),
so a concurrent reader sees a complete file or none.  A damaged entry is a miss,
and so is one larger than the largest grid's (:data:`MAX_ENTRY_BYTES`; checked on
the archive's directory before anything is read, so a tampered entry cannot make
the loader allocate more), which is also never written.
"""

from __future__ import annotations

import functools
import hashlib
import os
import tempfile
import warnings
import zipfile
from pathlib import Path

import numpy as np

from ..config import MAX_NODES
from . import kernel_characteristics, kernel_march

_SOLVERS = (kernel_march, kernel_characteristics)
#: An entry holds p (N×N) and p_y(x,0) (N) in float64; N ≤ MAX_NODES (13 MB), plus headers.
MAX_ENTRY_BYTES = 8 * (MAX_NODES * MAX_NODES + MAX_NODES) + 4096


def default_dir() -> Path:
    """``$BEAMRIG_CACHE_DIR`` if set, else ``~/.cache/beamrig/kernels``."""
    env = os.environ.get("BEAMRIG_CACHE_DIR")
    return Path(env) if env else Path.home() / ".cache" / "beamrig" / "kernels"


@functools.cache
def code_version() -> str:
    """Hash of the solvers' source files (12 hex digits), computed once per process."""
    digest = hashlib.sha256()
    for module in _SOLVERS:
        digest.update(Path(module.__file__).read_bytes())
    return digest.hexdigest()[:12]


def entry_path(directory: Path, eps: float, nodes: int, method: str) -> Path:
    """Cache file for one key; ε is spelled exactly (float.hex), not rounded."""
    return directory / f"kernel-{method}-eps{float(eps).hex()}-n{nodes}-{code_version()}.npz"


def load(path: Path) -> dict[str, np.ndarray] | None:
    """The arrays stored at ``path``, or None if absent, unreadable or oversized."""
    try:
        with zipfile.ZipFile(path) as archive:
            size = sum(info.file_size for info in archive.infolist())
        if size > MAX_ENTRY_BYTES:
            warnings.warn(f"kernel cache entry ignored ({path}): {size} bytes unpacked, more than "
                          f"the largest grid's {MAX_ENTRY_BYTES}", RuntimeWarning, stacklevel=2)
            return None
        with np.load(path, allow_pickle=False) as data:
            return {name: data[name] for name in data.files}
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
        return None


def store(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """Write atomically; failure to cache only warns (solving again is always possible)."""
    size = sum(np.asarray(a).nbytes for a in arrays.values())
    if size > MAX_ENTRY_BYTES:
        warnings.warn(f"kernel cache not written ({path}): {size} bytes, more than "
                      f"{MAX_ENTRY_BYTES}", RuntimeWarning, stacklevel=3)
        return
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".kernel-", suffix=".npz.tmp")
        try:
            with os.fdopen(fd, "wb") as handle:
                np.savez(handle, **arrays)
            os.replace(tmp, path)
        except BaseException:
            os.unlink(tmp)
            raise
    except OSError as exc:
        warnings.warn(f"kernel cache not written ({path}): {exc}", RuntimeWarning, stacklevel=3)
