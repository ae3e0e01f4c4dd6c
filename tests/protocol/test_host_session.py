"""The sans-I/O host session (protocol.host): bytes in, events out, an outbox; times given,
no threads. The ground station's session is this one with its own errors (last tests)."""

from __future__ import annotations

from itertools import pairwise

import pytest

import protocol as p
import protocol.host
from protocol import (
    Ack,
    Capability,
    CmdStop,
    CmdStraight,
    DeviceInfo,
    Frame,
    FrameFlags,
    Heartbeat,
    Hello,
    Telemetry,
)
from protocol.host import (
    CommandManager,
    CommandState,
    CommandTimeout,
    DeviceRebooted,
    NoAnswer,
    SessionOptions,
)
from protocol.host import session as hs
from protocol.timing import MAX_RETRIES

LinkState = hs.LinkState
HostSession = hs.HostSession


def device_info(**over: object) -> DeviceInfo:
    values: dict[str, object] = dict(
        proto_major=1, proto_minor=p.PROTOCOL_MINOR, schema_hash=p.SCHEMA_HASH,
        capabilities=int(Capability.GYRO | Capability.ENCODERS), fw_major=0, fw_minor=9,
        fw_patch=1, servo_period_us=10_000, serial_number=7, firmware_name="fake-fw",
        board="test-board")
    values.update(over)
    return DeviceInfo(**values)


class Device:
    """The device's end of the wire, scripted by the test: it encodes what it is told to send
    and decodes what the session wrote."""

    def __init__(self) -> None:
        self.enc = p.FrameEncoder()
        self.dec = p.StreamDecoder()

    def frames(self, *msgs: p.Message, flags: int = 0) -> bytes:
        return b"".join(self.enc.encode(m, flags) for m in msgs)

    def heard(self, session: HostSession) -> list[Frame]:
        """What the session queued since last asked, decoded."""
        return [f for f in self.dec.feed(session.data_to_send()) if isinstance(f, Frame)]


def _kinds(events: list[hs.SessionEvent], cls: type) -> list:
    return [e for e in events if isinstance(e, cls)]


def _connected(t: float = 0.0) -> tuple[HostSession, Device]:
    session = HostSession(port="mem", now=t)
    device = Device()
    session.set_state(LinkState.CONNECTING, "opening")
    session.start_handshake(t)
    assert [type(f.msg) for f in device.heard(session)] == [Hello]
    events = session.feed(device.frames(device_info()), t + 0.01)
    assert _kinds(events, hs.HandshakeDone)
    device.heard(session)  # the first heartbeat
    return session, device


def test_handshake_repeats_hello_on_the_host_clock_until_device_info() -> None:
    session = HostSession(port="mem", now=10.0)
    device = Device()
    session.set_state(LinkState.CONNECTING, "opening")
    session.start_handshake(10.0)
    out = session.data_to_send()
    assert out.startswith(b"\x00")  # ends any partial frame the device holds (SPEC §6)
    assert [type(f.msg) for f in device.dec.feed(out) if isinstance(f, Frame)] == [Hello]
    assert session.poll(10.2) == [] and device.heard(session) == []
    session.poll(10.25)
    assert [type(f.msg) for f in device.heard(session)] == [Hello]
    events = session.feed(device.frames(device_info(firmware_name="fw")), 10.3)
    done = _kinds(events, hs.HandshakeDone)
    assert len(done) == 1 and done[0].info.firmware_name == "fw" and done[0].requested
    assert hs.StateChanged(LinkState.CONNECTED, "handshake done") in events
    assert session.state == LinkState.CONNECTED and session.heartbeat.enabled
    assert [type(f.msg) for f in device.heard(session)] == [Heartbeat]  # heartbeats start


def test_handshake_without_answer_fails_after_its_budget() -> None:
    session = HostSession(port="mem", handshake_budget_s=1.0)
    device = Device()
    session.set_state(LinkState.CONNECTING, "opening")
    session.start_handshake(0.0)
    events: list[hs.SessionEvent] = []
    for i in range(1, 11):
        events += session.poll(i * 0.125)
    hellos = [f for f in device.heard(session) if isinstance(f.msg, Hello)]
    failed = _kinds(events, hs.HandshakeFailed)
    assert len(hellos) == 4 and len(failed) == 1  # at 0, 0.25, 0.5, 0.75 s; failed at 1 s
    assert isinstance(failed[0].error, NoAnswer) and failed[0].error.attempts == 4
    assert not session.handshaking


def test_heartbeats_every_100_ms_echo_the_latest_device_time() -> None:
    session, device = _connected(0.0)
    beats: list[Heartbeat] = []
    for step in range(1, 101):  # 1 s in 10 ms steps, device time at real time
        t = step * 0.01
        session.feed(device.frames(Telemetry(time_ms=1000 + step * 10)), t)
        session.poll(t)
        beats += [f.msg for f in device.heard(session) if isinstance(f.msg, Heartbeat)]
    assert 10 <= len(beats) <= 11
    assert beats[-1].echo_time_ms >= 1900
    assert all(p.u32_diff(b.time_ms, a.time_ms) >= 90 for a, b in pairwise(beats))


def test_an_unanswered_command_is_retransmitted_then_times_out() -> None:
    session, device = _connected(0.0)
    handle = session.submit(CmdStop(request_id=0), 1.0)
    (first,) = [f for f in device.heard(session) if isinstance(f.msg, CmdStop)]
    assert first.msg.request_id == handle.request_id and not first.flags
    session.poll(1.24)
    assert not [f for f in device.heard(session) if isinstance(f.msg, CmdStop)]
    sends = [first]
    for k in range(1, MAX_RETRIES + 2):
        events = session.poll(1.0 + 0.25 * k)
        sends += [f for f in device.heard(session) if isinstance(f.msg, CmdStop)]
    assert len(sends) == 1 + MAX_RETRIES == 8  # 7 retransmissions (SPEC §8), same id, RETRANSMIT
    assert all(f.msg == first.msg and f.flags & FrameFlags.RETRANSMIT for f in sends[1:])
    assert handle.state == CommandState.ERROR and isinstance(handle.error, CommandTimeout)
    assert [e.kind for e in _kinds(events, hs.CommandEvent)] == ["error"]


def test_a_lost_final_ack_is_recovered_from_the_device_memory() -> None:
    session, device = _connected(0.0)
    handle = session.submit(CmdStraight(request_id=0, distance_mm=1000, speed_mm_s=200), 1.0)
    rid, cid = handle.request_id, CmdStraight.MSG_ID
    device.heard(session)
    session.feed(device.frames(Ack(rid, cid, p.ResultCode.ACCEPTED, 0, 255, 0)), 1.01)
    assert handle.state == CommandState.RUNNING
    # the move ends, but its MOVE_RESULT and final ACK are lost: after 1 s of silence the
    # session probes with the same command, flag RETRANSMIT
    session.poll(1.9)
    assert not [f for f in device.heard(session) if isinstance(f.msg, CmdStraight)]
    session.poll(2.02)
    probes = [f for f in device.heard(session) if isinstance(f.msg, CmdStraight)]
    assert len(probes) == 1 and probes[0].msg.request_id == rid
    assert probes[0].flags & FrameFlags.RETRANSMIT
    memory = device.frames(p.MoveResult(request_id=rid, kind=p.MoveKind.STRAIGHT,
                                      result=p.ResultCode.COMPLETED, distance_mm=1000),
                           Ack(rid, cid, p.ResultCode.COMPLETED, 100, 255, 0),
                           flags=int(FrameFlags.RETRANSMIT))
    session.feed(memory, 2.03)
    result = handle.wait(0)
    assert result.ok and result.move_result is not None
    assert result.move_result.distance_mm == 1000 and result.sends == 2


def test_a_device_clock_going_back_is_a_reboot_and_repeats_the_handshake() -> None:
    session, device = _connected(0.0)
    session.feed(device.frames(Telemetry(time_ms=50_000)), 0.1)
    handle = session.submit(CmdStop(request_id=0), 0.1)
    device.heard(session)
    events = session.feed(device.frames(Telemetry(time_ms=20)), 0.2)
    assert [(e.previous_ms, e.time_ms) for e in _kinds(events, hs.Rebooted)] == [(50_000, 20)]
    assert isinstance(handle.error, DeviceRebooted)
    assert session.stats.reboots == 1
    assert Hello in [type(f.msg) for f in device.heard(session)]
    events = session.feed(device.frames(device_info()), 0.25)
    done = _kinds(events, hs.HandshakeDone)
    assert len(done) == 1 and not done[0].requested
    assert session.state == LinkState.CONNECTED


def test_telemetry_overtaken_by_newer_control_frames_is_no_reboot() -> None:
    """A device sends control frames ahead of its queued bulk frames (SPEC section 10): the
    TELEMETRY that follows a newer HEARTBEAT is no reboot and does not set the clock back, while
    the clock going back within one kind still is a reboot."""
    session, device = _connected(0.0)
    session.feed(device.frames(Telemetry(time_ms=49_600)), 0.1)
    session.feed(device.frames(Heartbeat(50_000, 0, 0, 0)), 0.1)
    events = session.feed(device.frames(Telemetry(time_ms=49_610), Telemetry(time_ms=49_620)),
                          0.11)  # 390 ms older than the HEARTBEAT: queued before it
    assert not _kinds(events, hs.Rebooted) and session.stats.reboots == 0
    assert session.device_time_ms == 50_000
    session.feed(device.frames(Telemetry(time_ms=50_010)), 0.12)
    assert session.device_time_ms == 50_010
    events = session.feed(device.frames(Telemetry(time_ms=20)), 0.2)
    assert [(e.previous_ms, e.time_ms) for e in _kinds(events, hs.Rebooted)] == [(50_010, 20)]
    assert session.device_time_ms == 20


def test_lost_link_after_500_ms_of_silence_and_restored_by_frames() -> None:
    session, device = _connected(0.0)
    session.feed(device.frames(Telemetry(time_ms=100)), 1.0)
    session.poll(1.5)
    assert session.state == LinkState.CONNECTED
    events = session.poll(1.51)
    assert _kinds(events, hs.LinkLost) and session.state == LinkState.LOST
    assert hs.StateChanged(LinkState.LOST, "no valid frame") in events
    assert session.stats.link_lost_events == 1
    events = session.feed(device.frames(Telemetry(time_ms=3100)), 3.0)
    (restored,) = _kinds(events, hs.LinkRestored)
    assert restored.gap_s == pytest.approx(2.0)
    assert session.state == LinkState.CONNECTED


def test_feed_yields_each_frame_after_what_it_caused() -> None:
    session, device = _connected(0.0)
    handle = session.submit(CmdStop(request_id=0), 0.5)
    ack = Ack(handle.request_id, CmdStop.MSG_ID, p.ResultCode.COMPLETED, 100, 255, 0)
    events = session.feed(device.frames(Telemetry(time_ms=5), ack), 0.51)
    kinds = [type(e.msg) if isinstance(e, Frame) else type(e) for e in events]
    assert kinds == [Telemetry, hs.CommandEvent, Ack]
    assert handle.done() and handle.wait(0).ok


def test_decoded_messages_are_handled_as_frames_are() -> None:
    session, _ = _connected(0.0)
    handle = session.submit(CmdStop(request_id=0), 0.5)
    assert [o.msg for o in session.frames_to_send()] == [handle.msg]  # messages, not bytes
    ack = Ack(handle.request_id, CmdStop.MSG_ID, p.ResultCode.COMPLETED, 100, 255, 0)
    events = session.receive_messages([Telemetry(time_ms=700), ack], 0.51)
    assert handle.wait(0).ok and session.device_time_ms == 700
    assert [e.msg for e in events if isinstance(e, Frame)] == [Telemetry(time_ms=700), ack]
    session.poll(2.0)
    assert not [o for o in session.frames_to_send() if isinstance(o.msg, CmdStop)]


def test_request_ids_run_1_to_65535_and_wrap_to_1() -> None:
    session, _ = _connected(0.0)
    ids = [session.submit(CmdStop(request_id=0), 1.0).request_id for _ in range(3)]
    assert ids == [1, 2, 3]
    assert p.next_request_id(65535) == 1 and p.next_request_id(0) == 1
    assert p.next_request_id(1) == 2


def test_u32_clock_arithmetic_wraps() -> None:
    assert p.u32(-1) == 0xFFFFFFFF and p.u32(1 << 32) == 0
    assert p.u32_diff(5, 0xFFFFFFFB) == 10 and p.u32_signed(0xFFFFFFFB, 5) == -10
    assert p.u32_after(5, 0xFFFFFFFB) and not p.u32_after(0xFFFFFFFB, 5)
    assert p.u32_after(7, 7)


def test_a_refused_handshake_after_a_reboot_is_retried_a_hello_interval_later() -> None:
    session, device = _connected(0.0)
    session.feed(device.frames(Telemetry(time_ms=50_000)), 0.1)
    session.feed(device.frames(Telemetry(time_ms=20)), 0.2)  # rebooted: HELLO again
    assert Hello in [type(f.msg) for f in device.heard(session)]
    wrong = device_info(schema_hash=p.SCHEMA_HASH ^ 1)  # same minor: a schema mismatch
    events = session.feed(device.frames(wrong), 0.21)
    (failed,) = _kinds(events, hs.HandshakeFailed)
    assert not failed.requested and not session.handshaking
    assert device.heard(session) == []  # not at once: the device would set the pace
    session.poll(0.45)
    assert Hello not in [type(f.msg) for f in device.heard(session)]
    session.poll(0.46)
    assert Hello in [type(f.msg) for f in device.heard(session)]
    assert session.handshaking


# --- settings ---------------------------------------------------------------------------------


def test_settings_come_as_options_or_as_their_field_names() -> None:
    opts = SessionOptions(handshake_budget_s=1.0, host_name="bench")
    assert opts.but() is opts and opts.but(host_name="x").host_name == "x"
    session = HostSession(options=opts, handshake_interval_s=0.5)
    assert (session.handshake_budget_s, session.handshake_interval_s) == (1.0, 0.5)
    assert session.host_name == "bench"
    assert HostSession().host_name == "host" and HostSession().lost_after_s == 0.5
    with pytest.raises(TypeError):
        HostSession(handshake_budget=1.0)  # a misspelt setting is an error, not ignored


def test_command_options_reach_the_command_manager() -> None:
    session = HostSession(command_options={"max_retries": 0, "retry_interval": 0.1})
    assert session.commands.max_retries == 0 and session.commands.retry_interval == 0.1


# --- a client's exception tree ----------------------------------------------------------------


def test_the_protocol_session_raises_the_protocol_errors() -> None:
    sent: list[p.Message] = []
    mgr = CommandManager(lambda msg, flags: sent.append(msg), clock=lambda: 0.0)
    with pytest.raises(p.host.InvalidCommand) as exc:
        mgr.submit(CmdStraight(request_id=0, distance_mm=1, speed_mm_s=60_000))
    assert type(exc.value) is p.host.InvalidCommand and isinstance(exc.value, ValueError)
    assert isinstance(exc.value, p.ProtocolError) and not sent


def test_the_ground_station_session_raises_its_own_subclasses() -> None:
    from groundstation import errors as gs
    from groundstation.link.session import HostSession as GroundStationSession

    session = GroundStationSession(port="mem", handshake_budget_s=0.25)
    assert session.host_name == "groundstation"
    session.start_handshake(0.0)
    (failed,) = _kinds(session.poll(0.25), hs.HandshakeFailed)
    # one class in both trees: the CLI reports it, and the protocol's except catches it
    assert type(failed.error) is gs.NoAnswer and isinstance(failed.error, NoAnswer)
    assert isinstance(failed.error, gs.GroundStationError)
    session = GroundStationSession(port="mem")
    session.start_handshake(0.0)
    wrong = Device().frames(device_info(schema_hash=p.SCHEMA_HASH ^ 1))
    (failed,) = _kinds(session.feed(wrong, 0.01), hs.HandshakeFailed)
    assert type(failed.error) is gs.SchemaMismatch
    assert isinstance(failed.error, p.host.SchemaMismatch)
    assert "this ground station 0x" in str(failed.error)
    assert str(p.host.VersionMismatch("p", 2, 1, None)).endswith("this host speaks 1.x")
    session = GroundStationSession(port="mem")
    handle = session.submit(CmdStop(request_id=0), 0.0)
    for k in range(1, MAX_RETRIES + 2):
        session.poll(0.25 * k)
    assert type(handle.error) is gs.CommandTimeout


def test_the_protocol_package_does_not_import_the_ground_station() -> None:
    import subprocess
    import sys

    code = ("import sys, protocol.host, firmware_emulator.simulate\n"
            "print(sorted(m for m in sys.modules if m.startswith('groundstation')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=60, check=True)
    assert out.stdout.strip() == "[]"
