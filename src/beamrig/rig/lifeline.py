"""A child node dies with the process that started it (``beamrig demo`` → ``beamrig plant``).

Two mechanisms, because either alone has a gap:

* :func:`die_with_parent`, run in the child between ``fork`` and ``exec``
  (``subprocess.Popen(preexec_fn=…)``), asks Linux for ``SIGTERM`` when the parent
  dies (``prctl(PR_SET_PDEATHSIG)``; it survives ``exec``).  Nothing of the kind
  exists elsewhere, and a parent that dies before the call is missed.
* :class:`ParentWatch`: the parent passes its PID in :data:`PARENT_PID_ENV`; the
  child checks now and then that it is still its parent (``os.getppid()`` changes
  when the child is re-parented to init or a subreaper).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import signal
import sys

__all__ = ["PARENT_PID_ENV", "ParentWatch", "child_environment", "die_with_parent"]

PARENT_PID_ENV = "BEAMRIG_PARENT_PID"
_PR_SET_PDEATHSIG = 1


def die_with_parent(signum: int = signal.SIGTERM) -> None:
    """In a child before ``exec``: get ``signum`` when the parent dies (Linux; else nothing)."""
    if not sys.platform.startswith("linux"):
        return
    libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
    libc.prctl(_PR_SET_PDEATHSIG, ctypes.c_ulong(signum), 0, 0, 0)


def child_environment() -> dict[str, str]:
    """``os.environ`` plus this process's PID for the child's :class:`ParentWatch`."""
    return {**os.environ, PARENT_PID_ENV: str(os.getpid())}


class ParentWatch:
    """Is the process that started this one still alive (and still its parent)?"""

    def __init__(self, pid: int) -> None:
        self.pid = pid

    @classmethod
    def from_environment(cls) -> "ParentWatch | None":
        """The watch for :data:`PARENT_PID_ENV`, or None when no parent asked for one."""
        try:
            pid = int(os.environ.get(PARENT_PID_ENV, ""))
        except ValueError:
            return None
        return cls(pid) if pid > 1 else None

    def alive(self) -> bool:
        return os.getppid() == self.pid
