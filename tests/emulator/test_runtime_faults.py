"""Seeded link faults: counts, determinism, chunking independence, delay, cuts."""

from __future__ import annotations

import math

import numpy as np
import pytest

from firmware_emulator.runtime.errors import RuntimeConfigError
from firmware_emulator.runtime.faults import FaultConfig, FaultDirection, FaultyLine
from firmware_emulator.runtime.uart import U_PER_BYTE, LineTiming

TIMING = LineTiming(115200)


def _stream(n: int, seed: int = 7) -> tuple[list[int], bytes]:
    data = np.random.default_rng(seed).integers(0, 256, n, dtype=np.uint8).tobytes()
    return [U_PER_BYTE * (i + 1) for i in range(n)], data


def _link(**kw: object) -> FaultyLine:
    return FaultyLine(FaultConfig(**kw), u_per_s=TIMING.u_per_s)


def _within(count: int, n: int, p: float, sigmas: float = 5.0) -> bool:
    return abs(count - n * p) <= sigmas * math.sqrt(n * p * (1 - p)) + 1


@pytest.mark.parametrize("kw", [
    {"drop": -0.1}, {"flip": 1.5}, {"dup": float("nan")}, {"delay_ms": -1.0},
    {"direction": "sideways"}, {"cut_at_s": -1.0}, {"cut_at_s": 1.0, "cut_for_s": 0.0},
    {"cut_for_s": 1.0},
])
def test_bad_fault_config_is_refused(kw: dict) -> None:
    with pytest.raises(RuntimeConfigError):
        FaultConfig(**kw)


def test_no_faults_pass_everything_untouched() -> None:
    ch = _link().to_device
    times, data = _stream(1000)
    t, d = ch.apply(times, data)
    assert d == data and list(t) == times
    assert ch.stats.bytes == 1000 and ch.stats.dropped == 0


def test_fault_counts_match_the_probabilities() -> None:
    ch = _link(drop=0.02, flip=0.03, dup=0.01, seed=3).to_host
    times, data = _stream(20000)
    t, d = ch.apply(times, data)
    s = ch.stats
    assert _within(s.dropped, 20000, 0.02)
    kept = 20000 - s.dropped
    assert _within(s.flipped, kept, 0.03)
    assert _within(s.duplicated, kept, 0.01)
    assert len(d) == len(t) == kept + s.duplicated
    assert list(t) == sorted(t)  # order on the line is kept


def test_a_flip_changes_exactly_one_bit() -> None:
    ch = _link(flip=1.0, seed=1).to_device
    times, data = _stream(500)
    _, d = ch.apply(times, data)
    assert all(bin(a ^ b).count("1") == 1 for a, b in zip(data, d, strict=True))


def test_faults_are_deterministic_for_a_seed_and_independent_of_chunking() -> None:
    times, data = _stream(5000)
    whole = _link(drop=0.05, flip=0.05, dup=0.05, seed=11).to_device
    ref = whole.apply(times, data)
    pieces = _link(drop=0.05, flip=0.05, dup=0.05, seed=11).to_device
    rng = np.random.default_rng(0)
    out_t: list[int] = []
    out_d = b""
    i = 0
    while i < len(data):
        n = int(rng.integers(1, 200))
        t, d = pieces.apply(times[i:i + n], data[i:i + n])
        out_t += list(t)
        out_d += d
        i += n
    assert (out_t, out_d) == (list(ref[0]), ref[1])
    assert pieces.stats == whole.stats
    other = _link(drop=0.05, flip=0.05, dup=0.05, seed=12).to_device.apply(times, data)
    assert other[1] != ref[1]


def test_directions_have_independent_streams() -> None:
    times, data = _stream(3000)
    a = _link(drop=0.1, seed=5)
    b = _link(drop=0.1, seed=5)
    b.to_host.apply(times, data)  # traffic the other way must not shift to_device's faults
    assert a.to_device.apply(times, data) == b.to_device.apply(times, data)


def test_direction_option_limits_the_faults() -> None:
    link = _link(drop=1.0, direction=FaultDirection.TO_HOST)
    times, data = _stream(100)
    assert link.to_device.apply(times, data)[1] == data
    assert link.to_host.apply(times, data)[1] == b""


def test_delay_adds_fixed_latency_in_device_time() -> None:
    ch = _link(delay_ms=25.0).to_device
    times, data = _stream(100)
    t, d = ch.apply(times, data)
    assert d == data
    assert [b - a for a, b in zip(times, t, strict=True)] == [25 * TIMING.u_per_s // 1000] * 100
    assert ch.stats.delayed == 100


def test_scheduled_cut_loses_bytes_in_the_window_both_ways() -> None:
    link = _link(cut_at_s=0.01, cut_for_s=0.02)
    n = 500  # 43 ms of line time at 115200
    times, data = _stream(n)
    for ch in (link.to_device, link.to_host):
        t, _ = ch.apply(times, data)
        lo, hi = 0.01 * TIMING.u_per_s, 0.03 * TIMING.u_per_s
        assert all(x < lo or x >= hi for x in t)
        assert ch.stats.cut == sum(1 for x in times if lo <= x < hi)


def test_manual_cut_and_toggle() -> None:
    link = _link()
    times, data = _stream(10)
    link.cut(True)
    assert link.is_cut
    assert link.to_device.apply(times, data)[1] == b""
    assert link.to_host.apply(times, data)[1] == b""
    assert link.toggle_cut() is False
    assert not link.is_cut
    assert link.to_device.apply(times, data)[1] == data
    assert link.counters().to_device["cut"] == 10


def test_is_cut_follows_the_device_clock() -> None:
    now = [0]
    link = FaultyLine(FaultConfig(cut_at_s=1.0, cut_for_s=0.5), u_per_s=TIMING.u_per_s,
                now_u=lambda: now[0])
    assert not link.is_cut
    now[0] = TIMING.from_s(1.2)
    assert link.is_cut
    now[0] = TIMING.from_s(1.5)
    assert not link.is_cut
