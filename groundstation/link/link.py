"""The link: one transport, its reader and service threads, and everything that runs on them.

:class:`Link` ties a :class:`Transport` to the protocol: the reader thread feeds each chunk to a
:class:`protocol.StreamDecoder` and dispatches every frame to the handshake, the command
manager, the heartbeat clock, the :class:`Store` and then to listeners (a recorder, a UI
queue). A service thread sends wall-clock heartbeats, runs command retries and notices a lost
link. Nothing needs asyncio; a UI polls the store or drains a :class:`QueueListener`.
"""

from __future__ import annotations

import contextlib
import enum
import queue
import threading
import time
from collections.abc import Callable, Iterable

from groundstation.errors import (
    DeviceRebooted,
    GroundStationError,
    HandshakeError,
    LinkClosed,
    LinkError,
    ParamError,
)
from groundstation.link.commands import CommandHandle, CommandManager
from groundstation.link.handshake import (
    HELLO_ATTEMPTS,
    HELLO_BUDGET_S,
    HELLO_INTERVAL_S,
    HOST_NAME,
    HandshakeWaiter,
    run_handshake,
)
from groundstation.link.heartbeat import HEARTBEAT_PERIOD_S, LOCKSTEP_STEP_MS, HeartbeatService
from groundstation.link.reader import ReaderThread
from groundstation.link.stats import LinkStats
from groundstation.link.transport import Transport
from groundstation.store import Store
from protocol import (
    PARAMS_BY_ID,
    PARAMS_BY_NAME,
    Ack,
    Capability,
    CmdCalibrate,
    CmdClearEstop,
    CmdEstop,
    CmdPolygon,
    CmdResetPose,
    CmdSetTelemetryRate,
    CmdStop,
    CmdStraight,
    CmdTurn,
    CrcError,
    DeviceInfo,
    Frame,
    FrameEncoder,
    FrameError,
    FramingError,
    Heartbeat,
    LengthError,
    Message,
    MoveProgress,
    MoveResult,
    ParamGet,
    ParamList,
    ParamSet,
    ParamValue,
    Severity,
    StreamDecoder,
    VersionError,
)
from protocol.messages import clock_ms

LINK_LOST_S = 0.5
SERVICE_PERIOD_S = 0.02
REBOOT_MARGIN_MS = 200  # device time going back by more than this means it rebooted
_U32 = 0xFFFFFFFF


class LinkState(enum.StrEnum):
    CLOSED = "closed"
    CONNECTING = "connecting"
    CONNECTED = "connected"
    LOST = "lost"  # nothing valid for 500 ms; recovers by itself when frames return
    FAILED = "failed"  # the port went away


class LinkListener:
    """Base class of things that want every frame; all methods are optional no-ops.

    ``on_frame``/``on_error`` run on the reader thread, ``on_tx`` on whichever thread sent
    (in send order), ``on_state`` on the thread that changed the state. Keep them quick.
    """

    def on_frame(self, frame: Frame, t_ns: int) -> None:
        """A valid frame arrived at host time ``t_ns`` (ns, Unix)."""

    def on_error(self, error: FrameError, t_ns: int) -> None:
        """A bad frame (CRC, framing, length, version, unknown id) arrived."""

    def on_tx(self, msg: Message, wire: bytes, flags: int, t_ns: int) -> None:
        """A frame was sent; ``wire`` is its bytes on the wire, delimiter included."""

    def on_state(self, state: LinkState, reason: str) -> None:
        """The link changed state."""


class QueueListener(LinkListener):
    """Puts ``(kind, payload, t_ns)`` items on a bounded queue for a UI thread to drain.

    kinds: ``"rx"`` (Frame), ``"error"`` (FrameError), ``"tx"`` (Message), ``"state"``
    (LinkState, reason). When the queue is full the item is dropped and counted (a UI that
    cannot keep up must not stall the reader); the Store still has everything.
    """

    def __init__(self, maxsize: int = 10_000, *, tx: bool = False) -> None:
        self.queue: queue.Queue[tuple[str, object, int]] = queue.Queue(maxsize)
        self.dropped = 0
        self._tx = tx

    def _put(self, item: tuple[str, object, int]) -> None:
        try:
            self.queue.put_nowait(item)
        except queue.Full:
            self.dropped += 1

    def on_frame(self, frame: Frame, t_ns: int) -> None:
        self._put(("rx", frame, t_ns))

    def on_error(self, error: FrameError, t_ns: int) -> None:
        self._put(("error", error, t_ns))

    def on_tx(self, msg: Message, wire: bytes, flags: int, t_ns: int) -> None:
        if self._tx:
            self._put(("tx", msg, t_ns))

    def on_state(self, state: LinkState, reason: str) -> None:
        self._put(("state", (state, reason), time.time_ns()))

    def drain(self, max_items: int | None = None) -> list[tuple[str, object, int]]:
        """Everything waiting (up to ``max_items``), without blocking."""
        out: list[tuple[str, object, int]] = []
        while max_items is None or len(out) < max_items:
            try:
                out.append(self.queue.get_nowait())
            except queue.Empty:
                break
        return out


class Link:
    """A session with one device over one transport. Use as a context manager or open/close."""

    def __init__(self, transport: Transport, *, store: Store | None = None,
                 listeners: Iterable[LinkListener] = (), host_name: str = HOST_NAME,
                 lost_after_s: float = LINK_LOST_S,
                 heartbeat_period_s: float = HEARTBEAT_PERIOD_S,
                 lockstep_step_ms: int = LOCKSTEP_STEP_MS,
                 handshake_attempts: int | None = HELLO_ATTEMPTS,
                 handshake_budget_s: float = HELLO_BUDGET_S,
                 handshake_interval_s: float = HELLO_INTERVAL_S,
                 command_options: dict[str, float] | None = None) -> None:
        self.transport = transport
        self.store = store if store is not None else Store()
        self.host_name = host_name
        self.lost_after_s = lost_after_s
        self.handshake_attempts = handshake_attempts
        self.handshake_budget_s = handshake_budget_s
        self.handshake_interval_s = handshake_interval_s
        self._listeners: list[LinkListener] = list(listeners)
        self._decoder = StreamDecoder()
        self._encoder = FrameEncoder()
        self._tx_lock = threading.Lock()
        self.stats = LinkStats(self._decoder.stats)
        self.heartbeat = HeartbeatService(self.send, period_s=heartbeat_period_s,
                                          lockstep_step_ms=lockstep_step_ms)
        self.commands = CommandManager(self.send, self.stats, **(command_options or {}))
        self.commands.on_event = self._command_event
        self._waiter = HandshakeWaiter()
        self._reader: ReaderThread | None = None
        self._service: threading.Thread | None = None
        self._stop = threading.Event()
        self.state = LinkState.CLOSED
        self.device_info: DeviceInfo | None = None
        self.warnings: list[str] = []
        self.error: BaseException | None = None
        self._last_valid = 0.0
        self._lost_since = 0.0
        self._device_time: int | None = None
        self._rehandshake = False
        self._listener_errors = 0
        self._synced = False  # the first run after opening may be the tail of a frame
        self._rebase = False
        self.startup_fragments = 0

    # --- lifecycle ----------------------------------------------------------------------------

    @property
    def port(self) -> str:
        return self.transport.name

    def __enter__(self) -> Link:
        if self.state == LinkState.CLOSED:
            self.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def open(self, *, handshake: bool = True) -> DeviceInfo | None:
        """Open the port, start the threads and (by default) run the handshake.

        Raises :class:`PortError` or a :class:`HandshakeError`; the link is closed again then.
        """
        self._set_state(LinkState.CONNECTING, f"opening {self.port}")
        try:
            self.transport.open()
        except BaseException:
            self._set_state(LinkState.CLOSED, "port not opened")
            raise
        self.transport.discard_input()
        self._synced = False
        self._stop.clear()
        self._last_valid = time.monotonic()
        self._reader = ReaderThread(self.transport, self)
        self._reader.start()
        self._service = threading.Thread(target=self._service_loop, name="gs-service",
                                         daemon=True)
        self._service.start()
        if not handshake:
            self._set_state(LinkState.CONNECTED, "opened without handshake")
            return None
        try:
            return self.handshake()
        except BaseException:
            self.close()
            raise

    def handshake(self) -> DeviceInfo:
        """Run SPEC §6 (HELLO until DEVICE_INFO), then start heartbeats."""
        with self._tx_lock:
            self.transport.write(b"\x00")  # ends any partial frame the device holds (SPEC §3)
        stats = self.stats.rx
        info, warnings = run_handshake(
            self.port, self.send, self._waiter, lambda: (stats.bytes, stats.frames),
            attempts=self.handshake_attempts, interval=self.handshake_interval_s,
            budget_s=self.handshake_budget_s, host_name=self.host_name,
            device_ms=lambda: self._device_time)
        self.device_info = info
        self.warnings = warnings
        # 1.1 advertises LOCKSTEP exactly when it is in force (SPEC §7); 1.0 always did
        self.heartbeat.lockstep_possible = bool(
            info.proto_minor < 1 or info.capabilities & Capability.LOCKSTEP)
        for text in warnings:
            self.store.note(Severity.WARNING, "SCHEMA", text)
        self.heartbeat.enabled = True
        self.heartbeat.send_now()
        self._last_valid = time.monotonic()
        self.store.note(Severity.INFO, "HANDSHAKE",
                        f"{info.firmware_name} {info.fw_major}.{info.fw_minor}.{info.fw_patch} "
                        f"on {info.board}, protocol {info.proto_major}.{info.proto_minor}")
        self._set_state(LinkState.CONNECTED, "handshake done")
        return info

    def close(self) -> None:
        """Stop the threads, close the port and fail commands still in flight."""
        if self.state == LinkState.CLOSED and self._reader is None:
            return
        self._stop.set()
        self.heartbeat.enabled = False
        if self._reader is not None:
            self._reader.stop()
        self.transport.close()
        for thread in (self._reader, self._service):
            if thread is not None and thread is not threading.current_thread():
                thread.join(2.0)
        self._reader = self._service = None
        self.commands.fail_all(LinkClosed(f"{self.port}: link closed"))
        self._set_state(LinkState.CLOSED, "closed")

    # --- listeners ----------------------------------------------------------------------------

    def add_listener(self, listener: LinkListener) -> None:
        self._listeners = [*self._listeners, listener]  # copy-on-write: no lock in the hot path

    def remove_listener(self, listener: LinkListener) -> None:
        self._listeners = [x for x in self._listeners if x is not listener]

    def _listener_failed(self, exc: BaseException) -> None:
        self._listener_errors += 1
        if self._listener_errors <= 3:
            self.store.note(Severity.ERROR, "LISTENER", f"listener error: {exc!r}")

    def _set_state(self, state: LinkState, reason: str) -> None:
        if state == self.state:
            return
        self.state = state
        self.store.set_link_state(state.value)
        for listener in self._listeners:
            try:
                listener.on_state(state, reason)
            except Exception as exc:  # a listener's bug must not stop the link
                self._listener_failed(exc)

    # --- sending ------------------------------------------------------------------------------

    def send(self, msg: Message, flags: int = 0) -> bytes:
        """Encode and write one frame; returns its wire bytes. Thread-safe."""
        with self._tx_lock:
            wire = self._encoder.encode(msg, flags)
            self.transport.write(wire)
            t_ns = time.time_ns()
            self.stats.count_tx(msg.DEF.name, len(wire), bool(flags & 0x02))
            for listener in self._listeners:
                try:
                    listener.on_tx(msg, wire, flags, t_ns)
                except Exception as exc:  # a listener's bug must not stop the link
                    self._listener_failed(exc)
        return wire

    # --- receiving (reader thread) ------------------------------------------------------------

    def data_received(self, data: bytes, t_ns: int) -> None:
        items = self._decoder.feed(data)
        if not self._synced and items:
            self._synced = True
            first = items[0]
            if isinstance(first, CrcError | FramingError | LengthError):
                # we opened the port in the middle of a frame: its tail is not a line error
                self._uncount(first)
                items = items[1:]
        listeners = self._listeners
        store_ingest = self.store.ingest
        count_rx = self.stats.count_rx
        got_valid = False
        for item in items:
            if isinstance(item, Frame):
                got_valid = True
                msg = item.msg
                count_rx(msg.DEF.name)
                time_ms = clock_ms(msg)  # the device clock (not ACK.time_ms: 0 from 1.0)
                if time_ms is not None:
                    self._device_clock(time_ms)
                self._route(msg)
                store_ingest(item, t_ns)
                for listener in listeners:
                    try:
                        listener.on_frame(item, t_ns)
                    except Exception as exc:  # a listener's bug must not stop the link
                        self._listener_failed(exc)
            else:
                if isinstance(item, VersionError):
                    self._waiter.offer_version_error(item)
                for listener in listeners:
                    try:
                        listener.on_error(item, t_ns)
                    except Exception as exc:  # a listener's bug must not stop the link
                        self._listener_failed(exc)
        if got_valid:
            self._last_valid = time.monotonic()
            if self.state == LinkState.LOST:
                gap = self._last_valid - self._lost_since
                self.store.note(Severity.INFO, "LINK", f"link restored after {gap:.1f} s")
                self._set_state(LinkState.CONNECTED, "frames returned")
        if self._rebase:
            self._rebase = False
            self.stats.rebase()
        with contextlib.suppress(LinkError):  # the port is going away: connection_lost follows
            self.heartbeat.after_chunk()
            if self.commands.has_pending:
                # an accelerated device's clock moves a lot between two service ticks: check
                # device-time timeouts as soon as its time is seen
                self.commands.poll()

    def _uncount(self, err: FrameError) -> None:
        stats = self._decoder.stats
        name = {"crc": "crc_errors", "framing": "framing_errors",
                "length": "length_errors"}.get(err.kind)
        if name is not None and getattr(stats, name) > 0:
            setattr(stats, name, getattr(stats, name) - 1)
        self.startup_fragments += 1

    def _route(self, msg: Message) -> None:
        commands = self.commands
        if isinstance(msg, Ack):
            commands.on_ack(msg)
        elif isinstance(msg, MoveProgress):
            commands.on_move_progress(msg)
        elif isinstance(msg, MoveResult):
            commands.on_move_result(msg)
        elif isinstance(msg, ParamValue):
            commands.on_param_value(msg)
        elif isinstance(msg, Heartbeat):
            if msg.echo_time_ms:
                rtt = (self.heartbeat.host_time_ms() - msg.echo_time_ms) & _U32
                if rtt < 60_000:
                    self.stats.add_heartbeat_rtt(float(rtt))
        elif isinstance(msg, DeviceInfo):
            if self.state == LinkState.CONNECTING:
                self._rebase = True  # the session starts here (after this chunk)
            self._waiter.offer_info(msg)
            if self.state in (LinkState.CONNECTED, LinkState.LOST):
                self.device_info = msg

    def _device_clock(self, time_ms: int) -> None:
        prev = self._device_time
        if prev is not None:
            back = (prev - time_ms) & _U32
            if REBOOT_MARGIN_MS < back < 0x80000000 and self.heartbeat.enabled:
                self._rebooted(prev, time_ms)
        self._device_time = time_ms
        self.heartbeat.device_time(time_ms)
        self.commands.device_time_ms = time_ms

    def _rebooted(self, prev: int, now: int) -> None:
        self.stats.reboots += 1
        self._decoder.reset_sequence()
        self.heartbeat.reset_device_time()
        self.commands.fail_all(DeviceRebooted(
            f"{self.port}: device rebooted (clock went from {prev} ms to {now} ms)"))
        self.store.note(Severity.WARNING, "REBOOT",
                        f"device rebooted (clock {prev} ms -> {now} ms): handshaking again")
        self._rehandshake = True

    def connection_lost(self, exc: BaseException | None) -> None:
        if exc is None or self._stop.is_set():
            return
        self.error = exc
        self.heartbeat.enabled = False
        text = str(exc) if isinstance(exc, GroundStationError) else repr(exc)
        self.store.note(Severity.ERROR, "PORT", text)
        self.commands.fail_all(LinkClosed(text))
        self._set_state(LinkState.FAILED, text)

    # --- service thread -----------------------------------------------------------------------

    def _service_loop(self) -> None:
        next_rates = 0.0
        while not self._stop.wait(SERVICE_PERIOD_S):
            try:
                self._service_once()
                now = time.monotonic()
                if now >= next_rates:
                    self.stats.sample_rates(now)
                    next_rates = now + 0.25
            except LinkError:
                if self._stop.is_set():
                    return
            except Exception as exc:  # pragma: no cover - keep servicing; report once
                self._listener_failed(exc)

    def _service_once(self) -> None:
        if self.state in (LinkState.FAILED, LinkState.CLOSED):
            return
        self.heartbeat.tick()
        self.commands.poll()
        now = time.monotonic()
        if self.state == LinkState.CONNECTED and now - self._last_valid > self.lost_after_s:
            self._lost_since = self._last_valid
            self.stats.link_lost_events += 1
            self.store.note(Severity.WARNING, "LINK",
                            f"link lost: nothing valid for {self.lost_after_s * 1e3:.0f} ms")
            self._set_state(LinkState.LOST, "no valid frame")
        if self._rehandshake:
            self._rehandshake = False
            try:
                self.handshake()
            except HandshakeError as exc:
                self.store.note(Severity.ERROR, "HANDSHAKE", str(exc))
                self._rehandshake = True  # keep trying while the device is there

    # --- waiting ------------------------------------------------------------------------------

    def wait_for(self, predicate: Callable[[], bool], timeout: float) -> bool:
        """Block until ``predicate()`` holds (checked on every store update) or timeout."""
        return self.store.wait_for(predicate, timeout)

    def wait_device_time(self, time_ms: int, timeout: float) -> bool:
        """Block until the device clock seen has reached ``time_ms``."""
        def reached() -> bool:
            now = self._device_time
            return now is not None and ((now - time_ms) & _U32) < 0x80000000
        return self.store.wait_for(reached, timeout)

    @property
    def device_time_ms(self) -> int | None:
        return self._device_time

    def _command_event(self, kind: str, handle: CommandHandle) -> None:
        if kind == "error" and handle.error is not None:
            self.store.note(Severity.WARNING, "COMMAND", str(handle.error))

    # --- commands (each returns a CommandHandle at once; .wait() for the result) --------------

    def command(self, msg: Message) -> CommandHandle:
        """Send any command message; its ``request_id`` is assigned."""
        return self.commands.submit(msg)

    def straight(self, distance_m: float, speed_m_s: float) -> CommandHandle:
        return self.command(CmdStraight(request_id=0, distance_mm=round(distance_m * 1e3),
                                        speed_mm_s=round(speed_m_s * 1e3)))

    def turn(self, angle_deg: float, speed_m_s: float) -> CommandHandle:
        return self.command(CmdTurn(request_id=0, angle_mdeg=round(angle_deg * 1e3),
                                    speed_mm_s=round(speed_m_s * 1e3)))

    def polygon(self, sides: int, side_m: float, speed_m_s: float, *, closure: bool = True,
                clockwise: bool = False) -> CommandHandle:
        return self.command(CmdPolygon(request_id=0, sides=sides, side_mm=round(side_m * 1e3),
                                       speed_mm_s=round(speed_m_s * 1e3), closure=int(closure),
                                       clockwise=int(clockwise)))

    def stop(self) -> CommandHandle:
        return self.command(CmdStop(request_id=0))

    def estop(self) -> CommandHandle:
        return self.command(CmdEstop(request_id=0))

    def clear_estop(self) -> CommandHandle:
        return self.command(CmdClearEstop(request_id=0))

    def calibrate(self, duration_s: float = 1.0) -> CommandHandle:
        return self.command(CmdCalibrate(request_id=0, duration_ms=round(duration_s * 1e3)))

    def reset_pose(self) -> CommandHandle:
        return self.command(CmdResetPose(request_id=0))

    def set_telemetry_rate(self, rate_hz: int) -> CommandHandle:
        return self.command(CmdSetTelemetryRate(request_id=0, rate_hz=rate_hz))

    def param_list(self) -> CommandHandle:
        return self.command(ParamList(request_id=0))

    def param_id(self, name: str | int) -> int:
        """A parameter id from its name (the device's list first, then the protocol table)."""
        if isinstance(name, int):
            return name
        if name.isdigit():
            return int(name)
        state = self.store.params.get(name)
        if state is not None:
            return state.msg.param_id
        pdef = PARAMS_BY_NAME.get(name)
        if pdef is None:
            raise ParamError(f"unknown parameter {name!r}")
        return pdef.param_id

    def param_get(self, name: str | int) -> CommandHandle:
        return self.command(ParamGet(request_id=0, param_id=self.param_id(name)))

    def param_set_raw(self, name: str | int, raw: int) -> CommandHandle:
        return self.command(ParamSet(request_id=0, param_id=self.param_id(name), value=raw))

    def param_set(self, name: str | int, value: float) -> CommandHandle:
        """Set a parameter from a value in its unit (converted with its ``scale_exp``)."""
        pid = self.param_id(name)
        state = self.store.params_by_id.get(pid)
        if state is not None:
            scale_exp = state.msg.scale_exp
        elif pid in PARAMS_BY_ID:
            scale_exp = PARAMS_BY_ID[pid].scale_exp
        else:
            raise ParamError(f"unknown parameter {name!r}")
        raw = round(value / 10.0 ** scale_exp)
        if not -0x80000000 <= raw <= 0x7FFFFFFF:
            raise ParamError(f"{name}: value {value} does not fit the parameter")
        return self.param_set_raw(pid, raw)
