"""Wall-clock pacing and the lockstep rule (SPEC section 7), with a fake wall clock."""

from __future__ import annotations

import math

import pytest

from firmware_emulator.runtime.clock import PaceClock, RealtimeFactorMeter, parse_speedup
from firmware_emulator.runtime.errors import RuntimeConfigError
from firmware_emulator.runtime.lockstep import Lockstep


class FakeWall:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


@pytest.mark.parametrize(("text", "value"), [("1", 1.0), ("10", 10.0), ("0.5", 0.5),
                                             ("max", None), ("MAX", None), (20, 20.0)])
def test_parse_speedup(text: object, value: float | None) -> None:
    assert parse_speedup(text) == value


@pytest.mark.parametrize("bad", ["0", "-2", "fast", "inf", "nan", 0.0])
def test_bad_speedup(bad: object) -> None:
    with pytest.raises(RuntimeConfigError):
        parse_speedup(bad)


def test_sim_time_maps_to_wall_time_over_speedup() -> None:
    wall = FakeWall()
    c = PaceClock(10.0, now=wall)
    assert c.wall_at(0.0) == 100.0
    assert c.wall_at(1.0) == pytest.approx(100.1)  # one device second = 0.1 s at 10x
    assert c.sim_at(100.5) == pytest.approx(5.0)
    assert c.accelerated and not c.unpaced
    assert not PaceClock(1.0, now=wall).accelerated


def test_max_mode_is_unpaced() -> None:
    c = PaceClock(None, now=FakeWall())
    assert c.unpaced and c.accelerated
    assert c.wall_at(1e6) == -math.inf
    assert c.sim_at(0.0) == math.inf


def test_rebase_and_catch_up() -> None:
    wall = FakeWall()
    c = PaceClock(1.0, now=wall)
    c.rebase(2.0, 200.0)
    assert c.wall_at(3.0) == pytest.approx(201.0)
    c.catch_up(3.0, 201.1)  # a short hiccup is made up
    assert c.wall_at(3.0) == pytest.approx(201.0)
    c.catch_up(3.0, 202.0)  # a long stall is not: no burst
    assert c.wall_at(3.0) == pytest.approx(202.0)


def test_rate_meter() -> None:
    wall = FakeWall()
    m = RealtimeFactorMeter(now=wall)
    m.add(5.0)
    wall.t += 0.5
    assert m.factor == pytest.approx(10.0)


def _alive(lock: Lockstep, wall: FakeWall, device_ms: int = 0) -> None:
    lock.note_host_frame(wall(), device_ms)


def test_lockstep_holds_the_clock_within_100_ms_of_the_echo() -> None:
    wall = FakeWall()
    lock = Lockstep(enabled=True)
    _alive(lock, wall)
    # A period may start at most 100 ms after the echo: frames it sends carry <= echo + 100.
    assert not lock.blocks(wall(), 1100, 1000, False)
    assert lock.blocks(wall(), 1110, 1000, False)
    assert lock.stats.stalls == 1
    assert not lock.blocks(wall(), 1110, 1050, False)  # a newer echo releases it


def test_lockstep_lets_pending_host_bytes_be_parsed() -> None:
    wall = FakeWall()
    lock = Lockstep(enabled=True)
    _alive(lock, wall)
    assert lock.blocks(wall(), 5000, 1000, False)
    assert not lock.blocks(wall(), 5000, 1000, True)


def test_lockstep_lets_the_device_run_when_the_host_is_gone() -> None:
    wall = FakeWall()
    lock = Lockstep(enabled=True)
    _alive(lock, wall)
    assert lock.blocks(wall(), 5000, 1000, False)
    wall.t += 0.999
    assert lock.blocks(wall(), 5000, 1000, False)
    assert lock.host_gone_at() == pytest.approx(101.0)
    wall.t += 0.002  # 1 s of wall time without a valid host frame
    assert not lock.blocks(wall(), 5000, 1000, False)
    assert lock.stats.escapes == 1


def test_lockstep_without_any_host_or_echo() -> None:
    wall = FakeWall()
    lock = Lockstep(enabled=True)
    # 1.1 (issue 14.6): before the first valid host frame the device is held at t = 0 ...
    assert lock.blocks(wall(), 0, None, False)
    assert lock.holding
    # ... even with bytes in flight: the server takes them in at the held instant instead
    assert lock.blocks(wall(), 0, None, True)
    assert lock.stats.stalls == 0 and lock.stats.escapes == 0
    _alive(lock, wall, device_ms=2000)  # HELLO arrived at 2000 ms, no HEARTBEAT yet
    assert not lock.holding
    assert not lock.blocks(wall(), 2100, None, False)
    assert lock.blocks(wall(), 2110, None, False)


def test_lockstep_compares_modulo_2_32() -> None:
    wall = FakeWall()
    lock = Lockstep(enabled=True)
    _alive(lock, wall)
    echo = 0xFFFFFFF0  # the wire carries time_ms modulo 2^32
    assert not lock.blocks(wall(), (1 << 32) + 50, echo, False)
    assert lock.blocks(wall(), (1 << 32) + 200, echo, False)


def test_a_host_that_has_gone_does_not_hold_the_device_again() -> None:
    wall = FakeWall()
    lock = Lockstep(enabled=True)
    _alive(lock, wall, device_ms=0)
    lock.forget_host()  # the client closed: the device runs on, so its failsafe can trigger
    assert not lock.blocks(wall(), 10**6, None, False)


def test_lockstep_disabled_never_blocks() -> None:
    wall = FakeWall()
    lock = Lockstep(enabled=False)
    _alive(lock, wall)
    assert not lock.blocks(wall(), 10**6, 0, False)
