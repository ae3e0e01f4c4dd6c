"""Wall-clock pacing of the one simulated clock.

The device's clock (its ``tick``, 100 us each) is the only time base of the simulation; this
module only decides *when on the wall clock* the next servo period may run. Simulated time t
(seconds since the pacing origin) maps to wall time ``origin_wall + t / speedup``. ``max`` has no
mapping: periods run as fast as the host, the lockstep rule and the CPU allow.

Whenever the simulation was held back for a reason other than pacing (lockstep, a hold,
back-pressure from a slow host) or fell behind the wall clock (a slow CPU), the origin is moved
to "now" instead of racing to catch up, so bytes are never burst out to make up lost time.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

from .errors import RuntimeConfigError

TICK_US: int = 100
"""One simulation tick: the firmware's gyro sampling interval."""
TICKS_PER_PERIOD: int = 100
"""Ticks per servo period (10 ms)."""
PERIOD_US: int = TICK_US * TICKS_PER_PERIOD
PERIOD_MS: int = PERIOD_US // 1000

MAX_LAG_S: float = 0.25
"""How far (wall seconds) pacing may run behind before it gives up catching up and rebases.

Short scheduling hiccups (tens of ms on a loaded VM) are made up, so real time stays real time
over a long run; a longer stall is not, to avoid bursting out a backlog."""

Speedup = float | None
"""A speed-up factor (> 0; 1 = real time), or ``None`` for "as fast as possible" (``max``)."""


def parse_speedup(value: str | float | None) -> Speedup:
    """``"max"``/``None`` -> ``None``; else a positive finite factor. Raises RuntimeConfigError."""
    if value is None:
        return None
    if isinstance(value, str):
        if value.strip().lower() == "max":
            return None
        try:
            value = float(value)
        except ValueError:
            raise RuntimeConfigError(f"speed-up {value!r}: a number > 0 or 'max'") from None
    factor = float(value)
    if not math.isfinite(factor) or factor <= 0:
        raise RuntimeConfigError(f"speed-up {value!r}: a number > 0 or 'max'")
    return factor


def describe_speedup(speedup: Speedup) -> str:
    return "max" if speedup is None else f"{speedup:g}x"


class PaceClock:
    """Maps simulated seconds to wall-clock seconds for one speed-up setting."""

    def __init__(self, speedup: Speedup, *, now: Callable[[], float] = time.monotonic) -> None:
        self.speedup = speedup
        self._now = now
        self._origin_wall = now()
        self._origin_sim = 0.0
        self.rebases = 0

    @property
    def unpaced(self) -> bool:
        return self.speedup is None

    @property
    def accelerated(self) -> bool:
        """Faster than real time: the lockstep rule of SPEC section 7 applies."""
        return self.speedup is None or self.speedup > 1.0

    def now(self) -> float:
        return self._now()

    def wall_at(self, sim_s: float) -> float:
        """Wall time at which simulated time ``sim_s`` is due (``-inf`` when unpaced)."""
        if self.speedup is None:
            return -math.inf
        return self._origin_wall + (sim_s - self._origin_sim) / self.speedup

    def sim_at(self, wall: float) -> float:
        """Simulated time due at wall time ``wall`` (``inf`` when unpaced)."""
        if self.speedup is None:
            return math.inf
        return self._origin_sim + (wall - self._origin_wall) * self.speedup

    def rebase(self, sim_s: float, wall: float) -> None:
        """Make ``sim_s`` due at ``wall``: resume after a stall without a catch-up burst."""
        self._origin_sim = sim_s
        self._origin_wall = wall
        self.rebases += 1

    def catch_up(self, sim_s: float, wall: float, max_lag: float = MAX_LAG_S) -> None:
        """Rebase if the simulation is more than ``max_lag`` wall seconds behind."""
        if self.speedup is not None and wall - self.wall_at(sim_s) > max_lag:
            self.rebase(sim_s, wall)


class RealtimeFactorMeter:
    """Real-time factor: simulated seconds advanced per wall second, since the start."""

    def __init__(self, *, now: Callable[[], float] = time.monotonic) -> None:
        self._now = now
        self._start_wall = now()
        self.sim_s = 0.0

    def restart(self) -> None:
        self._start_wall = self._now()
        self.sim_s = 0.0

    def add(self, sim_s: float) -> None:
        self.sim_s += sim_s

    @property
    def wall_s(self) -> float:
        return self._now() - self._start_wall

    @property
    def factor(self) -> float:
        wall = self.wall_s
        return self.sim_s / wall if wall > 0 else 0.0
