"""What the plots draw: columns of samples on a device-time axis, in display units.

The live store (ring buffers filled by the link layer's reader) and a replayed recording both
reach the plots as a :class:`TelemetrySource`, so the same widgets serve both. Display units are
the operator's: degrees, degrees per second, metres per second and metres.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

#: TELEMETRY columns the UI plots, with the factor from the wire unit to the display unit.
TELEMETRY_FIELDS: dict[str, tuple[str, float]] = {
    "yaw": ("yaw_mdeg", 1e-3),  # deg
    "yaw_rate": ("yaw_rate_mdeg_s", 1e-3),  # deg/s
    "cmd_left": ("cmd_left_mm_s", 1e-3),  # m/s
    "cmd_right": ("cmd_right_mm_s", 1e-3),
    "meas_left": ("meas_left_mm_s", 1e-3),
    "meas_right": ("meas_right_mm_s", 1e-3),
    "x": ("x_mm", 1e-3),  # m
    "y": ("y_mm", 1e-3),
    "theta": ("theta_mdeg", 1e-3),  # deg
    "pid_error": ("pid_error_mdeg", 1e-3),  # deg
}

#: SIM_TRUTH columns (simulation only, kept apart from the estimates).
TRUTH_FIELDS: dict[str, tuple[str, float]] = {
    "x": ("x_um", 1e-6),
    "y": ("y_um", 1e-6),
    "theta": ("theta_mdeg", 1e-3),
    "yaw_rate": ("yaw_rate_mdeg_s", 1e-3),
}


def _empty() -> np.ndarray:
    return np.zeros(0, dtype=np.float64)


@dataclass(frozen=True)
class Columns:
    """Samples on a shared, ascending time axis ``t`` (device seconds)."""

    t: np.ndarray = field(default_factory=_empty)
    data: Mapping[str, np.ndarray] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.t)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.data[name]

    def get(self, name: str) -> np.ndarray:
        """A column, or an empty array when this source does not have it."""
        col = self.data.get(name)
        return col if col is not None else _empty()

    def between(self, t0: float, t1: float) -> Columns:
        """The samples with t0 <= t <= t1 (views, no copy)."""
        a = int(np.searchsorted(self.t, t0, side="left"))
        b = int(np.searchsorted(self.t, t1, side="right"))
        return Columns(self.t[a:b], {k: v[a:b] for k, v in self.data.items()})

    def last(self, name: str) -> float | None:
        col = self.data.get(name)
        return float(col[-1]) if col is not None and len(col) else None


@dataclass(frozen=True)
class TelemetryWindow:
    """Estimates (TELEMETRY) and, on an emulator, ground truth (SIM_TRUTH) for one time span."""

    telemetry: Columns = field(default_factory=Columns)
    truth: Columns = field(default_factory=Columns)


class TelemetrySource(Protocol):
    """Anything the plots can read: the live store or a replayed recording."""

    def poll(self) -> None:
        """Take in whatever arrived since the last call (cheap; called on the UI tick)."""
        ...

    @property
    def version(self) -> int:
        """Changes whenever the data (or, for replay, the shown position) changes."""
        ...

    def latest_time(self) -> float | None:
        """Device time (s) of the newest sample shown, or None before the first."""
        ...

    def window(self, t0: float, t1: float) -> TelemetryWindow:
        """The samples with t0 <= t <= t1."""
        ...


class ArraysSource:
    """A :class:`TelemetrySource` over fixed arrays (a recording, or test data)."""

    def __init__(self, telemetry: Columns, truth: Columns | None = None) -> None:
        self.telemetry = telemetry
        self.truth = truth if truth is not None else Columns()
        self._version = 1

    def poll(self) -> None:
        """Fixed data: nothing arrives."""

    @property
    def version(self) -> int:
        return self._version

    def latest_time(self) -> float | None:
        return float(self.telemetry.t[-1]) if len(self.telemetry) else None

    def window(self, t0: float, t1: float) -> TelemetryWindow:
        return TelemetryWindow(self.telemetry.between(t0, t1), self.truth.between(t0, t1))


def display_values(rows: np.ndarray, fields: Mapping[str, tuple[str, float]]
                   ) -> dict[str, np.ndarray]:
    """Wire rows (the store's ring layout) -> columns in display units, by ``fields``."""
    return {name: rows[wire].astype(np.float64) * factor
            for name, (wire, factor) in fields.items()}


def rows_columns(rows: np.ndarray, fields: Mapping[str, tuple[str, float]]) -> Columns:
    """Wire rows -> :class:`Columns` on their ``device_time`` axis (a replay's timeline)."""
    if not len(rows):
        return Columns()
    return Columns(rows["device_time"].astype(np.float64), display_values(rows, fields))


class GrowingColumns:
    """Append-only columns with a bounded history (oldest rows dropped), amortised O(1).

    Storage is twice the capacity; when full, the newest ``capacity`` rows move to the front.
    :meth:`view` returns :class:`Columns` of views into the storage (valid until the next
    append).
    """

    def __init__(self, names: Iterable[str], capacity: int) -> None:
        self.names = tuple(names)
        self.capacity = capacity
        self._t = np.empty(2 * capacity, dtype=np.float64)
        self._cols = {n: np.empty(2 * capacity, dtype=np.float64) for n in self.names}
        self._n = 0

    def __len__(self) -> int:
        return self._n

    def clear(self) -> None:
        self._n = 0

    def append(self, t: np.ndarray, values: Mapping[str, np.ndarray]) -> None:
        k = len(t)
        if k == 0:
            return
        if k > self.capacity:  # more than we keep: only the newest rows matter
            t = t[-self.capacity:]
            values = {n: v[-self.capacity:] for n, v in values.items()}
            k = self.capacity
        if self._n + k > len(self._t):
            keep = self.capacity - k
            src = slice(self._n - keep, self._n)
            self._t[:keep] = self._t[src]
            for col in self._cols.values():
                col[:keep] = col[src]
            self._n = keep
        dst = slice(self._n, self._n + k)
        self._t[dst] = t
        for n in self.names:
            self._cols[n][dst] = values[n]
        self._n += k

    def view(self) -> Columns:
        n = self._n
        return Columns(self._t[:n], {name: col[:n] for name, col in self._cols.items()})
