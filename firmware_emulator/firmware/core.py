"""The LPC2294 firmware: one servo period at a time, as the board's 10 ms timer interrupt runs it.

Per servo period (:meth:`Firmware.period`), in this order:

1. **sense**: sum the 100 gyro samples of the period that just ended, integrate the yaw, read
   the encoder counters and the motor controller's speeds, update odometry;
2. **receive**: decode the bytes the UART received since the last period and handle every
   complete frame (so a command is answered within one servo period, SPEC section 8);
3. **failsafe**: enter failsafe if no valid host frame arrived for ``failsafe_timeout``;
4. **control**: step the running move (or calibration) and send the wheel speeds (eq. 8);
5. **report**: TELEMETRY, SIM_TRUTH, HEARTBEAT, DEVICE_STATUS, MOVE_PROGRESS, IN_PROGRESS ACKs,
   PARAM_VALUEs of a running PARAM_LIST, rate-limited EVENTs.

Sensing comes before receiving so that a move starting in this period takes its reference from
the up-to-date estimate; its first wheel command goes out in the same period.

Outputs go through :meth:`Firmware._send`: either encoded into the software TX buffer (wire
transport, drained by the UART via :meth:`take_tx`) or appended to a message list (in-process
transport, :meth:`drain_messages`).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

import protocol as p
from protocol.enums import FrameFlags
from protocol.messages import BULK_MESSAGES, Hello, SimTruth
from protocol.timing import U32_MASK
from protocol.versions import check_minor, encode_frame_at, schema_hash_at, seen_at

from ..errors import DeviceError
from .commands import CommandHandlers
from .dedup import DuplicateTable
from .fixedpoint import div_round, mul_rshift_round, sat16, sat32
from .gyro import (
    SAMPLES_PER_PERIOD,
    SAT_HIGH_CODE,
    SAT_LOW_CODE,
    CalibrationJob,
    GyroProcessor,
    acc_to_mdeg,
)
from .link import LinkCounters
from .moves import Move
from .odometry import Geometry, Odometry, PoseIntegrator
from .parameters import ParamStore, telemetry_divisor
from .pid import IncrementalPid
from .reporting import STATUS_PERIODS, Reporting
from .txqueue import TxQueue

FW_VERSION = (1, 0, 0)
FIRMWARE_NAME = "gyrobot-fw"
BOARD_NAME = "LPC2294-emu"
SERVO_PERIOD_US = 10_000
TICKS_PER_PERIOD = 100
DEFAULT_CAPABILITIES = int(
    p.Capability.GYRO | p.Capability.ENCODERS | p.Capability.POLYGON_CLOSURE
    | p.Capability.SIM_TRUTH | p.Capability.FAULT_INJECTION
)
"""LOCKSTEP is not among them: the runtime adds it only when the lockstep rule is in force (an
accelerated clock with lockstep on), fixed for the life of the device (SPEC section 7)."""
_RETRANSMIT = int(FrameFlags.RETRANSMIT)
REST_PERIODS = 5
"""Encoders unchanged this many periods (plus zero commands and speeds): the wheels are at rest."""
_BULK_IDS = frozenset(m.MSG_ID for m in BULK_MESSAGES)  # SPEC section 10
_F_GYRO = int(p.StatusFlags.GYRO_ENABLED)
_F_CALIBRATED = int(p.StatusFlags.CALIBRATED)
_F_FAILSAFE = int(p.StatusFlags.FAILSAFE)
_F_ESTOP = int(p.StatusFlags.ESTOP)
_F_DEAD_ZONE = int(p.StatusFlags.IN_DEAD_ZONE)
_F_MOVING = int(p.StatusFlags.MOVING)
_U32 = U32_MASK
_EVENT_TEXT = 40


class MotorPort(Protocol):
    """The motor controller as the firmware sees it (its own serial link)."""

    def command(self, left_mm_s: int, right_mm_s: int) -> None: ...

    def cut(self) -> None: ...


class SensorBlock(Protocol):
    """What the board's peripherals delivered during one servo period."""

    @property
    def adc_counts(self) -> NDArray[np.int32]: ...

    @property
    def encoder_counts(self) -> tuple[int, int]: ...

    @property
    def measured_speed_mm_s(self) -> tuple[int, int]: ...

    @property
    def temp_counts(self) -> int:
        """The gyro TEMP pin's code on the ADS1256's second input (one per period)."""
        ...


class Firmware(CommandHandlers, Reporting):
    """The board's logic. The device wrapper supplies time, sensors, the motor port and hooks.

    ``on_epoch(kind)`` is called when a move or a calibration (``MoveKind.CALIBRATION``) is
    accepted, before the next period is simulated; ``on_pose_reset()`` when the odom frame is
    redefined (pose reset, successful calibration); ``truth(time_ms)`` returns the SIM_TRUTH
    message to send (emulator only).
    """

    def __init__(self, params: ParamStore, motor: MotorPort, *, transport: str = "wire",
                 tx_buffer_bytes: int = 1024, serial_number: int = 0,
                 capabilities: int = DEFAULT_CAPABILITIES, protocol_minor: int = p.PROTOCOL_MINOR,
                 on_epoch: Callable[[p.MoveKind], None] | None = None,
                 on_pose_reset: Callable[[], None] | None = None,
                 truth: Callable[[int], SimTruth | None] | None = None) -> None:
        if transport not in ("wire", "messages"):
            raise DeviceError(f"unknown transport {transport!r}")
        self.params = params
        self.motor = motor
        self.transport = transport
        self.serial_number = serial_number
        self.capabilities = capabilities
        # 1.0 is kept to prove interoperability (SPEC section 5): 1.0 layouts, hash and ACKs
        self.protocol_minor = check_minor(protocol_minor)
        self._v11 = protocol_minor >= 1
        self._on_epoch = on_epoch
        self._on_pose_reset = on_pose_reset
        self._truth = truth
        # clock
        self.tick = 0
        self.time_ms = 0
        self.period_index = 0
        # estimation
        self.gyro = GyroProcessor()
        self.gyro.set_scale_ppm(params["gyro_scale"])
        self.gyro.tc_udps_k = params["gyro_tc"]
        self.geometry = self._make_geometry()
        self.odometry = Odometry(self.geometry)
        self.pose = PoseIntegrator()
        self.move_pose = PoseIntegrator()
        self.meas_left = 0
        self.meas_right = 0
        self.still_periods = REST_PERIODS  # the robot boots at rest
        self.gyro_saturated = False
        # control
        self.pid = IncrementalPid()
        self.configure_pid()
        self.move: Move | None = None
        self.calibration: CalibrationJob | None = None
        self.cmd_left = 0
        self.cmd_right = 0
        self._residue_left = 0  # um/s carried by the error-feedback rounding
        self._residue_right = 0
        self.pid_active = False
        self._move_acc0 = 0
        self._move_enc0 = 0
        self._move_s0 = 0
        self.psi_rel = 0
        self.s_rel = 0
        # safety
        self.estop = False
        self.failsafe = True  # at boot until the first HELLO or HEARTBEAT (SPEC section 7)
        self.failsafe_events = 0
        self.last_rx_ms = 0
        # link
        self.decoder = p.StreamDecoder()
        self.link = LinkCounters()
        self.dedup = DuplicateTable()
        self.host_time_ms = 0  # latest HEARTBEAT.time_ms from the host (our echo)
        self.host_echo_time_ms: int | None = None  # latest HEARTBEAT.echo_time_ms (lockstep)
        self._rx_chunks: list[bytes] = []
        self._rx_messages: list[p.Message] = []
        self.tx = TxQueue(tx_buffer_bytes)
        self._outbox: list[p.Message] = []
        # reporting
        self.telemetry_k = telemetry_divisor(params["telemetry_rate"])
        self._param_jobs: deque[list[int]] = deque()  # [request_id, next index]
        self._last_status_period = -STATUS_PERIODS
        self._last_status_sig: tuple[int, int] | None = None
        self._event_period: dict[int, int] = {}
        self._reported_overflows = 0
        self._reported_overruns = 0
        self._event(p.EventCode.BOOT, p.Severity.INFO, 0, "boot")

    # ---- configuration ---------------------------------------------------------------------

    def _make_geometry(self) -> Geometry:
        prm = self.params
        return Geometry(prm["wheel_diameter"], prm["wheelbase"], prm["encoder_cpr"])

    def configure_pid(self) -> None:
        prm = self.params
        self.pid.configure(prm["kp"], prm["ti"], prm["td"], prm["dead_zone"], prm["max_du"])

    def apply_param(self, name: str) -> None:
        """Make a changed parameter take effect."""
        if name in ("kp", "ti", "td", "dead_zone", "max_du"):
            self.configure_pid()
        elif name in ("wheel_diameter", "wheelbase", "encoder_cpr"):
            self.geometry = self._make_geometry()
            odo = self.odometry
            odo.geometry = self.geometry
            odo.s_um = odo.path_um()
        elif name == "telemetry_rate":
            self.telemetry_k = telemetry_divisor(self.params["telemetry_rate"])
        elif name == "gyro_scale":
            self.gyro.set_scale_ppm(self.params["gyro_scale"])
        elif name == "gyro_tc":
            self.gyro.tc_udps_k = self.params["gyro_tc"]

    # ---- inputs ----------------------------------------------------------------------------

    def rx_bytes(self, data: bytes) -> None:
        """Bytes out of the UART RX FIFO; decoded at the next servo period."""
        if data:
            self._rx_chunks.append(bytes(data))

    def rx_message(self, msg: p.Message) -> None:
        """An already decoded host message (in-process use); handled at the next period."""
        self._rx_messages.append(msg)

    def note_uart_overruns(self, n: int) -> None:
        """The UART lost ``n`` bytes because its 16-byte RX FIFO was full."""
        if n > 0:
            self.link.uart_overruns += n

    # ---- the servo period ------------------------------------------------------------------

    def period(self, tick: int, block: SensorBlock | None) -> None:
        """Run one servo period starting at ``tick``; ``block`` is the period that just ended."""
        self.tick = tick
        self.time_ms = tick // 10
        self.period_index = tick // TICKS_PER_PERIOD
        if block is not None:
            self._sense(block)
        self._receive()
        if not self.failsafe and self.time_ms - self.last_rx_ms >= self.params["failsafe_timeout"]:
            self._enter_failsafe()
        self._control()
        self._report()

    def _sense(self, block: SensorBlock) -> None:
        total = int(block.adc_counts.sum())  # 100 samples: int32-safe (100 * 2**23 < 2**31)
        temp_code = int(block.temp_counts)
        gyro = self.gyro
        gyro.integrate(total, temp_code)
        cal = self.calibration
        if cal is not None:
            cal.sums.add(total, temp_code)
        self.gyro_saturated = not (SAMPLES_PER_PERIOD * SAT_LOW_CODE < total
                                   < SAMPLES_PER_PERIOD * SAT_HIGH_CODE)
        odo = self.odometry
        enc_left, enc_right = block.encoder_counts
        ds = odo.update(enc_left, enc_right)
        self.meas_left, self.meas_right = block.measured_speed_mm_s
        self.still_periods = 0 if odo.moved else self.still_periods + 1
        use_gyro = self.params["gyro_enabled"]
        self.pose.advance(ds, gyro.yaw_mdeg if use_gyro else odo.heading_mdeg)
        if self.move is not None:
            # move-relative heading from the raw accumulators: exact whatever came before
            if use_gyro:
                self.psi_rel = acc_to_mdeg(gyro.acc - self._move_acc0)
            else:
                diff = odo.counts_right - odo.counts_left - self._move_enc0
                self.psi_rel = mul_rshift_round(diff, self.geometry.enc_mdeg_per_count_q32, 32)
            self.s_rel = odo.s_um - self._move_s0
            self.move_pose.advance(ds, self.psi_rel)

    @property
    def at_rest(self) -> bool:
        """Zero commands, zero reported speeds and no encoder count for REST_PERIODS periods."""
        return (self.cmd_left == 0 and self.cmd_right == 0 and self.meas_left == 0
                and self.meas_right == 0 and self.still_periods >= REST_PERIODS)

    def _receive(self) -> None:
        if self._rx_chunks:
            data = b"".join(self._rx_chunks)
            self._rx_chunks.clear()
            old = not self._v11
            for item in self.decoder.feed(data):
                if isinstance(item, p.Frame):
                    msg = seen_at(item.msg, self.protocol_minor) if old else item.msg
                    self._host_frame(msg, item.seq, item.flags)
                elif isinstance(item, p.UnknownMessageError):
                    if self._v11 and item.seq is not None:
                        # sent (by a newer minor version), not lost: no sequence gap
                        self.link.host_seq(item.seq)
                elif isinstance(item, p.VersionError) and item.msg_id == Hello.MSG_ID:
                    self._foreign_hello(item)
                # other FrameErrors are counted by the decoder's stats
        if self._rx_messages:
            msgs = self._rx_messages
            self._rx_messages = []
            for msg in msgs:
                self._host_frame(msg, None, 0)

    def _host_frame(self, msg: p.Message, seq: int | None, flags: int) -> None:
        """A valid frame from the host (SPEC section 4 steps 1-8 passed)."""
        is_hello = isinstance(msg, Hello)
        self.link.host_frame(seq, new_session=is_hello)
        self.last_rx_ms = self.time_ms
        if is_hello:
            self._on_hello(msg)
        elif isinstance(msg, p.Heartbeat):
            self.host_time_ms = msg.time_ms
            self.host_echo_time_ms = msg.echo_time_ms
            self._clear_failsafe()
        elif msg.DEF.command:
            self.handle_command(msg)
        # anything else a host should not send (device->host messages) is ignored

    def _on_hello(self, msg: Hello) -> None:
        self.dedup.clear()
        self._send_device_info()
        self._clear_failsafe()
        self._event(p.EventCode.HANDSHAKE, p.Severity.INFO, msg.proto_major,
                    f"HELLO from {msg.host_name}"[:40])

    def _foreign_hello(self, err: p.VersionError) -> None:
        """A HELLO in another major version: answer DEVICE_INFO anyway (SPEC section 6); it
        opens no session of ours (no failsafe clearing, no duplicate-memory reset)."""
        self._send_device_info()

    def _send_device_info(self) -> None:
        major, minor, patch = FW_VERSION
        self._send(p.DeviceInfo(p.PROTOCOL_MAJOR, self.protocol_minor,
                                schema_hash_at(self.protocol_minor), self.capabilities,
                                major, minor, patch, SERVO_PERIOD_US, self.serial_number,
                                FIRMWARE_NAME, BOARD_NAME))

    # ---- safety ----------------------------------------------------------------------------

    def _enter_failsafe(self) -> None:
        self.failsafe = True
        self.failsafe_events += 1
        self._command(0, 0)  # at once, before anything else
        self._abort_all(p.ResultCode.ABORTED_FAILSAFE)
        self._event(p.EventCode.FAILSAFE_ENTERED, p.Severity.WARNING, self.failsafe_events,
                    "no valid host frame: motors stopped")

    def _clear_failsafe(self) -> None:
        if self.failsafe:
            self.failsafe = False
            self._event(p.EventCode.FAILSAFE_CLEARED, p.Severity.INFO, self.failsafe_events,
                        "host link back")

    def latch_estop(self) -> None:
        self.motor.cut()
        self.cmd_left = self.cmd_right = 0  # what the controller's setpoints are now
        if not self.estop:
            self.estop = True
            self._abort_all(p.ResultCode.ABORTED_ESTOP)
            self._event(p.EventCode.ESTOP_LATCHED, p.Severity.WARNING, 0, "emergency stop latched")

    def _abort_all(self, code: p.ResultCode) -> None:
        if self.move is not None:
            self.finish_move(code)
        if self.calibration is not None:
            self.finish_calibration(code)

    # ---- control ---------------------------------------------------------------------------

    def _control(self) -> None:
        left = right = 0
        self.pid_active = False
        move = self.move
        if move is not None:
            l_um, r_um = move.step(self.psi_rel, self.s_rel, self.at_rest)
            # The motor controller takes whole mm/s. Error-feedback rounding carries each
            # period's rounding residue into the next, so the mean command is exact to the um/s
            # and a du below 0.5 mm/s is not lost (the motor's lag smooths the 1 mm/s dither).
            if l_um or r_um:
                l_um += self._residue_left
                r_um += self._residue_right
                left = sat16(div_round(l_um, 1000))
                right = sat16(div_round(r_um, 1000))
                self._residue_left = l_um - 1000 * left
                self._residue_right = r_um - 1000 * right
            else:  # a stop is a stop: no residue dither around zero
                self._residue_left = self._residue_right = 0
            self.pid_active = left != 0 or right != 0
            if move.result is not None:
                self.finish_move(move.result)
        elif self.calibration is not None and self.calibration.sums.done:
            self._complete_calibration()
        if not self.estop:
            self._command(left, right)

    def _command(self, left: int, right: int) -> None:
        """Send the wheel speeds to the motor controller.

        The board sends a frame every period. A frame that repeats the setpoints in force
        changes nothing in the controller (its link is free again 42 ticks after each frame,
        long before the next period), so the emulation skips those; after an emergency cut
        the controller's setpoints are zero whatever was sent before.
        """
        if left == self.cmd_left and right == self.cmd_right:
            return
        self.cmd_left = left
        self.cmd_right = right
        self.motor.command(left, right)

    def begin_move(self, move: Move) -> None:
        """Start a move accepted in this period (references from the current estimate)."""
        self.move = move
        self._residue_left = self._residue_right = 0
        self._move_acc0 = self.gyro.acc
        odo = self.odometry
        self._move_enc0 = odo.counts_right - odo.counts_left
        self._move_s0 = odo.s_um
        self.psi_rel = 0
        self.s_rel = 0
        self.move_pose.reset()
        if self._on_epoch is not None:
            self._on_epoch(move.kind)

    def begin_calibration(self, job: CalibrationJob) -> None:
        self.calibration = job
        if self._on_epoch is not None:
            self._on_epoch(p.MoveKind.CALIBRATION)

    def finish_move(self, code: p.ResultCode) -> None:
        """End the move: MOVE_RESULT immediately before its final ACK (SPEC section 8)."""
        move = self.move
        if move is None:
            return
        self.move = None
        mp = self.move_pose
        psi = self.psi_rel
        result = p.MoveResult(
            move.request_id, int(move.kind), int(code),
            (self.time_ms - move.start_ms) & _U32,
            sat32(div_round(self.s_rel, 1000)),
            sat32(psi),
            sat32(psi - move.intended_final_mdeg),
            sat32(div_round(mp.x_um, 1000)),
            sat32(div_round(mp.y_um, 1000)),
            sat32(mp.theta_mdeg),
            min(255, move.segments_done),
        )
        self._send(result)
        if self._v11:  # re-sent with the final ACK to a retransmission (SPEC section 8)
            self.dedup.attach((move.request_id, move.command_id), result)
        progress = 100 if code == p.ResultCode.COMPLETED else \
            move.progress_permille(psi, self.s_rel) // 10
        self.ack(move.request_id, move.command_id, code, progress)

    def _complete_calibration(self) -> None:
        job = self.calibration
        assert job is not None
        sums = job.sums
        if sums.moved():
            self._event(p.EventCode.CALIBRATION_FAILED, p.Severity.WARNING, sums.std_mdeg_s(),
                        "robot moved during calibration")
            self.finish_calibration(p.ResultCode.FAILED)
            return
        self.gyro.null_q8 = sums.null_q8()
        self.gyro.temp_cal = sums.temp_mean()
        self.reset_pose()
        self._event(p.EventCode.CALIBRATED, p.Severity.INFO, self.gyro.null_counts,
                    "gyro null measured")
        self.finish_calibration(p.ResultCode.COMPLETED)

    def finish_calibration(self, code: p.ResultCode) -> None:
        job = self.calibration
        if job is None:
            return
        self.calibration = None
        progress = 100 if code == p.ResultCode.COMPLETED else job.sums.progress_percent
        self.ack(job.request_id, job.command_id, code, progress)

    def reset_pose(self) -> None:
        """Zero the odometry pose and the yaw (pose reset; also after a calibration)."""
        self.gyro.reset_yaw()
        self.odometry.reset()
        self.pose.reset()
        if self._on_pose_reset is not None:
            self._on_pose_reset()

    # ---- state -----------------------------------------------------------------------------

    @property
    def moving(self) -> bool:
        """A move or a calibration runs (what makes the device busy)."""
        return self.move is not None or self.calibration is not None

    @property
    def state(self) -> p.MoveState:
        if self.estop:
            return p.MoveState.ESTOP
        if self.failsafe:
            return p.MoveState.FAILSAFE
        if self.calibration is not None:
            return p.MoveState.CALIBRATING
        move = self.move
        if move is not None:
            return p.MoveState.STOPPING if move.stop_requested else move.state
        return p.MoveState.IDLE

    @property
    def flags(self) -> int:
        # plain ints: IntFlag arithmetic costs a microsecond per operation
        f = _F_GYRO if self.params.values["gyro_enabled"] else 0
        if self.gyro.null_q8 is not None:
            f |= _F_CALIBRATED
        if self.failsafe:
            f |= _F_FAILSAFE
        if self.estop:
            f |= _F_ESTOP
        if self.pid_active and self.pid.in_dead_zone:
            f |= _F_DEAD_ZONE
        if self.cmd_left or self.cmd_right:
            f |= _F_MOVING
        return f

    @property
    def yaw_mdeg(self) -> int:
        """Gyro yaw since calibration or pose reset (0 until calibrated)."""
        return self.gyro.yaw_mdeg

    @property
    def heading_mdeg(self) -> int:
        """The heading the loop uses: gyro yaw, or the encoders' heading without the gyro."""
        return self.gyro.yaw_mdeg if self.params["gyro_enabled"] else self.odometry.heading_mdeg

    # ---- output ----------------------------------------------------------------------------

    def ack(self, request_id: int, command_id: int, result: p.ResultCode, progress: int = 0,
            field: int = 255, detail: int = 0) -> p.Ack:
        """Send an ACK and remember it as the latest answer to that command.

        ``time_ms`` (1.1) is this servo period's device time: the period that handled the
        command, so the host can check SPEC section 8's one-period deadline."""
        msg = p.Ack(request_id, command_id, int(result), progress, field, detail,
                    self.time_ms & _U32)
        self._send(msg)
        self.dedup.update((request_id, command_id), msg)
        return msg

    def _event(self, code: p.EventCode, severity: p.Severity, value: int, text: str) -> bool:
        # EVENT.text holds 40 bytes: a longer UTF-8 text (a HELLO's host name decoded with
        # replacement characters) is cut at a character boundary, never refused
        fitted = text.encode("utf-8")[:_EVENT_TEXT].decode("utf-8", "ignore")
        return self._send(p.Event(self.time_ms & _U32, int(severity), int(code), value, fitted))

    def resend_from_memory(self, msg: p.Message) -> bool:
        """An answer re-sent from the duplicate memory (SPEC section 8): flag RETRANSMIT, and an
        ACK re-stamped with the device time of this period."""
        if not self._v11:
            return self._send(msg)
        if isinstance(msg, p.Ack):
            msg = msg._replace(time_ms=self.time_ms & _U32)
        return self._send(msg, _RETRANSMIT)

    def _send(self, msg: p.Message, flags: int = 0) -> bool:
        """Queue a message for the host; False if the full TX buffer dropped it."""
        if self.transport == "messages":
            self._outbox.append(msg)
            self.link.frames_tx += 1
            return True
        bulk = msg.MSG_ID in _BULK_IDS
        tx = self.tx
        minor = None if self._v11 else self.protocol_minor
        # Encoded now for its size, with the number it takes unless a control frame overtakes
        # it or an eviction moves it up; then again when it starts on the wire.
        guess = tx.next_seq(bulk)
        data = (p.encode_frame(msg, guess, flags) if minor is None
                else encode_frame_at(msg, guess, flags, minor))
        if not tx.fits(len(data), bulk):
            self.link.tx_overflows += 1
            return False

        def encode(seq: int) -> bytes:
            if seq == guess:
                return data
            if minor is None:
                return p.encode_frame(msg, seq, flags)
            return encode_frame_at(msg, seq, flags, minor)

        self.link.tx_overflows += tx.push(encode, len(data), bulk)
        return True

    @property
    def tx_pending(self) -> int:
        """Bytes waiting in the TX buffer (wire transport)."""
        return self.tx.pending

    def take_tx(self, max_bytes: int) -> bytes:
        """Up to ``max_bytes`` bytes for the UART (wire transport)."""
        if max_bytes <= 0:
            return b""
        tx = self.tx
        started = tx.started
        data = tx.take(max_bytes)
        self.link.frames_tx += tx.started - started  # counted as each takes its number
        self.link.bytes_tx += len(data)
        return data

    def drain_messages(self) -> list[p.Message]:
        """Messages emitted since the last call (in-process transport)."""
        out = self._outbox
        self._outbox = []
        # in the order the wire gives them: control frames ahead of bulk ones (SPEC section 10)
        bulk = [m for m in out if m.MSG_ID in _BULK_IDS]
        if bulk and len(bulk) < len(out):
            out = [m for m in out if m.MSG_ID not in _BULK_IDS] + bulk
        return out
