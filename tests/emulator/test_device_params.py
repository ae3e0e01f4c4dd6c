"""The parameter store over the protocol (SPEC section 13) and configuration overrides."""

from __future__ import annotations

from typing import Any

import device_session
import pytest

import protocol as p
from firmware_emulator.config import EmulatorConfig
from firmware_emulator.device import Device
from firmware_emulator.errors import ConfigError
from firmware_emulator.simulate import InProcessHost

R = p.ResultCode


def session(**params: int) -> tuple[Device, InProcessHost]:
    return device_session.session(params=params)


def pid(name: str) -> int:
    return p.PARAMS_BY_NAME[name].param_id


def exchange(host: InProcessHost, cls: type[p.Message], periods: int = 1,
             **fields: Any) -> tuple[int, list[p.Message]]:
    rid = host.command(cls, **fields)
    msgs = host.run(periods)
    return rid, [m for m in msgs if getattr(m, "request_id", None) == rid]


def test_param_list_sends_every_parameter_two_per_period_then_the_ack() -> None:
    _dev, host = session()
    rid = host.command(p.ParamList)
    per_period: list[list[p.Message]] = []
    for _ in range(12):
        per_period.append([m for m in host.step() if getattr(m, "request_id", None) == rid])
    values = [m for batch in per_period for m in batch if isinstance(m, p.ParamValue)]
    assert max(sum(isinstance(m, p.ParamValue) for m in b) for b in per_period) == 2
    assert [v.index for v in values] == list(range(len(p.PARAMS)))
    assert [v.param_id for v in values] == [pdef.param_id for pdef in p.PARAMS]
    assert all(v.count == len(p.PARAMS) for v in values)
    flat = [m for b in per_period for m in b]
    assert isinstance(flat[-1], p.Ack) and flat[-1].result == R.COMPLETED
    # 1.1: a long command, so ACCEPTED in the period that handled it, before any value
    assert isinstance(flat[0], p.Ack) and flat[0].result == R.ACCEPTED
    assert isinstance(per_period[0][0], p.Ack)
    assert sum(isinstance(m, p.Ack) for m in flat) == 2
    kp = values[0]
    assert (kp.name, kp.unit, kp.scale_exp, kp.type, kp.read_only) == (
        "kp", "mm/s/deg", -3, p.ParamType.INT, 0)
    assert kp.value == p.PARAMS_BY_NAME["kp"].default
    pa = next(v for v in values if v.name == "pid_a")
    assert pa.read_only == 1 and pa.value > 0


def test_param_get_and_set_with_the_value_in_force_before_the_ack() -> None:
    _dev, host = session()
    _, got = exchange(host, p.ParamGet, param_id=pid("dead_zone"))
    assert isinstance(got[0], p.ParamValue) and got[0].value == 50
    assert isinstance(got[1], p.Ack) and got[1].result == R.COMPLETED
    rid = host.command(p.ParamSet, param_id=pid("kp"), value=9000)
    msgs = host.step()
    mine = [m for m in msgs if getattr(m, "request_id", None) == rid]
    assert isinstance(mine[0], p.ParamValue) and mine[0].value == 9000
    assert isinstance(mine[1], p.Ack) and mine[1].result == R.COMPLETED
    ev = [m for m in msgs if isinstance(m, p.Event) and m.code == p.EventCode.PARAM_CHANGED]
    assert ev and ev[0].value == 9000 and ev[0].text == "kp=9000"
    # the derived gains follow: A = 9 (1 + 10/2000 + 20/10) = 27.045 mm/s/deg
    _, got = exchange(host, p.ParamGet, param_id=pid("pid_a"))
    assert got[0].value == 27045


def test_refusals_unknown_read_only_out_of_range() -> None:
    _dev, host = session()
    _, got = exchange(host, p.ParamGet, param_id=99)
    assert [(type(m).__name__, m.result) for m in got] == [("Ack", R.UNKNOWN_PARAM)]
    _, got = exchange(host, p.ParamSet, param_id=99, value=1)
    assert got[0].result == R.UNKNOWN_PARAM
    _, got = exchange(host, p.ParamSet, param_id=pid("pid_b"), value=1)
    assert got[0].result == R.READ_ONLY
    _, got = exchange(host, p.ParamSet, param_id=pid("dead_zone"), value=10_001)
    assert (got[0].result, got[0].field, got[0].detail) == (R.INVALID_ARGUMENT, 2, 10_000)
    _, got = exchange(host, p.ParamSet, param_id=pid("failsafe_timeout"), value=99)
    assert (got[0].result, got[0].field, got[0].detail) == (R.INVALID_ARGUMENT, 2, 100)
    _, got = exchange(host, p.ParamGet, param_id=pid("failsafe_timeout"))
    assert got[0].value == 500  # unchanged


@pytest.mark.parametrize(("asked", "in_force"), [(100, 100), (50, 50), (30, 33), (40, 33),
                                                 (7, 7), (1, 1), (0, 0), (60, 50)])
def test_telemetry_rate_is_rounded_to_a_divisor_of_the_servo_rate(asked: int,
                                                                  in_force: int) -> None:
    _dev, host = session()
    _, got = exchange(host, p.ParamSet, param_id=pid("telemetry_rate"), value=asked)
    assert got[0].value == in_force
    _, got = exchange(host, p.CmdSetTelemetryRate, rate_hz=asked)
    assert got[0].result == R.COMPLETED


def test_config_overrides_and_their_validation() -> None:
    dev, host = session(gyro_enabled=0, kp=12000)
    assert not dev.firmware.flags & p.StatusFlags.GYRO_ENABLED
    _, got = exchange(host, p.ParamGet, param_id=pid("kp"))
    assert got[0].value == 12000
    with pytest.raises(ConfigError):
        EmulatorConfig(params={"nope": 1})
    with pytest.raises(ConfigError):
        EmulatorConfig(params={"pid_a": 1})
    with pytest.raises(ConfigError):
        EmulatorConfig(params={"kp": -1})
    with pytest.raises(ConfigError):
        EmulatorConfig(transport="carrier pigeon")
