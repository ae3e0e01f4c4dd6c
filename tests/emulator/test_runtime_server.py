"""The EmulatorServer API: life cycle, misuse, hold/release, statistics."""

from __future__ import annotations

import os

import pytest

from firmware_emulator.config import EmulatorConfig
from firmware_emulator.runtime import EmulatorServer, FaultConfig, RuntimeConfigError
from firmware_emulator.runtime.errors import ServerStateError


def test_context_manager_serves_and_cleans_up(fake_device) -> None:
    # lockstep off: with it, an accelerated device with no host is held at t = 0
    with EmulatorServer(None, speedup="max", lockstep=False,
                        device_factory=lambda c: fake_device()) as srv:
        path = srv.address
        assert path is not None and os.path.exists(path)
        assert srv.wait_device_time(500, timeout=5)
        stats = srv.stats()
        assert stats["device_time_s"] >= 0.5 and stats["real_time_factor"] > 0
        assert set(stats) >= {"uart", "host_buffer", "lockstep", "link"}
    assert not srv.running and srv.error is None
    with pytest.raises(ServerStateError):
        srv.start()  # a server starts once


def test_start_twice_is_refused(make_server) -> None:
    srv = make_server(speedup=1.0, fake=True)
    with pytest.raises(ServerStateError):
        srv.start()


def test_messages_transport_cannot_be_served() -> None:
    with pytest.raises(RuntimeConfigError):
        EmulatorServer(EmulatorConfig(transport="messages"))


def test_hold_stops_the_clock_exactly_until_release(make_server) -> None:
    srv = make_server(speedup="max", fake=True, hold_at=1230, lockstep=False)
    assert srv.wait_held(timeout=5)
    assert srv.device.time_ms == 1230  # a period never runs past the hold
    srv.release()
    assert srv.wait_device_time(2000, timeout=5)


def test_an_accelerated_device_waits_at_t0_for_its_first_host_frame(make_server,
                                                                     make_host) -> None:
    srv = make_server(speedup="max")
    assert srv.wait_for(lambda: srv.blocked is not None, timeout=5)
    assert srv.device.time_ms == 0  # no stale frames pile up for a host that opens later
    host = make_host(srv.address)
    host.handshake()
    assert srv.wait_device_time(1000, timeout=10)  # then it runs, paced by the heartbeats


def test_bad_options_are_refused(fake_device) -> None:
    make = lambda c: fake_device()  # noqa: E731
    with pytest.raises(RuntimeConfigError):
        EmulatorServer(None, baud=10, device_factory=make)
    with pytest.raises(RuntimeConfigError):
        EmulatorServer(None, speedup="warp", device_factory=make)
    with pytest.raises(RuntimeConfigError):
        EmulatorServer(None, isr_interval_us=0, device_factory=make)
    with pytest.raises(RuntimeConfigError):
        EmulatorServer(None, faults=FaultConfig(drop=2.0), device_factory=make)
