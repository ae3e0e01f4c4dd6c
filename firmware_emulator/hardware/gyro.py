"""ADXRS150 yaw-rate gyro: analogue RATEOUT voltage, one block of ticks per call.

Signal chain per tick k (all rates in deg/s, voltages in V)::

    r[k] = (1 + sf) * rate[k] + nl(rate[k]) + b_on + slope * (T - T_ref) + drift[k] + g . a[k]
    x[k] = null + S_unit * r[k] + S * n[k]
    y[k] = a * y[k-1] + (1 - a) * x[k]          (40 Hz analogue low-pass, a = exp(-2 pi fc dt))
    out[k] = clip(y[k], rail_low, rail_high)

The low-pass acts on signal *and* noise before the ADC samples it (BRIEF section 2): the white
rate noise is generated at the 10 kHz tick rate with std ``density * sqrt(fs / 2)`` (band-limited
white noise of that one-sided density), then filtered, so the 100-sample servo average keeps the
correlated low-frequency noise instead of dividing white noise by ten.

``S_unit`` is this unit's sensitivity (drawn from the datasheet's range), ``nl`` its
nonlinearity, ``g . a`` its response to the body's linear acceleration.

Random streams: the turn-on bias, the sensitivity, the sign of the nonlinearity and the
direction of the acceleration sensitivity are properties of the unit, drawn once at
construction from ``unit_rng`` (in that order); the white noise (one normal per tick) and the
drift (one normal per drift update) come from two generators split off ``process_rng``, which
:meth:`Gyro.reseed` can replace at a
move boundary ("epoch"). The drift is a Gauss-Markov process updated exactly every
``drift_update_ticks`` (one servo period) at absolute tick multiples and held in between
(:class:`~.streams.HeldGaussMarkov`): with tau = 2000 s a per-tick update changes nothing
measurable. Hence a block of 100 ticks gives the same samples as two blocks of 50, and switching
the drift off does not shift the white-noise sequence.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .blockfilter import FirstOrderBlock
from .streams import HeldGaussMarkov, split_rng
from .timebase import TICK_S, TICKS_PER_SERVO

_DEG_PER_RAD = 180.0 / math.pi
_G = 9.80665  # standard gravity, m/s^2


@dataclass(frozen=True)
class GyroParams:
    """Error model of one ADXRS150 as built on the module. Units in the field names.

    Sources of the defaults:

    - ``null_v`` 2.50 V, ``sensitivity_v_per_dps`` 12.5 mV/(deg/s), ``noise_density_dps_rt_hz``
      0.05 deg/s/sqrt(Hz): ADI ADXRS150 datasheet (typical values).
    - ``bandwidth_hz`` 40 Hz: the paper (3 dB bandwidth of the module as built; set on the real
      part by the external filter capacitor).
    - ``rail_low_v`` / ``rail_high_v`` 0 V / 5 V: the paper ("the output voltage swings from zero
      volt to 5 volt"). With a 2.5 V null these rails clip at +-200 deg/s, beyond the specified
      +-150 deg/s range; a researcher wanting the real part's narrower linear swing can tighten
      them (e.g. 0.25 / 4.75 V gives +-180 deg/s).
    - ``sensitivity_tolerance`` 0.10, ``sensitivity_sigma`` 0.0333: the ADXRS150 datasheet
      (Analog Devices, Rev. B; "Sensitivity, initial" 11.25 / 12.5 / 13.75 mV/(deg/s) min / typ
      / max at 25 C), i.e. +-10 % about the typical value the firmware assumes. How units are
      spread inside the limits is not given: ASSUMPTION, the limits are +-3 sigma (a normal
      draw, sigma 3.33 %, clipped to the limits; range: up to uniform, sigma 5.8 %). Drawn per
      unit, so it must be calibrated (``groundstation calibrate scale``); after a calibration
      0.1-1 % is what the rate-gyro literature leaves (BRIEF section 2).
    - ``scale_factor_error`` 0: an extra, fixed scale error on top of the unit's draw, for
      experiments (no source; the per-unit draw above is the error model).
    - ``nonlinearity_fs`` 0.001 of ``full_scale_dps`` 150 deg/s: the datasheet's
      nonlinearity, 0.1 % of full scale (best-fit straight line, typical). Modelled as the
      cubic ``0.15 deg/s * s * (x^3 - 0.6 x) / 0.4`` with ``x = rate / 150 deg/s``, whose
      largest deviation from its own best-fit line over +-150 deg/s is exactly 0.1 % of full
      scale; its sign ``s`` is drawn per unit.
    - ``g_sensitivity_dps_per_g`` 0.2 deg/s/g: the datasheet's linear-acceleration effect
      (any axis, typical). Applied to the body's forward and centripetal accelerations along a
      horizontal direction drawn per unit (gravity, along the yaw axis, is constant and so part
      of the null the calibration removes). At the 0.4 m/s^2 ramps this is 0.008 deg/s.
    - ``turn_on_bias_sigma_dps`` 0.5 deg/s: PX4 / Gazebo IMU model style turn-on bias. Removed by
      the firmware's calibration at rest. (The datasheet's initial-null tolerance is much wider;
      the emulator keeps ``null_v`` exact and puts the unit offset here, which is equivalent.)
    - ``drift_sigma_dps`` 0.02 deg/s, ``drift_tau_s`` 2000 s: first-order Gauss-Markov bias
      instability as in the PX4 / Gazebo IMU models (tau 1000-3600 s, BRIEF section 2),
      updated every ``drift_update_ticks`` = 100 ticks (10 ms; sensor simulators likewise
      step the bias once per sensor update).
    - ``temp_slope_dps_per_c`` 0.01 deg/s per deg C about ``temp_ref_c`` 25 C: an assumed small
      null temperature coefficient (the datasheet gives null over temperature as a band, not a
      slope; the paper names temperature drift as future work). Zero effect at the default
      constant 25 C board temperature.
    """

    null_v: float = 2.50
    sensitivity_v_per_dps: float = 0.0125
    sensitivity_tolerance: float = 0.10
    sensitivity_sigma: float = 0.10 / 3.0
    scale_factor_error: float = 0.0
    nonlinearity_fs: float = 0.001
    full_scale_dps: float = 150.0
    g_sensitivity_dps_per_g: float = 0.2
    turn_on_bias_sigma_dps: float = 0.5
    drift_sigma_dps: float = 0.02
    drift_tau_s: float = 2000.0
    drift_update_ticks: int = TICKS_PER_SERVO
    temp_slope_dps_per_c: float = 0.01
    temp_ref_c: float = 25.0
    noise_density_dps_rt_hz: float = 0.05
    bandwidth_hz: float = 40.0
    rail_low_v: float = 0.0
    rail_high_v: float = 5.0
    tick_s: float = TICK_S

    def __post_init__(self) -> None:
        if self.sensitivity_v_per_dps <= 0.0:
            raise ValueError("sensitivity must be positive")
        if not 0.0 <= self.sensitivity_tolerance < 1.0 or self.sensitivity_sigma < 0.0:
            raise ValueError("sensitivity tolerance must be in [0, 1) and its sigma >= 0")
        if self.full_scale_dps <= 0.0:
            raise ValueError("full scale must be positive")
        if self.bandwidth_hz <= 0.0 or self.tick_s <= 0.0 or self.drift_tau_s <= 0.0:
            raise ValueError("bandwidth, tick and drift tau must be positive")
        if not self.rail_low_v < self.null_v < self.rail_high_v:
            raise ValueError("null must lie between the rails")

    @classmethod
    def ideal(cls, **overrides: Any) -> GyroParams:
        """A perfect gyro (no bias, drift, sensitivity spread or scale error, nonlinearity,
        acceleration sensitivity, temperature slope or noise); the 40 Hz
        filter and the rails stay. Keyword arguments override single fields."""
        base = cls(
            sensitivity_sigma=0.0,
            scale_factor_error=0.0,
            nonlinearity_fs=0.0,
            g_sensitivity_dps_per_g=0.0,
            turn_on_bias_sigma_dps=0.0,
            drift_sigma_dps=0.0,
            temp_slope_dps_per_c=0.0,
            noise_density_dps_rt_hz=0.0,
        )
        return replace(base, **overrides)

    @property
    def lowpass_pole(self) -> float:
        """Pole ``a = exp(-2 pi fc dt)`` of the exactly discretised 40 Hz low-pass."""
        return math.exp(-2.0 * math.pi * self.bandwidth_hz * self.tick_s)

    @property
    def white_std_dps(self) -> float:
        """Per-tick std of the white rate noise before the filter: density * sqrt(fs / 2)."""
        return self.noise_density_dps_rt_hz * math.sqrt(0.5 / self.tick_s)

    @property
    def filtered_noise_std_dps(self) -> float:
        """Std of the rate noise after the discrete low-pass (about density*sqrt(pi/2*fc))."""
        a = self.lowpass_pole
        return self.white_std_dps * math.sqrt((1.0 - a) / (1.0 + a))

    @property
    def rate_range_dps(self) -> tuple[float, float]:
        """Rates (nominal scale) at which the output reaches the rails."""
        s = self.sensitivity_v_per_dps
        return ((self.rail_low_v - self.null_v) / s, (self.rail_high_v - self.null_v) / s)


class Gyro:
    """One emulated ADXRS150. Call :meth:`step` once per block with the true yaw rate.

    ``unit_rng`` draws the unit's turn-on bias (once, here); ``process_rng`` drives the noise and
    drift and is replaced by :meth:`reseed`. Neither is shared with any other model.
    ``start_tick`` is the absolute tick of the first :meth:`step` (it places the drift knots).
    """

    __slots__ = (
        "_accel_dir",
        "_drift",
        "_drift_rng",
        "_last_temp_c",
        "_lpf",
        "_nl_k",
        "_sens_ratio",
        "_tick",
        "_turn_on_dps",
        "_v_per_rad_s",
        "_white_rng",
        "_white_std_v",
        "_y_noise",
        "_y_signal",
        "params",
    )

    def __init__(
        self,
        params: GyroParams | None = None,
        *,
        unit_rng: np.random.Generator,
        process_rng: np.random.Generator,
        start_tick: int = 0,
    ) -> None:
        p = params if params is not None else GyroParams()
        self.params = p
        self._turn_on_dps = p.turn_on_bias_sigma_dps * float(unit_rng.standard_normal())
        tol = p.sensitivity_tolerance
        spread = p.sensitivity_sigma * float(unit_rng.standard_normal())
        self._sens_ratio = 1.0 + min(max(spread, -tol), tol)  # this unit / typical
        nl_sign = 1.0 if unit_rng.random() < 0.5 else -1.0
        # rate error (deg/s) c (x^3 - 0.6 x), x = rate / FS: as k3 r^3 + k1 r, r in rad/s
        c = nl_sign * p.nonlinearity_fs * p.full_scale_dps / 0.4
        u = _DEG_PER_RAD / p.full_scale_dps
        self._nl_k = (c * u**3, -0.6 * c * u) if c else None
        angle = 2.0 * math.pi * float(unit_rng.random())
        gs = p.g_sensitivity_dps_per_g / _G
        self._accel_dir = (gs * math.cos(angle), gs * math.sin(angle))  # deg/s per m/s^2
        a = p.lowpass_pole
        self._lpf = FirstOrderBlock(a, 1.0 - a)
        self._drift = HeldGaussMarkov(
            p.drift_sigma_dps, p.drift_tau_s, p.drift_update_ticks, p.tick_s
        )
        s = p.sensitivity_v_per_dps
        self._v_per_rad_s = s * self._sens_ratio * (1.0 + p.scale_factor_error) * _DEG_PER_RAD
        self._white_std_v = s * p.white_std_dps
        self._last_temp_c = p.temp_ref_c
        self._tick = int(start_tick)
        # The filter state is split into the response to the deterministic signal and to the
        # white noise (the filter is linear), so an epoch can redraw the noise part alone.
        self._y_signal: float | None = None  # None: settle on the first sample (long powered)
        self._y_noise = 0.0
        self._white_rng = self._drift_rng = process_rng  # replaced at once by reseed()
        self.reseed(process_rng)

    def reseed(
        self, rng: np.random.Generator, *, redraw_drift: bool = True, settle: bool = True
    ) -> None:
        """Restart the process noise from ``rng`` (an epoch boundary, normally at rest).

        Splits ``rng`` into the white-noise and drift streams, then redraws the drift from its
        stationary distribution (only when ``redraw_drift``; either way its update grid restarts
        here and its later innovations come from the new stream) and
        the filter's noise state from its stationary distribution. With ``settle`` the filter's
        deterministic state restarts from the next input sample, which is exact when the input
        is steady (at rest) and makes the output bit-identical whatever happened before. So
        after this call the output depends only on ``rng``, the unit (turn-on bias,
        parameters), the inputs from now on and, with ``redraw_drift=False``, the kept drift
        value (see :meth:`set_drift_dps`), not on how long the gyro ran or idled. The turn-on
        bias is kept.
        """
        self._white_rng, self._drift_rng = split_rng(rng, 2)
        if redraw_drift:
            self._drift.redraw(self._drift_rng, self._tick)
        else:
            self._drift.restart(self._tick)
        yn = float(self._white_rng.standard_normal())
        self._y_noise = self._lpf.stationary_std(self._white_std_v) * yn
        if settle:
            self._y_signal = None

    def step(
        self, rate_rad_s: NDArray[np.float64], temperature_c: ArrayLike = 25.0,
        accel_m_s2: NDArray[np.float64] | None = None,
    ) -> NDArray[np.float64]:
        """Advance ``n = len(rate_rad_s)`` ticks; return RATEOUT volts, shape (n,).

        ``rate_rad_s``: true yaw rate (REP-103, counter-clockwise positive) at each tick.
        ``temperature_c``: board temperature, a scalar for the block or an (n,) array.
        ``accel_m_s2``: the body's (forward, lateral) linear acceleration, shape (2, n), or
        None for none. Positive rate raises the voltage above the null.
        """
        p = self.params
        n = len(rate_rad_s)
        drift = self._drift.block(self._tick, n, self._drift_rng)
        self._tick += n
        if isinstance(temperature_c, (float, int)):  # the usual constant: stay in Python floats
            temp: Any = float(temperature_c)
            self._last_temp_c = temp
        else:
            temp = np.asarray(temperature_c, dtype=np.float64)
            self._last_temp_c = float(temp) if temp.ndim == 0 else float(temp[-1])
        bias_dps = drift + self._turn_on_dps + p.temp_slope_dps_per_c * (temp - p.temp_ref_c)
        x = np.multiply(rate_rad_s, self._v_per_rad_s, dtype=np.float64)
        x += p.null_v + p.sensitivity_v_per_dps * bias_dps
        if self._nl_k is not None:  # in deg/s at the typical sensitivity, like the biases
            k3, k1 = self._nl_k
            r = np.asarray(rate_rad_s, dtype=np.float64)
            x += (p.sensitivity_v_per_dps * (k3 * r * r + k1)) * r
        if accel_m_s2 is not None and self._accel_dir != (0.0, 0.0):
            gx, gy = self._accel_dir
            x += p.sensitivity_v_per_dps * (gx * accel_m_s2[0] + gy * accel_m_s2[1])
        if self._y_signal is None:
            self._y_signal = float(x[0])
        white = self._white_rng.normal(0.0, self._white_std_v, n)
        x += white
        y_prev = self._y_signal + self._y_noise
        self._y_noise = self._lpf.final(white, self._y_noise)
        y = self._lpf.run(x, y_prev, consume=True)
        self._y_signal = float(y[-1]) - self._y_noise
        np.minimum(y, p.rail_high_v, out=y)
        np.maximum(y, p.rail_low_v, out=y)
        return y

    # ---- ground truth (never visible to the firmware) ------------------------------------

    @property
    def turn_on_bias_dps(self) -> float:
        """This unit's turn-on bias in deg/s (fixed for the unit's life)."""
        return self._turn_on_dps

    @property
    def drift_dps(self) -> float:
        """Current Gauss-Markov drift in deg/s (value at the last stepped tick)."""
        return self._drift.value

    def set_drift_dps(self, drift_dps: float) -> None:
        """Set the drift state (deg/s), e.g. back to the value a calibration saw; it evolves
        from there at the next update. The update grid and streams are unchanged."""
        self._drift.value = float(drift_dps)

    @property
    def true_bias_dps(self) -> float:
        """Total rate bias in deg/s now: turn-on + temperature term (last temperature) + drift."""
        p = self.params
        temp = p.temp_slope_dps_per_c * (self._last_temp_c - p.temp_ref_c)
        return self._turn_on_dps + temp + self._drift.value

    @property
    def true_bias_rad_s(self) -> float:
        """:attr:`true_bias_dps` in rad/s: what a perfect calibration at rest would remove."""
        return self.true_bias_dps / _DEG_PER_RAD

    @property
    def true_scale_factor(self) -> float:
        """Actual volts per nominal volt of rate signal: this unit's sensitivity over the
        typical one, times (1 + scale_factor_error)."""
        return self._sens_ratio * (1.0 + self.params.scale_factor_error)
