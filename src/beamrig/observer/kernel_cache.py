"""On-disk cache of solved kernels, so a live loop starts without solving.

One ``.npz`` per key (ε, nodes, method, code version).  The code version is a hash
of the solver modules' source, so editing a solver invalidates its old entries.
Writes are atomic (temporary file in the same directory, then :func:`os.replace`),
so a concurrent reader sees a complete file or none.  A damaged entry is a miss.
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

from . import kernel_characteristics, kernel_march

_SOLVERS = (kernel_march, kernel_characteristics)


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
    """The arrays stored at ``path``, or None if absent or unreadable."""
    try:
        with np.load(path, allow_pickle=False) as data:
            return {name: data[name] for name in data.files}
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
        return None


def store(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """Write atomically; failure to cache only warns (solving again is always possible)."""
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
