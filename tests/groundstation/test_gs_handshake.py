"""SPEC §6: each handshake failure has its own error; real ptys and pyserial throughout."""

from __future__ import annotations

import time

import pytest
from gs_fakedevice import FakeDevice, PtyPort, device_info

from groundstation.errors import NoAnswer, PortError, SchemaMismatch, VersionMismatch
from groundstation.link import Link, LinkState, SerialTransport
from groundstation.link.handshake import HELLO_BUDGET_S
from protocol import PROTOCOL_MINOR, SCHEMA_HASH, Hello
from protocol.host.handshake import _DeviceRate


def test_handshake_succeeds_and_starts_heartbeats(pty_device: FakeDevice) -> None:
    link = Link(SerialTransport(pty_device.port.path))
    try:
        info = link.open()
        assert info is not None and info.firmware_name == "fake-fw"
        assert link.state == LinkState.CONNECTED
        assert pty_device.hellos >= 1  # a second one if the answer took over 250 ms
        hello = pty_device.received[0].msg
        assert isinstance(hello, Hello) and hello.schema_hash == SCHEMA_HASH
        # heartbeats follow: wait for two on the device side
        assert link.wait_for(lambda: link.heartbeat.sent >= 2, 2.0)
    finally:
        link.close()
    assert link.state == LinkState.CLOSED


def test_no_answer_on_a_silent_pty_names_the_port() -> None:
    port = PtyPort()  # nobody reads or writes the master end
    # the budget, 10 s by default (issue 13.15), cut to 1 s here: four HELLOs 250 ms apart
    assert HELLO_BUDGET_S == 10.0
    link = Link(SerialTransport(port.path), handshake_budget_s=1.0)
    try:
        t0 = time.monotonic()
        with pytest.raises(NoAnswer) as info:
            link.open()
        elapsed = time.monotonic() - t0
    finally:
        port.close()
    err = info.value
    assert err.port == port.path and err.attempts == 4
    assert str(err).startswith(f"{port.path}: no answer to 4 HELLOs (nothing received)")
    assert 0.9 < elapsed < 6.0  # four HELLOs, 250 ms apart (and closing the link's threads)
    assert link.state == LinkState.CLOSED


def test_no_answer_from_a_device_slower_than_real_time_says_so() -> None:
    rate = _DeviceRate()
    rate.sample(0.0, 1000)
    rate.sample(10.0, 1010)  # 10 ms of device time in 10 s: --speedup 0.001
    err = NoAnswer("/dev/x", 40, 500, 3, device_rate=rate.rate(), frames_per_s=0.3)
    assert "runs slower than real time" in str(err) and "0.001 s per second" in str(err)
    err = NoAnswer("/dev/x", 40, 500, 3, frames_per_s=0.3)  # one device time seen: by rate
    assert "may run slower than real time" in str(err)
    assert "slower" not in str(NoAnswer("/dev/x", 40, 5000, 900, frames_per_s=90.0))


def test_major_version_mismatch_names_the_device_version() -> None:
    info = device_info(proto_major=2, fw_major=2, fw_minor=3, fw_patch=4,
                       firmware_name="future-fw")
    with FakeDevice(PtyPort(), info=info, frame_version=2) as dev:
        link = Link(SerialTransport(dev.port.path))
        with pytest.raises(VersionMismatch) as exc:
            link.open()
    err = exc.value
    assert err.device_major == 2 and err.ours == 1
    assert err.info is not None and err.info.firmware_name == "future-fw"
    assert "future-fw 2.3.4 speaks protocol 2.x" in str(err)
    assert "version mismatch" in str(err)


def test_schema_mismatch_at_same_minor_is_refused() -> None:
    info = device_info(schema_hash=SCHEMA_HASH ^ 0xDEADBEEF)
    with FakeDevice(PtyPort(), info=info) as dev:
        link = Link(SerialTransport(dev.port.path))
        with pytest.raises(SchemaMismatch) as exc:
            link.open()
    assert exc.value.device_hash == SCHEMA_HASH ^ 0xDEADBEEF
    assert "schema mismatch" in str(exc.value)
    assert not isinstance(exc.value, VersionMismatch)


def test_schema_difference_at_newer_minor_only_warns() -> None:
    info = device_info(schema_hash=SCHEMA_HASH ^ 1, proto_minor=PROTOCOL_MINOR + 1)
    with FakeDevice(PtyPort(), info=info) as dev:
        link = Link(SerialTransport(dev.port.path))
        try:
            link.open()
            assert link.state == LinkState.CONNECTED
            assert link.warnings and "differs from ours" in link.warnings[0]
            assert any(e.code == "SCHEMA" for e in link.store.events)
        finally:
            link.close()


def test_missing_port_is_a_port_error_not_a_handshake_error() -> None:
    link = Link(SerialTransport("/dev/ttyUSB_missing_9"))
    with pytest.raises(PortError) as exc:
        link.open()
    assert str(exc.value) == "/dev/ttyUSB_missing_9: No such file or directory"
    assert link.state == LinkState.CLOSED


def test_talking_device_without_device_info_is_reported_as_such() -> None:
    class Mute(FakeDevice):
        def _handle(self, frame):
            if not isinstance(frame.msg, Hello):
                super()._handle(frame)

    with Mute(PtyPort()) as dev:
        # a 1 s budget: the default 10 s only made the test wait for the same verdict
        link = Link(SerialTransport(dev.port.path), handshake_interval_s=0.1,
                    handshake_budget_s=1.0)
        with pytest.raises(NoAnswer) as exc:
            link.open()
    assert exc.value.frames_seen > 0
    assert "valid frames received but no DEVICE_INFO" in str(exc.value)


def test_tail_of_a_frame_at_open_is_not_counted_as_a_line_error() -> None:
    # the port opened while the device was half-way through a frame
    with FakeDevice(PtyPort(), preamble=b"\x07\x41\x42\x43\x00", wait_for_hello=True) as dev:
        link = Link(SerialTransport(dev.port.path))
        try:
            link.open()
            assert link.startup_fragments == 1
            assert link.stats.rx.errors == 0
            dev.port.write(b"\x03\x99\x98\x00")  # later garbage is a real error
            assert link.wait_for(lambda: link.stats.rx.errors == 1, 2.0)
        finally:
            link.close()
