"""Command handling (SPEC section 8): duplicate suppression, the ordered checks, the handlers.

Checks, in order: (1) a remembered (request_id, command_id) is answered from memory; (2) each
field against its range, then the speeds against min_speed / max_speed -> INVALID_ARGUMENT with
the field's index and the violated limit; (3) DENIED_ESTOP and (4) DENIED_FAILSAFE for commands
that would move the robot (moves, calibration, pose reset); (5) REJECTED_BUSY for those while a
move or calibration runs, or (calibration, pose reset: "at rest only") while the wheels still
turn; (6) NOT_CALIBRATED for a move with gyro_enabled and no successful calibration;
(7) UNSUPPORTED for what this device's capabilities exclude. Parameter commands add their own
checks (UNKNOWN_PARAM, READ_ONLY, range, busy) in that order.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import protocol as p

from .gyro import CalibrationJob
from .moves import Move, MoveSettings
from .reporting import PARAM_JOBS_MAX

if TYPE_CHECKING:
    from .core import Firmware

NO_FIELD = 255
_MOVES = (p.CmdStraight, p.CmdTurn, p.CmdPolygon)
_MOTION = (p.CmdStraight, p.CmdTurn, p.CmdPolygon, p.CmdCalibrate, p.CmdResetPose)
_AT_REST_ONLY = (p.CmdCalibrate, p.CmdResetPose)


def _speed_index(cls: type[p.Message]) -> int:
    return next(i for i, f in enumerate(cls.DEF.fields) if f.name == "speed_mm_s")


_SPEED_INDEX = {cls: _speed_index(cls) for cls in _MOVES}


class CommandHandlers:
    """Mixin of :class:`~firmware_emulator.firmware.core.Firmware`: everything a command does."""

    def handle_command(self: Firmware, msg: Any) -> None:
        key = (msg.request_id, msg.MSG_ID)
        if key in self.dedup:
            self.link.duplicates += 1
            latest = self.dedup.latest(key)
            if latest is None:  # (1.0 only) a PARAM_LIST still sending its values
                return
            result = self.dedup.result(key)
            if result is not None:  # a finished move: its result, then its final ACK
                self.resend_from_memory(result)
            self.resend_from_memory(latest)
            return
        self.dedup.remember(key)
        refusal = self._check(msg)
        if refusal is not None:
            code, field, detail = refusal
            self.ack(msg.request_id, msg.MSG_ID, code, 0, field, detail)
            return
        _HANDLERS[type(msg)](self, msg)

    def _check(self: Firmware, msg: Any) -> tuple[p.ResultCode, int, int] | None:
        err = p.validate(msg)
        if err is not None:
            lo, hi = msg.DEF.fields[err.index].range
            limit = lo if isinstance(err.value, int) and err.value < lo else hi
            return p.ResultCode.INVALID_ARGUMENT, err.index, limit
        cls = type(msg)
        if cls in _SPEED_INDEX:
            idx = _SPEED_INDEX[cls]
            lo, hi = self.params["min_speed"], self.params["max_speed"]
            if msg.speed_mm_s < lo:
                return p.ResultCode.INVALID_ARGUMENT, idx, lo
            if msg.speed_mm_s > hi:
                return p.ResultCode.INVALID_ARGUMENT, idx, hi
        if cls not in _MOTION:
            return None
        if self.estop:
            return p.ResultCode.DENIED_ESTOP, NO_FIELD, 0
        if self.failsafe:
            return p.ResultCode.DENIED_FAILSAFE, NO_FIELD, 0
        if self.moving or (cls in _AT_REST_ONLY and not self.at_rest):
            return p.ResultCode.REJECTED_BUSY, NO_FIELD, 0
        if cls in _MOVES and self.params["gyro_enabled"] and not self.gyro.calibrated:
            return p.ResultCode.NOT_CALIBRATED, NO_FIELD, 0
        caps = self.capabilities
        if cls is p.CmdCalibrate and not caps & p.Capability.GYRO:
            return p.ResultCode.UNSUPPORTED, NO_FIELD, 0
        if cls is p.CmdPolygon and msg.closure and not caps & p.Capability.POLYGON_CLOSURE:
            return p.ResultCode.UNSUPPORTED, NO_FIELD, 0
        return None

    # ---- moves and calibration -------------------------------------------------------------

    def _move_settings(self: Firmware) -> MoveSettings:
        prm = self.params
        return MoveSettings(self.geometry, prm["max_accel"], prm["turn_tolerance"],
                            prm["turn_lead"])

    def _start_move(self: Firmware, msg: Any, kind: p.MoveKind, **kw: Any) -> None:
        move = Move(kind, msg.request_id, msg.MSG_ID, self.time_ms, self.period_index, self.pid,
                    self._move_settings(), speed_mm_s=msg.speed_mm_s, **kw)
        self.ack(msg.request_id, msg.MSG_ID, p.ResultCode.ACCEPTED)
        self.begin_move(move)

    def _cmd_straight(self: Firmware, msg: p.CmdStraight) -> None:
        self._start_move(msg, p.MoveKind.STRAIGHT, distance_mm=msg.distance_mm)

    def _cmd_turn(self: Firmware, msg: p.CmdTurn) -> None:
        self._start_move(msg, p.MoveKind.TURN, angle_mdeg=msg.angle_mdeg)

    def _cmd_polygon(self: Firmware, msg: p.CmdPolygon) -> None:
        self._start_move(msg, p.MoveKind.POLYGON, sides=msg.sides, side_mm=msg.side_mm,
                         closure=bool(msg.closure), clockwise=bool(msg.clockwise))

    def _cmd_calibrate(self: Firmware, msg: p.CmdCalibrate) -> None:
        job = CalibrationJob(msg.request_id, msg.MSG_ID, msg.duration_ms, self.time_ms,
                             self.period_index)
        self.ack(msg.request_id, msg.MSG_ID, p.ResultCode.ACCEPTED)
        self.begin_calibration(job)

    # ---- stops -----------------------------------------------------------------------------

    def _cmd_stop(self: Firmware, msg: p.CmdStop) -> None:
        self.ack(msg.request_id, msg.MSG_ID, p.ResultCode.COMPLETED, 100)
        if self.move is not None:
            self.move.request_stop()  # ends ABORTED_STOP once at rest
        if self.calibration is not None:
            self.finish_calibration(p.ResultCode.ABORTED_STOP)  # at rest already

    def _cmd_estop(self: Firmware, msg: p.CmdEstop) -> None:
        self.latch_estop()
        self.ack(msg.request_id, msg.MSG_ID, p.ResultCode.COMPLETED, 100)

    def _cmd_clear_estop(self: Firmware, msg: p.CmdClearEstop) -> None:
        if self.estop:
            self.estop = False
            self._event(p.EventCode.ESTOP_CLEARED, p.Severity.INFO, 0, "emergency stop released")
        self.ack(msg.request_id, msg.MSG_ID, p.ResultCode.COMPLETED, 100)

    def _cmd_reset_pose(self: Firmware, msg: p.CmdResetPose) -> None:
        self.reset_pose()
        self.ack(msg.request_id, msg.MSG_ID, p.ResultCode.COMPLETED, 100)

    # ---- parameters ------------------------------------------------------------------------

    def _cmd_set_telemetry_rate(self: Firmware, msg: p.CmdSetTelemetryRate) -> None:
        self._apply_param("telemetry_rate", msg.rate_hz)
        self.ack(msg.request_id, msg.MSG_ID, p.ResultCode.COMPLETED, 100)

    def _cmd_param_list(self: Firmware, msg: p.ParamList) -> None:
        if len(self._param_jobs) >= PARAM_JOBS_MAX:  # bounded memory, as the C firmware's
            self.ack(msg.request_id, msg.MSG_ID, p.ResultCode.REJECTED_BUSY)
            return
        if self._v11:  # a long command: ACCEPTED now, COMPLETED after the last PARAM_VALUE
            self.ack(msg.request_id, msg.MSG_ID, p.ResultCode.ACCEPTED)
        self.queue_param_list(msg.request_id)

    def _cmd_param_get(self: Firmware, msg: p.ParamGet) -> None:
        pdef = p.PARAMS_BY_ID.get(msg.param_id)
        if pdef is None:
            self.ack(msg.request_id, msg.MSG_ID, p.ResultCode.UNKNOWN_PARAM)
            return
        self._send(self.param_value(msg.request_id, _index_of(pdef.param_id)))
        self.ack(msg.request_id, msg.MSG_ID, p.ResultCode.COMPLETED, 100)

    def _cmd_param_set(self: Firmware, msg: p.ParamSet) -> None:
        code, detail = self.params.check_set(msg.param_id, msg.value, moving=self.moving)
        if code != p.ResultCode.COMPLETED:
            field = 2 if code == p.ResultCode.INVALID_ARGUMENT else NO_FIELD
            self.ack(msg.request_id, msg.MSG_ID, code, 0, field, detail)
            return
        pdef = p.PARAMS_BY_ID[msg.param_id]
        changed = self._apply_param(pdef.name, msg.value, announce=False)
        self._send(self.param_value(msg.request_id, _index_of(pdef.param_id)))
        self.ack(msg.request_id, msg.MSG_ID, p.ResultCode.COMPLETED, 100)
        if changed:
            self._announce_param(pdef.name)

    def _apply_param(self: Firmware, name: str, raw: int, *, announce: bool = True) -> bool:
        """Store and apply a value; returns whether the value in force changed."""
        old = self.params[name]
        new = self.params.set(name, raw)
        if new == old:
            return False
        self.apply_param(name)
        if announce:
            self._announce_param(name)
        return True

    def _announce_param(self: Firmware, name: str) -> None:
        value = self.params[name]
        self._event(p.EventCode.PARAM_CHANGED, p.Severity.INFO, value, f"{name}={value}"[:40])


def _index_of(param_id: int) -> int:
    return _PARAM_INDEX[param_id]


_PARAM_INDEX = {pid: i for i, pid in enumerate(p.PARAMS_BY_ID)}

_HANDLERS: dict[type[p.Message], Any] = {
    p.CmdStraight: CommandHandlers._cmd_straight,
    p.CmdTurn: CommandHandlers._cmd_turn,
    p.CmdPolygon: CommandHandlers._cmd_polygon,
    p.CmdStop: CommandHandlers._cmd_stop,
    p.CmdEstop: CommandHandlers._cmd_estop,
    p.CmdClearEstop: CommandHandlers._cmd_clear_estop,
    p.CmdCalibrate: CommandHandlers._cmd_calibrate,
    p.CmdSetTelemetryRate: CommandHandlers._cmd_set_telemetry_rate,
    p.CmdResetPose: CommandHandlers._cmd_reset_pose,
    p.ParamList: CommandHandlers._cmd_param_list,
    p.ParamGet: CommandHandlers._cmd_param_get,
    p.ParamSet: CommandHandlers._cmd_param_set,
}
