"""The command manager: request ids, per-command handles, ACK tracking and bounded retries.

SPEC §8 in host terms:

* each new command gets the next ``request_id`` (1 … 65535, wrapping to 1);
* no ``ACK`` within 250 ms -> retransmit the *same* message (same id, same payload) with flag
  ``RETRANSMIT``, at most 7 times, then :class:`CommandTimeout`; only ``retry_safe`` messages;
* a long command (moves, calibration, PARAM_LIST) is ``ACCEPTED``, then ``IN_PROGRESS`` /
  ``MOVE_PROGRESS`` / ``PARAM_VALUE``, then exactly one final ``ACK``; a retransmission may
  get ``IN_PROGRESS`` or the final ``ACK`` first (answered from the device's memory, §8);
  after 1 s of silence the host re-sends it as a probe every 250 ms (the device answers a
  duplicate from memory with its latest ``ACK``, and a 1.1 device with the ``MOVE_RESULT`` of
  an ended move, so a lost final ``ACK`` or result is recovered), and after 3 s of silence it
  reports :class:`CommandLost`.

The device executes a ``(request_id, command_id)`` pair at most once while it is among its last
16 (§8). The host therefore never re-sends a command once 12 newer commands were issued after it,
so a retransmission can never fall outside the device's memory and run twice.

Timeouts run on whichever clock is faster: host wall time, or the device time seen on the link
(an accelerated emulator's 250 ms pass in a few wall-clock ms). Both are safe: a premature
retransmission is answered from the device's memory, never executed again.
"""

from __future__ import annotations

import contextlib
import enum
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from protocol import (
    Ack,
    CmdCalibrate,
    CmdPolygon,
    CmdStraight,
    CmdTurn,
    FrameFlags,
    Message,
    MoveProgress,
    MoveResult,
    ParamList,
    ParamValue,
    ResultCode,
    next_request_id,
    u32_after,
    u32_diff,
    validate,
)
from protocol.host.errors import HOST_ERRORS, CommandError, ErrorTypes, LinkClosed
from protocol.host.stats import LinkStats
from protocol.timing import (
    COMMAND_LOST_MS,
    DUPLICATE_MEMORY,
    MAX_RETRIES,
    PROBE_AFTER_MS,
    RETRY_INTERVAL_MS,
)

RETRY_INTERVAL_S = RETRY_INTERVAL_MS / 1000
PROBE_AFTER_S = PROBE_AFTER_MS / 1000
LOST_AFTER_S = COMMAND_LOST_MS / 1000
RETRY_HORIZON = DUPLICATE_MEMORY - 4  # newer commands after which one is never re-sent (margin)

LONG_COMMANDS: frozenset[int] = frozenset(
    c.MSG_ID for c in (CmdStraight, CmdTurn, CmdPolygon, CmdCalibrate, ParamList))
"""ACCEPTED, then a final ACK later (PARAM_LIST since protocol 1.1, SPEC §13)."""

_REFUSALS = frozenset({
    ResultCode.REJECTED_BUSY, ResultCode.INVALID_ARGUMENT, ResultCode.UNSUPPORTED,
    ResultCode.DENIED_FAILSAFE, ResultCode.DENIED_ESTOP, ResultCode.NOT_CALIBRATED,
    ResultCode.UNKNOWN_PARAM, ResultCode.READ_ONLY,
})


class CommandState(enum.Enum):
    PENDING = "pending"  # sent, no ACK yet
    RUNNING = "running"  # a long command ACCEPTED / IN_PROGRESS
    DONE = "done"  # a final ACK arrived
    ERROR = "error"  # timed out, lost, or the link went away


@dataclass(frozen=True)
class CommandResult:
    """How a command ended on the device: its final ACK and what came with it."""

    name: str
    request_id: int
    ack: Ack
    move_result: MoveResult | None
    param_values: tuple[ParamValue, ...]
    sends: int
    rtt_ms: float | None  # first send to first ACK; None when retransmitted (Karn)
    duration_s: float  # first send to final ACK, wall clock

    @property
    def result(self) -> ResultCode:
        return ResultCode(self.ack.result)

    @property
    def ok(self) -> bool:
        return self.ack.result == ResultCode.COMPLETED


@dataclass(eq=False)
class CommandHandle:
    """A command in flight. Thread-safe; callbacks run on the link's reader or service thread."""

    msg: Message
    long: bool
    issue_index: int
    sent_wall: float = 0.0
    sent_dev: int | None = None
    first_sent_wall: float = 0.0
    sends: int = 0
    state: CommandState = CommandState.PENDING
    acks: list[Ack] = field(default_factory=list)
    progress: int = 0  # percent, from IN_PROGRESS
    move_progress: MoveProgress | None = None
    move_result: MoveResult | None = None
    param_values: list[ParamValue] = field(default_factory=list)
    rtt_ms: float | None = None
    heard_wall: float = 0.0
    heard_dev: int | None = None
    error: CommandError | LinkClosed | None = None
    errors: ErrorTypes = HOST_ERRORS  # the classes wait() raises
    _final: Ack | None = None
    _done: threading.Event = field(default_factory=threading.Event)
    _callbacks: list[Callable[[CommandHandle], None]] = field(default_factory=list)
    _finished_wall: float = 0.0

    @property
    def request_id(self) -> int:
        return self.msg.request_id

    @property
    def name(self) -> str:
        return self.msg.DEF.name

    @property
    def final(self) -> Ack | None:
        return self._final

    def done(self) -> bool:
        return self._done.is_set()

    def join(self, timeout: float | None = None) -> bool:
        """Wait up to ``timeout`` s for the command to end; True if it has."""
        return self._done.wait(timeout)

    def add_callback(self, fn: Callable[[CommandHandle], None]) -> None:
        """Call ``fn(handle)`` on every update (ACK, progress, result, end)."""
        self._callbacks.append(fn)
        if self.done():
            fn(self)

    def _notify(self) -> None:
        for fn in list(self._callbacks):
            with contextlib.suppress(Exception):  # a UI callback must not kill the reader
                fn(self)

    def wait(self, timeout: float | None = None, *, check: bool = False) -> CommandResult:
        """Block until the command ends; return its :class:`CommandResult`.

        Raises :class:`CommandRefused` for refusals, :class:`CommandTimeout` /
        :class:`CommandLost` when the device went quiet, :class:`LinkClosed`, and, with
        ``check=True``, :class:`CommandFailed` for ABORTED_* / FAILED. A ``timeout`` that
        expires first raises :class:`TimeoutError` (the command keeps running).
        """
        if not self._done.wait(timeout):
            raise TimeoutError(f"{self.name} (request {self.request_id}) still running")
        if self.error is not None:
            raise self.error
        final = self._final
        assert final is not None
        code = ResultCode(final.result)
        if code in _REFUSALS:
            raise self.errors.command_refused(self.name, self.request_id, code,
                                              self._field_name(final), final.detail)
        if check and code != ResultCode.COMPLETED:
            raise self.errors.command_failed(self.name, final)
        return CommandResult(self.name, self.request_id, final, self.move_result,
                             tuple(self.param_values), self.sends, self.rtt_ms,
                             self._finished_wall - self.first_sent_wall)

    def _field_name(self, ack: Ack) -> str | None:
        if ack.result != ResultCode.INVALID_ARGUMENT or ack.field == 255:
            return None
        fields = self.msg.DEF.fields
        return fields[ack.field].name if ack.field < len(fields) else f"#{ack.field}"


SendFn = Callable[[Message, int], object]


class CommandManager:
    """Issues commands through ``send(msg, flags)`` and matches the device's answers."""

    def __init__(self, send: SendFn, stats: LinkStats | None = None, *,
                 retry_interval: float = RETRY_INTERVAL_S, max_retries: int = MAX_RETRIES,
                 probe_after: float = PROBE_AFTER_S, lost_after: float = LOST_AFTER_S,
                 clock: Callable[[], float] = time.monotonic,
                 errors: ErrorTypes = HOST_ERRORS) -> None:
        self._send = send
        self._stats = stats
        self.retry_interval = retry_interval
        self.max_retries = max_retries
        self.probe_after = probe_after
        self.lost_after = lost_after
        self._clock = clock
        self._lock = threading.RLock()
        self._next_id = 1
        self._issued = 0
        self._pending: dict[tuple[int, int], CommandHandle] = {}
        self.device_time_ms: int | None = None  # latest device time seen (set by the link)
        self.on_event: Callable[[str, CommandHandle], None] | None = None
        self.errors = errors  # the classes it raises (a client's subclasses of ours)

    # --- issuing ------------------------------------------------------------------------------

    def allocate_id(self) -> int:
        """The next request id (SPEC §8: 1 … 65535, wrapping to 1)."""
        with self._lock:
            rid = self._next_id
            self._next_id = next_request_id(rid)
            return rid

    def submit(self, msg: Message) -> CommandHandle:
        """Send a command; its ``request_id`` is assigned here (any value in ``msg`` is replaced).

        Fields outside the message table's ranges raise :class:`InvalidCommand` without sending.
        """
        if not msg.DEF.command:
            raise TypeError(f"{msg.DEF.name} is not a command")
        with self._lock:
            msg = msg._replace(request_id=self.allocate_id())
            problem = validate(msg)
            if problem is not None:
                self._next_id = msg.request_id  # id not used
                raise self.errors.invalid_command(msg.DEF.name, problem.field, problem.value,
                                                  str(problem))
            handle = CommandHandle(msg, msg.MSG_ID in LONG_COMMANDS, self._issued,
                                   errors=self.errors)
            self._issued += 1
            key = (handle.request_id, msg.MSG_ID)
            self._pending[key] = handle
            now = self._clock()
            handle.first_sent_wall = now
            try:
                self._transmit(handle, now, retransmit=False)
            except BaseException:
                self._pending.pop(key, None)
                raise
        return handle

    def _transmit(self, handle: CommandHandle, now: float, *, retransmit: bool) -> None:
        flags = int(FrameFlags.RETRANSMIT) if retransmit else 0
        handle.sends += 1
        handle.sent_wall = now
        handle.sent_dev = self.device_time_ms
        if not handle.heard_wall:
            handle.heard_wall, handle.heard_dev = now, self.device_time_ms
        self._send(handle.msg, flags)

    # --- answers (the session's feed) ---------------------------------------------------------

    def on_ack(self, ack: Ack) -> bool:
        """Route an ACK; ``False`` if no command in flight matches it (a late duplicate)."""
        with self._lock:
            handle = self._pending.get((ack.request_id, ack.command_id))
            if handle is None:
                return False
            now = self._clock()
            handle.acks.append(ack)
            if handle.rtt_ms is None and handle.sends == 1 and len(handle.acks) == 1:
                handle.rtt_ms = (now - handle.first_sent_wall) * 1e3
                if self._stats is not None:
                    self._stats.add_command_rtt(handle.rtt_ms)
            self._heard(handle, now)
            code = ack.result
            if code == ResultCode.ACCEPTED or code == ResultCode.IN_PROGRESS:
                handle.state = CommandState.RUNNING
                if code == ResultCode.IN_PROGRESS:
                    handle.progress = ack.progress
            else:
                handle._final = ack
                if code == ResultCode.COMPLETED:
                    handle.progress = 100
                self._finish(handle, CommandState.DONE, now)
                return True
        handle._notify()
        return True

    def on_move_progress(self, mp: MoveProgress) -> None:
        handle = self._find(mp.request_id)
        if handle is None:
            return
        with self._lock:
            handle.move_progress = mp
            if handle.state == CommandState.PENDING:
                handle.state = CommandState.RUNNING  # the ACCEPTED was lost, the move runs
            self._heard(handle, self._clock())
        handle._notify()

    def on_move_result(self, mr: MoveResult) -> None:
        handle = self._find(mr.request_id)
        if handle is not None:
            handle.move_result = mr
            handle._notify()

    def on_param_value(self, pv: ParamValue) -> None:
        if pv.request_id == 0:
            return
        handle = self._find(pv.request_id)
        if handle is not None:
            with self._lock:
                handle.param_values.append(pv)
                if handle.state == CommandState.PENDING and handle.msg.MSG_ID == ParamList.MSG_ID:
                    # a 1.0 device sends no ACCEPTED: its values say the list runs (SPEC §13)
                    handle.state = CommandState.RUNNING
                self._heard(handle, self._clock())

    def _find(self, request_id: int) -> CommandHandle | None:
        with self._lock:
            for (rid, _), handle in self._pending.items():
                if rid == request_id:
                    return handle
        return None

    def _heard(self, handle: CommandHandle, now: float) -> None:
        handle.heard_wall = now
        handle.heard_dev = self.device_time_ms

    def _finish(self, handle: CommandHandle, state: CommandState, now: float,
                error: CommandError | LinkClosed | None = None) -> None:
        self._pending.pop((handle.request_id, handle.msg.MSG_ID), None)
        handle.state = state
        handle.error = error
        handle._finished_wall = now
        handle._done.set()
        handle._notify()
        if self.on_event is not None:
            self.on_event("done" if error is None else "error", handle)

    # --- timers (the session's poll) ----------------------------------------------------------

    def _elapsed(self, since_wall: float, since_dev: int | None, now: float) -> float:
        """Seconds since an instant, on the faster of wall time and device time seen."""
        wall = now - since_wall
        dev_now = self.device_time_ms
        if since_dev is None or dev_now is None:
            return wall
        if not u32_after(dev_now, since_dev):  # the device clock went backwards: ignore it
            return wall
        return max(wall, u32_diff(dev_now, since_dev) / 1e3)

    def poll(self) -> None:
        """Retransmit or give up on overdue commands; call often (the link does, at 50 Hz)."""
        with self._lock:
            now = self._clock()
            for handle in list(self._pending.values()):
                may_resend = (handle.msg.DEF.retry_safe
                              and self._issued - handle.issue_index <= RETRY_HORIZON)
                if handle.state == CommandState.PENDING:
                    if self._elapsed(handle.sent_wall, handle.sent_dev, now) < self.retry_interval:
                        continue
                    if may_resend and handle.sends <= self.max_retries:
                        self._retransmit(handle, now)
                    else:
                        if self._stats is not None:
                            self._stats.command_timeouts += 1
                        self._finish(handle, CommandState.ERROR, now,
                                     self.errors.command_timeout(handle.name, handle.request_id,
                                                                 handle.sends))
                elif handle.state == CommandState.RUNNING:
                    silent = self._elapsed(handle.heard_wall, handle.heard_dev, now)
                    if silent >= self.lost_after:
                        if self._stats is not None:
                            self._stats.command_timeouts += 1
                        self._finish(handle, CommandState.ERROR, now,
                                     self.errors.command_lost(handle.name, handle.request_id,
                                                              handle.sends, silent))
                    elif (silent >= self.probe_after and may_resend
                          and self._elapsed(handle.sent_wall, handle.sent_dev, now)
                          >= self.retry_interval):
                        self._retransmit(handle, now)

    def _retransmit(self, handle: CommandHandle, now: float) -> None:
        try:
            self._transmit(handle, now, retransmit=True)
        except LinkClosed as exc:
            self._finish(handle, CommandState.ERROR, now, exc)
            return
        if self.on_event is not None:
            self.on_event("retransmit", handle)

    def discard(self, handle: CommandHandle) -> None:
        """Forget a command whose first send never left (the port failed while writing it)."""
        with self._lock:
            self._pending.pop((handle.request_id, handle.msg.MSG_ID), None)

    def fail_all(self, error: CommandError | LinkClosed) -> None:
        """End every command in flight with ``error`` (link closed, device rebooted)."""
        with self._lock:
            now = self._clock()
            for handle in list(self._pending.values()):
                self._finish(handle, CommandState.ERROR, now, error)

    @property
    def has_pending(self) -> bool:
        return bool(self._pending)

    @property
    def in_flight(self) -> list[CommandHandle]:
        with self._lock:
            return list(self._pending.values())
