"""The device's parameter table: ids, names, types, units, ranges and defaults.

Raw values travel as i32; the value in ``unit`` is ``raw * 10**scale_exp``. The firmware's
parameter store and the SPEC.md table are both generated from this list.
"""

from __future__ import annotations

from dataclasses import dataclass

from protocol.enums import ParamType
from protocol.timing import FAILSAFE_TIMEOUT_MS


@dataclass(frozen=True)
class ParamDef:
    """One device parameter."""

    param_id: int
    name: str  # at most 16 ASCII characters
    type: ParamType
    unit: str  # at most 8 ASCII characters
    scale_exp: int
    min: int
    max: int
    default: int
    doc: str
    read_only: bool = False
    derived: bool = False  # computed by the device from other parameters: no default (SPEC 13)

    def to_unit(self, raw: int) -> float:
        """Raw wire value -> value in ``unit``."""
        return raw * 10.0**self.scale_exp

    def from_unit(self, value: float) -> int:
        """Value in ``unit`` -> raw wire value (rounded)."""
        return round(value / 10.0**self.scale_exp)


P = ParamType

PARAMS: tuple[ParamDef, ...] = (
    # kp: crossover ~5 rad/s, a third of the motor's 60 ms pole, ~60° phase margin (the plant
    # du -> heading is an integrator of gain 2/b with ~18 ms delay); ti a decade below.
    ParamDef(1, "kp", P.INT, "mm/s/deg", -3, 0, 1_000_000, 18_000,
             "Proportional gain Kp of the heading PID: differential speed per degree of error."),
    ParamDef(2, "ti", P.INT, "ms", 0, 0, 600_000, 2_000,
             "Integral time Ti (eq. 9); 0 disables the integral term."),
    ParamDef(3, "td", P.INT, "ms", 0, 0, 60_000, 20,
             "Derivative time Td (eq. 9)."),
    ParamDef(4, "pid_a", P.INT, "mm/s/deg", -3, -2**31, 2**31 - 1, 0,
             "A = Kp(1 + T/Ti + Td/T) (eq. 10), derived from kp, ti, td.", read_only=True,
             derived=True),
    ParamDef(5, "pid_b", P.INT, "mm/s/deg", -3, -2**31, 2**31 - 1, 0,
             "B = Kp(1 + 2 Td/T) (eq. 10), derived.", read_only=True, derived=True),
    ParamDef(6, "pid_c", P.INT, "mm/s/deg", -3, -2**31, 2**31 - 1, 0,
             "C = Kp Td/T (eq. 10), derived.", read_only=True, derived=True),
    ParamDef(7, "dead_zone", P.INT, "mdeg", 0, 0, 10_000, 50,
             "Dead zone eps: the PID holds its output while |e(k)| <= eps (eq. 14)."),
    ParamDef(8, "gyro_enabled", P.BOOL, "", 0, 0, 1, 1,
             "1: the heading loop uses the gyro; 0: encoders only (the paper's baseline)."),
    ParamDef(9, "failsafe_timeout", P.INT, "ms", 0, 100, 10_000, FAILSAFE_TIMEOUT_MS,
             "Motors stop when no valid host frame arrives for this long."),
    ParamDef(10, "max_speed", P.INT, "mm/s", 0, 10, 2_000, 800,
             "Largest speed a move command may ask for."),
    ParamDef(11, "min_speed", P.INT, "mm/s", 0, 1, 500, 20,
             "Smallest speed a move command may ask for."),
    ParamDef(12, "max_accel", P.INT, "mm/s^2", 0, 50, 5_000, 400,
             "Acceleration limit of the speed ramps at start and stop."),
    ParamDef(13, "telemetry_rate", P.INT, "Hz", 0, 0, 100, 100,
             "TELEMETRY rate (SIM_TRUTH at half): every round(100/rate)-th servo period."),
    ParamDef(14, "wheelbase", P.INT, "mm", -1, 500, 20_000, 4_000,
             "Nominal wheel separation b used by odometry and the turn feed-forward."),
    ParamDef(15, "wheel_diameter", P.INT, "mm", -2, 1_000, 100_000, 15_000,
             "Nominal wheel diameter used to turn encoder counts into distance."),
    ParamDef(16, "encoder_cpr", P.INT, "count", 0, 16, 1_000_000, 2_048,
             "Encoder counts per wheel revolution (after quadrature)."),
    ParamDef(17, "max_du", P.INT, "mm/s", 0, 0, 1_000, 150,
             "Clamp on the PID's differential speed |du|."),
    ParamDef(18, "turn_tolerance", P.INT, "mdeg", 0, 10, 10_000, 250,
             "A turn ends when |target - yaw| is within this and the robot has slowed."),
    # The three below were added by issue 15; their defaults leave the firmware's arithmetic
    # exactly as it was (a scale of exactly 1, no compensation, the old 64 ms constant).
    ParamDef(19, "gyro_scale", P.INT, "ppm", 0, 800_000, 1_250_000, 1_000_000,
             "Gyro scale: true rate per rate the nominal 12.5 mV/(deg/s) gives, in ppm "
             "(1000000 = 1); set by the scale calibration (N full turns)."),
    ParamDef(20, "gyro_tc", P.INT, "udps/K", 0, -200_000, 200_000, 0,
             "Gyro null temperature coefficient in micro-deg/s per kelvin, subtracted using "
             "the gyro's TEMP output (ADS1256 second input) relative to the calibration; 0: off."),
    ParamDef(21, "turn_lead", P.INT, "ms", 0, 0, 1_000, 64,
             "Lead of the turn's feed-forward: the lag of the wheel speeds behind commands."),
)

PARAMS_BY_ID: dict[int, ParamDef] = {p.param_id: p for p in PARAMS}
PARAMS_BY_NAME: dict[str, ParamDef] = {p.name: p for p in PARAMS}
