"""The ARM image on the emulated LPC2294 against the native build of the same C: identical
frames on the host line (but the fields that differ by design, see
tests/support/arm_differential.py) and identical wheel commands, with their ticks, on the motor
link, moves included.

Moves are identical because on the chip the wheel command leaves inside the servo period's
first 100 us tick, where the model puts it ("commands leave at the period's start"): the core
sends it before it encodes the period's answers and integrates the poses, the divisions on the
way to it are 32-bit ones, and host bytes reach UART0 while the main loop has idle ticks to
decode them (firmware/README.md, "Interrupts"). The heaviest command period of these scripts
reaches the command about 3,800 instructions after the tick, of the 4,000 that fit it at the
assumed 1.5 cycles per instruction; a period whose work took longer would show here as a
command one tick late, named with its period.
"""

from __future__ import annotations

from dataclasses import replace

import pytest
from arm_differential import (
    arm_messages,
    assert_same_as_native,
    by_kind,
    first_difference,
    run_arm,
)
from differential import run as run_device

import protocol as p
from firmware_emulator.arm import DEFAULT_ELF
from firmware_emulator.config import EmulatorConfig
from firmware_emulator.hardware import PlantParams, TemperatureParams
from protocol.framing import encode_raw_frame

HELLO = p.Hello(p.PROTOCOL_MAJOR, 0, p.SCHEMA_HASH, "arm-diff")
BOOT = [(0, HELLO), (2, p.CmdCalibrate(1, 500))]
R = p.ResultCode

pytestmark = pytest.mark.skipif(not DEFAULT_ELF.exists(),
                                reason="no ARM image: `make firmware` builds it")


def _results(trace: object, rid: int) -> list[int]:
    return [m.result for m in arm_messages(trace) if isinstance(m, p.Ack) and m.request_id == rid]


def _move_result(trace: object, rid: int) -> p.MoveResult:
    found = [m for m in arm_messages(trace) if isinstance(m, p.MoveResult) and m.request_id == rid]
    assert len(found) == 1, found
    return found[0]


def test_device_info_names_the_board_and_build() -> None:
    _, arm = assert_same_as_native([(0, HELLO)], 5, config=EmulatorConfig(seed=1))
    info = [m for m in arm_messages(arm) if isinstance(m, p.DeviceInfo)]
    assert len(info) == 1
    assert info[0].board == "LPC2294"
    assert info[0].serial_number == arm.device.image.build_id


@pytest.mark.slow
def test_calibration_params_and_bad_frames() -> None:
    rate = p.PARAMS_BY_NAME["telemetry_rate"].param_id
    kp = p.PARAMS_BY_NAME["kp"].param_id
    script = [*BOOT, (58, p.ParamSet(5, rate, 50)), (60, p.ParamGet(6, kp)),
              (62, b"\x07garbage\x00"), (64, encode_raw_frame(1, 0x7E, 3, 0, b"\x01\x02")),
              (66, p.CmdSetTelemetryRate(7, 10)), (68, p.ParamSet(8, kp, -5))]
    _, arm = assert_same_as_native(script, 90, config=EmulatorConfig(seed=4))
    acks = {m.request_id: m.result for m in arm_messages(arm) if isinstance(m, p.Ack)}
    assert acks[1] == p.ResultCode.COMPLETED  # the calibration finished
    assert acks[5] == p.ResultCode.COMPLETED and acks[8] != p.ResultCode.COMPLETED


@pytest.mark.slow
def test_straight_and_its_first_wheel_command_in_the_periods_first_tick() -> None:
    _, arm = assert_same_as_native([*BOOT, (60, p.CmdStraight(2, 300, 400))], 120,
                                   config=EmulatorConfig(seed=1))
    first = next(e for period in arm.motor for e in period)
    assert first[:2] == ("command", 6000)  # period 60's first tick, as the model's
    stats = arm.device.stats()
    # nothing reached the plant after its block was stepped: no rewind, nothing late
    assert stats["rewinds"] == 0 and stats["late_commands"] == 0


@pytest.mark.slow
def test_turn_estop_clear_straight_stop_and_pose_reset() -> None:
    script = [*BOOT, (60, p.CmdTurn(2, 90_000, 300)), (100, p.CmdEstop(3)),
              (105, p.CmdStraight(4, 100, 100)), (110, p.CmdClearEstop(5)),
              (115, p.CmdSetTelemetryRate(6, 100)), (120, p.CmdStraight(7, 2000, 400)),
              (150, p.CmdStop(8)), (190, p.CmdResetPose(9))]
    native, _ = assert_same_as_native(script, 220, config=EmulatorConfig(seed=8))
    assert _move_result(native, 2).result == R.ABORTED_ESTOP
    assert _results(native, 4) == [R.DENIED_ESTOP]
    assert _move_result(native, 7).result == R.ABORTED_STOP
    assert _results(native, 9)  # answered (busy or done, the same on both)


@pytest.mark.slow
def test_polygon_and_failsafe_during_a_move() -> None:
    script = [*BOOT, (60, p.CmdPolygon(2, 3, 300, 400, 1, 1)), (900, p.CmdStraight(3, 300, 400))]
    native, _ = assert_same_as_native(script, 1100, config=EmulatorConfig(seed=9),
                                      silent=range(600, 700))  # no heartbeat: failsafe
    polygon = _move_result(native, 2)
    assert polygon.result == R.ABORTED_FAILSAFE and polygon.segments_done >= 2
    assert _move_result(native, 3).result == R.COMPLETED


@pytest.mark.slow
def test_a_calibrated_2_m_straight_at_0_48_m_s_ends_where_natives_does() -> None:
    """A straight at the paper's speed, calibrated 1 s as its headline run: the same move
    result and the same ground truth at the end, so the same deviation from the line, as
    native. 2 m, not the paper's 10: what the chip could change, its timing (the command in
    its period's first tick, UART0's FIFO, the interrupts) and the C on a 32-bit target, is
    the same in each of a straight's periods, and the start, the ramps, the stop and the rest
    after it are all here; what grows with the distance (the pose in um, the encoder counts,
    the yaw accumulator) is the model's exact-integer arithmetic in the C over the whole 10 m
    (tests/differential/test_fixed_scripts.py), at a seventh of the chip's cost."""
    script = [(0, HELLO), (2, p.CmdCalibrate(1, 1000)), (110, p.CmdStraight(2, 2_000, 480))]
    native, arm = assert_same_as_native(script, 800, config=EmulatorConfig(seed=1))
    done = _move_result(native, 2)
    assert done.result == R.COMPLETED and abs(done.distance_mm - 2_000) < 20
    assert _move_result(arm, 2) == done

    def truth_after(trace: object) -> p.SimTruth:  # the ground truth once the move is over
        return next(m for m in arm_messages(trace) if isinstance(m, p.SimTruth)
                    and m.time_ms > done.duration_ms + 1200)

    end = truth_after(native)
    assert truth_after(arm) == end
    assert end.y_um != 0 and end.left_mm_s == end.right_mm_s == 0  # off the line, at rest


def test_a_difference_is_named_with_its_period_frame_and_field() -> None:
    script = [*BOOT]
    native = run_device("native", script, 5, config=EmulatorConfig(seed=1))
    arm = run_arm(script, 5, config=EmulatorConfig(seed=2), drain=5)  # another plant
    diff = first_difference(native, arm)
    assert diff is not None
    assert "period" in diff and "SIM_TRUTH." in diff, diff


@pytest.mark.slow
def test_temperature_compensation_reads_the_temp_pin_as_native() -> None:
    """gyro_tc corrects the null by the TEMP pin's change since the calibration. The board
    reads the pin on AIN2 once a period and holds the rate codes meanwhile; the plant gives
    native the same schedule, so a fast warm-up (its TEMP codes moving every period) gives
    identical telemetry, and a yaw the compensation visibly changes."""
    warm = PlantParams(temperature=TemperatureParams(warmup_c=15.0, warmup_tau_s=20.0))
    cfg = EmulatorConfig(seed=5, plant=warm, params={"gyro_tc": 200_000})
    _, arm = assert_same_as_native(BOOT, 200, config=cfg)
    ads = arm.device.stats()["ads1256"]
    assert ads["previous_reads"] >= 195  # one TEMP conversion a period (RDATA after the switch)
    plain = run_device("native", BOOT, 200, config=replace(cfg, params={}))

    def last_yaw(trace: object) -> int:
        return [m for m in arm_messages(trace) if isinstance(m, p.Telemetry)][-1].yaw_mdeg

    assert abs(last_yaw(arm) - last_yaw(plain)) > 10  # the compensation acted


@pytest.mark.slow
def test_rest_between_activities_ends_where_natives_does() -> None:
    """The gyro drift and the warm-up carry over the rest between activities, counted from
    the end of the last one: the board reports the core's state after each period (sim port)
    so that the chip's device ends the rest where native's does, here at the end of the first
    calibration, not at boot."""
    script = [*BOOT, (1040, p.CmdCalibrate(2, 500))]
    cfg = EmulatorConfig(seed=2)
    native = run_device("native", script, 1060, config=cfg)  # the second one still runs
    arm = run_arm(script, 1060, config=cfg, drain=0)  # both plants stop at the same tick
    dn, da = native.device, arm.device
    assert da._rest_from == dn._rest_from  # noqa: SLF001 - (tick, drift, thermal tick)
    assert 10_000 > dn._rest_from[0] > 5_000  # noqa: SLF001 - the first calibration's end
    assert da.plant.gyro.drift_dps == dn.plant.gyro.drift_dps  # carried over no counted rest
    fn = [m for m in arm_messages(native) if getattr(m, "time_ms", 0) < 10_400]
    fa = [m for m in arm_messages(arm) if getattr(m, "time_ms", 0) < 10_400]
    assert by_kind(fn) == by_kind(fa)
