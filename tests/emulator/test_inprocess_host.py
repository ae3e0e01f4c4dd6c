"""The in-process host drives the protocol's host session on the device's clock: the device's
bytes go through the session's decoder, the session's outbox to the device."""

from __future__ import annotations

import pytest

from firmware_emulator.config import EmulatorConfig
from firmware_emulator.device import Device
from firmware_emulator.errors import SimulationError
from firmware_emulator.simulate import InProcessHost
from protocol import (
    Ack,
    CmdCalibrate,
    CmdStop,
    CmdStraight,
    DeviceInfo,
    ResultCode,
)
from protocol.host import LinkState


def _host(transport: str = "wire", **kw: object) -> InProcessHost:
    return InProcessHost(Device(EmulatorConfig(seed=5, transport=transport)), **kw)


def test_the_handshake_runs_in_the_session_and_starts_its_heartbeats() -> None:
    host = _host(heartbeats=False)
    info = host.handshake()
    session = host.session
    assert isinstance(info, DeviceInfo) and session.device_info == info
    assert session.state == LinkState.CONNECTED
    assert host.heartbeats and not session.handshaking
    # the device's answer came as bytes through the session's decoder
    assert session.stats.rx.frames >= 1 and session.stats.rx_by_type["DEVICE_INFO"] == 1
    assert session.stats.tx_by_type["HELLO"] == 1
    host.run(100)  # 1 s of device time
    assert 10 <= session.stats.tx_by_type["HEARTBEAT"] <= 11
    assert session.state == LinkState.CONNECTED and session.stats.link_lost_events == 0


def test_heartbeats_every_100_ms_of_device_time_from_the_first_step_or_none() -> None:
    host = _host()
    host.run(100)
    # at 0, 100, ..., 1000 ms: the last queued at the end of the 100th period, for the next
    assert host.session.stats.tx_by_type["HEARTBEAT"] == 11
    assert not host.device.firmware.failsafe
    quiet = _host(heartbeats=False)
    quiet.run(100)
    assert quiet.session.stats.tx_by_type["HEARTBEAT"] == 0


def test_commands_take_the_session_ids_and_end_in_its_final_ack() -> None:
    host = _host()
    host.handshake()
    assert host.command(CmdStop) == 1 and host.next_request_id() == 2
    rid = host.command(CmdCalibrate, duration_ms=300)
    assert rid == 3
    ack, result = host.run_until_final(rid, 200)
    assert ack.result == ResultCode.COMPLETED and result is None
    rid = host.submit(CmdStraight.from_si(request_id=0, distance=0.2, speed=0.2))
    ack, result = host.run_until_final(rid, 1000)
    assert ack.result == ResultCode.COMPLETED and ack.request_id == rid
    assert result is not None and result.request_id == rid and 195 <= result.distance_mm <= 210
    assert host.session.stats.retransmits == 0
    with pytest.raises(SimulationError, match="not submitted"):
        host.run_until_final(99, 10)


def test_a_command_out_of_the_table_range_goes_untracked_for_the_device_to_refuse() -> None:
    host = _host()
    host.handshake()
    rid = host.command(CmdStraight, distance_mm=100, speed_mm_s=60_000)
    acks = [m for m in host.step() if isinstance(m, Ack) and m.request_id == rid]
    assert [a.result for a in acks] == [ResultCode.INVALID_ARGUMENT]
    assert host.next_request_id() == rid + 1  # the same sequence


def test_the_messages_transport_gives_the_same_run_as_the_wire() -> None:
    def run(transport: str) -> tuple[object, ...]:
        host = _host(transport)
        host.handshake()
        host.run_until_final(host.command(CmdCalibrate, duration_ms=500), 200)
        rid = host.command(CmdStraight, distance_mm=300, speed_mm_s=300)
        _, result = host.run_until_final(rid, 1000)
        return result, host.device.truth, host.device.tick

    assert run("messages") == run("wire")


def test_a_1_0_device_answers_the_handshake_with_a_warning() -> None:
    host = InProcessHost(Device(EmulatorConfig(seed=5, protocol_minor=0)))
    info = host.handshake()
    assert info.proto_minor == 0
    assert host.session.warnings and "1.0" in host.session.warnings[0]
