"""The served link over a real pty and real pyserial: handshake, pacing, FIFO overruns, faults.

Pacing is measured in device time (the time stamps the device puts in its frames, and the
counters it reports), never against the wall clock.
"""

from __future__ import annotations

import itertools
import math
import os
import stat

import pytest

import protocol as p
from firmware_emulator.runtime import EmulatorServer, FaultConfig, FaultDirection


def _wire_len(frame: object) -> int:
    return len(frame.encoded) + 1  # COBS bytes + the delimiter


@pytest.mark.parametrize("client_baud", [9600, 115200, 921600, 3_000_000])
def test_handshake_at_any_client_baud(make_server, make_host, client_baud: int) -> None:
    server: EmulatorServer = make_server(speedup=1.0)
    path = server.address
    assert path is not None and stat.S_ISCHR(os.stat(path).st_mode)
    host = make_host(path, baud=client_baud)
    info = host.handshake()
    assert info.proto_major == p.PROTOCOL_MAJOR
    assert info.schema_hash == p.SCHEMA_HASH
    # 1.1 (issue 14.2): at 1x the lockstep rule is off, so LOCKSTEP is not advertised
    assert not info.capabilities & p.Capability.LOCKSTEP
    assert host.wait_msg(p.Heartbeat, timeout=30) is not None
    assert not host.msgs(p.Hello)  # the slave is raw: nothing is echoed back
    # At most the frame the port was opened in the middle of is broken.
    assert host.dec.stats.errors <= 1


def test_device_to_host_is_paced_at_the_baud(make_server, make_host) -> None:
    """At 9600 baud the firmware's telemetry (about 7 kB/s) cannot all get out: the line moves
    960 bytes per second of device time and the firmware drops frames (tx_overflows).

    Lockstep is off: with the line saturated, frames wait about a second of device time in the
    firmware's TX buffer, more than the 100 ms lockstep window, so the host's echo could never
    catch up (the device would only creep on by the bytes-in-flight rule)."""
    server = make_server(baud=9600, speedup="max", lockstep=False)
    host = make_host(server.address)
    host.handshake()
    first = host.wait_msg(p.Heartbeat, lambda m: m.time_ms >= 2000, timeout=10)
    assert first is not None
    last = host.wait_msg(p.Heartbeat, lambda m: m.time_ms >= first.msg.time_ms + 10_000,
                         timeout=20)
    assert last is not None
    with host.cond:
        frames = host.frames[host.frames.index(first) + 1:host.frames.index(last) + 1]
    sent = sum(_wire_len(f) for f in frames)
    span_s = (last.msg.time_ms - first.msg.time_ms) / 1000
    # The two heartbeats wait for different times in the firmware's TX buffer (up to about a
    # second at this baud), hence 5 %; an unpaced pty would move 7 times as much.
    assert sent / span_s == pytest.approx(960, rel=0.05)
    status = host.wait_msg(p.DeviceStatus, lambda m: m.tx_overflows > 0, timeout=10)
    assert status is not None


def test_host_to_device_is_paced_at_the_baud(make_server, make_host) -> None:
    """The pty hands 4000 bytes over at once; the device receives 960 per device second.

    Telemetry at 10 Hz keeps the device's own output below the line rate, so lockstep stays on
    (the host's heartbeats wait behind the burst: the bytes-in-flight rule keeps it going)."""
    from firmware_emulator.config import EmulatorConfig

    server = make_server(EmulatorConfig(params={"telemetry_rate": 10}), baud=9600,
                         speedup="max")
    host = make_host(server.address)
    host.handshake()
    before = host.wait_msg(p.DeviceStatus, since=host.mark(), timeout=10)
    assert before is not None
    base = before.msg.bytes_rx
    mark = host.mark()
    host.write(bytes(4000))  # empty frames: counted as received bytes, otherwise ignored
    done = host.wait_msg(p.DeviceStatus, lambda m: m.bytes_rx >= base + 4000, since=mark,
                         timeout=20)
    assert done is not None
    inside = [m for m in host.msgs(p.DeviceStatus, mark) if base + 50 < m.bytes_rx < base + 3950]
    assert len(inside) >= 3
    for a, b in itertools.pairwise(inside):
        # never faster than the line: 960 bytes/s plus what one FIFO holds
        assert b.bytes_rx - a.bytes_rx <= 0.960 * (b.time_ms - a.time_ms) + 16
    rate = (inside[-1].bytes_rx - inside[0].bytes_rx) / (inside[-1].time_ms
                                                          - inside[0].time_ms) * 1000
    assert rate == pytest.approx(960, rel=0.02)


@pytest.mark.parametrize(("baud", "isr_us", "overruns"), [
    (115200, 100.0, False),  # the default: the ISR keeps up
    (115200, 10_000.0, True),  # a slow ISR: 115 bytes arrive per ISR run
    (3_000_000, 100.0, True),  # a fast line: 30 bytes per 100 us
])
def test_rx_fifo_overruns_are_counted(make_server, make_host, baud: int, isr_us: float,
                                      overruns: bool) -> None:
    server = make_server(baud=baud, isr_interval_us=isr_us, speedup="max")
    host = make_host(server.address, heartbeats=False)  # no heartbeats: frames may be cut
    # An accelerated device is held at t = 0 until a valid host frame (SPEC section 7): one
    # HELLO starts its clock (and, with no heartbeats, it runs free once the host counts as
    # gone), then the burst.
    hello = b"\x00" + p.FrameEncoder().encode(p.Hello(1, 1, 0, "pytest"))
    stats = server.engine.stats
    for i in range(0, len(hello), 8):  # in pieces a slow ISR's FIFO can hold
        host.write(hello[i:i + 8])
        n = min(i + 8, len(hello))
        assert server.wait_for(lambda n=n: stats.rx_delivered >= n, timeout=10)
    assert host.wait_msg(p.DeviceInfo, timeout=10) is not None
    assert stats.rx_overruns == 0
    burst = 2000
    host.write(bytes(burst))
    total = burst + len(hello)
    # Every byte handed over or lost: the UART model counts both at the end of a line run, so
    # (unlike the wire count, which it updates first) their sum is never read half-way.
    assert server.wait_for(lambda: stats.rx_delivered + stats.rx_overruns >= total,
                           timeout=10)
    lost = stats.rx_overruns
    assert (lost > 0) is overruns
    mark = host.mark()
    status = host.wait_msg(p.DeviceStatus, lambda m: m.uart_overruns == lost
                           and m.bytes_rx + lost >= total, since=mark, timeout=10)
    assert status is not None  # the device reports exactly what the UART model lost
    assert status.msg.bytes_rx + status.msg.uart_overruns == total


def test_fault_counts_over_the_pty(make_server, make_host) -> None:
    faults = FaultConfig(drop=0.01, direction=FaultDirection.TO_HOST, seed=4)
    server = make_server(speedup="max", faults=faults)
    host = make_host(server.address)
    host.handshake()
    assert host.wait_msg(p.Heartbeat, lambda m: m.time_ms >= 8000, timeout=20) is not None
    s = server.link.to_host.stats
    n, prob = s.bytes, 0.01
    assert abs(s.dropped - n * prob) <= 5 * math.sqrt(n * prob * (1 - prob))
    assert s.flipped == s.duplicated == 0
    assert server.link.to_device.stats.dropped == 0  # the other direction is clean
    errors = host.dec.stats.errors + host.dec.stats.seq_gaps
    assert errors > 0  # the host sees broken frames and sequence gaps


def _run_fixed_stream(make_server, make_host, seed: int) -> tuple:
    """Send one fixed byte stream through to-device faults; what did the firmware see?"""
    enc = p.FrameEncoder()
    stream = b"".join(enc.encode(p.Heartbeat(time_ms=i, echo_time_ms=0, state=0, flags=0))
                      for i in range(300))
    faults = FaultConfig(drop=0.02, flip=0.02, dup=0.02, seed=seed,
                         direction=FaultDirection.TO_DEVICE)
    server = make_server(speedup="max", faults=faults)
    host = make_host(server.address, heartbeats=False)
    host.write(stream)
    # every byte on the wire and none still in flight or in the FIFO: only then is the count
    # of bytes handed to the firmware final (a byte on the wire arrives a period later)
    assert server.wait_for(lambda: server.engine.stats.rx_wire_bytes >= len(stream)
                           and not server.engine.rx.pending, 10)
    delivered = server.engine.stats.rx_delivered
    mark = host.mark()
    st = host.wait_msg(p.DeviceStatus, lambda m: m.bytes_rx == delivered, since=mark, timeout=10)
    assert st is not None
    m = st.msg
    link = server.link.to_device.stats
    return (link.dropped, link.flipped, link.duplicated, m.bytes_rx, m.frames_rx, m.crc_errors,
            m.framing_errors, m.length_errors, m.seq_gaps)


@pytest.mark.slow
def test_fault_injection_is_deterministic_for_a_seed(make_server, make_host) -> None:
    a = _run_fixed_stream(make_server, make_host, seed=9)
    b = _run_fixed_stream(make_server, make_host, seed=9)
    c = _run_fixed_stream(make_server, make_host, seed=10)
    assert a == b
    assert a != c
    assert a[0] > 0 and a[1] > 0 and a[2] > 0 and a[5] > 0  # drops, flips, dups, CRC errors


def test_device_output_faults_are_deterministic_without_a_host(make_server) -> None:
    faults = FaultConfig(drop=0.05, flip=0.05, dup=0.05, seed=21)
    stats = []
    for _ in range(2):
        # lockstep off: with it, a device with no host is held at t = 0 (SPEC section 7)
        server = make_server(speedup="max", faults=faults, hold_at=3000, lockstep=False)
        assert server.wait_held(timeout=10)
        stats.append(server.link.to_host.stats.as_dict())
        server.release()
    assert stats[0] == stats[1]
    assert stats[0]["dropped"] > 0
