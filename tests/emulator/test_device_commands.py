"""Command handling of the emulated device (SPEC section 8): every ACK code it can produce,
the order of the checks, long-command life cycles and duplicate suppression."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import device_session
import pytest

import protocol as p
from firmware_emulator.device import Device
from firmware_emulator.firmware import DEFAULT_CAPABILITIES
from firmware_emulator.hardware import GyroParams, PlantParams
from firmware_emulator.simulate import InProcessHost

R = p.ResultCode


def session(*, hello: bool = True, **cfg: Any) -> tuple[Device, InProcessHost]:
    cfg.setdefault("seed", 3)
    return device_session.session(hello=hello, **cfg)


def acks(msgs: list[p.Message], rid: int) -> list[p.Ack]:
    return [m for m in msgs if isinstance(m, p.Ack) and m.request_id == rid]


def answer(host: InProcessHost, cls: type[p.Message], **fields: Any) -> p.Ack:
    """Send one command and return the ACK of the next servo period."""
    rid = host.command(cls, **fields)
    got = acks(host.step(), rid)
    assert got, f"no ACK within one servo period for {cls.__name__}"
    return got[0]


def run_to_final(host: InProcessHost, rid: int, limit: int = 3000) -> list[p.Message]:
    out: list[p.Message] = []
    for _ in range(limit):
        msgs = host.step()
        out += msgs
        if any(R(a.result).final for a in acks(msgs, rid)):
            return out
    raise AssertionError(f"request {rid} never finished")


def calibrate(host: InProcessHost, ms: int = 200) -> p.Ack:
    rid = host.command(p.CmdCalibrate, duration_ms=ms)
    return acks(run_to_final(host, rid), rid)[-1]


def test_straight_life_cycle_accepted_progress_result_then_final_ack() -> None:
    dev, host = session()
    assert calibrate(host).result == R.COMPLETED
    rid = host.command(p.CmdStraight, distance_mm=600, speed_mm_s=200)
    first = host.step()
    assert [a.result for a in acks(first, rid)] == [R.ACCEPTED]
    start_period = dev.tick // 100 - 1
    msgs = first + run_to_final(host, rid)
    mine = [m for m in msgs if getattr(m, "request_id", None) == rid]
    # MOVE_RESULT immediately before the final ACK, which comes exactly once
    assert isinstance(mine[-2], p.MoveResult) and isinstance(mine[-1], p.Ack)
    assert mine[-1].result == R.COMPLETED and mine[-1].progress == 100
    assert sum(isinstance(m, p.MoveResult) for m in mine) == 1
    res = mine[-2]
    assert res.kind == p.MoveKind.STRAIGHT and res.result == R.COMPLETED
    assert 600 <= res.distance_mm <= 610 and abs(res.y_mm) < 5 and res.segments_done == 1
    # IN_PROGRESS at least once a second
    interim = [a for a in mine if isinstance(a, p.Ack) and a.result == R.IN_PROGRESS]
    assert len(interim) >= res.duration_ms // 1000 - 1 and interim
    assert all(0 < a.progress < 100 for a in interim)
    # MOVE_PROGRESS at 10 Hz, increasing
    prog = [m for m in mine if isinstance(m, p.MoveProgress)]
    assert len(prog) == pytest.approx(res.duration_ms / 100, abs=2)
    permille = [prog_msg.progress_permille for prog_msg in prog]
    assert permille == sorted(permille) and prog[0].kind == p.MoveKind.STRAIGHT
    assert start_period >= 0


@pytest.mark.parametrize(("msg", "field", "detail"), [
    (p.CmdStraight(request_id=0, distance_mm=100, speed_mm_s=100), 0, 1),
    (p.CmdStraight(request_id=1, distance_mm=100_001, speed_mm_s=100), 1, 100_000),
    (p.CmdStraight(request_id=1, distance_mm=-100_001, speed_mm_s=100), 1, -100_000),
    (p.CmdStraight(request_id=1, distance_mm=100, speed_mm_s=0), 2, 1),
    (p.CmdStraight(request_id=1, distance_mm=100, speed_mm_s=900), 2, 800),  # max_speed
    (p.CmdStraight(request_id=1, distance_mm=100, speed_mm_s=19), 2, 20),  # min_speed
    (p.CmdTurn(request_id=1, angle_mdeg=3_600_001, speed_mm_s=100), 1, 3_600_000),
    (p.CmdTurn(request_id=1, angle_mdeg=90_000, speed_mm_s=801), 2, 800),
    (p.CmdPolygon(request_id=1, sides=2, side_mm=1000, speed_mm_s=100), 1, 3),
    (p.CmdPolygon(request_id=1, sides=4, side_mm=99, speed_mm_s=100), 2, 100),
    (p.CmdPolygon(request_id=1, sides=4, side_mm=1000, speed_mm_s=5), 3, 20),
    (p.CmdPolygon(request_id=1, sides=4, side_mm=1000, speed_mm_s=100, closure=2), 4, 1),
    (p.CmdPolygon(request_id=1, sides=4, side_mm=1000, speed_mm_s=100, clockwise=7), 5, 1),
    (p.CmdCalibrate(request_id=1, duration_ms=99), 1, 100),
    (p.CmdSetTelemetryRate(request_id=1, rate_hz=101), 1, 100),
    (p.ParamGet(request_id=1, param_id=0), 1, 1),
])
def test_invalid_argument_names_the_field_and_the_violated_limit(
        msg: p.Message, field: int, detail: int) -> None:
    # not calibrated and in failsafe (no HELLO): the range check still comes first
    _dev, host = session(hello=False)
    host.send(msg)
    got = acks(host.step(), msg.request_id)
    assert [(a.result, a.field, a.detail) for a in got] == [(R.INVALID_ARGUMENT, field, detail)]
    assert got[0].command_id == msg.MSG_ID


def test_speed_limits_follow_the_parameters() -> None:
    _dev, host = session(params={"gyro_enabled": 0, "max_speed": 300})
    ack = answer(host, p.CmdStraight, distance_mm=100, speed_mm_s=301)
    assert (ack.result, ack.field, ack.detail) == (R.INVALID_ARGUMENT, 2, 300)


def test_not_calibrated_only_with_the_gyro_enabled() -> None:
    _dev, host = session()
    assert answer(host, p.CmdTurn, angle_mdeg=1000, speed_mm_s=100).result == R.NOT_CALIBRATED
    assert answer(host, p.CmdResetPose).result == R.COMPLETED  # not a move
    _dev, host = session(params={"gyro_enabled": 0})
    assert answer(host, p.CmdTurn, angle_mdeg=1000, speed_mm_s=100).result == R.ACCEPTED


def test_rejected_busy_while_a_move_runs_and_live_tunable_parameters() -> None:
    dev, host = session(params={"gyro_enabled": 0}, firmware="model")
    assert answer(host, p.CmdStraight, distance_mm=2000, speed_mm_s=300).result == R.ACCEPTED
    host.run(20)
    assert answer(host, p.CmdTurn, angle_mdeg=1000, speed_mm_s=100).result == R.REJECTED_BUSY
    assert answer(host, p.CmdCalibrate, duration_ms=100).result == R.REJECTED_BUSY
    assert answer(host, p.CmdResetPose).result == R.REJECTED_BUSY
    wheelbase = p.PARAMS_BY_NAME["wheelbase"].param_id
    assert answer(host, p.ParamSet, param_id=wheelbase, value=4100).result == R.REJECTED_BUSY
    for name, value in (("kp", 9000), ("ti", 3000), ("td", 10), ("dead_zone", 60),
                        ("max_du", 120), ("telemetry_rate", 50)):
        pid = p.PARAMS_BY_NAME[name].param_id
        assert answer(host, p.ParamSet, param_id=pid, value=value).result == R.COMPLETED, name
    assert dev.firmware.pid.dead_zone_mdeg == 60


def test_calibration_is_busy_too() -> None:
    _dev, host = session()
    host.command(p.CmdCalibrate, duration_ms=1000)
    host.step()
    assert answer(host, p.CmdStraight, distance_mm=100, speed_mm_s=100).result == R.REJECTED_BUSY
    assert answer(host, p.CmdCalibrate, duration_ms=100).result == R.REJECTED_BUSY


def test_unsupported_when_the_capability_is_missing() -> None:
    caps = DEFAULT_CAPABILITIES & ~int(p.Capability.GYRO) & ~int(p.Capability.POLYGON_CLOSURE)
    _dev, host = session(capabilities=caps, params={"gyro_enabled": 0})
    assert answer(host, p.CmdCalibrate, duration_ms=100).result == R.UNSUPPORTED
    assert answer(host, p.CmdPolygon, sides=3, side_mm=200, speed_mm_s=100,
                  closure=1).result == R.UNSUPPORTED
    assert answer(host, p.CmdPolygon, sides=3, side_mm=200, speed_mm_s=100,
                  closure=0).result == R.ACCEPTED


def test_stop_while_idle_completes_and_while_moving_aborts_at_rest() -> None:
    dev, host = session(params={"gyro_enabled": 0})
    assert answer(host, p.CmdStop).result == R.COMPLETED
    rid = host.command(p.CmdStraight, distance_mm=5000, speed_mm_s=400)
    host.run(150)
    stop = answer(host, p.CmdStop)
    assert stop.result == R.COMPLETED and stop.progress == 100
    assert dev.firmware.state == p.MoveState.STOPPING
    msgs = run_to_final(host, rid)
    res = [m for m in msgs if isinstance(m, p.MoveResult)]
    final = acks(msgs, rid)[-1]
    assert final.result == R.ABORTED_STOP and res[0].result == R.ABORTED_STOP
    assert msgs.index(res[0]) < msgs.index(final)
    assert 200 < res[0].distance_mm < 5000
    truth = dev.truth  # at rest as far as the encoders (0.23 mm per count) can tell
    assert abs(truth.left_m_s) < 0.002 and abs(truth.right_m_s) < 0.002
    assert dev.firmware.state == p.MoveState.IDLE


def test_stop_aborts_a_calibration() -> None:
    dev, host = session(firmware="model")
    rid = host.command(p.CmdCalibrate, duration_ms=2000)
    host.run(10)
    host.command(p.CmdStop)
    msgs = host.step()
    assert acks(msgs, rid)[-1].result == R.ABORTED_STOP
    assert not dev.firmware.gyro.calibrated


def test_calibration_that_sees_motion_fails_and_keeps_the_old_null() -> None:
    shaky = replace(PlantParams(), gyro=GyroParams(noise_density_dps_rt_hz=2.0))
    dev, host = session(plant=shaky, firmware="model")
    dev.firmware.gyro.null_q8 = 4_194_000 << 8  # an earlier calibration
    rid = host.command(p.CmdCalibrate, duration_ms=300)
    msgs = run_to_final(host, rid)
    assert acks(msgs, rid)[-1].result == R.FAILED
    events = [m for m in msgs if isinstance(m, p.Event)]
    assert any(e.code == p.EventCode.CALIBRATION_FAILED and e.value > 1000 for e in events)
    assert dev.firmware.gyro.null_q8 == 4_194_000 << 8


def test_calibration_succeeds_at_rest_and_sets_the_flag() -> None:
    dev, host = session(firmware="model")
    assert not dev.firmware.flags & p.StatusFlags.CALIBRATED
    rid = host.command(p.CmdCalibrate, duration_ms=500)
    msgs = run_to_final(host, rid)
    mine = acks(msgs, rid)
    assert [a.result for a in mine] == [R.ACCEPTED, R.COMPLETED]
    assert any(isinstance(e, p.Event) and e.code == p.EventCode.CALIBRATED for e in msgs)
    assert dev.firmware.flags & p.StatusFlags.CALIBRATED
    assert abs(dev.firmware.gyro.null_counts - (1 << 22)) < 30_000  # ~2.5 V +- turn-on bias


def _status(host: InProcessHost) -> p.DeviceStatus:
    for _ in range(200):
        for m in host.step():
            if isinstance(m, p.DeviceStatus):
                return m
    raise AssertionError("no DEVICE_STATUS")


def test_duplicates_are_answered_from_memory_and_not_executed_again() -> None:
    dev, host = session(params={"gyro_enabled": 0}, firmware="model")
    rid = host.command(p.CmdStraight, distance_mm=800, speed_mm_s=300)
    assert [a.result for a in acks(host.step(), rid)] == [R.ACCEPTED]
    host.send(p.CmdStraight(request_id=rid, distance_mm=800, speed_mm_s=300))  # a retransmission
    assert [a.result for a in acks(host.step(), rid)] == [R.ACCEPTED]  # not REJECTED_BUSY
    host.run(110)
    host.send(p.CmdStraight(request_id=rid, distance_mm=800, speed_mm_s=300))
    got = acks(host.step(), rid)
    assert [a.result for a in got] == [R.IN_PROGRESS]  # the latest ACK: the current progress
    msgs = run_to_final(host, rid)
    assert acks(msgs, rid)[-1].result == R.COMPLETED
    (result,) = [m for m in msgs if isinstance(m, p.MoveResult)]
    host.send(p.CmdStraight(request_id=rid, distance_mm=800, speed_mm_s=300))
    msgs = host.run(5)
    assert [a.result for a in acks(msgs, rid)] == [R.COMPLETED]
    # 1.1: a lost MOVE_RESULT is recovered: re-sent, unchanged, before the final ACK from memory
    # (1.0 sent it once only); the move does not run again
    answer = [m for m in msgs if isinstance(m, (p.MoveResult, p.Ack)) and m.request_id == rid]
    assert answer[0] == result and isinstance(answer[1], p.Ack) and dev.firmware.move is None
    assert _status(host).duplicates == 3
    # HELLO clears the memory: the same id is a new command again
    host.send(p.Hello(1, 0, p.SCHEMA_HASH, "pytest"))
    host.send(p.CmdStraight(request_id=rid, distance_mm=800, speed_mm_s=300))
    assert [a.result for a in acks(host.step(), rid)] == [R.ACCEPTED]


def test_duplicate_memory_holds_the_last_16_commands() -> None:
    dev, host = session(firmware="model")
    first = host.command(p.CmdSetTelemetryRate, rate_hz=50)
    host.step()
    for _ in range(16):
        host.command(p.ParamGet, param_id=1)
    host.step()
    host.send(p.CmdSetTelemetryRate(request_id=first, rate_hz=50))
    msgs = host.step()
    assert [a.result for a in acks(msgs, first)] == [R.COMPLETED]
    assert dev.firmware.link.duplicates == 0  # forgotten: executed again


def test_refusals_are_remembered_too() -> None:
    dev, host = session(firmware="model")
    rid = host.command(p.CmdStraight, distance_mm=100, speed_mm_s=100)
    assert acks(host.step(), rid)[0].result == R.NOT_CALIBRATED
    calibrate(host)
    host.send(p.CmdStraight(request_id=rid, distance_mm=100, speed_mm_s=100))
    assert acks(host.step(), rid)[0].result == R.NOT_CALIBRATED  # same answer, not re-run
    assert dev.firmware.move is None and dev.firmware.link.duplicates == 1


def test_turn_and_polygon_complete() -> None:
    _dev, host = session()
    calibrate(host)
    rid = host.command(p.CmdTurn, angle_mdeg=-90_000, speed_mm_s=300)
    msgs = run_to_final(host, rid)
    res = next(m for m in msgs if isinstance(m, p.MoveResult))
    assert res.kind == p.MoveKind.TURN and res.result == R.COMPLETED
    assert abs(res.heading_error_mdeg) <= p.PARAMS_BY_NAME["turn_tolerance"].default
    assert res.yaw_mdeg == pytest.approx(-90_000, abs=300)
    rid = host.command(p.CmdPolygon, sides=3, side_mm=300, speed_mm_s=300, closure=1,
                       clockwise=1)
    msgs = run_to_final(host, rid)
    res = next(m for m in msgs if isinstance(m, p.MoveResult))
    assert res.kind == p.MoveKind.POLYGON and res.result == R.COMPLETED
    assert res.segments_done == 6 and res.yaw_mdeg == pytest.approx(-360_000, abs=300)
    assert abs(res.x_mm) < 30 and abs(res.y_mm) < 30
    assert res.distance_mm == pytest.approx(900, abs=20)
    segs = sorted({m.segment for m in msgs if isinstance(m, p.MoveProgress)})
    assert segs == [0, 1, 2, 3, 4, 5]


def test_backwards_straight_and_zero_moves() -> None:
    _dev, host = session(params={"gyro_enabled": 0})
    rid = host.command(p.CmdStraight, distance_mm=-400, speed_mm_s=200)
    res = next(m for m in run_to_final(host, rid) if isinstance(m, p.MoveResult))
    assert res.result == R.COMPLETED and -410 <= res.distance_mm <= -400 and res.x_mm < -390
    for cls, fields in ((p.CmdStraight, {"distance_mm": 0}), (p.CmdTurn, {"angle_mdeg": 0})):
        rid = host.command(cls, speed_mm_s=200, **fields)
        msgs = run_to_final(host, rid, limit=50)
        assert acks(msgs, rid)[-1].result == R.COMPLETED


def test_a_turn_faster_than_the_gyro_range_reports_saturation() -> None:
    _dev, host = session()
    calibrate(host)
    # wheel speed 0.8 m/s on b = 0.4 m: 4 rad/s = 229 deg/s, beyond the +-200 deg/s rails
    rid = host.command(p.CmdTurn, angle_mdeg=720_000, speed_mm_s=800)
    msgs = run_to_final(host, rid)
    sat = [m for m in msgs if isinstance(m, p.Event) and m.code == p.EventCode.GYRO_SATURATED]
    res = next(m for m in msgs if isinstance(m, p.MoveResult))
    assert 1 <= len(sat) <= 1 + res.duration_ms // 1000  # at most one a second
