"""Failsafe (SPEC section 7) in device time and the latched emergency stop (section 8)."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import protocol as p
from firmware_emulator.config import EmulatorConfig
from firmware_emulator.device import Device
from firmware_emulator.simulate import InProcessHost

R = p.ResultCode


def device(firmware: str | None = None, **params: int) -> tuple[Device, InProcessHost]:
    cfg = EmulatorConfig(transport="messages", seed=5, params={"gyro_enabled": 0, **params})
    dev = Device(cfg if firmware is None else replace(cfg, firmware=firmware))
    return dev, InProcessHost(dev, heartbeats=False)


def answer(host: InProcessHost, cls: type[p.Message], **fields: Any) -> p.Ack:
    rid = host.command(cls, **fields)
    return next(m for m in host.step() if isinstance(m, p.Ack) and m.request_id == rid)


def events(msgs: list[p.Message], code: p.EventCode) -> list[p.Event]:
    return [m for m in msgs if isinstance(m, p.Event) and m.code == code]


def test_failsafe_at_boot_until_the_first_hello_or_heartbeat() -> None:
    dev, host = device()
    host.step()
    fw = dev.firmware
    assert fw.state == p.MoveState.FAILSAFE and fw.flags & p.StatusFlags.FAILSAFE
    # moves, calibration and pose reset are refused; parameter commands are not
    assert answer(host, p.CmdStraight, distance_mm=100, speed_mm_s=100).result == R.DENIED_FAILSAFE
    assert answer(host, p.CmdCalibrate, duration_ms=100).result == R.DENIED_FAILSAFE
    assert answer(host, p.CmdResetPose).result == R.DENIED_FAILSAFE
    assert answer(host, p.ParamGet, param_id=1).result == R.COMPLETED
    assert answer(host, p.CmdStop).result == R.COMPLETED
    assert answer(host, p.CmdSetTelemetryRate, rate_hz=10).result == R.COMPLETED
    # a stale command does not clear failsafe; a HEARTBEAT does
    assert fw.failsafe
    host.send(p.Heartbeat(0, 0, 0, 0))
    msgs = host.step()
    assert len(events(msgs, p.EventCode.FAILSAFE_CLEARED)) == 1
    assert fw.state == p.MoveState.IDLE and fw.failsafe_events == 0  # boot is not an "entry"
    assert answer(host, p.CmdStraight, distance_mm=100, speed_mm_s=100).result == R.ACCEPTED


def _periods_until_failsafe(host: InProcessHost, limit: int = 2000) -> tuple[int, list[p.Message]]:
    for k in range(1, limit):
        msgs = host.step()
        if events(msgs, p.EventCode.FAILSAFE_ENTERED):
            return k, msgs
    raise AssertionError("failsafe never entered")


def test_failsafe_timeout_in_device_time_and_recovery_by_heartbeat() -> None:
    dev, host = device()
    host.send(p.Hello(1, 0, p.SCHEMA_HASH, "pytest"))
    host.step()  # handled at t = 0
    k, msgs = _periods_until_failsafe(host)
    # the frame arrived at t = 0 ms; at t = 500 ms (the 50th period after it) failsafe starts
    assert dev.time_ms - 10 == 500 and k == 50
    fw = dev.firmware
    assert fw.state == p.MoveState.FAILSAFE and fw.failsafe_events == 1
    assert events(msgs, p.EventCode.FAILSAFE_ENTERED)[0].value == 1
    # it keeps sending telemetry and heartbeats
    later = host.run(20)
    assert any(isinstance(m, p.Heartbeat) for m in later)
    host.send(p.Heartbeat(dev.time_ms, dev.time_ms, 0, 0))
    assert events(host.step(), p.EventCode.FAILSAFE_CLEARED)
    assert fw.state == p.MoveState.IDLE


def test_any_valid_frame_keeps_failsafe_away_and_the_timeout_is_a_parameter() -> None:
    dev, host = device(failsafe_timeout=1000)
    host.send(p.Hello(1, 0, p.SCHEMA_HASH, "pytest"))
    host.step()
    for _ in range(9):  # a PARAM_GET every 900 ms is enough at a 1 s timeout
        host.run(89)
        host.command(p.ParamGet, param_id=1)
        host.step()
    assert not dev.firmware.failsafe
    k, _ = _periods_until_failsafe(host)
    assert k == 100


def test_failsafe_aborts_a_move_and_stops_the_wheels_at_once() -> None:
    dev, host = device("model")
    host.heartbeats = True
    host.send(p.Hello(1, 0, p.SCHEMA_HASH, "pytest"))
    host.step()
    rid = host.command(p.CmdStraight, distance_mm=5000, speed_mm_s=400)
    host.run(150)
    host.heartbeats = False  # the host is gone
    k, msgs = _periods_until_failsafe(host)
    assert k <= 51
    fw = dev.firmware
    assert (fw.cmd_left, fw.cmd_right) == (0, 0)
    res = [m for m in msgs if isinstance(m, p.MoveResult) and m.request_id == rid]
    final = [m for m in msgs if isinstance(m, p.Ack) and m.request_id == rid]
    assert res[0].result == R.ABORTED_FAILSAFE and final[-1].result == R.ABORTED_FAILSAFE
    assert msgs.index(res[0]) < msgs.index(final[-1])
    host.run(200)
    assert dev.truth.left_m_s == 0.0 and dev.truth.right_m_s == 0.0


def test_estop_latches_cuts_and_is_released_only_by_clear_estop() -> None:
    dev, host = device()
    host.heartbeats = True
    host.send(p.Hello(1, 0, p.SCHEMA_HASH, "pytest"))
    host.step()
    rid = host.command(p.CmdStraight, distance_mm=5000, speed_mm_s=400)
    host.run(150)
    est = host.command(p.CmdEstop)
    msgs = host.step()
    fw = dev.firmware
    assert dev.plant.motor.setpoint_mm_s == (0.0, 0.0)  # cut without a ramp
    mine = [m for m in msgs if getattr(m, "request_id", None) in (rid, est)]
    kinds = [(type(m).__name__, m.request_id, m.result) for m in mine]
    assert kinds == [("MoveResult", rid, R.ABORTED_ESTOP), ("Ack", rid, R.ABORTED_ESTOP),
                     ("Ack", est, R.COMPLETED)]
    assert events(msgs, p.EventCode.ESTOP_LATCHED)
    assert fw.state == p.MoveState.ESTOP and fw.flags & p.StatusFlags.ESTOP
    # refused while latched; stop, parameters and rate are accepted
    assert answer(host, p.CmdStraight, distance_mm=100, speed_mm_s=100).result == R.DENIED_ESTOP
    assert answer(host, p.CmdCalibrate, duration_ms=100).result == R.DENIED_ESTOP
    assert answer(host, p.CmdResetPose).result == R.DENIED_ESTOP
    assert answer(host, p.CmdStop).result == R.COMPLETED
    assert answer(host, p.CmdEstop).result == R.COMPLETED  # a second estop is harmless
    assert answer(host, p.ParamSet, param_id=p.PARAMS_BY_NAME["kp"].param_id,
                  value=7000).result == R.COMPLETED
    assert answer(host, p.CmdSetTelemetryRate, rate_hz=20).result == R.COMPLETED
    host.run(100)
    assert fw.state == p.MoveState.ESTOP  # still latched
    clear = host.command(p.CmdClearEstop)
    msgs = host.step()
    assert [m.result for m in msgs if isinstance(m, p.Ack) and m.request_id == clear] == [
        R.COMPLETED]
    assert events(msgs, p.EventCode.ESTOP_CLEARED) and fw.state == p.MoveState.IDLE
    assert answer(host, p.CmdStraight, distance_mm=100, speed_mm_s=100).result == R.ACCEPTED


def test_estop_is_checked_before_failsafe() -> None:
    dev, host = device("model")
    host.send(p.Hello(1, 0, p.SCHEMA_HASH, "pytest"))
    host.step()
    answer(host, p.CmdEstop)
    host.run(60)  # failsafe too by now
    assert dev.firmware.failsafe and dev.firmware.estop
    assert dev.firmware.state == p.MoveState.ESTOP
    assert answer(host, p.CmdStraight, distance_mm=100, speed_mm_s=100).result == R.DENIED_ESTOP
