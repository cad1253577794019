"""Where numba caches beamrig's compiled kernels: one directory per version of the sources.

numba's on-disk cache (``cache=True``) is keyed by the file of the function it
compiled, not by the files of the kernels that function calls: after an upgrade
that changed only a callee (say ``observer/modal_step.py``), a cached caller
(``rig/control_step.py``'s fused step) would still run the *old* callee, silently.
So unless the user chose a cache directory (``NUMBA_CACHE_DIR``), the cache lives
under ``$XDG_CACHE_HOME/beamrig/numba/<key>``, the key a digest of every source
file's path, size and modification time: any change to any module starts a fresh
cache (a spurious miss costs one compilation, never a stale kernel).
"""

from __future__ import annotations

import hashlib
import os
import sys
from pathlib import Path


KEEP = 4  #: cache directories (source versions) kept side by side


def source_key(package_dir: Path) -> str:
    """Digest of the path and contents of every ``.py`` file of the package that uses numba."""
    digest = hashlib.sha256()
    for path in sorted(package_dir.rglob("*.py")):
        text = path.read_bytes()
        if b"numba" in text:
            digest.update(str(path.relative_to(package_dir)).encode() + b"\0" + text + b"\0")
    return digest.hexdigest()[:16]


def _prune(root: Path, keep: Path) -> None:
    """Remove all but the :data:`KEEP` most recently used cache directories."""
    import shutil

    dirs = sorted((d for d in root.iterdir() if d.is_dir()), key=lambda d: d.stat().st_mtime,
                  reverse=True)
    for old in [d for d in dirs if d != keep][KEEP - 1:]:
        shutil.rmtree(old, ignore_errors=True)


def versioned_dir(root: Path, package_dir: Path) -> Path:
    """``root/<source key>``, created and marked used; older versions beyond KEEP removed."""
    target = root / source_key(package_dir)
    fresh = not target.is_dir()
    target.mkdir(parents=True, exist_ok=True)
    os.utime(target)  # "recently used", for the pruning
    if fresh:
        _prune(root, target)
    return target


def use_versioned_cache() -> None:
    """Point ``NUMBA_CACHE_DIR`` at this source version's directory, unless already set.

    Must run before numba is imported (numba reads the variable once); child
    processes inherit it.  If the cache root cannot be created, numba's default
    (``__pycache__`` beside the sources) stays.
    """
    if os.environ.get("NUMBA_CACHE_DIR") or "numba" in sys.modules:
        return
    root = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "beamrig" / "numba"
    try:
        target = versioned_dir(root, Path(__file__).parent)
    except OSError:
        return
    os.environ["NUMBA_CACHE_DIR"] = str(target)
