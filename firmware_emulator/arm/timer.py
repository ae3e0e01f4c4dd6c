"""Timer0 (0xE0004000), UM10114 "Timer 0 and Timer 1".

The timer counter (TC) counts PCLK / (PR + 1) while TCR.EN is set. On a match of MR0 the
MCR bits act: MR0I sets IR bit 0 (an interrupt request to the VIC, channel 4), MR0R resets TC
on the next count (so the period is MR0 + 1 counts), MR0S stops the timer. The counter is
computed from device time on demand, not stepped: a match is an event at a known time, which
is what lets the emulator jump over the CPU's idle time to the next match. MR1-MR3, the
capture registers and external match outputs are stored but raise no events (a firmware that
enables their interrupts, resets or stops gets a clear fault)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from .clock import UNITS_PER_S

_UNKNOWN = -1  # next_match() not cached (device times are never negative)


class Timer:
    NAME = "Timer0"

    def __init__(self, now: Callable[[], int], pclk_hz: Callable[[], int],
                 on_fault: Callable[[str], None]) -> None:
        self._now = now
        self._pclk_hz = pclk_hz
        self._on_fault = on_fault
        self.words: Any = [0]  # T0IR (a C fast page's word when bound)
        self.tcr = 0
        self.pr = 0
        self.mcr = 0
        self.mr = [0, 0, 0, 0]
        self.ccr = 0
        self.emr = 0
        self._t0 = 0  # device time at which TC == _tc0 and the prescaler was 0
        self._tc0 = 0
        self._last_fired: int | None = None
        self.started_at: int | None = None
        """Device time of the first enable (the board's time origin)."""
        self.on_change: Callable[[], None] | None = None
        self._nm: int | None = _UNKNOWN  # next_match()'s cached answer
        self.on_start: Callable[[], None] | None = None
        """Called when the counter starts: the emulator ends the CPU's slice there."""
        self._upc_key = (0, 0)  # (PCLK, PR) _upc was computed for
        self._upc = 1

    def bind(self, words: Any) -> None:
        """Keep T0IR in word 0 of ``words`` (a C fast page's: the firmware's clear of IR,
        every tick, is answered there)."""
        words[0] = self.words[0]
        self.words = words

    @property
    def ir(self) -> int:
        return int(self.words[0])

    @ir.setter
    def ir(self, value: int) -> None:
        self.words[0] = value & 0xFFFF_FFFF

    # ---- counting -----------------------------------------------------------------------

    def _units_per_count(self) -> int:
        pclk = self._pclk_hz()
        if pclk != self._upc_key[0] or self.pr != self._upc_key[1]:  # asked every tick
            self._upc_key = (pclk, self.pr)
            self._upc = max(1, round(UNITS_PER_S / pclk)) * (self.pr + 1)
        return self._upc

    @property
    def running(self) -> bool:
        return (self.tcr & 3) == 1

    def tc(self, at: int | None = None) -> int:
        t = self._now() if at is None else at
        if not self.running:
            return self._tc0
        n = (t - self._t0) // self._units_per_count()
        tc = self._tc0 + n
        mr0 = self.mr[0]
        if self.mcr & 2 and self._tc0 <= mr0 and tc > mr0:
            tc = (tc - mr0 - 1) % (mr0 + 1)
        return tc & 0xFFFF_FFFF

    def _rebase(self) -> None:
        self._nm = _UNKNOWN
        now = self._now()
        self._tc0 = self.tc(now)
        self._t0 = now

    def rebase_clock(self) -> None:
        """PCLK changed: keep TC, count at the new rate from now."""
        self._rebase()

    def next_match(self) -> int | None:
        """Device time of the next MR0 match not yet fired, None if none will come (cached
        until a register write, a fired match or a clock change: it is asked several times a
        tick)."""
        nm = self._nm
        if nm != _UNKNOWN:
            return nm
        nm = self._next_match()
        self._nm = nm
        return nm

    def _next_match(self) -> int | None:
        if not self.running or not (self.mcr & 7):
            return None
        now = self._now()
        upc = self._units_per_count()
        mr0 = self.mr[0]
        n_now = max(0, (now - self._t0) // upc)
        if self._tc0 > mr0:
            return None  # the counter is past MR0: the next match is after a 2**32 wrap
        first = mr0 - self._tc0
        if self.mcr & 2:
            period = mr0 + 1
            n = first if n_now <= first else first + -(-(n_now - first) // period) * period
            t = self._t0 + n * upc
            if self._last_fired is not None and t <= self._last_fired:
                t += period * upc
            return t
        t = self._t0 + first * upc
        if n_now > first or (self._last_fired is not None and t <= self._last_fired):
            return None
        return t

    def fire_match(self) -> bool:
        """MR0 matches now: apply MCR. Returns True when an interrupt was requested."""
        nm = self._nm
        self._nm = _UNKNOWN
        now = self._last_fired = self._now()
        irq = bool(self.mcr & 1)
        if irq:
            self.ir |= 1
        if self.mcr & 4:
            self._rebase()
            self.tcr &= ~1
        elif nm == now and self.mcr & 2 and self.running:
            # the periodic match at its time (every tick): the next is a period on, what
            # _next_match() gives then
            self._nm = now + (self.mr[0] + 1) * self._units_per_count()
        return irq

    # ---- registers ----------------------------------------------------------------------

    @property
    def irq(self) -> bool:
        return self.irq_requested()

    def irq_requested(self) -> bool:
        """IR has a bit set: the VIC's channel 4 (a method: the VIC asks it each tick)."""
        return bool(self.words[0] & 0xFF)

    def read(self, off: int) -> int:
        if off == 0x00:
            return self.ir
        if off == 0x04:
            return self.tcr
        if off == 0x08:
            return self.tc(self._now())
        if off == 0x0C:
            return self.pr
        if off == 0x10:
            return 0  # the prescale counter: only PR = 0 is counted exactly here
        if off == 0x14:
            return self.mcr
        if 0x18 <= off <= 0x24:
            return self.mr[(off - 0x18) // 4]
        if off == 0x28:
            return self.ccr
        if 0x2C <= off <= 0x38:
            return 0
        if off == 0x3C:
            return self.emr
        return -1

    def write(self, off: int, value: int) -> bool:
        value &= 0xFFFF_FFFF
        if off:  # anything but IR's clear (each tick) may move the next match
            self._nm = _UNKNOWN
        if off == 0x00:
            self.ir &= ~value
        elif off == 0x04:
            was = self.running
            self._rebase()
            self.tcr = value & 3
            if self.tcr & 2:
                self._tc0 = 0
            if self.running and not was:
                self._t0 = self._now()
                if self.started_at is None:
                    self.started_at = self._t0
                if self.on_start is not None:
                    self.on_start()
        elif off == 0x08:
            self._tc0 = value
            self._t0 = self._now()
        elif off == 0x0C:
            self._rebase()
            self.pr = value
        elif off == 0x14:
            if value & 0xFF8:
                self._on_fault(f"T0MCR = 0x{value:x}: only MR0's interrupt/reset/stop are "
                               f"modelled")
            self.mcr = value & 0xFFF
        elif 0x18 <= off <= 0x24:
            self._rebase()
            self.mr[(off - 0x18) // 4] = value
        elif off == 0x28:
            if value:
                self._on_fault("T0CCR: capture inputs are not modelled")
            self.ccr = value
        elif off == 0x3C:
            self.emr = value
        else:
            return False
        if self.on_change is not None:
            self.on_change()
        return True
