"""What the ground station knows: telemetry ring buffers, device state, parameters and events.

The link's reader thread calls :meth:`Store.ingest` for every frame; any other thread (a UI timer,
the CLI) reads. Ring buffers are numpy structured arrays with one column per wire field (in its
raw unit, as the field name says) plus ``host_time`` (s, Unix) and ``device_time`` (s, on the
session's one device-time axis: :class:`DeviceClock`). A UI redraws from
:meth:`Ring.latest` or pulls only what is new with :meth:`Ring.since`; :attr:`Store.version`
changes on every update, and :meth:`Store.wait_for` blocks on a condition with a timeout.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from operator import attrgetter
from typing import Any

import numpy as np

from protocol import (
    PARAMS_BY_ID,
    Ack,
    DeviceInfo,
    DeviceStatus,
    Event,
    EventCode,
    Frame,
    Heartbeat,
    MessageDef,
    MoveProgress,
    MoveResult,
    ParamValue,
    Severity,
    SimTruth,
    Telemetry,
)
from protocol.messages import clock_ms

_NP_TYPES = {"u8": "u1", "i8": "i1", "u16": "<u2", "i16": "<i2", "u32": "<u4", "i32": "<i4"}

TELEMETRY_CAPACITY = 360_000  # one hour at 100 Hz
TRUTH_CAPACITY = 180_000  # SIM_TRUTH runs at half the telemetry rate


def dtype_for(mdef: MessageDef) -> np.dtype:
    """A structured dtype: ``host_time``, ``device_time`` (the :class:`DeviceClock` axis, s),
    then every numeric field of the message, wire-typed."""
    cols = [("host_time", "<f8"), ("device_time", "<f8")]
    cols += [(f.name, _NP_TYPES[f.type]) for f in mdef.fields if not f.is_text]
    return np.dtype(cols)


class Ring:
    """A bounded, thread-safe ring of structured rows; the oldest rows are overwritten."""

    def __init__(self, dtype: np.dtype, capacity: int) -> None:
        if capacity <= 0:
            raise ValueError("capacity must be positive")
        self.dtype = dtype
        self.capacity = capacity
        self._data = np.zeros(capacity, dtype=dtype)
        self._total = 0  # rows ever appended: a cursor for since()
        self._lock = threading.Lock()

    @classmethod
    def for_message(cls, mdef: MessageDef, capacity: int) -> Ring:
        return cls(dtype_for(mdef), capacity)

    def __len__(self) -> int:
        return min(self._total, self.capacity)

    @property
    def total(self) -> int:
        """Rows appended since creation or :meth:`clear` (a monotonic cursor)."""
        return self._total

    def append(self, row: tuple[Any, ...]) -> None:
        with self._lock:
            self._data[self._total % self.capacity] = row
            self._total += 1

    def clear(self) -> None:
        with self._lock:
            self._total = 0

    def _slice(self, start: int, stop: int) -> np.ndarray:
        # rows [start, stop) by absolute index; caller holds the lock and clamps to the window
        cap = self.capacity
        a, b = start % cap, stop % cap
        if stop - start <= 0:
            return self._data[:0].copy()
        if a < b:
            return self._data[a:b].copy()
        return np.concatenate((self._data[a:], self._data[:b]))

    def latest(self, n: int | None = None) -> np.ndarray:
        """A copy of the last ``n`` rows (all held rows by default), oldest first."""
        with self._lock:
            stop = self._total
            held = min(stop, self.capacity)
            count = held if n is None else max(0, min(n, held))
            return self._slice(stop - count, stop)

    def since(self, cursor: int) -> tuple[np.ndarray, int]:
        """Rows appended after ``cursor`` (a previous :attr:`total`) and the new cursor.

        Rows already overwritten are skipped: a reader that fell more than a ring behind gets the
        oldest rows still held.
        """
        with self._lock:
            stop = self._total
            start = max(cursor, stop - self.capacity, 0)
            if cursor > stop:  # the ring was cleared: start again
                start = max(0, stop - self.capacity)
            return self._slice(start, stop), stop

    def last(self) -> np.void | None:
        with self._lock:
            if not self._total:
                return None
            return self._data[(self._total - 1) % self.capacity].copy()


class DeviceClock:
    """The device's u32 millisecond stamps, in arrival order -> ONE monotonic time axis (s).

    This is the one rule for device time, used by the live store (and so the live view) and by
    a replayed recording's timeline, so live and replay of one session show the same times:

    - the 2^32 wrap (SPEC §1) continues the axis;
    - a reboot (a step back of more than :attr:`REBOOT_MS` that is not a wrap: the device's
      clock restarted near 0) continues the axis :attr:`REBOOT_STEP_MS` after the last time,
      so what came after the reboot follows what came before it on the plots, in order, instead
      of being drawn over older samples (a rewind) or squeezed onto one instant until the new
      clock passes the old one (a hold);
    - a small step back (jitter) is held at the last time: the axis never goes backwards.
    """

    REBOOT_MS = 200  # a step back larger than this (and not a wrap) is a reboot
    REBOOT_STEP_MS = 10  # one telemetry period: the axis goes on 10 ms after the last time

    def __init__(self) -> None:
        self._offset_ms = 0
        self._last_raw: int | None = None
        self._last_ms: int | None = None
        self.reboots = 0

    def at(self, time_ms: int) -> float:
        """Advance the clock with one stamp; its time on the axis, in seconds. Plain Python:
        it runs once per received message (a numpy round trip per stamp was a third of the
        time to open a long recording)."""
        r = int(time_ms)
        last_raw = self._last_raw
        if last_raw is None or r - last_raw > -self.REBOOT_MS:
            ms = r + self._offset_ms
        else:
            if r - last_raw < -(1 << 31):  # u32 wrap
                self._offset_ms += 1 << 32
            else:  # a reboot: the rule above
                assert self._last_ms is not None
                self._offset_ms = self._last_ms + self.REBOOT_STEP_MS - r
                self.reboots += 1
            ms = r + self._offset_ms
        if self._last_ms is not None and ms < self._last_ms:
            ms = self._last_ms  # small jitter backwards: keep the axis monotonic
        self._last_raw, self._last_ms = r, ms
        return ms / 1000.0

    @property
    def now(self) -> float | None:
        """The latest time on the axis, in seconds (None before the first stamp)."""
        return None if self._last_ms is None else self._last_ms / 1000.0


@dataclass(frozen=True)
class LogEntry:
    """One line of the event log (the live store's, the UI's and a replay's): a device EVENT,
    or something the ground station noticed or did."""

    host_time: float  # host clock, seconds since the epoch
    severity: Severity
    source: str  # "device", "host", "link", "command", "ui", "replay", "recording"
    text: str
    device_time_s: float | None = None  # on the :class:`DeviceClock` axis; None before any
    code: str = ""  # EventCode name for device events, a short tag for host notes
    value: int = 0


def event_entry(msg: Event, host_time: float, device_time_s: float | None) -> LogEntry:
    """A device EVENT as a log line (the one conversion: live store and replay timeline)."""
    try:
        code = EventCode(msg.code).name
    except ValueError:
        code = str(msg.code)
    try:
        severity = Severity(msg.severity)
    except ValueError:
        severity = Severity.INFO
    return LogEntry(host_time, severity, "device", f"{code}: {msg.text}", device_time_s, code,
                    msg.value)


@dataclass
class ParamState:
    """A parameter as the device last reported it (PARAM_VALUE), with unit conversion."""

    msg: ParamValue
    host_time: float

    @property
    def name(self) -> str:
        return self.msg.name

    @property
    def raw(self) -> int:
        return self.msg.value

    @property
    def value(self) -> float:
        """The value in :attr:`unit` (raw * 10^scale_exp)."""
        return self.msg.value * 10.0 ** self.msg.scale_exp

    @property
    def unit(self) -> str:
        return self.msg.unit

    @property
    def read_only(self) -> bool:
        return bool(self.msg.read_only)

    @property
    def doc(self) -> str:
        pdef = PARAMS_BY_ID.get(self.msg.param_id)
        return pdef.doc if pdef is not None else ""


def row_getter(mdef: MessageDef) -> Callable[[object], tuple[Any, ...]]:
    if not any(f.is_text for f in mdef.fields):
        return tuple  # messages are named tuples of their wire values
    names = [f.name for f in mdef.fields if not f.is_text]
    get = attrgetter(*names)
    if len(names) == 1:
        return lambda msg: (get(msg),)
    return get


class Store:
    """Thread-safe state of one session; fed by :meth:`ingest`, read by anyone."""

    def __init__(self, telemetry_capacity: int = TELEMETRY_CAPACITY,
                 truth_capacity: int = TRUTH_CAPACITY, events_capacity: int = 2000) -> None:
        self.telemetry = Ring.for_message(Telemetry.DEF, telemetry_capacity)
        self.truth = Ring.for_message(SimTruth.DEF, truth_capacity)
        self.progress = Ring.for_message(MoveProgress.DEF, 36_000)
        self._tele_row = row_getter(Telemetry.DEF)
        self._truth_row = row_getter(SimTruth.DEF)
        self._progress_row = row_getter(MoveProgress.DEF)
        self.events: deque[LogEntry] = deque(maxlen=events_capacity)
        self.events_total = 0
        self.move_results: deque[tuple[float, MoveResult]] = deque(maxlen=200)
        self.params: dict[str, ParamState] = {}
        self.params_by_id: dict[int, ParamState] = {}
        self.device_info: DeviceInfo | None = None
        self.status: DeviceStatus | None = None
        self.heartbeat: Heartbeat | None = None
        self.last_ack: Ack | None = None
        self.latest: dict[str, tuple[float, object]] = {}  # message name -> (host_time, msg)
        self.device_time_ms: int | None = None
        self.clock = DeviceClock()  # the session's device-time axis (its one rule)
        self.link_state = "closed"
        self.version = 0
        self.changed = threading.Condition()

    # --- writers ------------------------------------------------------------------------------

    def _bump(self) -> None:
        with self.changed:
            self.version += 1
            self.changed.notify_all()

    def ingest(self, frame: Frame, t_ns: int | None = None) -> None:
        """Take one received frame (called by the link's reader thread, or by a replay)."""
        t = (time.time_ns() if t_ns is None else t_ns) / 1e9
        msg = frame.msg
        name = msg.DEF.name
        self.latest[name] = (t, msg)
        time_ms = clock_ms(msg)
        if time_ms is not None:
            self.device_time_ms = time_ms
            dev = self.clock.at(time_ms)
        else:
            dev = self.clock.now if self.clock.now is not None else 0.0
        if isinstance(msg, Telemetry):
            self.telemetry.append((t, dev, *self._tele_row(msg)))
        elif isinstance(msg, SimTruth):
            self.truth.append((t, dev, *self._truth_row(msg)))
        elif isinstance(msg, MoveProgress):
            self.progress.append((t, dev, *self._progress_row(msg)))
        elif isinstance(msg, Heartbeat):
            self.heartbeat = msg
        elif isinstance(msg, DeviceStatus):
            self.status = msg
        elif isinstance(msg, ParamValue):
            state = ParamState(msg, t)
            self.params[msg.name] = state
            self.params_by_id[msg.param_id] = state
        elif isinstance(msg, Event):
            self._log(event_entry(msg, t, dev))
        elif isinstance(msg, MoveResult):
            self.move_results.append((t, msg))
        elif isinstance(msg, Ack):
            self.last_ack = msg
        elif isinstance(msg, DeviceInfo):
            self.device_info = msg
        self._bump()

    def _log(self, entry: LogEntry) -> None:
        self.events.append(entry)
        self.events_total += 1

    def note(self, severity: Severity, code: str, text: str) -> None:
        """Add a host-side entry to the event log (link lost, handshake, refusals...)."""
        self._log(LogEntry(time.time(), severity, "host", text, self.clock.now, code))
        self._bump()

    def set_link_state(self, state: str) -> None:
        self.link_state = state
        self._bump()

    def clear(self) -> None:
        """Forget everything (a replay seeking backwards starts again from an empty store)."""
        for ring in (self.telemetry, self.truth, self.progress):
            ring.clear()
        self.events.clear()
        self.events_total = 0
        self.move_results.clear()
        self.params.clear()
        self.params_by_id.clear()
        self.device_info = self.status = self.heartbeat = self.last_ack = None
        self.latest.clear()
        self.device_time_ms = None
        self.clock = DeviceClock()
        self._bump()

    # --- readers ------------------------------------------------------------------------------

    @property
    def flags(self) -> int:
        """The device's latest StatusFlags (from TELEMETRY, HEARTBEAT or DEVICE_STATUS)."""
        best: tuple[float, int] | None = None
        for name in ("TELEMETRY", "HEARTBEAT", "DEVICE_STATUS"):
            item = self.latest.get(name)
            if item is not None and (best is None or item[0] >= best[0]):
                best = (item[0], item[1].flags)
        return best[1] if best is not None else 0

    @property
    def state(self) -> int | None:
        """The device's latest MoveState, or ``None`` before any report."""
        best: tuple[float, int] | None = None
        for name in ("TELEMETRY", "HEARTBEAT", "DEVICE_STATUS"):
            item = self.latest.get(name)
            if item is not None and (best is None or item[0] >= best[0]):
                best = (item[0], item[1].state)
        return best[1] if best is not None else None

    def wait_for(self, predicate: Callable[[], bool], timeout: float) -> bool:
        """Block until ``predicate()`` is true (re-checked on every update) or ``timeout`` s."""
        deadline = time.monotonic() + timeout
        with self.changed:
            while not predicate():
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self.changed.wait(left)
            return True
