"""The ARM image on the emulated LPC2294 against the native build of the same C: identical
frames on the host line (but DEVICE_INFO's board and build id) and identical wheel commands,
with their ticks, on the motor link (tests/support/arm_differential.py).

Moves are the known exception, and the test says why: in a period that handles a command the
C firmware executes about 7,100 instructions from the timer match to its wheel command
(decoding the frames, encoding the ACK, starting the move), 178 us at the assumed 1.5 cycles
per instruction: on the chip the motor frame starts one 100 us tick later than the model's
"commands leave at the period's start", and the emulated plant sees that.
"""

from __future__ import annotations

import pytest
from arm_differential import arm_messages, assert_same_as_native, first_difference, run_arm
from differential import run as run_device

from firmware_emulator.arm import DEFAULT_ELF
from firmware_emulator.config import EmulatorConfig
from protocol import (
    PARAMS_BY_NAME,
    PROTOCOL_MAJOR,
    SCHEMA_HASH,
    Ack,
    CmdCalibrate,
    CmdSetTelemetryRate,
    CmdStraight,
    DeviceInfo,
    Hello,
    ParamGet,
    ParamSet,
    ResultCode,
)
from protocol.framing import encode_raw_frame

HELLO = Hello(PROTOCOL_MAJOR, 0, SCHEMA_HASH, "arm-diff")
BOOT = [(0, HELLO), (2, CmdCalibrate(1, 500))]

pytestmark = pytest.mark.skipif(not DEFAULT_ELF.exists(),
                                reason="no ARM image: `make firmware` builds it")


def test_device_info_names_the_board_and_build() -> None:
    _, arm = assert_same_as_native([(0, HELLO)], 5, config=EmulatorConfig(seed=1))
    info = [m for m in arm_messages(arm) if isinstance(m, DeviceInfo)]
    assert len(info) == 1
    assert info[0].board == "LPC2294"
    assert info[0].serial_number == arm.device.image.build_id


@pytest.mark.slow
def test_calibration_params_and_bad_frames() -> None:
    rate = PARAMS_BY_NAME["telemetry_rate"].param_id
    kp = PARAMS_BY_NAME["kp"].param_id
    script = [*BOOT, (58, ParamSet(5, rate, 50)), (60, ParamGet(6, kp)),
              (62, b"\x07garbage\x00"), (64, encode_raw_frame(1, 0x7E, 3, 0, b"\x01\x02")),
              (66, CmdSetTelemetryRate(7, 10)), (68, ParamSet(8, kp, -5))]
    _, arm = assert_same_as_native(script, 90, config=EmulatorConfig(seed=4))
    acks = {m.request_id: m.result for m in arm_messages(arm) if isinstance(m, Ack)}
    assert acks[1] == ResultCode.COMPLETED  # the calibration finished
    assert acks[5] == ResultCode.COMPLETED and acks[8] != ResultCode.COMPLETED


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="the command period's work outlasts the first tick on "
                                       "the chip: the motor frame starts a tick late (see "
                                       "the module docstring)")
def test_straight() -> None:
    assert_same_as_native([*BOOT, (60, CmdStraight(2, 300, 400))], 120,
                          config=EmulatorConfig(seed=1))


@pytest.mark.slow
def test_straight_differs_only_by_the_command_tick() -> None:
    """What the xfail above is about, pinned down: everything is identical until the move's
    first wheel command, which starts one tick later on the chip."""
    script = [*BOOT, (60, CmdStraight(2, 300, 400))]
    cfg = EmulatorConfig(seed=1)
    native = run_device("native", script, 62, config=cfg)
    arm = run_arm(script, 62, config=cfg)
    mn = [e for p in native.motor for e in p]
    ma = [e for p in arm.motor for e in p]
    assert mn[0][:2] == ("command", 6000)
    assert ma[0] == (mn[0][0], 6001, *mn[0][2:])  # the same command, at its true tick
    diff = first_difference(native, arm)
    assert diff is not None
    # the host line is the same up to the move's first period
    fn = [m for m in arm_messages(native) if getattr(m, "time_ms", 0) < 600]
    fa = [m for m in arm_messages(arm) if getattr(m, "time_ms", 0) < 600]
    assert [_norm(m) for m in fn] == [_norm(m) for m in fa]


def _norm(m: object) -> object:
    return m._replace(board="", serial_number=0) if isinstance(m, DeviceInfo) else m
