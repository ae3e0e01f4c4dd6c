"""The ADS1256 behind SPI0 (TI SBAS288): its command set as far as a firmware uses it, /DRDY,
and 24-bit conversions from the plant's ADC model.

Commands: WAKEUP (0x00/0xFF), RDATA (0x01: the next three bytes clocked are the latest
conversion), RDATAC (0x03: from then on each /DRDY falling edge makes 24 new bits available
without a command), SDATAC (0x0F), RREG (0x1r, count - 1), WREG (0x5r, count - 1, values),
SELFCAL / SELFOCAL / SELFGCAL / SYSOCAL / SYSGCAL (0xF0-0xF4: done at once here), SYNC (0xFC),
STANDBY (0xFD), RESET (0xFE). Registers STATUS, MUX, ADCON, DRATE, IO, OFC0-2, FSC0-2.

Conversions: the plant produces one ADC code per 100 us tick (``sample(tick)``), the value
the 30 kSPS converter has ready at that tick (see firmware_emulator/hardware/adc.py). The
conversion of tick t is the newest from half a tick after t's start until half a tick after
the next one (the converter finishes one every 33 us; half a tick keeps a timer that fires at
the end of tick t reading tick t). /DRDY is low while a conversion newer than the last one
read is waiting. Other data rates make conversions every 10,000 / rate ticks. The input is
the gyro on AIN0 against AINCOM at PGA 1, the configuration the plant's ADC model describes;
another MUX reads 0 V, another PGA scales the code (saturating). The t6 delay after a command
(50 tCLKIN) is not checked: the emulator has no time inside an instruction slice.

Before the board's time origin (Timer0 started) the converter is powered up, /DRDY is low and
a read returns 0: the start-up code talks to the ADC before the clocks of the plant begin.
"""

from __future__ import annotations

from collections.abc import Callable

from .clock import UNITS_PER_TICK

CLKIN_HZ = 7_680_000
"""ASSUMPTION: the usual 7.68 MHz crystal on the ADS1256 (SBAS288's reference design)."""
DRATE_SPS = {0xF0: 30000, 0xE0: 15000, 0xD0: 7500, 0xC0: 3750, 0xB0: 2000, 0xA1: 1000,
             0x92: 500, 0x82: 100, 0x72: 60, 0x63: 50, 0x53: 30, 0x43: 25, 0x33: 15,
             0x23: 10, 0x13: 5, 0x03: 2.5}
MUX_GYRO = 0x08  # AIN0 - AINCOM
_RESET_REGS = [0x30, 0x01, 0x20, 0xF0, 0xE0, 0, 0, 0, 0, 0, 0]
CODE_MAX, CODE_MIN = 0x7FFFFF, -0x800000


class Ads1256:
    def __init__(self, now: Callable[[], int | None], sample: Callable[[int], int]) -> None:
        self._now = now  # device time since the board's origin, None before it
        self._sample = sample
        self.regs = list(_RESET_REGS)
        self.continuous = False
        self._out: list[int] = []  # bytes queued on DOUT
        self._cmd: list[int] = []  # a multi-byte command being received
        self._last_read = -1  # conversion index last read
        self._drate = -1
        self._tpc = 1
        self.on_read: Callable[[], None] | None = None
        """Called when a conversion has been latched for reading (/DRDY goes high)."""
        self.stats = {"conversions_read": 0, "stale_reads": 0}

    # ---- conversions --------------------------------------------------------------------

    def _ticks_per_conversion(self) -> int:
        drate = self.regs[3]
        if drate != self._drate:
            self._drate = drate
            self._tpc = max(1, round(10_000 / DRATE_SPS.get(drate, 30000)))
        return self._tpc

    def _latest(self) -> int | None:
        """Index of the newest finished conversion (in its tick), None before the origin."""
        now = self._now()
        if now is None:
            return None
        t = (now - UNITS_PER_TICK // 2) // UNITS_PER_TICK
        k = self._ticks_per_conversion()
        return (t // k) * k if t >= 0 else -1

    def drdy_low(self) -> bool:
        latest = self._latest()
        if latest is None:
            return True
        return latest >= 0 and latest > self._last_read

    def _code(self, tick: int) -> int:
        if tick < 0 or self.regs[1] != MUX_GYRO:
            return 0
        gain = 1 << (self.regs[2] & 7) if (self.regs[2] & 7) < 7 else 64
        code = self._sample(tick) * gain
        return max(CODE_MIN, min(CODE_MAX, code))

    def _queue_conversion(self) -> None:
        latest = self._latest()
        if latest is None:
            code = 0
        else:
            if latest <= self._last_read:
                self.stats["stale_reads"] += 1
            code = self._code(latest)
            self._last_read = max(self._last_read, latest)
            self.stats["conversions_read"] += 1
        raw = code & 0xFFFFFF
        self._out = [(raw >> 16) & 0xFF, (raw >> 8) & 0xFF, raw & 0xFF]
        if self.on_read is not None:
            self.on_read()

    # ---- SPI ----------------------------------------------------------------------------

    def accepts(self, sclk_hz: float, cpol: int, cpha: int, lsb_first: bool) -> bool:
        """SPI mode 1 (CPOL 0, CPHA 1), MSB first, SCLK at most fCLKIN / 4 (SBAS288)."""
        return cpol == 0 and cpha == 1 and not lsb_first and sclk_hz <= CLKIN_HZ / 4

    def exchange(self, mosi: int) -> int:
        if self.continuous:
            if not self._out:
                if mosi == 0x0F:
                    self.continuous = False
                    return 0
                if mosi == 0xFE:
                    self._reset()
                    return 0
                self._queue_conversion()  # the first byte of a read after /DRDY fell
            return self._out.pop(0)
        miso = self._out.pop(0) if self._out else 0
        self._command_byte(mosi)  # bytes clocked to read are 0x00: WAKEUP, harmless
        return miso

    def _reset(self) -> None:
        self.regs = list(_RESET_REGS)
        self.continuous = False
        self._out = []
        self._cmd = []

    def _command_byte(self, b: int) -> None:
        cmd = self._cmd
        if cmd:
            cmd.append(b)
            op = cmd[0] & 0xF0
            if len(cmd) == 2 and op == 0x10:  # RREG r, n-1
                first, count = cmd[0] & 0x0F, cmd[1] + 1
                self._out = [self.regs[(first + i) % 11] for i in range(count)]
                self._cmd = []
            elif op == 0x50 and len(cmd) >= 2 and len(cmd) == 2 + cmd[1] + 1:
                first = cmd[0] & 0x0F
                for i, v in enumerate(cmd[2:]):
                    if first + i < 11:
                        self.regs[first + i] = v
                self._cmd = []
            return
        if b in (0x00, 0xFF, 0xFC, 0xFD) or 0xF0 <= b <= 0xF4:
            return  # WAKEUP, SYNC, STANDBY, calibrations: nothing the data path sees
        if b == 0x01:
            self._queue_conversion()
        elif b == 0x03:
            self.continuous = True
        elif b == 0x0F:
            self.continuous = False
        elif b == 0xFE:
            self._reset()
        elif b & 0xF0 in (0x10, 0x50):
            self._cmd = [b]
