"""System control block (0xE01FC000): MAM, PLL, power control (idle mode), VPB divider.

PLL (UM10114 "Phase locked loop"): PLLCFG holds MSEL (bits 4:0, M - 1) and PSEL (6:5);
writes to PLLCON and PLLCFG take effect only after the feed sequence 0xAA, 0x55 to PLLFEED.
PLLSTAT mirrors the active configuration and shows PLOCK (bit 10) once the enabled PLL has
locked: here 100 us of device time after the feed that enabled it. The core runs on the PLL
only when it is enabled, connected (PLLC) and locked; CCLK = M x 12 MHz. VPBDIV's low bits set
PCLK: 0 = CCLK/4 (reset), 1 = CCLK, 2 = CCLK/2.
"""

from __future__ import annotations

from collections.abc import Callable

from .clock import UNITS_PER_TICK, XTAL_HZ

PLL_LOCK_UNITS = UNITS_PER_TICK
"""ASSUMPTION: the PLL locks 100 us after it is enabled (the manual gives no figure)."""
MAX_CCLK_HZ = 60_000_000
PCON = 0x0C0
FLAG = 0xFFC
"""Offset of the word the emulator's C fast path sets for PCON's idle request (no register:
a firmware access there is not modelled)."""


class SysCon:
    """Clock tree and power control. ``on_idle`` is called on a write of PCON.IDL."""

    NAME = "SYSCON"

    def __init__(self, now: Callable[[], int], on_idle: Callable[[], None],
                 on_fault: Callable[[str], None]) -> None:
        self._now = now
        self._on_idle = on_idle
        self._on_fault = on_fault
        self.mamcr = 0
        self.mamtim = 7
        self.pllcon = 0  # what the feed made active
        self.pllcfg = 0
        self._pllcon_w = 0  # written, waiting for a feed
        self._pllcfg_w = 0
        self._feed_state = 0
        self._lock_at: int | None = None
        self.vpbdiv = 0
        self.pconp = 0x0000_03BE
        self.memmap = 0
        self.cclk_hz = XTAL_HZ
        self.pclk_hz = XTAL_HZ // 4
        self.on_clock_change: Callable[[], None] | None = None

    # ---- clock tree ---------------------------------------------------------------------

    @property
    def pll_locked(self) -> bool:
        return self._lock_at is not None and self._now() >= self._lock_at

    def _recompute(self) -> None:
        m = (self.pllcfg & 0x1F) + 1
        connected = (self.pllcon & 3) == 3 and self.pll_locked
        cclk = XTAL_HZ * m if connected else XTAL_HZ
        if cclk > MAX_CCLK_HZ:
            self._on_fault(f"CCLK would be {cclk / 1e6:g} MHz (PLL M = {m}): the LPC2294 "
                           f"runs at 60 MHz at most")
        div = {0: 4, 1: 1, 2: 2}.get(self.vpbdiv & 3, 4)
        old = (self.cclk_hz, self.pclk_hz)
        self.cclk_hz = cclk
        self.pclk_hz = cclk // div
        if old != (self.cclk_hz, self.pclk_hz) and self.on_clock_change is not None:
            self.on_clock_change()

    def _feed(self, value: int) -> None:
        if value == 0xAA:
            self._feed_state = 1
            return
        if value == 0x55 and self._feed_state == 1:
            was_enabled = self.pllcon & 1
            self.pllcon = self._pllcon_w & 3
            self.pllcfg = self._pllcfg_w & 0x7F
            if self.pllcon & 1 and not was_enabled:
                self._lock_at = self._now() + PLL_LOCK_UNITS
            elif not self.pllcon & 1:
                self._lock_at = None
            if (self.pllcon & 3) == 2:
                self._on_fault("PLL connected (PLLC) while disabled: the manual forbids it")
            self._recompute()
        self._feed_state = 0

    # ---- registers ----------------------------------------------------------------------

    def read(self, off: int) -> int:
        if off == 0x000:
            return self.mamcr
        if off == 0x004:
            return self.mamtim
        if off == 0x040:
            return self.memmap
        if off == 0x080:
            return self._pllcon_w
        if off == 0x084:
            return self._pllcfg_w
        if off == 0x088:
            locked = self.pll_locked
            if locked and self.cclk_hz == XTAL_HZ and (self.pllcon & 3) == 3:
                self._recompute()  # the lock just came: a connected PLL takes over now
            return (self.pllcfg & 0x7F) | ((self.pllcon & 3) << 8) | (int(locked) << 10)
        if off == 0x0C0:
            return 0
        if off == 0x0C4:
            return self.pconp
        if off == 0x100:
            return self.vpbdiv
        return -1

    def write(self, off: int, value: int) -> bool:
        if off == PCON:  # PCON first: the main loop idles every tick
            if value & 2:
                self._on_fault("PCON power-down: the emulator has no wake-up source for it")
            elif value & 1:
                self._on_idle()
        elif off == 0x000:
            self.mamcr = value & 3
        elif off == 0x004:
            self.mamtim = value & 7
        elif off == 0x040:
            self.memmap = value & 3
        elif off == 0x080:
            self._pllcon_w = value & 3
        elif off == 0x084:
            self._pllcfg_w = value & 0x7F
        elif off == 0x08C:
            self._feed(value & 0xFF)
        elif off == 0x0C4:
            self.pconp = value
        elif off == 0x100:
            self.vpbdiv = value & 0x33
            self._recompute()
        else:
            return False
        return True
