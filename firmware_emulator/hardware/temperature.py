"""Board temperature seen by the gyro: a warm-up after power-on, optionally plus a ramp.

The paper names the gyro's temperature drift as future work. After power-on the module's own
dissipation (the ADXRS150 alone draws some 6 mA at 5 V, the LPC2294 and regulators more) warms
the board towards a settled temperature: a first-order rise ``warmup_c * (1 - exp(-t / tau))``.
Together with :attr:`GyroParams.temp_slope_dps_per_c` it moves the gyro's null while the robot
runs; the firmware can compensate it from the gyro's own temperature output
(:class:`TemperatureSensorParams`), read on a second input of the ADS1256.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .timebase import TICK_S


@dataclass(frozen=True)
class TemperatureParams:
    """Board temperature model. Units in the field names.

    Sources of the defaults:

    - ``initial_c`` 25 C: room temperature at power-on, the datasheets' reference condition.
    - ``warmup_c`` 8 C, ``warmup_tau_s`` 600 s: ASSUMPTION (no source gives Voyager II's
      board; range 2-15 C and 120-1800 s, the order of a small powered board in still air).
      First-order self-heating after power-on.
    - ``ramp_c_per_s`` 0: an extra linear ramp (e.g. a warming room), off.
    - ``min_c`` / ``max_c`` -40 / +85 C: the ADXRS150's specified operating range; the
      temperature is held inside it.
    """

    initial_c: float = 25.0
    warmup_c: float = 8.0
    warmup_tau_s: float = 600.0
    ramp_c_per_s: float = 0.0
    min_c: float = -40.0
    max_c: float = 85.0
    tick_s: float = TICK_S

    def __post_init__(self) -> None:
        if not self.min_c <= self.initial_c <= self.max_c:
            raise ValueError("initial temperature outside min_c..max_c")
        if self.warmup_tau_s <= 0.0:
            raise ValueError("warm-up time constant must be positive")


class BoardTemperature:
    """Deterministic temperature as a function of the simulated tick."""

    __slots__ = ("params",)

    def __init__(self, params: TemperatureParams | None = None) -> None:
        self.params = params if params is not None else TemperatureParams()

    @property
    def constant(self) -> bool:
        """True when the temperature never changes."""
        p = self.params
        return p.ramp_c_per_s == 0.0 and p.warmup_c == 0.0

    def at(self, t_s: float) -> float:
        """Temperature in deg C at simulated time ``t_s`` seconds."""
        if self.constant:
            return self.params.initial_c
        return float(self._profile(np.array([float(t_s)]))[0])

    def block(self, start_tick: int, n: int) -> float | NDArray[np.float64]:
        """Temperature for ticks ``start_tick .. start_tick + n - 1``: a float when constant,
        else one value per tick (so splitting a block does not change the result)."""
        if self.constant:
            return self.params.initial_c
        t = (start_tick + np.arange(n, dtype=np.float64)) * self.params.tick_s
        return self._profile(t)

    def _profile(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        p = self.params
        temp = p.initial_c + p.ramp_c_per_s * t
        if p.warmup_c != 0.0:
            temp += p.warmup_c * -np.expm1(-t / p.warmup_tau_s)
        return np.clip(temp, p.min_c, p.max_c)


@dataclass(frozen=True)
class TemperatureSensorParams:
    """The ADXRS150's temperature output (TEMP pin), read on a second ADS1256 input.

    Sources of the defaults:

    - ``v_at_298k`` 2.50 V, ``v_per_k`` 8.4 mV/K: the ADXRS150 datasheet's temperature sensor
      ("Vout at 298 K" 2.50 V typical, scale factor 8.4 mV/K, proportional to absolute
      temperature).
    - ``mux`` "AIN2-AINCOM": the ADS1256's input multiplexer (TI SBAS288, MUX register 01h:
      PSEL / NSEL choose any of AIN0-AIN7 or AINCOM as the positive and negative input), so the
      module reads the TEMP pin on a second input with the same converter.
    - ``read_every_ticks`` 100 (once a servo period), ``read_start_tick`` 90,
      ``read_lost_ticks`` 5, ``read_tick`` 3: the board's schedule
      (firmware/board/lpc2294/ads1256.c and main.c), which every firmware path senses alike. A
      switch of the multiplexer costs a settling time t18 = 0.21 ms at 30 kSPS (SBAS288 table
      13) to the TEMP input and again back: after the rate read of tick 90 of a period the rate
      conversions of the next ``read_lost_ticks`` ticks are not there (the board repeats the
      last rate code, as for a missed /DRDY), and the TEMP conversion is the one of
      ``read_tick`` ticks later. Late in the period, away from the period's own work at its
      start. Once a period, not once a second: the device's epochs start at period starts, so
      every move sees the reads at the same ticks of its periods however late its command
      came (a run depends on the seed and the commands only); a slower schedule would put them
      where the wall clock put the move. The cost: the RATEOUT signal (40 Hz bandwidth) hardly
      moves in 0.5 ms, and the period's ADC noise grows by sqrt(130 / 100) (one code counted 6
      times), some 1e-4 deg/s.
        """

    v_at_298k: float = 2.50
    v_per_k: float = 0.0084
    mux: str = "AIN2-AINCOM"
    read_every_ticks: int = 100
    read_start_tick: int = 90
    read_lost_ticks: int = 5
    read_tick: int = 3

    def __post_init__(self) -> None:
        if not (0 < self.read_tick <= self.read_lost_ticks
                and 0 <= self.read_start_tick < self.read_every_ticks - self.read_lost_ticks):
            raise ValueError("TEMP read schedule: need 0 < read_tick <= read_lost_ticks and "
                             "0 <= read_start_tick < read_every_ticks - read_lost_ticks")

    def volts(self, temp_c: float) -> float:
        """TEMP pin voltage at ``temp_c`` deg C."""
        return self.v_at_298k + self.v_per_k * (temp_c + 273.15 - 298.0)
