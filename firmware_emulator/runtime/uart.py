"""The UART between host and device, both directions, in simulated time.

Time on the line is counted in integer *line units*: 1 unit = 1e-6 / baud seconds, so one 8N1
byte (10 bits) is exactly 10,000,000 units at any baud, one microsecond is ``baud`` units and
every device tick and servo period is a whole number of units: no rounding drift, ever.

Host -> device (:class:`UartRx`): bytes read from the port wait in a bounded line queue (the
host adapter's buffer; when it is full the server stops reading the port, so the kernel's pty or
socket buffer fills and the host's ``write`` blocks, as with a real USB adapter). They leave one
byte time apart, pass the direction's faults, and land in the board's 16-byte receive FIFO. The
firmware's UART ISR runs every ``isr_interval`` and empties the whole FIFO into the firmware; a
byte that finds the FIFO full is lost and counted as an overrun.

Device -> host (:class:`UartTx`): the UART takes at most one byte per byte time from the
firmware's transmit ring (``Device.take_tx``), so at most baud / 10 bytes per second of device
time; each byte gets the simulated time at which its stop bit ends (the byte the line is
sending at a period's end completes in the next one).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass

from .clock import PERIOD_US, TICK_US
from .errors import RuntimeConfigError
from .faults import Channel

BITS_PER_BYTE: int = 10
"""8N1: one start bit, 8 data bits, one stop bit."""
U_PER_BYTE: int = BITS_PER_BYTE * 1_000_000
"""One byte time in line units, at any baud."""
FIFO_DEPTH: int = 16
"""Receive FIFO of the LPC2294's UARTs."""
LINE_QUEUE_LIMIT: int = 4096
"""Host bytes read from the port but not yet on the wire (the host adapter's buffer)."""
_END_OF_TIME: int = 1 << 80
"""Later than any byte on the line (line units: about 10^10 years at 3 Mbaud)."""


class LineTiming:
    """Conversions between line units and microseconds, ticks and seconds for one baud."""

    def __init__(self, baud: int) -> None:
        if not isinstance(baud, int) or baud < 50 or baud > 20_000_000:
            raise RuntimeConfigError(f"baud {baud!r}: an integer from 50 to 20000000")
        self.baud = baud
        self.u_per_us = baud
        self.u_per_s = baud * 1_000_000
        self.u_per_tick = TICK_US * baud
        self.u_per_period = PERIOD_US * baud

    def from_tick(self, tick: int) -> int:
        return tick * self.u_per_tick

    def from_us(self, us: float) -> int:
        return round(us * self.u_per_us)

    def to_s(self, u: int) -> float:
        return u / self.u_per_s

    def from_s(self, s: float) -> int:
        return int(s * self.u_per_s)

    @property
    def bytes_per_s(self) -> float:
        return self.baud / BITS_PER_BYTE


@dataclass
class UartStats:
    """Counters of the UART model (both directions)."""

    rx_port_bytes: int = 0  # read from the port into the line queue
    rx_wire_bytes: int = 0  # sent on the wire towards the device
    rx_delivered: int = 0  # handed to the firmware by the ISR
    rx_overruns: int = 0  # lost: the 16-byte FIFO was full
    tx_wire_bytes: int = 0  # taken from the firmware's TX ring and sent on the wire

    def as_dict(self) -> dict[str, int]:
        return asdict(self)


@dataclass(frozen=True)
class RxResult:
    delivered: bytes
    overruns: int


_NOTHING = RxResult(b"", 0)


class UartRx:
    """Host -> device: line queue, paced wire, faults, 16-byte FIFO drained by the ISR."""

    def __init__(self, timing: LineTiming, channel: Channel, stats: UartStats, *,
                 isr_interval_us: float = 100.0, line_limit: int = LINE_QUEUE_LIMIT) -> None:
        isr_u = timing.from_us(isr_interval_us)
        if isr_interval_us <= 0 or isr_u <= 0:
            raise RuntimeConfigError(f"ISR interval {isr_interval_us} us: must be > 0")
        self._timing = timing
        self._channel = channel
        self._stats = stats
        self._isr_u = isr_u
        self.line_limit = line_limit
        self._line = bytearray()
        self._wire_free_u = 0  # when the current byte's stop bit ends
        self._in_flight: deque[tuple[int, int]] = deque()  # (arrival time, byte), in order
        self._fifo = bytearray()
        self._fifo_slot = -1  # index of the ISR run that will empty the FIFO

    @property
    def isr_interval_us(self) -> float:
        return self._isr_u / self._timing.u_per_us

    @property
    def room(self) -> int:
        """Bytes the line queue can still take from the port."""
        return self.line_limit - len(self._line)

    @property
    def pending(self) -> bool:
        """Bytes on their way: queued, on the wire, or in the FIFO."""
        return bool(self._line or self._in_flight or self._fifo)

    def feed(self, data: bytes, now_u: int) -> None:
        """Bytes from the port, on the line from simulated time ``now_u`` (the engine gives the
        start of the period that ran last)."""
        if not data:
            return
        if len(data) > self.room:
            raise RuntimeConfigError("line queue overfilled: read at most .room bytes")
        if not self._line:
            self._wire_free_u = max(self._wire_free_u, now_u)  # the line was idle
        self._line += data
        self._stats.rx_port_bytes += len(data)

    def reset(self) -> None:
        """A fresh link (a new TCP client): forget everything on its way."""
        self._line.clear()
        self._in_flight.clear()
        self._fifo.clear()

    def drain(self, at_u: int, through: int | None = None) -> RxResult:
        """What is on its way arrives now, at ``at_u``: for a device whose clock is held (SPEC
        section 7's hold at t = 0), whose UART and ISR still work. With ``through``, only the
        queued bytes up to the first of that value (a frame delimiter) join the wire; the rest
        stays queued.

        The bytes keep their byte times from ``at_u`` on, so the faults and the FIFO (overruns)
        act as on a running line; then the line's clock goes back to ``at_u``: held time does
        not pass, and what is still queued, or fed next, starts from the held instant.
        """
        rest = b""
        if through is not None:
            end = self._line.find(through)
            if end >= 0:
                rest = bytes(self._line[end + 1:])
                del self._line[end + 1:]
        res = self.run(at_u, _END_OF_TIME)
        self._line += rest
        self._wire_free_u = at_u
        self._fifo_slot = -1
        return res

    def run(self, t0_u: int, t1_u: int) -> RxResult:
        """Simulate the line over [t0, t1): what the ISR handed over, and the overruns."""
        if not (self._line or self._in_flight or self._fifo):
            return _NOTHING
        if self._line:
            start = self._wire_free_u
            n = min(len(self._line), (t1_u - 1 - start) // U_PER_BYTE) if start < t1_u else 0
            if n > 0:
                chunk = bytes(self._line[:n])
                del self._line[:n]
                times = range(start + U_PER_BYTE, start + (n + 1) * U_PER_BYTE, U_PER_BYTE)
                self._wire_free_u = start + n * U_PER_BYTE
                self._stats.rx_wire_bytes += n
                times, chunk = self._channel.apply(times, chunk)
                self._in_flight.extend(zip(times, chunk, strict=True))
        delivered = bytearray()
        overruns = 0
        isr = self._isr_u
        fifo = self._fifo
        flight = self._in_flight
        while flight and flight[0][0] < t1_u:
            arrival, byte = flight.popleft()
            slot = -(-arrival // isr)  # the first ISR run at or after the arrival
            if slot != self._fifo_slot:
                # The previous slot's ISR ran before this arrival (and before t1): drained.
                delivered += fifo
                fifo.clear()
                self._fifo_slot = slot
            if len(fifo) < FIFO_DEPTH:
                fifo.append(byte)
            else:
                overruns += 1
        if fifo and self._fifo_slot * isr < t1_u:
            delivered += fifo
            fifo.clear()
        self._stats.rx_delivered += len(delivered)
        self._stats.rx_overruns += overruns
        if not delivered and not overruns:
            return _NOTHING
        return RxResult(bytes(delivered), overruns)


class UartTx:
    """Device -> host: drains the firmware's TX ring at one byte per byte time."""

    def __init__(self, channel: Channel, stats: UartStats) -> None:
        self._channel = channel
        self._stats = stats
        self._wire_free_u = 0

    def run(self, t0_u: int, t1_u: int,
            take: Callable[[int], bytes]) -> tuple[Sequence[int], bytes]:
        """Send what the ring holds over [t0, t1); returns the far end's (times, bytes).

        A byte is taken if its start bit begins before t1; the last one may end in the next
        period (the line is continuous: no idle fraction of a byte at period boundaries).
        """
        start = max(self._wire_free_u, t0_u)
        room = -(-(t1_u - start) // U_PER_BYTE)  # bytes that start in [start, t1)
        if room <= 0:
            return [], b""
        data = take(room)
        if not data:
            return [], b""
        n = len(data)
        # A range, not a list: the common fault-free path never looks at each byte's time.
        times = range(start + U_PER_BYTE, start + (n + 1) * U_PER_BYTE, U_PER_BYTE)
        self._wire_free_u = start + n * U_PER_BYTE
        self._stats.tx_wire_bytes += n
        return self._channel.apply(times, data)
