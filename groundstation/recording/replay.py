"""Replay a recording into a store and listeners: the CLI's view of the one replay engine.

:class:`Player` reads a :class:`~groundstation.recording.timeline.Timeline` (the recording
decoded once) and feeds a :class:`Store` and :class:`LinkListener` objects exactly as a live
link does (``on_frame`` for received frames, ``on_tx`` for sent ones), so a UI or the CLI shows a
recording with the same code as a live session. It runs on its own thread (or synchronously with
:meth:`Player.run`) and offers play/pause, speed (0 or ``inf`` = as fast as possible), precise
seek and single-step, paced by the :class:`~groundstation.recording.clock.ReplayClock` the UI's
replay uses too. Seeking backwards clears the store and replays from the start to the target
without pacing (the store's ring buffers must be rebuilt in order).

Two clocks can pace a replay: ``host`` (the receive times: what the operator saw) or ``device``
(the timeline's device-time axis, the live view's: a recording made against an emulator at
``--speedup max`` replays at the robot's own pace). Positions and seeks are in seconds of the
chosen clock from the start of the recording.
"""

from __future__ import annotations

import math
import os
import threading
from collections.abc import Iterable

import numpy as np

from groundstation.errors import ReplayError
from groundstation.link.link import LinkListener
from groundstation.recording.clock import ReplayClock
from groundstation.recording.timeline import ReplayItem, Timeline, load_timeline
from groundstation.store import Store
from protocol import Frame


def _pace_times(items: tuple[ReplayItem, ...], clock: str) -> np.ndarray:
    """Each item's time (s) on the chosen clock, made non-decreasing (a host clock stepped
    back is held, never rewound)."""
    if clock == "host":
        t = np.fromiter((it.t_ns for it in items), dtype=np.int64, count=len(items))
        t = (t - t[0]).astype(np.float64) / 1e9
    else:
        t = np.fromiter((it.device_s for it in items), dtype=np.float64, count=len(items))
    return np.maximum.accumulate(t)


class Player:
    """Replays ``path`` (or a loaded ``timeline``) into ``store`` and ``listeners``; times are
    seconds from the start."""

    def __init__(self, path: str | os.PathLike[str] | None = None, *,
                 timeline: Timeline | None = None, store: Store | None = None,
                 listeners: Iterable[LinkListener] = (), speed: float = 1.0,
                 start_s: float | None = None, end_s: float | None = None,
                 clock: str = "host") -> None:
        if clock not in ("host", "device"):
            raise ReplayError(f"unknown replay clock {clock!r} (host or device)")
        if timeline is None:
            if path is None:
                raise ReplayError("Player needs a recording's path or its timeline")
            timeline = load_timeline(path)
        if not timeline.items:
            raise ReplayError(f"{timeline.path}: no raw frames to replay (a timeline loaded "
                              "without its items)")
        self.clock_name = clock
        self.timeline = timeline
        self.store = store if store is not None else Store()
        self.listeners = list(listeners)
        pace = _pace_times(timeline.items, clock)
        self.t0_s = float(pace[0])
        lo = self.t0_s + (start_s or 0.0)
        hi = self.t0_s + end_s if end_s is not None else math.inf
        keep = np.flatnonzero((pace >= lo - 1e-9) & (pace < hi))
        if not len(keep):
            span = float(pace[-1]) - self.t0_s
            until = f"{end_s:g} s" if end_s is not None else "the end"
            raise ReplayError(f"{timeline.path}: nothing from {start_s or 0:g} s to {until}: "
                              f"the recording holds 0 to {span:.2f} s ({clock} clock)")
        self.items = timeline.items[int(keep[0]):int(keep[-1]) + 1]
        self.current = self.items[0]
        self._times = pace[int(keep[0]):int(keep[-1]) + 1] - self.t0_s
        self.speed = speed
        self.clock = ReplayClock(float(self._times[0]), float(self._times[-1]),
                                 speed=speed if not self._fast else 1.0, limits=None)
        self._index = 0
        self._lock = threading.RLock()
        self._wake = threading.Event()
        self._stop = False
        self._thread: threading.Thread | None = None
        self.finished = threading.Event()

    # --- positions ----------------------------------------------------------------------------

    @property
    def duration_s(self) -> float:
        return float(self._times[-1])

    @property
    def start_s(self) -> float:
        return float(self._times[0])

    @property
    def position_s(self) -> float:
        """Recording time of the next item to play (or the end)."""
        with self._lock:
            if self._index >= len(self.items):
                return self.duration_s
            return float(self._times[self._index])

    @property
    def index(self) -> int:
        return self._index

    @property
    def playing(self) -> bool:
        return not self.clock.paused

    # --- delivery -----------------------------------------------------------------------------

    def _deliver(self, ri: ReplayItem) -> None:
        self.current = ri  # what the listeners are being given (its device time, for one)
        item = ri.item
        if ri.direction == "rx":
            if isinstance(item, Frame):
                self.store.ingest(item, ri.t_ns)
                for listener in self.listeners:
                    listener.on_frame(item, ri.t_ns)
            else:
                for listener in self.listeners:
                    listener.on_error(item, ri.t_ns)
        elif isinstance(item, Frame):
            for listener in self.listeners:
                listener.on_tx(item.msg, ri.wire, item.flags, ri.t_ns)

    def step(self, n: int = 1) -> int:
        """Deliver the next ``n`` items at once (paused stepping); returns how many."""
        with self._lock:
            done = 0
            while done < n and self._index < len(self.items):
                self._deliver(self.items[self._index])
                self._index += 1
                done += 1
            self.clock.seek(float(self._times[min(self._index, len(self.items) - 1)]))
            return done

    def seek(self, t_s: float) -> None:
        """Jump to recording time ``t_s``: the store then holds exactly what came before it."""
        with self._lock:
            new_index = int(np.searchsorted(self._times, t_s, side="left"))
            if new_index < self._index:
                self.store.clear()
                self._index = 0
            while self._index < new_index:
                self._deliver(self.items[self._index])
                self._index += 1
            self.clock.seek(t_s)
        self._wake.set()

    def set_speed(self, speed: float) -> None:
        with self._lock:
            self.speed = speed
            if not self._fast:
                self.clock.set_speed(speed)  # re-anchored: the position does not jump
        self._wake.set()

    @property
    def _fast(self) -> bool:
        return self.speed <= 0 or math.isinf(self.speed)

    # --- playing ------------------------------------------------------------------------------

    def play(self) -> None:
        """Start (or resume) playing on a background thread."""
        with self._lock:
            if not self.clock.paused:
                return
            self.clock.play()
            self.finished.clear()
        if self._thread is None or not self._thread.is_alive():
            self._stop = False
            self._thread = threading.Thread(target=self._loop, name="gs-replay", daemon=True)
            self._thread.start()
        self._wake.set()

    def pause(self) -> None:
        with self._lock:
            self.clock.pause()
        self._wake.set()

    def close(self) -> None:
        self._stop = True
        self.clock.pause()
        self._wake.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(2)

    def run(self) -> None:
        """Play to the end on the calling thread (the headless CLI)."""
        with self._lock:
            if self._index < len(self.items):
                self.clock.seek(float(self._times[self._index]))
            self.clock.play()
        self._loop()

    def _loop(self) -> None:
        while not self._stop:
            with self._lock:
                if self._index >= len(self.items):
                    self.clock.pause()
                    self.finished.set()
                    return
                if self.clock.paused:
                    wait = None
                else:
                    due = float(self._times[self._index])
                    wait = 0.0 if self._fast else (due - self.clock.position) / self.speed
                    if wait <= 0.0005:
                        self._deliver(self.items[self._index])
                        self._index += 1
                        if self._fast:
                            self.clock.seek(due)
                        continue
            # pacing, interruptible by pause/seek/speed changes
            self._wake.wait(wait if wait is not None else 0.5)
            self._wake.clear()
