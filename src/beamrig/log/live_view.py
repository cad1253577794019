"""Live view: the log's channels served to Foxglove over WebSocket, off the real-time path.

A :class:`LiveServer` is a Foxglove WebSocket server (``foxglove-sdk``, the Foxglove
WebSocket protocol) advertising the channels of the MCAP log —
:data:`~beamrig.log.schema.TOPICS`: same topics, schema names, schema encodings and
text, message encodings — so one Foxglove layout serves a live run and its file, plus
the live-only ``/step`` envelope and batch (:data:`~.live_schema.LIVE_TOPICS`).

Where it runs: in the log writer process (:func:`open_sink` puts it beside the MCAP
sink, :class:`LiveTee` hands it every batch the writer copied out of the ring), or in
``beamrig replay --live``'s own process (:func:`stream_log`).  Never on the loop
thread: a client that connects, disconnects or stalls costs the loop nothing, and the
SDK keeps a bounded queue per client (``message_backlog_size``) and drops that
client's oldest messages when it fills, so a stalled client cannot stall the writer.

Decimation (live clients only; the log keeps every record): a topic listed in
:data:`LIVE_MAX_RATE_HZ` forwards at most one message per 1/rate window of log time
(the first message of each window), every other topic forwards everything.  CAN
topics keep one window per CAN ID, so every ID shows at its own rate up to the cap
(one window for the whole topic let the 1 kHz tip sensor hide the encoder, the drive's
status and the heartbeat).  A ``/step`` window is also sent whole, as its envelope
(min, max, mean of every field) and as a batch of every sample: the live-only
channels of :mod:`.live_schema`, so a plot shows a 41 Hz mode at 41 Hz, not aliased.

Subprotocol: foxglove-sdk 0.30 accepts ``foxglove.sdk.v1`` and ``foxglove.sdk.v1.1``
only (the Foxglove WebSocket protocol under its current names); a client offering
only the legacy name ``foxglove.websocket.v1`` (older Lichtblick releases,
``@foxglove/ws-protocol``'s default) is refused with HTTP 400, and the SDK has no
option to accept it.  The protocol has no authentication: the server binds 127.0.0.1
unless a host is given.
"""

from __future__ import annotations

import ipaddress
import logging
import socket
import struct
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from multiprocessing.connection import Connection
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..errors import BeamrigError
from .operator import OperatorAccess, OperatorGate
from .live_schema import LIVE_TOPICS, encode_batch, encode_envelope
from .schema import STEP_DTYPE, TOPIC_ID, TOPICS
from .sink import RECORD_HEADER, LogSink, McapSink, SinkSetup
from .event import EventName

if TYPE_CHECKING:  # the SDK loads only where a live view runs
    from foxglove import Capability, Parameter
    from foxglove.websocket import ChannelView, Client, ClientChannel, ServerListener

#: Most messages per second a live client gets, per topic (absent: every message).
#: ≥ 50 Hz keeps Foxglove's plots smooth; the shape is 41+ doubles per message.
LIVE_MAX_RATE_HZ = {"/step": 50.0, "/observer/shape": 20.0, "/can/rx": 200.0, "/can/tx": 200.0}
#: Per-client queue of the SDK (messages); full: that client's oldest are dropped.
BACKLOG = 1024
#: The SDK's log lines (e.g. "Invalid message from …", one per bad client frame): at
#: most one per logger and level in this time, the rest counted into the next one.
SDK_LOG_WINDOW_S = 1.0


class _RateLimited(logging.Filter):
    """Pass one record per (logger, level) per window; say how many were held back."""

    def __init__(self, window_s: float = SDK_LOG_WINDOW_S) -> None:
        super().__init__()
        self.window_s = window_s
        self._last: dict[tuple[str, int], float] = {}
        self._held: dict[tuple[str, int], int] = {}

    def filter(self, record: logging.LogRecord) -> bool:
        key = (record.name, record.levelno)
        now = time.monotonic()
        if now - self._last.get(key, -float("inf")) < self.window_s:
            self._held[key] = self._held.get(key, 0) + 1
            return False
        self._last[key] = now
        held = self._held.pop(key, 0)
        if held:
            record.msg, record.args = f"{record.getMessage()} (+{held} more like it)", None
        return True


def _quiet_sdk_logs() -> None:
    """Route the SDK's Python log records through one rate-limited stderr handler (once)."""
    logger = logging.getLogger("foxglove")
    if any(isinstance(f, _RateLimited) for h in logger.handlers for f in h.filters):
        return
    handler = logging.StreamHandler()
    handler.setFormatter(logging.Formatter("live view: %(message)s"))
    handler.addFilter(_RateLimited())
    logger.addHandler(handler)
    logger.propagate = False
DEFAULT_HOST = "127.0.0.1"
#: Subprotocols the server accepts (foxglove-sdk's; see the module docstring).
SUBPROTOCOLS = ("foxglove.sdk.v1", "foxglove.sdk.v1.1")
#: Distinct CAN IDs with their own window per topic; further IDs share one (a flood of
#: bogus IDs cannot grow the table without bound).
MAX_TRACKED_CAN_IDS = 4096
_CONFIG = TOPIC_ID["/config"]
_STEP = TOPIC_ID["/step"]
_CAN_TOPICS = frozenset((TOPIC_ID["/can/rx"], TOPIC_ID["/can/tx"]))
_CAN_ID = struct.Struct("<I")  # frame id at byte 20 of a can_msgs/msg/Frame payload
_CAN_ID_OFFSET, _CAN_EXTENDED_OFFSET = 20, 25


class LiveViewError(BeamrigError):
    """A ``--live`` address that is malformed or cannot be served."""


@dataclass(frozen=True)
class LiveAddress:
    """Where the live view listens."""

    host: str
    port: int  #: 1–65535 once :func:`resolve` ran (0 asks for a free port)
    #: what clients may do to the run (:mod:`.operator`); None: view only
    operator: OperatorAccess | None = None

    @property
    def url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"ws://{host}:{self.port}"

    @property
    def loopback(self) -> bool:
        """Only this host can connect (127.0.0.0/8, ::1, ``localhost``)."""
        if self.host == "localhost":
            return True
        try:
            return ipaddress.ip_address(self.host).is_loopback
        except ValueError:
            return False


def parse_address(text: str) -> LiveAddress:
    """``[HOST:]PORT`` (an IPv6 host in brackets: ``[::1]:8765``); host 127.0.0.1 by default."""
    host, sep, port_text = text.rpartition(":")
    if not sep:
        host = DEFAULT_HOST
    elif host.startswith("[") and host.endswith("]"):
        host = host[1:-1]
    elif not host or ":" in host:
        raise LiveViewError(f"--live {text!r}: expected [HOST:]PORT (IPv6 as [ADDR]:PORT)")
    try:
        port = int(port_text)
    except ValueError:
        port = -1
    if not 0 <= port <= 65535:
        raise LiveViewError(f"--live {text!r}: the port must be an integer 0–65535")
    return LiveAddress(host, port)


def resolve(address: LiveAddress) -> LiveAddress:
    """Check that ``address`` can be listened on (port 0: pick a free port) before the
    run starts, so a busy port is one error line, not a failed run."""
    try:
        infos = socket.getaddrinfo(address.host, address.port, type=socket.SOCK_STREAM)
        family, _, _, _, sockaddr = infos[0]
        with socket.socket(family, socket.SOCK_STREAM) as probe:
            probe.bind(sockaddr)
            port = probe.getsockname()[1]
    except OSError as exc:
        raise LiveViewError(f"--live {address.host}:{address.port}: cannot listen there "
                            f"({exc.strerror or exc})") from exc
    return LiveAddress(address.host, port, address.operator)


def _listener(config_wanted: threading.Event, subscribed: threading.Event,
              gate: OperatorGate | None) -> ServerListener:
    """Server callbacks (run on SDK threads): a client subscribed; it asked for ``/config``;
    the operator channels a client advertises and publishes on (``gate``)."""
    from foxglove.websocket import ServerListener

    class Listener(ServerListener):  # the protocol's other callbacks do nothing
        def on_subscribe(self, client: Client, channel: ChannelView) -> None:
            subscribed.set()
            if channel.topic == "/config":
                config_wanted.set()

        def on_client_advertise(self, client: Client, channel: ClientChannel) -> None:
            if gate is not None:
                gate.advertised(client.id, channel.id, channel.topic)

        def on_client_unadvertise(self, client: Client, client_channel_id: int) -> None:
            if gate is not None:
                gate.unadvertised(client.id, client_channel_id)

        def on_message_data(self, client: Client, client_channel_id: int, data: bytes) -> None:
            if gate is not None:
                gate.message(client.id, client_channel_id, bytes(data))

        def on_get_parameters(self, client: Client, param_names: list[str],
                              request_id: str | None = None) -> list[Parameter]:
            import foxglove

            values = gate.get_parameters(list(param_names)) if gate is not None else []
            return [foxglove.Parameter(n, value=v) for n, v in values]

        def on_set_parameters(self, client: Client, parameters: list[Parameter],
                              request_id: str | None = None) -> list[Parameter]:
            import foxglove

            if gate is None:
                return []
            values = gate.set_parameters(client.id, [(p.name, p.get_value()) for p in parameters])
            return [foxglove.Parameter(n, value=v) for n, v in values]

    return Listener()


class LiveServer:
    """A Foxglove WebSocket server with the log's channels.

    Parameters
    ----------
    address
        Host and port to listen on (port 0: any free one, see :attr:`port`).
    config_json
        The run's config, sent on ``/config`` again (stamped with the next message's
        log time) whenever a client subscribes to it: the log has it once, first, and a
        live client usually connects later.
    """

    def __init__(self, address: LiveAddress, config_json: str | None = None) -> None:
        import foxglove

        self.address = address
        self._config = config_json
        self._interval_ns = [int(1e9 / LIVE_MAX_RATE_HZ[t.topic]) if t.topic in LIVE_MAX_RATE_HZ
                             else 0 for t in TOPICS]
        self._window = [-1] * len(TOPICS)
        self._can_window: dict[tuple[int, int], int] = {}  # (topic, CAN ID) → last window
        self._step_rows: list[bytes] = []  # this /step window's records, for the live-only channels
        self._step_last_ns = 0
        self._config_wanted = threading.Event()
        self.subscribed = threading.Event()  #: set when a client first subscribes to a channel
        self._closed = False
        self.forwarded = 0  #: messages handed to the server
        _quiet_sdk_logs()  # a client that sends garbage must not flood the console
        self._context = foxglove.Context()  # our channels only, never the SDK's global one
        #: receives the operator gate's decisions (kind, who, message); set by :class:`LiveTee`.
        #: Until then (a client may connect while the file's head is written) they wait here.
        self.early_decisions: list[tuple[str, str, str]] = []
        self.on_operator: Callable[[str, str, str], None] = \
            lambda *decision: self.early_decisions.append(decision)
        access = address.operator
        gate = None
        capabilities: list[Capability] | None = None  # None: the SDK's defaults (view only)
        encodings: list[str] | None = None
        if access is not None and (access.stop or access.tuning):
            gate = OperatorGate(access, lambda: self.port,
                                lambda *decision: self.on_operator(*decision))
            capabilities = [foxglove.Capability.ClientPublish]  # the token (and the stop)
            if access.tuning:
                capabilities.append(foxglove.Capability.Parameters)
            encodings = ["json"]
        try:
            self._server = foxglove.start_server(
                name="beamrig", host=address.host, port=address.port, context=self._context,
                server_listener=_listener(self._config_wanted, self.subscribed, gate),
                message_backlog_size=BACKLOG, capabilities=capabilities,
                supported_encodings=encodings)
        except Exception as exc:  # the SDK raises its own error types
            raise LiveViewError(f"live view on {address.url}: {exc}") from exc
        channels = [
            foxglove.Channel(t.topic, message_encoding=t.message_encoding, context=self._context,
                             schema=foxglove.Schema(name=t.schema_name, encoding=t.schema_encoding,
                                                    data=t.schema.encode()))
            for t in TOPICS + LIVE_TOPICS]
        self._channels = channels[:len(TOPICS)]
        self._envelope, self._batch = channels[len(TOPICS):]

    @property
    def port(self) -> int:
        return self._server.port

    def publish(self, topic: int, log_time_ns: int, payload: bytes) -> None:
        """Forward one message of topic id ``topic`` unless its window (per CAN ID on
        the CAN topics) had one; a ``/step`` also joins its window's envelope and batch."""
        if self._config_wanted.is_set() and self._config is not None:
            self._config_wanted.clear()
            self._channels[_CONFIG].log(self._config.encode(), log_time=log_time_ns)
        if topic == _CONFIG:  # (a replayed log's) config: what a late subscriber gets
            self._config = payload.decode(errors="replace")
        interval = self._interval_ns[topic]
        if interval:
            window = log_time_ns // interval
            if topic == _STEP:
                self._collect_step(window, log_time_ns, payload)
            if window == self._last_window(topic, payload, window):
                return
        self._channels[topic].log(payload, log_time=log_time_ns)
        self.forwarded += 1

    def _last_window(self, topic: int, payload: bytes, window: int) -> int:
        """The window this topic (this CAN ID) last forwarded in; records ``window``."""
        if topic not in _CAN_TOPICS or len(payload) < _CAN_EXTENDED_OFFSET + 1:
            last, self._window[topic] = self._window[topic], window
            return last
        key = (topic, _CAN_ID.unpack_from(payload, _CAN_ID_OFFSET)[0]
               | payload[_CAN_EXTENDED_OFFSET] << 31)
        if key not in self._can_window and len(self._can_window) >= MAX_TRACKED_CAN_IDS:
            key = (topic, -1)
        last = self._can_window.get(key, -1)
        self._can_window[key] = window
        return last

    def _collect_step(self, window: int, log_time_ns: int, payload: bytes) -> None:
        if self._step_rows and window != self._window[_STEP]:
            self._send_step_window()
        if len(payload) == STEP_DTYPE.itemsize:  # an older log's other layout: not aggregated
            self._step_rows.append(payload)
            self._step_last_ns = log_time_ns

    def _send_step_window(self) -> None:
        """The collected window as envelope and batch, stamped with its last record's time."""
        rows, self._step_rows = np.frombuffer(b"".join(self._step_rows), STEP_DTYPE), []
        if self._envelope.has_sinks():
            self._envelope.log(encode_envelope(rows), log_time=self._step_last_ns)
        if self._batch.has_sinks():
            self._batch.log(encode_batch(rows), log_time=self._step_last_ns)

    def flush(self) -> None:
        """Send the ``/step`` window collected so far (the end of a stream has no next window)."""
        if self._step_rows:
            self._send_step_window()

    def write_batch(self, batch: bytes) -> None:
        """Publish every framed record of a writer batch (framing: :mod:`.sink`)."""
        pos, header, n = 0, RECORD_HEADER.size, len(batch)
        while pos < n:
            log_time, length, topic = RECORD_HEADER.unpack_from(batch, pos)
            pos += header
            self.publish(topic, log_time, batch[pos:pos + length])
            pos += length

    def close(self) -> None:
        """Stop serving (idempotent): clients see the connection close."""
        if self._closed:
            return
        self._closed = True
        self.flush()
        for channel in (*self._channels, self._envelope, self._batch):
            channel.close()
        self._server.stop()

    def __enter__(self) -> "LiveServer":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class LiveTee:
    """The writer process's sink with a live view beside it: the MCAP sink gets every
    batch first and in full; the live server gets it after (decimated).

    The operator's decisions (:mod:`.operator`, on the SDK's threads) become ``/events``
    entries here and a granted stop a note on ``notify`` to the controller's process;
    a lock keeps them apart from the writer thread's batches (both in this process:
    the loop never waits on it).
    """

    def __init__(self, sink: McapSink, live: LiveServer, notify: Connection | None = None) -> None:
        self.sink, self.live, self._notify = sink, live, notify
        self._lock = threading.Lock()
        self._finished = False
        live.on_operator = self.operator
        while live.early_decisions:  # made before the file was open: logged (and passed on) now
            self.operator(*live.early_decisions.pop(0))

    def write_batch(self, batch: bytes) -> None:
        with self._lock:
            self.sink.write_batch(batch)
        self.live.write_batch(batch)

    def flush(self) -> None:
        with self._lock:
            self.sink.flush()

    def note_dropped(self, dropped: int, force: bool = False) -> None:
        with self._lock:
            self.sink.note_dropped(dropped, force)

    def operator(self, kind: str, who: str, message: str) -> None:
        """Log an operator decision; pass a granted stop on to the controller."""
        name = {"stop": EventName.OPERATOR_STOP, "refused": EventName.OPERATOR_REFUSED,
                "tune": EventName.TUNE_REQUEST}.get(kind, EventName.OPERATOR_TOKEN).value
        level = "info" if kind in ("stop", "tune") or message == "token accepted" else "warning"
        with self._lock:
            if not self._finished:
                self.sink.event(level, name, f"{message}: {who}")
        if kind in ("stop", "tune") and self._notify is not None:
            note = f"stop {who}" if kind == "stop" else f"tune {message} {who}"
            try:
                self._notify.send_bytes(note.encode())
            except OSError:
                pass  # the controller's process is gone: nothing left to stop

    @property
    def closing(self) -> dict[str, dict[str, str]]:
        return self.sink.closing

    def finish(self, reason: str) -> None:
        try:
            with self._lock:
                self._finished = True
                self.sink.finish(reason)
        finally:
            self.live.close()

    def abandon(self) -> None:
        """A write failed: leave the file as a crash does (the writer process exits next)."""
        self.sink.abandon()


def open_sink(setup: SinkSetup, live: LiveAddress | None, notify: Connection | None = None) -> LogSink:
    """The writer process's sink: the MCAP file, with a live server if ``live`` is given
    (``notify``: where a granted operator stop is sent).

    The server starts first, so a failure to serve leaves no file behind.
    """
    if live is None:
        return McapSink(setup)
    server = LiveServer(live, setup.config_json)
    try:
        return LiveTee(McapSink(setup), server, notify)
    except BaseException:
        server.close()
        raise


def stream_log(path: str | Path, server: LiveServer, speed: float = 1.0, *,
               clock: Callable[[], float] = time.monotonic,
               sleep: Callable[[float], None] = time.sleep) -> int:
    """Send the messages of the log at ``path`` to ``server`` at ``speed`` × real time
    (in file order, paced by log time; a truncated log up to its last complete record).
    Returns how many messages were read.

    Message k waits until ``(t_k − t_0) / speed`` after the first one (no drift: the
    schedule is absolute, a late message is sent at once)."""
    from mcap.records import Channel, Message

    from .reader import RecordScan

    if not speed > 0:
        raise LiveViewError(f"--speed must be > 0, got {speed}")
    topic_of: dict[int, int] = {}
    start_wall: float | None = None
    start_log = 0
    count = 0
    for record in RecordScan(path):
        if isinstance(record, Channel) and record.topic in TOPIC_ID:
            topic_of[record.id] = TOPIC_ID[record.topic]
        elif isinstance(record, Message) and record.channel_id in topic_of:
            if start_wall is None:
                start_wall, start_log = clock(), record.log_time
            wait = start_wall + (record.log_time - start_log) / 1e9 / speed - clock()
            if wait > 0:
                sleep(wait)
            server.publish(topic_of[record.channel_id], record.log_time, record.data)
            count += 1
    server.flush()
    return count
