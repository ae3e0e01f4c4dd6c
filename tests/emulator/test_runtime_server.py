"""The EmulatorServer API: life cycle, misuse, hold/release, statistics."""

from __future__ import annotations

import os
import select

import pytest

import protocol as p
from firmware_emulator.config import EmulatorConfig
from firmware_emulator.runtime import EmulatorServer, FaultConfig, RuntimeConfigError
from firmware_emulator.runtime.errors import ServerStateError
from firmware_emulator.runtime.pty_port import PtyPort
from firmware_emulator.runtime.server import Blocked


def test_context_manager_serves_and_cleans_up(fake_device) -> None:
    # lockstep off: with it, an accelerated device with no host is held at t = 0
    with EmulatorServer(None, speedup="max", lockstep=False,
                        device_factory=lambda c: fake_device()) as srv:
        path = srv.address
        assert path is not None and os.path.exists(path)
        assert srv.wait_device_time(500, timeout=30)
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
    assert srv.wait_held(timeout=30)
    assert srv.device.time_ms == 1230  # a period never runs past the hold
    srv.release()
    assert srv.wait_device_time(2000, timeout=30)


def test_an_accelerated_device_waits_at_t0_for_its_first_host_frame(make_server,
                                                                     make_host) -> None:
    srv = make_server(speedup="max")
    assert srv.wait_for(lambda: srv.blocked is not None, timeout=30)
    assert srv.device.time_ms == 0  # no stale frames pile up for a host that opens later
    host = make_host(srv.address)
    host.handshake()
    assert srv.wait_device_time(1000, timeout=10)  # then it runs, paced by the heartbeats


def _out_frames(srv: EmulatorServer) -> list:
    out = srv.engine.out
    out.promote(None)
    data = bytes(out.ready)
    out.consume(len(data))
    return [f for f in p.StreamDecoder().feed(data) if isinstance(f, p.Frame)]


@pytest.mark.parametrize("firmware", ["model", "native"])
@pytest.mark.parametrize("isr_us", [100.0, 10_000.0])
def test_a_hello_in_pieces_releases_the_hold_at_t0(firmware: str, isr_us: float) -> None:
    """In memory, no port: the pieces reach the held device at t = 0 without running a period
    (SPEC section 7: its clock does not run), and the HELLO they complete starts the clock.
    (A HELLO that trickled in used to creep the clock on, or never got in at all.)"""
    srv = EmulatorServer(EmulatorConfig(seed=0, firmware=firmware), speedup="max",
                         isr_interval_us=isr_us)
    hello = b"\x00" + p.FrameEncoder().encode(p.Hello(p.PROTOCOL_MAJOR, p.PROTOCOL_MINOR,
                                                      p.SCHEMA_HASH, "pytest"))
    assert srv.advance() is Blocked.LOCKSTEP and srv.lockstep.holding
    for i in range(0, len(hello), 8):  # pieces a slow ISR's FIFO holds
        assert srv.lockstep.holding
        srv.engine.feed_host(hello[i:i + 8])
        assert srv.advance() is None  # taken in, at the held instant
        assert srv.device.time_ms == 0 and srv.engine.periods == 0
    stats = srv.engine.stats
    assert (stats.rx_delivered, stats.rx_overruns, stats.tx_wire_bytes) == (len(hello), 0, 0)
    assert not srv.lockstep.holding  # the HELLO is in: the clock may start
    assert srv.advance() is None
    assert srv.device.time_ms == 10  # one period ran: the first, which parsed the HELLO
    for _ in range(4):  # the line takes 115 bytes a period: let the answer out
        assert srv.advance() is None
    infos = [f for f in _out_frames(srv) if isinstance(f.msg, p.DeviceInfo)]
    assert len(infos) == 1 and infos[0].msg.capabilities & p.Capability.LOCKSTEP


def test_a_held_device_takes_in_a_burst_only_up_to_its_first_valid_frame() -> None:
    """What follows the frame that starts the clock stays on the line, paced from t = 0, so
    the firmware never gets more at one instant than the port happened to read."""
    srv = EmulatorServer(EmulatorConfig(seed=0), speedup="max")
    enc = p.FrameEncoder()
    bad = bytearray(enc.encode(p.Heartbeat(time_ms=1, echo_time_ms=0, state=0, flags=0)))
    bad[2] ^= 0x10  # a CRC error: not a valid frame, it does not start the clock
    head = bytes(bad) + enc.encode(p.Hello(p.PROTOCOL_MAJOR, p.PROTOCOL_MINOR, p.SCHEMA_HASH, "t"))
    tail = b"".join(enc.encode(p.Heartbeat(time_ms=i, echo_time_ms=0, state=0, flags=0))
                    for i in range(100))
    srv.engine.feed_host(head + tail)
    assert srv.advance() is None
    assert srv.engine.stats.rx_delivered == len(head) and srv.device.time_ms == 0
    assert not srv.lockstep.holding and srv.engine.bytes_in_flight
    while srv.engine.bytes_in_flight:
        assert srv.advance() is None
    wire_ms = len(tail) * 10 * 1000 / 115200  # one byte time apart from t = 0 on
    assert wire_ms <= srv.device.time_ms <= wire_ms + 20


def test_a_held_device_loses_what_overruns_its_fifo() -> None:
    """The hold stops the clock, not the UART: a slow ISR still loses a HELLO sent at once."""
    srv = EmulatorServer(EmulatorConfig(seed=0), speedup="max", isr_interval_us=10_000.0)
    hello = p.FrameEncoder().encode(p.Hello(p.PROTOCOL_MAJOR, p.PROTOCOL_MINOR, p.SCHEMA_HASH,
                                            "pytest"))
    srv.engine.feed_host(hello)
    assert srv.advance() is None
    assert srv.engine.stats.rx_overruns == len(hello) - 16
    assert srv.lockstep.holding and srv.advance() is Blocked.LOCKSTEP
    assert srv.device.time_ms == 0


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


def test_the_pty_port_reads_what_the_client_wrote_and_nothing_else() -> None:
    port = PtyPort()
    client = os.open(port.address, os.O_RDWR | os.O_NOCTTY)
    try:
        assert port.read(64) == b""
        os.write(client, b"abc")
        fd = port.data_fileno()
        assert fd is not None
        assert select.select([fd], [], [], 5.0)[0]  # the tty layer hands the bytes over
        assert port.read(64) == b"abc"
        assert port.read(64) == b""
    finally:
        os.close(client)
        port.close()
