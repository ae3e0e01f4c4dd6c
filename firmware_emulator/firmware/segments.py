"""The two motion primitives every move is made of: a straight run and a turn on the spot.

Each segment is stepped once per servo period with the move-relative heading psi [mdeg], the
move-relative path length s [um] and whether the wheels are at rest, and returns the wheel
speed commands (left, right) in um/s. Angles are relative to the move's start (computed from
the 64-bit yaw accumulator, or the total encoder counts), so a move's course does not depend on
what the heading estimate was before it started.

Speed profile: the speed rises by ``a T`` per period and is limited to ``sqrt(2 a r)`` with ``r``
the remaining distance (less the distance of the current period), so it stops at the goal;
``a`` is ``max_accel``. A stop request ramps the speed down at ``a`` from wherever it is.
"""

from __future__ import annotations

from math import isqrt

from .fixedpoint import div_round
from .odometry import Geometry
from .pid import SERVO_PERIOD_MS, IncrementalPid

SETTLE_TIMEOUT_PERIODS = 300
"""A turn that cannot get within the tolerance in 3 s after its reference arrived fails."""
REST_TIMEOUT_PERIODS = 300
"""After the wheels were set to zero, a segment waits at most 3 s for them to be at rest (a
robot pushed by hand would otherwise hold the move open for ever)."""
SLOWED_PERIODS = 10
SLOWED_FRACTION = 5
"""A turn has "slowed" when its heading moved less than tolerance / SLOWED_FRACTION in the last
SLOWED_PERIODS periods (0.05 deg in 100 ms = 0.5 deg/s at the default tolerance): cutting the
wheels then lets it coast by a small fraction of the tolerance (the motor's lag carries it on
for about its time constant)."""
MOTOR_LAG_MS = 64
"""Default of the ``turn_lead`` parameter: the lag of the wheel speeds behind the commands that
the turn's feed-forward leads (acceleration feed-forward) so the wheels follow the speed
profile the reference assumes. 64 ms is the emulated motor controller's speed-loop time
constant (60 ms, an assumption of the plant) plus its 8-byte command frame at 19200 baud
(4.2 ms): on a real robot it is a figure to identify (e.g. from a step of the wheel speed)
and set, not something the firmware knows."""


class Segment:
    """Common state: phase, error and output for telemetry, completion."""

    __slots__ = ("accel_step", "accel_um_s2", "done", "error_mdeg", "failed", "pid",
                 "rest_wait", "stopping", "v_um_s")

    def __init__(self, pid: IncrementalPid, max_accel_mm_s2: int) -> None:
        self.pid = pid
        self.accel_um_s2 = max_accel_mm_s2 * 1000
        self.accel_step = max_accel_mm_s2 * 10  # um/s per 10 ms period
        self.v_um_s = 0  # magnitude of the profile speed
        self.done = False
        self.failed = False
        self.stopping = False
        self.error_mdeg = 0
        self.rest_wait = 0

    def _wait_rest(self, at_rest: bool) -> tuple[int, int]:
        """Wheels at zero; done once they are at rest (or after REST_TIMEOUT_PERIODS)."""
        self.rest_wait += 1
        if at_rest or self.rest_wait > REST_TIMEOUT_PERIODS:
            self.done = True
        return 0, 0

    def request_stop(self) -> None:
        """CMD_STOP: ramp down at max_accel and end at rest."""
        self.stopping = True

    def _profile(self, target_um_s: int, remaining_um: int) -> int:
        """Next profile speed: accelerate, cruise, or brake to stop at the goal."""
        v = self.v_um_s
        if self.stopping:
            return max(0, v - self.accel_step)
        ahead = remaining_um - v // 100  # distance the current period will cover
        v_allow = isqrt(2 * self.accel_um_s2 * ahead) if ahead > 0 else 0
        return min(target_um_s, v + self.accel_step, v_allow)

    def progress_permille(self, psi_mdeg: int, s_um: int) -> int:  # pragma: no cover
        raise NotImplementedError

    def step(self, psi_mdeg: int, s_um: int, at_rest: bool) -> tuple[int, int]:  # pragma: no cover
        raise NotImplementedError


class StraightSegment(Segment):
    """Drive ``distance_um`` (signed) holding heading ``ref_mdeg``; ends at rest at the goal."""

    __slots__ = ("direction", "distance_um", "ref_mdeg", "s0_um", "settling", "speed_um_s")

    def __init__(self, pid: IncrementalPid, max_accel_mm_s2: int, distance_um: int,
                 speed_um_s: int, ref_mdeg: int, s0_um: int) -> None:
        super().__init__(pid, max_accel_mm_s2)
        self.distance_um = abs(distance_um)
        self.direction = -1 if distance_um < 0 else 1
        self.speed_um_s = speed_um_s
        self.ref_mdeg = ref_mdeg
        self.s0_um = s0_um
        self.settling = False
        pid.reset()  # eq. 12

    def travelled_um(self, s_um: int) -> int:
        return self.direction * (s_um - self.s0_um)

    def progress_permille(self, psi_mdeg: int, s_um: int) -> int:
        if self.distance_um == 0:
            return 1000
        return max(0, min(1000, self.travelled_um(s_um) * 1000 // self.distance_um))

    def step(self, psi_mdeg: int, s_um: int, at_rest: bool) -> tuple[int, int]:
        if not self.settling:
            remaining = self.distance_um - self.travelled_um(s_um)
            v = self._profile(self.speed_um_s, remaining)
            if v <= 0 or remaining <= 0:
                self.settling = True  # at the goal (or stopped): wheels to zero, wait for rest
            else:
                self.v_um_s = v
        if self.settling:
            self.v_um_s = 0
            self.error_mdeg = self.ref_mdeg - psi_mdeg
            return self._wait_rest(at_rest)
        e = self.ref_mdeg - psi_mdeg  # eq. 13
        self.error_mdeg = e
        du = self.pid.step(e)
        v = self.direction * self.v_um_s
        return v - du, v + du  # eq. 8


class TurnSegment(Segment):
    """Turn on the spot from the current heading to ``target_mdeg`` at wheel speed ``speed``.

    The reference moves by 2 v T / b per period (v the profile wheel speed) and the loop adds
    the feed-forward du = omega b / 2 = v (SPEC section 9). Once the reference is at the target
    the PID alone brings the heading within ``tolerance``; then the wheels stop.
    """

    __slots__ = ("_history", "_k", "direction", "geometry", "halting", "lead_ms", "ref_udeg",
                 "settle_periods", "speed_um_s", "start_mdeg", "target_mdeg", "tolerance_mdeg")

    def __init__(self, pid: IncrementalPid, max_accel_mm_s2: int, geometry: Geometry,
                 start_mdeg: int, target_mdeg: int, speed_um_s: int,
                 tolerance_mdeg: int, lead_ms: int = MOTOR_LAG_MS) -> None:
        super().__init__(pid, max_accel_mm_s2)
        self.lead_ms = lead_ms
        self.geometry = geometry
        self.start_mdeg = start_mdeg
        self.target_mdeg = target_mdeg
        self.direction = -1 if target_mdeg < start_mdeg else 1
        self.speed_um_s = speed_um_s
        self.tolerance_mdeg = tolerance_mdeg
        self.ref_udeg = start_mdeg * 1000
        self.settle_periods = -1  # >= 0 once the reference reached the target
        self.halting = False
        self._history = [start_mdeg] * SLOWED_PERIODS  # psi over the last 100 ms (a ring)
        self._k = 0
        pid.reset()  # eq. 12

    def progress_permille(self, psi_mdeg: int, s_um: int) -> int:
        span = abs(self.target_mdeg - self.start_mdeg)
        if span == 0:
            return 1000
        return max(0, min(1000, self.direction * (psi_mdeg - self.start_mdeg) * 1000 // span))

    def step(self, psi_mdeg: int, s_um: int, at_rest: bool) -> tuple[int, int]:
        if self.halting:
            self.error_mdeg = self.target_mdeg - psi_mdeg
            return self._wait_rest(at_rest)
        hist = self._history
        self._k += 1
        slot = self._k % SLOWED_PERIODS
        psi_before = hist[slot]
        hist[slot] = psi_mdeg
        ff = 0
        if self.settle_periods < 0:
            target_udeg = self.target_mdeg * 1000
            remaining_udeg = self.direction * (target_udeg - self.ref_udeg)
            geo = self.geometry
            v = self._profile(self.speed_um_s, geo.turn_arc_um(remaining_udeg))
            dref = geo.turn_step_udeg(v)
            if v <= 0 or dref >= remaining_udeg:
                self.ref_udeg = target_udeg  # the reference has arrived
                self.v_um_s = 0
                if self.stopping:
                    return self._halt(psi_mdeg)
                self.settle_periods = 0
            else:
                dv = v - self.v_um_s
                self.v_um_s = v
                self.ref_udeg += self.direction * dref
                # feed-forward du = omega b / 2 = v, plus its change led by the motor's lag
                # (v + tau dv/dt): without the lead the heading trails the reference by
                # omega * tau, the integral winds up and the turn overshoots
                ff = self.direction * (v + div_round(dv * self.lead_ms, SERVO_PERIOD_MS))
        else:
            self.settle_periods += 1
        e = (self.ref_udeg + 500) // 1000 - psi_mdeg  # eq. 13 with the moving reference
        self.error_mdeg = e
        if self.settle_periods >= 0:
            tol = self.tolerance_mdeg
            slowed = SLOWED_FRACTION * abs(psi_mdeg - psi_before) <= tol
            if abs(self.target_mdeg - psi_mdeg) <= tol and slowed:
                return self._halt(psi_mdeg)
            if self.settle_periods > SETTLE_TIMEOUT_PERIODS:
                self.failed = True
                return self._halt(psi_mdeg)
        du = ff + self.pid.step(e)
        return -du, du  # eq. 8 with v = 0

    def _halt(self, psi_mdeg: int) -> tuple[int, int]:
        """Within tolerance (or stopped, or given up): wheels to zero, then wait for rest."""
        self.halting = True
        self.error_mdeg = self.target_mdeg - psi_mdeg
        return 0, 0
