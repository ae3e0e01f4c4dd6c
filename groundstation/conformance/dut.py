"""The device under test: a raw protocol client on a transport, with a reader thread.

Everything the device sends is kept (bounded) with the host's receive time, so checks can wait
for a condition on the stream with a timeout instead of sleeping. The protocol side is the
ground station's own :class:`HostSession` (its decoder, encoder, request ids and heartbeat
schedule); the checks drive the handshake and commands by hand, so they never use its
handshake or command manager.
"""

from __future__ import annotations

import collections
import contextlib
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

from groundstation.errors import LinkError
from groundstation.link.session import HostSession
from groundstation.link.transport import Transport
from protocol import (
    PROTOCOL_MAJOR,
    PROTOCOL_MINOR,
    SCHEMA_HASH,
    Ack,
    Frame,
    FrameError,
    Heartbeat,
    Hello,
    Message,
    ResultCode,
    encode_frame,
)

#: Most frames a DUT keeps; a check needs seconds of history, not hours.
HISTORY = 20_000


@dataclass(frozen=True)
class Received:
    """One item from the device, in arrival order, stamped with the host's monotonic clock."""

    index: int
    host_time: float
    item: Frame | FrameError

    @property
    def msg(self) -> Message | None:
        return self.item.msg if isinstance(self.item, Frame) else None


class DeviceUnderTest:
    """A raw client: explicit sequence numbers, optional heartbeats, a searchable history."""

    def __init__(self, transport: Transport) -> None:
        self.transport = transport
        self.session = HostSession(port=transport.name, host_name="conformance",
                                   now=time.monotonic())
        self.decoder = self.session.decoder
        self._history: collections.deque[Received] = collections.deque(maxlen=HISTORY)
        self._count = 0
        self._cond = threading.Condition()
        self._stop = threading.Event()
        self._reader: threading.Thread | None = None
        self._beater: threading.Thread | None = None
        # HEARTBEAT.time_ms values we sent, newest last: what the device may echo (SPEC §7)
        self.heartbeat_times: collections.deque[int] = collections.deque(maxlen=HISTORY)
        self.write_lock = threading.RLock()
        # the ground station's own scheduler (SPEC §7): per 100 ms of wall time and per step
        # of device time seen; disabled until a check turns it on, off while testing silence
        self.heartbeat = self.session.heartbeat

    @property
    def device_time_ms(self) -> int:
        """The latest device clock seen (0 before any)."""
        t = self.session.device_time_ms
        return 0 if t is None else t

    # --- lifecycle -------------------------------------------------------------------------
    def start(self) -> None:
        self.transport.open()
        self.transport.discard_input()
        self._reader = threading.Thread(target=self._read_loop, name="dut-reader", daemon=True)
        self._reader.start()
        self._beater = threading.Thread(target=self._beat_loop, name="dut-heartbeat", daemon=True)
        self._beater.start()

    def close(self) -> None:
        self._stop.set()
        self.beating(False)
        for t in (self._beater, self._reader):
            if t is not None:
                t.join(timeout=2)
        self.transport.close()

    def __enter__(self) -> DeviceUnderTest:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- sending ---------------------------------------------------------------------------
    def request_id(self) -> int:
        return self.session.request_id()

    def next_seq(self) -> int:
        """Take the next sequence number (for a frame built by hand)."""
        with self.write_lock:
            encoder = self.session.encoder
            seq = encoder.seq
            encoder.seq = (seq + 1) & 0xFF
            return seq

    def _flush(self) -> None:
        """Write what the session queued (under the write lock)."""
        out = self.session.frames_to_send()
        if out:
            self.transport.write(b"".join(o.wire for o in out))
            self.heartbeat_times.extend(o.msg.time_ms for o in out if isinstance(o.msg, Heartbeat))

    def send_raw(self, data: bytes) -> None:
        with self.write_lock:
            self.session.send_raw(data)
            self._flush()

    def send(self, msg: Message, *, seq: int | None = None, flags: int = 0) -> None:
        with self.write_lock:
            if seq is None:
                self.session.send(msg, flags)
            else:  # a sequence number of the check's choosing: ours does not advance
                self.session.send_raw(encode_frame(msg, seq, flags))
                if isinstance(msg, Heartbeat):
                    self.heartbeat_times.append(msg.time_ms)
            self._flush()

    def beating(self, on: bool) -> None:
        """Send heartbeats, or go silent; under the write lock, so none is mid-write after."""
        with self.write_lock:
            self.heartbeat.enabled = on

    def hello(self) -> None:
        self.send(Hello(PROTOCOL_MAJOR, PROTOCOL_MINOR, SCHEMA_HASH, "conformance"))

    # --- receiving -------------------------------------------------------------------------
    @property
    def count(self) -> int:
        return self._count

    def since(self, index: int) -> list[Received]:
        with self._cond:
            return [r for r in self._history if r.index >= index]

    def wait_for(self, predicate: Callable[[Received], bool], timeout: float,
                 start: int | None = None) -> Received | None:
        """The first item from ``start`` on that satisfies ``predicate``, or None on timeout."""
        deadline = time.monotonic() + timeout
        index = self._count if start is None else start
        with self._cond:
            while True:
                for r in self._history:
                    if r.index >= index and predicate(r):
                        return r
                if self._history:
                    index = max(index, self._history[-1].index + 1)
                left = deadline - time.monotonic()
                if left <= 0:
                    return None
                self._cond.wait(left)

    def wait_msg(self, cls: type[Message], timeout: float, start: int | None = None,
                 where: Callable[[Message], bool] = lambda m: True) -> Message | None:
        r = self.wait_for(lambda r: isinstance(r.msg, cls) and where(r.msg), timeout, start)
        return None if r is None else r.msg

    def wait_ack(self, request_id: int, timeout: float, start: int | None = None,
                 final: bool = False) -> Ack | None:
        def match(m: Message) -> bool:
            return (isinstance(m, Ack) and m.request_id == request_id
                    and (not final or ResultCode(m.result).final))

        msg = self.wait_msg(Ack, timeout, start, match)
        return msg if isinstance(msg, Ack) else None

    def _read_loop(self) -> None:
        while not self._stop.is_set():
            try:
                chunk = self.transport.read()
            except LinkError:  # the port closed or failed: nothing more will arrive
                return
            if not chunk:
                continue
            now = time.monotonic()
            # under the write lock: the heartbeat the chunk may call for is sent from here, so
            # an emulator in lockstep is answered without a thread hop
            with self.write_lock:
                items = [e for e in self.session.feed(chunk, now)
                         if isinstance(e, Frame | FrameError)]
                self._flush_quietly()
            with self._cond:
                for item in items:
                    self._history.append(Received(self._count, now, item))
                    self._count += 1
                self._cond.notify_all()

    def _flush_quietly(self) -> None:
        # a dead port: the reader notices it, and the checks time out
        with contextlib.suppress(LinkError, OSError):
            self._flush()

    def _beat_loop(self) -> None:
        # The wall-clock half of SPEC §7: every 100 ms even when the device is silent.
        while not self._stop.wait(0.02):
            with self.write_lock:
                self.session.poll(time.monotonic())
                self._flush_quietly()
