"""The ADS1256 behind SPI0 (TI SBAS288): its command set as far as a firmware uses it, /DRDY,
and 24-bit conversions from the plant's ADC model.

Commands: WAKEUP (0x00/0xFF; after SYNC it restarts the conversions), RDATA (0x01: the
next three bytes clocked are the latest conversion), RDATAC (0x03: from then on each /DRDY
falling edge makes 24 new bits available without a command), SDATAC (0x0F), RREG (0x1r,
count - 1), WREG (0x5r, count - 1, values), SELFCAL / SELFOCAL / SELFGCAL / SYSOCAL / SYSGCAL
(0xF0-0xF4: done at once here), SYNC (0xFC), STANDBY (0xFD), RESET (0xFE). Registers STATUS,
MUX, ADCON, DRATE, IO, OFC0-2, FSC0-2.

Conversions: the plant produces one ADC code per 100 us tick (``sample(tick)``), the value
the 30 kSPS converter has ready at that tick (see firmware_emulator/hardware/adc.py). The
conversion of tick t is the newest from half a tick after t's start until half a tick after
the next one (the converter finishes one every 33 us; half a tick keeps a timer that fires at
the end of tick t reading tick t). /DRDY is low while a conversion newer than the last one
read is waiting. Other data rates make conversions every 10,000 / rate ticks. PGA gains
scale the code (saturating).

The input multiplexer (MUX, 01h): AIN0 - AINCOM (08h) is the gyro's RATEOUT, the
configuration the plant's ADC model describes; AIN2 - AINCOM (28h) the gyro's TEMP pin,
served from the plant's TEMP conversion of that tick's block (``temp_sample(tick)``, the
model every firmware path senses, firmware_emulator/hardware/temperature.py); any other
input reads 0 V. A write of MUX, or SYNC (FCh) then WAKEUP (00h), restarts the conversions:
/DRDY stays high for the settling time t18 of the data rate (SBAS288 table 13, 0.21 ms at
30 kSPS), then the conversions of the new input are on the tick grid again. Until then the
data register (RDATA, RDATAC) holds the last conversion before the restart, of the input
then selected: the datasheet's way to cycle the multiplexer (WREG MUX, SYNC, WAKEUP, RDATA of
the previous input). The t6 delay after a command (50 tCLKIN) is not checked: the emulator
has no time inside an instruction slice.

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
SETTLE_MS = {30000: 0.21, 15000: 0.25, 7500: 0.31, 3750: 0.44, 2000: 0.68, 1000: 1.18,
             500: 2.18, 100: 10.18, 60: 16.84, 50: 20.18, 30: 33.51, 25: 40.18, 15: 66.84,
             10: 100.18, 5: 200.18, 2.5: 400.18}
"""t18, the settling time after a restart by data rate (SBAS288 table 13, fCLKIN 7.68 MHz)."""
MUX_GYRO = 0x08  # AIN0 - AINCOM
MUX_TEMP = 0x28  # AIN2 - AINCOM
_NEVER = -(1 << 62)
_RESET_REGS = [0x30, 0x01, 0x20, 0xF0, 0xE0, 0, 0, 0, 0, 0, 0]
CODE_MAX, CODE_MIN = 0x7FFFFF, -0x800000


class Ads1256:
    def __init__(self, now: Callable[[], int | None], sample: Callable[[int], int],
                 temp_sample: Callable[[int], int] | None = None) -> None:
        self._now = now  # device time since the board's origin, None before it
        self._sample = sample
        self._temp_sample = temp_sample
        self._seq_mux = _RESET_REGS[1]  # the input of the conversions since the last restart
        self._first = _NEVER  # their first conversion's tick
        self._prev: tuple[int, int] | None = None  # (input, tick) of the last one before it
        self._synced = False  # SYNC seen: the next WAKEUP restarts
        self.regs = list(_RESET_REGS)
        self.continuous = False
        self._out: list[int] = []  # bytes queued on DOUT
        self._cmd: list[int] = []  # a multi-byte command being received
        self._last_read = -1  # conversion index last read
        self._drate = -1
        self._tpc = 1
        self.on_read: Callable[[], None] | None = None
        """Called when a conversion has been latched for reading (/DRDY goes high)."""
        self.stats = {"conversions_read": 0, "stale_reads": 0, "restarts": 0,
                      "previous_reads": 0}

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
        k = self._tpc if self.regs[3] == self._drate else self._ticks_per_conversion()
        latest = (t // k) * k if t >= 0 else -1
        return latest if latest >= self._first else -1

    def _restart(self) -> None:
        """The conversions restart on the input selected now (MUX write, SYNC + WAKEUP)."""
        self.stats["restarts"] += 1
        now = self._now()
        if now is not None:
            latest = self._latest()
            if latest is not None and latest >= 0:
                self._prev = (self._seq_mux, latest)
            settle = round(SETTLE_MS.get(DRATE_SPS.get(self.regs[3], 30000), 0.21) * 1e-3
                           * UNITS_PER_TICK * 10_000)
            self._first = -(-(now + settle - UNITS_PER_TICK // 2) // UNITS_PER_TICK)
        self._seq_mux = self.regs[1]
        if self.on_read is not None:
            self.on_read()  # /DRDY is high until the first settled conversion

    def drdy_low(self) -> bool:
        return not self.drdy_level()

    def drdy_level(self) -> int:
        """/DRDY's pin level, 0 (low) while a conversion newer than the last one read waits
        (and before the origin): asked at every instruction slice."""
        latest = self._latest()
        if latest is None:
            return 0
        return 0 if latest >= 0 and latest > self._last_read else 1

    def _code(self, tick: int, mux: int) -> int:
        if tick < 0:
            return 0
        if mux == MUX_GYRO:
            code = self._sample(tick)
        elif mux == MUX_TEMP and self._temp_sample is not None:
            code = self._temp_sample(tick)
        else:
            return 0
        gain = 1 << (self.regs[2] & 7) if (self.regs[2] & 7) < 7 else 64
        return max(CODE_MIN, min(CODE_MAX, code * gain))

    def _queue_conversion(self) -> None:
        latest = self._latest()
        if latest is None:
            code = 0
        elif latest < 0 and self._prev is not None:  # settling: the data of the last input
            self.stats["previous_reads"] += 1
            code = self._code(self._prev[1], self._prev[0])
        else:
            if latest <= self._last_read:
                self.stats["stale_reads"] += 1
            code = self._code(latest, self._seq_mux)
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

    def clocked_out(self) -> list[int] | None:
        """In RDATAC the rest of a conversion shifts out whatever is sent (SpiSlave)."""
        return self._out if self.continuous and self._out else None

    def drop_out(self, n: int) -> None:
        del self._out[:n]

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
        self._synced = False
        self._restart()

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
                mux = self.regs[1]
                for i, v in enumerate(cmd[2:]):
                    if first + i < 11:
                        self.regs[first + i] = v
                self._cmd = []
                if self.regs[1] != mux:
                    self._restart()
            return
        if b == 0xFC:
            self._synced = True
            return
        if b in (0x00, 0xFF):
            if self._synced:  # WAKEUP after SYNC: the conversions start again
                self._synced = False
                self._restart()
            return
        if b == 0xFD or 0xF0 <= b <= 0xF4:
            return  # STANDBY, calibrations: nothing the data path sees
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
