"""The LPC2294 memory map (NXP UM10114, "Memory addressing"): what is where, and what is
modelled. Anything not mapped here faults as on the chip (a data or prefetch abort)."""

from __future__ import annotations

FLASH_BASE = 0x0000_0000
FLASH_SIZE = 256 * 1024
SRAM_BASE = 0x4000_0000
SRAM_SIZE = 16 * 1024
PERIPH_PAGE = 0x1000
"""Each modelled peripheral answers its first 4 KiB (its registers are in the first 0x100)."""

TIMER0_BASE = 0xE000_4000
UART0_BASE = 0xE000_C000
UART1_BASE = 0xE001_0000
SPI0_BASE = 0xE002_0000
GPIO_BASE = 0xE002_8000
PINSEL_BASE = 0xE002_C000
SYSCON_BASE = 0xE01F_C000
VIC_BASE = 0xFFFF_F000

# Regions that exist on the chip but have no model here: a clear name in the fault report.
_KNOWN: tuple[tuple[int, int, str], ...] = (
    (0x0004_0000, 0x3FFF_FFFF, "reserved (beyond the 256 KiB flash)"),
    (0x4000_4000, 0x7FFF_DFFF, "reserved (beyond the 16 KiB SRAM)"),
    (0x7FFF_E000, 0x7FFF_FFFF, "boot block (not modelled)"),
    (0x8000_0000, 0x83FF_FFFF, "external memory banks 0-3 (nothing fitted)"),
    (0xE000_0000, 0xE000_3FFF, "WDT (not modelled)"),
    (0xE000_8000, 0xE000_BFFF, "Timer1 (not modelled)"),
    (0xE001_4000, 0xE001_7FFF, "PWM0 (not modelled)"),
    (0xE001_C000, 0xE001_FFFF, "I2C (not modelled)"),
    (0xE002_4000, 0xE002_7FFF, "RTC (not modelled)"),
    (0xE003_0000, 0xE003_3FFF, "SPI1 (not modelled)"),
    (0xE003_4000, 0xE003_7FFF, "A/D converter (not modelled)"),
    (0xE003_8000, 0xE005_FFFF, "CAN (not modelled)"),
    (0xFFE0_0000, 0xFFE0_3FFF, "external memory controller (not modelled)"),
)

_MODELLED: tuple[tuple[int, str], ...] = (
    (TIMER0_BASE, "Timer0"), (UART0_BASE, "UART0"), (UART1_BASE, "UART1"),
    (SPI0_BASE, "SPI0"), (GPIO_BASE, "GPIO"), (PINSEL_BASE, "pin connect block"),
    (SYSCON_BASE, "system control block"), (VIC_BASE, "VIC"),
)


def region_name(addr: int) -> str:
    """What the chip has at ``addr``, for a fault report."""
    if FLASH_BASE <= addr < FLASH_BASE + FLASH_SIZE:
        return "on-chip flash"
    if SRAM_BASE <= addr < SRAM_BASE + SRAM_SIZE:
        return "on-chip SRAM"
    for base, name in _MODELLED:
        if base <= addr < base + 0x4000:
            return f"{name} (register 0x{addr - base:03x} not modelled)"
    for lo, hi, name in _KNOWN:
        if lo <= addr <= hi:
            return name
    return "unmapped"
