"""The C firmware is the Python model, bit for bit: fixed command scripts.

Each test runs the same seed and script on ``--firmware model`` and ``--firmware native`` and
compares, period by period, the bytes on the host line and the wheel commands on the motor
link (tests/support/differential.py). Each also checks that the script did what it is meant to
exercise, so a script that silently stopped reaching its case would fail.
"""

from __future__ import annotations

from dataclasses import replace
from itertools import pairwise

import pytest
from differential import Overruns, assert_same, messages

import protocol as p
from firmware_emulator.config import EmulatorConfig
from firmware_emulator.hardware import PlantParams
from firmware_emulator.hardware.gyro import GyroParams
from protocol.framing import encode_raw_frame

R = p.ResultCode
HELLO = p.Hello(p.PROTOCOL_MAJOR, 0, p.SCHEMA_HASH, "diff-test")
BOOT = [(0, HELLO), (2, p.CmdCalibrate(1, 500))]  # calibrated by period ~55


def _results(trace_msgs: list[object], rid: int) -> list[int]:
    return [m.result for m in trace_msgs if isinstance(m, p.Ack) and m.request_id == rid]


def _move_result(trace_msgs: list[object], rid: int) -> p.MoveResult:
    found = [m for m in trace_msgs if isinstance(m, p.MoveResult) and m.request_id == rid]
    assert len(found) == 1, found
    return found[0]


def test_straight() -> None:
    t = assert_same([*BOOT, (60, p.CmdStraight(2, 800, 400))], 500, config=EmulatorConfig(seed=1))
    msgs = messages(t)
    assert _results(msgs, 1)[-1] == R.COMPLETED
    assert _move_result(msgs, 2).result == R.COMPLETED


def test_backwards_straight_without_gyro() -> None:
    cfg = EmulatorConfig(seed=2, params={"gyro_enabled": 0})
    t = assert_same([(0, HELLO), (5, p.CmdStraight(2, -500, 300))], 400, config=cfg)
    assert _move_result(messages(t), 2).result == R.COMPLETED


def test_turn_both_ways() -> None:
    t = assert_same([*BOOT, (60, p.CmdTurn(2, 90_000, 300)), (400, p.CmdTurn(3, -45_000, 200))],
                    750, config=EmulatorConfig(seed=3))
    msgs = messages(t)
    assert _move_result(msgs, 2).result == R.COMPLETED
    assert _move_result(msgs, 3).result == R.COMPLETED


@pytest.mark.slow
@pytest.mark.parametrize(("polygon", "periods", "seed"), [
    pytest.param(p.CmdPolygon(2, 3, 300, 400, 1, 1), 1400, 4, id="with_closure_clockwise"),
    pytest.param(p.CmdPolygon(2, 4, 200, 400, 0, 0), 1560, 5, id="without_closure"),
])
def test_polygon(polygon: p.CmdPolygon, periods: int, seed: int) -> None:
    t = assert_same([*BOOT, (60, polygon)], periods, config=EmulatorConfig(seed=seed))
    res = _move_result(messages(t), 2)
    # a side and a turn per corner
    assert res.result == R.COMPLETED and res.segments_done == 2 * polygon.sides


@pytest.mark.slow
def test_the_papers_10_m_straight_at_0_48_m_s() -> None:
    """The paper's headline run (10 m at 0.48 m/s, calibrated 1 s) over its whole length: the
    pose in um, the encoder counts and the yaw accumulator reach their largest values of any
    script here, where an overflow would part the C from the model's exact integers (the
    chip's run of it, tests/arm, is shorter and leans on this one for the length)."""
    script = [(0, HELLO), (2, p.CmdCalibrate(1, 1000)), (110, p.CmdStraight(2, 10_000, 480))]
    msgs = messages(assert_same(script, 2350, config=EmulatorConfig(seed=1)))
    done = _move_result(msgs, 2)
    assert done.result == R.COMPLETED and abs(done.distance_mm - 10_000) < 20
    end = next(m for m in msgs if isinstance(m, p.SimTruth)
               and m.time_ms > done.duration_ms + 1200)  # the ground truth once it is over
    assert 5_000 < abs(end.y_um) < 200_000  # tens of mm off the line, as the paper's 55 mm


def test_calibration_good_and_moved() -> None:
    t = assert_same(BOOT, 120, config=EmulatorConfig(seed=6))
    assert _results(messages(t), 1) == [R.ACCEPTED, R.COMPLETED]
    shaky = replace(PlantParams(), gyro=GyroParams(noise_density_dps_rt_hz=2.0))
    t = assert_same([(0, HELLO), (2, p.CmdCalibrate(1, 300)), (50, p.CmdStraight(2, 100, 100))],
                    120, config=EmulatorConfig(seed=6, plant=shaky))
    msgs = messages(t)
    assert _results(msgs, 1)[-1] == R.FAILED
    assert any(isinstance(m, p.Event) and m.code == p.EventCode.CALIBRATION_FAILED for m in msgs)
    assert _results(msgs, 2) == [R.NOT_CALIBRATED]


def test_stop_during_a_move_and_during_a_calibration() -> None:
    script = [*BOOT, (60, p.CmdStraight(2, 3000, 500)), (150, p.CmdStop(3)),
              (400, p.CmdCalibrate(4, 2000)), (450, p.CmdStop(5))]
    t = assert_same(script, 520, config=EmulatorConfig(seed=7))
    msgs = messages(t)
    assert _move_result(msgs, 2).result == R.ABORTED_STOP
    assert _results(msgs, 4)[-1] == R.ABORTED_STOP


def test_estop_and_clear() -> None:
    script = [*BOOT, (60, p.CmdTurn(2, 180_000, 400)), (120, p.CmdEstop(3)),
              (130, p.CmdStraight(4, 100, 100)), (140, p.CmdClearEstop(5)), (150, p.CmdEstop(6)),
              (160, p.CmdClearEstop(7)), (260, p.CmdStraight(8, 200, 200))]
    t = assert_same(script, 500, config=EmulatorConfig(seed=8))
    msgs = messages(t)
    assert _move_result(msgs, 2).result == R.ABORTED_ESTOP
    assert _results(msgs, 4) == [R.DENIED_ESTOP]
    assert _move_result(msgs, 8).result == R.COMPLETED


def test_failsafe_during_a_move_and_recovery() -> None:
    script = [*BOOT, (60, p.CmdStraight(2, 5000, 500)), (160, p.CmdTurn(3, 1000, 100)),
              (250, p.CmdStraight(4, 100, 100))]
    t = assert_same(script, 500, config=EmulatorConfig(seed=9), silent=range(100, 200))
    msgs = messages(t)
    assert _move_result(msgs, 2).result == R.ABORTED_FAILSAFE
    assert _results(msgs, 3) == [R.DENIED_FAILSAFE]
    assert any(isinstance(m, p.Event) and m.code == p.EventCode.FAILSAFE_CLEARED for m in msgs)
    assert _move_result(msgs, 4).result == R.COMPLETED


def test_boot_failsafe_without_any_host_frame() -> None:
    assert_same([(30, p.CmdStraight(1, 100, 100))], 120, heartbeat_every=0)


def test_parameter_changes_live_and_at_rest() -> None:
    pid = {"kp": 1, "ti": 2, "td": 3, "pid_a": 4, "dead_zone": 7, "gyro_enabled": 8,
           "wheelbase": 14, "wheel_diameter": 15, "encoder_cpr": 16, "max_du": 17}
    script = [
        *BOOT, (56, p.ParamList(10)), (60, p.CmdTurn(2, 120_000, 300)),
        (80, p.ParamSet(11, pid["kp"], 22_000)), (90, p.ParamSet(12, pid["ti"], 0)),
        (100, p.ParamSet(13, pid["td"], 35)), (105, p.ParamSet(14, pid["dead_zone"], 70)),
        (110, p.ParamSet(15, pid["wheelbase"], 4100)),  # busy: not live-tunable
        (115, p.ParamSet(16, pid["max_du"], 120)), (120, p.ParamSet(9, pid["ti"], 1500)),
        (600, p.ParamSet(17, pid["wheelbase"], 3990)), (602, p.ParamSet(18, pid["wheel_diameter"],
                                                                        15010)),
        (604, p.ParamSet(19, pid["encoder_cpr"], 2000)), (606, p.ParamSet(20, pid["pid_a"], 5)),
        (608, p.ParamSet(21, 99, 5)), (610, p.ParamSet(22, pid["kp"], -1)),
        (612, p.ParamSet(23, pid["kp"], 2_000_000)), (614, p.ParamGet(24, pid["pid_a"])),
        (616, p.ParamGet(25, 77)), (618, p.ParamSet(26, pid["kp"], 22_000)),  # unchanged: no event
        (650, p.CmdStraight(3, 600, 300)), (660, p.ParamSet(27, pid["gyro_enabled"], 0)),
        (1000, p.ParamSet(28, pid["gyro_enabled"], 0)), (1010, p.CmdTurn(4, -60_000, 300)),
    ]
    t = assert_same(script, 1500, config=EmulatorConfig(seed=10))
    msgs = messages(t)
    assert _results(msgs, 10) == [R.ACCEPTED, R.COMPLETED]  # 1.1: PARAM_LIST is long
    assert _results(msgs, 15) == [R.REJECTED_BUSY]
    assert _results(msgs, 17) == _results(msgs, 18) == _results(msgs, 19) == [R.COMPLETED]
    assert _results(msgs, 20) == [R.READ_ONLY] and _results(msgs, 21) == [R.UNKNOWN_PARAM]
    assert _results(msgs, 22) == [R.INVALID_ARGUMENT] == _results(msgs, 23)
    assert _results(msgs, 27) == [R.REJECTED_BUSY] and _results(msgs, 28) == [R.COMPLETED]
    for rid in (2, 3, 4):  # each move ran to its end (the retuned loop may not settle)
        assert _move_result(msgs, rid).result in (R.COMPLETED, R.FAILED)
    assert sum(isinstance(m, p.ParamValue) for m in msgs) > 18


def test_bad_duplicate_and_foreign_frames() -> None:
    good = p.encode_frame(p.CmdStraight(2, 300, 200), 40)
    script = [
        *BOOT,
        (60, good), (61, good),  # a retransmission: answered from memory, counted
        (62, b"\x00" * 3 + bytes(range(1, 200)) + b"\x00"),  # garbage: framing/length/crc
        (63, bytes(range(1, 256)) * 2 + b"\x00"),  # oversized
        (64, encode_raw_frame(1, 0x16, 41, 0, b"\x05\x00\x90\x01", crc_xor=0x55)),  # bad CRC
        (65, encode_raw_frame(2, 0x01, 42, 0, bytes(22))),  # HELLO of major 2: DEVICE_INFO
        (66, encode_raw_frame(2, 0x30, 43, 0, bytes(10))),  # other major version
        (67, encode_raw_frame(1, 0x7E, 44, 0, b"")),  # unknown id
        (68, encode_raw_frame(1, 0x13, 45, 0, b"\x06\x00", length=3)),  # length mismatch
        (69, encode_raw_frame(1, 0x13, 50, 0, b"\x07")),  # short payload: zero-filled
        (70, encode_raw_frame(1, 0x13, 51, 0, b"\x08\x00" + bytes(30))),  # longer: cut
        (71, encode_raw_frame(1, 0x40, 52, 0, bytes(42))),  # a device->host message: ignored
        (72, p.encode_frame(p.CmdTurn(0, 100, 100), 53)),  # request_id 0: invalid
        (73, p.encode_frame(p.CmdTurn(9, 5_000_000, 100), 54)),  # angle out of range
        (74, p.encode_frame(p.CmdPolygon(10, 3, 200, 3000, 1, 0), 55)),  # speed > max_speed
        (75, p.encode_frame(p.CmdCalibrate(11, 99), 56)),  # duration out of range
        (76, Overruns(5)), (300, Overruns(1)),
    ]
    t = assert_same(script, 420, config=EmulatorConfig(seed=11))
    msgs = messages(t)
    assert _results(msgs, 2).count(R.ACCEPTED) == 2  # the duplicate re-sent the latest ACK
    assert sum(isinstance(m, p.DeviceInfo) for m in msgs) == 2
    st = [m for m in msgs if isinstance(m, p.DeviceStatus)][-1]
    assert st.duplicates == 1 and st.crc_errors >= 1 and st.version_errors == 2
    assert st.unknown_ids == 1 and st.length_errors >= 2 and st.uart_overruns == 6
    assert st.seq_gaps > 0


def test_telemetry_rate_changes_and_reset_pose() -> None:
    script = [*BOOT, (56, p.CmdSetTelemetryRate(2, 30)), (80, p.CmdSetTelemetryRate(3, 0)),
              (100, p.CmdSetTelemetryRate(4, 7)), (130, p.CmdResetPose(5)),
              (140, p.CmdStraight(6, 300, 300)), (150, p.CmdResetPose(7)),
              (300, p.CmdSetTelemetryRate(8, 100))]
    t = assert_same(script, 400, config=EmulatorConfig(seed=12))
    msgs = messages(t)
    assert _results(msgs, 7) == [R.REJECTED_BUSY]
    assert sum(isinstance(m, p.Telemetry) for m in msgs) > 100


def test_tx_overflow_with_a_small_buffer_and_a_slow_line() -> None:
    script = [*BOOT, (60, p.ParamList(2)), (61, p.ParamList(3)), (62, p.CmdTurn(4, 30_000, 200))]
    cfg = EmulatorConfig(seed=13, tx_buffer_bytes=300)
    t = assert_same(script, 300, config=cfg, drain=40)
    msgs = messages(t)
    st = [m for m in msgs if isinstance(m, p.DeviceStatus)][-1]
    assert st.tx_overflows > 0
    # dropped and evicted frames never took a sequence number: the line shows no gap
    dec = p.StreamDecoder()
    dec.feed(b"".join(t.host))
    assert dec.stats.seq_gaps == 0 and dec.stats.seq_repeats == 0
    # answers overtook telemetry queued before them (SPEC section 10)
    overtaken = [(a, b) for a, b in pairwise(msgs)
                 if isinstance(a, p.Ack) and isinstance(b, p.Telemetry) and b.time_ms < a.time_ms]
    assert overtaken


def test_a_device_without_gyro_or_closure_and_a_saturated_gyro() -> None:
    cfg = EmulatorConfig(seed=14, capabilities=0x02, serial_number=0xDEADBEEF,
                         params={"gyro_enabled": 0})
    script = [(0, HELLO), (3, p.CmdCalibrate(1, 500)), (5, p.CmdPolygon(2, 3, 200, 300, 1, 0)),
              (7, p.CmdTurn(3, 20_000, 200))]
    msgs = messages(assert_same(script, 200, config=cfg))
    assert _results(msgs, 1) == [R.UNSUPPORTED] == _results(msgs, 2)
    assert [m.serial_number for m in msgs if isinstance(m, p.DeviceInfo)] == [0xDEADBEEF]
    fast = EmulatorConfig(seed=15, params={"max_speed": 2000, "max_accel": 5000})
    script = [*BOOT, (60, p.CmdTurn(2, 720_000, 2000))]
    msgs = messages(assert_same(script, 400, config=fast))
    assert any(isinstance(m, p.Event) and m.code == p.EventCode.GYRO_SATURATED for m in msgs)


def test_protocol_1_1_answers_from_memory_and_a_1_0_device() -> None:
    straight = p.encode_frame(p.CmdStraight(2, 200, 300), 40)
    unknown = encode_raw_frame(1, 0x7E, 41, 0, b"\x01\x02")  # a newer minor version's message
    script = [*BOOT, (56, p.ParamList(3)), (60, straight), (62, unknown),
              (64, p.encode_frame(p.CmdStop(4), 42)), (70, p.encode_frame(p.CmdStop(4), 43)),
              (300, straight),  # the move ended: MOVE_RESULT again, then the final ACK
              (302, p.encode_frame(p.ParamList(3), 44))]
    for minor in (1, 0):
        cfg = EmulatorConfig(seed=16, protocol_minor=minor)
        msgs = messages(assert_same(script, 340, config=cfg))
        results = [m for m in msgs if isinstance(m, p.MoveResult)]
        assert len(results) == (2 if minor else 1), results
        assert [m.proto_minor for m in msgs if isinstance(m, p.DeviceInfo)] == [minor]


def test_gyro_scale_temperature_compensation_and_turn_lead() -> None:
    """The issue-15 parameters, set at boot and by PARAM_SET, on a warming board: the scale's
    Q20 multiply, the TEMP-pin compensation and the feed-forward lead match bit for bit."""
    cfg = EmulatorConfig(seed=7, params={"gyro_scale": 1_043_210, "gyro_tc": 12_345,
                                         "turn_lead": 40})
    script = [*BOOT, (60, p.CmdTurn(2, 180_000, 300)),
              (500, p.ParamSet(3, 19, 987_654)), (505, p.ParamSet(4, 20, -54_321)),
              (510, p.ParamSet(5, 21, 90)), (520, p.CmdTurn(6, -90_000, 300)),
              (800, p.CmdStraight(7, 600, 400))]
    t = assert_same(script, 1100, config=cfg)
    msgs = messages(t)
    assert _move_result(msgs, 2).result == R.COMPLETED
    assert [_results(msgs, k)[-1] for k in (3, 4, 5)] == [R.COMPLETED] * 3
    assert _move_result(msgs, 6).result == R.COMPLETED
    assert _move_result(msgs, 7).result == R.COMPLETED
