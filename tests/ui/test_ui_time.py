"""Clocks and time axes: the replay clock, device-time unwrapping, bounded history."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from ui_support import FakeClock

from groundstation.recording.clock import SPEEDS, ReplayClock
from groundstation.store import DeviceClock
from groundstation.ui.series import GrowingColumns


def test_replay_clock_runs_at_its_speed_and_stops_at_the_end() -> None:
    wall = FakeClock()
    c = ReplayClock(10.0, 20.0, clock=wall)
    assert c.paused and c.position == 10.0
    c.play()
    wall.advance(2.0)
    assert c.position == pytest.approx(12.0)
    c.set_speed(0.1)
    wall.advance(5.0)
    assert c.position == pytest.approx(12.5)  # no jump when the speed changes
    c.set_speed(10.0)
    wall.advance(100.0)
    assert c.position == 20.0 and c.at_end
    c.play()  # from the end: restart
    assert c.position == 10.0


def test_replay_clock_pause_seek_and_speed_steps() -> None:
    wall = FakeClock()
    c = ReplayClock(0.0, 60.0, clock=wall)
    c.play()
    wall.advance(3.0)
    c.pause()
    wall.advance(50.0)
    assert c.position == pytest.approx(3.0)
    c.seek(42.0)
    assert c.position == 42.0
    c.seek(99.0)
    assert c.position == 60.0
    c.set_speed(1.0)
    assert [c.faster() for _ in range(4)] == [2.0, 5.0, 10.0, 10.0]
    assert [c.slower() for _ in range(7)] == [5.0, 2.0, 1.0, 0.5, 0.25, 0.1, 0.1]
    assert SPEEDS[0] == 0.1 and SPEEDS[-1] == 10.0


def test_device_clock_unwraps_u32_and_survives_a_reboot() -> None:
    clock = DeviceClock()
    wrap = (1 << 32) - 20
    t = [clock.at(wrap), clock.at(wrap + 10), clock.at((wrap + 20) & 0xFFFFFFFF), clock.at(5)]
    assert all(b > a for a, b in itertools.pairwise(t))
    assert t[2] - t[1] == pytest.approx(0.010)
    before = clock.at(60_000)
    after = [clock.at(100), clock.at(110)]  # a reboot: back near zero
    assert after[0] == pytest.approx(before + 0.010, abs=1e-9)  # the rule: 10 ms on
    assert after[1] - after[0] == pytest.approx(0.01, abs=1e-9) and clock.reboots == 1


def test_growing_columns_keep_the_newest_rows() -> None:
    g = GrowingColumns(["a"], capacity=100)
    for start in range(0, 1000, 30):
        t = np.arange(start, start + 30, dtype=float)
        g.append(t, {"a": t * 2})
    view = g.view()
    assert 100 <= len(view) <= 200
    assert view.t[-1] == 1019.0 and np.all(view["a"] == view.t * 2)
    assert np.all(np.diff(view.t) == 1.0)
