"""A recording as the UI's replay screen reads it: the one replay engine's
:class:`~groundstation.recording.timeline.Timeline` (decoded once, on the live view's device-time
axis) seen in display units, with the log the screen shows and the moves sent.

The :class:`~groundstation.ui.replay_player.ReplayPlayer` only moves a cursor over it, so seeks
and single steps are O(log n).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from groundstation.errors import GroundStationError
from groundstation.recording.timeline import Timeline, load_timeline
from groundstation.store import LogEntry
from groundstation.ui.errors import RecordingLoadError
from groundstation.ui.formatting import fmt_duration
from groundstation.ui.intended import IntendedPath, Pose, intended_path
from groundstation.ui.series import TELEMETRY_FIELDS, TRUTH_FIELDS, Columns, rows_columns
from groundstation.ui.validation import describe
from protocol import (
    Ack,
    CmdPolygon,
    CmdStraight,
    CmdTurn,
    Frame,
    Message,
    MoveResult,
    ResultCode,
    Severity,
)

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
    #: Host-clock span of the recording, first to last frame: what ``groundstation info``
    #: calls its duration. It differs from :attr:`duration` (device time, telemetry first to
    #: last): the handshake comes before the first telemetry, and a reboot restarts the device
    #: clock.
    host_duration: float = 0.0
    loaded: bool = True  # False: the first part, the rest of the file still being read

    @property
    def duration(self) -> float:
        """Device-time span of the telemetry."""
        return self.end - self.start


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


def load_replay(path: str | os.PathLike[str],
                progress: Callable[[float], None] | None = None,
                partial: Callable[[ReplayData], None] | None = None) -> ReplayData:
    """Open a recording for the replay screen. Raises :class:`RecordingLoadError` with the
    reason. ``progress(fraction)`` is called as it is read (a long recording takes seconds),
    ``partial(data)`` once with its first part (see ``load_timeline``), so the screen can open
    on it at once."""

    def first_part(timeline: Timeline) -> None:
        if partial is not None and len(timeline.telemetry) > 1:
            partial(replay_data(timeline))

    try:
        timeline = load_timeline(path, progress=progress, items=False,
                                 partial=first_part if partial is not None else None)
    except GroundStationError as exc:
        raise RecordingLoadError(str(exc)) from None
    return replay_data(timeline)


def replay_data(timeline: Timeline) -> ReplayData:
    """The UI's view of a timeline: display units, the screen's log texts, intended paths."""
    telemetry = rows_columns(timeline.telemetry, TELEMETRY_FIELDS)
    truth = rows_columns(timeline.truth, TRUTH_FIELDS)
    if not len(telemetry):
        raise RecordingLoadError(f"{timeline.path}: no TELEMETRY in the recording "
                                 f"({timeline.frames} frames)")
    log = list(timeline.log)
    moves: list[tuple[float, Message]] = []
    names: dict[tuple[int, int], str] = {}
    for ri in timeline.notable:  # commands sent, final ACKs, MOVE_RESULTs, in file order
        if not isinstance(ri.item, Frame):
            continue
        msg = ri.item.msg
        host, now = ri.t_ns / 1e9, ri.device_s
        if ri.direction == "tx":
            names[(msg.request_id, msg.MSG_ID)] = describe(msg)
            log.append(LogEntry(host, Severity.INFO, "host",
                                f"sent {describe(msg)} (#{msg.request_id})", now))
            if isinstance(msg, MOVES):
                moves.append((now, msg))
        elif isinstance(msg, Ack):
            refused = msg.result not in (ResultCode.ACCEPTED, ResultCode.COMPLETED)
            log.append(LogEntry(host, Severity.WARNING if refused else Severity.INFO, "device",
                                _ack_text(msg, names), now))
        elif isinstance(msg, MoveResult):
            log.append(LogEntry(host, Severity.INFO, "device", _result_text(msg), now))
    log.sort(key=lambda e: (e.device_time_s, e.host_time))
    recorded = tuple(RecordedMove(t, m, intended_path(m, _pose_at(telemetry, t)))
                     for t, m in moves)
    start, end = float(telemetry.t[0]), float(telemetry.t[-1])
    return ReplayData(timeline.path, telemetry, truth, tuple(log), recorded, start, end,
                      timeline.frames, timeline.bad_frames, timeline.device, timeline.note,
                      np.array([e.device_time_s for e in log], dtype=np.float64),
                      timeline.host_duration, timeline.loaded)


def _pose_at(telemetry: Columns, t: float) -> Pose:
    i = max(0, int(np.searchsorted(telemetry.t, t, side="right")) - 1)
    return Pose(float(telemetry["x"][i]), float(telemetry["y"][i]),
                float(telemetry["theta"][i]))
