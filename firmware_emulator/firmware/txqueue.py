"""The firmware's software transmit buffer in front of the UART.

A byte budget (``capacity``, 1024 bytes by default, counted in wire bytes) shared by whole
frames; the UART interrupt drains it. When a frame does not fit it is dropped rather than
delaying the control loop (SPEC section 10). Control frames (ACK, MOVE_RESULT, EVENT, ...) go
ahead of queued bulk frames (TELEMETRY, SIM_TRUTH) that have not started on the wire, each kind
in its own order, so a command's answer never waits behind queued telemetry. Bulk frames must
leave ``reserve`` bytes free, and a control frame that still does not fit evicts queued bulk
frames, oldest first. A frame takes its sequence number (and is encoded) only when it starts
on the wire, so the host sees consecutive numbers (SPEC section 3): an evicted frame never had
one, and is counted only in ``dropped`` (DEVICE_STATUS.tx_overflows).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable

from protocol.constants import MAX_WIRE

#: A queued frame: its encoder (sequence number -> wire bytes) and its size on the wire.
Pending = tuple[Callable[[int], bytes], int]


class TxQueue:
    """Frames waiting for the UART. ``take`` returns the bytes; frames start as it reaches them."""

    __slots__ = ("_bulk", "_controls", "_wire", "_wire_at", "capacity", "dropped", "reserve",
                 "seq", "started", "used")

    def __init__(self, capacity: int = 1024) -> None:
        self.capacity = capacity
        self.reserve = min(MAX_WIRE, capacity // 4)
        self._controls: deque[Pending] = deque()
        self._bulk: deque[Pending] = deque()
        self._wire = b""  # the frame on the wire, and how much of it the UART has
        self._wire_at = 0
        self.used = 0  # wire bytes waiting, the rest of the frame on the wire included
        self.seq = 0  # the next frame's sequence number
        self.started = 0  # frames that took a sequence number
        self.dropped = 0

    @property
    def pending(self) -> int:
        """Bytes waiting to be sent."""
        return self.used

    @property
    def controls(self) -> int:
        """Control frames waiting: the frames a control frame queued now goes out behind."""
        return len(self._controls)

    def next_seq(self, bulk: bool) -> int:
        """The sequence number a frame queued now takes, if no control frame overtakes it and
        no eviction moves it up (exact for a control frame)."""
        ahead = len(self._controls) + (len(self._bulk) if bulk else 0)
        return (self.seq + ahead) & 0xFF

    def fits(self, size: int, bulk: bool) -> bool:
        """Whether a frame of ``size`` bytes can be queued now (possibly after evictions)."""
        free = self.capacity - self.used
        if bulk:
            return size <= free - self.reserve
        if size <= free:
            return True
        return size <= free + sum(item[1] for item in self._bulk)

    def push(self, encode: Callable[[int], bytes], size: int, bulk: bool) -> int:
        """Queue a frame that :meth:`fits` (``encode`` gives its ``size`` wire bytes for a
        sequence number); returns how many bulk frames were evicted."""
        evicted = 0
        if bulk:
            self._bulk.append((encode, size))
        else:
            waiting = self._bulk
            while size > self.capacity - self.used and waiting:
                self.used -= waiting.popleft()[1]
                evicted += 1
            self._controls.append((encode, size))
        self.used += size
        self.dropped += evicted
        return evicted

    def take(self, max_bytes: int) -> bytes:
        """Up to ``max_bytes`` bytes for the UART."""
        out: list[bytes] = []
        budget = max_bytes
        while budget > 0:
            if self._wire_at == len(self._wire):
                waiting = self._controls or self._bulk
                if not waiting:
                    break
                self._wire = waiting.popleft()[0](self.seq)
                self._wire_at = 0
                self.seq = (self.seq + 1) & 0xFF
                self.started += 1
            at = self._wire_at
            chunk = self._wire[at:at + budget]
            out.append(chunk)
            budget -= len(chunk)
            self._wire_at = at + len(chunk)
        sent = b"".join(out)
        self.used -= len(sent)
        return sent
