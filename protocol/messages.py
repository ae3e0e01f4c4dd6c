"""The message table of protocol v1: the single source of the wire format.

Each class is one message type. Field order is wire order; within a major version fields are only
ever appended, each marked with the minor version that added it (``since``, default 1.0).
Names carry their unit (``distance_mm``); ``to_si()``/``from_si()`` convert.
Sign conventions (REP-103): x forward, y left, yaw counter-clockwise positive.
"""

from __future__ import annotations

import math

from protocol.enums import MoveKind, MoveState, ResultCode
from protocol.schema import Direction, Message, message, wire

MM = 1e-3
UM = 1e-6
MDEG = math.pi / 180e3  # rad per millidegree
MS = 1e-3

TO_DEVICE = Direction.TO_DEVICE
TO_HOST = Direction.TO_HOST
BOTH = Direction.BOTH


def _request_id() -> object:
    return wire("u16", "", "Host-chosen id of this request, echoed by ACK; 0 is reserved.",
                min=1, max=0xFFFF)


# --- handshake and liveness -------------------------------------------------------------------


@message(0x01, TO_DEVICE, frozen=True)
class Hello(Message):
    """Opens a session. The device answers DEVICE_INFO whatever the version fields say.

    Clears the device's duplicate-suppression table and its failsafe. Layout frozen across all
    major versions, so a version mismatch can always be reported as such.
    """

    proto_major: int = wire("u8", "", "Host's protocol major version.")
    proto_minor: int = wire("u8", "", "Host's protocol minor version.")
    schema_hash: int = wire("u32", "", "Host's schema hash of the message table (see §Versioning).")
    host_name: str = wire("char[16]", "", "Host software name, UTF-8, NUL-padded.")


@message(0x02, TO_HOST, frozen=True)
class DeviceInfo(Message):
    """The device's answer to HELLO: who it is and what it speaks. Layout frozen across versions."""

    proto_major: int = wire("u8", "", "Device's protocol major version.")
    proto_minor: int = wire("u8", "", "Device's protocol minor version.")
    schema_hash: int = wire("u32", "", "Device's schema hash of the message table.")
    capabilities: int = wire("u32", "", "Capability bit set (see Capability).")
    fw_major: int = wire("u8", "", "Firmware version, major.")
    fw_minor: int = wire("u8", "", "Firmware version, minor.")
    fw_patch: int = wire("u8", "", "Firmware version, patch.")
    servo_period_us: int = wire("u16", "us", "Servo (control and telemetry) period.",
                                scale=1e-6, si_unit="s", min=1000, max=50000)
    serial_number: int = wire("u32", "", "Board serial number (0 if none).")
    firmware_name: str = wire("char[16]", "", "Firmware name, UTF-8, NUL-padded.")
    board: str = wire("char[16]", "", "Board name, UTF-8, NUL-padded.")


@message(0x03, BOTH)
class Heartbeat(Message):
    """Liveness, both ways, every 100 ms. The host's heartbeat also clears failsafe."""

    time_ms: int = wire("u32", "ms", "Sender's clock (device: time since boot).", scale=MS,
                        si_unit="s")
    echo_time_ms: int = wire("u32", "ms", "Latest time_ms the sender has received from its peer.",
                             scale=MS, si_unit="s")
    state: int = wire("u8", "", "Device: its MoveState. Host: 0.", enum=MoveState, max=7)
    flags: int = wire("u8", "", "Device: its StatusFlags. Host: 0.")


# --- commands (each answered by ACK) ----------------------------------------------------------


@message(0x10, TO_DEVICE, command=True, retry_safe=True)
class CmdStraight(Message):
    """Drive straight along the current heading (gyro-held unless gyro_enabled is 0)."""

    request_id: int = _request_id()
    distance_mm: int = wire("i32", "mm", "Distance to travel; negative drives backwards.",
                            scale=MM, si_unit="m", min=-100_000, max=100_000)
    speed_mm_s: int = wire("u16", "mm/s", "Cruise speed of the robot's centre.", scale=MM,
                           si_unit="m/s", min=1, max=2000)


@message(0x11, TO_DEVICE, command=True, retry_safe=True)
class CmdTurn(Message):
    """Turn on the spot by a fixed angle relative to the current heading."""

    request_id: int = _request_id()
    angle_mdeg: int = wire("i32", "mdeg", "Angle to turn; positive is counter-clockwise (left).",
                           scale=MDEG, si_unit="rad", min=-3_600_000, max=3_600_000)
    speed_mm_s: int = wire("u16", "mm/s", "Wheel surface speed during the turn.", scale=MM,
                           si_unit="m/s", min=1, max=2000)


@message(0x12, TO_DEVICE, command=True, retry_safe=True)
class CmdPolygon(Message):
    """Drive a regular polygon: `sides` straight sides joined by turns of 360/sides degrees."""

    request_id: int = _request_id()
    sides: int = wire("u8", "", "Number of sides.", min=3, max=24)
    side_mm: int = wire("u32", "mm", "Length of each side.", scale=MM, si_unit="m", min=100,
                        max=100_000)
    speed_mm_s: int = wire("u16", "mm/s", "Cruise speed on the sides and wheel speed in turns.",
                           scale=MM, si_unit="m/s", min=1, max=2000)
    closure: int = wire("u8", "", "1: carry heading errors into the turns (eq. 17); 0: plain.",
                        min=0, max=1)
    clockwise: int = wire("u8", "", "0: turn left at corners (counter-clockwise); 1: right.",
                          min=0, max=1)


@message(0x13, TO_DEVICE, command=True, retry_safe=True)
class CmdStop(Message):
    """Decelerate to rest at the acceleration limit and end the current move (ABORTED_STOP)."""

    request_id: int = _request_id()


@message(0x14, TO_DEVICE, command=True, retry_safe=True)
class CmdEstop(Message):
    """Emergency stop: wheel setpoints to zero at once, latched until CMD_CLEAR_ESTOP."""

    request_id: int = _request_id()


@message(0x15, TO_DEVICE, command=True, retry_safe=True)
class CmdClearEstop(Message):
    """Release a latched emergency stop. The robot stays at rest."""

    request_id: int = _request_id()


@message(0x16, TO_DEVICE, command=True, retry_safe=True)
class CmdCalibrate(Message):
    """Measure the gyro null at rest over `duration_ms` (the robot must not move)."""

    request_id: int = _request_id()
    duration_ms: int = wire("u16", "ms", "Averaging time at rest.", scale=MS, si_unit="s",
                            min=100, max=60_000)


@message(0x17, TO_DEVICE, command=True, retry_safe=True)
class CmdSetTelemetryRate(Message):
    """Set the TELEMETRY (and SIM_TRUTH) rate; the same as setting parameter telemetry_rate."""

    request_id: int = _request_id()
    rate_hz: int = wire("u16", "Hz", "Telemetry rate; 0 turns telemetry off. Sent every "
                        "round(100/rate)-th servo period.", min=0, max=100)


@message(0x18, TO_DEVICE, command=True, retry_safe=True)
class CmdResetPose(Message):
    """Zero the odometry pose and the integrated yaw (only at rest)."""

    request_id: int = _request_id()


# --- parameters -------------------------------------------------------------------------------


@message(0x20, TO_DEVICE, command=True, retry_safe=True)
class ParamList(Message):
    """Ask for every parameter: one PARAM_VALUE each, then ACK COMPLETED."""

    request_id: int = _request_id()


@message(0x21, TO_DEVICE, command=True, retry_safe=True)
class ParamGet(Message):
    """Ask for one parameter: PARAM_VALUE, then ACK COMPLETED (or UNKNOWN_PARAM)."""

    request_id: int = _request_id()
    param_id: int = wire("u8", "", "Parameter id (see §Parameters).", min=1, max=255)


@message(0x22, TO_DEVICE, command=True, retry_safe=True)
class ParamSet(Message):
    """Set one parameter: PARAM_VALUE with the value now in force, then ACK COMPLETED."""

    request_id: int = _request_id()
    param_id: int = wire("u8", "", "Parameter id (see §Parameters).", min=1, max=255)
    value: int = wire("i32", "", "New raw value (value * 10^scale_exp in the parameter's unit).")


@message(0x23, TO_HOST)
class ParamValue(Message):
    """One parameter: its id, name, type, range and value."""

    request_id: int = wire("u16", "", "The request it answers; 0 if unsolicited.")
    param_id: int = wire("u8", "", "Parameter id.", min=1, max=255)
    index: int = wire("u8", "", "Position in the device's list (0-based).")
    count: int = wire("u8", "", "Number of parameters the device has.")
    type: int = wire("u8", "", "ParamType.", max=2)
    scale_exp: int = wire("i8", "", "Decimal exponent: SI-ish value = raw * 10^scale_exp unit.",
                          min=-9, max=9)
    read_only: int = wire("u8", "", "1 if PARAM_SET is refused with READ_ONLY.", max=1)
    value: int = wire("i32", "", "Raw value in force.")
    min: int = wire("i32", "", "Smallest raw value accepted.")
    max: int = wire("i32", "", "Largest raw value accepted.")
    name: str = wire("char[16]", "", "Parameter name, ASCII, NUL-padded.")
    unit: str = wire("char[8]", "", "Unit of raw * 10^scale_exp, ASCII, NUL-padded.")


# --- acknowledgement ---------------------------------------------------------------------------


@message(0x30, TO_HOST)
class Ack(Message):
    """The device's answer to a command: interim (ACCEPTED, IN_PROGRESS) or final."""

    request_id: int = wire("u16", "", "request_id of the command answered.")
    command_id: int = wire("u8", "", "Message id of the command answered.")
    result: int = wire("u8", "", "ResultCode.", enum=ResultCode, max=14)
    progress: int = wire("u8", "%", "Percent done (IN_PROGRESS; 100 on COMPLETED).", max=100)
    field: int = wire("u8", "", "INVALID_ARGUMENT: 0-based index of the offending field in the "
                      "command; 255 otherwise.")
    detail: int = wire("i32", "", "INVALID_ARGUMENT: the limit violated, in the field's units; "
                       "otherwise 0.")
    time_ms: int = wire("u32", "ms", "Device time of the servo period that queued this ACK "
                        "(SPEC §8: at most one period after the command's last byte); 0 from "
                        "a 1.0 device.", scale=MS, si_unit="s", since=(1, 1))


# --- telemetry and results ---------------------------------------------------------------------


@message(0x40, TO_HOST)
class Telemetry(Message):
    """Servo-rate state: the heading loop's inputs and outputs and the odometry pose."""

    time_ms: int = wire("u32", "ms", "Device time since boot.", scale=MS, si_unit="s")
    yaw_mdeg: int = wire("i32", "mdeg", "Gyro yaw integrated since calibration or pose reset, "
                         "unwrapped, CCW positive; 0 until calibrated.", scale=MDEG,
                         si_unit="rad")
    yaw_rate_mdeg_s: int = wire("i32", "mdeg/s", "Yaw rate: mean of the last 100 gyro samples "
                                "minus the null.", scale=MDEG, si_unit="rad/s")
    cmd_left_mm_s: int = wire("i16", "mm/s", "Left wheel speed command sent to the motor "
                              "controller.", scale=MM, si_unit="m/s")
    cmd_right_mm_s: int = wire("i16", "mm/s", "Right wheel speed command.", scale=MM,
                               si_unit="m/s")
    meas_left_mm_s: int = wire("i16", "mm/s", "Left wheel speed measured from its encoder.",
                               scale=MM, si_unit="m/s")
    meas_right_mm_s: int = wire("i16", "mm/s", "Right wheel speed measured from its encoder.",
                                scale=MM, si_unit="m/s")
    pid_error_mdeg: int = wire("i32", "mdeg", "e(k) = reference yaw - yaw (eq. 13).",
                               scale=MDEG, si_unit="rad")
    pid_output_um_s: int = wire("i32", "um/s", "Differential speed du (eq. 14): "
                                "left = v - du, right = v + du (eq. 8).", scale=UM,
                                si_unit="m/s")
    x_mm: int = wire("i32", "mm", "Odometry x in the odom frame (x forward at reset).",
                     scale=MM, si_unit="m")
    y_mm: int = wire("i32", "mm", "Odometry y in the odom frame (y left at reset).", scale=MM,
                     si_unit="m")
    theta_mdeg: int = wire("i32", "mdeg", "Heading the loop uses: gyro yaw if gyro_enabled, "
                           "else the encoders' (s_R - s_L)/b; unwrapped.", scale=MDEG,
                           si_unit="rad")
    state: int = wire("u8", "", "MoveState.", enum=MoveState, max=7)
    flags: int = wire("u8", "", "StatusFlags.")


@message(0x41, TO_HOST)
class MoveProgress(Message):
    """Progress of the running move, at 10 Hz."""

    request_id: int = wire("u16", "", "request_id of the move.")
    kind: int = wire("u8", "", "MoveKind.", enum=MoveKind, max=4)
    segment: int = wire("u8", "", "Current segment, 0-based (polygon: side i is 2i, turn 2i+1).")
    segments: int = wire("u8", "", "Number of segments in the move.")
    progress_permille: int = wire("u16", "permille", "Fraction of the move done.", scale=1e-3,
                                  si_unit="1", max=1000)
    distance_mm: int = wire("i32", "mm", "Distance travelled in this move (odometry).", scale=MM,
                            si_unit="m")
    angle_mdeg: int = wire("i32", "mdeg", "Yaw change in this move.", scale=MDEG, si_unit="rad")


@message(0x42, TO_HOST)
class MoveResult(Message):
    """How a move ended, sent once with its final ACK. Pose in the frame of the move's start."""

    request_id: int = wire("u16", "", "request_id of the move.")
    kind: int = wire("u8", "", "MoveKind.", enum=MoveKind, max=4)
    result: int = wire("u8", "", "Final ResultCode (COMPLETED or ABORTED_*).", enum=ResultCode,
                       max=14)
    duration_ms: int = wire("u32", "ms", "Time from start to rest.", scale=MS, si_unit="s")
    distance_mm: int = wire("i32", "mm", "Path length travelled (odometry, signed).", scale=MM,
                            si_unit="m")
    yaw_mdeg: int = wire("i32", "mdeg", "Yaw change over the move (the heading estimate).",
                         scale=MDEG, si_unit="rad")
    heading_error_mdeg: int = wire("i32", "mdeg", "Final heading minus the intended final "
                                   "heading.", scale=MDEG, si_unit="rad")
    x_mm: int = wire("i32", "mm", "Odometry end x, move-start frame.", scale=MM, si_unit="m")
    y_mm: int = wire("i32", "mm", "Odometry end y, move-start frame.", scale=MM, si_unit="m")
    theta_mdeg: int = wire("i32", "mdeg", "Odometry end heading, move-start frame.", scale=MDEG,
                           si_unit="rad")
    segments_done: int = wire("u8", "", "Segments completed.")


@message(0x43, TO_HOST)
class DeviceStatus(Message):
    """State and link counters, at 1 Hz and on every state change. Counters wrap at 2^32."""

    time_ms: int = wire("u32", "ms", "Device time since boot.", scale=MS, si_unit="s")
    state: int = wire("u8", "", "MoveState.", enum=MoveState, max=7)
    flags: int = wire("u8", "", "StatusFlags.")
    frames_rx: int = wire("u32", "", "Valid frames received.")
    frames_tx: int = wire("u32", "", "Frames sent before this one: those that took a sequence "
                          "number before it (§3, §10), so two of them differ by the frames "
                          "between them on the line, received or lost.")
    bytes_rx: int = wire("u32", "", "Bytes received by the UART (after overruns).")
    bytes_tx: int = wire("u32", "", "Bytes sent.")
    crc_errors: int = wire("u32", "", "Frames dropped for a bad CRC.")
    framing_errors: int = wire("u32", "", "Frames dropped for bad COBS.")
    length_errors: int = wire("u32", "", "Frames dropped as runt, oversized or length mismatch.")
    unknown_ids: int = wire("u32", "", "CRC-valid frames with an unknown message id.")
    version_errors: int = wire("u32", "", "CRC-valid frames with another major version.")
    seq_gaps: int = wire("u32", "", "Frames missing according to the host's sequence numbers.")
    uart_overruns: int = wire("u32", "", "Bytes lost because the 16-byte RX FIFO was full.")
    tx_overflows: int = wire("u32", "", "Frames not sent because the TX buffer was full "
                             "(dropped or evicted: no sequence number).")
    duplicates: int = wire("u32", "", "Repeated commands answered without executing them.")
    failsafe_events: int = wire("u16", "", "Times failsafe was entered since boot.")
    gyro_null_counts: int = wire("i32", "counts", "Calibrated gyro null in ADC counts (0 if "
                                 "not calibrated).")


@message(0x44, TO_HOST)
class Event(Message):
    """Something the operator should see in the event log."""

    time_ms: int = wire("u32", "ms", "Device time since boot.", scale=MS, si_unit="s")
    severity: int = wire("u8", "", "Severity.", max=3)
    code: int = wire("u16", "", "EventCode.")
    value: int = wire("i32", "", "A number that goes with the code (e.g. a counter).")
    text: str = wire("char[40]", "", "Human-readable text, UTF-8, NUL-padded.")


@message(0x50, TO_HOST, sim_only=True)
class SimTruth(Message):
    """SIMULATION ONLY: the emulator's true pose, which no real board can know. FLAG_SIM is set.

    World frame: origin and axes of the odom frame at the last pose reset.
    """

    time_ms: int = wire("u32", "ms", "Device time since boot.", scale=MS, si_unit="s")
    x_um: int = wire("i32", "um", "True x.", scale=UM, si_unit="m")
    y_um: int = wire("i32", "um", "True y.", scale=UM, si_unit="m")
    theta_mdeg: int = wire("i32", "mdeg", "True heading, CCW positive, unwrapped.", scale=MDEG,
                           si_unit="rad")
    yaw_rate_mdeg_s: int = wire("i32", "mdeg/s", "True yaw rate.", scale=MDEG, si_unit="rad/s")
    gyro_bias_mdeg_s: int = wire("i32", "mdeg/s", "True gyro bias now (turn-on + drift + "
                                 "temperature).", scale=MDEG, si_unit="rad/s")
    left_mm_s: int = wire("i16", "mm/s", "True left wheel ground speed.", scale=MM,
                          si_unit="m/s")
    right_mm_s: int = wire("i16", "mm/s", "True right wheel ground speed.", scale=MM,
                           si_unit="m/s")


ALL_MESSAGES: tuple[type[Message], ...] = (
    Hello, DeviceInfo, Heartbeat, CmdStraight, CmdTurn, CmdPolygon, CmdStop, CmdEstop,
    CmdClearEstop, CmdCalibrate, CmdSetTelemetryRate, CmdResetPose, ParamList, ParamGet, ParamSet,
    ParamValue, Ack, Telemetry, MoveProgress, MoveResult, DeviceStatus, Event, SimTruth,
)

CLOCK_MESSAGES: frozenset[type[Message]] = frozenset(
    {Heartbeat, Telemetry, DeviceStatus, Event, SimTruth})
"""Messages whose ``time_ms`` is the sender's clock as it sends them (SPEC §7: what
``echo_time_ms`` echoes). ACK.time_ms is not among them: a 1.0 device leaves it 0."""


BULK_MESSAGES: frozenset[type[Message]] = frozenset({Telemetry, SimTruth})
"""The device's bulk frames: every other message goes ahead of those queued (SPEC §10), so a
host sees each kind in the order sent, but a bulk frame may follow newer control frames."""


def clock_ms(msg: Message) -> int | None:
    """The sender's clock carried by ``msg``, or None if it carries none."""
    return msg.time_ms if type(msg) in CLOCK_MESSAGES else None

