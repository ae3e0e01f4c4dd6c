"""Lockstep over a real pty (SPEC section 7): an accelerated device never runs more than 100 ms
ahead of the host's echo, unless the host has been silent for 1 s of wall time."""

from __future__ import annotations

from firmware_emulator.runtime import Blocked
from protocol import Heartbeat


def test_device_waits_for_the_echo_then_runs_on_when_the_host_is_gone(make_server,
                                                                      make_host) -> None:
    server = make_server(speedup="max")
    host = make_host(server.address)
    host.handshake()
    assert host.wait_msg(Heartbeat, lambda m: m.time_ms >= 1000) is not None
    with host.wlock:  # no more automatic heartbeats: this one is the last
        host.heartbeats.clear()
    echo = host.seen_ms
    assert echo is not None
    mark = host.mark()
    host.heartbeat()
    assert server.wait_for(lambda: server.blocked is Blocked.LOCKSTEP
                           and server.device.host_echo_time_ms == echo, timeout=30)
    # Periods start at most 100 ms after the echo, so the clock ends at most 110 ms after it;
    # our own heartbeat, while on the line and until parsed, buys up to two periods more
    # (SPEC section 7, liveness), when its echo was no newer than the one the device held.
    assert server.device.time_ms <= echo + 130
    assert server.wait_for(lambda: server.device.time_ms >= echo + 2000, timeout=30)
    assert server.lockstep.stats.escapes >= 1  # 1 s of wall time without the host
    stalled = [m for m in host.msgs(Heartbeat, mark) if m.time_ms <= echo + 100]
    assert stalled and stalled[-1].time_ms >= echo  # it did not stop short either


def test_lockstep_is_off_in_real_time(make_server) -> None:
    assert not make_server(speedup=1.0).lockstep.enabled
    assert make_server(speedup=10.0).lockstep.enabled
