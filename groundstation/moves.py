"""Running one experiment move end to end on a connected link, and reporting it.

:func:`run_move` does what an operator does by hand: optionally switches the gyro off
(``gyro_enabled`` = 0, restored afterwards), calibrates when the gyro is on and not yet
calibrated, snapshots the true pose (emulators), sends the move, follows its progress, and
builds a report with the odometry result and, where SIM_TRUTH exists, the true deviations
(:mod:`groundstation.analysis`).
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from groundstation import analysis
from groundstation.errors import (
    CommandFailed,
    CommandLost,
    CommandRefused,
    CommandTimeout,
    GroundStationError,
    ParamError,
)
from groundstation.link import CommandHandle as Handle
from groundstation.link import CommandResult, Link
from groundstation.link.link import LinkState
from protocol import (
    Ack,
    Capability,
    ParamValue,
    ResultCode,
    StatusFlags,
    u32,
    u32_after,
    u32_signed,
)
from protocol.procedures import DEFAULT_CALIBRATION_S

if TYPE_CHECKING:  # pragma: no cover
    import numpy as np

    from protocol import MoveResult

ProgressFn = Callable[[float, str], None]

#: How long an interrupted run keeps sending CMD_STOP for its ACK (SPEC §8 retries included).
STOP_DEADLINE_S = 3.0


@dataclass(frozen=True)
class StopOutcome:
    """How the CMD_STOP sent for an interrupted run ended."""

    acknowledged: bool
    sends: int
    elapsed_s: float
    why: str = ""

    def __str__(self) -> str:
        if self.acknowledged:
            return (f"robot stopped: CMD_STOP acknowledged after {self.sends} "
                    f"send{'s' if self.sends != 1 else ''} in {self.elapsed_s:.2f} s")
        return (f"CMD_STOP NOT acknowledged ({self.sends} sends in {self.elapsed_s:.1f} s"
                f"{'; ' + self.why if self.why else ''}): only the device's failsafe stops the "
                "robot, 500 ms after the last frame it receives")


def stop_robot(link: Link, deadline_s: float = STOP_DEADLINE_S) -> StopOutcome:
    """Send CMD_STOP until the device acknowledges it or ``deadline_s`` passes.

    Each request is retransmitted as SPEC §8 says; one whose retries all went unanswered (a
    lossy link) is followed by a new one while time is left, because a stop that never arrived
    leaves the robot driving until its failsafe trips.
    """
    start = time.monotonic()
    sends = 0
    why = ""
    while (left := deadline_s - (time.monotonic() - start)) > 0:
        try:
            handle = link.stop()
        except GroundStationError as exc:  # the link is closed or the port gone: no way to send
            why = str(exc)
            break
        try:
            result = handle.wait(left)
            sends += result.sends
            return StopOutcome(True, sends, time.monotonic() - start)
        except (CommandFailed, CommandRefused) as exc:  # answered: the device heard it
            sends += handle.sends
            return StopOutcome(True, sends, time.monotonic() - start, str(exc))
        except (TimeoutError, GroundStationError) as exc:
            sends += handle.sends
            why = str(exc)
    return StopOutcome(False, sends, time.monotonic() - start, why)


@dataclass(frozen=True)
class MoveSpec:
    """What to drive. ``kind`` is straight, turn or polygon; SI units, degrees for angles."""

    kind: str
    distance_m: float = 0.0
    angle_deg: float = 0.0
    speed_m_s: float = 0.3
    sides: int = 4
    side_m: float = 1.0
    closure: bool = True
    clockwise: bool = False

    def describe(self) -> dict[str, Any]:
        if self.kind == "straight":
            return {"kind": "straight", "distance_m": self.distance_m,
                    "speed_m_s": self.speed_m_s}
        if self.kind == "turn":
            return {"kind": "turn", "angle_deg": self.angle_deg, "speed_m_s": self.speed_m_s}
        return {"kind": "polygon", "sides": self.sides, "side_m": self.side_m,
                "speed_m_s": self.speed_m_s, "closure": self.closure,
                "clockwise": self.clockwise}

    def report(self, rows: np.ndarray | None, start: analysis.Pose2D | None,
               move_result: MoveResult | None) -> dict[str, Any]:
        """The analysis of a run of this move: its odometry from ``move_result``, its true path
        from the SIM_TRUTH ``rows`` (from ``start``) when there are any."""
        if self.kind == "straight":
            return analysis.straight_report(self.distance_m, rows, start, move_result)
        if self.kind == "turn":
            return analysis.turn_report(self.angle_deg, rows, start, move_result)
        return analysis.polygon_report(self.sides, self.side_m, self.clockwise, rows, start,
                                       move_result)


def has_truth(link: Link) -> bool:
    info = link.device_info
    return info is not None and bool(info.capabilities & Capability.SIM_TRUTH)


def wait_status(link: Link, timeout: float = 3.0) -> None:
    """Wait for the first state report (TELEMETRY, HEARTBEAT or DEVICE_STATUS)."""
    if not link.wait_for(lambda: link.store.state is not None, timeout):
        raise GroundStationError(f"{link.port}: the device sends no status")


PARAM_READ_BUDGET_S = 10.0
"""How long a parameter read keeps asking (SPEC §8: a lost PARAM_VALUE is recovered by asking
again): a time budget, not a small count, so a lossy line (1 %) does not end a session."""


def get_param(link: Link, name: str | int, *, budget_s: float = PARAM_READ_BUDGET_S,
              timeout: float = 5.0) -> ParamValue:
    """A parameter as the device reports it now.

    The ACK can arrive while the PARAM_VALUE before it was lost on the line, or the request can
    time out unanswered: a read is harmless to repeat, so it is asked again (a new request)
    until ``budget_s`` of host time has passed.
    """
    deadline = time.monotonic() + budget_s
    tries = 0
    while True:
        tries += 1
        try:
            result = link.param_get(name).wait(timeout)
        except CommandTimeout:
            result = None
        if result is not None and result.param_values:
            return result.param_values[-1]
        if time.monotonic() >= deadline:
            break
    raise GroundStationError(f"{name}: the device sent no PARAM_VALUE ({tries} tries in "
                             f"{budget_s:g} s)")


def read_param(link: Link, name: str, timeout: float = 5.0) -> int:
    """The raw value of a parameter, asked of the device."""
    return get_param(link, name, timeout=timeout).value


def calibrate(link: Link, duration_s: float, progress: ProgressFn | None = None) -> None:
    handle = link.calibrate(duration_s)
    _follow(handle, progress, "calibrating")
    handle.wait(check=True)


def _follow(handle: Handle, progress: ProgressFn | None, label: str) -> None:
    """Report progress until the command ends (no sleeping: wakes on each update)."""
    if progress is None:
        return
    last = -1.0
    while not handle.done():
        handle.join(0.2)
        mp = handle.move_progress
        if mp is not None:
            fraction = mp.progress_permille / 1000
            text = (f"{label} {fraction * 100:5.1f}%  segment {mp.segment + 1}/{mp.segments}  "
                    f"{mp.distance_mm / 1e3:6.2f} m  {mp.angle_mdeg / 1e3:7.1f} deg")
        else:
            fraction = handle.progress / 100
            text = f"{label} {handle.progress:3d}%"
        if fraction != last:
            progress(fraction, text)
            last = fraction


def _send(link: Link, spec: MoveSpec) -> Handle:
    if spec.kind == "straight":
        return link.straight(spec.distance_m, spec.speed_m_s)
    if spec.kind == "turn":
        return link.turn(spec.angle_deg, spec.speed_m_s)
    if spec.kind == "polygon":
        return link.polygon(spec.sides, spec.side_m, spec.speed_m_s, closure=spec.closure,
                            clockwise=spec.clockwise)
    raise ValueError(f"unknown move kind {spec.kind!r}")


def run_move(link: Link, spec: MoveSpec, *, gyro: bool = True,
             calibrate_s: float = DEFAULT_CALIBRATION_S,
             progress: ProgressFn | None = None) -> dict[str, Any]:
    """Drive ``spec`` and return the report (see module doc). Stops the robot on Ctrl-C."""
    wait_status(link)
    restore: int | None = None
    gyro_now = read_param(link, "gyro_enabled")
    if not gyro and gyro_now:
        link.param_set_raw("gyro_enabled", 0).wait(5)
        restore = gyro_now
    elif gyro and not gyro_now:
        link.param_set_raw("gyro_enabled", 1).wait(5)
        restore = gyro_now
    try:
        return _run(link, spec, gyro, calibrate_s, progress)
    except (KeyboardInterrupt, SystemExit) as exc:  # Ctrl-C or SIGTERM: stop the robot first
        exc.stop_outcome = stop_robot(link)  # main() prints it
        raise
    finally:
        if restore is not None:
            with contextlib.suppress(GroundStationError, TimeoutError):
                link.param_set_raw("gyro_enabled", restore).wait(5)


def _run(link: Link, spec: MoveSpec, gyro: bool, calibrate_s: float,
         progress: ProgressFn | None) -> dict[str, Any]:
    store = link.store
    calibrated_now = False
    if gyro and not store.flags & StatusFlags.CALIBRATED:
        calibrate(link, calibrate_s, progress)
        calibrated_now = True
    truth = has_truth(link)
    if truth and not link.wait_for(lambda: store.truth.total > 0, 3.0):
        truth = False
    start_row, cursor = _truth_start(link) if truth else (None, store.truth.total)
    handle = _send(link, spec)
    try:
        _follow(handle, progress, spec.kind)
        result: CommandResult | CommandLost = _wait(handle)
    except CommandRefused as exc:
        if exc.result != ResultCode.NOT_CALIBRATED or calibrated_now:
            raise
        calibrate(link, calibrate_s, progress)  # the flags we saw were stale
        start_row, cursor = _truth_start(link) if truth else (None, store.truth.total)
        handle = _send(link, spec)
        _follow(handle, progress, spec.kind)
        result = _wait(handle)
    if isinstance(result, CommandLost):
        _catch_up(link)
    end_ms = link.device_time_ms
    rows = None
    start = None
    if truth and start_row is not None:
        # one SIM_TRUTH stamped after the final ACK: the robot is at rest there
        if end_ms is not None:
            link.wait_for(lambda: _truth_after(store, end_ms), 3.0)
        rows, _ = store.truth.since(cursor)
        start = analysis.truth_pose(start_row)
    body = spec.report(rows, start, handle.move_result)
    if isinstance(result, CommandLost):  # the outcome is unknown, the rest is still a report
        head = {"result": "LOST", "error": str(result), "request_id": handle.request_id,
                "sends": handle.sends,
                "wall_time_s": time.monotonic() - handle.first_sent_wall}
    else:
        head = {"result": result.result.name, "request_id": result.request_id,
                "sends": result.sends, "wall_time_s": result.duration_s}
    return {"move": spec.describe(), "gyro": gyro, "calibrated_first": calibrated_now,
            "calibrated_s": calibrate_s if calibrated_now else None,
            **head, **body}


def _catch_up(link: Link) -> None:
    """After a command was lost to an outage: wait a little for the link to come back and for
    a DEVICE_STATUS sent after that, so the report has the device's own counters (failsafes)."""
    if not link.wait_for(lambda: link.state == LinkState.CONNECTED, 3.0):
        return
    since = link.device_time_ms
    if since is not None:
        link.wait_for(lambda: link.store.status is not None
                      and u32_signed(link.store.status.time_ms, since) > 0, 1.5)


def _wait(handle: Handle) -> CommandResult | CommandLost:
    """The move's result, or the CommandLost saying the device went quiet about it (a cut
    link): the report is built either way, so nothing the operator should read is dropped."""
    try:
        return handle.wait()
    except CommandLost as exc:
        return exc


def _truth_start(link: Link) -> tuple[Any, int]:
    """The move's start pose, and the row count before it: a SIM_TRUTH stamped after both the
    latest device time seen and the period of the latest ACK. A calibration resets the pose
    (and with it the frame SIM_TRUTH is given in) in the period of its final ACK, and SIM_TRUTH
    comes only every other period: the row last received may still be in the old frame, off by
    the previous moves' heading (4 of 2220 report runs were)."""
    store = link.store
    since = link.device_time_ms
    latest_ack = store.latest.get(Ack.DEF.name)
    if latest_ack is not None and latest_ack[1].time_ms:  # a 1.0 device leaves ACK.time_ms 0
        after_ack = u32(latest_ack[1].time_ms + 1)
        if since is None or u32_after(after_ack, since):
            since = after_ack
    if since is not None:
        link.wait_for(lambda: _truth_after(store, since), 3.0)
    return store.truth.last(), store.truth.total


def _truth_after(store: Any, time_ms: int) -> bool:
    last = store.truth.last()
    return last is not None and u32_after(int(last["time_ms"]), time_ms)


EndErrorFn = Callable[[dict[str, Any]], float]
"""Asked after the calibration turn with its report: the end heading error in degrees
(counter-clockwise positive, -180..180), e.g. the operator's reading of a floor mark."""


def truth_end_error(report: dict[str, Any]) -> float:
    """The end heading error from SIM_TRUTH (emulators): the true turn less whole turns."""
    truth = report.get("truth")
    if truth is None:
        raise GroundStationError("this device sends no SIM_TRUTH: give the end heading "
                                 "error yourself")
    actual = float(truth["actual_turn_deg"])
    turns = round(float(report["commanded_deg"]) / 360.0)
    return (actual - 360.0 * turns + 180.0) % 360.0 - 180.0


SCALE_TURNS = 2
"""Full turns of a scale calibration unless the operator says otherwise (CLI and UI)."""
SCALE_SPEED_M_S = 0.32
"""Wheel speed of the calibration turns unless the operator says otherwise (CLI and UI)."""


@dataclass(frozen=True)
class ScaleTurns:
    """The first half of a scale calibration: what the gyro said of ``turns`` full turns.

    The second half, :func:`scale_from`, needs the end heading error, which an operator may
    take any time to give (the UI asks in a dialog, the CLI on stdin)."""

    turns: int
    old_ppm: int
    estimated_deg: float
    report: dict[str, Any]

    @property
    def truth_error_deg(self) -> float | None:
        """The end heading error from SIM_TRUTH, None when the device sent none."""
        if self.report.get("truth") is None:
            return None
        return truth_end_error(self.report)


def scale_turns(link: Link, turns: int, speed_m_s: float, *, calibrate_s: float,
                progress: ProgressFn | None = None) -> ScaleTurns:
    """Null at rest, then ``turns`` full turns on the spot by the gyro (nothing is written).
    Raises ValueError for a number of turns that cannot give a scale, GroundStationError when
    the turn did not end with the gyro's measurement (stopped, e-stopped, refused)."""
    from protocol.scalecal import MAX_TURNS

    if turns == 0 or abs(turns) > MAX_TURNS:
        raise ValueError(f"turns must be 1..{MAX_TURNS} full turns either way, got {turns}")
    wait_status(link)
    old = read_param(link, "gyro_scale")
    calibrate(link, calibrate_s, progress)
    report = run_move(link, MoveSpec("turn", angle_deg=360.0 * turns, speed_m_s=speed_m_s),
                      gyro=True, calibrate_s=calibrate_s, progress=progress)
    # FAILED is a turn that did not settle inside the tolerance in time (a badly scaled unit
    # winds the loop's integral up over several turns); its MOVE_RESULT still says what the
    # gyro measured, which is all the calibration needs
    if report.get("result") not in ("COMPLETED", "FAILED") or "odometry_turn_deg" not in report:
        raise GroundStationError(f"the calibration turn ended {report.get('result')}")
    return ScaleTurns(turns, old, float(report["odometry_turn_deg"]), report)


def scale_from(measured: ScaleTurns, end_error_deg: float) -> int:
    """The new ``gyro_scale`` (ppm) for the operator's end heading error; raises
    ScaleCalibrationError (a ValueError, its text in degrees) when it gives no usable scale."""
    from protocol.scalecal import new_gyro_scale_ppm

    return new_gyro_scale_ppm(measured.old_ppm, measured.turns, measured.estimated_deg,
                              end_error_deg)


def calibrate_scale(link: Link, turns: int, speed_m_s: float, end_error: EndErrorFn, *,
                    calibrate_s: float, write: bool = True,
                    progress: ProgressFn | None = None) -> dict[str, Any]:
    """The gyro scale calibration: null at rest, ``turns`` full turns on the spot by the
    gyro, the end heading error from ``end_error``, and ``gyro_scale`` = old x true turn /
    the gyro's estimate (:func:`protocol.scalecal.new_gyro_scale_ppm`), written with
    PARAM_SET unless ``write`` is False. Raises ScaleCalibrationError (a ValueError) on inputs
    that give no usable scale; nothing is written then."""
    measured = scale_turns(link, turns, speed_m_s, calibrate_s=calibrate_s, progress=progress)
    error = float(end_error(measured.report))
    new = scale_from(measured, error)
    if write:
        result = link.param_set_raw("gyro_scale", new).wait(10)
        if not result.ok:
            raise ParamError(f"PARAM_SET gyro_scale={new}: {result.result.name}")
    report = measured.report
    return {"turns": turns, "estimated_turn_deg": measured.estimated_deg,
            "end_error_deg": error, "old_gyro_scale_ppm": measured.old_ppm,
            "gyro_scale_ppm": new, "written": write,
            "turn_result": report.get("result"), "odometry": report.get("odometry")}
