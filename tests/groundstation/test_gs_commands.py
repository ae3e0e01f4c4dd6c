"""The command manager: ACK flow, refusals, timeouts and retries that never run a command twice."""

from __future__ import annotations

import contextlib
import threading

import pytest
from gs_fakedevice import FakeDevice, MemoryPort

import protocol as p
from groundstation.errors import CommandRefused, CommandTimeout, InvalidCommand
from groundstation.link import CommandState, Link, MemoryTransport
from groundstation.link.commands import RETRY_HORIZON, CommandManager
from protocol.timing import MAX_RETRIES


def test_short_command_completes_with_rtt(memory_link: tuple[Link, FakeDevice]) -> None:
    link, dev = memory_link
    result = link.stop().wait(30)
    assert result.ok and result.sends >= 1
    if result.sends == 1:  # a reader thread 50 ms late can mean a retransmission: no sample
        assert result.rtt_ms is not None and result.rtt_ms >= 0
        assert link.stats.command_rtt.summary().count == 1
    assert dev.executions[(result.request_id, p.CmdStop.MSG_ID)] == 1


def test_long_command_goes_accepted_in_progress_completed(
        memory_link: tuple[Link, FakeDevice]) -> None:
    link, _ = memory_link
    seen: list[str] = []
    lock = threading.Lock()

    handle = link.straight(1.0, 0.3)

    def watch(h) -> None:
        with lock:
            seen.append(h.state.value)

    handle.add_callback(watch)
    result = handle.wait(10)
    codes = [p.ResultCode(a.result) for a in handle.acks]
    assert codes[0] == p.ResultCode.ACCEPTED and codes[-1] == p.ResultCode.COMPLETED
    assert p.ResultCode.IN_PROGRESS in codes
    assert result.move_result is not None and result.move_result.distance_mm == 1000
    assert handle.move_progress is not None
    assert "running" in seen and seen[-1] == "done"


def test_refusal_names_the_offending_field(memory_link: tuple[Link, FakeDevice]) -> None:
    link, _ = memory_link
    with pytest.raises(CommandRefused) as exc:
        link.straight(1.0, 1.5).wait(30)  # fake device: max_speed 800 mm/s
    err = exc.value
    assert err.result == p.ResultCode.INVALID_ARGUMENT
    assert err.field == "speed_mm_s" and err.detail == 800
    assert "speed_mm_s" in str(err)


def test_param_refusal_codes(memory_link: tuple[Link, FakeDevice]) -> None:
    link, _ = memory_link
    with pytest.raises(CommandRefused) as exc:
        link.param_set_raw("pid_a", 5).wait(30)
    assert exc.value.result == p.ResultCode.READ_ONLY and exc.value.field is None
    with pytest.raises(CommandRefused) as exc:
        link.param_get(200).wait(30)
    assert exc.value.result == p.ResultCode.UNKNOWN_PARAM


def test_out_of_range_field_is_refused_locally_without_sending(
        memory_link: tuple[Link, FakeDevice]) -> None:
    link, _ = memory_link
    sent = link.stats.tx_frames
    with pytest.raises(InvalidCommand) as exc:
        link.straight(500.0, 0.3)  # 500 m is outside the table's range
    assert exc.value.field == "distance_mm"
    assert link.stats.tx_frames == sent
    # the id was not consumed: the next command gets the next id in sequence
    assert link.stop().wait(30).request_id == 1


class _Recorder:
    """A send function that records (msg, flags) and never answers."""

    def __init__(self) -> None:
        self.sent: list[tuple[p.Message, int]] = []

    def __call__(self, msg: p.Message, flags: int) -> None:
        self.sent.append((msg, flags))


class _Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def test_no_ack_retransmits_same_id_and_payload_then_times_out() -> None:
    send, clock = _Recorder(), _Clock()
    mgr = CommandManager(send, clock=clock)
    handle = mgr.submit(p.CmdStraight(0, 2000, 300))
    for _ in range(MAX_RETRIES + 6):
        clock.t += 0.25
        mgr.poll()
    assert len(send.sent) == 1 + MAX_RETRIES  # SPEC §8: 7 retries
    first, _ = send.sent[0]
    assert all(m == first for m, _ in send.sent)  # same request_id, same payload
    assert send.sent[0][1] == 0
    assert all(f & p.FrameFlags.RETRANSMIT for _, f in send.sent[1:])
    assert handle.state == CommandState.ERROR
    with pytest.raises(CommandTimeout) as exc:
        handle.wait(0)
    assert exc.value.sends == 1 + MAX_RETRIES


def test_retries_run_on_device_time_when_it_is_faster() -> None:
    send, clock = _Recorder(), _Clock()
    mgr = CommandManager(send, clock=clock)
    mgr.device_time_ms = 10_000
    mgr.submit(p.CmdStop(0))
    mgr.device_time_ms = 10_260  # an accelerated device: 260 ms passed, almost no wall time
    clock.t += 0.001
    mgr.poll()
    assert len(send.sent) == 2


def test_accepted_long_command_is_probed_then_lost() -> None:
    send, clock = _Recorder(), _Clock()
    mgr = CommandManager(send, clock=clock)
    handle = mgr.submit(p.CmdStraight(0, 2000, 300))
    mgr.on_ack(p.Ack(handle.request_id, p.CmdStraight.MSG_ID, int(p.ResultCode.ACCEPTED), 0, 255,
                     0))
    clock.t += 0.5
    mgr.poll()
    assert len(send.sent) == 1  # accepted: no 250 ms retries
    clock.t += 0.6
    mgr.poll()
    assert len(send.sent) == 2 and send.sent[1][1] & p.FrameFlags.RETRANSMIT  # 1 s silence: probe
    clock.t += 2.0
    mgr.poll()
    assert handle.done()
    with pytest.raises(CommandTimeout, match="no progress"):
        handle.wait(0)


def test_never_resends_a_command_the_device_may_have_forgotten() -> None:
    send, clock = _Recorder(), _Clock()
    mgr = CommandManager(send, clock=clock)
    old = mgr.submit(p.CmdStop(0))
    for _ in range(RETRY_HORIZON + 1):
        h = mgr.submit(p.ParamGet(0, 1))
        mgr.on_ack(p.Ack(h.request_id, p.ParamGet.MSG_ID, int(p.ResultCode.COMPLETED), 100, 255, 0))
    sends_before = len(send.sent)
    clock.t += 0.3
    mgr.poll()
    assert len(send.sent) == sends_before  # outside the device's 16-entry memory: no resend
    assert old.state == CommandState.ERROR


def test_request_ids_wrap_from_65535_to_1() -> None:
    mgr = CommandManager(_Recorder())
    mgr._next_id = 65535
    assert mgr.submit(p.CmdStop(0)).request_id == 65535
    assert mgr.submit(p.CmdStop(0)).request_id == 1


def test_lost_commands_and_acks_are_retried_without_running_twice() -> None:
    # deterministic loss: every 3rd command frame and every 4th ACK vanish on the way
    host, device = MemoryTransport.pair()
    dev = FakeDevice(MemoryPort(device), move_ms=200, drop_cmd_every=3, drop_ack_every=4)
    dev.start()
    link = Link(host)
    try:
        link.open()
        results = []
        for i in range(12):
            handle = link.straight(1.0, 0.3) if i % 4 == 0 else link.param_get(1 + i % 5)
            results.append(handle.wait(10))
        assert all(r.ok for r in results)
        assert dev.lost_cmds > 0 and dev.lost_acks > 0
        assert link.stats.retransmits >= dev.lost_cmds
        assert dev.duplicates > 0  # retransmissions of executed commands reached the device
        assert set(dev.executions.values()) == {1}  # ... and none ran twice
        assert len(dev.executions) == 12
        moves = [r for r in results if r.name == "CMD_STRAIGHT"]
        assert all(r.move_result is not None or r.sends > 1 for r in moves)
    finally:
        link.close()
        dev.stop()


def test_random_loss_both_ways_never_executes_twice() -> None:
    host, device = MemoryTransport.pair(drop_a=0.2, drop_b=0.2, seed=5)
    dev = FakeDevice(MemoryPort(device), move_ms=200).start()
    link = Link(host, handshake_attempts=20)
    try:
        link.open()
        handles = [link.param_get(1 + i % 5) for i in range(10)]  # all in flight together
        handles.append(link.straight(1.0, 0.3))
        for h in handles:
            with contextlib.suppress(CommandTimeout):  # 4 lost sends are allowed; a rerun not
                h.wait(20)
        assert max(dev.executions.values()) == 1
        assert sum(1 for h in handles if h.final is not None) >= 8
    finally:
        link.close()
        dev.stop()


def test_convenience_methods_convert_si_units_through_the_message_table(
        memory_link: tuple[Link, FakeDevice]) -> None:
    link, _ = memory_link
    sent = [link.straight(-2.5, 0.48).msg, link.turn(-90.0, 0.32).msg,
            link.polygon(4, 1.25, 0.3, closure=False, clockwise=True).msg,
            link.calibrate(0.75).msg]
    assert all(m.request_id != 0 for m in sent)
    straight, turn, polygon, calibrate = (m._replace(request_id=0) for m in sent)
    assert straight == p.CmdStraight(0, -2500, 480)
    assert turn == p.CmdTurn(0, -90_000, 320)
    assert polygon == p.CmdPolygon(0, 4, 1250, 300, 0, 1)
    assert calibrate == p.CmdCalibrate(0, 750)
