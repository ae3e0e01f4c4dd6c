"""The MCAP recorder: a link listener that writes raw frames, decoded JSON and poses.

Crash safety: mcap's :class:`~mcap.writer.Writer` keeps the open chunk in memory, so the
recorder uses small chunks (32 KiB) and calls ``Writer.flush()`` (mcap >= 1.6: it closes the
chunk in progress and flushes the stream) at least once a second from a background thread. A
SIGKILL therefore loses at most about the last second; ``groundstation recover`` rebuilds a
valid file from what is on disk. :meth:`Recorder.close` always ``finish()``-es the file.

A write that fails mid-session (the disk full, a USB stick pulled) must not take the link or
the move down with it: the recorder stops writing, keeps what reached the disk (recoverable,
like a killed recorder's file), tells ``on_write_error`` once, and says so in
:attr:`Recorder.write_error`. Only a recording that cannot even start raises.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import math
import os
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO, Any

from mcap.writer import CompressionType, Writer

from groundstation.errors import RecordingError
from groundstation.link.link import LinkListener, LinkState
from groundstation.recording import schemas as sc
from protocol import (
    PROTOCOL_MAJOR,
    PROTOCOL_MINOR,
    SCHEMA_HASH,
    DeviceInfo,
    Frame,
    FrameError,
    Message,
    MessageDef,
    SimTruth,
    Telemetry,
)

CHUNK_SIZE = 32 * 1024
FLUSH_INTERVAL_S = 1.0
_MDEG_TO_RAD = math.pi / 180e3
_LINK_STATE_SCHEMA = {
    "title": "gyrobot.LinkState", "type": "object",
    "description": "The ground station's view of the link (host-side, not from the device).",
    "properties": {"state": {"type": "string", "description": "closed, connecting, connected, "
                             "lost (nothing valid for 500 ms) or failed (port gone)."},
                   "reason": {"type": "string"}},
}
LINK_STATE_TOPIC = "/groundstation/link_state"


def default_path(label: str, directory: str | os.PathLike[str] = "logs",
                 now: _dt.datetime | None = None) -> Path:
    """``logs/2026-12-12T08-30-00_straight.mcap`` (local time, no colons for portability)."""
    now = now or _dt.datetime.now()
    return Path(directory) / f"{now.strftime('%Y-%m-%dT%H-%M-%S')}_{label}.mcap"


def _stringify(values: dict[str, Any]) -> dict[str, str]:
    return {str(k): v if isinstance(v, str) else json.dumps(v) for k, v in values.items()}


def session_metadata(command_line: str = "", **extra: Any) -> dict[str, str]:
    meta = {
        "protocol_major": str(PROTOCOL_MAJOR), "protocol_minor": str(PROTOCOL_MINOR),
        "schema_hash": f"0x{SCHEMA_HASH:08X}", "command_line": command_line,
        "started_at": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "recorder": "groundstation",
    }
    meta.update(_stringify(extra))
    return meta


def _pose(time_ms: int, x: float, y: float, theta: float) -> dict[str, Any]:
    return {
        "timestamp": {"sec": time_ms // 1000, "nsec": (time_ms % 1000) * 1_000_000},
        "frame_id": sc.ODOM_FRAME,
        "pose": {"position": {"x": x, "y": y, "z": 0.0},
                 "orientation": {"x": 0.0, "y": 0.0, "z": math.sin(theta / 2),
                                 "w": math.cos(theta / 2)}},
    }


class Recorder(LinkListener):
    """Records everything a :class:`Link` receives and sends into one MCAP file."""

    def __init__(self, path: str | os.PathLike[str], *, command_line: str = "",
                 metadata: dict[str, dict[str, Any]] | None = None,
                 chunk_size: int = CHUNK_SIZE, flush_interval_s: float = FLUSH_INTERVAL_S,
                 compression: CompressionType = CompressionType.ZSTD, decoded: bool = True,
                 poses: bool = True,
                 on_write_error: Callable[[str], None] | None = None) -> None:
        self.path = Path(path)
        self.on_write_error = on_write_error
        #: Why the recording stopped early ("No space left on device after 1234 messages").
        self.write_error: str | None = None
        self.flush_interval_s = flush_interval_s
        self.decoded = decoded
        self.poses = poses
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file: IO[bytes] = open(self.path, "wb")  # noqa: SIM115 - closed in close()
        except OSError as exc:
            raise RecordingError(f"{self.path}: {exc.strerror or exc}") from None
        self._lock = threading.Lock()
        self._channels: dict[str, int] = {}
        self._schemas: dict[str, int] = {}
        self._device_time_ns = 0
        self._device_info_written = False
        self._closed = False
        self.messages = 0
        self.last_flush = time.monotonic()
        try:
            self._start(chunk_size, compression, command_line, metadata or {})
        except OSError as exc:
            with contextlib.suppress(OSError):
                self._file.close()
            raise RecordingError(f"{self.path}: cannot record: {exc.strerror or exc}") from None
        self._stop = threading.Event()
        self._flusher = threading.Thread(target=self._flush_loop, name="gs-recorder-flush",
                                         daemon=True)
        self._flusher.start()

    def _start(self, chunk_size: int, compression: CompressionType, command_line: str,
               metadata: dict[str, dict[str, Any]]) -> None:
        self._writer = Writer(self._file, chunk_size=chunk_size, compression=compression)
        self._writer.start(profile=sc.PROFILE, library="groundstation")
        self._raw_schema = self._writer.register_schema(
            sc.RAW_SCHEMA_NAME, sc.RAW_SCHEMA_ENCODING, sc.raw_schema_bytes())
        self._raw_rx = self._writer.register_channel(sc.RAW_RX, sc.RAW_ENCODING,
                                                     self._raw_schema, {"direction": "rx"})
        self._raw_tx = self._writer.register_channel(sc.RAW_TX, sc.RAW_ENCODING,
                                                     self._raw_schema, {"direction": "tx"})
        self._writer.add_metadata("session", session_metadata(command_line))
        for name, values in metadata.items():
            self._writer.add_metadata(name, _stringify(values))
        self._writer.flush()

    @property
    def _stopped(self) -> bool:
        return self._closed or self.write_error is not None

    @contextlib.contextmanager
    def _writing(self) -> Iterator[None]:
        """Around every write (under the lock): the first OSError stops the recording."""
        try:
            yield
        except OSError as exc:
            self.write_error = (f"{exc.strerror or exc} after {self.messages} messages; "
                                "the recording stops here and is recoverable")
            if self.on_write_error is not None:
                with contextlib.suppress(Exception):  # a broken callback must not hide it
                    self.on_write_error(f"{self.path}: {self.write_error}")

    # --- channels -----------------------------------------------------------------------------

    def _schema(self, name: str, data: bytes) -> int:
        sid = self._schemas.get(name)
        if sid is None:
            sid = self._writer.register_schema(name, "jsonschema", data)
            self._schemas[name] = sid
        return sid

    def _json_channel(self, topic: str, mdef: MessageDef) -> int:
        cid = self._channels.get(topic)
        if cid is None:
            sid = self._schema(sc.schema_name(mdef), sc.message_schema_bytes(mdef))
            cid = self._writer.register_channel(topic, "json", sid)
            self._channels[topic] = cid
        return cid

    def _pose_channel(self, topic: str) -> int:
        cid = self._channels.get(topic)
        if cid is None:
            sid = self._schema(sc.POSE_SCHEMA_NAME, sc.pose_schema_bytes())
            cid = self._writer.register_channel(topic, "json", sid)
            self._channels[topic] = cid
        return cid

    def _add(self, channel: int, t_ns: int, data: bytes, publish_ns: int, seq: int = 0) -> None:
        self._writer.add_message(channel, t_ns, data, publish_ns, seq)
        self.messages += 1

    # --- listener -----------------------------------------------------------------------------

    def on_frame(self, frame: Frame, t_ns: int) -> None:
        msg = frame.msg
        time_ms = getattr(msg, "time_ms", None)
        with self._lock, self._writing():
            if self._stopped:
                return
            if time_ms is not None:
                self._device_time_ns = time_ms * 1_000_000
            pub = self._device_time_ns
            self._add(self._raw_rx, t_ns, frame.encoded + b"\x00", pub, frame.seq)
            if self.decoded:
                self._decoded(msg, True, t_ns, pub, frame.seq)
            if self.poses:
                if isinstance(msg, Telemetry):
                    pose = _pose(msg.time_ms, msg.x_mm / 1e3, msg.y_mm / 1e3,
                                 msg.theta_mdeg * _MDEG_TO_RAD)
                    self._add(self._pose_channel(sc.POSE_ODOM), t_ns,
                              json.dumps(pose).encode(), pub)
                elif isinstance(msg, SimTruth):
                    pose = _pose(msg.time_ms, msg.x_um / 1e6, msg.y_um / 1e6,
                                 msg.theta_mdeg * _MDEG_TO_RAD)
                    self._add(self._pose_channel(sc.POSE_TRUTH), t_ns,
                              json.dumps(pose).encode(), pub)
            if isinstance(msg, DeviceInfo) and not self._device_info_written:
                self._device_info_written = True
                self._writer.add_metadata("device_info", _stringify(msg.as_dict()))

    def on_error(self, error: FrameError, t_ns: int) -> None:
        if not error.raw:
            return
        with self._lock, self._writing():
            if not self._stopped:
                self._add(self._raw_rx, t_ns, error.raw + b"\x00", self._device_time_ns)

    def on_tx(self, msg: Message, wire: bytes, flags: int, t_ns: int) -> None:
        with self._lock, self._writing():
            if self._stopped:
                return
            seq = wire_seq(wire)
            self._add(self._raw_tx, t_ns, wire, self._device_time_ns, seq)
            if self.decoded:
                self._decoded(msg, False, t_ns, self._device_time_ns, seq)

    def on_state(self, state: LinkState, reason: str) -> None:
        with self._lock, self._writing():
            if self._stopped:
                return
            cid = self._channels.get(LINK_STATE_TOPIC)
            if cid is None:
                sid = self._schema("gyrobot.LinkState",
                                   json.dumps(_LINK_STATE_SCHEMA).encode("utf-8"))
                cid = self._writer.register_channel(LINK_STATE_TOPIC, "json", sid)
                self._channels[LINK_STATE_TOPIC] = cid
            data = json.dumps({"state": state.value, "reason": reason}).encode()
            self._add(cid, time.time_ns(), data, self._device_time_ns)

    def _decoded(self, msg: Message, received: bool, t_ns: int, pub: int, seq: int) -> None:
        mdef = msg.DEF
        cid = self._json_channel(sc.topic_for(mdef, received), mdef)
        self._add(cid, t_ns, json.dumps(msg.as_dict(), separators=(",", ":")).encode(), pub,
                  seq)

    # --- metadata, flushing, closing ----------------------------------------------------------

    def add_metadata(self, name: str, values: dict[str, Any]) -> None:
        """Add a metadata record (values are stored as strings; non-strings as JSON)."""
        with self._lock, self._writing():
            if not self._stopped:
                if name == "device_info":
                    self._device_info_written = True
                self._writer.add_metadata(name, _stringify(values))

    def flush(self) -> None:
        """Close the chunk in progress and push everything to the OS (survives a SIGKILL)."""
        with self._lock, self._writing():
            if self._stopped:
                return
            self._writer.flush()
            self.last_flush = time.monotonic()

    def _flush_loop(self) -> None:
        while not self._stop.wait(self.flush_interval_s) and self.write_error is None:
            self.flush()

    def close(self) -> None:
        """Finish the file (summary, indexes, footer) and close it. Idempotent."""
        self._stop.set()
        with self._lock:
            if self._closed:
                return
            self._closed = True
            if self.write_error is None:
                try:
                    with self._writing():
                        self._writer.finish()
                finally:
                    with self._writing():
                        self._file.close()
            # after a failed write: keep what is on disk as it is (finish() would only write
            # an index of chunks that never got there); closing must not raise a second time
            with contextlib.suppress(OSError):
                self._file.close()
        if self._flusher is not threading.current_thread():
            self._flusher.join(2)

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def wire_seq(wire: bytes) -> int:
    """The sequence number inside a frame's wire bytes (0 if it cannot be read)."""
    from protocol import FrameError, decode_frame

    try:
        return decode_frame(wire.rstrip(b"\x00")).seq
    except FrameError:
        return 0
