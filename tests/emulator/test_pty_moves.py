"""The real firmware over a real pty, driven by a pyserial host: moves, refusals, failsafe, and
identical results at any speed-up for one seed (the SITL acceptance test)."""

from __future__ import annotations

import pytest

import protocol as p
from firmware_emulator.hardware import Plant, PlantParams

SEED = 11


@pytest.fixture
def robot(make_server, make_host):
    """A calibrated robot on a max-speed emulator, and its host."""
    server = make_server(speedup="max", seed=SEED)
    host = make_host(server.address)
    host.handshake()
    ack = host.command(p.CmdCalibrate(request_id=1, duration_ms=500))
    assert ack.result == p.ResultCode.COMPLETED
    return server, host


def _move(host, msg, timeout: float = 20.0) -> tuple[p.MoveResult, p.Ack, int]:
    """Run a move; returns its MOVE_RESULT, final ACK and the frame index where it started."""
    mark = host.mark()
    ack = host.command(msg, timeout=timeout)
    res = host.wait_msg(p.MoveResult, lambda m: m.request_id == msg.request_id, since=mark,
                        timeout=10)
    assert res is not None
    # MOVE_RESULT comes immediately before the final ACK (SPEC section 8)
    with host.cond:
        i = host.frames.index(res)
        assert host.frames[i + 1].msg == ack
    return res.msg, ack, mark


def _truth_after(host, mark: int) -> p.SimTruth:
    f = host.wait_msg(p.SimTruth, since=mark, timeout=30)
    assert f is not None and f.flags & p.FrameFlags.SIM
    return f.msg


def test_straight_move_completes_with_telemetry(robot) -> None:
    _server, host = robot
    res, ack, mark = _move(host, p.CmdStraight(request_id=2, distance_mm=1000, speed_mm_s=400))
    assert ack.result == p.ResultCode.COMPLETED and ack.progress == 100
    assert res.kind == p.MoveKind.STRAIGHT and res.result == p.ResultCode.COMPLETED
    assert res.distance_mm == pytest.approx(1000, abs=5)
    moving = [t for t in host.msgs(p.Telemetry, mark) if t.flags & p.StatusFlags.MOVING]
    assert len(moving) > 200  # 100 Hz telemetry over a move of about 3.5 s
    assert {t.state for t in moving} == {p.MoveState.STRAIGHT}
    assert max(t.cmd_left_mm_s for t in moving) == pytest.approx(400, abs=160)  # v - du
    assert host.msgs(p.MoveProgress, mark)
    truth = _truth_after(host, host.mark())
    assert truth.x_um / 1e6 == pytest.approx(1.0, abs=0.03)
    assert abs(truth.y_um) < 30_000  # gyro-held: within 3 cm of the line after 1 m


def test_turn(robot) -> None:
    _server, host = robot
    res, ack, _ = _move(host, p.CmdTurn(request_id=3, angle_mdeg=90_000, speed_mm_s=200))
    assert ack.result == p.ResultCode.COMPLETED
    assert res.kind == p.MoveKind.TURN
    assert abs(res.heading_error_mdeg) <= 250  # turn_tolerance
    truth = _truth_after(host, host.mark())
    # an uncalibrated ADXRS150 (gyro_scale 1) is off by its unit's sensitivity, up to +-10 %
    # (datasheet limits): the body turns 90 deg / that ratio, within the turn tolerance plus
    # the floor's scrub (a small fraction of a degree)
    unit = Plant(PlantParams(seed=SEED)).gyro.true_scale_factor
    assert truth.theta_mdeg == pytest.approx(90_000 / unit, abs=700)


@pytest.mark.slow
def test_polygon_closes(robot) -> None:
    _server, host = robot
    res, ack, _ = _move(host, p.CmdPolygon(request_id=4, sides=3, side_mm=300, speed_mm_s=300,
                                           closure=1, clockwise=0), timeout=30)
    assert ack.result == p.ResultCode.COMPLETED
    assert res.kind == p.MoveKind.POLYGON and res.segments_done == 6
    assert abs(res.x_mm) < 60 and abs(res.y_mm) < 60  # back where it started


def test_stop_ends_the_move(robot) -> None:
    _server, host = robot
    mark = host.mark()
    host.send(p.CmdStraight(request_id=5, distance_mm=5000, speed_mm_s=400))
    assert host.wait_msg(p.MoveProgress, lambda m: m.request_id == 5, since=mark) is not None
    assert host.command(p.CmdStop(request_id=6)).result == p.ResultCode.COMPLETED
    final = host.wait_msg(p.Ack, lambda a: a.request_id == 5 and p.ResultCode(a.result).final,
                          since=mark)
    assert final is not None and final.msg.result == p.ResultCode.ABORTED_STOP
    res = host.msgs(p.MoveResult, mark)
    assert res and res[-1].result == p.ResultCode.ABORTED_STOP
    assert 0 < res[-1].distance_mm < 5000


@pytest.mark.parametrize(("speed", "limit"), [(3000, 2000), (1000, 800)])
def test_out_of_range_command_is_refused(robot, speed: int, limit: int) -> None:
    _server, host = robot
    ack = host.command(p.CmdStraight(request_id=7, distance_mm=1000, speed_mm_s=speed))
    assert ack.result == p.ResultCode.INVALID_ARGUMENT
    assert ack.field == 2  # speed_mm_s
    assert ack.detail == limit  # the table's maximum, then max_speed


def test_failsafe_stops_the_motors_when_the_link_is_cut(robot) -> None:
    server, host = robot
    mark = host.mark()
    move = p.CmdStraight(request_id=8, distance_mm=20_000, speed_mm_s=400)
    host.send(move)
    assert host.wait_msg(p.Telemetry, lambda t: t.flags & p.StatusFlags.MOVING, since=mark)
    server.link.cut(True)
    cut_ms = server.device.time_ms  # read after cutting: the cut began no later
    # 500 ms of device time without host frames: the firmware must have stopped everything.
    assert server.wait_device_time(cut_ms + 1500, timeout=10)
    restore_ms = server.device.time_ms  # read before restoring: it ends no earlier
    # Marked before restoring: the host's next heartbeat may clear the failsafe (and its EVENT
    # arrive) before this thread runs again, so a mark taken after could miss it.
    back = host.mark()
    server.link.cut(False)
    tel = host.wait_msg(p.Telemetry, lambda t: t.time_ms > cut_ms + 1500, since=back)
    assert tel is not None
    assert tel.msg.cmd_left_mm_s == tel.msg.cmd_right_mm_s == 0
    truth = host.wait_msg(p.SimTruth, lambda t: t.time_ms > cut_ms + 1500, since=back)
    assert truth is not None and truth.msg.left_mm_s == truth.msg.right_mm_s == 0
    st = host.wait_msg(p.DeviceStatus, lambda m: m.failsafe_events >= 1, since=back)
    assert st is not None
    ev = host.wait_msg(p.Event, lambda e: e.code == p.EventCode.FAILSAFE_CLEARED, since=back)
    assert ev is not None  # the host's heartbeats get through again and clear it
    # Nothing the device sent during the cut got through (frames queued in its TX buffer just
    # before the restore may: 1024 bytes are 89 ms of line time).
    assert not [t for t in host.msgs(p.Telemetry, mark) if cut_ms <= t.time_ms < restore_ms - 100]
    # The move's ending was lost in the cut; a retransmission gets the remembered final ACK.
    again = host.command(move, flags=p.FrameFlags.RETRANSMIT)
    assert again.result == p.ResultCode.ABORTED_FAILSAFE


def _scenario(make_server, make_host, speedup: float | str) -> tuple[p.MoveResult, tuple]:
    server = make_server(speedup=speedup, seed=SEED)
    host = make_host(server.address)
    host.handshake()
    ack = host.command(p.CmdCalibrate(request_id=1, duration_ms=300))
    assert ack.result == p.ResultCode.COMPLETED
    res, _, mark = _move(host, p.CmdStraight(request_id=2, distance_mm=1000, speed_mm_s=500))
    # The true pose once settled, a fixed device time after the move's start (the wall clock
    # decides when the command arrives; the run after it must not depend on that).
    start = next(t.time_ms for t in host.msgs(p.Telemetry, mark) if t.state == p.MoveState.STRAIGHT)
    settled = host.wait_msg(p.SimTruth, lambda t: t.time_ms >= start + res.duration_ms + 1000,
                            since=mark)
    assert settled is not None
    t = settled.msg
    return res, (t.x_um, t.y_um, t.theta_mdeg, t.left_mm_s, t.right_mm_s)


@pytest.mark.slow
def test_identical_results_at_any_speedup(make_server, make_host) -> None:
    fast = _scenario(make_server, make_host, "max")
    paced = _scenario(make_server, make_host, 20.0)
    assert fast == paced
