"""Periodic output (SPEC section 10), the handshake and the link counters, bytes in and out."""

from __future__ import annotations

import itertools

import device_session

import protocol as p
from firmware_emulator.config import EmulatorConfig
from firmware_emulator.device import Device
from firmware_emulator.errors import DeviceError
from firmware_emulator.firmware import DEFAULT_CAPABILITIES
from firmware_emulator.simulate import InProcessHost
from protocol.codec import encode_payload


def periods_of(cls: type[p.Message], host: InProcessHost, n: int) -> list[int]:
    """Servo-period indices (since the first) in which a message of ``cls`` was sent."""
    out = []
    for k in range(n):
        if any(isinstance(m, cls) for m in host.step()):
            out.append(k)
    return out


def session(**params: int) -> tuple[Device, InProcessHost]:
    return device_session.session(params=params)


def test_telemetry_every_kth_period_and_sim_truth_every_2kth() -> None:
    _dev, host = session()
    assert periods_of(p.Telemetry, host, 20) == list(range(20))
    _dev, host = session(telemetry_rate=25)
    tele = periods_of(p.Telemetry, host, 40)
    assert len(tele) == 10 and all(b - a == 4 for a, b in itertools.pairwise(tele))
    _dev, host = session(telemetry_rate=25)
    truth = periods_of(p.SimTruth, host, 40)
    assert len(truth) == 5 and all(b - a == 8 for a, b in itertools.pairwise(truth))
    _dev, host = session(telemetry_rate=0)
    assert periods_of(p.Telemetry, host, 50) == [] and periods_of(p.Heartbeat, host, 50)


def test_telemetry_fields_follow_the_move() -> None:
    _dev, host = session(gyro_enabled=0)
    host.command(p.CmdStraight, distance_mm=1000, speed_mm_s=300)
    msgs = host.run(150)
    tele = [m for m in msgs if isinstance(m, p.Telemetry)]
    last = tele[-1]
    assert last.state == p.MoveState.STRAIGHT and last.flags & 0x20  # MOVING
    assert last.cmd_left_mm_s == last.cmd_right_mm_s or abs(
        last.cmd_left_mm_s - last.cmd_right_mm_s) < 5
    assert 250 < last.meas_left_mm_s < 320 and 200 < last.x_mm < 600
    assert [t.time_ms for t in tele] == sorted(t.time_ms for t in tele)


def test_heartbeat_at_10hz_echoes_the_host_clock() -> None:
    dev, host = session()
    host.heartbeats = False
    host.send(p.Heartbeat(123_456, 7, 0, 0))
    beats = []
    for _ in range(30):
        beats += [m for m in host.step() if isinstance(m, p.Heartbeat)]
    assert len(beats) == 3
    assert all(b.echo_time_ms == 123_456 for b in beats)
    assert [b.time_ms % 100 for b in beats] == [0, 0, 0]
    assert dev.host_echo_time_ms == 7


def test_device_status_every_second_and_on_a_state_change() -> None:
    _dev, host = session(gyro_enabled=0)
    status = periods_of(p.DeviceStatus, host, 250)
    assert all(b - a == 100 for a, b in itertools.pairwise(status))
    host.command(p.CmdStraight, distance_mm=500, speed_mm_s=200)
    got = periods_of(p.DeviceStatus, host, 11)
    assert got and got[0] <= 10  # the change to STRAIGHT is reported within 100 ms


# ---- bytes in, bytes out ----------------------------------------------------------------------


def wire_session(**cfg: object) -> tuple[Device, p.FrameEncoder, p.StreamDecoder]:
    dev = Device(EmulatorConfig(**cfg))
    return dev, p.FrameEncoder(), p.StreamDecoder()


def frames(dev: Device, dec: p.StreamDecoder) -> list[p.Frame]:
    return [f for f in dec.feed(dev.take_tx(1 << 20)) if isinstance(f, p.Frame)]


def test_hello_bytes_get_device_info_within_one_period() -> None:
    dev, enc, dec = wire_session()
    dev.receive(b"\x00" + enc.encode(p.Hello(1, 0, p.SCHEMA_HASH, "pytest")))
    dev.advance()
    got = [f.msg for f in frames(dev, dec)]
    info = next(m for m in got if isinstance(m, p.DeviceInfo))
    assert info.proto_major == p.PROTOCOL_MAJOR and info.schema_hash == p.SCHEMA_HASH
    assert info.capabilities == DEFAULT_CAPABILITIES
    for cap in (p.Capability.GYRO, p.Capability.ENCODERS, p.Capability.POLYGON_CLOSURE,
                p.Capability.SIM_TRUTH, p.Capability.FAULT_INJECTION):
        assert info.capabilities & cap
    # 1.1: LOCKSTEP only where the rule is in force (the runtime adds it when accelerated)
    assert not info.capabilities & p.Capability.LOCKSTEP
    assert info.servo_period_us == 10_000
    assert any(isinstance(m, p.Event) and m.code == p.EventCode.HANDSHAKE for m in got)


def test_hello_in_another_major_version_is_answered_anyway() -> None:
    dev, _enc, dec = wire_session(firmware="model")
    payload = encode_payload(p.Hello(2, 0, 0xDEADBEEF, "future host"))
    frame = p.encode_frame(p.Hello(2, 0, 0xDEADBEEF, "future host"), 0, version=2)
    assert payload  # the frozen layout
    dev.receive(frame)
    dev.advance()
    got = [f.msg for f in frames(dev, dec)]
    assert any(isinstance(m, p.DeviceInfo) for m in got)
    assert dev.firmware.decoder.stats.version_errors == 1
    assert dev.firmware.failsafe  # not a session of ours


def test_sim_truth_frames_carry_the_sim_flag() -> None:
    dev, enc, dec = wire_session()
    dev.receive(enc.encode(p.Hello(1, 0, p.SCHEMA_HASH, "pytest")))
    dev.advance(4)
    fs = frames(dev, dec)
    sims = [f for f in fs if isinstance(f.msg, p.SimTruth)]
    assert sims and all(f.flags & p.FrameFlags.SIM for f in sims)
    assert not any(f.flags & p.FrameFlags.SIM for f in fs if not isinstance(f.msg, p.SimTruth))
    assert [f.seq for f in fs] == list(range(len(fs)))  # numbered per frame sent


def _status_after(dev: Device, dec: p.StreamDecoder, periods: int = 101) -> p.DeviceStatus:
    got: list[p.Message] = []
    for _ in range(periods):  # drained every period, as a 115200 baud UART would
        dev.advance()
        got += [f.msg for f in frames(dev, dec)]
    return [m for m in got if isinstance(m, p.DeviceStatus)][-1]


def test_link_counters_in_device_status() -> None:
    dev, enc, dec = wire_session(params={"failsafe_timeout": 10_000}, firmware="model")
    dev.receive(enc.encode(p.Hello(1, 0, p.SCHEMA_HASH, "pytest")))
    bad = bytearray(enc.encode(p.Heartbeat(1, 0, 0, 0)))
    bad[3] ^= 0x40  # corrupt a byte: CRC error
    dev.receive(bytes(bad))
    enc.seq = (enc.seq + 3) & 0xFF  # three more frames "lost" on the way
    dev.receive(enc.encode(p.Heartbeat(2, 0, 0, 0)))
    dev.receive(b"\x03\x01\x02\x00")  # a runt (2 bytes after COBS): length error
    dev.note_uart_overruns(7)
    dev.advance()
    first = frames(dev, dec)
    assert any(isinstance(f.msg, p.Event) and f.msg.code == p.EventCode.UART_OVERRUN
               and f.msg.value == 7 for f in first)
    st = _status_after(dev, dec)
    assert st.frames_rx == 2 and st.crc_errors == 1 and st.length_errors == 1
    assert st.seq_gaps == 4  # the corrupted one and the three skipped
    assert st.uart_overruns == 7 and st.duplicates == 0 and st.tx_overflows == 0
    assert st.frames_tx > 100 and st.bytes_tx > 1000
    assert st.bytes_rx == dev.firmware.decoder.stats.bytes
    # HELLO starts a new session: no gap counted across it
    enc.seq = (enc.seq + 50) & 0xFF
    dev.receive(enc.encode(p.Hello(1, 0, p.SCHEMA_HASH, "again")))
    assert _status_after(dev, dec).seq_gaps == 4


def test_a_retransmitted_command_is_suppressed() -> None:
    dev, enc, dec = wire_session()
    dev.receive(enc.encode(p.Hello(1, 0, p.SCHEMA_HASH, "pytest")))
    cmd = p.ParamGet(request_id=9, param_id=1)
    dev.receive(enc.encode(cmd))
    dev.advance()
    dev.receive(enc.encode(cmd, p.FrameFlags.RETRANSMIT))
    dev.advance()
    got = [f.msg for f in frames(dev, dec)]
    assert [m.result for m in got if isinstance(m, p.Ack)] == [p.ResultCode.COMPLETED] * 2
    assert sum(1 for m in got if type(m).__name__ == "ParamValue") == 1
    assert _status_after(dev, dec).duplicates == 1


def test_a_full_tx_buffer_drops_telemetry_but_acks_get_through() -> None:
    # 310: the 1.1 ACK (23 bytes on the wire, 4 more than 1.0's) must fit beside the frames
    # that telemetry cannot evict (DEVICE_INFO, EVENTs, HEARTBEATs)
    dev, enc, dec = wire_session(tx_buffer_bytes=310, firmware="model")
    dev.receive(enc.encode(p.Hello(1, 0, p.SCHEMA_HASH, "pytest")))
    dev.advance(20)  # nobody drains: the buffer fills with telemetry
    fw = dev.firmware
    assert dev.tx_pending <= 310 and fw.link.tx_overflows > 10
    dev.receive(enc.encode(p.ParamGet(request_id=4, param_id=1)))
    dev.advance()
    got = [f.msg for f in frames(dev, dec)]
    assert any(isinstance(m, p.Ack) and m.request_id == 4 for m in got)
    dev.advance()  # once there is room again, the overflow is reported
    got += [f.msg for f in frames(dev, dec)]
    ev = [m for m in got if isinstance(m, p.Event) and m.code == p.EventCode.TX_OVERFLOW]
    assert len(ev) == 1 and ev[0].value > 10


def test_transport_misuse_is_a_typed_error() -> None:
    dev = Device(EmulatorConfig(transport="messages"))
    try:
        dev.take_tx(10)
    except DeviceError:
        pass
    else:  # pragma: no cover
        raise AssertionError("take_tx on a messages device must raise DeviceError")
