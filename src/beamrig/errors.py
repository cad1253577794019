"""One exception tree for beamrig: the CLI turns any of these into ``error: …``."""


class BeamrigError(Exception):
    """Base of every error beamrig raises on purpose (bad input, unsafe state)."""

    exit_status = 2  #: the CLI's exit status for it: a bad input


class ConfigError(BeamrigError, ValueError):
    """A configuration key is unknown, missing, mistyped or out of its bounds.

    ``ConfigError(key, message)``: :attr:`key` names what is wrong (a config key such as
    ``time.dt``, or a flag such as ``--faults drop``), :attr:`message` says why; the text
    is ``"key: message"`` (``"where: key: message"`` with ``where``, the file).  The one-text
    form ``ConfigError("key: message")`` is read the same way (its key is the text before
    the first ``": "``), so code that catches one asks ``exc.key``, never the text.
    """

    def __init__(self, key: str, message: str | None = None, *, where: str | None = None) -> None:
        if message is None:
            head, sep, tail = key.partition(": ")
            key, message = (head, tail) if sep else ("", key)
        self.key = key
        self.message = message
        self.where = where
        text = f"{key}: {message}" if key else message
        super().__init__(f"{where}: {text}" if where else text)

    def within(self, prefix: str) -> "ConfigError":
        """The same error with its key under ``prefix`` (a block's key: ``rig`` + ``cpu``)."""
        return ConfigError(f"{prefix}.{self.key}" if self.key else prefix, self.message, where=self.where)


class NumericsError(BeamrigError):
    """A parameter set would make the numerics unstable or ill-conditioned."""


class DivergenceError(NumericsError):
    """A computation went non-finite: a failed run, not a bad input (exit status 1)."""

    exit_status = 1


class ProtocolError(BeamrigError):
    """A CAN frame or bus specification is invalid."""


class StartupStopped(BeamrigError):
    """A stop was asked for (Ctrl-C, the run's stop request) while a node started up (a CiA
    402 drive homing): the start-up was aborted, the drive left disabled; no cycle ran."""

    exit_status = 1


class LogFormatError(BeamrigError):
    """A log file is corrupt, truncated beyond use or not a beamrig log."""


class OutputExistsError(BeamrigError, FileExistsError):
    """An output file exists already and overwriting it was not asked for (``--force``)."""


class RealtimeRefusedError(BeamrigError):
    """``rig.require_realtime``: a requested real-time setting was refused, so the node does
    not start (exit status 2: the machine or the user's rights do not fit the config)."""

    def __init__(self, refused: list[tuple[str, str]]) -> None:
        self.refused = refused  #: (setting, the OS's reason) for each refusal
        super().__init__("rig.require_realtime: refused to start, not every real-time setting was granted: "
                         + "; ".join(f"{name} refused ({reason})" for name, reason in refused))


class OutputError(BeamrigError):
    """An output (log, figure or report directory) cannot be written."""
