"""Periodic reporting of the firmware (SPEC section 10): TELEMETRY, SIM_TRUTH, HEARTBEAT,
DEVICE_STATUS, MOVE_PROGRESS, IN_PROGRESS ACKs, the PARAM_VALUEs of a running PARAM_LIST and
the rate-limited EVENTs. A mixin of :class:`~firmware_emulator.firmware.core.Firmware`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from protocol import (
    PARAMS,
    DeviceStatus,
    EventCode,
    Heartbeat,
    MoveKind,
    MoveProgress,
    ParamList,
    ParamValue,
    ResultCode,
    Severity,
    Telemetry,
)
from protocol.timing import HEARTBEAT_PERIOD_MS, U32_MASK

from .fixedpoint import div_round, sat16, sat32
from .pid import SERVO_PERIOD_MS

if TYPE_CHECKING:
    from .core import Firmware

HEARTBEAT_PERIODS = HEARTBEAT_PERIOD_MS // SERVO_PERIOD_MS  # SPEC §7, in servo periods
STATUS_PERIODS = 100
STATUS_MIN_PERIODS = 10
"""DEVICE_STATUS every second, and on a change of state or flags at most every 100 ms."""
PROGRESS_PERIODS = 10
IN_PROGRESS_PERIODS = 100
PARAM_VALUES_PER_PERIOD = 2
PARAM_JOBS_MAX = 16
"""PARAM_LISTs queued at once (bounded memory, as in the C firmware); one more is refused
REJECTED_BUSY."""
PARAM_PACE_BYTES = 256
"""1.1: a PARAM_VALUE of a running PARAM_LIST is queued only while at most this many bytes wait
in the TX buffer, so the list goes out at the line's pace beside the telemetry instead of
filling the buffer (at 115200 baud, 2 per period on top of 100 Hz telemetry did, SPEC 13)."""
EVENT_MIN_PERIODS = 100
"""Repeated EVENTs of one kind (overruns, overflows, saturation) at most once a second."""
_U32 = U32_MASK


class Reporting:
    """Mixin: what the firmware sends on its own, each servo period."""

    def _report(self: Firmware) -> None:
        k = self.period_index
        now = self.time_ms & _U32
        state = int(self.state)
        flags = self.flags
        tk = self.telemetry_k
        if tk and k % tk == 0:
            self._send_telemetry(now, state, flags)
            if self._truth is not None and k % (2 * tk) == 0:
                truth = self._truth(now)
                if truth is not None:
                    self._send(truth)
        if k % HEARTBEAT_PERIODS == 0:
            self._send(Heartbeat(now, self.host_time_ms & _U32, state, flags))
        since = k - self._last_status_period
        sig = (state, flags)
        if since >= STATUS_PERIODS or (sig != self._last_status_sig
                                       and since >= STATUS_MIN_PERIODS):
            self._send_status(now, sig)
        move = self.move
        if move is not None:
            age = k - move.start_period
            if age and age % PROGRESS_PERIODS == 0:
                self._send(MoveProgress(move.request_id, int(move.kind), move.index,
                                        move.segments,
                                        move.progress_permille(self.psi_rel, self.s_rel),
                                        sat32(div_round(self.s_rel, 1000)), sat32(self.psi_rel)))
            if age and age % IN_PROGRESS_PERIODS == 0:
                self.ack(move.request_id, move.command_id, ResultCode.IN_PROGRESS,
                         move.progress_permille(self.psi_rel, self.s_rel) // 10)
        cal = self.calibration
        if cal is not None:
            age = k - cal.start_period
            pct = cal.sums.progress_percent
            if age and age % PROGRESS_PERIODS == 0:
                self._send(MoveProgress(cal.request_id, int(MoveKind.CALIBRATION), 0, 1,
                                        pct * 10, 0, 0))
            if age and age % IN_PROGRESS_PERIODS == 0:
                self.ack(cal.request_id, cal.command_id, ResultCode.IN_PROGRESS, pct)
        if self._param_jobs:
            self._send_param_values()
        self._rate_limited_events()

    def _send_telemetry(self: Firmware, now: int, state: int, flags: int) -> None:
        pose = self.pose
        move = self.move
        # du is clamped to max_du and the wheel speeds to int16 already; the rest saturates
        self._send(Telemetry(
            now, sat32(self.gyro.yaw_mdeg), sat32(self.gyro.rate_mdeg_s),
            self.cmd_left, self.cmd_right, sat16(self.meas_left), sat16(self.meas_right),
            sat32(move.error_mdeg) if move is not None else 0,
            self.pid.du_um_s if self.pid_active else 0,
            sat32(div_round(pose.x_um, 1000)), sat32(div_round(pose.y_um, 1000)),
            sat32(pose.theta_mdeg), state, flags,
        ))

    def _send_status(self: Firmware, now: int, sig: tuple[int, int]) -> None:
        self._last_status_period = self.period_index
        self._last_status_sig = sig
        st = self.decoder.stats
        ln = self.link
        self._send(DeviceStatus(
            # frames_tx: the frames sent before this one, those started and the control frames
            # it queues behind, so that it and the sequence numbers agree
            now, sig[0], sig[1], ln.frames_rx & _U32, (ln.frames_tx + self.tx.controls) & _U32,
            st.bytes & _U32,
            ln.bytes_tx & _U32, st.crc_errors & _U32, st.framing_errors & _U32,
            st.length_errors & _U32, st.unknown_ids & _U32, st.version_errors & _U32,
            ln.seq_gaps & _U32, ln.uart_overruns & _U32, ln.tx_overflows & _U32,
            ln.duplicates & _U32, min(self.failsafe_events, 0xFFFF),
            sat32(self.gyro.null_counts),
        ))

    def queue_param_list(self: Firmware, request_id: int) -> None:
        self._param_jobs.append([request_id, 0])

    def param_value(self: Firmware, request_id: int, index: int) -> ParamValue:
        pdef = PARAMS[index]
        return ParamValue(request_id, pdef.param_id, index, len(PARAMS), int(pdef.type),
                          pdef.scale_exp, int(pdef.read_only), self.params.read(pdef), pdef.min,
                          pdef.max, pdef.name, pdef.unit)

    def _send_param_values(self: Firmware) -> None:
        """Up to two PARAM_VALUEs per period for the oldest PARAM_LIST, each while the TX buffer
        holds at most PARAM_PACE_BYTES; then its final ACK (SPEC 13)."""
        job = self._param_jobs[0]
        request_id, index = job
        paced = self._v11 and self.transport == "wire"
        for _ in range(PARAM_VALUES_PER_PERIOD):
            if index >= len(PARAMS) or (paced and self.tx.pending > PARAM_PACE_BYTES):
                break
            self._send(self.param_value(request_id, index))
            index += 1
        job[1] = index
        if index >= len(PARAMS):
            self._param_jobs.popleft()
            self.ack(request_id, ParamList.MSG_ID, ResultCode.COMPLETED, 100)

    def _rate_limited_events(self: Firmware) -> None:
        """Overrun, overflow and saturation EVENTs, at most one of each kind a second. An
        event the full TX buffer dropped is retried the next period."""
        ln = self.link
        if ln.uart_overruns != self._reported_overruns and self._may_event(
                EventCode.UART_OVERRUN, sat32(ln.uart_overruns),
                "UART RX FIFO overrun: bytes lost"):
            self._reported_overruns = ln.uart_overruns
        if ln.tx_overflows != self._reported_overflows and self._may_event(
                EventCode.TX_OVERFLOW, sat32(ln.tx_overflows), "TX buffer full: frames dropped"):
            self._reported_overflows = ln.tx_overflows
        if self.gyro_saturated:
            self._may_event(EventCode.GYRO_SATURATED, sat32(self.gyro.rate_mdeg_s),
                            "gyro output at a rail")

    def _may_event(self: Firmware, code: EventCode, value: int, text: str) -> bool:
        last = self._event_period.get(code)
        if last is not None and self.period_index - last < EVENT_MIN_PERIODS:
            return False
        if not self._event(code, Severity.WARNING, value, text):
            return False
        self._event_period[code] = self.period_index
        return True

