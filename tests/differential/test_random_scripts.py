"""The C firmware is the Python model, bit for bit: random command scripts (hypothesis).

Scripts mix every command with values inside and outside their ranges, parameter changes,
duplicates (a remembered request_id), broken frames, random bytes, UART overruns and silences
that provoke failsafe. Seeded and bounded: the same examples every run.
"""

from __future__ import annotations

import pytest
from differential import Overruns, assert_same, first_difference, run
from hypothesis import HealthCheck, given, seed, settings
from hypothesis import strategies as st

import protocol as p
from firmware_emulator.config import EmulatorConfig
from protocol.framing import encode_raw_frame

HELLO = p.Hello(p.PROTOCOL_MAJOR, 0, p.SCHEMA_HASH, "hypothesis")
PERIODS = 360

rid = st.integers(0, 12)  # small: duplicates and request_id 0 happen
speed = st.integers(0, 900)
param_ids = st.sampled_from([pdef.param_id for pdef in p.PARAMS] + [0, 99])


def _param_value(pid: int) -> st.SearchStrategy[int]:
    pdef = next((pdef for pdef in p.PARAMS if pdef.param_id == pid), None)
    if pdef is None:
        return st.integers(-5, 5)
    lo, hi = max(pdef.min, -(1 << 31)), min(pdef.max, (1 << 31) - 1)
    span = max(1, (hi - lo) // 8)
    return st.integers(max(-(1 << 31), lo - 2), min((1 << 31) - 1, lo + span)) | st.just(
        pdef.default)


params = param_ids.flatmap(lambda pid: st.builds(p.ParamSet, rid, st.just(pid),
                                                 _param_value(pid)))
commands = st.one_of(
    st.builds(p.CmdStraight, rid, st.integers(-1500, 1500), speed),
    st.builds(p.CmdTurn, rid, st.integers(-200_000, 200_000), speed),
    st.builds(p.CmdPolygon, rid, st.integers(2, 5), st.integers(90, 300), speed,
              st.integers(0, 2), st.integers(0, 1)),
    st.builds(p.CmdStop, rid), st.builds(p.CmdEstop, rid), st.builds(p.CmdClearEstop, rid),
    st.builds(p.CmdCalibrate, rid, st.integers(90, 700)),
    st.builds(p.CmdSetTelemetryRate, rid, st.integers(0, 120)),
    st.builds(p.CmdResetPose, rid), st.builds(p.ParamList, rid),
    st.builds(p.ParamGet, rid, param_ids), params, st.just(HELLO),
)
junk = st.one_of(
    st.binary(min_size=1, max_size=60),
    st.builds(lambda v, i, payload: encode_raw_frame(v, i, 7, 0, payload), st.integers(0, 3),
              st.integers(0, 0x60), st.binary(max_size=30)),
    st.builds(Overruns, st.integers(1, 40)),
)
actions = st.one_of(commands, commands, commands, junk)
scripts = st.lists(st.tuples(st.integers(1, PERIODS - 1), actions), max_size=25)


@pytest.mark.slow
@seed(20261217)
@settings(max_examples=25, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(script=scripts, plant_seed=st.integers(0, 3), start=st.sampled_from([None, 2, 60]),
       silent=st.sampled_from([None, range(120, 220)]))
def test_random_scripts_agree(script: list, plant_seed: int, start: int | None,
                              silent: range | None) -> None:
    boot = [(0, HELLO)] + ([(start, p.CmdCalibrate(200, 400))] if start is not None else [])
    assert_same(boot + script, PERIODS, config=EmulatorConfig(seed=plant_seed), silent=silent)


def test_the_harness_finds_and_names_a_difference() -> None:
    script = [(0, HELLO), (2, p.CmdCalibrate(1, 300))]
    a = run("model", script, 80, config=EmulatorConfig(seed=1))
    b = run("model", script, 80, config=EmulatorConfig(seed=2))  # another gyro unit
    diff = first_difference(a, b)
    assert diff is not None and diff.startswith("period ")
    # the first frame that tells the two gyro units apart: the true bias in SIM_TRUTH, after
    # period 0's control frames (boot EVENTs, DEVICE_INFO, HEARTBEAT, DEVICE_STATUS)
    assert "frame 7: SIM_TRUTH.gyro_bias_mdeg_s: model " in diff, diff


@seed(11)
@settings(max_examples=30, deadline=None, derandomize=True)
@given(name=st.binary(min_size=0, max_size=16) | st.text(max_size=8).map(
    lambda t: t.encode("utf-8")[:16]))
def test_hello_host_names_of_any_bytes_agree(name: bytes) -> None:
    # the HANDSHAKE event's text: UTF-8 decoded with replacement characters, cut at 40 bytes
    payload = bytes([p.PROTOCOL_MAJOR, 0]) + p.SCHEMA_HASH.to_bytes(4, "little") + name.ljust(
        16, b"\x00")
    assert_same([(0, encode_raw_frame(p.PROTOCOL_MAJOR, 0x01, 0, 0, payload))], 3)
