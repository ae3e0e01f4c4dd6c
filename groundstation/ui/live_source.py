"""The live :class:`~groundstation.ui.series.TelemetrySource`: the link store, mirrored.

The link layer's :class:`groundstation.store.Store` keeps raw wire rows in ring buffers (an hour of
telemetry). Copying a whole ring on every redraw would cost megabytes per frame, so this mirror
pulls only the rows appended since the last poll (``Ring.since``), converts them once to display
units, and keeps a bounded history for the plots. Their time axis is the store's own
``device_time`` column: the one :class:`~groundstation.store.DeviceClock` of the session, fed
every received frame in arrival order, which a replay of the session's recording uses too.
"""

from __future__ import annotations

from groundstation.store import Ring, Store
from groundstation.ui.series import (
    TELEMETRY_FIELDS,
    TRUTH_FIELDS,
    GrowingColumns,
    TelemetryWindow,
    display_values,
)

HISTORY_ROWS = 60_000  # 10 minutes at 100 Hz: the XY path of a long polygon fits


class _Mirror:
    def __init__(self, ring: Ring, fields: dict[str, tuple[str, float]], capacity: int) -> None:
        self.ring = ring
        self.fields = fields
        self.columns = GrowingColumns(fields, capacity)
        self.cursor = 0

    def poll(self) -> int:
        if self.ring.total < self.cursor:  # the store was cleared
            self.columns.clear()
            self.cursor = 0
        rows, self.cursor = self.ring.since(self.cursor)
        if len(rows) == 0:
            return 0
        self.columns.append(rows["device_time"], display_values(rows, self.fields))
        return len(rows)


class LiveSource:
    """Mirror of the store's TELEMETRY and SIM_TRUTH rings; call :meth:`poll` on the UI tick."""

    def __init__(self, store: Store, capacity: int = HISTORY_ROWS) -> None:
        self._tel = _Mirror(store.telemetry, TELEMETRY_FIELDS, capacity)
        self._truth = _Mirror(store.truth, TRUTH_FIELDS, capacity // 2)
        self._version = 0

    def poll(self) -> None:
        if self._tel.poll() + self._truth.poll():
            self._version += 1

    @property
    def version(self) -> int:
        return self._version

    def latest_time(self) -> float | None:
        t = self._tel.columns.view().t
        return float(t[-1]) if len(t) else None

    def window(self, t0: float, t1: float) -> TelemetryWindow:
        return TelemetryWindow(self._tel.columns.view().between(t0, t1),
                               self._truth.columns.view().between(t0, t1))
