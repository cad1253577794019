"""MCAP run logs: format (:mod:`.schema`), writing off the real-time path (:mod:`.writer`),
robust reading and recovery (:mod:`.reader`), summaries (:mod:`.info`), export (:mod:`.export`).

See ``docs/log-format.md``.
"""

from .reader import Event, LogContents, Series, read_log, recover
from .schema import STEP_FIELDS, STEP_NAMES
from .writer import LogWriter

__all__ = ["Event", "LogContents", "LogWriter", "STEP_FIELDS", "STEP_NAMES", "Series",
           "read_log", "recover"]
