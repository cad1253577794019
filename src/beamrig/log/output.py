"""Output files that never destroy data: no silent overwrite, no partial file, never the input.

Two ways to write a file:

* :func:`open_new` for a log written as the run goes (the live writer): the file is
  created exclusively (``O_EXCL``), so an existing file is refused even if it appears
  between the check and the open; ``overwrite=True`` truncates it instead.  Either way
  the open file holds an exclusive ``flock`` for as long as it is written, so two runs
  can never write one file: ``--force`` replaces a finished file only, never one that
  another run is still writing (:func:`refuse_busy`).
* :func:`atomic_output` for a file produced in one go from an input (``log recover``,
  ``log export``): it is written to a temporary file in the output's directory and
  renamed over the output only when complete, so a failure leaves no partial output
  and an output that *is* an input (same path, hard link, symlink) is refused before
  anything is opened (``os.path.samefile``).
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import BinaryIO

from ..errors import LogFormatError, OutputError, OutputExistsError


def refuse_existing(path: str | Path, overwrite: bool) -> None:
    """Raise :class:`~beamrig.errors.OutputExistsError` if ``path`` exists and not ``overwrite``."""
    path = Path(path)
    if path.is_dir():
        raise OutputExistsError(f"{path} is a directory, not a log file")
    if not overwrite and os.path.lexists(path):
        raise OutputExistsError(f"{path} exists already; use --force to overwrite it")


def refuse_busy(path: str | Path) -> None:
    """Raise :class:`~beamrig.errors.OutputExistsError` if another run is writing ``path``."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except FileNotFoundError:
        return
    try:
        _lock(fd, path)
    finally:
        os.close(fd)  # releases the probe's lock


def _lock(fd: int, path: str | Path) -> None:
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError as exc:
        if exc.errno not in (errno.EWOULDBLOCK, errno.EAGAIN):
            raise
        raise OutputExistsError(f"{path} is being written by another run; "
                                "--force replaces a finished log only") from exc


def open_new(path: str | Path, overwrite: bool = False) -> BinaryIO:
    """Open ``path`` for writing in binary mode, refusing an existing file unless ``overwrite``.

    The file is locked (``flock``, exclusive) until it is closed; with ``overwrite`` a
    file another run holds is refused, and only a file this call locked is truncated.
    """
    refuse_existing(path, overwrite)
    flags = os.O_WRONLY | os.O_CREAT | (0 if overwrite else os.O_EXCL)
    try:
        fd = os.open(path, flags, 0o666)
    except FileExistsError as exc:  # created between the check and the open
        raise OutputExistsError(f"{path} exists already; use --force to overwrite it") from exc
    try:
        _lock(fd, path)
        os.ftruncate(fd, 0)  # only now: the file is ours
        return open(fd, "wb", closefd=True)
    except BaseException:
        os.close(fd)
        raise


def check_writable(directory: str | Path, what: str) -> None:
    """Prove that ``directory`` can hold new files, or raise
    :class:`~beamrig.errors.OutputError` naming ``what`` (checked before a run starts,
    not found out after it).  Nothing is created: a directory that does not exist yet
    is judged by its nearest existing parent, where it would be made."""
    directory = Path(directory)
    probe = directory
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    try:
        if not probe.is_dir():
            raise NotADirectoryError(errno.ENOTDIR, f"{probe} is not a directory")
        fd, name = tempfile.mkstemp(prefix=".beamrig-probe.", dir=probe)
        os.close(fd)
        os.unlink(name)
    except OSError as exc:
        raise OutputError(f"{what} directory {directory} is not writable: "
                          f"{exc.strerror or exc}") from exc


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
