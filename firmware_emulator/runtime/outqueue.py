"""The bounded buffer of bytes on their way to the host (the host adapter's receive buffer).

Each byte carries the simulated time (line units) at which it reaches the host; the server writes
it to the port once that time is due on the wall clock. The buffer holds at most ``limit``
bytes, due or not. What happens when it is full is the server's policy (documented there): it
either holds the simulation back (accelerated modes, host alive) or drops the newest bytes here,
counting them in :attr:`dropped`.
"""

from __future__ import annotations

from bisect import bisect_right
from collections import deque
from collections.abc import Sequence

OUT_QUEUE_LIMIT: int = 4096


class OutQueue:
    """FIFO of (due time, byte) in non-decreasing due-time order, bounded to ``limit`` bytes."""

    def __init__(self, limit: int = OUT_QUEUE_LIMIT) -> None:
        self.limit = limit
        self._chunks: deque[tuple[Sequence[int], bytes]] = deque()
        self._head = 0  # bytes of the first chunk already moved to _ready
        self._ready = bytearray()  # due, waiting for the port to take them
        self._size = 0
        self.dropped = 0
        self.pushed = 0
        self.written = 0

    def __len__(self) -> int:
        return self._size

    @property
    def room(self) -> int:
        return self.limit - self._size

    def push(self, times: Sequence[int], data: bytes) -> int:
        """Queue bytes; drops (and counts) what does not fit. Returns the bytes dropped."""
        n = len(data)
        if n == 0:
            return 0
        keep = min(n, self.room)
        if keep < n:
            self.dropped += n - keep
            times, data = times[:keep], data[:keep]
        if keep:
            self._chunks.append((times, data))
            self._size += keep
            self.pushed += keep
        return n - keep

    def promote(self, now_u: int | None) -> None:
        """Move every byte due at ``now_u`` (all when None) to the ready buffer."""
        while self._chunks:
            times, data = self._chunks[0]
            end = len(data) if now_u is None else bisect_right(times, now_u, self._head)
            if end > self._head:
                self._ready += data[self._head:end]
                self._head = end
            if self._head < len(data):
                return
            self._chunks.popleft()
            self._head = 0

    def next_due(self) -> int | None:
        """Due time of the first byte not yet ready, if any."""
        if not self._chunks:
            return None
        return self._chunks[0][0][self._head]

    def next_end_due(self) -> int | None:
        """Due time of the first frame delimiter (0x00) not yet ready, else of the last byte
        queued: when the host can next use what is on its way (a frame is of no use to it
        before its delimiter)."""
        head = self._head
        for times, data in self._chunks:
            end = data.find(0, head)
            if end >= 0:
                return times[end]
            head = 0
        if not self._chunks:
            return None
        times, _ = self._chunks[-1]
        return times[-1]

    @property
    def ready(self) -> bytearray:
        return self._ready

    def consume(self, n: int) -> None:
        """``n`` ready bytes were written to the port."""
        del self._ready[:n]
        self._size -= n
        self.written += n

    def clear(self) -> int:
        """Forget everything (a new client gets a fresh link); returns the bytes discarded."""
        n = self._size
        self._chunks.clear()
        self._ready.clear()
        self._head = 0
        self._size = 0
        return n
