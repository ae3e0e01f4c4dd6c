"""SPI0 (0xE0020000), UM10114 "SPI interface SPI0", in master mode, with one slave behind it.

S0SPCR 0x00 (CPHA bit 3, CPOL bit 4, MSTR bit 5, LSBF bit 6, SPIE bit 7), S0SPSR 0x04 (SPIF
bit 7, WCOL bit 6, MODF bit 4), S0SPDR 0x08, S0SPCCR 0x0C (even, >= 8), S0SPINT 0x1C. A write
of S0SPDR in master mode exchanges one byte with the slave; the transfer is complete (SPIF
set) when the firmware next looks, since the emulator has no time inside an instruction slice
(on the chip it takes 8 SCLK periods). SPIF clears when S0SPSR has been read and S0SPDR is
then accessed. SPIF, the received byte and the status read are kept in words
(:attr:`Spi.words`) that the emulator's C fast path answers S0SPSR and S0SPDR reads from
(:meth:`Spi.bind`) as :meth:`Spi.read` does. A transfer the slave cannot follow (SCLK too
fast, wrong clock mode, bit order) exchanges garbage, as on the board, and is counted.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

SPSR_W, SPDR_W = 0x04 >> 2, 0x08 >> 2
"""The words of :attr:`Spi.words` that hold S0SPSR (SPIF) and S0SPDR (the received byte)."""
FLAG = 0x20
"""Offset of the word that says S0SPSR was read since the last transfer (no register: a
firmware access there is not modelled)."""
FLAG_W = FLAG >> 2
Q_POS_W, Q_END_W, Q_BUF_W, Q_CAP = 9, 10, 11, 4
"""The queue of bytes the C fast path may clock in for S0SPDR writes (words 0x24-0x38, no
registers): the next one's index, their count, the bytes (as _fastmmio.c)."""
QUEUE = tuple(4 * w for w in range(Q_POS_W, Q_BUF_W + Q_CAP))


class SpiSlave(Protocol):
    def exchange(self, mosi: int) -> int: ...
    def clocked_out(self) -> list[int] | None:
        """The bytes the next transfers shift out whatever is sent, None if that matters."""
    def drop_out(self, n: int) -> None:
        """The first ``n`` of :meth:`clocked_out` were clocked out (by the fast path)."""
    def accepts(self, sclk_hz: float, cpol: int, cpha: int, lsb_first: bool) -> bool: ...


class Spi:
    NAME = "SPI0"

    def __init__(self, slave: SpiSlave, pclk_hz: Callable[[], int],
                 connected: Callable[[], bool], selected: Callable[[], bool],
                 on_fault: Callable[[str], None]) -> None:
        self._slave = slave
        self._pclk_hz = pclk_hz
        self._connected = connected
        self._selected = selected
        self._on_fault = on_fault
        self.spcr = 0
        self.spccr = 0
        self.spint = 0
        self.words: Any = [0] * (Q_BUF_W + Q_CAP)
        self._fast_queue = False  # bound to a C fast page: queue what needs no model
        self.stats = {"transfers": 0, "garbled": 0}
        self.on_transfer: Callable[[], None] | None = None
        self._mode_key: tuple[int, int, int] | None = None
        self._mode_ok = False

    def bind(self, words: Any) -> None:
        """Keep SPIF, the received byte and the status read in ``words`` (a C fast page's,
        whose S0SPSR and S0SPDR reads are answered from them)."""
        for i in (SPSR_W, SPDR_W, FLAG_W):
            words[i] = self.words[i]
        self.words = words
        self._fast_queue = True

    def sync(self) -> bool:
        """Take over the bytes the fast path clocked from the queue (the slave's and the
        transfer count catch up) and empty it: before any other callback of the model, and
        after each slice. True if there was a queue."""
        words = self.words
        if not self._fast_queue or not words[Q_END_W]:
            return False
        n = words[Q_POS_W]
        if n:
            self._slave.drop_out(n)
            self.stats["transfers"] += n
        words[Q_POS_W] = words[Q_END_W] = 0
        return True

    @property
    def spif(self) -> bool:
        return bool(self.words[SPSR_W])

    def irq(self) -> bool:
        return bool(self.spcr & 0x80 and self.words[SPSR_W])

    def _transfer(self, mosi: int) -> None:
        spcr = self.spcr
        if not spcr & 0x20:
            return  # slave mode: nothing is clocked by us
        spccr = self.spccr
        if spccr < 8 or spccr & 1:
            self._on_fault(f"S0SPCCR = {spccr}: it must be even and at least 8 (UM10114)")
            return
        self.stats["transfers"] += 1
        pclk = self._pclk_hz()
        key = (spcr, spccr, pclk)
        if key != self._mode_key:  # the slave's verdict on the clocking, asked on a change
            self._mode_key = key
            self._mode_ok = self._slave.accepts(pclk / spccr, (spcr >> 4) & 1,
                                                (spcr >> 3) & 1, bool(spcr & 0x40))
        if not (self._connected() and self._selected()):
            rx = 0xFF  # MISO floats high: nobody drives it
        elif not self._mode_ok:
            self._slave.exchange(0xFF)  # the slave clocks in junk (and out its data)
            rx = 0xFF
            self.stats["garbled"] += 1
        else:
            rx = self._slave.exchange(mosi)
            out = self._slave.clocked_out() if self._fast_queue else None
            if out and len(out) <= Q_CAP and self.on_transfer is None:
                # what the next transfers clock in, whatever is sent: the fast path's to
                # answer until the next callback of the model (which syncs first)
                words = self.words
                for i, b in enumerate(out):
                    words[Q_BUF_W + i] = b
                words[Q_POS_W] = 0
                words[Q_END_W] = len(out)
        words = self.words
        words[SPDR_W] = rx
        words[SPSR_W] = 0x80  # SPIF
        words[FLAG_W] = 0  # no status read since
        if self.on_transfer is not None:
            self.on_transfer()

    def read(self, off: int) -> int:
        words = self.words
        if off == 0x08:  # S0SPDR first (what _fastmmio.c's FM_SPI_DATA does)
            if words[FLAG_W]:
                words[SPSR_W] = 0
            return words[SPDR_W]
        if off == 0x00:
            return self.spcr
        if off == 0x04:  # (FM_SPI_STATUS)
            words[FLAG_W] = 1
            return words[SPSR_W]
        if off == 0x0C:
            return self.spccr
        if off == 0x1C:
            return self.spint
        return -1

    def write(self, off: int, value: int) -> bool:
        if off == 0x08:  # S0SPDR first: three writes a tick
            if self.words[FLAG_W]:
                self.words[SPSR_W] = 0
            self._transfer(value & 0xFF)
        elif off == 0x00:
            self.spcr = value & 0xF8
        elif off == 0x0C:
            self.spccr = value & 0xFF
        elif off == 0x1C:
            self.spint &= ~value & 1
        else:
            return False
        return True
