"""The device side of protocol 1.1 (issue 14), on the wire: what the C port must match."""

from __future__ import annotations

import protocol as p
from firmware_emulator.config import EmulatorConfig
from firmware_emulator.device import Device
from firmware_emulator.firmware.reporting import PARAM_PACE_BYTES
from protocol.framing import encode_raw_frame
from protocol.versions import schema_hash_at

R = p.ResultCode
LINE_BYTES_PER_PERIOD = 115  # 115200 baud 8N1: 11.52 bytes per ms


class WireHost:
    """Drives a wire-transport Device period by period, draining its UART at a line's rate."""

    def __init__(self, minor: int = 1, **cfg: object) -> None:
        self.dev = Device(EmulatorConfig(seed=5, **cfg))
        self.enc = p.FrameEncoder()
        self.dec = p.StreamDecoder()
        self.frames: list[p.Frame] = []
        self.minor = minor

    def send(self, msg: object, flags: int = 0) -> None:
        self.dev.receive(self.enc.encode(msg, flags))

    def step(self, n: int = 1, drain: int | None = LINE_BYTES_PER_PERIOD) -> list[p.Frame]:
        got: list[p.Frame] = []
        for _ in range(n):
            self.dev.advance()
            data = self.dev.take_tx(drain if drain is not None else 1 << 20)
            got += [f for f in self.dec.feed(data) if isinstance(f, p.Frame)]
            if self.dev.time_ms % 100 == 0:
                self.send(p.Heartbeat(self.dev.time_ms, self.dev.time_ms, 0, 0))
        self.frames += got
        return got

    def hello(self) -> p.DeviceInfo:
        self.send(p.Hello(1, self.minor, schema_hash_at(self.minor), "pytest"))
        got = self.step(3, drain=None)
        return next(f.msg for f in got if isinstance(f.msg, p.DeviceInfo))

    def status(self) -> p.DeviceStatus:
        for _ in range(200):
            for f in self.step():
                if isinstance(f.msg, p.DeviceStatus):
                    return f.msg
        raise AssertionError("no DEVICE_STATUS")


def _acks(frames: list[p.Frame], rid: int) -> list[p.Frame]:
    return [f for f in frames if isinstance(f.msg, p.Ack) and f.msg.request_id == rid]


def test_a_frame_of_an_unknown_id_is_counted_but_its_sequence_number_is_seen() -> None:
    host = WireHost()
    host.hello()
    before = host.status()
    host.send(p.Heartbeat(1, 1, 0, 0))
    host.dev.receive(encode_raw_frame(1, 0x7E, host.enc.seq, 0, b"\x01\x02\x03"))
    host.enc.seq = (host.enc.seq + 1) & 0xFF  # the newer host numbered that frame too
    host.send(p.Heartbeat(2, 2, 0, 0))
    host.step()
    after = host.status()
    assert after.unknown_ids == before.unknown_ids + 1
    assert after.seq_gaps == before.seq_gaps  # sent, not lost (1.0 counted a gap here)


def test_the_ack_carries_the_device_time_of_the_period_that_handled_it() -> None:
    host = WireHost()
    host.hello()
    host.step(7)
    arrived = host.dev.time_ms  # the command's bytes reach the UART now
    host.send(p.CmdStraight(request_id=9, distance_mm=100, speed_mm_s=200))
    got = _acks(host.step(), 9)
    assert got and got[0].msg.result == R.NOT_CALIBRATED
    assert arrived <= got[0].msg.time_ms <= arrived + 10


def test_a_retransmitted_finished_move_gets_its_result_again_flagged_retransmit() -> None:
    host = WireHost(params={"gyro_enabled": 0}, firmware="model")
    host.hello()
    cmd = p.CmdStraight(request_id=3, distance_mm=150, speed_mm_s=300)
    host.send(cmd)
    first = host.step()
    assert [f.msg.result for f in _acks(first, 3)] == [R.ACCEPTED]
    assert _acks(first, 3)[0].flags == 0
    for _ in range(400):
        if any(f.msg.result == R.COMPLETED for f in _acks(host.step(), 3)):
            break
    (result,) = [f.msg for f in host.frames if isinstance(f.msg, p.MoveResult)]
    host.step(20)
    host.send(cmd, int(p.FrameFlags.RETRANSMIT))
    again = [f for f in host.step(2) if getattr(f.msg, "request_id", None) == 3]
    assert [type(f.msg) for f in again] == [p.MoveResult, p.Ack]
    assert again[0].msg == result  # the same result, recovered
    assert again[1].msg.result == R.COMPLETED
    assert all(f.flags & p.FrameFlags.RETRANSMIT for f in again)  # answers from memory
    assert again[1].msg.time_ms == host.dev.time_ms - 20  # re-stamped: the answering period
    assert host.dev.firmware.move is None  # not driven again


def test_param_list_is_accepted_at_once_then_paced_to_the_line_without_overflow() -> None:
    host = WireHost(firmware="model")
    host.hello()
    host.step(20)
    overflows = host.dev.firmware.link.tx_overflows
    host.send(p.ParamList(request_id=11))
    first = host.step()
    assert [f.msg.result for f in _acks(first, 11)] == [R.ACCEPTED]
    pending = []
    for _ in range(100):
        host.step()
        pending.append(host.dev.tx_pending)
        if any(f.msg.result == R.COMPLETED for f in _acks(host.frames, 11)):
            break
    values = [f.msg for f in host.frames if isinstance(f.msg, p.ParamValue)
              and f.msg.request_id == 11]
    assert [v.index for v in values] == list(range(len(p.PARAMS)))
    assert host.dev.firmware.link.tx_overflows == overflows  # nothing dropped (issue 13.13)
    assert max(pending) <= PARAM_PACE_BYTES + 2 * 60 + 120  # paced: the buffer never fills


def test_a_device_set_to_protocol_1_0_speaks_1_0() -> None:
    host = WireHost(minor=0, protocol_minor=0, params={"gyro_enabled": 0})
    info = host.hello()
    assert (info.proto_minor, info.schema_hash) == (0, 0xC9AF5884)
    host.send(p.ParamList(request_id=4))
    for _ in range(100):  # until the whole list is out (it grows with the table)
        host.step()
        if _acks(host.frames, 4):
            break
    acks = _acks(host.frames, 4)
    assert [f.msg.result for f in acks] == [R.COMPLETED]  # 1.0: no ACCEPTED first
    assert all(len(f.encoded) == 1 + 5 + 10 + 2 for f in acks)  # the 10-byte 1.0 ACK
    assert acks[0].msg.time_ms == 0
