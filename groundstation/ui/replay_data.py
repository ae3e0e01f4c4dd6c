"""Load an MCAP recording (the link layer's :class:`~groundstation.recording.Recording`) into
arrays the plots read directly, plus the event log and the moves sent, all on device time.

Why not the link layer's :class:`~groundstation.recording.Player`: it paces on host time and
rebuilds its store from the start on every backward seek. The UI replays on the *device's*
clock (1x is the robot's real speed, even for a session recorded on an accelerated emulator),
and needs seeks and single steps in O(log n): so it decodes the raw frames once, here, and the
:class:`~groundstation.ui.replay_player.ReplayPlayer` only moves a cursor.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from groundstation.errors import GroundStationError
from groundstation.recording import Recording
from groundstation.recording.reader import DAMAGE
from groundstation.recording.writer import LINK_STATE_TOPIC
from groundstation.ui.backend import LogEntry
from groundstation.ui.errors import RecordingLoadError
from groundstation.ui.formatting import fmt_duration
from groundstation.ui.intended import IntendedPath, Pose, intended_path
from groundstation.ui.series import TELEMETRY_FIELDS, TRUTH_FIELDS, Columns, DeviceClock
from groundstation.ui.validation import describe
from protocol import (
    Ack,
    CmdPolygon,
    CmdStraight,
    CmdTurn,
    DeviceInfo,
    Event,
    EventCode,
    Frame,
    FrameFlags,
    Message,
    MoveResult,
    ResultCode,
    Severity,
    SimTruth,
    Telemetry,
)
from protocol.messages import clock_ms

MOVES = (CmdStraight, CmdTurn, CmdPolygon)


@dataclass(frozen=True)
class RecordedMove:
    """A move command as sent, and the path it was meant to follow."""

    time_s: float  # device time when it was sent
    command: Message
    intended: IntendedPath | None


@dataclass(frozen=True)
class ReplayData:
    path: Path
    telemetry: Columns
    truth: Columns
    log: tuple[LogEntry, ...]  # in device-time order
    moves: tuple[RecordedMove, ...]
    start: float
    end: float
    frames: int
    bad_frames: int
    device: str = ""
    note: str = ""  # e.g. "truncated file: read up to the break"
    log_times: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def duration(self) -> float:
        return self.end - self.start


def _columns(t: list[float], rows: list[tuple[int, ...]], names: list[str],
             fields: dict[str, tuple[str, float]]) -> Columns:
    if not rows:
        return Columns()
    arr = np.asarray(rows, dtype=np.float64)
    index = {n: i for i, n in enumerate(names)}
    data = {name: arr[:, index[wire]] * factor for name, (wire, factor) in fields.items()}
    return Columns(np.asarray(t, dtype=np.float64), data)


def _ack_text(ack: Ack, names: dict[tuple[int, int], str]) -> str:
    what = names.get((ack.request_id, ack.command_id), f"command 0x{ack.command_id:02X}")
    try:
        code = ResultCode(ack.result).name
    except ValueError:
        code = str(ack.result)
    text = f"{what} (#{ack.request_id}): {code}"
    if ack.result == ResultCode.INVALID_ARGUMENT:
        text += f" field {ack.field}, limit {ack.detail}"
    return text


def _result_text(mr: MoveResult) -> str:
    try:
        code = ResultCode(mr.result).name
    except ValueError:
        code = str(mr.result)
    return (f"move #{mr.request_id} {code}: {mr.distance_mm / 1000:.3f} m, yaw "
            f"{mr.yaw_mdeg / 1000:+.2f}°, heading error {mr.heading_error_mdeg / 1000:+.2f}°, "
            f"end ({mr.x_mm / 1000:.3f}, {mr.y_mm / 1000:.3f}) m in "
            f"{fmt_duration(mr.duration_ms / 1000)}")


def load_replay(path: str | os.PathLike[str]) -> ReplayData:
    """Decode a whole recording. Raises :class:`RecordingLoadError` with the reason."""
    path = Path(path)
    try:
        recording = Recording(path)
        items = list(recording.raw_frames())
    except GroundStationError as exc:
        raise RecordingLoadError(str(exc)) from None
    except DAMAGE as exc:  # a foreign or damaged file: say so, never crash the UI
        raise RecordingLoadError(f"{path}: cannot read ({exc})") from None
    clock = DeviceClock()
    tel_t: list[float] = []
    tel_rows: list[tuple[int, ...]] = []
    truth_t: list[float] = []
    truth_rows: list[tuple[int, ...]] = []
    log: list[LogEntry] = []
    moves: list[tuple[float, Message]] = []
    names: dict[tuple[int, int], str] = {}
    host_dev: list[tuple[float, float]] = []  # (host s, device s) pairs to place host events
    now: float | None = None
    frames = bad = 0
    device = ""
    for t_ns, direction, item in items:
        host = t_ns / 1e9
        if not isinstance(item, Frame):
            bad += 1
            continue
        frames += 1
        msg = item.msg
        if direction == "tx":
            if item.flags & FrameFlags.RETRANSMIT or not msg.DEF.command:
                continue
            names[(msg.request_id, msg.MSG_ID)] = describe(msg)  # type: ignore[attr-defined]
            log.append(LogEntry(host, Severity.INFO, "host", f"sent {describe(msg)} "
                                f"(#{msg.request_id})", now))  # type: ignore[attr-defined]
            if isinstance(msg, MOVES):
                moves.append((now if now is not None else 0.0, msg))
            continue
        time_ms = clock_ms(msg)
        if time_ms is not None:
            now = clock.at(time_ms)
            host_dev.append((host, now))
        if isinstance(msg, Telemetry):
            tel_t.append(now)  # type: ignore[arg-type]
            tel_rows.append(tuple(msg))
        elif isinstance(msg, SimTruth):
            truth_t.append(now)  # type: ignore[arg-type]
            truth_rows.append(tuple(msg))
        elif isinstance(msg, Event):
            try:
                code = EventCode(msg.code).name
                severity = Severity(msg.severity)
            except ValueError:
                code, severity = str(msg.code), Severity.INFO
            log.append(LogEntry(host, severity, "device", f"{code}: {msg.text}", now))
        elif isinstance(msg, Ack) and msg.result != ResultCode.IN_PROGRESS:
            refused = msg.result not in (ResultCode.ACCEPTED, ResultCode.COMPLETED)
            log.append(LogEntry(host, Severity.WARNING if refused else Severity.INFO, "device",
                                _ack_text(msg, names), now))
        elif isinstance(msg, MoveResult):
            log.append(LogEntry(host, Severity.INFO, "device", _result_text(msg), now))
        elif isinstance(msg, DeviceInfo) and not device:
            device = f"{msg.firmware_name} {msg.fw_major}.{msg.fw_minor}.{msg.fw_patch}"
    tel_names = [f.name for f in Telemetry.DEF.fields]
    truth_names = [f.name for f in SimTruth.DEF.fields]
    telemetry = _columns(tel_t, tel_rows, tel_names, TELEMETRY_FIELDS)
    truth = _columns(truth_t, truth_rows, truth_names, TRUTH_FIELDS)
    if not len(telemetry):
        raise RecordingLoadError(f"{path}: no TELEMETRY in the recording ({frames} frames)")
    log.extend(_link_states(recording, host_dev))
    start, end = float(telemetry.t[0]), float(telemetry.t[-1])
    # host events before the first device time belong at the start
    log = [e if e.device_time_s is not None else LogEntry(e.wall_time, e.severity, e.source,
                                                          e.text, start) for e in log]
    log.sort(key=lambda e: (e.device_time_s, e.wall_time))  # type: ignore[arg-type, return-value]
    recorded = tuple(RecordedMove(t, m, intended_path(m, _pose_at(telemetry, t)))
                     for t, m in moves)
    note = ""
    if recording.truncated:
        note = f"truncated file, read up to the break: {recording.error or 'no summary'}"
    return ReplayData(path, telemetry, truth, tuple(log), recorded, start, end, frames, bad,
                      device, note, np.array([e.device_time_s for e in log], dtype=np.float64))


def _pose_at(telemetry: Columns, t: float) -> Pose:
    i = max(0, int(np.searchsorted(telemetry.t, t, side="right")) - 1)
    return Pose(float(telemetry["x"][i]), float(telemetry["y"][i]),
                float(telemetry["theta"][i]))


def _link_states(recording: Recording, host_dev: list[tuple[float, float]]) -> list[LogEntry]:
    """The ground station's link-state notes, placed on device time by host time."""
    out: list[LogEntry] = []
    if not host_dev:
        return out
    hosts = np.array([h for h, _ in host_dev])
    devs = np.array([d for _, d in host_dev])
    try:
        for m in recording.messages([LINK_STATE_TOPIC]):
            value = json.loads(m.data)
            state, reason = value.get("state", "?"), value.get("reason", "")
            host = m.log_time_ns / 1e9
            severity = Severity.WARNING if state in ("lost", "failed") else Severity.INFO
            out.append(LogEntry(host, severity, "link", f"link {state}: {reason}".rstrip(": "),
                                float(np.interp(host, hosts, devs))))
    # link notes are a nicety: a damaged channel (unreadable, bad JSON, JSON that is not an
    # object) must not stop the replay
    except (GroundStationError, ValueError, AttributeError):
        return out
    return out
