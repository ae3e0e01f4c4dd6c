"""The host side of one protocol session, without I/O, threads or a clock of its own.

In the manner of h11: bytes go in (:meth:`HostSession.feed`, with the host time they arrived),
events come out, and what the host must send collects in an outbox (:meth:`data_to_send`, or
:meth:`frames_to_send` with each frame's message). Timers run when the caller says what time it
is (:meth:`poll`). Every host client drives it: the ground station's ``Link`` (this session
plus a transport and two threads), its conformance DUT, the tests' and the benchmarks' hosts,
and the emulator's in-process host (:class:`firmware_emulator.simulate.InProcessHost`, which
feeds it the device's bytes at the device's time).

The session owns the frame encoder and decoder, request ids and the command manager (SPEC §8:
retries, final ACKs, long commands, answers from memory), the heartbeat schedule (§7), the
device clock seen, the handshake (§6), reboot detection (the device clock went back) and
lost-link detection (nothing valid for 500 ms). All of it is the SPEC's host side and nothing
of any one client, so it lives in ``protocol`` next to the rules it follows
(:mod:`protocol.timing`), where the emulator (which must not import the ground station) can
use it too. What stays with a client is its I/O, its threads and its exception tree: a client
with one passes its subclasses of :mod:`protocol.host.errors` as :attr:`HostSession.errors`
(the ground station's ``groundstation.link.session.HostSession`` does).
"""

from __future__ import annotations

import dataclasses
import enum
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any, ClassVar, NamedTuple

from protocol import (
    PROTOCOL_MAJOR,
    Ack,
    Capability,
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
    ParamValue,
    StreamDecoder,
    VersionError,
    u32_after,
    u32_diff,
)
from protocol.host.commands import CommandHandle, CommandManager
from protocol.host.errors import HOST_ERRORS, ErrorTypes, HandshakeError, LinkClosed
from protocol.host.handshake import (
    HELLO_ATTEMPTS,
    HELLO_BUDGET_S,
    HELLO_INTERVAL_S,
    HOST_NAME,
    Handshake,
    HandshakeAnswer,
    answer_of_version_error,
)
from protocol.host.heartbeat import HEARTBEAT_PERIOD_S, LOCKSTEP_STEP_MS, HeartbeatService
from protocol.host.stats import LinkStats
from protocol.messages import BULK_MESSAGES, clock_ms
from protocol.timing import LINK_LOST_MS

LINK_LOST_S = LINK_LOST_MS / 1000
REBOOT_MARGIN_MS = 200  # device time going back by more than this means it rebooted
RATES_PERIOD_S = 0.25  # how often the link's rate meters take a sample


class LinkState(enum.StrEnum):
    CLOSED = "closed"
    CONNECTING = "connecting"
    CONNECTED = "connected"
    LOST = "lost"  # nothing valid for 500 ms; recovers by itself when frames return
    FAILED = "failed"  # the port went away


@dataclass(frozen=True)
class SessionOptions:
    """A session's settings, the SPEC's figures by default (``Link`` takes the same)."""

    host_name: str = HOST_NAME
    lost_after_s: float = LINK_LOST_S
    heartbeat_period_s: float = HEARTBEAT_PERIOD_S
    lockstep_step_ms: int = LOCKSTEP_STEP_MS
    handshake_attempts: int | None = HELLO_ATTEMPTS
    handshake_budget_s: float = HELLO_BUDGET_S
    handshake_interval_s: float = HELLO_INTERVAL_S
    command_options: dict[str, float] | None = None
    """Keyword arguments of :class:`CommandManager` (``retry_interval``, ``max_retries``...)."""

    def but(self, **changes: Any) -> SessionOptions:
        """These options with ``changes`` (the names of the fields; any other name is a
        :class:`TypeError`)."""
        return dataclasses.replace(self, **changes) if changes else self


# --- events -----------------------------------------------------------------------------------
# Besides these, feed() yields every decoded item as it is: a protocol Frame or FrameError.


@dataclass(frozen=True)
class StateChanged:
    state: LinkState
    reason: str


@dataclass(frozen=True)
class HandshakeDone:
    """A DEVICE_INFO answered our HELLO; heartbeats run from here."""

    info: DeviceInfo
    warnings: tuple[str, ...]
    requested: bool  # started by start_handshake(), not repeated after a reboot


@dataclass(frozen=True)
class HandshakeFailed:
    """No usable answer; after a reboot the session starts the handshake again by itself."""

    error: HandshakeError
    requested: bool


@dataclass(frozen=True)
class Rebooted:
    """The device clock went back: commands in flight failed, the handshake runs again."""

    previous_ms: int
    time_ms: int


@dataclass(frozen=True)
class LinkLost:
    silent_s: float


@dataclass(frozen=True)
class LinkRestored:
    gap_s: float


@dataclass(frozen=True)
class CommandEvent:
    """A command ended (``"done"``/``"error"``) or was retransmitted (``"retransmit"``)."""

    kind: str
    handle: CommandHandle


SessionEvent = (Frame | FrameError | StateChanged | HandshakeDone | HandshakeFailed | Rebooted
                | LinkLost | LinkRestored | CommandEvent)


class Outgoing(NamedTuple):
    """One item of the outbox: a frame (its message, wire bytes with delimiter, flags), or raw
    bytes (``msg`` None: the handshake's leading 0x00)."""

    msg: Message | None
    wire: bytes
    flags: int


class HostSession:
    """One host session with one device. Not thread-safe: a caller with threads serialises
    its calls (the Link holds one lock around every call and the write of the outbox).

    Settings come as ``options`` (:class:`SessionOptions`), or as keyword arguments naming
    its fields (``HostSession(handshake_budget_s=1.0)``), or both (the keywords win)."""

    errors: ClassVar[ErrorTypes] = HOST_ERRORS
    """The classes the session's handshake and commands raise (a client's subclasses)."""
    default_options: ClassVar[SessionOptions] = SessionOptions()

    def __init__(self, *, port: str = "device", now: float = 0.0,
                 options: SessionOptions | None = None, **settings: Any) -> None:
        opts = (options or self.default_options).but(**settings)
        self.port = port
        self.host_name = opts.host_name
        self.lost_after_s = opts.lost_after_s
        self.handshake_attempts = opts.handshake_attempts
        self.handshake_budget_s = opts.handshake_budget_s
        self.handshake_interval_s = opts.handshake_interval_s
        self._now = now
        self.decoder = StreamDecoder()
        self.encoder = FrameEncoder()
        self.stats = LinkStats(self.decoder.stats)
        self.heartbeat = HeartbeatService(self._queue, period_s=opts.heartbeat_period_s,
                                          lockstep_step_ms=opts.lockstep_step_ms,
                                          clock=self._clock)
        self.commands = CommandManager(self._queue, self.stats, clock=self._clock,
                                       errors=self.errors, **(opts.command_options or {}))
        self.commands.on_event = self._command_event
        self.state = LinkState.CLOSED
        self.device_info: DeviceInfo | None = None
        self.warnings: list[str] = []
        self.startup_fragments = 0
        self._out: list[Outgoing] = []
        self._events: list[SessionEvent] = []
        self._handshake: Handshake | None = None
        self._handshake_retry_at: float | None = None
        self._requested = False
        self._rebase_on_answer = False
        self._rebase = False
        self._synced = False  # the first run after opening may be the tail of a frame
        self._device_time: int | None = None  # the latest device time seen
        self._kind_time: list[int | None] = [None, None]  # the last, of control and bulk frames
        self._last_valid = now
        self._lost_since = now
        self._next_rates = now

    def _clock(self) -> float:
        return self._now

    def _tick(self, now: float) -> None:
        # the session's time never runs backwards, whatever the caller's clocks do
        if now > self._now:
            self._now = now

    # --- the outbox ---------------------------------------------------------------------------

    def _queue(self, msg: Message, flags: int = 0) -> bytes:
        wire = self.encoder.encode(msg, flags)
        self._out.append(Outgoing(msg, wire, flags))
        self.stats.count_tx(msg.DEF.name, len(wire), bool(flags & 0x02))
        return wire

    def send(self, msg: Message, flags: int = 0) -> bytes:
        """Queue one frame (the next sequence number); returns its wire bytes."""
        return self._queue(msg, flags)

    def send_raw(self, data: bytes) -> None:
        """Queue bytes as they are (a delimiter, a frame built by hand)."""
        self._out.append(Outgoing(None, bytes(data), 0))

    def frames_to_send(self) -> list[Outgoing]:
        """Everything queued since the last call, in order; the caller writes it."""
        out, self._out = self._out, []
        return out

    def data_to_send(self) -> bytes:
        """Everything queued since the last call, as one string of bytes."""
        return b"".join(o.wire for o in self.frames_to_send())

    # --- state --------------------------------------------------------------------------------

    def set_state(self, state: LinkState, reason: str) -> list[SessionEvent]:
        """Change the state (the caller's part: opening, closing, a failed port)."""
        self._set_state(state, reason)
        return self._take_events()

    def _set_state(self, state: LinkState, reason: str) -> None:
        if state != self.state:
            self.state = state
            self._events.append(StateChanged(state, reason))

    def _take_events(self) -> list[SessionEvent]:
        events, self._events = self._events, []
        return events

    def opened(self, now: float) -> list[SessionEvent]:
        """The port was opened (and its input discarded): the next bytes may start mid-frame."""
        self._tick(now)
        self._synced = False
        self._last_valid = self._now
        return self._take_events()

    def closed(self, error: LinkClosed, state: LinkState = LinkState.CLOSED,
               reason: str = "closed") -> list[SessionEvent]:
        """The port closed (or failed): no more heartbeats, every command in flight fails, and
        what was still queued is dropped (a port opened again must not send it)."""
        self._out.clear()
        self.heartbeat.enabled = False
        self._handshake = self._handshake_retry_at = None
        self.commands.fail_all(error)
        self._set_state(state, reason)
        return self._take_events()

    @property
    def device_time_ms(self) -> int | None:
        """The latest device clock seen (None before any)."""
        return self._device_time

    def reached(self, time_ms: int) -> bool:
        """Whether the device clock seen has reached ``time_ms`` (modulo 2^32)."""
        now = self._device_time
        return now is not None and u32_after(now, time_ms)

    # --- the handshake (SPEC §6) --------------------------------------------------------------

    def start_handshake(self, now: float, *, delimiter: bool = True) -> list[SessionEvent]:
        """Begin SPEC §6: a 0x00 (ends any partial frame the device holds), HELLO now and
        every interval until :class:`HandshakeDone` or :class:`HandshakeFailed`."""
        self._tick(now)
        self._requested = True
        # the session starts at the handshake of opening: receive errors count from there
        self._rebase_on_answer = self.state == LinkState.CONNECTING
        self._begin_handshake(delimiter)
        return self._take_events()

    def _begin_handshake(self, delimiter: bool = True) -> None:
        self._handshake_retry_at = None
        if delimiter:
            self.send_raw(b"\x00")
        self._handshake = Handshake(self.port, self._now, attempts=self.handshake_attempts,
                                    interval=self.handshake_interval_s,
                                    budget_s=self.handshake_budget_s, host_name=self.host_name,
                                    errors=self.errors)
        self._poll_handshake()

    @property
    def handshaking(self) -> bool:
        return self._handshake is not None

    def _poll_handshake(self) -> None:
        retry_at = self._handshake_retry_at
        if retry_at is not None and self._now >= retry_at:
            self._begin_handshake()
            return
        hs = self._handshake
        if hs is None:
            return
        if hs.out_of_budget(self._now):
            rx = self.stats.rx
            self._handshake_failed(hs.expired(self._now, rx.bytes, rx.frames))
        elif hs.due(self._now, self._device_time):
            self._queue(hs.hello)

    def _handshake_answer(self, answer: HandshakeAnswer) -> None:
        hs = self._handshake
        if hs is None:
            return
        try:
            info, warnings = hs.answered(answer)
        except HandshakeError as exc:
            self._handshake_failed(exc)
            return
        self._handshake = None
        self.device_info = info
        self.warnings = warnings
        # 1.1 advertises LOCKSTEP exactly when it is in force (SPEC §7); 1.0 always did
        self.heartbeat.lockstep_possible = bool(
            info.proto_minor < 1 or info.capabilities & Capability.LOCKSTEP)
        self.heartbeat.enabled = True
        self.heartbeat.send_now()
        self._last_valid = self._now
        if self._rebase_on_answer:
            self._rebase_on_answer = False
            self._rebase = True  # after this chunk
        self._events.append(HandshakeDone(info, tuple(warnings), self._requested))
        if self.state != LinkState.LOST:  # a lost link is restored at the end of the chunk
            self._set_state(LinkState.CONNECTED, "handshake done")

    def _handshake_failed(self, error: HandshakeError) -> None:
        requested = self._requested
        self._handshake = None
        self._events.append(HandshakeFailed(error, requested))
        if not requested:
            # after a reboot: keep trying while the device is there, a HELLO interval apart
            # (a device that answers at once with a refused DEVICE_INFO must not set the pace)
            self._handshake_retry_at = self._now + self.handshake_interval_s

    # --- receiving ----------------------------------------------------------------------------

    def feed(self, data: bytes, now: float) -> list[SessionEvent]:
        """Bytes received at host time ``now`` (s, monotonic): the events they caused."""
        return list(self.receive(data, now))

    def receive(self, data: bytes, now: float) -> Iterator[SessionEvent]:
        """:meth:`feed` one event at a time: each decoded item is handled as it is yielded, so
        a caller storing items sees them in step with the commands they end. Consume it to
        the end (the chunk's heartbeat and timers run last)."""
        self._tick(now)
        items = self.decoder.feed(data)
        if not self._synced and items:
            self._synced = True
            first = items[0]
            if isinstance(first, CrcError | FramingError | LengthError):
                # we opened the port in the middle of a frame: its tail is not a line error
                self._uncount(first)
                items = items[1:]
        got_valid = False
        count_rx = self.stats.count_rx
        for item in items:
            if isinstance(item, Frame):
                got_valid = True
                msg = item.msg
                count_rx(msg.DEF.name)
                time_ms = clock_ms(msg)  # the device clock (not ACK.time_ms: 0 from 1.0)
                if time_ms is not None:
                    self._device_clock(time_ms, type(msg) in BULK_MESSAGES)
                self._route(msg)
            elif isinstance(item, VersionError):
                answer = answer_of_version_error(item)
                if answer is not None:
                    self._handshake_answer(answer)
            if self._events:
                yield from self._take_events()
            yield item
        yield from self._after_chunk(got_valid)

    def receive_messages(self, msgs: list[Message], now: float) -> list[SessionEvent]:
        """Messages from a device that hands them over decoded (an in-process emulator):
        handled as frames would be; the events carry them as :class:`Frame` items."""
        self._tick(now)
        out: list[SessionEvent] = []
        for msg in msgs:
            self.stats.count_rx(msg.DEF.name)
            time_ms = clock_ms(msg)
            if time_ms is not None:
                self._device_clock(time_ms, type(msg) in BULK_MESSAGES)
            self._route(msg)
            out += self._take_events()
            out.append(Frame(msg, 0, 0, b""))
        out += self._after_chunk(bool(msgs))
        return out

    def _after_chunk(self, got_valid: bool) -> list[SessionEvent]:
        if got_valid:
            self._last_valid = self._now
            if self.state == LinkState.LOST:
                self._events.append(LinkRestored(self._last_valid - self._lost_since))
                self._set_state(LinkState.CONNECTED, "frames returned")
        if self._rebase:
            self._rebase = False
            self.stats.rebase()
        self.heartbeat.after_chunk()
        if self.commands.has_pending:
            # an accelerated device's clock moves a lot between two timer polls: check
            # device-time timeouts as soon as its time is seen
            self.commands.poll()
        return self._take_events()

    def _uncount(self, err: FrameError) -> None:
        stats = self.decoder.stats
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
                rtt = u32_diff(self.heartbeat.host_time_ms(), msg.echo_time_ms)
                if rtt < 60_000:
                    self.stats.add_heartbeat_rtt(float(rtt))
        elif isinstance(msg, DeviceInfo):
            if self._handshake is not None:
                self._handshake_answer(HandshakeAnswer(msg, PROTOCOL_MAJOR))
            elif self.state in (LinkState.CONNECTED, LinkState.LOST):
                self.device_info = msg

    def _device_clock(self, time_ms: int, bulk: bool) -> None:
        # Bulk frames may arrive after newer control frames (SPEC §10), so the clock goes back
        # (a reboot) only within one kind, and the clock seen is the latest of both.
        prev = self._kind_time[bulk]
        self._kind_time[bulk] = time_ms
        if prev is not None:
            back = u32_diff(prev, time_ms)
            if (back > REBOOT_MARGIN_MS and u32_after(prev, time_ms) and self.heartbeat.enabled
                    and self.state in (LinkState.CONNECTED, LinkState.LOST)):
                self._rebooted(prev, time_ms)
                self._kind_time = [None, None]
                self._kind_time[bulk] = time_ms
                self._device_time = None
        latest = self._device_time
        if latest is not None and u32_after(latest, time_ms):
            return  # a bulk frame queued before the control frames seen: not news
        self._device_time = time_ms
        self.heartbeat.device_time(time_ms)
        self.commands.device_time_ms = time_ms

    def _rebooted(self, prev: int, now: int) -> None:
        self.stats.reboots += 1
        self.decoder.reset_sequence()
        self.heartbeat.reset_device_time()
        self.commands.fail_all(self.errors.device_rebooted(
            f"{self.port}: device rebooted (clock went from {prev} ms to {now} ms)"))
        self._events.append(Rebooted(prev, now))
        self._requested = False
        self._begin_handshake()

    def _command_event(self, kind: str, handle: CommandHandle) -> None:
        self._events.append(CommandEvent(kind, handle))

    # --- timers -------------------------------------------------------------------------------

    def poll(self, now: float) -> list[SessionEvent]:
        """Run the timers at host time ``now``: HELLO repeats, heartbeats, command retries
        and timeouts, lost-link detection. Call it often (the Link does, at 50 Hz)."""
        self._tick(now)
        now = self._now
        if now >= self._next_rates:
            self.stats.sample_rates(now)
            self._next_rates = now + RATES_PERIOD_S
        self._poll_handshake()
        self.heartbeat.tick()
        self.commands.poll()
        if self.state == LinkState.CONNECTED and now - self._last_valid > self.lost_after_s:
            self._lost_since = self._last_valid
            self.stats.link_lost_events += 1
            self._events.append(LinkLost(now - self._last_valid))
            self._set_state(LinkState.LOST, "no valid frame")
        return self._take_events()

    # --- commands -----------------------------------------------------------------------------

    def request_id(self) -> int:
        """Take the next request id for a command sent by hand (not tracked): the same
        sequence as :meth:`submit`'s, so the two never collide."""
        return self.commands.allocate_id()

    def submit(self, msg: Message, now: float) -> CommandHandle:
        """Queue a command with the next ``request_id`` (any value in ``msg`` is replaced).

        Fields outside the message table's ranges raise :class:`InvalidCommand`, queueing
        nothing.
        """
        self._tick(now)
        return self.commands.submit(msg)
