"""Replay a recording: frames re-decoded from the raw channels, paced on a scalable clock.

:class:`Player` feeds a :class:`Store` and :class:`LinkListener` objects exactly as a live link
does (``on_frame`` for received frames, ``on_tx`` for sent ones), so a UI shows a recording with
the same code as a live session. It runs on its own thread (or synchronously with
:meth:`Player.run`) and offers play/pause, speed (0 or ``inf`` = as fast as possible), precise
seek and single-step. Seeking backwards clears the store and replays from the start to the
target without pacing (the store's ring buffers must be rebuilt in order).

Two clocks can pace a replay: ``host`` (the receive times: what the operator saw) or ``device``
(the device time each frame carried: a recording made against an emulator at ``--speedup max``
replays at the robot's own pace). Positions and seeks are in seconds of the chosen clock from
the start of the recording; a clock that goes backwards (a reboot) is held, never rewound.
"""

from __future__ import annotations

import bisect
import math
import os
import threading
import time
from collections.abc import Iterable
from dataclasses import dataclass

from groundstation.errors import ReplayError
from groundstation.link.link import LinkListener
from groundstation.recording import schemas as sc
from groundstation.recording.reader import Recording
from groundstation.store import Store
from protocol import Frame, FrameError, StreamDecoder


@dataclass(frozen=True)
class ReplayItem:
    t_ns: int  # host log time
    direction: str  # "rx" or "tx"
    item: Frame | FrameError
    wire: bytes  # the raw message data (frame + delimiter)
    device_ns: int = 0  # the device time it carried or followed (MCAP publish time)


def load_items(recording: Recording, *, start_ns: int | None = None,
               end_ns: int | None = None) -> list[ReplayItem]:
    """Every raw frame of both directions, decoded, in log-time order."""
    decoders = {sc.RAW_RX: StreamDecoder(), sc.RAW_TX: StreamDecoder()}
    items: list[ReplayItem] = []
    for m in recording.messages([sc.RAW_RX, sc.RAW_TX], start_ns=start_ns, end_ns=end_ns,
                                file_order=True):
        direction = "rx" if m.topic == sc.RAW_RX else "tx"
        for item in decoders[m.topic].feed(m.data):
            items.append(ReplayItem(m.log_time_ns, direction, item, m.data,
                                    m.publish_time_ns))
    items.sort(key=lambda i: i.t_ns)  # stable: file order within equal times
    return items


def _pace_times(items: list[ReplayItem], clock: str) -> list[int]:
    """Each item's time on the chosen clock, made non-decreasing."""
    out: list[int] = []
    last = None
    for it in items:
        t = it.t_ns if clock == "host" else it.device_ns
        last = t if last is None else max(last, t)
        out.append(last)
    return out


class Player:
    """Replays ``path`` into ``store`` and ``listeners``; times are seconds from the start."""

    def __init__(self, path: str | os.PathLike[str], *, store: Store | None = None,
                 listeners: Iterable[LinkListener] = (), speed: float = 1.0,
                 start_s: float | None = None, end_s: float | None = None,
                 clock: str = "host") -> None:
        if clock not in ("host", "device"):
            raise ReplayError(f"unknown replay clock {clock!r} (host or device)")
        self.clock = clock
        self.recording = Recording(path)
        self.store = store if store is not None else Store()
        self.listeners = list(listeners)
        all_items = load_items(self.recording)
        if not all_items:
            raise ReplayError(f"{path}: no raw frames to replay")
        pace = _pace_times(all_items, clock)
        self.t0_ns = pace[0]
        lo = self.t0_ns + int((start_s or 0.0) * 1e9)
        hi = self.t0_ns + int(end_s * 1e9) if end_s is not None else None
        keep = [k for k, t in enumerate(pace) if t >= lo and (hi is None or t < hi)]
        self.items = [all_items[k] for k in keep]
        if not self.items:
            span = (pace[-1] - self.t0_ns) / 1e9
            until = f"{end_s:g} s" if end_s is not None else "the end"
            raise ReplayError(f"{path}: nothing from {start_s or 0:g} s to {until}: the "
                              f"recording holds 0 to {span:.2f} s ({clock} clock)")
        self._times = [pace[k] for k in keep]
        self.speed = speed
        self._index = 0
        self._lock = threading.RLock()
        self._wake = threading.Event()
        self._playing = False
        self._stop = False
        self._thread: threading.Thread | None = None
        self._anchor_wall = 0.0
        self._anchor_ns = self._times[0]
        self.finished = threading.Event()

    # --- positions ----------------------------------------------------------------------------

    @property
    def duration_s(self) -> float:
        return (self._times[-1] - self.t0_ns) / 1e9

    @property
    def start_s(self) -> float:
        return (self._times[0] - self.t0_ns) / 1e9

    @property
    def position_s(self) -> float:
        """Recording time of the next item to play (or the end)."""
        with self._lock:
            if self._index >= len(self.items):
                return self.duration_s
            return (self._times[self._index] - self.t0_ns) / 1e9

    @property
    def index(self) -> int:
        return self._index

    @property
    def playing(self) -> bool:
        return self._playing

    # --- delivery -----------------------------------------------------------------------------

    def _deliver(self, ri: ReplayItem) -> None:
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
            self._anchor_ns = self._times[min(self._index, len(self.items) - 1)]
            self._anchor_wall = time.monotonic()
            return done

    def seek(self, t_s: float) -> None:
        """Jump to recording time ``t_s``: the store then holds exactly what came before it."""
        target = self.t0_ns + int(t_s * 1e9)
        with self._lock:
            new_index = bisect.bisect_left(self._times, target)
            if new_index < self._index:
                self.store.clear()
                self._index = 0
            while self._index < new_index:
                self._deliver(self.items[self._index])
                self._index += 1
            self._anchor_ns = target
            self._anchor_wall = time.monotonic()
        self._wake.set()

    def set_speed(self, speed: float) -> None:
        with self._lock:
            # re-anchor so the position does not jump when the rate changes
            self._anchor_ns = self._media_now()
            self._anchor_wall = time.monotonic()
            self.speed = speed
        self._wake.set()

    def _media_now(self) -> int:
        if not self._playing or self._fast:
            return self._anchor_ns
        return self._anchor_ns + int((time.monotonic() - self._anchor_wall) * self.speed * 1e9)

    @property
    def _fast(self) -> bool:
        return self.speed <= 0 or math.isinf(self.speed)

    # --- playing ------------------------------------------------------------------------------

    def play(self) -> None:
        """Start (or resume) playing on a background thread."""
        with self._lock:
            if self._playing:
                return
            self._anchor_wall = time.monotonic()  # resume from the paused position
            self._playing = True
            self.finished.clear()
        if self._thread is None or not self._thread.is_alive():
            self._stop = False
            self._thread = threading.Thread(target=self._loop, name="gs-replay", daemon=True)
            self._thread.start()
        self._wake.set()

    def pause(self) -> None:
        with self._lock:
            self._anchor_ns = self._media_now()
            self._playing = False
        self._wake.set()

    def close(self) -> None:
        self._stop = True
        self._playing = False
        self._wake.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(2)

    def run(self) -> None:
        """Play to the end on the calling thread (the headless CLI)."""
        with self._lock:
            self._playing = True
            self._anchor_wall = time.monotonic()
            if self._index < len(self.items):
                self._anchor_ns = self._times[self._index]
        self._loop()

    def _loop(self) -> None:
        while not self._stop:
            with self._lock:
                if self._index >= len(self.items):
                    self._playing = False
                    self.finished.set()
                    return
                if not self._playing:
                    wait = None
                else:
                    ri = self.items[self._index]
                    due = self._times[self._index]
                    if self._fast:
                        wait = 0.0
                    else:
                        ahead_ns = due - self._media_now()
                        wait = max(0.0, ahead_ns / 1e9 / self.speed)
                    if wait <= 0.0005:
                        self._deliver(ri)
                        self._index += 1
                        if self._fast:
                            self._anchor_ns = due
                        continue
            # pacing, interruptible by pause/seek/speed changes
            self._wake.wait(wait if wait is not None else 0.5)
            self._wake.clear()
