"""The whole emulated plant: motor controller -> body -> gyro -> ADC, one block per call.

Data flow of :meth:`Plant.step` for a block of n ticks::

    MotorController.step(n)   wheel angular speeds (rad/s)       [deterministic]
    Robot.step(...)           true pose, true yaw rate per tick  [floor map, fixed in space]
    Gyro.step(yaw rate, T)    RATEOUT volts per tick             [gyro process stream]
    Adc.convert(volts)        int32 codes per tick               [ADC noise stream]
    TEMP pin -> ADS1256 AIN2  one code a period, the board's     [its own noise stream]
                              schedule (rate codes held meanwhile)

What the firmware may see: :attr:`PlantBlock.adc_counts`, :attr:`PlantBlock.encoder_counts`,
:attr:`PlantBlock.measured_speed_mm_s` (and what it asked for via :meth:`Plant.command_wheels`).
Everything else (:attr:`PlantBlock.truth`, :attr:`Plant.truth`, the gyro bias) is ground truth.

Randomness: one seed (or a caller's Generator) is split with ``numpy.random.SeedSequence`` into
independent streams: the gyro unit (turn-on bias, fixed for the plant's life) and the process
streams of the gyro, the ADC and the floor. :meth:`Plant.new_epoch` replaces the process
streams (and redraws the stateful noise from its stationary distributions), so a run after it
depends only on the epoch's generator and the commands, not on how long the plant idled.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from .adc import Adc, AdcParams
from .gyro import Gyro, GyroParams
from .motor import MotorController, MotorParams
from .robot import Robot, RobotBlock, RobotParams
from .streams import split_rng
from .temperature import BoardTemperature, TemperatureParams, TemperatureSensorParams
from .timebase import TICKS_PER_SERVO


@dataclass(frozen=True)
class PlantParams:
    """All sub-model parameters plus the seed. Sources are documented on each sub-dataclass.

    Change one error term with ``dataclasses.replace``, e.g.
    ``PlantParams(robot=RobotParams(wheel_diameter_ratio=1.005))``.
    """

    gyro: GyroParams = field(default_factory=GyroParams)
    adc: AdcParams = field(default_factory=AdcParams)
    motor: MotorParams = field(default_factory=MotorParams)
    robot: RobotParams = field(default_factory=RobotParams)
    temperature: TemperatureParams = field(default_factory=TemperatureParams)
    temp_sensor: TemperatureSensorParams = field(default_factory=TemperatureSensorParams)
    seed: int = 0

    def __post_init__(self) -> None:
        ticks = {self.gyro.tick_s, self.motor.tick_s, self.robot.tick_s, self.temperature.tick_s}
        if len(ticks) != 1:
            raise ValueError(f"all models must share one tick, got {sorted(ticks)}")

    @classmethod
    def ideal(cls, **overrides: Any) -> PlantParams:
        """Error-free gyro, ADC and body (the motor keeps its dynamics and link delay)."""
        base = cls(gyro=GyroParams.ideal(), adc=AdcParams.ideal(), robot=RobotParams.ideal())
        return replace(base, **overrides)


class PlantTruth(NamedTuple):
    """Ground truth after the last stepped tick (never visible to the firmware)."""

    x_m: float
    y_m: float
    theta_rad: float
    """Unwrapped heading, counter-clockwise positive (REP-103)."""
    yaw_rate_rad_s: float
    gyro_bias_rad_s: float
    """Total gyro rate bias now (turn-on + temperature + drift), rate units."""
    speed_m_s: float
    ground_left_m_s: float
    ground_right_m_s: float
    temperature_c: float
    tick: int


class PlantBlock(NamedTuple):
    """Result of one :meth:`Plant.step`. Arrays have shape (n,), one entry per tick."""

    start_tick: int
    adc_counts: NDArray[np.int32]
    """ADS1256 codes the firmware reads, one per 100 us tick; their sum fits int32."""
    encoder_counts: tuple[int, int]
    """Cumulative (left, right) encoder counts at the end of the block, forward positive."""
    measured_speed_mm_s: tuple[int, int]
    """Speeds the motor controller reports at the end of the block (mm/s, nominal diameter)."""
    gyro_v: NDArray[np.float64]
    """Analogue gyro output per tick (ground truth of the ADC input)."""
    truth: RobotBlock
    """True pose after the block; true yaw rate, speed and wheel ground speeds per tick."""
    gyro_bias_rad_s: float
    """True total gyro bias at the end of the block (rate units)."""
    temp_counts: int = 0
    """ADS1256 code of the gyro's TEMP pin (second input): the latest conversion, read once
    a period near its end (:class:`TemperatureSensorParams`)."""

    @property
    def n(self) -> int:
        """Number of ticks in the block."""
        return int(self.adc_counts.shape[0])

    @property
    def end_tick(self) -> int:
        """Absolute tick after the block (the next block's start)."""
        return self.start_tick + self.n


def epoch_rng(seed: int, epoch: int) -> np.random.Generator:
    """The conventional generator for epoch ``epoch`` of a run seeded with ``seed``."""
    return np.random.default_rng([int(seed), int(epoch)])


class Plant:
    """Motor controller, body, gyro, ADC and board temperature stepped together.

    ``rng`` (optional) replaces the seed-derived generator ``default_rng(params.seed)``.
    The sub-models are public attributes for experiments and ground truth.
    """

    def __init__(
        self, params: PlantParams | None = None, rng: np.random.Generator | None = None
    ) -> None:
        p = params if params is not None else PlantParams()
        self.params = p
        root = rng if rng is not None else np.random.default_rng(p.seed)
        # the 5th stream was added later: spawned children keep their index, so the first four
        # are the same as before
        unit, gyro_rng, adc_rng, floor_rng, temp_rng = split_rng(root, 5)
        self.gyro = Gyro(p.gyro, unit_rng=unit, process_rng=gyro_rng)
        self.adc = Adc(p.adc, rng=adc_rng)
        self.temp_adc = Adc(p.adc, rng=temp_rng)
        self.motor = MotorController(p.motor, nominal_wheel_diameter_m=p.robot.wheel_diameter_m)
        self.robot = Robot(p.robot, rng=floor_rng)
        self.temperature = BoardTemperature(p.temperature)
        self._tick = 0
        self._tick_s = p.motor.tick_s
        self._max_accel = self.motor.max_accel_m_s2  # bound handed to the slip model
        self._last_yaw_rate = 0.0
        self._last_speed = 0.0
        self._last_temp = self.temperature.at(0.0)
        self._thermal_offset = 0  # slow clock - tick (see set_thermal_tick)
        self._last_speed_tick = 0.0  # forward speed at the last tick (acceleration)
        self._temp_code = 0  # the latest TEMP conversion (none before the first read)
        self._rate_at_read = 0  # the rate code the board holds while its mux is on TEMP
        self._temp_phase = 0  # reads start at ticks of this phase (see new_epoch)

    # ---- inputs -------------------------------------------------------------------------

    def command_wheels(self, left_mm_s: int, right_mm_s: int, tick: int | None = None) -> int:
        """Send a wheel-speed frame to the motor controller at ``tick`` (default: now, i.e.
        the start of the next block). Returns the tick at which it takes effect."""
        return self.motor.command(left_mm_s, right_mm_s, self._tick if tick is None else tick)

    def emergency_cut(self) -> None:
        """Hardware e-stop: zero both setpoints now, without the link delay."""
        self.motor.emergency_cut()

    def new_epoch(self, rng: np.random.Generator, *, redraw_drift: bool = True) -> None:
        """Restart every process-noise stream from ``rng`` (e.g. ``epoch_rng(seed, epoch)``).

        Redraws the gyro drift (unless ``redraw_drift`` is False), the gyro filter's noise
        state and the floor disturbance from their stationary distributions, restarts the
        slow processes' 10 ms update grid here, and re-settles the gyro filter on its next
        input (exact at rest). The gyro's turn-on bias and all deterministic states (pose,
        wheel speeds, encoders, the link) are kept. Called at rest, everything that follows is
        bit-identical for the same ``rng`` and commands (relative to the epoch's start tick),
        however long the plant ran or idled before (unless a temperature ramp is configured).

        Call it *before* the firmware calibrates the gyro for a move: a drift redrawn after
        the calibration would be a bias the calibration never saw.
        """
        gyro_rng, adc_rng, floor_rng, temp_rng = split_rng(rng, 4)
        self.gyro.reseed(gyro_rng, redraw_drift=redraw_drift)
        self.adc.reseed(adc_rng)
        self.robot.reseed(floor_rng)
        self.temp_adc.reseed(temp_rng)
        # the TEMP reads restart their schedule here: the device's epochs are at period starts,
        # on the board's own read grid, and a plant epoch at any tick stays idle-independent
        self._temp_phase = self._tick % self.params.temp_sensor.read_every_ticks

    def set_thermal_tick(self, thermal_tick: int) -> None:
        """Let the board temperature continue from its value at ``thermal_tick`` (ticks of
        the thermal clock) now; it advances with the ticks from here. The device uses this to
        make a move's temperature independent of the exact tick its command arrived at."""
        self._thermal_offset = int(thermal_tick) - self._tick

    @property
    def thermal_tick(self) -> int:
        """The thermal clock now (the tick unless :meth:`set_thermal_tick` moved it)."""
        return self._tick + self._thermal_offset

    def reset_pose(self, x_m: float = 0.0, y_m: float = 0.0, theta_rad: float = 0.0) -> None:
        """Place the true robot at a pose (e.g. the start line)."""
        self.robot.reset_pose(x_m, y_m, theta_rad)

    # ---- stepping -----------------------------------------------------------------------

    def step(self, n: int = TICKS_PER_SERVO) -> PlantBlock:
        """Advance ``n`` ticks (default one 10 ms servo period) and return what happened."""
        start = self._tick
        omega = self.motor.step_stacked(n)
        body = self.robot.step_stacked(omega, self._max_accel)
        temp = self.temperature.block(start + self._thermal_offset, n)
        v = body.speed_m_s
        if v[0] == v[-1] == self._last_speed_tick and not v.any():
            accel = None  # at rest: no acceleration (the usual case, and exact)
        else:
            accel = np.empty((2, n))
            np.subtract(v, np.concatenate(([self._last_speed_tick], v[:-1])), out=accel[0])
            accel[0] /= self._tick_s
            np.multiply(v, body.yaw_rate_rad_s, out=accel[1])  # centripetal, v * w
        self._last_speed_tick = float(v[-1])
        volts = self.gyro.step(body.yaw_rate_rad_s, temp, accel)
        counts = self.adc.convert(volts)
        temp_code = self._temp_read(start, n, counts, temp)
        self._tick = start + n
        self._last_yaw_rate = float(body.yaw_rate_rad_s[-1])
        self._last_speed = float(body.speed_m_s[-1])
        self._last_temp = float(temp[-1]) if isinstance(temp, np.ndarray) else float(temp)
        return PlantBlock(
            start,
            counts,
            self.motor.encoder_counts(),
            self.motor.measured_speed_mm_s(),
            volts,
            body,
            self.gyro.true_bias_rad_s,
            temp_code,
        )

    def _temp_read(self, start: int, n: int, counts: NDArray[np.int32],
                   temp: float | NDArray[np.float64]) -> int:
        """The board's TEMP read (:class:`TemperatureSensorParams`' schedule) in ticks
        ``start .. start + n - 1``: hold the rate code over the ticks the multiplexer takes
        (in ``counts``), convert the TEMP pin at its tick; the latest TEMP code."""
        ts = self.params.temp_sensor
        every = ts.read_every_ticks
        end = start + n
        r = start - (start - self._temp_phase - ts.read_start_tick) % every
        if start - r > ts.read_lost_ticks:  # the last read's switch ended before this block
            r += every
        while r < end:
            if r >= start:
                self._rate_at_read = int(counts[r - start])
            lo, hi = max(r + 1, start), min(r + ts.read_lost_ticks + 1, end)
            if lo < hi:
                counts[lo - start:hi - start] = self._rate_at_read
            k = r + ts.read_tick
            if start <= k < end:
                t_c = float(temp[k - start]) if isinstance(temp, np.ndarray) else float(temp)
                self._temp_code = int(self.temp_adc.convert(np.array([ts.volts(t_c)]))[0])
            r += every
        return self._temp_code

    # ---- state --------------------------------------------------------------------------

    @property
    def tick(self) -> int:
        """Absolute tick the next :meth:`step` starts at."""
        return self._tick

    @property
    def time_s(self) -> float:
        """Simulated time in seconds (tick * 100 us)."""
        return self._tick * self._tick_s

    @property
    def truth(self) -> PlantTruth:
        """Ground truth after the last stepped tick."""
        x, y, theta = self.robot.pose
        g_left, g_right = self.robot.ground_speeds_m_s
        return PlantTruth(
            x,
            y,
            theta,
            self._last_yaw_rate,
            self.gyro.true_bias_rad_s,
            self._last_speed,
            g_left,
            g_right,
            self._last_temp,
            self._tick,
        )
