"""The interface between the UI and the link layer, and the plain data it hands over.

The UI never touches serial ports, threads of the link layer or its futures directly. It reads a
cheap :class:`LinkSnapshot` and the :class:`~groundstation.ui.series.TelemetrySource` on a timer,
drains :class:`LogEntry` items, and runs blocking calls (connect, commands, parameters) in
Textual thread workers. Everything here is immutable so any thread may build it.

Two implementations: :class:`groundstation.ui.link_backend.LinkBackend` (the real link layer, or
the embedded emulator) and :class:`groundstation.ui.fake.FakeBackend` (fixed data for tests).
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

from groundstation.moves import ScaleTurns
from groundstation.store import LogEntry
from groundstation.ui.series import TelemetrySource
from protocol import (
    Capability,
    DeviceStatus,
    Message,
    MoveResult,
    MoveState,
    ParamType,
    ResultCode,
    StatusFlags,
)
from protocol.framing import ERROR_COUNTERS


class Health(enum.Enum):
    """Link health at a glance."""

    IDLE = "idle"  # not connected yet
    CONNECTING = "connecting"
    OK = "ok"
    DEGRADED = "degraded"  # frames arrive, but some are lost or damaged right now
    LOST = "lost"  # nothing valid for 500 ms (SPEC §7); the device is or will be in failsafe
    FAILED = "failed"  # could not connect (port, no answer, version or schema mismatch)
    CLOSED = "closed"


@dataclass(frozen=True)
class DeviceIdentity:
    """Who answered the handshake (DEVICE_INFO) and where."""

    port: str
    firmware: str
    version: str  # "1.0.0"
    board: str
    serial_number: int
    proto: str  # "1.0"
    schema_hash: int
    capabilities: Capability
    warning: str = ""  # e.g. "schema hash differs (device has a newer minor version)"

    @property
    def is_emulator(self) -> bool:
        return bool(self.capabilities & Capability.SIM_TRUTH)


@dataclass(frozen=True)
class LinkStatsView:
    """Link counters in the spirit of MAVProxy's ``link`` panel (host side unless noted)."""

    rx_frames: int = 0
    rx_bytes: int = 0
    tx_frames: int = 0
    tx_bytes: int = 0
    rx_frames_per_s: float = 0.0
    rx_bytes_per_s: float = 0.0
    tx_frames_per_s: float = 0.0
    tx_bytes_per_s: float = 0.0
    crc_errors: int = 0
    framing_errors: int = 0
    length_errors: int = 0
    unknown_ids: int = 0
    version_errors: int = 0
    seq_gaps: int = 0
    seq_repeats: int = 0
    loss_percent: float = 0.0
    retransmits: int = 0
    command_timeouts: int = 0
    link_lost_events: int = 0
    rtt_last_ms: float | None = None  # heartbeat round trip (SPEC §7 echo_time_ms)
    rtt_mean_ms: float | None = None
    rtt_p99_ms: float | None = None
    command_rtt_mean_ms: float | None = None
    uptime_s: float = 0.0
    device: DeviceStatus | None = None  # the device's own counters (what it got from us)

    @property
    def rx_errors(self) -> int:
        return sum(getattr(self, name) for name in ERROR_COUNTERS)


@dataclass(frozen=True)
class RecordingStatus:
    """The MCAP recording in progress (or just finished)."""

    path: Path
    size_bytes: int
    messages: int
    active: bool
    error: str | None = None  # why it stopped early (a failed write); what is on disk is kept


@dataclass(frozen=True)
class MoveView:
    """The running move as MOVE_PROGRESS reports it."""

    request_id: int
    kind: str  # MoveKind name
    segment: int
    segments: int
    progress: float  # 0 … 1
    distance_m: float
    angle_deg: float


@dataclass(frozen=True)
class LinkSnapshot:
    """Everything the status bar and link panel show, copied at one instant."""

    health: Health = Health.IDLE
    reason: str = ""  # why the link is not OK (shown next to the health)
    identity: DeviceIdentity | None = None
    stats: LinkStatsView = field(default_factory=LinkStatsView)
    state: MoveState | None = None
    flags: StatusFlags = StatusFlags.NONE
    device_time_s: float | None = None
    recording: RecordingStatus | None = None
    move: MoveView | None = None


@dataclass(frozen=True)
class CommandOutcome:
    """How a command ended, as the operator should read it."""

    command: str  # message name, e.g. "CMD_STRAIGHT"
    ok: bool
    text: str
    result: ResultCode | None = None  # None: it never got a final ACK (timeout, link down)
    request_id: int | None = None
    field: str | None = None  # INVALID_ARGUMENT: the offending field's name
    detail: int | None = None  # INVALID_ARGUMENT: the violated limit (field units)
    move_result: MoveResult | None = None


@dataclass(frozen=True)
class ParamInfo:
    """One device parameter as PARAM_VALUE reports it (raw values; ``unit`` applies to
    ``raw * 10**scale_exp``)."""

    param_id: int
    name: str
    type: ParamType
    unit: str
    scale_exp: int
    min: int
    max: int
    value: int
    read_only: bool
    doc: str = ""

    def to_unit(self, raw: int) -> float:
        return raw * 10.0**self.scale_exp

    def from_unit(self, value: float) -> int:
        return round(value / 10.0**self.scale_exp)

    def format(self, raw: int) -> str:
        """``raw`` in the parameter's unit, with as many decimals as its scale gives."""
        if self.type == ParamType.BOOL:
            return "on" if raw else "off"
        if self.scale_exp >= 0:
            return f"{self.to_unit(raw):.0f}"
        return f"{self.to_unit(raw):.{-self.scale_exp}f}"

    @property
    def shown(self) -> str:
        return self.format(self.value)


#: Progress callback of a long command: (interim result code, percent done).
ProgressCallback = Callable[[ResultCode, int], None]
#: Progress of a procedure of several commands: (fraction done, what it is doing).
StepProgress = Callable[[float, str], None]


class Backend(Protocol):
    """What the UI needs from the link layer. Blocking calls run in worker threads."""

    @property
    def description(self) -> str:
        """Where it connects: ``"embedded emulator"``, ``"/dev/ttyUSB0 @ 115200"``."""
        ...

    @property
    def reopen_s(self) -> float | None:
        """Seconds between automatic attempts to reopen a port that failed (a USB adapter
        unplugged and plugged back in); None: only the operator reconnects (ctrl+l)."""
        ...

    def connect(self) -> DeviceIdentity:
        """Open the port (or start the emulator) and handshake. Blocking; raises
        :class:`groundstation.errors.GroundStationError` with the reason on failure."""
        ...

    def close(self) -> None:
        """Stop heartbeats, finish any recording, close the port. Idempotent."""
        ...

    def snapshot(self) -> LinkSnapshot:
        """Cheap copy of status and counters (called at the UI's refresh rate)."""
        ...

    def telemetry(self) -> TelemetrySource:
        """The live telemetry store."""
        ...

    def drain_log(self) -> list[LogEntry]:
        """Log entries since the last call: device EVENTs, link lost/recovered, warnings."""
        ...

    def execute(self, command: Message, on_progress: ProgressCallback | None = None
                ) -> CommandOutcome:
        """Send ``command`` (its ``request_id`` is replaced by the next free one) and block
        until its final ACK. Never raises for a refusal, timeout or dead link: the outcome
        says what happened."""
        ...

    def list_params(self) -> list[ParamInfo]:
        """PARAM_LIST: every parameter with its range and unit. Blocking; raises on failure."""
        ...

    def set_param(self, param_id: int, raw: int) -> ParamInfo:
        """PARAM_SET: the value now in force. Blocking; raises
        :class:`groundstation.errors.CommandRefused` (with the result code) when refused."""
        ...

    def scale_turns(self, turns: int, speed_m_s: float, calibrate_s: float,
                    on_progress: StepProgress | None = None) -> ScaleTurns:
        """The first half of the gyro scale calibration (:func:`groundstation.moves.scale_turns`:
        null, then ``turns`` full turns; nothing written). Blocking; raises
        :class:`groundstation.errors.GroundStationError` when the turns end otherwise."""
        ...

    def start_recording(self, directory: Path) -> RecordingStatus:
        """Start an MCAP recording of every frame into a new file under ``directory``."""
        ...

    def stop_recording(self) -> RecordingStatus | None:
        """Finish the recording (None if none was running)."""
        ...
