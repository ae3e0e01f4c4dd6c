"""Wheel odometry from encoder counts, in integers.

Geometry from the parameters (nominal wheel diameter D [0.01 mm], wheelbase b [0.1 mm], counts
per revolution N): one count is ``pi D / N`` of wheel travel, kept in Q16 um. Path length and
the encoders' heading ``(s_R - s_L) / b`` are computed from the *total* counts since the last
reset, so they carry no accumulated rounding. The pose integrates the path increments along the
heading at the period's midpoint (second-order update: over a 10 ms period the arc/chord
difference is below 1e-8 of the step and does not matter).
"""

from __future__ import annotations

from .fixedpoint import (
    MDEG_PER_RAD_Q16,
    PI_Q30,
    div_round,
    mul_rshift_round,
    rshift_round,
    sin_cos_q30,
    wrap32,
)

SERVO_PERIOD_MS = 10


class Geometry:
    """Conversion constants derived from the geometry parameters (recomputed when they change)."""

    __slots__ = ("b_um", "enc_mdeg_per_count_q32", "turn_udeg_per_um_s_q16", "um_per_count_q16")

    def __init__(self, wheel_diameter_raw: int, wheelbase_raw: int, encoder_cpr: int) -> None:
        d_um = wheel_diameter_raw * 10  # raw unit 0.01 mm
        self.b_um = wheelbase_raw * 100  # raw unit 0.1 mm
        # pi D / N in Q16 um: PI_Q30 * D / N / 2**14
        self.um_per_count_q16 = div_round(PI_Q30 * d_um, encoder_cpr << 14)
        # heading per count of difference: (um/count) / b * (mdeg/rad), Q32 mdeg
        self.enc_mdeg_per_count_q32 = div_round(self.um_per_count_q16 * MDEG_PER_RAD_Q16,
                                                self.b_um)
        # on-the-spot turn: yaw change per servo period per um/s of wheel speed, 2 v T / b,
        # in Q16 microdegrees (the ms of T and the 1000 of udeg/mdeg cancel)
        self.turn_udeg_per_um_s_q16 = div_round(2 * SERVO_PERIOD_MS * MDEG_PER_RAD_Q16,
                                                self.b_um)

    def turn_arc_um(self, udeg: int) -> int:
        """Wheel travel of an on-the-spot turn by ``udeg`` microdegrees (b/2 * angle)."""
        return div_round(udeg << 16, 100 * self.turn_udeg_per_um_s_q16)

    def turn_step_udeg(self, wheel_um_s: int) -> int:
        """Yaw change in one servo period at wheel speed ``wheel_um_s`` (2 v T / b)."""
        return rshift_round(wheel_um_s * self.turn_udeg_per_um_s_q16, 16)


class PoseIntegrator:
    """x, y [um] and heading [mdeg] integrated at the midpoint heading of each step."""

    __slots__ = ("theta_mdeg", "x_um", "y_um")

    def __init__(self) -> None:
        self.x_um = 0
        self.y_um = 0
        self.theta_mdeg = 0

    def reset(self, theta_mdeg: int = 0) -> None:
        self.x_um = 0
        self.y_um = 0
        self.theta_mdeg = theta_mdeg

    def advance(self, ds_um: int, theta_mdeg: int) -> None:
        """Move ``ds_um`` along the mean of the old and the new heading."""
        if ds_um:
            # (theta0 + theta1) in half-millidegrees: the exact midpoint, no rounding
            s, c = sin_cos_q30(self.theta_mdeg + theta_mdeg, 720_000)
            self.x_um += mul_rshift_round(ds_um, c, 30)
            self.y_um += mul_rshift_round(ds_um, s, 30)
        self.theta_mdeg = theta_mdeg


class Odometry:
    """Encoder bookkeeping: counts since reset, path length, encoder heading, motion."""

    __slots__ = ("_last_raw", "counts_left", "counts_right", "geometry", "moved", "s_um")

    def __init__(self, geometry: Geometry) -> None:
        self.geometry = geometry
        self.counts_left = 0
        self.counts_right = 0
        self.s_um = 0
        self.moved = False
        self._last_raw: tuple[int, int] | None = None

    def reset(self) -> None:
        """Zero the counts since reset (pose reset)."""
        self.counts_left = 0
        self.counts_right = 0
        self.s_um = 0

    def update(self, raw_left: int, raw_right: int) -> int:
        """Take the cumulative counter values; return the path increment in um."""
        last = self._last_raw
        self._last_raw = (raw_left, raw_right)
        if last is None:
            self.moved = False
            return 0
        # 32-bit hardware counters: the difference is taken modulo 2**32
        dl = wrap32(raw_left - last[0])
        dr = wrap32(raw_right - last[1])
        self.moved = bool(dl or dr)
        if not self.moved:
            return 0
        self.counts_left += dl
        self.counts_right += dr
        s = self.path_um()
        ds = s - self.s_um
        self.s_um = s
        return ds

    def path_um(self) -> int:
        """Path length of the counts since reset, um (int64: the product is exact in C)."""
        return mul_rshift_round(self.counts_left + self.counts_right,
                                self.geometry.um_per_count_q16, 17)

    @property
    def heading_mdeg(self) -> int:
        """The encoders' heading (s_R - s_L) / b since the last reset, mdeg."""
        return mul_rshift_round(self.counts_right - self.counts_left,
                                self.geometry.enc_mdeg_per_count_q32, 32)
