"""Fixtures of the emulator runtime tests: servers on real ptys, pyserial hosts, a fake Device.

``FakeDevice`` implements the Device API the runtime drives (receive / advance / take_tx ...)
with just enough firmware to test the link: handshake, heartbeats, telemetry, DEVICE_STATUS with
the link counters, failsafe. ``make_server`` starts the real firmware unless asked for the fake.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

import pytest
import serial

import protocol as p
from firmware_emulator.runtime import EmulatorServer
from groundstation.link.handshake import hello as handshake_hello
from groundstation.link.session import HostSession

WAIT_S = 30.0
"""The host's default wait for a frame (wall-clock seconds). A wait ends when its frame arrives,
so this only bounds a failure: generous, for a machine loaded by the suite's xdist workers."""

# --- a fake firmware ---------------------------------------------------------------------------


@dataclass
class FakeConfig:
    telemetry_rate_hz: int = 100
    failsafe_timeout_ms: int = 500
    tx_capacity: int = 1024


class FakeDevice:
    """The Device API with a minimal firmware (no physics)."""

    def __init__(self, config: FakeConfig | None = None) -> None:
        self.config = config or FakeConfig()
        self.tick = 0
        self.host_echo_time_ms: int | None = None
        self._rx = bytearray()
        self._dec = p.StreamDecoder()
        self._enc = p.FrameEncoder()
        self._tx = bytearray()
        self.frames_rx = self.frames_tx = self.bytes_rx = self.bytes_tx = 0
        self.uart_overruns = self.tx_overflows = self.failsafe_events = 0
        self.failsafe = True  # at boot until the first HELLO / HEARTBEAT
        self._last_valid_ms = 0
        self.received: list[p.Message] = []
        self._status_due = True

    @property
    def time_ms(self) -> int:
        return self.tick // 10

    @property
    def tx_pending(self) -> int:
        return len(self._tx)

    def receive(self, data: bytes) -> None:
        self.bytes_rx += len(data)
        self._rx += data

    def note_uart_overruns(self, n: int) -> None:
        self.uart_overruns += n

    def take_tx(self, max_bytes: int) -> bytes:
        out = bytes(self._tx[:max_bytes])
        del self._tx[:max_bytes]
        self.bytes_tx += len(out)
        return out

    def _send(self, msg: p.Message) -> None:
        data = self._enc.encode(msg)
        if len(self._tx) + len(data) > self.config.tx_capacity:
            self.tx_overflows += 1
            return
        self._tx += data
        self.frames_tx += 1

    @property
    def state(self) -> int:
        return p.MoveState.FAILSAFE if self.failsafe else p.MoveState.IDLE

    @property
    def flags(self) -> int:
        return p.StatusFlags.FAILSAFE if self.failsafe else 0

    def _event(self, code: p.EventCode, text: str) -> None:
        self._send(
            p.Event(time_ms=self.time_ms, severity=p.Severity.INFO, code=code, value=0, text=text)
        )
        self._status_due = True

    def advance(self) -> None:
        now = self.time_ms
        if self._rx:
            items = self._dec.feed(bytes(self._rx))
            self._rx.clear()
            for item in items:
                if isinstance(item, p.Frame):
                    self._handle(item.msg, now)
        if not self.failsafe and now - self._last_valid_ms >= self.config.failsafe_timeout_ms:
            self.failsafe = True
            self.failsafe_events += 1
            self._event(p.EventCode.FAILSAFE_ENTERED, "failsafe")
        rate = self.config.telemetry_rate_hz
        if rate and (now // 10) % max(1, round(100 / rate)) == 0:
            self._send(p.Telemetry(time_ms=now, state=self.state, flags=self.flags))
        if now % 100 == 0:
            self._send(p.Heartbeat(time_ms=now, echo_time_ms=0, state=self.state, flags=self.flags))
        if now % 1000 == 0 or self._status_due:
            self._status_due = False
            self._send(self.status())
        self.tick += 100

    def status(self) -> p.DeviceStatus:
        return p.DeviceStatus(
            time_ms=self.time_ms,
            state=self.state,
            flags=self.flags,
            frames_rx=self.frames_rx,
            frames_tx=self.frames_tx,
            bytes_rx=self.bytes_rx,
            bytes_tx=self.bytes_tx,
            crc_errors=self._dec.stats.crc_errors,
            framing_errors=self._dec.stats.framing_errors,
            length_errors=self._dec.stats.length_errors,
            uart_overruns=self.uart_overruns,
            tx_overflows=self.tx_overflows,
            failsafe_events=self.failsafe_events,
        )

    def _handle(self, msg: p.Message, now: int) -> None:
        self.frames_rx += 1
        self.received.append(msg)
        self._last_valid_ms = now
        if isinstance(msg, p.Hello | p.Heartbeat):
            if isinstance(msg, p.Heartbeat):
                self.host_echo_time_ms = msg.echo_time_ms
            if self.failsafe:
                self.failsafe = False
                self._event(p.EventCode.FAILSAFE_CLEARED, "failsafe cleared")
        if isinstance(msg, p.Hello):
            self._send(
                p.DeviceInfo(
                    proto_major=p.PROTOCOL_MAJOR,
                    proto_minor=p.PROTOCOL_MINOR,
                    schema_hash=p.SCHEMA_HASH,
                    capabilities=int(p.Capability.LOCKSTEP | p.Capability.FAULT_INJECTION),
                    fw_major=0,
                    fw_minor=0,
                    fw_patch=1,
                    servo_period_us=10000,
                    firmware_name="fake",
                    board="test",
                )
            )
        elif msg.DEF.command:
            self._send(
                p.Ack(
                      request_id=msg.request_id,
                      command_id=msg.MSG_ID,
                      result=p.ResultCode.COMPLETED,
                      progress=100,
                      field=255,
                      detail=0,
                )
            )


# --- a pyserial host ---------------------------------------------------------------------------


class Host:
    """A pyserial client of the emulator on the ground station's :class:`HostSession`: a
    reader thread feeds it every chunk (keeping each frame and error) and runs its timers, so
    heartbeats echo the device time seen, per step of it and every 100 ms of wall time, as an
    accelerated emulator's host should. The handshake is done by hand (HELLO until
    DEVICE_INFO), so the session never starts one of its own (say after a reboot)."""

    def __init__(
        self,
        url: str,
        *,
        baud: int = 115200,
        echo_step_ms: int = 50,
        heartbeats: bool = True,
        name: str = "pytest",
    ) -> None:
        self.ser = serial.serial_for_url(url, baudrate=baud, timeout=0.02)
        self.session = HostSession(port=url, host_name=name, now=time.monotonic(),
                                   lockstep_step_ms=echo_step_ms)
        self.enc = self.session.encoder
        self.dec = self.session.decoder
        self.name = name
        self.frames: list[p.Frame] = []
        self.errors: list[Exception] = []
        self.cond = threading.Condition()
        self.wlock = threading.RLock()
        self.echo_step_ms = echo_step_ms
        self.heartbeats = threading.Event()
        if heartbeats:
            self.heartbeats.set()
        self._beating = False  # from the handshake's first heartbeat on
        self.bytes_read = 0
        self.bytes_written = 0
        self._closed = False
        self._thread = threading.Thread(target=self._reader, name="host-reader", daemon=True)
        self._thread.start()

    @property
    def seen_ms(self) -> int | None:
        """The latest device clock seen (None before any)."""
        return self.session.device_time_ms

    # writing (under wlock: the session's outbox, written at once)

    def _flush(self) -> None:
        data = self.session.data_to_send()
        if data:
            self.ser.write(data)
            self.bytes_written += len(data)

    def write(self, data: bytes) -> None:
        with self.wlock:
            self.session.send_raw(data)
            self._flush()

    def send(self, msg: p.Message, flags: int = 0) -> bytes:
        with self.wlock:
            data = self.session.send(msg, flags)
            self._flush()
        return data

    def heartbeat(self) -> None:
        with self.wlock:
            self._beating = True
            self.session.heartbeat.send_now()
            self._flush()

    def handshake(self, timeout: float = 20.0) -> p.DeviceInfo:
        """SPEC section 6: 0x00, HELLO, repeated every 250 ms until DEVICE_INFO."""
        mark = self.mark()
        self.write(b"\x00")
        deadline = time.monotonic() + timeout
        hello = handshake_hello(self.name)
        while time.monotonic() < deadline:
            self.send(hello)
            f = self.wait_msg(p.DeviceInfo, since=mark, timeout=0.25)
            if f is not None:
                self.heartbeat()
                return f.msg
        raise AssertionError("no DEVICE_INFO")

    # reading

    def _reader(self) -> None:
        session = self.session
        while not self._closed:
            try:
                data = self.ser.read(max(1, self.ser.in_waiting))
            except (serial.SerialException, OSError, TypeError, AttributeError):
                if self._closed:
                    return
                raise
            with self.wlock:
                session.heartbeat.enabled = self._beating and self.heartbeats.is_set()
                now = time.monotonic()
                events = session.feed(data, now) if data else []
                session.poll(now)
                try:
                    self._flush()
                except (serial.SerialException, OSError):
                    if self._closed:
                        return
                    raise
            if data:
                self.bytes_read += len(data)
                with self.cond:
                    for item in events:
                        if isinstance(item, p.Frame):
                            self.frames.append(item)
                        elif isinstance(item, p.FrameError):
                            self.errors.append(item)
                    self.cond.notify_all()

    def mark(self) -> int:
        with self.cond:
            return len(self.frames)

    def wait_for(
        self, pred: Callable[[p.Frame], bool], *, since: int = 0, timeout: float = WAIT_S
    ) -> p.Frame | None:
        deadline = time.monotonic() + timeout
        i = since
        with self.cond:
            while True:
                while i < len(self.frames):
                    f = self.frames[i]
                    i += 1
                    if pred(f):
                        return f
                left = deadline - time.monotonic()
                if left <= 0:
                    return None
                self.cond.wait(left)

    def wait_msg(
        self,
        cls: type,
        pred: Callable[[Any], bool] | None = None,
        *,
        since: int = 0,
        timeout: float = WAIT_S,
    ) -> p.Frame | None:
        return self.wait_for(
            lambda f: isinstance(f.msg, cls) and (pred is None or pred(f.msg)),
            since=since,
            timeout=timeout,
        )

    def command(self, msg: p.Message, *, timeout: float = 10.0, flags: int = 0) -> p.Ack:
        """Send a command and wait for its final ACK (SPEC section 8)."""
        mark = self.mark()
        self.send(msg, flags)
        f = self.wait_msg(p.Ack, lambda a: a.request_id == msg.request_id
                          and a.command_id == msg.MSG_ID and p.ResultCode(a.result).final,
                          since=mark, timeout=timeout)
        assert f is not None, f"no final ACK for {msg!r}"
        return f.msg

    def msgs(self, cls: type, since: int = 0) -> list[Any]:
        with self.cond:
            return [f.msg for f in self.frames[since:] if isinstance(f.msg, cls)]

    def close(self) -> None:
        self._closed = True
        self._thread.join(2.0)
        self.ser.close()


# --- fixtures ----------------------------------------------------------------------------------


def fake_factory(**cfg: Any) -> Callable[[Any], FakeDevice]:
    return lambda _config: FakeDevice(FakeConfig(**cfg))


@pytest.fixture
def fake_device() -> Callable[..., FakeDevice]:
    """Builds a FakeDevice: ``fake_device(telemetry_rate_hz=..., ...)``."""
    return lambda **cfg: FakeDevice(FakeConfig(**cfg))


@pytest.fixture
def make_server() -> Iterator[Callable[..., EmulatorServer]]:
    servers: list[EmulatorServer] = []

    def make(config: Any = None, *, fake: bool = False, fake_config: dict | None = None,
             seed: int = 0, hold_at: int | None = None, **kw: Any) -> EmulatorServer:
        """A started server on the real Device (the fake one with fake=True).

        ``hold_at`` is set before the clock starts: at max speed a hold set afterwards can
        come too late (1230 ms of the fake device's time pass in about 1.5 ms of wall time).
        """
        if fake:
            kw.setdefault("device_factory", fake_factory(**(fake_config or {})))
            config = config or FakeConfig()
        elif config is None:
            from firmware_emulator.config import EmulatorConfig

            config = EmulatorConfig(seed=seed)
        server = EmulatorServer(config, **kw)
        if hold_at is not None:
            server.hold_at(hold_at)
        server.start()
        servers.append(server)
        return server

    yield make
    for s in servers:
        s.stop()
        assert s.error is None, s.error


@pytest.fixture
def make_host() -> Iterator[Callable[..., Host]]:
    hosts: list[Host] = []

    def make(url: str, **kw: Any) -> Host:
        h = Host(url, **kw)
        hosts.append(h)
        return h

    yield make
    for h in hosts:
        h.close()
