"""The link: one transport, its reader and service threads, around one host session.

:class:`Link` ties a :class:`Transport` to a :class:`~groundstation.link.session.HostSession`
(the protocol without I/O: handshake, commands, heartbeats, device clock): the reader thread
feeds each chunk to the session and hands every frame it yields to the :class:`Store` and then
to listeners (a recorder, a UI queue); a service thread runs the session's timers (wall-clock
heartbeats, command retries, a lost link). Whatever the session queues is written at once,
under one lock. Nothing needs asyncio; a UI polls the store or drains a :class:`QueueListener`.
"""

from __future__ import annotations

import contextlib
import math
import queue
import threading
import time
from collections.abc import Callable, Iterable
from typing import Any

import protocol
from groundstation.errors import (
    GroundStationError,
    LinkClosed,
    LinkError,
    ParamError,
)
from groundstation.link.commands import CommandHandle
from groundstation.link.reader import ReaderThread
from groundstation.link.session import HostSession
from groundstation.link.transport import Transport
from groundstation.store import Store
from protocol import DeviceInfo, Frame, FrameError, Message, Severity
from protocol.host import session as hs
from protocol.host.session import LinkState, SessionEvent, SessionOptions

SERVICE_PERIOD_S = 0.02
__all__ = ["SERVICE_PERIOD_S", "Link", "LinkListener", "LinkState", "QueueListener"]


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



class _SessionAttr:
    """A setting of the Link that is its session's (the session holds it, once)."""

    def __init__(self, name: str) -> None:
        self.name = name

    def __get__(self, link: Link | None, owner: type | None = None) -> Any:
        return self if link is None else getattr(link.session, self.name)

    def __set__(self, link: Link, value: object) -> None:
        setattr(link.session, self.name, value)


class Link:
    """A session with one device over one transport. Use as a context manager or open/close.

    The session's settings are its :class:`SessionOptions`: ``options``, or keyword arguments
    naming their fields (``Link(transport, handshake_budget_s=1.0)``), or both."""

    def __init__(self, transport: Transport, *, store: Store | None = None,
                 listeners: Iterable[LinkListener] = (), options: SessionOptions | None = None,
                 **settings: Any) -> None:
        self.transport = transport
        self.store = store if store is not None else Store()
        self._listeners: list[LinkListener] = list(listeners)
        self.session = HostSession(port=transport.name, now=time.monotonic(), options=options,
                                   **settings)
        # one lock around every session call and the write of what it queued, so frames
        # leave in the order the session built them (heartbeats in the order of their echoes);
        # the store and the listeners get the events outside it, so a slow listener (a
        # recorder) never holds up the heartbeats of another thread
        self._lock = threading.RLock()
        self.stats = self.session.stats
        self.heartbeat = self.session.heartbeat
        self.commands = self.session.commands
        self._reader: ReaderThread | None = None
        self._service: threading.Thread | None = None
        self._stop = threading.Event()
        self.error: BaseException | None = None
        self._listener_errors = 0
        self._handshake_signal = threading.Event()
        self._handshake_result: DeviceInfo | BaseException | None = None

    # --- the session's settings and state -----------------------------------------------------

    # settings a caller may change between handshakes
    host_name = _SessionAttr("host_name")
    lost_after_s = _SessionAttr("lost_after_s")
    handshake_attempts = _SessionAttr("handshake_attempts")
    handshake_budget_s = _SessionAttr("handshake_budget_s")
    handshake_interval_s = _SessionAttr("handshake_interval_s")

    @property
    def state(self) -> LinkState:
        return self.session.state

    @property
    def device_info(self) -> DeviceInfo | None:
        return self.session.device_info

    @property
    def warnings(self) -> list[str]:
        return self.session.warnings

    @property
    def startup_fragments(self) -> int:
        return self.session.startup_fragments

    @property
    def port(self) -> str:
        return self.transport.name

    # --- lifecycle ----------------------------------------------------------------------------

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
        self._run(lambda: self.session.opened(time.monotonic()))
        self._stop.clear()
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
        """Run SPEC §6 (HELLO until DEVICE_INFO), then start heartbeats.

        The session repeats HELLO on its timers; this thread waits for its answer, running
        the timers itself meanwhile (so a busy service thread cannot delay a HELLO).
        """
        with self._lock:
            self._handshake_signal.clear()
            self._handshake_result = None
            self._run(lambda: self.session.start_handshake(time.monotonic()))
        while not self._handshake_signal.wait(SERVICE_PERIOD_S):
            if self.state in (LinkState.CLOSED, LinkState.FAILED):
                if isinstance(self.error, LinkError):
                    raise self.error
                raise LinkClosed(f"{self.port}: link closed during the handshake")
            self._run(lambda: self.session.poll(time.monotonic()))
        result = self._handshake_result
        if isinstance(result, BaseException):
            raise result
        assert result is not None
        return result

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
        error = LinkClosed(f"{self.port}: link closed")
        self._run(lambda: self.session.closed(error), flush=False)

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
        self._run(lambda: self.session.set_state(state, reason), flush=False)

    # --- the session's events (under the lock) ------------------------------------------------

    def _run(self, call: Callable[[], list[SessionEvent]], *, flush: bool = True) -> None:
        """One session call under the lock (and the write of what it queued), then its events
        to the store and the listeners outside it."""
        with self._lock:
            events = call()
            if flush:
                self._flush()
        for ev in events:
            self._dispatch(ev)

    def _dispatch(self, ev: SessionEvent, t_ns: int = 0) -> None:
        """Hand one event to the store, the listeners or a waiting handshake."""
        if isinstance(ev, Frame):
            self.store.ingest(ev, t_ns)
            self._tell("on_frame", ev, t_ns)
        elif isinstance(ev, FrameError):
            self._tell("on_error", ev, t_ns)
        else:
            self._session_event(ev)

    def _tell(self, method: str, *args: object) -> None:
        """Call one method of every listener; a listener's bug must not stop the link."""
        for listener in self._listeners:
            try:
                getattr(listener, method)(*args)
            except Exception as exc:
                self._listener_failed(exc)

    def _session_event(self, ev: SessionEvent) -> None:
        store = self.store
        if isinstance(ev, hs.StateChanged):
            store.set_link_state(ev.state.value)
            self._tell("on_state", ev.state, ev.reason)
        elif isinstance(ev, hs.HandshakeDone):
            info = ev.info
            for text in ev.warnings:
                store.note(Severity.WARNING, "SCHEMA", text)
            store.note(Severity.INFO, "HANDSHAKE",
                       f"{info.firmware_name} {info.fw_major}.{info.fw_minor}.{info.fw_patch} "
                       f"on {info.board}, protocol {info.proto_major}.{info.proto_minor}")
            if ev.requested:
                self._handshake_result = info
                self._handshake_signal.set()
        elif isinstance(ev, hs.HandshakeFailed):
            if ev.requested:
                self._handshake_result = ev.error
                self._handshake_signal.set()
            else:
                store.note(Severity.ERROR, "HANDSHAKE", str(ev.error))
        elif isinstance(ev, hs.Rebooted):
            store.note(Severity.WARNING, "REBOOT",
                       f"device rebooted (clock {ev.previous_ms} ms -> {ev.time_ms} ms): "
                       "handshaking again")
        elif isinstance(ev, hs.LinkLost):
            store.note(Severity.WARNING, "LINK",
                       f"link lost: nothing valid for {self.lost_after_s * 1e3:.0f} ms")
        elif isinstance(ev, hs.LinkRestored):
            store.note(Severity.INFO, "LINK", f"link restored after {ev.gap_s:.1f} s")
        elif (isinstance(ev, hs.CommandEvent) and ev.kind == "error"
              and ev.handle.error is not None):
            store.note(Severity.WARNING, "COMMAND", str(ev.handle.error))

    # --- sending ------------------------------------------------------------------------------

    def _flush(self) -> None:
        """Write what the session queued (under the lock), telling the listeners."""
        for out in self.session.frames_to_send():
            self.transport.write(out.wire)
            if out.msg is not None and self._listeners:
                self._tell("on_tx", out.msg, out.wire, out.flags, time.time_ns())

    def send(self, msg: Message, flags: int = 0) -> bytes:
        """Encode and write one frame; returns its wire bytes. Thread-safe."""
        with self._lock:
            wire = self.session.send(msg, flags)
            self._flush()
        return wire

    # --- receiving (reader thread) ------------------------------------------------------------

    def data_received(self, data: bytes, t_ns: int) -> None:
        # one item at a time under the lock, each handed on outside it before the next: a
        # command's final ACK ends its handle only after the frames before it are stored
        events = self.session.receive(data, time.monotonic())
        lock = self._lock
        while True:
            with lock:
                ev = next(events, None)
                if ev is None:
                    with contextlib.suppress(LinkError):  # the port is going away:
                        self._flush()  # connection_lost follows
                    return
            self._dispatch(ev, t_ns)

    def connection_lost(self, exc: BaseException | None) -> None:
        if exc is None or self._stop.is_set():
            return
        self.error = exc
        text = str(exc) if isinstance(exc, GroundStationError) else repr(exc)
        self.store.note(Severity.ERROR, "PORT", text)
        self._run(lambda: self.session.closed(LinkClosed(text), LinkState.FAILED, text),
                  flush=False)

    # --- service thread -----------------------------------------------------------------------

    def _service_loop(self) -> None:
        while not self._stop.wait(SERVICE_PERIOD_S):
            try:
                self._run(lambda: self.session.poll(time.monotonic()))
            except LinkError:
                if self._stop.is_set():
                    return
            except Exception as exc:  # pragma: no cover - keep servicing; report once
                self._listener_failed(exc)

    # --- waiting ------------------------------------------------------------------------------

    def wait_for(self, predicate: Callable[[], bool], timeout: float) -> bool:
        """Block until ``predicate()`` holds (checked on every store update) or timeout."""
        return self.store.wait_for(predicate, timeout)

    def wait_device_time(self, time_ms: int, timeout: float) -> bool:
        """Block until the device clock seen has reached ``time_ms``."""
        return self.store.wait_for(lambda: self.session.reached(time_ms), timeout)

    @property
    def device_time_ms(self) -> int | None:
        return self.session.device_time_ms

    # --- commands (each returns a CommandHandle at once; .wait() for the result) --------------

    def command(self, msg: Message) -> CommandHandle:
        """Send any command message; its ``request_id`` is assigned."""
        with self._lock:
            handle = self.session.submit(msg, time.monotonic())
            try:
                self._flush()
            except BaseException:
                self.commands.discard(handle)
                raise
        return handle

    def _command_si(self, cls: type[Message], **si: float | int) -> CommandHandle:
        """A command from values in SI units, by their names without unit suffix (the
        message table converts and rounds; counts, enums and raw values pass as they are)."""
        return self.command(cls.from_si(request_id=0, **si))

    def straight(self, distance_m: float, speed_m_s: float) -> CommandHandle:
        return self._command_si(protocol.CmdStraight, distance=distance_m, speed=speed_m_s)

    def turn(self, angle_deg: float, speed_m_s: float) -> CommandHandle:
        return self._command_si(protocol.CmdTurn, angle=math.radians(angle_deg), speed=speed_m_s)

    def polygon(self, sides: int, side_m: float, speed_m_s: float, *, closure: bool = True,
                clockwise: bool = False) -> CommandHandle:
        return self._command_si(protocol.CmdPolygon, sides=sides, side=side_m, speed=speed_m_s,
                                closure=int(closure), clockwise=int(clockwise))

    def stop(self) -> CommandHandle:
        return self._command_si(protocol.CmdStop)

    def estop(self) -> CommandHandle:
        return self._command_si(protocol.CmdEstop)

    def clear_estop(self) -> CommandHandle:
        return self._command_si(protocol.CmdClearEstop)

    def calibrate(self, duration_s: float = 1.0) -> CommandHandle:
        return self._command_si(protocol.CmdCalibrate, duration=duration_s)

    def reset_pose(self) -> CommandHandle:
        return self._command_si(protocol.CmdResetPose)

    def set_telemetry_rate(self, rate_hz: int) -> CommandHandle:
        return self._command_si(protocol.CmdSetTelemetryRate, rate_hz=rate_hz)

    def param_list(self) -> CommandHandle:
        return self._command_si(protocol.ParamList)

    def param_id(self, name: str | int) -> int:
        """A parameter id from its name (the device's list first, then the protocol table)."""
        if isinstance(name, int):
            return name
        if name.isdigit():
            return int(name)
        state = self.store.params.get(name)
        if state is not None:
            return state.msg.param_id
        pdef = protocol.PARAMS_BY_NAME.get(name)
        if pdef is None:
            raise ParamError(f"unknown parameter {name!r}")
        return pdef.param_id

    def param_get(self, name: str | int) -> CommandHandle:
        return self._command_si(protocol.ParamGet, param_id=self.param_id(name))

    def param_set_raw(self, name: str | int, raw: int) -> CommandHandle:
        return self._command_si(protocol.ParamSet, param_id=self.param_id(name), value=raw)

    def param_set(self, name: str | int, value: float) -> CommandHandle:
        """Set a parameter from a value in its unit (converted with its ``scale_exp``)."""
        pid = self.param_id(name)
        state = self.store.params_by_id.get(pid)
        if state is not None:
            scale_exp = state.msg.scale_exp
        elif pid in protocol.PARAMS_BY_ID:
            scale_exp = protocol.PARAMS_BY_ID[pid].scale_exp
        else:
            raise ParamError(f"unknown parameter {name!r}")
        raw = round(value / 10.0 ** scale_exp)
        if not -0x80000000 <= raw <= 0x7FFFFFFF:
            raise ParamError(f"{name}: value {value} does not fit the parameter")
        return self.param_set_raw(pid, raw)
