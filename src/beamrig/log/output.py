"""Output files that never destroy data: no silent overwrite, no partial file, never the input.

Two ways to write a file:

* :func:`open_new` for a log written as the run goes (the live writer): the file is
  created exclusively (``O_EXCL``), so an existing file is refused even if it appears
  between the check and the open; ``overwrite=True`` truncates it instead.
* :func:`atomic_output` for a file produced in one go from an input (``log recover``,
  ``log export``): it is written to a temporary file in the output's directory and
  renamed over the output only when complete, so a failure leaves no partial output
  and an output that *is* an input (same path, hard link, symlink) is refused before
  anything is opened (``os.path.samefile``).
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import BinaryIO

from ..errors import LogFormatError, OutputExistsError


def refuse_existing(path: str | Path, overwrite: bool) -> None:
    """Raise :class:`~beamrig.errors.OutputExistsError` if ``path`` exists and not ``overwrite``."""
    path = Path(path)
    if path.is_dir():
        raise OutputExistsError(f"{path} is a directory, not a log file")
    if not overwrite and os.path.lexists(path):
        raise OutputExistsError(f"{path} exists already; use --force to overwrite it")


def open_new(path: str | Path, overwrite: bool = False) -> BinaryIO:
    """Open ``path`` for writing in binary mode, refusing an existing file unless ``overwrite``."""
    refuse_existing(path, overwrite)
    try:
        return open(path, "wb" if overwrite else "xb")
    except FileExistsError as exc:  # created between the check and the open
        raise OutputExistsError(f"{path} exists already; use --force to overwrite it") from exc


def refuse_same_file(output: str | Path, inputs: Iterable[str | Path]) -> None:
    """Raise :class:`~beamrig.errors.LogFormatError` if ``output`` is one of ``inputs``.

    Same path, a hard link or a symlink of an input all count (``os.path.samefile``).
    """
    output = Path(output)
    if not output.exists():
        return
    for source in inputs:
        if os.path.samefile(output, source):
            raise LogFormatError(f"{output}: the output is the input {source} "
                                 f"(same file); choose another output")


@contextlib.contextmanager
def atomic_output(path: str | Path, *, inputs: Iterable[str | Path] = (),
                  overwrite: bool = True) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; it becomes ``path`` when the block succeeds.

    On any exception the temporary file is removed and ``path`` is left as it was.
    ``inputs`` are files ``path`` must not be (checked before anything is written).
    Without ``overwrite`` an existing ``path`` is refused, also one that appears while
    the block runs (the result is hard-linked into place, which never replaces a file).
    """
    path = Path(path)
    refuse_same_file(path, inputs)
    refuse_existing(path, overwrite)
    fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    os.close(fd)
    tmp = Path(name)
    try:
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes it private; outputs are not
        yield tmp
        if overwrite:
            os.replace(tmp, path)
        else:
            _link_new(tmp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)


def _link_new(tmp: Path, path: Path) -> None:
    try:
        os.link(tmp, path)
    except FileExistsError as exc:
        raise OutputExistsError(f"{path} exists already; use --force to overwrite it") from exc
    except OSError:  # no hard links on this file system: a checked rename instead
        refuse_existing(path, False)
        os.replace(tmp, path)


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask
