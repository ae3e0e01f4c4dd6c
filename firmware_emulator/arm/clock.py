"""Device time for the emulated chip: 60 MHz cycles, advanced by executed instructions.

ASSUMPTION, cycles per instruction: 1.5 on average (``CPI_NUM / CPI_DEN``). The ARM7TDMI-S
takes 1 cycle for data processing, 3 for a load and for a taken branch, and the LPC2294's
MAM hides most flash wait states at 60 MHz; 1.5 is the usual mix for compiled control code.
The emulator cannot see each instruction's cycles (unicorn counts instructions only), so a
tick's budget of 6000 cycles is 4000 instructions; when the firmware sleeps (PCON idle), time
jumps to the next timer match, as on the chip.

Device time is counted in ``CYCLE`` units of 1/60 MHz whatever the core clock: before the PLL
is connected the core runs from the 12 MHz crystal and an instruction costs five times as
many units.
"""

from __future__ import annotations

UNITS_PER_S = 60_000_000
"""Device time units per second (one unit = one CCLK cycle at 60 MHz)."""
UNITS_PER_TICK = UNITS_PER_S // 10_000
"""One plant tick (100 us) = 6000 units."""
CPI_NUM, CPI_DEN = 3, 2
XTAL_HZ = 12_000_000
"""ASSUMPTION (as the board's): a 12 MHz crystal."""


def units_per_instruction(cclk_hz: int) -> float:
    """Device time units one instruction takes at core clock ``cclk_hz``."""
    return CPI_NUM / CPI_DEN * UNITS_PER_S / cclk_hz


def instructions_in(units: int, cclk_hz: int) -> int:
    """Whole instructions that fit ``units`` of device time (at least 1)."""
    return max(1, int(units * CPI_DEN * cclk_hz // (CPI_NUM * UNITS_PER_S)))
