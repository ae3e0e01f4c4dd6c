"""One servo period of the whole emulated link: device, UART both ways, faults, host buffer.

This is the deterministic core: given the same device, the same host bytes fed at the same
simulated times and the same fault seed, it produces the same bytes at the same simulated times,
whatever the wall clock does. The server only decides *when* to call :meth:`LinkEngine.step`
and moves bytes between the port and the engine.

Order of one step, which runs the period [t0, t1) (SPEC: bytes are parsed at the next servo
period):

1. the RX line runs over the period that ran last, [t0 - 10 ms, t0): host bytes read from the
   port since then go on the wire there, the ISR's deliveries go to ``device.receive`` and FIFO
   overruns to ``device.note_uart_overruns``. Nothing the firmware computed for that period
   depended on them (it only parses at period boundaries), so this is causal; it is where the
   bytes were on a real line: read from the port during that period, so sent during it;
2. ``device.advance()``: the firmware runs [t0, t1) and parses what was delivered at t0;
3. the TX line runs over [t0, t1]: it drains at most one byte per byte time from the firmware's
   ring; the bytes go to the host buffer with the time they reach the host.

(Putting host bytes on the line at t0 instead, the start of the period to run, made every
answer one servo period later than the board's: the bytes were then parsed at t1.)
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

from protocol import Frame, StreamDecoder

from .clock import PERIOD_MS
from .faults import FaultyLine
from .outqueue import OUT_QUEUE_LIMIT, OutQueue
from .uart import LineTiming, RxResult, UartRx, UartStats, UartTx


class DeviceLike(Protocol):
    """The part of ``firmware_emulator.device.Device`` the runtime drives."""

    tick: int
    time_ms: int
    tx_pending: int
    host_echo_time_ms: int | None

    def receive(self, data: bytes) -> None: ...
    def note_uart_overruns(self, n: int) -> None: ...
    def advance(self) -> None: ...
    def take_tx(self, max_bytes: int) -> bytes: ...


class LinkEngine:
    """Steps the device one servo period at a time together with its serial link."""

    def __init__(self, device: DeviceLike, timing: LineTiming, link: FaultyLine, *,
                 isr_interval_us: float = 100.0, out_limit: int = OUT_QUEUE_LIMIT,
                 on_host_frame: Callable[[int], None] | None = None) -> None:
        self.device = device
        self.timing = timing
        self.link = link
        self.stats = UartStats()
        self.rx = UartRx(timing, link.to_device, self.stats, isr_interval_us=isr_interval_us)
        self.tx = UartTx(link.to_host, self.stats)
        self.out = OutQueue(out_limit)
        # Watches what reaches the device for *valid* host frames (the lockstep's liveness);
        # the firmware parses the same bytes itself.
        self._watch = StreamDecoder()
        self._on_host_frame = on_host_frame
        self._rx_u = self.timing.from_tick(device.tick)  # where the RX line has run up to
        self.periods = 0

    def now_u(self) -> int:
        """The simulation's frontier (the device's clock) in line units."""
        return self.timing.from_tick(self.device.tick)

    @property
    def bytes_in_flight(self) -> bool:
        """Host bytes on the way to the firmware (delivered bytes are parsed in the same step)."""
        return self.rx.pending

    def feed_host(self, data: bytes) -> None:
        """Bytes read from the port now; they go on the wire in the period that ran last."""
        self.rx.feed(data, self._rx_u)

    def fresh_link(self) -> None:
        """A new client: drop what was on the line in either direction."""
        self.rx.reset()
        self.out.clear()
        self._watch = StreamDecoder()

    def deliver_held(self) -> None:
        """The device's clock is held (SPEC section 7: at t = 0 until the first valid host
        frame): the host bytes on their way still reach the firmware, at the held instant,
        frame by frame up to the first valid one. No period runs: the first one after the hold
        parses them, as a board's first period parses what its UART took in before. What
        follows that frame stays on the line, paced from t = 0 on (taking a whole burst in at
        one instant would overflow the firmware's per-period frame queue by however much the
        port happened to have read)."""
        while self.rx.pending:
            if self._take(self.rx.drain(self._rx_u, through=0)):
                return

    def step(self) -> None:
        dev = self.device
        t0 = self.timing.from_tick(dev.tick)
        res = self.rx.run(self._rx_u, t0)
        self._rx_u = t0
        self._take(res)
        dev.advance()
        t1 = self.timing.from_tick(dev.tick)
        times, data = self.tx.run(t0, t1, dev.take_tx)
        if data:
            self.out.push(times, data)
        self.periods += 1

    def _take(self, res: RxResult) -> bool:
        """What the UART's ISR handed over (and lost) goes to the firmware; True if it
        completed a valid host frame (seen only with ``on_host_frame``)."""
        dev = self.device
        if res.overruns:
            dev.note_uart_overruns(res.overruns)
        seen = False
        if res.delivered:
            dev.receive(res.delivered)
            if self._on_host_frame is not None:
                for item in self._watch.feed(res.delivered):
                    if isinstance(item, Frame):
                        self._on_host_frame(dev.time_ms)
                        seen = True
        return seen

    @property
    def period_ms(self) -> int:
        return PERIOD_MS
