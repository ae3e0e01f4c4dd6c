"""The replay clock: a position in recording time that runs at ``speed`` x wall time.

The one clock that paces a replay, in the UI (over the timeline's columns) and in the CLI's
:class:`~groundstation.recording.replay.Player` (over its frames). It is anchored (wall time,
position) at each change of state, so pausing, seeking and changing speed never make the shown
time jump, and it stops at the end of the recording. The wall clock is injected, which makes it
exact in tests.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

SPEEDS: tuple[float, ...] = (0.1, 0.25, 0.5, 1.0, 2.0, 5.0, 10.0)


class ReplayClock:
    def __init__(self, start: float, end: float, *, speed: float = 1.0,
                 clock: Callable[[], float] = time.monotonic,
                 limits: tuple[float, float] | None = (SPEEDS[0], SPEEDS[-1])) -> None:
        if end < start:
            raise ValueError("end before start")
        if not speed > 0 or math.isinf(speed):
            raise ValueError(f"a replay clock runs at a finite speed > 0, not {speed}")
        self._limits = limits  # the UI's 0.1x … 10x; None: any speed (the CLI's --speed)
        self.start = start
        self.end = end
        self._clock = clock
        self._speed = speed
        self._paused = True
        self._anchor_wall = clock()
        self._anchor_pos = start

    # --- reading ----------------------------------------------------------------------------

    @property
    def position(self) -> float:
        if self._paused:
            return self._anchor_pos
        pos = self._anchor_pos + (self._clock() - self._anchor_wall) * self._speed
        return min(pos, self.end)

    @property
    def paused(self) -> bool:
        return self._paused

    @property
    def speed(self) -> float:
        return self._speed

    @property
    def at_end(self) -> bool:
        return self.position >= self.end

    # --- control ----------------------------------------------------------------------------

    def _anchor(self) -> None:
        self._anchor_pos = self.position
        self._anchor_wall = self._clock()

    def play(self) -> None:
        if self.at_end:  # playing from the end restarts, as every media player does
            self._anchor_pos = self.start
        self._anchor_wall = self._clock()
        self._paused = False

    def pause(self) -> None:
        self._anchor()
        self._paused = True

    def toggle(self) -> None:
        if self._paused:
            self.play()
        else:
            self.pause()

    def set_speed(self, speed: float) -> None:
        self._anchor()
        if self._limits is not None:
            speed = min(max(speed, self._limits[0]), self._limits[1])
        self._speed = speed

    def faster(self) -> float:
        self.set_speed(next((s for s in SPEEDS if s > self._speed + 1e-9), SPEEDS[-1]))
        return self._speed

    def slower(self) -> float:
        self.set_speed(next((s for s in reversed(SPEEDS) if s < self._speed - 1e-9), SPEEDS[0]))
        return self._speed

    def seek(self, position: float) -> None:
        self._anchor_pos = min(max(position, self.start), self.end)
        self._anchor_wall = self._clock()
