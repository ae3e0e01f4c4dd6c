"""Gyro processing of the firmware: calibration at rest, per-period rate, integrated yaw.

Board constants (compile-time on the module): ADXRS150, 12.5 mV/(deg/s), read by an ADS1256 at
VREF 2.5 V, PGA 1 (+-5 V = +-2**23 codes). One deg/s is therefore
``0.0125 V * 2**23 / 5 V = 2**23 / 400`` counts (20971.52), a power-of-two ratio that makes the
conversions below exact multiply-and-shift operations.

Units: the null is kept in Q8 counts (sub-count precision, an int32: |null| < 2**23). Per servo
period the firmware sums the 100 samples (an int32: 100 * 2**23 < 2**31) and forms
``d = 256 * sum - 100 * null_q8`` (Q8 counts summed over 100 ticks, an int64). The yaw
accumulator ``acc`` is the running sum of ``d`` (int64: ``acc`` in units of 1/256 count x 100 us).
The paper's "sum of rotational speed" (section III-A) is exactly this accumulator.

Two optional corrections (issue 15), both off by default so that the arithmetic is then exactly
the uncorrected one:

- temperature compensation (``gyro_tc``, micro-deg/s per K): the gyro's TEMP pin is read on the
  ADS1256's second input once per period (``temp_code``, 14092.86 codes per K at 8.4 mV/K);
  the null moves by ``tc * (temp_code - temp_cal) / 2625`` Q8 counts, ``temp_cal`` the mean
  TEMP code of the calibration (256 * 1e-6 * (2**23 / 400) * 5 / (0.0084 * 2**23) = 1/2625
  exactly). The division is a multiply by ``TC_MUL = round(2**32 / 2625)`` and a shift
  (int64: |tc| <= 2**18, |dT| clamped to 2**20 codes (74 K), TC_MUL < 2**21: < 2**59).
- scale (``gyro_scale``, ppm): ``d`` is multiplied by ``scale_q20 = round(ppm * 2**20 / 1e6)``
  (computed when the parameter is set, not per period) and shifted back by 20 (int64:
  |d| <= 100 * 256 * 2**22 < 2**37, scale_q20 < 2**21: < 2**58). With 1000000 ppm
  ``scale_q20`` is exactly 2**20 and the product is skipped.
"""

from __future__ import annotations

from math import isqrt

from .fixedpoint import rshift_round

SAMPLES_PER_PERIOD = 100
NULL_FRAC_BITS = 8

# yaw [mdeg] = acc * 1e-4 s / 256 / (2**23/400) * 1000 = acc * 5 / 2**28 (exact)
YAW_MUL, YAW_SHIFT = 5, 28
# rate [mdeg/s] = d / (100 * 256) / (2**23/400) * 1000 = d * 125 / 2**26 (exact)
RATE_MUL, RATE_SHIFT = 125, 26
# (counts per deg/s)**2 = 2**46 / 160000 = 439804651.1: std of the 10 ms means > 1 deg/s
# <=> variance (counts**2) > this integer.
CAL_VAR_LIMIT = (1 << 46) // 160_000
# std [mdeg/s] = std_counts / (2**23/400) * 1000 = std_counts * 3125 / 2**16
STD_MUL, STD_SHIFT = 3125, 16
SCALE_SHIFT = 20
SCALE_ONE = 1 << SCALE_SHIFT
TC_MUL = 1_636_178  # round(2**32 / 2625)
TC_SHIFT = 32
TC_DT_LIMIT = 1 << 20
# Codes near the 0 V / 5 V rails (0.1 V from each, about +-192 deg/s): the gyro saturates.
SAT_LOW_CODE = 167_772
SAT_HIGH_CODE = 8_220_835


def acc_to_mdeg(acc: int) -> int:
    """Yaw accumulator units to millidegrees, rounded (int64 multiply, shift)."""
    return rshift_round(acc * YAW_MUL, YAW_SHIFT)


def mdeg_to_acc(mdeg: int) -> int:
    """Millidegrees to yaw accumulator units (exact: 2**28 / 5 per mdeg, rounded)."""
    return ((mdeg << YAW_SHIFT) + 2) // YAW_MUL


class GyroProcessor:
    """Null, rate and integrated yaw. Yaw integrates only once a null exists (calibrated)."""

    __slots__ = ("acc", "null_q8", "rate_mdeg_s", "scale_q20", "tc_udps_k", "temp_cal")

    def __init__(self) -> None:
        self.null_q8: int | None = None
        self.acc = 0
        self.rate_mdeg_s = 0
        self.scale_q20 = SCALE_ONE
        self.tc_udps_k = 0
        self.temp_cal = 0  # mean TEMP code of the last calibration

    def set_scale_ppm(self, ppm: int) -> None:
        """``gyro_scale``: one rounding division here, none per period."""
        self.scale_q20 = (ppm * SCALE_ONE * 2 + 1_000_000) // 2_000_000

    @property
    def calibrated(self) -> bool:
        return self.null_q8 is not None

    @property
    def null_counts(self) -> int:
        """The null in whole ADC counts (0 if not calibrated), for DEVICE_STATUS."""
        return 0 if self.null_q8 is None else rshift_round(self.null_q8, NULL_FRAC_BITS)

    @property
    def yaw_mdeg(self) -> int:
        return acc_to_mdeg(self.acc)

    def integrate(self, period_sum: int, temp_code: int = 0) -> None:
        """Add one servo period: ``period_sum`` is the sum of its 100 ADC samples,
        ``temp_code`` the period's TEMP conversion (used only when ``gyro_tc`` is set)."""
        if self.null_q8 is None:
            return
        null = self.null_q8
        if self.tc_udps_k:
            dt = max(-TC_DT_LIMIT, min(TC_DT_LIMIT, temp_code - self.temp_cal))
            null += rshift_round(self.tc_udps_k * dt * TC_MUL, TC_SHIFT)
        d = (period_sum << NULL_FRAC_BITS) - SAMPLES_PER_PERIOD * null
        if self.scale_q20 != SCALE_ONE:
            d = rshift_round(d * self.scale_q20, SCALE_SHIFT)
        self.acc += d
        self.rate_mdeg_s = rshift_round(d * RATE_MUL, RATE_SHIFT)

    def reset_yaw(self) -> None:
        self.acc = 0


class GyroCalibration:
    """Sums the samples of ``periods`` servo periods at rest and judges them (SPEC section 9).

    Keeps the grand total (int64: 6000 periods x 2**31 < 2**44) and, for the motion check, the
    first two moments of the 10 ms means relative to the first period's mean (values within
    +-2**24, squares summed in int64), which keeps the variance computation exact and small.
    """

    __slots__ = ("_first", "_n", "_sum_m", "_sum_m2", "_temp_total", "_total", "periods")

    def __init__(self, periods: int) -> None:
        self.periods = max(1, periods)
        self._n = 0
        self._total = 0
        self._first = 0
        self._sum_m = 0
        self._sum_m2 = 0
        self._temp_total = 0

    @property
    def done(self) -> bool:
        return self._n >= self.periods

    @property
    def progress_percent(self) -> int:
        return min(100, self._n * 100 // self.periods)

    def add(self, period_sum: int, temp_code: int = 0) -> None:
        self._temp_total += temp_code  # int64: 6000 periods x 2**23
        if self._n == 0:
            self._first = period_sum
        m = (period_sum - self._first) // SAMPLES_PER_PERIOD  # mean deviation, counts
        self._n += 1
        self._total += period_sum
        self._sum_m += m
        self._sum_m2 += m * m

    def std_mdeg_s(self) -> int:
        """Standard deviation of the 10 ms means, mdeg/s (integer square root)."""
        return rshift_round(isqrt(self._variance()) * STD_MUL, STD_SHIFT)

    def _variance(self) -> int:
        n = max(1, self._n)
        mean = self._sum_m // n
        return max(0, self._sum_m2 // n - mean * mean)

    def moved(self) -> bool:
        """True if the std of the 10 ms means exceeds 1 deg/s: the robot was not at rest."""
        return self._variance() > CAL_VAR_LIMIT

    def temp_mean(self) -> int:
        """Mean TEMP code over the calibration, rounded."""
        n = max(1, self._n)
        return (2 * self._temp_total + n) // (2 * n)

    def null_q8(self) -> int:
        """Mean sample in Q8 counts, rounded: 256 * total / (100 * n)."""
        den = SAMPLES_PER_PERIOD * max(1, self._n)
        return (((self._total << NULL_FRAC_BITS) << 1) + den) // (den << 1)


class CalibrationJob:
    """A running CMD_CALIBRATE."""

    __slots__ = ("command_id", "request_id", "start_ms", "start_period", "sums")

    def __init__(self, request_id: int, command_id: int, duration_ms: int, start_ms: int,
                 start_period: int) -> None:
        self.request_id = request_id
        self.command_id = command_id
        self.start_ms = start_ms
        self.start_period = start_period
        self.sums = GyroCalibration(duration_ms // 10)
