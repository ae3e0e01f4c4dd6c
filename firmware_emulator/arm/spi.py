"""SPI0 (0xE0020000), UM10114 "SPI interface SPI0", in master mode, with one slave behind it.

S0SPCR 0x00 (CPHA bit 3, CPOL bit 4, MSTR bit 5, LSBF bit 6, SPIE bit 7), S0SPSR 0x04 (SPIF
bit 7, WCOL bit 6, MODF bit 4), S0SPDR 0x08, S0SPCCR 0x0C (even, >= 8), S0SPINT 0x1C. A write
of S0SPDR in master mode exchanges one byte with the slave; the transfer is complete (SPIF
set) when the firmware next looks, since the emulator has no time inside an instruction slice
(on the chip it takes 8 SCLK periods). SPIF clears when S0SPSR has been read and S0SPDR is
then accessed. A transfer the slave cannot follow (SCLK too fast, wrong clock mode, bit order)
exchanges garbage, as on the board, and is counted.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol


class SpiSlave(Protocol):
    def exchange(self, mosi: int) -> int: ...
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
        self._spif = False
        self._status_read = False
        self._rx = 0
        self.stats = {"transfers": 0, "garbled": 0}
        self.mirror: Callable[[int], None] | None = None
        """Set when S0SPSR is a mirrored register: the firmware's poll of SPIF then costs no
        callback (and counts as the status read that lets an S0SPDR access clear SPIF)."""
        self.on_transfer: Callable[[], None] | None = None
        self._mode_key: tuple[int, int, int] | None = None
        self._mode_ok = False

    def irq(self) -> bool:
        return bool(self.spcr & 0x80 and self._spif)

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
            self._rx = 0xFF  # MISO floats high: nobody drives it
        elif not self._mode_ok:
            self._slave.exchange(0xFF)  # the slave clocks in junk (and out its data)
            self._rx = 0xFF
            self.stats["garbled"] += 1
        else:
            self._rx = self._slave.exchange(mosi)
        self._spif = True
        mirror = self.mirror
        self._status_read = mirror is not None
        if mirror is not None:
            mirror(0x80)
        if self.on_transfer is not None:
            self.on_transfer()

    def read(self, off: int) -> int:
        if off == 0x08:  # S0SPDR first: three reads a tick
            if self._status_read:
                self._spif = False
                if self.mirror is not None:
                    self.mirror(0)
            return self._rx
        if off == 0x00:
            return self.spcr
        if off == 0x04:
            self._status_read = True
            return 0x80 if self._spif else 0
        if off == 0x0C:
            return self.spccr
        if off == 0x1C:
            return self.spint
        return -1

    def write(self, off: int, value: int) -> bool:
        if off == 0x08:  # S0SPDR first: three writes a tick
            if self._status_read:
                self._spif = False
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
