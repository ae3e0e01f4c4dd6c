"""Replay as a :class:`~groundstation.ui.series.TelemetrySource`: the loaded recording seen up to
the replay clock's position, so the live plots draw it unchanged.

Pause, 0.1x … 10x, single steps (one TELEMETRY sample), seeking to any time: all of it only
moves the clock, so every operation is immediate whatever the recording's length.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from groundstation.recording.clock import ReplayClock
from groundstation.store import LogEntry
from groundstation.ui.intended import IntendedPath
from groundstation.ui.replay_data import RecordedMove, ReplayData
from groundstation.ui.series import TelemetryWindow


class ReplayPlayer:
    def __init__(self, data: ReplayData, *, clock: Callable[[], float] = time.monotonic
                 ) -> None:
        self.data = data
        self.clock = ReplayClock(data.start, data.end, clock=clock)
        self._version = 0
        self._shown: float | None = None
        self._move_times = np.array([m.time_s for m in data.moves], dtype=np.float64)

    def extend(self, data: ReplayData) -> None:
        """Take the whole recording whose first part this player shows (same start): the
        position, speed and play state stay."""
        self.data = data
        self.clock.end = data.end
        self._move_times = np.array([m.time_s for m in data.moves], dtype=np.float64)
        self._version += 1

    # --- TelemetrySource --------------------------------------------------------------------

    def poll(self) -> None:
        pos = self.clock.position
        if pos != self._shown:
            self._shown = pos
            self._version += 1

    @property
    def version(self) -> int:
        return self._version

    @property
    def position(self) -> float:
        return self.clock.position

    def latest_time(self) -> float | None:
        return self.clock.position

    def window(self, t0: float, t1: float) -> TelemetryWindow:
        t1 = min(t1, self.clock.position)
        return TelemetryWindow(self.data.telemetry.between(t0, t1),
                               self.data.truth.between(t0, t1))

    # --- control ----------------------------------------------------------------------------

    def step(self, n: int = 1) -> float:
        """Pause and move ``n`` TELEMETRY samples forward (negative: back)."""
        self.clock.pause()
        t = self.data.telemetry.t
        pos = self.clock.position
        if n >= 0:
            i = int(np.searchsorted(t, pos, side="right")) - 1 + n
        else:
            i = int(np.searchsorted(t, pos, side="left")) + n
        i = min(max(i, 0), len(t) - 1)
        self.clock.seek(float(t[i]))
        return self.clock.position

    def seek(self, position: float) -> None:
        self.clock.seek(position)

    # --- what goes with the position --------------------------------------------------------

    def log_until(self, position: float | None = None) -> list[LogEntry]:
        pos = self.clock.position if position is None else position
        n = int(np.searchsorted(self.data.log_times, pos, side="right"))
        return list(self.data.log[:n])

    def current_move(self, position: float | None = None) -> RecordedMove | None:
        pos = self.clock.position if position is None else position
        i = int(np.searchsorted(self._move_times, pos, side="right")) - 1
        return self.data.moves[i] if i >= 0 else None

    def intended(self) -> IntendedPath | None:
        move = self.current_move()
        return move.intended if move is not None else None
