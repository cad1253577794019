"""MCAP run logs: format (:mod:`.schema`), the file's head, batches and close record
(:mod:`.sink`), writing off the real-time path (:mod:`.writer`), robust reading and
recovery (:mod:`.reader`), summaries (:mod:`.info`), export (:mod:`.export`), outputs
that never destroy data (:mod:`.output`).

A leaf package: it imports nothing of ``rig/``, the model or the observer (replay is
:mod:`beamrig.replay`, the offline run log :mod:`beamrig.offline.log`).  See
``docs/log-format.md``.
"""

from .event import Event, EventName
from .reader import LogContents, Series, read_log, recover
from .schema import STEP_FIELDS, STEP_NAMES
from .writer import LogWriter

__all__ = ["Event", "EventName", "LogContents", "LogWriter", "STEP_FIELDS", "STEP_NAMES", "Series",
           "read_log", "recover"]
