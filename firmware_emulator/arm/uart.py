"""UART0 / UART1 (UM10114 "UART0", "UART1"): 16550-style registers at a 4-byte stride.

Offsets: 0x00 RBR (read) / THR (write) / DLL (DLAB = 1), 0x04 IER / DLM (DLAB = 1), 0x08 IIR
(read) / FCR (write), 0x0C LCR, 0x10 MCR and 0x18 MSR (UART1's modem lines, stored only),
0x14 LSR, 0x1C SCR.

Receive: the far end's bytes arrive through :meth:`Uart.deliver` with the far end's line
settings; if they differ from this UART's (baud = PCLK / (16 x divisor), LCR format), the
bytes are what a receiver at the wrong settings makes of them (:mod:`.line`). They wait in the
16-byte RX FIFO; LSR.RDR shows data, reading RBR takes the oldest. Bytes beyond the FIFO wait
on the line and enter the FIFO as it is read (the byte timing and overruns of the host line
are modelled by the runtime's UART model, shared with the other firmwares).

Transmit: THR writes go into the 16-byte TX FIFO; the shift register sends one frame per
``bits x 16 x divisor`` PCLK cycles, so the bytes leave at the baud the divisor gives. LSR.THRE
is set when the FIFO is empty, TEMT when the shift register is also done. A byte written to a
full FIFO is lost (counted). Sent bytes go to ``sink(start_time, byte)``.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable

from .clock import UNITS_PER_S
from .line import Frame, frame_from_lcr, receive

FIFO_DEPTH = 16
LSR_RDR, LSR_OE, LSR_THRE, LSR_TEMT = 0x01, 0x02, 0x20, 0x40


class Uart:
    def __init__(self, name: str, now: Callable[[], int], pclk_hz: Callable[[], int],
                 connected: Callable[[], bool], sink: Callable[[int, int], None]) -> None:
        self.NAME = name
        self._now = now
        self._pclk_hz = pclk_hz
        self._connected = connected
        self._sink = sink
        self.lcr = 0
        self.dll = 0x01
        self.dlm = 0
        self.ier = 0
        self.fcr = 0
        self.mcr = 0
        self.scr = 0
        self._rx: deque[int] = deque()
        self._rx_line: deque[int] = deque()
        self._oe = False
        self._tx: deque[tuple[int, int]] = deque()  # (start time, byte) not yet finished
        self._tx_last_start = -(1 << 62)
        self.stats = {"rx_bytes": 0, "tx_bytes": 0, "tx_lost": 0, "rx_overruns": 0}
        self.mirror: Callable[[int], None] | None = None
        """Set by the emulator when LSR is a mirrored register (read without a callback):
        then the model pushes LSR's value whenever it may have changed. OE, which a read of
        LSR clears on the chip, then shows until the next refresh after it was set."""
        self._oe_shown = False
        self.early_sink = False
        self._fu: int | None = None  # frame time in device units, None: recompute
        self._frame: Frame | None = None
        self._dirty = True  # LSR may differ from the mirror without a time step
        """Hand each byte to the sink when it is written (with its start time) instead of
        when its frame has been sent: for a far end that models the line's timing itself."""

    # ---- line settings ------------------------------------------------------------------

    @property
    def divisor(self) -> int:
        return (self.dlm << 8) | self.dll

    @property
    def baud(self) -> float:
        d = self.divisor
        return self._pclk_hz() / (16 * d) if d else 0.0

    @property
    def frame(self) -> Frame:
        if self._frame is None:  # cached: LCR, the divisor and PCLK change at set-up only
            self._frame = frame_from_lcr(self.baud, self.lcr & 0x3F)
        return self._frame

    def clock_changed(self) -> None:
        """PCLK, LCR or the divisor changed: the baud and the frame time with them."""
        self._fu = None
        self._frame = None

    def _frame_units(self) -> int:
        fu = self._fu
        if fu is None:
            d = self.divisor
            fu = 1 << 62 if d == 0 else (  # a zero divisor stops the UART
                self.frame.bits * 16 * d * UNITS_PER_S // self._pclk_hz())
            self._fu = fu
        return fu

    # ---- far end ------------------------------------------------------------------------

    def deliver(self, data: bytes, sender: Frame) -> None:
        """Bytes the far end sent (at its own settings) reach this UART's receiver now."""
        if not data or not self._connected():
            return
        got = receive(data, sender, self.frame)
        self.stats["rx_bytes"] += len(got)
        self._rx_line.extend(got)
        self._refill()
        self._push()

    def note_overruns(self, n: int) -> None:
        """The far end's bytes were lost before the FIFO (the runtime's FIFO model): OE."""
        if n > 0:
            self._oe = True
            self.stats["rx_overruns"] += n
            self._push()

    def _refill(self) -> None:
        rx, line = self._rx, self._rx_line
        depth = FIFO_DEPTH if self.fcr & 1 else 1
        while line and len(rx) < depth:
            rx.append(line.popleft())

    @property
    def rx_waiting(self) -> int:
        return len(self._rx) + len(self._rx_line)

    def flush_tx(self, now: int) -> None:
        """Hand the bytes whose frame ended by ``now`` to the sink."""
        tx = self._tx
        if not tx:
            return
        fu = self._frame_units()
        while tx and tx[0][0] + fu <= now:
            self._dirty = True  # TEMT may follow: the next refresh must look
            start, byte = tx.popleft()
            self.stats["tx_bytes"] += 1
            if self._connected() and not self.early_sink:
                self._sink(start, byte)

    def tx_in_fifo(self, now: int) -> int:
        # the start times grow along the queue: count the ones after ``now`` from the end
        n = 0
        for start, _ in reversed(self._tx):
            if start <= now:
                break
            n += 1
        return n

    @property
    def tx_busy(self) -> bool:
        return bool(self._tx)

    # ---- registers ----------------------------------------------------------------------

    def _lsr_value(self) -> int:
        now = self._now()
        v = LSR_OE if self._oe else 0
        if self._rx:
            v |= LSR_RDR
        if self._tx_last_start <= now:
            v |= LSR_THRE
            if not self._tx or self._tx_last_start + self._frame_units() <= now:
                v |= LSR_TEMT
        return v

    def _lsr(self) -> int:
        v = self._lsr_value()
        self._oe = False  # cleared by reading LSR
        return v

    def refresh(self) -> None:
        """Push LSR to its mirror (at each instruction slice: THRE and TEMT follow time)."""
        if self.mirror is not None:
            if self._oe_shown:
                self._oe = self._oe_shown = False
            elif self._oe:
                self._oe_shown = True
            elif not self._tx and not self._dirty:
                return  # nothing that follows time: the pushes on each event keep it current
            self._dirty = False
            self.mirror(self._lsr_value())

    def irq(self) -> bool:
        if not self.ier & 3:
            return False
        if self.ier & 1 and self._rx:
            return True
        return bool(self.ier & 2 and self._tx_last_start <= self._now())

    def read(self, off: int) -> int:
        dlab = self.lcr & 0x80
        if off == 0x00:
            if dlab:
                return self.dll
            if not self._rx:
                return 0
            b = self._rx.popleft()
            self._refill()
            self._push()
            return b
        if off == 0x04:
            return self.dlm if dlab else self.ier
        if off == 0x08:
            fifo = 0xC0 if self.fcr & 1 else 0
            if self.ier & 1 and self._rx:
                return fifo | 0x04
            if self.ier & 2 and self._tx_last_start <= self._now():
                return fifo | 0x02
            return fifo | 0x01
        if off == 0x0C:
            return self.lcr
        if off == 0x10:
            return self.mcr
        if off == 0x14:
            return self._lsr()
        if off == 0x18:
            return 0xB0  # CTS, DSR, DCD asserted: no modem lines wired
        if off == 0x1C:
            return self.scr
        return -1

    def _push(self) -> None:
        if self.mirror is not None:
            self.mirror(self._lsr_value())

    def write(self, off: int, value: int) -> bool:
        ok = self._write(off, value)
        self._push()
        return ok

    def _write(self, off: int, value: int) -> bool:
        value &= 0xFF
        dlab = self.lcr & 0x80
        if off == 0x00:
            if dlab:
                self.dll = value
                self.clock_changed()
            else:
                self._thr(value)
        elif off == 0x04:
            if dlab:
                self.dlm = value
                self.clock_changed()
            else:
                self.ier = value & 0x07
        elif off == 0x08:
            self.fcr = value & 0xC1
            if value & 2:
                self._rx.clear()
            if value & 4:
                now = self._now()
                # bytes still in the FIFO are dropped; the one in the shift register finishes
                self._tx = deque((s, b) for s, b in self._tx if s <= now)
                self._tx_last_start = self._tx[-1][0] if self._tx else -(1 << 62)
        elif off == 0x0C:
            self.lcr = value
            self.clock_changed()
        elif off == 0x10:
            self.mcr = value
        elif off == 0x1C:
            self.scr = value
        else:
            return False
        return True

    def _thr(self, byte: int) -> None:
        now = self._now()
        depth = FIFO_DEPTH if self.fcr & 1 else 1
        if self.tx_in_fifo(now) >= depth:
            self.stats["tx_lost"] += 1
            return
        start = max(now, self._tx_last_start + self._frame_units())
        self._tx_last_start = start
        self._tx.append((start, byte))
        if self.early_sink and self._connected():
            self._sink(start, byte)
