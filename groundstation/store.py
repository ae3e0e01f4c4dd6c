"""What the ground station knows: telemetry ring buffers, device state, parameters and events.

The link's reader thread calls :meth:`Store.ingest` for every frame; any other thread (a UI timer,
the CLI) reads. Ring buffers are numpy structured arrays with one column per wire field (in its
raw unit, as the field name says) plus ``host_time`` (s, Unix). A UI redraws from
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
    """A structured dtype: ``host_time`` then every numeric field of the message, wire-typed."""
    cols = [("host_time", "<f8")]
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


@dataclass(frozen=True)
class LogEntry:
    """One line of the event log: a device EVENT or something the ground station noticed."""

    host_time: float
    device_time_ms: int | None
    severity: Severity
    source: str  # "device" or "host"
    code: str  # EventCode name for device events, a short tag for host notes
    text: str
    value: int = 0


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


def _row_getter(mdef: MessageDef) -> Callable[[object], tuple[Any, ...]]:
    if not any(f.is_text for f in mdef.fields):
        return tuple  # messages are named tuples of their wire values
    names = [f.name for f in mdef.fields if not f.is_text]
    get = attrgetter(*names)
    if len(names) == 1:
        return lambda msg: (get(msg),)
    return get  # type: ignore[return-value]


class Store:
    """Thread-safe state of one session; fed by :meth:`ingest`, read by anyone."""

    def __init__(self, telemetry_capacity: int = TELEMETRY_CAPACITY,
                 truth_capacity: int = TRUTH_CAPACITY, events_capacity: int = 2000) -> None:
        self.telemetry = Ring.for_message(Telemetry.DEF, telemetry_capacity)
        self.truth = Ring.for_message(SimTruth.DEF, truth_capacity)
        self.progress = Ring.for_message(MoveProgress.DEF, 36_000)
        self._tele_row = _row_getter(Telemetry.DEF)
        self._truth_row = _row_getter(SimTruth.DEF)
        self._progress_row = _row_getter(MoveProgress.DEF)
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
        if isinstance(msg, Telemetry):
            self.telemetry.append((t, *self._tele_row(msg)))
        elif isinstance(msg, SimTruth):
            self.truth.append((t, *self._truth_row(msg)))
        elif isinstance(msg, MoveProgress):
            self.progress.append((t, *self._progress_row(msg)))
        elif isinstance(msg, Heartbeat):
            self.heartbeat = msg
        elif isinstance(msg, DeviceStatus):
            self.status = msg
        elif isinstance(msg, ParamValue):
            state = ParamState(msg, t)
            self.params[msg.name] = state
            self.params_by_id[msg.param_id] = state
        elif isinstance(msg, Event):
            try:
                code = EventCode(msg.code).name
            except ValueError:
                code = str(msg.code)
            try:
                severity = Severity(msg.severity)
            except ValueError:
                severity = Severity.INFO
            self._log(LogEntry(t, msg.time_ms, severity, "device", code, msg.text, msg.value))
        elif isinstance(msg, MoveResult):
            self.move_results.append((t, msg))
        elif isinstance(msg, Ack):
            self.last_ack = msg
        elif isinstance(msg, DeviceInfo):
            self.device_info = msg
        time_ms = clock_ms(msg)
        if time_ms is not None:
            self.device_time_ms = time_ms
        self._bump()

    def _log(self, entry: LogEntry) -> None:
        self.events.append(entry)
        self.events_total += 1

    def note(self, severity: Severity, code: str, text: str) -> None:
        """Add a host-side entry to the event log (link lost, handshake, refusals...)."""
        self._log(LogEntry(time.time(), self.device_time_ms, severity, "host", code, text))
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
        self._bump()

    # --- readers ------------------------------------------------------------------------------

    @property
    def flags(self) -> int:
        """The device's latest StatusFlags (from TELEMETRY, HEARTBEAT or DEVICE_STATUS)."""
        best: tuple[float, int] | None = None
        for name in ("TELEMETRY", "HEARTBEAT", "DEVICE_STATUS"):
            item = self.latest.get(name)
            if item is not None and (best is None or item[0] >= best[0]):
                best = (item[0], item[1].flags)  # type: ignore[attr-defined]
        return best[1] if best is not None else 0

    @property
    def state(self) -> int | None:
        """The device's latest MoveState, or ``None`` before any report."""
        best: tuple[float, int] | None = None
        for name in ("TELEMETRY", "HEARTBEAT", "DEVICE_STATUS"):
            item = self.latest.get(name)
            if item is not None and (best is None or item[0] >= best[0]):
                best = (item[0], item[1].state)  # type: ignore[attr-defined]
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
